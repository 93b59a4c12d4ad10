//! The planners of [`crate::plan`]: `Sweep`, the baselines and `Plastr`, with their
//! parameters' defaults and checks taken from the core.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::convert;
use super::errors::value_error;
use super::sim::{self, PySimulator};
use crate::plan::{self, ElitesConfig, Init, Pi2Config, PlanReport, Sweep};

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
#[pyclass(name = "Random", module = "plastr", frozen, subclass)]
pub struct PyRandom {
    inner: plan::Random,
}

#[pymethods]
impl PyRandom {
    #[new]
    #[pyo3(signature = (seed = plan::Random::default().seed))]
    fn new(#[pyo3(from_py_with = convert::seed)] seed: u64) -> Self {
        Self {
            inner: plan::Random { seed },
        }
    }

    #[classattr]
    fn name() -> &'static str {
        "random"
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed.
    fn plan(&self, #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>) -> PySweep {
        wrap(self.inner.plan(sim.core()))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (u64,))> {
        Ok((slf.get_type().into_any(), (slf.get().inner.seed,)))
    }

    fn __repr__(&self) -> String {
        format!("Random(seed={})", self.inner.seed)
    }
}

/// High-to-low baseline: highest to lowest cell, ``extension`` metres added at each
/// end, clipped to the work area.
#[pyclass(name = "HighToLow", module = "plastr", frozen, subclass)]
pub struct PyHighToLow {
    inner: plan::HighToLow,
}

#[pymethods]
impl PyHighToLow {
    #[new]
    #[pyo3(signature = (extension = plan::HighToLow::default().extension()))]
    fn new(#[pyo3(from_py_with = convert::extension)] extension: f64) -> PyResult<Self> {
        Ok(Self {
            inner: plan::HighToLow::new(extension)?,
        })
    }

    #[classattr]
    fn name() -> &'static str {
        "high-to-low"
    }

    #[getter]
    fn extension(&self) -> f64 {
        self.inner.extension()
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed.
    fn plan(&self, #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>) -> PySweep {
        wrap(self.inner.plan(sim.core()))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (f64,))> {
        Ok((slf.get_type().into_any(), (slf.get().inner.extension(),)))
    }

    fn __repr__(&self) -> String {
        format!("HighToLow(extension={:?})", self.inner.extension())
    }
}

/// Strips baseline: alternate collect / lay sweeps along ``sections`` vertical
/// sections, the phase from the simulator's sweep count.
#[pyclass(name = "Strips", module = "plastr", frozen, subclass)]
pub struct PyStrips {
    inner: plan::Strips,
}

#[pymethods]
impl PyStrips {
    #[new]
    #[pyo3(signature = (sections = plan::Strips::default().sections()))]
    fn new(#[pyo3(from_py_with = convert::sections)] sections: usize) -> PyResult<Self> {
        Ok(Self {
            inner: plan::Strips::new(sections)?,
        })
    }

