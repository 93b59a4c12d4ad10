//! The simulated real world of [`crate::real::world`].

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::fields::Table;
use crate::python::convert;
use crate::python::fields;
use crate::python::sensing;
use crate::python::sensing::camera_error::PyCameraPlane;
use crate::python::sim::{self, PyElevationMap, PyLedger, PyMetrics, PyScene, PySweepResult};
use crate::real::fusion::Estimate;
use crate::real::world::{CameraErrors, World, WorldParams};
use crate::sensing::DepthNoise;
use crate::sim::Model;

/// The simulated real world: the simulator on the scene (with its own trowel) under the
/// world's own model, its draws keyed by the seed, seen by a camera with its own errors.
#[pyclass(name = "World", module = "plastr", subclass)]
pub struct PyWorld {
    inner: World,
    surface: String,
}

#[pymethods]
impl PyWorld {
    /// The world defaults to the preset ``surface`` (one of ``WORLD_PRESETS``); any
    /// setting given (not None) replaces its preset value: a field of ``Model`` but
    /// ``b`` (the scene's trowel is the world's), ``camera_tilt`` (``CameraErrors``,
    /// ``rust/real/world.rs``) or ``seed``.
    #[new]
    #[pyo3(signature = (scene, surface = "vertical".to_string(), **settings))]
    fn new(
        #[pyo3(from_py_with = sim::scene)] scene: PyRef<'_, PyScene>,
        #[pyo3(from_py_with = convert::surface)] surface: String,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let py = scene.py();
        // None: the preset's value
        let (model, camera) = (PyDict::new(py), PyDict::new(py));
        let mut params = WorldParams::for_surface(&surface)?;
        for (key, value) in settings.into_iter().flatten() {
            if value.is_none() {
                continue;
            }
            let name: String = key.extract()?;
            if name == "seed" {
                params.seed = convert::index(&value, "seed")?;
            } else if CameraErrors::fields().iter().any(|f| f.name == name) {
                camera.set_item(key, value)?;
            } else if name != "b" && Model::fields().iter().any(|f| f.name == name) {
                model.set_item(key, value)?;
            } else {
                return Err(crate::python::errors::type_error(format!(
                    "World() got an unexpected keyword argument '{name}'; its settings are the fields of Model but b, camera_tilt and seed"
                )));
            }
        }
        let none = PyTuple::empty(py);
        params.model = fields::with("World", params.model, &none, Some(&model))?;
        params.camera = fields::with("World", params.camera, &none, Some(&camera))?;
        Ok(Self {
            inner: World::new(&scene.inner, params)?,
            surface,
        })
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.inner.params().seed
    }

    #[getter]
    fn surface(&self) -> &str {
        &self.surface
    }

    /// A depth frame (height × width, metres, NaN invalid) of the wall as it is now, as
    /// ``render_depth`` with fresh noise per frame from the world's seed.
    #[pyo3(signature = (camera, surface_from_camera, sigma = DepthNoise::NONE.sigma, quantum = DepthNoise::NONE.quantum,
                        dropout = DepthNoise::NONE.dropout, max_incidence = DepthNoise::NONE.max_incidence))]
    #[allow(clippy::too_many_arguments)]
    fn render_depth<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = sensing::camera)] camera: PyRef<'_, sensing::PyCameraModel>,
        surface_from_camera: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::sigma)] sigma: f64,
        #[pyo3(from_py_with = convert::quantum)] quantum: f64,
        #[pyo3(from_py_with = convert::dropout)] dropout: f64,
        #[pyo3(from_py_with = convert::max_incidence)] max_incidence: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
        let noise = DepthNoise {
            sigma,
            quantum,
            dropout,
            max_incidence,
            seed: 0, // drawn by the world
        };
        let cam = &camera.inner;
        let w = &mut self.inner;
        let depth = py.detach(|| w.render_depth(cam, &pose, noise))?;
        PyArray1::from_vec(py, depth).reshape([cam.height, cam.width])
    }

    /// The error the camera's tilt puts on every map ingested with the nominal pose
    /// ``surface_from_camera`` (4 x 4): a plane, measured minus true, known exactly.
    fn camera_error(&self, surface_from_camera: &Bound<'_, PyAny>) -> PyResult<PyCameraPlane> {
        let pose = convert::pose(surface_from_camera, "surface_from_camera")?;
        Ok(self.inner.camera_error(&pose)?.into())
    }

    /// Executes a sweep in the world.
    fn sweep(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = convert::start)] start: [f64; 2],
        #[pyo3(from_py_with = convert::goal)] goal: [f64; 2],
    ) -> PyResult<PySweepResult> {
        let w = &mut self.inner;
        Ok(py.detach(|| w.sweep(start, goal))?.into())
    }

    /// The true state's metrics (against the target of the true initial state).
    fn metrics(&self) -> PyMetrics {
        self.inner.simulator().metrics().into()
    }

    fn ledger(&self) -> PyLedger {
        self.inner.simulator().ledger().into()
    }

    /// The true elevation map (a copy).
    fn elevation_map(&self) -> PyElevationMap {
        PyElevationMap {
            inner: self.inner.simulator().map().clone(),
        }
    }

    /// An operator adds ``volume`` m³ on the cells where ``mask`` (a bool array of the
    /// map's shape) is set and the wall is below the target, each cell's share its
    /// deficit's, off by ``TOP_UP_SPREAD``, as the world draws it. Returns the volume
    /// added.
    fn top_up(&mut self, mask: &Bound<'_, PyAny>, volume: f64) -> PyResult<f64> {
        let g = *self.inner.simulator().map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        Ok(self.inner.top_up(&flat, volume)?)
    }

    /// Empties the blade into the bucket: its load, m³ (recovered for reuse).
    fn empty_blade(&mut self) -> f64 {
        self.inner.empty_blade()
    }

    /// Of the spilled volume, what fell off the wall (fills that did not hold, what
    /// dropped at lift-off), m³.
    #[getter]
    fn lost(&self) -> f64 {
        self.inner.lost()
    }

    #[getter]
    fn spilled(&self) -> f64 {
        self.inner.simulator().spilled()
    }

    #[getter]
    fn target_height(&self) -> f64 {
        self.inner.simulator().target_height()
    }

    #[getter]
    fn sweep_count(&self) -> u64 {
        self.inner.simulator().sweep_count()
    }
}

