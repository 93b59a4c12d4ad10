//! Conversions from loosely typed Python input, with errors that name the value.

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{type_error, value_error};

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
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
        .map_err(|e| {
            type_error(format!(
                "{name} must be an array of real numbers, got {}: {e}",
                type_name(obj)
            ))
        })?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        let shape = arr.getattr("shape")?.repr()?.to_string();
        return Err(value_error(format!(
            "{name} must be a 2-D array, got shape {shape}"
        )));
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
    Ok(a.rows()
        .into_iter()
        .map(|r| ([r[0], r[1]], [r[2], r[3]]))
        .collect())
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
        value_error(format!(
            "{name} must be an integer in [0, 2**64), got {repr}"
        ))
    })
}

/// Any array-like of real numbers as a 1-D float64 vector.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = py
        .import("numpy")?
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| {
            type_error(format!(
                "{name} must be an array of real numbers, got {}: {e}",
                type_name(obj)
            ))
        })?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = arr.getattr("shape")?.repr()?.to_string();
        return Err(value_error(format!(
            "{name} must be a 1-D array, got shape {shape}"
        )));
    }
    arr.call_method0("tolist")?.extract()
}

/// A 4×4 homogeneous transform (rotation orthonormal with determinant 1 to 1e-6, last
/// row 0 0 0 1, all finite) as an isometry.
pub fn pose(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<nalgebra::Isometry3<f64>> {
    let arr = array2(obj, name)?;
    if arr.shape() != [4, 4] {
        return Err(value_error(format!(
            "{name} must be a 4x4 transform, got shape {:?}",
            arr.shape()
        )));
    }
    let a = arr.as_array();
    let m = nalgebra::Matrix4::from_fn(|r, c| a[[r, c]]);
    if m.iter().any(|v| !v.is_finite()) {
        return Err(value_error(format!(
            "{name} must be finite, got {:?}",
            a.iter().find(|v| !v.is_finite())
        )));
    }
    let last = m.row(3);
    if (last - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).amax() > 1e-9 {
        return Err(value_error(format!(
            "{name}'s last row must be 0 0 0 1, got {:?}",
            [last[0], last[1], last[2], last[3]]
        )));
    }
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let off = (r.transpose() * r - nalgebra::Matrix3::identity()).amax();
    if off > 1e-6 || r.determinant() < 0.0 {
        return Err(value_error(format!(
            "{name}'s rotation is not a rotation (R^T R - I off by {off:.2e}, det {:.3})",
            r.determinant()
        )));
    }
    // closed form (Shepperd); nalgebra's iterative from_matrix stalls at half turns
    let rot = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(r),
    );
    Ok(nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}
