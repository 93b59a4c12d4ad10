//! Planner bindings: `Sweep`, the heuristic functions and `Plastr`.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::convert;
use super::errors::value_error;
use super::sim::{self, PySimulator};
use crate::plan::{self, Init, Pi2Config, PlanReport, Sweep};

/// A planned sweep: the trailing edge's centre from ``start`` to ``goal`` ((x, y),
/// metres, map frame).
#[pyclass(name = "Sweep", module = "plastr", frozen)]
#[derive(Clone)]
pub struct PySweep {
    pub inner: Sweep,
}

#[pymethods]
impl PySweep {
    #[new]
    fn new(
        #[pyo3(from_py_with = convert::start)] start: [f64; 2],
        #[pyo3(from_py_with = convert::goal)] goal: [f64; 2],
    ) -> PyResult<Self> {
        crate::Simulator::check_sweep(start, goal)?;
        Ok(Self {
            inner: Sweep::new(start, goal),
        })
    }

    #[getter]
    fn start(&self) -> (f64, f64) {
        (self.inner.start[0], self.inner.start[1])
    }

    #[getter]
    fn goal(&self) -> (f64, f64) {
        (self.inner.goal[0], self.inner.goal[1])
    }

    /// Metres.
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// (x_start, y_start, x_goal, y_goal).
    fn as_tuple(&self) -> (f64, f64, f64, f64) {
        let s = &self.inner;
        (s.start[0], s.start[1], s.goal[0], s.goal[1])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let me = slf.get();
        let args = (me.start(), me.goal()).into_pyobject(slf.py())?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Sweep(start=({:.4}, {:.4}), goal=({:.4}, {:.4}))",
            s.start[0], s.start[1], s.goal[0], s.goal[1]
        )
    }
}

fn wrap(s: Sweep) -> PySweep {
    PySweep { inner: s }
}

/// Random baseline: start and goal uniform in the work area, from the stream of
/// (seed, the simulator's sweep count).
#[pyfunction]
pub fn random_sweep(
    #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    seed: &Bound<'_, PyAny>,
) -> PyResult<PySweep> {
    let seed = convert::index(seed, "seed")?;
    let sim = sim.core();
    Ok(wrap(plan::random_sweep(sim, &[seed, sim.sweep_count()])))
}

/// High-to-low baseline: highest to lowest cell, ``extension`` metres added at each
/// end, clipped to the work area.
#[pyfunction]
pub fn high_to_low(
    #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    #[pyo3(from_py_with = convert::extension)] extension: f64,
) -> PyResult<PySweep> {
    if !(extension.is_finite() && extension >= 0.0) {
        return Err(value_error(format!(
            "extension must be a finite length >= 0, got {extension:?}"
        )));
    }
    Ok(wrap(plan::high_to_low(sim.core(), extension)))
}

/// Strips baseline over ``sections`` vertical sections (phase from the sweep count).
#[pyfunction]
pub fn strips(
    #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    #[pyo3(from_py_with = convert::sections)] sections: i64,
) -> PyResult<PySweep> {
    if sections < 1 {
        return Err(value_error(format!("sections must be at least 1, got {sections}")));
    }
    Ok(wrap(plan::strips(sim.core(), sections as usize, None)))
}

/// What PLASTR's last plan did: the optimised horizon, iterations and cost history.
#[pyclass(name = "PlanReport", module = "plastr", frozen, get_all)]
pub struct PyPlanReport {
    horizon: Vec<PySweep>,
    iterations: usize,
    costs: Vec<f64>,
    best_cost: f64,
}

impl From<&PlanReport> for PyPlanReport {
    fn from(r: &PlanReport) -> Self {
        Self {
            horizon: r.horizon.iter().map(|s| wrap(*s)).collect(),
            iterations: r.iterations,
            costs: r.costs.clone(),
            best_cost: r.best_cost,
        }
    }
}

#[pymethods]
impl PyPlanReport {
    fn __repr__(&self) -> String {
        format!(
            "PlanReport(horizon={} sweeps, iterations={}, best_cost={:.3})",
            self.horizon.len(),
            self.iterations,
            self.best_cost
        )
    }
}

/// More worker threads than this is a mistake (each has a scratch simulator).
const MAX_THREADS: i64 = 1024;

fn threads_from(threads: Option<i64>) -> PyResult<usize> {
    let n = match threads {
        Some(n) => n,
        None => match std::env::var("PLASTR_THREADS") {
            Ok(v) => v
                .trim()
                .parse::<i64>()
                .map_err(|_| value_error(format!("PLASTR_THREADS must be a positive integer, got {v:?}")))?,
            Err(_) => std::thread::available_parallelism().map_or(1, |n| n.get() as i64),
        },
    };
    if !(1..=MAX_THREADS).contains(&n) {
        return Err(value_error(format!("threads must lie in 1..={MAX_THREADS}, got {n}")));
    }
    Ok(n as usize)
}

