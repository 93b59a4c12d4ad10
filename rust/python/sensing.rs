//! The depth camera of [`crate::sensing`]: the camera model, depth ↔ points ↔ elevation,
//! and depth rendering.

pub(crate) mod camera_error;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::convert;
use super::errors::{type_error, value_error};
use super::sim::{self, PyElevationMap};
use crate::sensing::merge::{self, MergeParams, Scan, Seen};
use crate::sensing::{self, CameraModel, DepthNoise, Lens};
use crate::Geometry;

/// `from_py_with` converter for this module's camera, naming the argument.
pub fn camera<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PyCameraModel>> {
    convert::instance(obj, "camera", "sensing.CameraModel")
}

/// A pinhole camera with OpenCV's distortion model: focal lengths and principal point
/// in pixels, image size, and 0, 4, 5 or 8 distortion coefficients (k1, k2, p1, p2,
/// k3, k4, k5, k6); keywords for the Azure Kinect SDK's models: `lens`
/// ("brown_conrady", OpenCV's, or "rational_6kt"), the centre of distortion `codx`,
/// `cody` and the `metric_radius` (normalised; None: no bound).
#[pyclass(name = "CameraModel", module = "plastr.sensing", frozen, subclass)]
pub struct PyCameraModel {
    pub inner: CameraModel,
}

#[pymethods]
impl PyCameraModel {
    #[new]
    #[pyo3(signature = (fx, fy, cx, cy, width, height, distortion = Vec::new(), *, lens = "brown_conrady".to_string(), codx = 0.0, cody = 0.0, metric_radius = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = convert::fx)] fx: f64,
        #[pyo3(from_py_with = convert::fy)] fy: f64,
        #[pyo3(from_py_with = convert::cx)] cx: f64,
        #[pyo3(from_py_with = convert::cy)] cy: f64,
        #[pyo3(from_py_with = convert::image_width)] width: i64,
        #[pyo3(from_py_with = convert::image_height)] height: i64,
        #[pyo3(from_py_with = convert::distortion)] distortion: Vec<f64>,
        #[pyo3(from_py_with = convert::lens)] lens: String,
        #[pyo3(from_py_with = convert::codx)] codx: f64,
        #[pyo3(from_py_with = convert::cody)] cody: f64,
        #[pyo3(from_py_with = convert::metric_radius)] metric_radius: Option<f64>,
    ) -> PyResult<Self> {
        let size = |name: &str, v: i64| {
            usize::try_from(v).map_err(|_| value_error(format!("{name} must be a positive pixel count, got {v}")))
        };
        Ok(Self {
            inner: CameraModel::new(
                fx,
                fy,
                cx,
                cy,
                size("width", width)?,
                size("height", height)?,
                &distortion,
            )?
            .with_lens(
                Lens::parse(&lens)?,
                [codx, cody],
                metric_radius.unwrap_or(f64::INFINITY),
            )?,
        })
    }

    #[getter]
    fn fx(&self) -> f64 {
        self.inner.fx
    }
    #[getter]
    fn fy(&self) -> f64 {
        self.inner.fy
    }
    #[getter]
    fn cx(&self) -> f64 {
        self.inner.cx
    }
    #[getter]
    fn cy(&self) -> f64 {
        self.inner.cy
    }
    #[getter]
    fn width(&self) -> usize {
        self.inner.width
    }
    #[getter]
    fn height(&self) -> usize {
        self.inner.height
    }
    /// The 8 coefficients k1, k2, p1, p2, k3, k4, k5, k6 (zeros where not given).
    #[getter]
    fn distortion(&self) -> Vec<f64> {
        self.inner.distortion.to_vec()
    }

    /// "brown_conrady" or "rational_6kt".
    #[getter]
    fn lens(&self) -> &'static str {
        self.inner.lens.name()
    }
    #[getter]
    fn codx(&self) -> f64 {
        self.inner.centre[0]
    }
    #[getter]
    fn cody(&self) -> f64 {
        self.inner.centre[1]
    }
    /// inf where there is no bound.
    #[getter]
    fn metric_radius(&self) -> f64 {
        self.inner.metric_radius
    }

    /// Pixels (n, 2) of camera-frame points (n, 3); NaN for points behind the camera
    /// or beyond the metric radius.
    fn project<'py>(&self, py: Python<'py>, points: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = columns(points, "points", 3)?;
        let a = a.as_array();
        let mut out = Vec::with_capacity(a.nrows() * 2);
        for r in a.rows() {
            let (u, v) = self
                .inner
                .project(&nalgebra::Vector3::new(r[0], r[1], r[2]))
                .unwrap_or((f64::NAN, f64::NAN));
            out.extend([u, v]);
        }
        PyArray1::from_vec(py, out).reshape([a.nrows(), 2])
    }

    /// Camera-frame points (n, 3) seen at pixels (n, 2) at depths (n,) (z, metres);
    /// NaN rows where a pixel has no ray or a depth is not > 0.
    fn unproject<'py>(
        &self,
        py: Python<'py>,
        pixels: &Bound<'_, PyAny>,
        depth: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let px = columns(pixels, "pixels", 2)?;
        let px = px.as_array();
        let z = convert::vector(depth, "depth")?;
        if z.len() != px.nrows() {
            return Err(value_error(format!(
                "depth holds {} values for {} pixels",
                z.len(),
                px.nrows()
            )));
        }
        let mut out = Vec::with_capacity(px.nrows() * 3);
        for (r, &z) in px.rows().into_iter().zip(&z) {
            let p = self.inner.unproject(r[0], r[1], z);
            out.extend(p.map_or([f64::NAN; 3], |p| [p.x, p.y, p.z]));
        }
        PyArray1::from_vec(py, out).reshape([px.nrows(), 3])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "CameraModel(fx={}, fy={}, cx={}, cy={}, width={}, height={}, distortion={:?}, lens={:?}, codx={}, cody={}, metric_radius={})",
            c.fx, c.fy, c.cx, c.cy, c.width, c.height, c.distortion, c.lens.name(), c.centre[0], c.centre[1],
            if c.metric_radius.is_finite() { c.metric_radius.to_string() } else { "None".to_string() }
        )
    }
}

