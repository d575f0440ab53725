//! numpy <-> Rust conversions with argument-naming errors.
//!
//! Outputs: a Rust slice is copied once into a fresh `Vec` whose buffer numpy
//! then owns (`into_pyarray` moves it, no second copy). Inputs: any integer
//! (or float) dtype and any strides are accepted; the shape, dtype, range and
//! finiteness are checked here so that Rust only sees valid data.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{
    IntoPyArray, PyArrayDescrMethods, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// A numpy array of shape `shape` holding a copy of `data` (`data.len()` must match).
pub fn to_numpy<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    owned_to_numpy(py, data.to_vec(), shape)
}

/// A numpy array that takes ownership of `data` (no copy).
pub fn owned_to_numpy<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let len = data.len();
    ArrayD::from_shape_vec(IxDyn(shape), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|_| {
            pyo3::exceptions::PyRuntimeError::new_err(format!(
                "internal error: buffer of {len} values does not have shape {shape:?} (bug)"
            ))
        })
}

fn shape_str(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// The array behind `obj` with its shape checked against `expected`.
fn checked_array<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    name: &str,
    expected: &[usize],
    what: &str,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let arr = obj.cast::<PyUntypedArray>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a numpy array of {what} with shape {}, got {}",
            shape_str(expected),
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    if arr.shape() != expected {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {}, got {}",
            shape_str(expected),
            shape_str(arr.shape())
        )));
    }
    Ok(arr)
}

macro_rules! try_int_dtypes {
    ($obj:expr, $out:expr, $($t:ty),*) => {{
        let mut done = false;
        $(
            if !done {
                if let Ok(a) = $obj.extract::<PyReadonlyArrayDyn<'_, $t>>() {
                    $out.extend(a.as_array().iter().map(|&v| v as i128));
                    done = true;
                }
            }
        )*
        done
    }};
}

/// Integer action indices of shape `(n,)`, each in `0..num_actions`.
pub fn discrete_actions(
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: usize,
    num_actions: usize,
) -> PyResult<Vec<u32>> {
    let arr = checked_array(obj, name, &[n], "integer action indices")?;
    let kind = arr.dtype().kind();
    if kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{name} must have an integer dtype, got {}",
            arr.dtype()
        )));
    }
    let mut wide: Vec<i128> = Vec::with_capacity(n);
    let ok = try_int_dtypes!(obj, wide, i64, i32, u32, u64, i16, u16, i8, u8);
    if !ok {
        return Err(PyTypeError::new_err(format!(
            "{name} has an unsupported integer dtype {}",
            arr.dtype()
        )));
    }
    wide.iter()
        .enumerate()
        .map(|(i, &v)| {
            if v < 0 || v >= num_actions as i128 {
                Err(PyValueError::new_err(format!(
                    "{name}[{i}] = {v} is out of range: action indices are 0..{}",
                    num_actions - 1
                )))
            } else {
                Ok(v as u32)
            }
        })
        .collect()
}

/// A finite float array of shape (A, cols) with A >= 1 (flattened row-major) and A.
pub fn finite_float_rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    cols: usize,
) -> PyResult<(Vec<f64>, usize)> {
    let rows = match obj.cast::<PyUntypedArray>() {
        Ok(a) if a.ndim() == 2 && a.shape()[1] == cols && a.shape()[0] >= 1 => a.shape()[0],
        Ok(a) => {
            return Err(PyValueError::new_err(format!(
                "{name} must have shape (A, {cols}) with A >= 1, got {}",
                shape_str(a.shape())
            )))
        }
        Err(_) => {
            return Err(PyTypeError::new_err(format!(
                "{name} must be a numpy float array of shape (A, {cols})"
            )))
        }
    };
    Ok((finite_floats(obj, name, &[rows, cols])?, rows))
}

/// A finite float64 array of shape `shape`, flattened row-major.
pub fn finite_floats(obj: &Bound<'_, PyAny>, name: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    let arr = checked_array(obj, name, shape, "floats")?;
    let values: Vec<f64> = if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        a.as_array().iter().copied().collect()
    } else if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        a.as_array().iter().map(|&v| v as f64).collect()
    } else {
        return Err(PyTypeError::new_err(format!(
            "{name} must have dtype float64 (or float32), got {}",
            arr.dtype()
        )));
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        // The index of the value in every dimension (row-major).
        let mut rest = i;
        let mut index = vec![0; shape.len().max(1)];
        for (k, &dim) in shape.iter().enumerate().rev() {
            index[k] = rest % dim.max(1);
            rest /= dim.max(1);
        }
        let parts: Vec<String> = index.iter().map(|v| v.to_string()).collect();
        let at = format!("[{}]", parts.join(", "));
        return Err(PyValueError::new_err(format!(
            "{name}{at} = {} is not finite",
            values[i]
        )));
    }
    Ok(values)
}

/// Non-negative integers (seeds, env indices) from a 1-d integer array or any Python int sequence.
pub fn u64_list(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<u64>> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "{name} must be 1-dimensional, got shape {}",
                shape_str(arr.shape())
            )));
        }
        let kind = arr.dtype().kind();
        if kind != b'i' && kind != b'u' {
            return Err(PyTypeError::new_err(format!(
                "{name} must have an integer dtype, got {}",
                arr.dtype()
            )));
        }
    }
    let seq: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .map_err(|_| PyTypeError::new_err(format!("{name} must be a sequence of integers")))?
        .collect::<PyResult<_>>()?;
    seq.iter()
        .enumerate()
        .map(|(i, v)| {
            let as_int: i128 = v.extract().map_err(|_| {
                PyTypeError::new_err(format!("{name}[{i}] must be an integer, got {v}"))
            })?;
            u64::try_from(as_int).map_err(|_| {
                PyValueError::new_err(format!(
                    "{name}[{i}] = {as_int} must be a non-negative integer below 2**64"
                ))
            })
        })
        .collect()
}