/// Adds `World` with one attribute per field of its model and of `CameraErrors`.
pub fn add_world(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWorld>()?;
    let cls = m.py().get_type::<PyWorld>();
    fields::add_properties::<Model>(&cls, |obj| {
        Ok(obj.cast::<PyWorld>()?.try_borrow()?.inner.params().model)
    })?;
    fields::add_properties::<CameraErrors>(&cls, |obj| {
        Ok(obj.cast::<PyWorld>()?.try_borrow()?.inner.params().camera)
    })
}

fn camera_plane<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PyCameraPlane>> {
    convert::instance(obj, "by", "sensing.CameraPlane")
}

/// Measurement fusion for the closed loop (see ``rust/real/fusion.rs``): the planner's map as
/// a per-cell estimate with a variance. ``predict`` after each executed sweep (the
/// model's predicted map and the sweep's footprint), ``correct`` with each measurement.
#[pyclass(name = "Fusion", module = "plastr")]
pub struct PyFusion {
    inner: Estimate,
}

#[pymethods]
impl PyFusion {
    #[new]
    #[pyo3(signature = (first, camera_sigma, model_sigma, drift_sigma = 0.0))]
    fn new(
        #[pyo3(from_py_with = sim::elevation_map)] first: PyRef<'_, PyElevationMap>,
        #[pyo3(from_py_with = convert::camera_sigma)] camera_sigma: f64,
        #[pyo3(from_py_with = convert::model_sigma)] model_sigma: f64,
        #[pyo3(from_py_with = convert::drift_sigma)] drift_sigma: f64,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Estimate::new(&first.inner, camera_sigma, model_sigma, drift_sigma)?,
        })
    }

    fn predict(
        &mut self,
        #[pyo3(from_py_with = sim::elevation_map)] predicted: PyRef<'_, PyElevationMap>,
        footprint: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mask: Vec<bool> = convert::bool_grid(footprint, "footprint")?;
        Ok(self.inner.predict(&predicted.inner, &mask)?)
    }

    fn correct(
        &mut self,
        #[pyo3(from_py_with = sim::elevation_map)] measured: PyRef<'_, PyElevationMap>,
    ) -> PyResult<()> {
        Ok(self.inner.correct(&measured.inner)?)
    }

    /// Moves the estimate to maps corrected by ``by`` more (a ``CameraPlane``, measured
    /// minus true, of a camera ``camera_height`` m above the map: ``CameraPlane.correct``).
    #[pyo3(signature = (by, camera_height = 0.0))]
    fn shift(
        &mut self,
        #[pyo3(from_py_with = camera_plane)] by: PyRef<'_, PyCameraPlane>,
        #[pyo3(from_py_with = convert::camera_height)] camera_height: f64,
    ) -> PyResult<()> {
        Ok(self.inner.shift(&by.inner, camera_height)?)
    }

    /// The estimated map.
    fn estimate(&self) -> PyElevationMap {
        PyElevationMap {
            inner: self.inner.map().clone(),
        }
    }

    /// Per-cell variance, m², the map's shape.
    #[getter]
    fn variance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.inner.map();
        PyArray1::from_slice(py, self.inner.variance()).reshape([m.rows(), m.cols()])
    }
}