/// A float array of shape (n, `width`).
fn columns<'py>(obj: &Bound<'py, PyAny>, name: &str, width: usize) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let a = convert::array2(obj, name)?;
    if a.shape()[1] != width {
        return Err(value_error(format!(
            "{name} must have shape (n, {width}), got {:?}",
            a.shape()
        )));
    }
    Ok(a)
}

fn depth_array<'py>(depth: &Bound<'py, PyAny>, camera: &CameraModel) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let d = convert::array2(depth, "depth")?;
    if d.shape() != [camera.height, camera.width] {
        return Err(value_error(format!(
            "depth has shape ({}, {}) but the camera is {} x {} (it needs shape ({}, {}))",
            d.shape()[0],
            d.shape()[1],
            camera.width,
            camera.height,
            camera.height,
            camera.width
        )));
    }
    Ok(d)
}

/// Valid pixels of a float depth image (metres, NaN invalid) as (n, 3) points in the
/// surface frame.
#[pyfunction]
pub fn depth_to_points<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = camera)] camera: PyRef<'_, PyCameraModel>,
    surface_from_camera: &Bound<'_, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = depth_array(depth, &camera.inner)?;
    let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
    let flat: Vec<f64> = d.as_array().iter().cloned().collect();
    let cam = &camera.inner;
    let pts = py.detach(|| sensing::depth_to_points(&flat, cam, &pose))?;
    let n = pts.len();
    PyArray1::from_vec(py, pts.into_iter().flatten().collect()).reshape([n, 3])
}

