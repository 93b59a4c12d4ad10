//! The camera's systematic error of [`crate::sensing::camera_error`]: the plane and the
//! estimator the closed loop keeps.

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::python::convert;
use crate::python::errors::value_error;
use crate::python::sim::{self, PyElevationMap, PySimulator, PySweepResult};
use crate::sensing::camera_error::{CameraError, CameraPlane};

/// `from_py_with` converter for a camera plane, naming the argument.
fn plane<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Option<CameraPlane>> {
    if obj.is_none() {
        return Ok(None);
    }
    Ok(Some(
        convert::instance::<PyCameraPlane>(obj, name, "sensing.CameraPlane")?.inner,
    ))
}

fn prior(obj: &Bound<'_, PyAny>) -> PyResult<Option<CameraPlane>> {
    plane(obj, "prior")
}

/// A 3 × 3 covariance of real numbers (None: zero).
fn covariance(obj: &Bound<'_, PyAny>) -> PyResult<[[f64; 3]; 3]> {
    if obj.is_none() {
        return Ok([[0.0; 3]; 3]);
    }
    let a = convert::array2(obj, "covariance")?;
    let v = a.as_array();
    if v.shape() != [3, 3] {
        return Err(value_error(format!(
            "covariance must be 3 x 3 (offset, slope_x, slope_y), got shape {:?}",
            v.shape()
        )));
    }
    Ok(std::array::from_fn(|i| std::array::from_fn(|j| v[[i, j]])))
}

/// The camera's systematic error as a plane over the map's frame, measured minus true:
/// ``offset`` (m at the frame's (0, 0), the point a map's ``origin`` is given from),
/// ``slope_x``, ``slope_y`` (m/m) and the ``covariance`` of the three (None: known
/// exactly). ``correct(map)`` takes it out of a map. Frozen, compared and pickled by
/// value; ``CameraPlane(**plane.as_dict())`` is the same plane.
#[pyclass(name = "CameraPlane", module = "plastr.sensing", frozen)]
#[derive(Clone)]
pub struct PyCameraPlane {
    pub inner: CameraPlane,
}

impl From<CameraPlane> for PyCameraPlane {
    fn from(inner: CameraPlane) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyCameraPlane {
    #[new]
    #[pyo3(signature = (offset = 0.0, slope_x = 0.0, slope_y = 0.0, covariance = None))]
    fn new(
        #[pyo3(from_py_with = convert::offset)] offset: f64,
        #[pyo3(from_py_with = convert::slope_x)] slope_x: f64,
        #[pyo3(from_py_with = convert::slope_y)] slope_y: f64,
        covariance: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let covariance = match covariance {
            Some(c) => self::covariance(c)?,
            None => [[0.0; 3]; 3],
        };
        Ok(CameraPlane::new(offset, slope_x, slope_y, covariance)?.into())
    }

    #[getter]
    fn offset(&self) -> f64 {
        self.inner.offset
    }
    #[getter]
    fn slope_x(&self) -> f64 {
        self.inner.slope_x
    }
    #[getter]
    fn slope_y(&self) -> f64 {
        self.inner.slope_y
    }
    /// The covariance of (offset, slope_x, slope_y), 3 × 3.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.covariance;
        Ok(PyArray2::from_vec2(
            py,
            &c.iter().map(|r| r.to_vec()).collect::<Vec<_>>(),
        )?)
    }
    /// Standard errors of (offset, slope_x, slope_y).
    #[getter]
    fn std_errors(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.inner.std_errors();
        (a, b, c)
    }
    /// The slope's magnitude, m/m.
    #[getter]
    fn slope(&self) -> f64 {
        self.inner.slope()
    }
    /// The direction the error rises fastest in, radians from the map's x.
    #[getter]
    fn direction(&self) -> f64 {
        self.inner.direction()
    }

    /// The error at (x, y) of the map's frame, m.
    fn at(&self, #[pyo3(from_py_with = convert::x)] x: f64, #[pyo3(from_py_with = convert::y)] y: f64) -> f64 {
        self.inner.at(x, y)
    }

    /// ``map`` with the error taken out, as a camera turned about its centre
    /// ``camera_height`` m above the map's plane makes it: the plane, and the sideways
    /// shift of ``camera_height`` × the slope the same turn gives what it sees (each cell
    /// takes the map where it was seen, bilinear, held at the border). 0: the plane alone.
    #[pyo3(signature = (map, camera_height = 0.0))]
    fn correct(
        &self,
        #[pyo3(from_py_with = sim::elevation_map)] map: PyRef<'_, PyElevationMap>,
        #[pyo3(from_py_with = convert::camera_height)] camera_height: f64,
    ) -> PyResult<PyElevationMap> {
        Ok(PyElevationMap {
            inner: self.inner.correct(&map.inner, camera_height)?,
        })
    }