/// PLASTR (Algorithm 2): receding-horizon PI² over simulator rollouts.
///
/// ``init`` is "random" or "strips"; ``horizon`` N, ``samples`` K, ``sigma`` (metres),
/// ``beta_v`` (per cm³), ``beta_d`` (per metre) as in Table II. ``threads`` defaults to
/// the ``PLASTR_THREADS`` environment variable, else the number of cores; the plan is
/// the same for any thread count. The optimisation stops when the noiseless cost
/// changes by less than ``tolerance`` (relative) ``patience`` times in a row, or after
/// ``max_iterations``.
#[pyclass(name = "Plastr", module = "plastr")]
pub struct PyPlastr {
    inner: plan::Plastr,
}

#[pymethods]
impl PyPlastr {
    #[new]
    #[pyo3(signature = (init = "random".to_string(), horizon = 5, samples = 25, sigma = 0.1, beta_v = 2.0, beta_d = 2.0,
                        seed = None, threads = None, tolerance = 1e-3, patience = 3, max_iterations = 30,
                        h = 10.0, sections = 20),
            text_signature = "(init='random', horizon=5, samples=25, sigma=0.1, beta_v=2.0, beta_d=2.0, seed=None, threads=None, tolerance=0.001, patience=3, max_iterations=30, h=10.0, sections=20)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = convert::init)] init: String,
        #[pyo3(from_py_with = convert::horizon)] horizon: i64,
        #[pyo3(from_py_with = convert::samples)] samples: i64,
        #[pyo3(from_py_with = convert::sigma)] sigma: f64,
        #[pyo3(from_py_with = convert::beta_v)] beta_v: f64,
        #[pyo3(from_py_with = convert::beta_d)] beta_d: f64,
        seed: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = convert::threads)] threads: Option<i64>,
        #[pyo3(from_py_with = convert::tolerance)] tolerance: f64,
        #[pyo3(from_py_with = convert::patience)] patience: i64,
        #[pyo3(from_py_with = convert::max_iterations)] max_iterations: i64,
        #[pyo3(from_py_with = convert::h)] h: f64,
        #[pyo3(from_py_with = convert::sections)] sections: i64,
    ) -> PyResult<Self> {
        let init = match init.as_str() {
            "random" => Init::Random,
            "strips" => Init::Strips,
            other => return Err(value_error(format!("init must be 'random' or 'strips', got {other:?}"))),
        };
        let count = |name: &str, v: i64| {
            usize::try_from(v)
                .ok()
                .filter(|&v| v >= 1)
                .ok_or_else(|| value_error(format!("{name} must be at least 1, got {v}")))
        };
        let config = Pi2Config {
            init,
            horizon: count("horizon", horizon)?,
            samples: count("samples", samples)?,
            sigma,
            beta_v,
            beta_d,
            h,
            tolerance,
            patience: count("patience", patience)?,
            max_iterations: count("max_iterations", max_iterations)?,
            sections: count("sections", sections)?,
            seed: match seed {
                Some(s) => convert::index(s, "seed")?,
                None => 0,
            },
        };
        Ok(Self {
            inner: plan::Plastr::new(config, threads_from(threads)?)?,
        })
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed. Releases the
    /// GIL; Ctrl-C stops it between iterations.
    fn plan(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    ) -> PyResult<PySweep> {
        let core = sim.core();
        let mut interrupt: Option<PyErr> = None;
        let planner = &mut self.inner;
        let result = py.detach(|| {
            planner.plan_with(core, &mut || {
                Python::attach(|py| match py.check_signals() {
                    Ok(()) => false,
                    Err(e) => {
                        interrupt = Some(e);
                        true
                    }
                })
            })
        });
        match (result, interrupt) {
            (Some(s), _) => Ok(wrap(s)),
            (None, Some(e)) => Err(e),
            (None, None) => Err(value_error("planning stopped")),
        }
    }

    /// Forgets the warm start, as at the start of a new episode.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The last plan's optimised horizon, iterations and cost history (None before
    /// the first plan).
    #[getter]
    fn last_plan(&self) -> Option<PyPlanReport> {
        self.inner.report().map(PyPlanReport::from)
    }

    /// The Table II name: plastr-greedy (strips init, N = 1), plastr-strips, plastr-random.
    #[getter]
    fn name(&self) -> &'static str {
        let c = self.inner.config();
        match (c.init, c.horizon) {
            (Init::Strips, 1) => "plastr-greedy",
            (Init::Strips, _) => "plastr-strips",
            (Init::Random, _) => "plastr-random",
        }
    }

    #[getter]
    fn init(&self) -> &'static str {
        match self.inner.config().init {
            Init::Random => "random",
            Init::Strips => "strips",
        }
    }
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.config().horizon
    }
    #[getter]
    fn samples(&self) -> usize {
        self.inner.config().samples
    }
    #[getter]
    fn sigma(&self) -> f64 {
        self.inner.config().sigma
    }
    #[getter]
    fn beta_v(&self) -> f64 {
        self.inner.config().beta_v
    }
    #[getter]
    fn beta_d(&self) -> f64 {
        self.inner.config().beta_d
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.config().seed
    }
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Plastr(init={:?}, horizon={}, samples={}, sigma={}, beta_v={}, beta_d={}, seed={}, threads={})",
            self.init(),
            c.horizon,
            c.samples,
            c.sigma,
            c.beta_v,
            c.beta_d,
            c.seed,
            self.inner.threads()
        )
    }
}
