//! Conversions from loosely typed Python input, with errors that name the value.

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{type_error, value_error};

pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `obj` as a float64 numpy array, refusing what does not hold real numbers (text,
/// objects, complex numbers, bools) instead of letting numpy cast it.
fn real_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    let raw = np.call_method1("asarray", (obj,)).map_err(|e| {
        type_error(format!(
            "{name} must be an array of real numbers, got {}: {e}",
            type_name(obj)
        ))
    })?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        let dtype = raw.getattr("dtype")?.str()?.to_string();
        return Err(type_error(format!(
            "{name} must be an array of real numbers, got {} of dtype {dtype}",
            type_name(obj)
        )));
    }
    let kwargs = PyDict::new(obj.py());
    kwargs.set_item("dtype", "float64")?;
    np.call_method("asarray", (raw,), Some(&kwargs))
}

/// Any array-like of real numbers as a 2-D float64 array (copied only if it must be).
pub fn array2<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArray2<'py, f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'py, f64>>() {
        return Ok(a);
    }
    let arr = real_array(obj, name)?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        let shape = arr.getattr("shape")?.repr()?.to_string();
        return Err(value_error(format!("{name} must be a 2-D array, got shape {shape}")));
    }
    arr.extract::<PyReadonlyArray2<'py, f64>>()
}

/// A 2-D mask (booleans, or numbers: nonzero is true), row-major.
pub fn bool_grid(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<bool>> {
    if let Ok(a) = obj.extract::<numpy::PyReadonlyArray2<'_, bool>>() {
        return Ok(a.as_array().iter().copied().collect());
    }
    Ok(array2(obj, name)?.as_array().iter().map(|&v| v != 0.0).collect())
}

/// As [`bool_grid`], of exactly `rows` × `cols`.
pub fn bool_grid_of(obj: &Bound<'_, PyAny>, name: &str, rows: usize, cols: usize) -> PyResult<Vec<bool>> {
    let shape = match obj.extract::<numpy::PyReadonlyArray2<'_, bool>>() {
        Ok(a) => a.shape().to_vec(),
        Err(_) => array2(obj, name)?.shape().to_vec(),
    };
    if shape != [rows, cols] {
        return Err(value_error(format!(
            "{name} must have the map's shape ({rows}, {cols}), got {shape:?}"
        )));
    }
    bool_grid(obj, name)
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

/// Any array-like of real numbers as a 1-D float64 vector.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = real_array(obj, name)?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = arr.getattr("shape")?.repr()?.to_string();
        return Err(value_error(format!("{name} must be a 1-D array, got shape {shape}")));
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
    let rot = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
    Ok(nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}

/// A real number (int, float or numpy scalar; not bool, not text).
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<pyo3::types::PyBool>() || obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(type_error(format!(
            "{name} must be a real number, got {}",
            type_name(obj)
        )));
    }
    obj.extract::<f64>()
        .map_err(|_| type_error(format!("{name} must be a real number, got {}", type_name(obj))))
}

/// A whole number (int or numpy integer; not bool, not float).
pub fn int(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i64> {
    let refuse = || type_error(format!("{name} must be an int, got {}", type_name(obj)));
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(refuse());
    }
    let int = if obj.is_instance_of::<pyo3::types::PyInt>() {
        obj.clone()
    } else {
        obj.call_method0("__index__").map_err(|_| refuse())?
    };
    int.extract::<i64>().map_err(|_| {
        value_error(format!(
            "{name} is out of range, got {}",
            int.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    })
}

/// `n` real numbers from any sequence or array of them.
pub fn reals<const N: usize>(obj: &Bound<'_, PyAny>, name: &str, what: &str) -> PyResult<[f64; N]> {
    let refuse = || type_error(format!("{name} must be {what}, got {}", type_name(obj)));
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(refuse());
    }
    let len = obj.len().map_err(|_| refuse())?;
    if len != N {
        return Err(value_error(format!("{name} must be {what}, got {len} values")));
    }
    let mut out = [0.0; N];
    for (i, v) in out.iter_mut().enumerate() {
        *v = real(&obj.get_item(i).map_err(|_| refuse())?, name)?;
    }
    Ok(out)
}

/// The built-in suite named by `obj` (a str).
pub fn suite(obj: &Bound<'_, PyAny>) -> PyResult<crate::scenario::Suite> {
    let names = crate::scenario::Suite::ALL.map(|s| s.name()).join(", ");
    let name: String = obj
        .extract()
        .map_err(|_| type_error(format!("suite must be a str ({names}), got {}", type_name(obj))))?;
    crate::scenario::Suite::from_name(&name)
        .ok_or_else(|| value_error(format!("unknown suite '{name}'; the suites are {names}")))
}

/// Named argument converters for `#[pyo3(from_py_with = ...)]`, so that a bad argument
/// raises plastr's InvalidTypeError / InvalidValueError naming it (pyo3's own
/// extraction raises a bare TypeError).
macro_rules! args {
    ($($f:ident: $t:ty = $conv:ident($($extra:expr),*) as $name:literal;)*) => {
        $(pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<$t> { $conv(obj, $name $(, $extra)*) })*
    };
}

fn opt_real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<f64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        real(obj, name).map(Some)
    }
}

/// A count: an int ≥ 0 (the core checks its least value).
pub fn count(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let v = int(obj, name)?;
    usize::try_from(v).map_err(|_| value_error(format!("{name} must be a non-negative int, got {v}")))
}

