//! Panic containment: a Rust panic must never reach Python as `PanicException`
//! (a `BaseException` that `except Exception` does not catch). Every call into
//! `crowdsim` goes through [`run`] (GIL released) or [`run_held`] (GIL held),
//! which turn a panic into a `RuntimeError` that asks for a bug report.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

fn internal_error(what: &str, payload: Box<dyn std::any::Any + Send>) -> PyErr {
    PyRuntimeError::new_err(format!(
        "internal error in crowdsim during {what} (this is a bug, please report it): {}",
        panic_message(payload)
    ))
}

/// Run `f` with the GIL released; a panic becomes `RuntimeError`.
pub fn run<T: Send, F: Send + FnOnce() -> T>(py: Python<'_>, what: &str, f: F) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| internal_error(what, p))
}

/// Run `f` with the GIL held (for cheap getters); a panic becomes `RuntimeError`.
pub fn run_held<T, F: FnOnce() -> T>(what: &str, f: F) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| internal_error(what, p))
}