/// (ElevationMap, measured mask) from a float depth image (metres, NaN invalid): the
/// median height of the points in each cell, holes filled from their neighbours.
#[pyfunction]
#[pyo3(signature = (depth, camera, surface_from_camera, resolution, origin, shape))]
pub fn depth_to_elevation<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = camera)] camera: PyRef<'_, PyCameraModel>,
    surface_from_camera: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = convert::resolution)] resolution: f64,
    #[pyo3(from_py_with = convert::origin)] origin: (f64, f64),
    #[pyo3(from_py_with = convert::shape)] shape: (i64, i64),
) -> PyResult<(PyElevationMap, Bound<'py, PyArray2<bool>>)> {
    let d = depth_array(depth, &camera.inner)?;
    let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
    let grid = geometry(resolution, origin, shape)?;
    let flat: Vec<f64> = d.as_array().iter().cloned().collect();
    let cam = &camera.inner;
    let (map, measured) = py.detach(|| -> crate::Result<_> {
        let pts = sensing::depth_to_points(&flat, cam, &pose)?;
        sensing::points_to_elevation(&pts, None, &grid)
    })?;
    let mask = PyArray1::from_vec(py, measured).reshape([grid.rows, grid.cols])?;
    Ok((PyElevationMap { inner: map }, mask))
}

/// (ElevationMap, measured mask) from (n, 3) points, binned as ``depth_to_elevation``
/// does: in the surface frame, or in the camera's if ``surface_from_camera`` is given.
#[pyfunction]
#[pyo3(signature = (points, resolution, origin, shape, surface_from_camera = None))]
pub fn points_to_elevation<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::resolution)] resolution: f64,
    #[pyo3(from_py_with = convert::origin)] origin: (f64, f64),
    #[pyo3(from_py_with = convert::shape)] shape: (i64, i64),
    surface_from_camera: Option<&Bound<'_, PyAny>>,
) -> PyResult<(PyElevationMap, Bound<'py, PyArray2<bool>>)> {
    let pts = convert::array2(points, "points")?;
    if pts.shape()[1] != 3 {
        return Err(value_error(format!(
            "points must have shape (n, 3), got {:?}",
            pts.shape()
        )));
    }
    let pose = surface_from_camera
        .filter(|p| !p.is_none())
        .map(|p| convert::pose(p, "surface_from_camera"))
        .transpose()?;
    let grid = geometry(resolution, origin, shape)?;
    let p: Vec<[f64; 3]> = pts.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let (map, measured) = py.detach(|| sensing::points_to_elevation(&p, pose.as_ref(), &grid))?;
    let mask = PyArray1::from_vec(py, measured).reshape([grid.rows, grid.cols])?;
    Ok((PyElevationMap { inner: map }, mask))
}

/// The grid of ``shape`` cells, checked by the core without allocating it.
fn geometry(resolution: f64, origin: (f64, f64), shape: (i64, i64)) -> PyResult<Geometry> {
    let (rows, cols) = match (usize::try_from(shape.0), usize::try_from(shape.1)) {
        (Ok(r), Ok(c)) if r > 0 && c > 0 => (r, c),
        _ => {
            return Err(value_error(format!(
                "shape must be two positive cell counts, got {shape:?}"
            )))
        }
    };
    Ok(Geometry::new(rows, cols, resolution, [origin.0, origin.1])?)
}

/// The depth image (height × width, metres, NaN invalid) a camera at
/// ``surface_from_camera`` sees of ``elevation_map``, with Gaussian noise ``sigma``,
/// quantised to ``quantum``, pixels dropped with probability ``dropout`` and where the
/// surface is seen more obliquely than ``max_incidence`` rad.
#[pyfunction]
#[pyo3(signature = (camera, surface_from_camera, elevation_map, sigma = DepthNoise::NONE.sigma, quantum = DepthNoise::NONE.quantum,
                    dropout = DepthNoise::NONE.dropout, max_incidence = DepthNoise::NONE.max_incidence, seed = DepthNoise::NONE.seed))]
#[allow(clippy::too_many_arguments)]
pub fn render_depth<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = camera)] camera: PyRef<'_, PyCameraModel>,
    surface_from_camera: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = sim::elevation_map)] elevation_map: PyRef<'_, PyElevationMap>,
    #[pyo3(from_py_with = convert::sigma)] sigma: f64,
    #[pyo3(from_py_with = convert::quantum)] quantum: f64,
    #[pyo3(from_py_with = convert::dropout)] dropout: f64,
    #[pyo3(from_py_with = convert::max_incidence)] max_incidence: f64,
    #[pyo3(from_py_with = convert::seed)] seed: u64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
    let noise = DepthNoise {
        sigma,
        quantum,
        dropout,
        max_incidence,
        seed,
    };
    let cam = &camera.inner;
    let map = &elevation_map.inner;
    let depth = py.detach(|| sensing::render_depth(cam, &pose, map, &noise))?;
    PyArray1::from_vec(py, depth).reshape([cam.height, cam.width])
}