fn opt_count(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<usize>> {
    if obj.is_none() {
        Ok(None)
    } else {
        count(obj, name).map(Some)
    }
}

fn opt_reals(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<f64>>> {
    if obj.is_none() {
        Ok(None)
    } else {
        real_list(obj, name).map(Some)
    }
}

fn opt_text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<String>> {
    if obj.is_none() {
        Ok(None)
    } else {
        text(obj, name).map(Some)
    }
}

fn opt_rect(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<[f64; 4]>> {
    if obj.is_none() {
        Ok(None)
    } else {
        reals::<4>(obj, name, "(x0, y0, x1, y1)").map(Some)
    }
}

fn point(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    reals::<2>(obj, name, "a point (x, y)")
}

fn pair(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(f64, f64)> {
    reals::<2>(obj, name, "a pair (x, y)").map(|[a, b]| (a, b))
}

fn int_pair(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(i64, i64)> {
    let refuse = || {
        type_error(format!(
            "{name} must be a pair of ints (rows, cols), got {}",
            type_name(obj)
        ))
    };
    let len = obj.len().map_err(|_| refuse())?;
    if len != 2 || obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(refuse());
    }
    Ok((int(&obj.get_item(0)?, name)?, int(&obj.get_item(1)?, name)?))
}

fn real_list(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let refuse = || {
        type_error(format!(
            "{name} must be a sequence of real numbers, got {}",
            type_name(obj)
        ))
    };
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(refuse());
    }
    let len = obj.len().map_err(|_| refuse())?;
    (0..len)
        .map(|i| real(&obj.get_item(i).map_err(|_| refuse())?, name))
        .collect()
}

fn text_list(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<String>> {
    let refuse = || type_error(format!("{name} must be a sequence of names, got {}", type_name(obj)));
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(refuse());
    }
    let len = obj.len().map_err(|_| refuse())?;
    (0..len)
        .map(|i| text(&obj.get_item(i).map_err(|_| refuse())?, name))
        .collect()
}

args! {
    start: [f64; 2] = point() as "start";
    goal: [f64; 2] = point() as "goal";
    resolution: f64 = real() as "resolution";
    origin: (f64, f64) = pair() as "origin";
    shape: (i64, i64) = int_pair() as "shape";
    work_area: Option<[f64; 4]> = opt_rect() as "work_area";
    nu: f64 = real() as "nu";
    step: Option<f64> = opt_real() as "step";
    excess: f64 = real() as "excess";
    pitch: f64 = real() as "pitch";
    extension: f64 = real() as "extension";
    sections: usize = count() as "sections";
    off: Vec<String> = text_list() as "off";
    name: String = text() as "name";
    opt_buffer: Option<Vec<f64>> = opt_reals() as "buffer";
    sigma: f64 = real() as "sigma";
    threads: Option<usize> = opt_count() as "threads";
    preset: Option<String> = opt_text() as "preset";
    fx: f64 = real() as "fx";
    fy: f64 = real() as "fy";
    cx: f64 = real() as "cx";
    cy: f64 = real() as "cy";
    image_width: i64 = int() as "width";
    image_height: i64 = int() as "height";
    distortion: Vec<f64> = real_list() as "distortion";
    lens: String = text() as "lens";
    codx: f64 = real() as "codx";
    cody: f64 = real() as "cody";
    metric_radius: Option<f64> = opt_real() as "metric_radius";
    quantum: f64 = real() as "quantum";
    dropout: f64 = real() as "dropout";
    max_incidence: f64 = real() as "max_incidence";
    surface: String = text() as "surface";
    camera_sigma: f64 = real() as "camera_sigma";
    model_sigma: f64 = real() as "model_sigma";
    drift_sigma: f64 = real() as "drift_sigma";
    work_width: f64 = real() as "work_width";
    work_height: f64 = real() as "work_height";
    seed: u64 = index() as "seed";
    k: f64 = real() as "k";
    iterations: usize = count() as "iterations";
    align: bool = boolean() as "align";
    offset: f64 = real() as "offset";
    slope_x: f64 = real() as "slope_x";
    slope_y: f64 = real() as "slope_y";
    x: f64 = real() as "x";
    y: f64 = real() as "y";
    camera_height: f64 = real() as "camera_height";
}

/// A bool or numpy bool (not a number standing for one).
fn boolean(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    if let Ok(b) = obj.cast::<pyo3::types::PyBool>() {
        return Ok(b.is_true());
    }
    let numpy_bool = obj.py().import("numpy")?.getattr("bool_")?;
    if obj.is_instance(&numpy_bool)? {
        return obj.is_truthy();
    }
    Err(type_error(format!(
        "{name} must be True or False, got {}",
        type_name(obj)
    )))
}

/// An instance of a plastr class, borrowed; the classes' own modules name them.
pub fn instance<'py, T: pyo3::PyClass>(obj: &Bound<'py, PyAny>, name: &str, class: &str) -> PyResult<PyRef<'py, T>> {
    let b = obj
        .cast::<T>()
        .map_err(|_| type_error(format!("{name} must be a plastr.{class}, got {}", type_name(obj))))?;
    b.try_borrow().map_err(|_| {
        pyo3::exceptions::PyRuntimeError::new_err(format!(
            "{name}: this {class} is in use by another thread (already borrowed)"
        ))
    })
}

fn text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    obj.extract::<String>()
        .map_err(|_| type_error(format!("{name} must be text, got {}", type_name(obj))))
}

pub fn urdf(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    text(obj, "urdf")
}

pub fn base(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    text(obj, "base")
}

pub fn tip(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    text(obj, "tip")
}
