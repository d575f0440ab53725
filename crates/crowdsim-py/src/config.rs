//! Config functions: JSON text in, JSON text out (Rust owns defaults and validation).

use crowdsim::config::EnvConfig;
use pyo3::prelude::*;

use crate::errors::config_error;
use crate::guard::run_held;

/// Every EnvConfig field with its default, as JSON.
#[pyfunction]
pub fn default_config() -> PyResult<String> {
    run_held("default_config", || EnvConfig::default().to_json())
}

/// Parse and validate a config (missing keys = defaults); the full config as JSON.
#[pyfunction]
pub fn normalize_config(config_json: &str) -> PyResult<String> {
    run_held("normalize_config", || EnvConfig::from_json(config_json))?
        .map(|c| c.to_json())
        .map_err(config_error)
}