/// The stations' scans of one wall merged on its grid (see ``rust/sensing/merge.rs``): each
/// scan is ``(depth, camera, pose)`` (a float depth image, metres, NaN invalid, with its
/// CameraModel) or ``(points, None, pose)`` ((n, 3) points in the camera's frame), with
/// ``pose`` the camera's on the wall (4x4 wall_from_camera); ``sigma`` and ``quantum``
/// the camera's depth noise. Returns (ElevationMap with the unseen cells filled from
/// their neighbours, heights with NaN unseen, scans used per cell (uint32), planes
/// (scans, 3) removed, spread, sigma), the grids of ``shape``.
#[pyfunction]
#[pyo3(signature = (scans, resolution, origin, shape, sigma, quantum, k = MergeParams::DEFAULT.k, reference = None,
                    iterations = MergeParams::DEFAULT.iterations, align = MergeParams::DEFAULT.align))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn merge_scans<'py>(
    py: Python<'py>,
    scans: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::resolution)] resolution: f64,
    #[pyo3(from_py_with = convert::origin)] origin: (f64, f64),
    #[pyo3(from_py_with = convert::shape)] shape: (i64, i64),
    #[pyo3(from_py_with = convert::sigma)] sigma: f64,
    #[pyo3(from_py_with = convert::quantum)] quantum: f64,
    #[pyo3(from_py_with = convert::k)] k: f64,
    reference: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = convert::iterations)] iterations: usize,
    #[pyo3(from_py_with = convert::align)] align: bool,
) -> PyResult<(
    PyElevationMap,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<u32>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    let refuse = || {
        type_error(format!(
            "scans must be a list of (depth, camera, pose) or (points, None, pose), got {}",
            convert::type_name(scans)
        ))
    };
    if scans.is_instance_of::<pyo3::types::PyString>() {
        return Err(refuse());
    }
    let items: Vec<Bound<'py, PyAny>> = scans.try_iter().map_err(|_| refuse())?.collect::<PyResult<_>>()?;
    let mut core = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let (data, cam, pose): (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>) =
            item.extract().map_err(|_| {
                type_error(format!(
                    "scans[{i}] must be (depth, camera, pose) or (points, None, pose)"
                ))
            })?;
        let seen = if cam.is_none() {
            let a = columns(&data, &format!("scans[{i}] points"), 3)?;
            Seen::Points(a.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
        } else {
            let cam = camera(&cam)?;
            let d = depth_array(&data, &cam.inner)?;
            Seen::Depth(d.as_array().iter().cloned().collect(), cam.inner.clone())
        };
        core.push(Scan {
            seen,
            wall_from_camera: convert::pose(&pose, &format!("scans[{i}] pose"))?,
        });
    }
    let reference = reference
        .filter(|r| !r.is_none())
        .map(|r| convert::count(r, "reference"))
        .transpose()?;
    let grid = geometry(resolution, origin, shape)?;
    let noise = DepthNoise {
        sigma,
        quantum,
        ..DepthNoise::NONE
    };
    let params = MergeParams {
        k,
        reference,
        iterations,
        align,
    };
    let (m, map) = py.detach(|| -> crate::Result<_> {
        let m = merge::merge(&core, &grid, &noise, &params)?;
        let map = m.elevation_map(&grid)?;
        Ok((m, map))
    })?;
    let on_grid = |v: Vec<f64>| PyArray1::from_vec(py, v).reshape([grid.rows, grid.cols]);
    let planes = m.planes.len();
    Ok((
        PyElevationMap { inner: map },
        on_grid(m.height)?,
        PyArray1::from_vec(py, m.count).reshape([grid.rows, grid.cols])?,
        PyArray1::from_vec(py, m.planes.into_iter().flatten().collect()).reshape([planes, 3])?,
        on_grid(m.spread)?,
        on_grid(m.sigma)?,
    ))
}
