//! `prl_rs._crowdsim`: thin PyO3 bindings of the `crowdsim` crate.
//! They only convert types and errors; all logic lives in `crates/crowdsim`.
//! Every call into Rust is wrapped by [`guard`] so that a panic surfaces as
//! `RuntimeError`, and long calls release the GIL.

use pyo3::prelude::*;

mod arrays;
mod batch;
mod config;
mod errors;
mod guard;
mod rvo;

/// Test hook: panics inside the guard, so tests can check that a Rust panic
/// reaches Python as `RuntimeError` (and not as `PanicException`).
#[pyfunction]
fn _debug_panic(py: Python<'_>) -> PyResult<()> {
    guard::run(py, "_debug_panic", || {
        panic!("deliberate panic from _debug_panic")
    })
}

#[pymodule]
fn _crowdsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<rvo::PyRvoSimulator>()?;
    m.add_class::<batch::PyBatchEnv>()?;
    m.add_function(wrap_pyfunction!(config::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(_debug_panic, m)?)?;
    m.add_function(wrap_pyfunction!(config::normalize_config, m)?)?;
    Ok(())
}
