//! Conversions from loosely typed Python input, with errors that name the value.

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{type_error, value_error};

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// Any array-like of real numbers as a 2-D float64 array (copied only if it must be).
pub fn array2<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArray2<'py, f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'py, f64>>() {
        return Ok(a);
    }
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = py
        .import("numpy")?
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| type_error(format!("{name} must be an array of real numbers, got {}: {e}", type_name(obj))))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        let shape = arr.getattr("shape")?.repr()?.to_string();
        return Err(value_error(format!("{name} must be a 2-D array, got shape {shape}")));
    }
    arr.extract::<PyReadonlyArray2<'py, f64>>()
}

/// The rows of an (n, 4) array of sweeps (x_start, y_start, x_goal, y_goal).
pub fn sweeps(obj: &Bound<'_, PyAny>) -> PyResult<Vec<([f64; 2], [f64; 2])>> {
    let arr = array2(obj, "sweeps")?;
    if arr.shape()[1] != 4 {
        return Err(value_error(format!(
            "sweeps must have shape (n, 4) with rows (x_start, y_start, x_goal, y_goal), got {:?}",
            arr.shape()
        )));
    }
    let a = arr.as_array();
    Ok(a.rows().into_iter().map(|r| ([r[0], r[1]], [r[2], r[3]])).collect())
}

/// A non-negative integer below 2⁶⁴ (seeds, indices), refusing bools and floats.
pub fn index(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    let refuse = || type_error(format!("{name} must be an int, got {}", type_name(obj)));
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(refuse());
    }
    let int = if obj.is_instance_of::<pyo3::types::PyInt>() {
        obj.clone()
    } else {
        obj.call_method0("__index__").map_err(|_| refuse())?
    };
    int.extract::<u64>().map_err(|_| {
        let repr = int.repr().map(|r| r.to_string()).unwrap_or_default();
        value_error(format!("{name} must be an integer in [0, 2**64), got {repr}"))
    })
}