    /// The pose (4 x 4, surface_from_camera) that undoes this error when a depth frame
    /// of the camera at ``surface_from_camera`` (its nominal pose) is ingested with it:
    /// the turn about the camera's centre that tilts the wall by the plane, undone (and
    /// what of the offset the turn does not explain, as a shift along the normal).
    fn corrected_pose<'py>(
        &self,
        py: Python<'py>,
        surface_from_camera: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
        crate::python::robot::pose_array(py, &self.inner.corrected_pose(&pose))
    }

    /// The plane as JSON holds it (the constructor's keywords).
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("offset", self.inner.offset)?;
        d.set_item("slope_x", self.inner.slope_x)?;
        d.set_item("slope_y", self.inner.slope_y)?;
        d.set_item("covariance", self.inner.covariance.map(|r| r.to_vec()).to_vec())?;
        Ok(d)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let p = slf.get().inner;
        let cov = p.covariance.map(|r| r.to_vec()).to_vec();
        let args = (p.offset, p.slope_x, p.slope_y, cov).into_pyobject(slf.py())?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        let [a, b, c] = p.std_errors();
        format!(
            "CameraPlane(offset={:.3} ± {:.3} mm, slope_x={:.3} ± {:.3} mm/m, slope_y={:.3} ± {:.3} mm/m)",
            p.offset * 1e3,
            a * 1e3,
            p.slope_x * 1e3,
            b * 1e3,
            p.slope_y * 1e3,
            c * 1e3
        )
    }
}

/// The camera's error as the closed loop learns it (``rust/sensing/camera_error.rs``):
/// for maps like ``like`` (its grid), ``bare`` (a bool array of the map's shape: the
/// cells known bare, the substrate at 0; None: none) and a ``prior`` plane (None: none).
/// ``observe`` each raw map (its bare cells), ``sweep`` after each predicted sweep,
/// ``estimate()`` the plane so far.
#[pyclass(name = "CameraError", module = "plastr.sensing")]
pub struct PyCameraError {
    inner: CameraError,
}

#[pymethods]
impl PyCameraError {
    #[new]
    #[pyo3(signature = (like, bare = None, prior = None))]
    fn new(
        #[pyo3(from_py_with = sim::elevation_map)] like: PyRef<'_, PyElevationMap>,
        bare: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = prior)] prior: Option<CameraPlane>,
    ) -> PyResult<Self> {
        let g = *like.inner.geometry();
        let bare = match bare.filter(|b| !b.is_none()) {
            Some(b) => Some(convert::bool_grid_of(b, "bare", g.rows, g.cols)?),
            None => None,
        };
        Ok(Self {
            inner: CameraError::new(g, bare, prior)?,
        })
    }

    /// A raw measurement: its bare cells that no sweep reached are evidence.
    fn observe(
        &mut self,
        #[pyo3(from_py_with = sim::elevation_map)] measured: PyRef<'_, PyElevationMap>,
    ) -> PyResult<()> {
        Ok(self.inner.observe(&measured.inner)?)
    }

    /// After ``sim`` predicted ``result`` from the map ``before`` (the one planned on),
    /// the wall measured raw as ``measured``: the cells the model says the blade set are
    /// evidence; returns how many.
    fn sweep(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
        #[pyo3(from_py_with = sim::sweep_result)] result: PyRef<'_, PySweepResult>,
        #[pyo3(from_py_with = sim::elevation_map)] before: PyRef<'_, PyElevationMap>,
        #[pyo3(from_py_with = sim::elevation_map)] measured: PyRef<'_, PyElevationMap>,
    ) -> PyResult<usize> {
        let (s, r, b, m) = (sim.core(), result.core(), &before.inner, &measured.inner);
        let inner = &mut self.inner;
        Ok(py.detach(|| inner.sweep(s, &r, b, m))?)
    }

    /// The plane so far (None while there is neither a prior nor enough evidence).
    fn estimate(&mut self, py: Python<'_>) -> PyResult<Option<PyCameraPlane>> {
        let inner = &mut self.inner;
        Ok(py.detach(|| inner.estimate())?.map(Into::into))
    }

    /// Cells of evidence so far: (the blade's, the bare wall's).
    #[getter]
    fn cells(&self) -> (usize, usize) {
        self.inner.cells()
    }
}