    #[classattr]
    fn name() -> &'static str {
        "strips"
    }

    #[getter]
    fn sections(&self) -> usize {
        self.inner.sections()
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed.
    fn plan(&self, #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>) -> PySweep {
        wrap(self.inner.plan(sim.core()))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (usize,))> {
        Ok((slf.get_type().into_any(), (slf.get().inner.sections(),)))
    }

    fn __repr__(&self) -> String {
        format!("Strips(sections={})", self.inner.sections())
    }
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

/// Runs `plan` without the GIL, asking Python for signals between iterations: Ctrl-C
/// stops it and raises KeyboardInterrupt.
fn interruptible(
    py: Python<'_>,
    plan: impl Send + FnOnce(&mut dyn FnMut() -> bool) -> Option<Sweep>,
) -> PyResult<PySweep> {
    let mut interrupt: Option<PyErr> = None;
    let result = py.detach(|| {
        plan(&mut || {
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

/// PLASTR (Algorithm 2): receding-horizon PI² over simulator rollouts.
///
/// ``preset`` is a Table II configuration ('random', the default; 'greedy'; 'strips')
/// that sets ``init`` ("random" or "strips") and ``horizon`` N unless they are given;
/// ``samples`` K, ``sigma`` (metres), ``beta_v`` (per cm³), ``beta_d`` (per metre) as in
/// Table II, ``sensitivity`` STOMP's h, ``sections`` those of the Strips
/// initialisation. ``threads`` defaults to the ``PLASTR_THREADS`` environment variable,
/// else the number of cores; the plan is the same for any thread count. The
/// optimisation stops when the noiseless cost changes by less than ``tolerance``
/// (relative) ``patience`` times in a row, or after ``max_iterations``. The defaults
/// are the core's (``repr(Plastr())`` shows them).
#[pyclass(name = "Plastr", module = "plastr")]
pub struct PyPlastr {
    inner: plan::Plastr,
}

#[pymethods]
impl PyPlastr {
    #[new]
    #[pyo3(signature = (init = None, horizon = None, samples = Pi2Config::default().samples,
                        sigma = Pi2Config::default().sigma, beta_v = Pi2Config::default().beta_v,
                        beta_d = Pi2Config::default().beta_d, seed = Pi2Config::default().seed, threads = None,
                        tolerance = Pi2Config::default().tolerance, patience = Pi2Config::default().patience,
                        max_iterations = Pi2Config::default().max_iterations,
                        sensitivity = Pi2Config::default().sensitivity,
                        sections = Pi2Config::default().strips.sections(), preset = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = convert::init)] init: Option<String>,
        #[pyo3(from_py_with = convert::horizon)] horizon: Option<usize>,
        #[pyo3(from_py_with = convert::samples)] samples: usize,
        #[pyo3(from_py_with = convert::sigma)] sigma: f64,
        #[pyo3(from_py_with = convert::beta_v)] beta_v: f64,
        #[pyo3(from_py_with = convert::beta_d)] beta_d: f64,
        #[pyo3(from_py_with = convert::seed)] seed: u64,
        #[pyo3(from_py_with = convert::threads)] threads: Option<usize>,
        #[pyo3(from_py_with = convert::tolerance)] tolerance: f64,
        #[pyo3(from_py_with = convert::patience)] patience: usize,
        #[pyo3(from_py_with = convert::max_iterations)] max_iterations: usize,
        #[pyo3(from_py_with = convert::sensitivity)] sensitivity: f64,
        #[pyo3(from_py_with = convert::sections)] sections: usize,
        #[pyo3(from_py_with = convert::preset)] preset: Option<String>,
    ) -> PyResult<Self> {
        let base = match preset {
            Some(name) => Pi2Config::preset(&name)?,
            None => Pi2Config::default(),
        };
        let config = Pi2Config {
            init: match init {
                Some(name) => Init::from_name(&name)?,
                None => base.init,
            },
            horizon: horizon.unwrap_or(base.horizon),
            samples,
            sigma,
            beta_v,
            beta_d,
            sensitivity,
            tolerance,
            patience,
            max_iterations,
            strips: plan::Strips::new(sections)?,
            seed,
        };
        Ok(Self {
            inner: plan::Plastr::new(config, plan::threads(threads)?)?,
        })
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed. Releases the
    /// GIL; Ctrl-C stops it between iterations.
    fn plan(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    ) -> PyResult<PySweep> {
        let (planner, core) = (&mut self.inner, sim.core());
        interruptible(py, |stop| planner.plan_with(core, stop))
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
    fn name(&self) -> String {
        format!("plastr-{}", self.inner.config().preset_name())
    }

    #[getter]
    fn init(&self) -> &'static str {
        self.inner.config().init.name()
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

/// The project's own planner, ``plastr``: an elite search over the same simulator and
/// the same cost as PLASTR (terminal Σ|G − T| plus β_V·ΔV + β_d·d), the planner to pick.
///
/// Each plan evaluates a first population of ``samples`` plans (sweeps the state
/// suggests, then random sweeps), keeps the ``elites`` cheapest,
/// and for ``iterations`` samples ``children`` around them with noise ``sigma``
/// (metres) that shrinks by ``anneal`` each iteration, then refines the best by a
/// pattern search. ``horizon`` sweeps are planned ahead; the first is executed.
/// ``off`` names mechanisms to switch off for an ablation (``ELITE_MECHANISMS``).
/// ``threads`` as for :class:`Plastr`; the plan is the same for any thread count.
#[pyclass(name = "Elites", module = "plastr")]
pub struct PyElites {
    inner: plan::Elites,
}

#[pymethods]
impl PyElites {
    #[new]
    #[pyo3(signature = (horizon = ElitesConfig::default().horizon, samples = ElitesConfig::default().samples,
                        children = ElitesConfig::default().children, elites = ElitesConfig::default().elites,
                        iterations = ElitesConfig::default().iterations, sigma = ElitesConfig::default().sigma,
                        anneal = ElitesConfig::default().anneal, beta_v = ElitesConfig::default().beta_v,
                        beta_d = ElitesConfig::default().beta_d, seed = ElitesConfig::default().seed,
                        threads = None, off = Vec::new()))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = convert::count_horizon)] horizon: usize,
        #[pyo3(from_py_with = convert::samples)] samples: usize,
        #[pyo3(from_py_with = convert::children)] children: usize,
        #[pyo3(from_py_with = convert::elites)] elites: usize,
        #[pyo3(from_py_with = convert::iterations)] iterations: usize,
        #[pyo3(from_py_with = convert::sigma)] sigma: f64,
        #[pyo3(from_py_with = convert::anneal)] anneal: f64,
        #[pyo3(from_py_with = convert::beta_v)] beta_v: f64,
        #[pyo3(from_py_with = convert::beta_d)] beta_d: f64,
        #[pyo3(from_py_with = convert::seed)] seed: u64,
        #[pyo3(from_py_with = convert::threads)] threads: Option<usize>,
        #[pyo3(from_py_with = convert::off)] off: Vec<String>,
    ) -> PyResult<Self> {
        let mut mechanisms = plan::Mechanisms::default();
        for name in &off {
            mechanisms.set(name, false)?;
        }
        let config = ElitesConfig {
            horizon,
            samples,
            children,
            elites,
            iterations,
            sigma,
            anneal,
            beta_v,
            beta_d,
            mechanisms,
            seed,
        };
        Ok(Self {
            inner: plan::Elites::new(config, plan::threads(threads)?)?,
        })
    }

    /// The next sweep for the simulator's state; ``sim`` is not changed. Releases the
    /// GIL; Ctrl-C stops it between iterations.
    fn plan(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>,
    ) -> PyResult<PySweep> {
        let (planner, core) = (&mut self.inner, sim.core());
        interruptible(py, |stop| planner.plan_with(core, stop))
    }

    /// Forgets the last plan's report, as at the start of a new episode.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The last plan's best horizon, iterations and best cost after each (None before
    /// the first plan).
    #[getter]
    fn last_plan(&self) -> Option<PyPlanReport> {
        self.inner.report().map(PyPlanReport::from)
    }

    /// 'plastr', with the mechanisms switched off after it ('plastr-no-refine').
    #[getter]
    fn name(&self) -> String {
        self.inner.config().mechanisms.planner_name()
    }

    #[getter]
    fn horizon(&self) -> usize {
        self.inner.config().horizon
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.config().seed
    }
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }
    /// The mechanisms switched off.
    #[getter]
    fn off(&self) -> Vec<&'static str> {
        self.inner.config().mechanisms.off()
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Elites(horizon={}, samples={}, children={}, elites={}, iterations={}, sigma={}, anneal={}, \
             beta_v={}, beta_d={}, seed={}, threads={}, off={:?})",
            c.horizon,
            c.samples,
            c.children,
            c.elites,
            c.iterations,
            c.sigma,
            c.anneal,
            c.beta_v,
            c.beta_d,
            c.seed,
            self.inner.threads(),
            c.mechanisms.off()
        )
    }
}

/// The mechanisms a planner name switches off: ``[]`` for 'plastr', ``["refine"]``
/// for 'plastr-no-refine'; ``None`` for the names of other planners.
#[pyfunction]
pub fn elites_off(#[pyo3(from_py_with = convert::name)] name: String) -> PyResult<Option<Vec<&'static str>>> {
    plan::Mechanisms::from_planner_name(&name)
        .transpose()
        .map(|m| m.map(|m| m.off()))
        .map_err(Into::into)
}
