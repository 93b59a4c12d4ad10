//! The simulated real world of [`crate::world`].

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use super::convert;
use super::sensing;
use super::sim::{self, PyElevationMap, PyLedger, PyMetrics, PyScene, PySweepResult};
use crate::fusion::Estimate;
use crate::sensing::DepthNoise;
use crate::world::{World, WorldParams};

/// The simulated real world: the simulator on the scene (with its own trowel) with
/// lateral spill at the trowel's edges, plus deposits that fail to adhere and a rough
/// finish.
#[pyclass(name = "World", module = "plastr", subclass)]
pub struct PyWorld {
    inner: World,
    surface: String,
}

#[pymethods]
impl PyWorld {
    /// The effects default to those of ``surface`` ("vertical" or "horizontal"); any
    /// given one replaces its preset value.
    #[new]
    #[pyo3(signature = (scene, surface = "vertical".to_string(), edge_spill = None, adhesion_failure = None,
                        residue = None, smear = None, roughness = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = sim::scene)] scene: PyRef<'_, PyScene>,
        #[pyo3(from_py_with = convert::surface)] surface: String,
        #[pyo3(from_py_with = convert::edge_spill)] edge_spill: Option<f64>,
        #[pyo3(from_py_with = convert::adhesion_failure)] adhesion_failure: Option<f64>,
        #[pyo3(from_py_with = convert::residue)] residue: Option<f64>,
        #[pyo3(from_py_with = convert::smear)] smear: Option<f64>,
        #[pyo3(from_py_with = convert::roughness)] roughness: Option<f64>,
        #[pyo3(from_py_with = convert::seed)] seed: u64,
    ) -> PyResult<Self> {
        let p = WorldParams::for_surface(&surface)?;
        let params = WorldParams {
            edge_spill: edge_spill.unwrap_or(p.edge_spill),
            adhesion_failure: adhesion_failure.unwrap_or(p.adhesion_failure),
            residue: residue.unwrap_or(p.residue),
            smear: smear.unwrap_or(p.smear),
            roughness: roughness.unwrap_or(p.roughness),
            seed,
        };
        Ok(Self {
            inner: World::new(&scene.inner, params)?,
            surface,
        })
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

    /// Volume that fell off the wall (failed adhesion), m³.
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
    fn seed(&self) -> u64 {
        self.inner.params().seed
    }

    #[getter]
    fn sweep_count(&self) -> u64 {
        self.inner.simulator().sweep_count()
    }

    #[getter]
    fn edge_spill(&self) -> f64 {
        self.inner.params().edge_spill
    }

    #[getter]
    fn adhesion_failure(&self) -> f64 {
        self.inner.params().adhesion_failure
    }

    #[getter]
    fn residue(&self) -> f64 {
        self.inner.params().residue
    }

    #[getter]
    fn smear(&self) -> f64 {
        self.inner.params().smear
    }

    #[getter]
    fn roughness(&self) -> f64 {
        self.inner.params().roughness
    }
}

/// Measurement fusion for the closed loop (see ``rust/fusion.rs``): the planner's map as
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
