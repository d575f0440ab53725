//! `prl_rs._crowdsim`: thin PyO3 bindings of the `crowdsim` crate.
//! They only convert types and errors; all logic lives in `crates/crowdsim`.

use pyo3::prelude::*;

#[pymodule]
fn _crowdsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
