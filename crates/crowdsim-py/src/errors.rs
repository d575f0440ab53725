//! crowdsim errors -> Python exceptions that name the bad field or argument.

use crowdsim::error::{ConfigError, CrowdError};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::PyErr;

/// A bad config field: `TypeError` for a value of the wrong JSON type (serde's
/// "invalid type"), `ValueError` otherwise (unknown key, bad value).
pub fn config_error(e: ConfigError) -> PyErr {
    let text = e.to_string();
    if e.message.starts_with("invalid type") {
        PyTypeError::new_err(text)
    } else {
        PyValueError::new_err(text)
    }
}

/// An error of the episode layer; `arg` is the Python argument the call received.
pub fn crowd_error(e: CrowdError, arg: &str) -> PyErr {
    match e {
        CrowdError::Config(c) => config_error(c),
        CrowdError::EnvOutOfRange { .. } | CrowdError::HumanOutOfRange { .. } => {
            PyIndexError::new_err(format!("{arg}: {e}"))
        }
        CrowdError::EpisodeEnded { .. } | CrowdError::NotReset { .. } => {
            PyRuntimeError::new_err(e.to_string())
        }
        // These name their cause themselves (a crowded scenario, or the argument).
        CrowdError::ScenarioGeneration { .. } | CrowdError::InvalidArgument { .. } => {
            PyValueError::new_err(e.to_string())
        }
        other => PyValueError::new_err(format!("{arg}: {other}")),
    }
}
