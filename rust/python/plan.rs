//! The planners of [`crate::plan`]: `Sweep`, the baselines, `Pi2` and `Elites` (on
//! one base, `SamplingPlanner`) and the registry `by_name`, with their parameters'
//! defaults and checks taken from the core.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::convert;
use super::errors::value_error;
use super::fields;
use super::sim::{self, PySimulator};
use crate::plan::{self, ElitesConfig, Pi2Config, PlanReport, PlannerName, Sweep};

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
    fn name() -> String {
        PlannerName::Random.name()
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
    fn name() -> String {
        PlannerName::HighToLow.name()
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
    fn name() -> String {
        PlannerName::Strips.name()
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

/// What Pi2 and Elites share: planning on worker threads without the GIL, the last
/// plan's report, the reset between episodes and whether the wall is finished.
#[pyclass(name = "SamplingPlanner", module = "plastr", subclass)]
pub struct PySampling {
    inner: Box<dyn plan::Planner>,
}

#[pymethods]
impl PySampling {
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

    /// Whether nothing is left to do on the simulator's state, so an episode can end
    /// early: for ``plastr``, every cell of the work area at the target; Pi2 never
    /// says so (the paper runs a fixed number of actions).
    fn finished(&self, #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'_, PySimulator>) -> bool {
        self.inner.finished(sim.core())
    }

    /// Forgets the last plan (Pi2's warm start), as at the start of a new episode.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The last plan's optimised horizon, iterations and cost history (None before
    /// the first plan).
    #[getter]
    fn last_plan(&self) -> Option<PyPlanReport> {
        self.inner.report().map(PyPlanReport::from)
    }

    /// The planner name: ``plastr-greedy``, ``plastr-strips``, ``plastr-random`` (Pi2's
    /// Table II configurations), ``plastr`` or ``plastr-no-<mechanism>`` (Elites).
    #[getter]
    fn name(&self) -> String {
        self.inner.name()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }
}

/// The base holding `planner`, for a subclass's constructor.
fn sampling(planner: impl plan::Planner + 'static) -> PySampling {
    PySampling {
        inner: Box::new(planner),
    }
}

/// A copy of the keywords a constructor got (empty for none), for it to take its own
/// keywords out of before the table's.
fn keywords<'py>(py: Python<'py>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    match kwargs {
        Some(k) => k.copy(),
        None => Ok(PyDict::new(py)),
    }
}

/// Takes keyword `key` out of `kwargs`, converted by `convert`; `None`: not given.
fn take<T>(
    kwargs: &Bound<'_, PyDict>,
    key: &str,
    convert: fn(&Bound<'_, PyAny>) -> PyResult<T>,
) -> PyResult<Option<T>> {
    match kwargs.get_item(key)? {
        Some(v) => {
            kwargs.del_item(key)?;
            convert(&v).map(Some)
        }
        None => Ok(None),
    }
}

/// Adds Pi2 and Elites to `m`, each with one read-only property per field of its
/// table and a signature of the table's keywords, then its own.
pub fn add_sampling(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let none = py.None().into_bound(py);
    m.add_class::<PyPi2>()?;
    let cls = py.get_type::<PyPi2>();
    fields::add_properties::<Pi2Config>(&cls, |obj| Ok(obj.cast::<PyPi2>()?.try_borrow()?.config))?;
    let own = [("threads", none.clone()), ("preset", none.clone())];
    cls.setattr(
        "__signature__",
        fields::signature_with::<Pi2Config>(py, "KEYWORD_ONLY", &own)?,
    )?;
    m.add_class::<PyElites>()?;
    let cls = py.get_type::<PyElites>();
    fields::add_properties::<ElitesConfig>(&cls, |obj| Ok(obj.cast::<PyElites>()?.try_borrow()?.config))?;
    let own = [("threads", none), ("off", PyTuple::empty(py).into_any())];
    cls.setattr(
        "__signature__",
        fields::signature_with::<ElitesConfig>(py, "KEYWORD_ONLY", &own)?,
    )?;
    Ok(())
}

/// The paper's PLASTR (Algorithm 2): receding-horizon PI² over simulator rollouts.
///
/// ``preset`` is a Table II configuration ('random', the default; 'greedy'; 'strips')
/// that sets ``init`` ("random" or "strips") and ``horizon`` N unless they are given;
/// ``samples`` K, ``sigma`` (metres), ``beta_v`` (per cm³), ``beta_d`` (per metre) as in
/// Table II, ``sensitivity`` STOMP's h, ``sections`` those of the Strips
/// initialisation. ``threads`` defaults to the ``PLASTR_THREADS`` environment variable,
/// else the number of cores; the plan is the same for any thread count. The
/// optimisation stops when the noiseless cost changes by less than ``tolerance``
/// (relative) ``patience`` times in a row, or after ``max_iterations``. Every keyword is
/// keyword-only; the settings, their defaults and checks are the core's table
/// (``repr(Pi2())`` shows them all).
#[pyclass(name = "Pi2", module = "plastr", extends = PySampling, subclass)]
pub struct PyPi2 {
    config: Pi2Config,
}

#[pymethods]
impl PyPi2 {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<PyClassInitializer<Self>> {
        let kwargs = keywords(py, kwargs)?;
        let threads = take(&kwargs, "threads", convert::threads)?.flatten();
        let base = match take(&kwargs, "preset", convert::preset)?.flatten() {
            Some(name) => Pi2Config::preset(&name)?,
            None => Pi2Config::default(),
        };
        // init=None or horizon=None: the preset's, as before the table
        for key in ["init", "horizon"] {
            if kwargs.get_item(key)?.is_some_and(|v| v.is_none()) {
                kwargs.del_item(key)?;
            }
        }
        let config = fields::with("Pi2", base, &PyTuple::empty(py), Some(&kwargs))?;
        let planner = plan::Pi2::new(config, plan::threads(threads)?)?;
        Ok(PyClassInitializer::from(sampling(planner)).add_subclass(Self { config }))
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let (py, me) = (slf.py(), slf.borrow());
        let class = slf.get_type().name()?.to_string();
        let threads = me.as_super().threads().into_pyobject(py)?.into_any();
        fields::repr_with(py, &class, &me.config, &[("threads", threads)])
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
/// ``threads`` as for :class:`Pi2`; the plan is the same for any thread count.
/// ``finished(sim)`` says when the wall is at the target everywhere.
#[pyclass(name = "Elites", module = "plastr", extends = PySampling)]
pub struct PyElites {
    config: ElitesConfig,
}

#[pymethods]
impl PyElites {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<PyClassInitializer<Self>> {
        let kwargs = keywords(py, kwargs)?;
        let threads = take(&kwargs, "threads", convert::threads)?.flatten();
        let mut mechanisms = plan::Mechanisms::default();
        for name in take(&kwargs, "off", convert::off)?.unwrap_or_default() {
            mechanisms.set(&name, false)?;
        }
        let base = ElitesConfig {
            mechanisms,
            ..ElitesConfig::default()
        };
        let config = fields::with("Elites", base, &PyTuple::empty(py), Some(&kwargs))?;
        let planner = plan::Elites::new(config, plan::threads(threads)?)?;
        Ok(PyClassInitializer::from(sampling(planner)).add_subclass(Self { config }))
    }

    /// The mechanisms switched off.
    #[getter]
    fn off(&self) -> Vec<&'static str> {
        self.config.mechanisms.off()
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let (py, me) = (slf.py(), slf.borrow());
        let class = slf.get_type().name()?.to_string();
        let threads = me.as_super().threads().into_pyobject(py)?.into_any();
        let off = me.config.mechanisms.off().into_pyobject(py)?.into_any();
        fields::repr_with(py, &class, &me.config, &[("threads", threads), ("off", off)])
    }
}

/// A planner name, parsed by the core: what it names and what it takes.
#[pyclass(name = "PlannerName", module = "plastr", frozen)]
pub struct PyPlannerName {
    inner: PlannerName,
}

#[pymethods]
impl PyPlannerName {
    #[new]
    fn new(#[pyo3(from_py_with = convert::name)] name: String) -> PyResult<Self> {
        Ok(Self {
            inner: PlannerName::parse(&name)?,
        })
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name()
    }
    /// A PLASTR planner: the paper's (Pi2) or the project's (Elites).
    #[getter]
    fn is_plastr(&self) -> bool {
        self.inner.is_plastr()
    }
    #[getter]
    fn takes_seed(&self) -> bool {
        self.inner.takes_seed()
    }
    #[getter]
    fn takes_threads(&self) -> bool {
        self.inner.takes_threads()
    }
    /// Made for the paper's loop (``Loop.plain()``): the baselines and PLASTR's
    /// presets; the project's planner runs in its own.
    #[getter]
    fn paper_loop(&self) -> bool {
        self.inner.paper_loop()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("PlannerName({:?})", self.inner.name())
    }
}

/// The planner ``name`` names (``plastr.PLANNERS``, or ``plastr-no-<mechanism>``...),
/// with ``seed`` and ``threads`` where it takes them (None: its default) and
/// ``settings`` for its constructor.
#[pyfunction]
#[pyo3(signature = (name, seed = None, threads = None, **settings))]
pub fn by_name<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = convert::name)] name: String,
    seed: Option<Bound<'py, PyAny>>,
    threads: Option<Bound<'py, PyAny>>,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let parsed = PlannerName::parse(&name)?;
    let kwargs = PyDict::new(py);
    let (class, from_name) = match &parsed {
        PlannerName::Random => (py.get_type::<PyRandom>(), None),
        PlannerName::HighToLow => (py.get_type::<PyHighToLow>(), None),
        PlannerName::Strips => (py.get_type::<PyStrips>(), None),
        PlannerName::Pi2(p) => (
            py.get_type::<PyPi2>(),
            Some(("preset", p.into_pyobject(py)?.into_any())),
        ),
        PlannerName::Elites(m) => (py.get_type::<PyElites>(), Some(("off", m.off().into_pyobject(py)?))),
    };
    if let Some((key, value)) = from_name {
        if settings.is_some_and(|s| s.contains(key).unwrap_or(false)) {
            return Err(value_error(format!(
                "{key} is set by the planner name '{name}', not by a keyword"
            )));
        }
        kwargs.set_item(key, value)?;
    }
    if let Some(s) = settings {
        kwargs.update(s.as_mapping())?;
    }
    if let Some(seed) = seed.filter(|v| !v.is_none() && parsed.takes_seed()) {
        kwargs.set_item("seed", seed)?;
    }
    if let Some(threads) = threads.filter(|v| !v.is_none() && parsed.takes_threads()) {
        kwargs.set_item("threads", threads)?;
    }
    class.call((), Some(&kwargs))
}
