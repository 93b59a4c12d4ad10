//! The simulated real world of [`crate::world`].

use pyo3::prelude::*;

use super::convert;
use super::sim::{self, PyElevationMap, PyLedger, PyMetrics, PyScene, PySweepResult};
use crate::world::{World, WorldParams};

/// The simulated real world: Algorithm 1 on the scene (with its own trowel) plus
/// lateral spill at the trowel's edges and deposits that fail to adhere.
#[pyclass(name = "World", module = "plastr", subclass)]
pub struct PyWorld {
    inner: World,
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (scene, edge_spill = 0.15, adhesion_failure = 0.1, seed = 0))]
    fn new(
        #[pyo3(from_py_with = sim::scene)] scene: PyRef<'_, PyScene>,
        #[pyo3(from_py_with = convert::edge_spill)] edge_spill: f64,
        #[pyo3(from_py_with = convert::adhesion_failure)] adhesion_failure: f64,
        #[pyo3(from_py_with = convert::seed)] seed: u64,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: World::new(
                &scene.inner,
                WorldParams {
                    edge_spill,
                    adhesion_failure,
                    seed,
                },
            )?,
        })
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
        self.inner.simulator().tool_height()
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
}
