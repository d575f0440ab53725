//! Config functions: JSON text in, JSON text out (Rust owns defaults and validation).
//!
//! [`parse_config`] is the one path from Python config input to an
//! `EnvConfig`: when the text as a whole does not parse (serde's `<json>`
//! field), it names the key whose value is to blame where Python can tell:
//! NaN/Infinity (Python's `json.dumps` writes them by default, JSON has
//! none), numbers beyond f64, or values nested deeper than serde_json reads.

use crowdsim::config::EnvConfig;
use crowdsim::error::ConfigError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::errors::config_error;
use crate::guard::run_held;

/// Field name serde gives an error that concerns the text as a whole.
const WHOLE_TEXT: &str = "<json>";

/// JSON text of one Python value, refusing NaN/inf; the error names `key`.
fn dumps_field(py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    let json = py.import("json")?;
    match json.call_method("dumps", (value,), Some(&kwargs)) {
        Ok(text) => text.extract(),
        Err(e)
            if e.is_instance_of::<PyValueError>(py) && e.to_string().contains("Out of range") =>
        {
            Err(PyValueError::new_err(format!(
                "invalid config field `{key}`: must be finite (JSON has no NaN/inf), got {}",
                value.repr().map(|r| r.to_string()).unwrap_or_default()
            )))
        }
        Err(e) if e.is_instance_of::<PyValueError>(py) => Err(PyValueError::new_err(format!(
            "invalid config field `{key}`: {e}"
        ))),
        Err(e) => Err(PyTypeError::new_err(format!(
            "invalid config field `{key}`: not JSON-serialisable: {e}"
        ))),
    }
}

/// JSON text of a config dict, each value written on its own so that an
/// unwritable one is named.
pub fn dict_to_json(py: Python<'_>, config: &Bound<'_, PyDict>) -> PyResult<String> {
    let mut parts = Vec::with_capacity(config.len());
    for (k, v) in config.iter() {
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "config keys must be strings, got {}",
                k.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        let key_json = serde_json::to_string(&key).expect("a string always serialises");
        parts.push(format!("{key_json}: {}", dumps_field(py, &key, &v)?));
    }
    Ok(format!("{{{}}}", parts.join(", ")))
}

/// The error of the key of `text` that serde cannot read on its own, if
/// Python's json can read `text` (else None: the text itself is not JSON).
fn blame_a_field(py: Python<'_>, text: &str) -> Option<PyErr> {
    let loads = py.import("json").ok()?.getattr("loads").ok()?;
    let value = loads.call1((text,)).ok()?;
    let map = value.cast::<PyDict>().ok()?;
    for (k, v) in map.iter() {
        let key: String = k.extract().ok()?;
        let single = match dumps_field(py, &key, &v) {
            Ok(json) => format!("{{{}: {json}}}", serde_json::to_string(&key).ok()?),
            Err(e) => return Some(e),
        };
        if let Ok(Err(e)) = run_held("config parsing", || EnvConfig::from_json(&single)) {
            if e.field == WHOLE_TEXT {
                return Some(config_error(ConfigError {
                    field: key,
                    message: e.message,
                }));
            }
        }
    }
    None
}

/// Parse and validate config JSON; errors name the field (see the module docs).
pub fn parse_config(py: Python<'_>, text: &str) -> PyResult<EnvConfig> {
    match run_held("config parsing", || EnvConfig::from_json(text))? {
        Ok(c) => Ok(c),
        Err(e) if e.field == WHOLE_TEXT => Err(blame_a_field(py, text).unwrap_or(config_error(e))),
        Err(e) => Err(config_error(e)),
    }
}

/// Config from a dict, JSON text, or None (defaults).
pub fn config_from_py(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<EnvConfig> {
    let text: String = match config {
        None => "{}".to_string(),
        Some(c) if c.is_none() => "{}".to_string(),
        Some(c) if c.is_instance_of::<PyString>() => c.extract()?,
        Some(c) if c.is_instance_of::<PyDict>() => dict_to_json(py, c.cast::<PyDict>()?)?,
        Some(c) => {
            return Err(PyTypeError::new_err(format!(
                "config must be a dict, a JSON string or None, got {}",
                c.get_type().name()?
            )))
        }
    };
    parse_config(py, &text)
}

/// Every EnvConfig field with its default, as JSON.
#[pyfunction]
pub fn default_config() -> PyResult<String> {
    run_held("default_config", || EnvConfig::default().to_json())
}

/// Parse and validate a config (missing keys = defaults); the full config as JSON.
#[pyfunction]
pub fn normalize_config(py: Python<'_>, config_json: &str) -> PyResult<String> {
    let config = parse_config(py, config_json)?;
    run_held("normalize_config", || config.to_json())
}
