//! The simulator's Python classes (`ElevationMap`, `Trowel`, `Scene`, `Simulator` and its
//! results), each a thin shell over a [`crate::sim`] type, and their argument converters.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::convert;
use super::errors::value_error;
use super::fields::field_methods;
use crate::{ElevationMap, Ledger, Metrics, Model, Scene, Simulator, SweepResult, Trowel, DEFAULT_NU};

/// Sweeps run between two checks for Ctrl-C in a batch.
const SIGNAL_CHECK_EVERY: usize = 64;

fn fmt4(a: [f64; 4]) -> String {
    format!("({}, {}, {}, {})", a[0], a[1], a[2], a[3])
}

/// `from_py_with` converters for this module's classes, each naming the argument.
pub fn simulator<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PySimulator>> {
    convert::instance(obj, "sim", "Simulator")
}

pub fn elevation_map<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PyElevationMap>> {
    convert::instance(obj, "elevation_map", "ElevationMap")
}

pub fn sweep_result<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PySweepResult>> {
    convert::instance(obj, "result", "SweepResult")
}

pub fn scene<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, PyScene>> {
    convert::instance(obj, "scene", "Scene")
}

pub fn model<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Option<PyRef<'py, PyModel>>> {
    if obj.is_none() {
        return Ok(None);
    }
    convert::instance(obj, "model", "Model").map(Some)
}

pub fn scene_bound<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyScene>> {
    obj.cast::<PyScene>().cloned().map_err(|_| {
        super::errors::type_error(format!("scene must be a plastr.Scene, got {}", convert::type_name(obj)))
    })
}

// ---------------------------------------------------------------- ElevationMap

/// Plaster thickness above the bare surface, metres, on a regular grid.
///
/// ``data`` is 2-D with rows along y; cell (r, c) has its centre at
/// ``origin + ((c + 0.5) * resolution, (r + 0.5) * resolution)``.
#[pyclass(name = "ElevationMap", module = "plastr", frozen)]
#[derive(Clone)]
pub struct PyElevationMap {
    pub inner: ElevationMap,
}

fn map_to_numpy<'py>(py: Python<'py>, map: &ElevationMap) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_slice(py, map.data()).reshape([map.rows(), map.cols()])
}

#[pymethods]
impl PyElevationMap {
    #[new]
    #[pyo3(signature = (data, resolution = 0.003, origin = (0.0, 0.0)))]
    fn new(
        data: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::resolution)] resolution: f64,
        #[pyo3(from_py_with = convert::origin)] origin: (f64, f64),
    ) -> PyResult<Self> {
        let arr = convert::array2(data, "data")?;
        let view = arr.as_array();
        let (rows, cols) = view.dim();
        let values: Vec<f64> = view.iter().copied().collect();
        Ok(Self {
            inner: ElevationMap::new(rows, cols, values, resolution, [origin.0, origin.1])?,
        })
    }

    /// A copy of the thickness values, shape (rows, cols), metres.
    #[getter]
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        map_to_numpy(py, &self.inner)
    }

    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.rows(), self.inner.cols())
    }

    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution()
    }

    #[getter]
    fn origin(&self) -> (f64, f64) {
        let [x, y] = self.inner.origin();
        (x, y)
    }

    /// (x0, y0, x1, y1) covered by the cells, metres.
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        let [a, b, c, d] = self.inner.geometry().extent();
        (a, b, c, d)
    }

    /// Plaster volume over the whole map, m³.
    fn volume(&self) -> f64 {
        self.inner.volume()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let args = (me.data(py)?, me.resolution(), me.origin()).into_pyobject(py)?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self) -> String {
        let [x, y] = self.inner.origin();
        format!(
            "ElevationMap(shape=({}, {}), resolution={}, origin=({x}, {y}))",
            self.inner.rows(),
            self.inner.cols(),
            self.inner.resolution()
        )
    }
}

// ---------------------------------------------------------------- Model

/// What the simulator assumes about trowel and plaster beyond the scene's trowel, the
/// parameters ``plastr.calibration.fit`` fits. The defaults are Algorithm 1 exactly;
/// each field's attribute says what it does (``rust/sim/model.rs`` declares them).
#[pyclass(name = "Model", module = "plastr", frozen)]
#[derive(Clone)]
pub struct PyModel {
    pub inner: Model,
}

field_methods!(PyModel(Model) as "Model" {
    /// True for the default: Algorithm 1 with the scene's trowel.
    #[getter]
    fn is_nominal(&self) -> bool {
        self.inner == Model::default()
    }

    /// True when it draws per cell (``fill_failure``, ``edge_failure``,
    /// ``finish_spread``, ``burr``): the project's planner then rolls each candidate out
    /// under several draws (``draws``), and the world plays them out.
    #[getter]
    fn is_random(&self) -> bool {
        self.inner.is_random()
    }
});

// ---------------------------------------------------------------- Trowel

/// A plastering trowel; lengths in metres, angles in radians. Each field's attribute
/// says what it is (``rust/sim/trowel.rs`` declares them with their defaults: the
/// paper's 0.28 m × 0.12 m blade with 16 bins).
#[pyclass(name = "Trowel", module = "plastr", frozen)]
#[derive(Clone)]
pub struct PyTrowel {
    pub inner: Trowel,
}

field_methods!(PyTrowel(Trowel) as "Trowel" {
    /// w / n_bins, metres.
    #[getter]
    fn bin_width(&self) -> f64 {
        self.inner.bin_width()
    }

    /// Smallest pitch whose blade top clears ``excess`` (metres above the edge) plus
    /// the clearance, clamped to [pitch_min, pitch_max].
    fn pitch_for(&self, #[pyo3(from_py_with = convert::excess)] excess: f64) -> PyResult<f64> {
        crate::error::finite("excess", excess)?;
        Ok(self.inner.pitch_for(excess))
    }

    /// τ_acc of eq. 1 at ``pitch`` (radians), m³.
    fn tau_acc(&self, #[pyo3(from_py_with = convert::pitch)] pitch: f64) -> PyResult<f64> {
        crate::error::finite("pitch", pitch)?;
        Ok(self.inner.tau_acc(pitch))
    }

    /// τ_dep of eq. 2 at ``pitch`` (radians), m³ per bin.
    fn tau_dep(&self, #[pyo3(from_py_with = convert::pitch)] pitch: f64) -> PyResult<f64> {
        crate::error::finite("pitch", pitch)?;
        Ok(self.inner.tau_dep(pitch))
    }
});

// ---------------------------------------------------------------- Scene

/// A scene: initial elevation map, work area (x0, y0, x1, y1) in the map frame (the
/// whole map when None), trowel, and ν of eq. 3 in m³.
#[pyclass(name = "Scene", module = "plastr", frozen, subclass)]
pub struct PyScene {
    pub inner: Scene,
    map: Py<PyElevationMap>,
    trowel: Py<PyTrowel>,
}

#[pymethods]
impl PyScene {
    #[new]
    #[pyo3(signature = (elevation_map, work_area = None, trowel = None, nu = DEFAULT_NU))]
    fn new(
        py: Python<'_>,
        elevation_map: Bound<'_, PyElevationMap>,
        #[pyo3(from_py_with = convert::work_area)] work_area: Option<[f64; 4]>,
        trowel: Option<Bound<'_, PyTrowel>>,
        #[pyo3(from_py_with = convert::nu)] nu: f64,
    ) -> PyResult<Self> {
        let trowel = match trowel {
            Some(t) => t.unbind(),
            None => Py::new(
                py,
                PyTrowel {
                    inner: Trowel::default(),
                },
            )?,
        };
        let inner = Scene::new(elevation_map.get().inner.clone(), work_area, trowel.get().inner, nu)?;
        Ok(Self {
            inner,
            map: elevation_map.unbind(),
            trowel,
        })
    }

    #[getter]
    fn elevation_map(&self, py: Python<'_>) -> Py<PyElevationMap> {
        self.map.clone_ref(py)
    }

    /// (x0, y0, x1, y1), metres, map frame.
    #[getter]
    fn work_area(&self) -> (f64, f64, f64, f64) {
        let [a, b, c, d] = self.inner.work_area.bounds;
        (a, b, c, d)
    }

    #[getter]
    fn trowel(&self, py: Python<'_>) -> Py<PyTrowel> {
        self.trowel.clone_ref(py)
    }

    #[getter]
    fn nu(&self) -> f64 {
        self.inner.nu
    }

    /// z_target = mean elevation over the work area − ν / A (eq. 3), metres.
    #[getter]
    fn target_height(&self) -> f64 {
        self.inner.target_height()
    }

    /// Number of cells in the work area (those whose centres lie inside it).
    #[getter]
    fn work_cells(&self) -> usize {
        self.inner.work_area.cells.count()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let args = (
            me.map.clone_ref(py),
            me.work_area(),
            me.trowel.clone_ref(py),
            me.inner.nu,
        )
            .into_pyobject(py)?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({}, work_area={}, nu={})",
            self.map.get().__repr__(),
            fmt4(self.inner.work_area.bounds),
            self.inner.nu
        )
    }
}

// ---------------------------------------------------------------- results

/// What one sweep did. Lengths in metres, angles in radians, volumes in m³.
#[pyclass(name = "SweepResult", module = "plastr", frozen, get_all)]
pub struct PySweepResult {
    start: (f64, f64),
    goal: (f64, f64),
    length: f64,
    pitch: f64,
    tau_acc: f64,
    tau_dep: f64,
    steps: u64,
    cells: usize,
    scraped: f64,
    deposited: f64,
    spilled: f64,
    fell_off: f64,
    lifted_off: f64,
    edge_spilled: f64,
}

impl From<SweepResult> for PySweepResult {
    fn from(r: SweepResult) -> Self {
        Self {
            start: (r.start[0], r.start[1]),
            goal: (r.goal[0], r.goal[1]),
            length: r.length,
            pitch: r.pitch,
            tau_acc: r.tau_acc,
            tau_dep: r.tau_dep,
            steps: r.steps,
            cells: r.cells,
            scraped: r.scraped,
            deposited: r.deposited,
            spilled: r.spilled,
            fell_off: r.fell_off,
            lifted_off: r.lifted_off,
            edge_spilled: r.edge_spilled,
        }
    }
}

impl PySweepResult {
    /// The core's result again (what the bindings hand back to the core).
    pub fn core(&self) -> SweepResult {
        SweepResult {
            start: [self.start.0, self.start.1],
            goal: [self.goal.0, self.goal.1],
            length: self.length,
            pitch: self.pitch,
            tau_acc: self.tau_acc,
            tau_dep: self.tau_dep,
            steps: self.steps,
            cells: self.cells,
            scraped: self.scraped,
            deposited: self.deposited,
            spilled: self.spilled,
            fell_off: self.fell_off,
            lifted_off: self.lifted_off,
            edge_spilled: self.edge_spilled,
        }
    }
}

#[pymethods]
impl PySweepResult {
    fn __repr__(&self) -> String {
        format!(
            "SweepResult(start={:?}, goal={:?}, length={:.4}, pitch={:.4}, scraped={:.3e}, deposited={:.3e}, spilled={:.3e})",
            self.start, self.goal, self.length, self.pitch, self.scraped, self.deposited, self.spilled
        )
    }
}

/// The paper's metrics over the work area (RMSE in metres).
#[pyclass(name = "Metrics", module = "plastr", frozen, get_all)]
pub struct PyMetrics {
    completed_area: f64,
    v_norm: f64,
    rmse: f64,
    trowel_distance: f64,
}

impl From<Metrics> for PyMetrics {
    fn from(m: Metrics) -> Self {
        Self {
            completed_area: m.completed_area,
            v_norm: m.v_norm,
            rmse: m.rmse,
            trowel_distance: m.trowel_distance,
        }
    }
}

#[pymethods]
impl PyMetrics {
    /// The metrics as a dict (RMSE in metres).
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("completed_area", self.completed_area)?;
        d.set_item("v_norm", self.v_norm)?;
        d.set_item("rmse", self.rmse)?;
        d.set_item("trowel_distance", self.trowel_distance)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Metrics(completed_area={:.4}, v_norm={:.4}, rmse={:.3} mm, trowel_distance={:.3} m)",
            self.completed_area,
            self.v_norm,
            self.rmse * 1e3,
            self.trowel_distance
        )
    }
}

/// Where the plaster is, m³: grid + buffer + spilled = total, conserved by every sweep.
#[pyclass(name = "Ledger", module = "plastr", frozen, get_all)]
pub struct PyLedger {
    grid: f64,
    buffer: f64,
    spilled: f64,
    total: f64,
}

impl From<Ledger> for PyLedger {
    fn from(l: Ledger) -> Self {
        Self {
            grid: l.grid,
            buffer: l.buffer,
            spilled: l.spilled,
            total: l.total,
        }
    }
}

#[pymethods]
impl PyLedger {
    fn __repr__(&self) -> String {
        format!(
            "Ledger(grid={:.6e}, buffer={:.6e}, spilled={:.6e}, total={:.6e})",
            self.grid, self.buffer, self.spilled, self.total
        )
    }
}

// ---------------------------------------------------------------- Simulator

/// The trowelling simulator (Algorithm 1) at a scene's initial state.
///
/// ``step`` is the edge step ds in metres (default: the map resolution).
#[pyclass(name = "Simulator", module = "plastr")]
pub struct PySimulator {
    inner: Simulator,
    scene: Py<PyScene>,
}

impl PySimulator {
    pub fn core(&self) -> &Simulator {
        &self.inner
    }
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (scene, step = None, model = None))]
    fn new(
        #[pyo3(from_py_with = scene_bound)] scene: Bound<'_, PyScene>,
        #[pyo3(from_py_with = convert::step)] step: Option<f64>,
        #[pyo3(from_py_with = self::model)] model: Option<PyRef<'_, PyModel>>,
    ) -> PyResult<Self> {
        let core = &scene.get().inner;
        let model = model.map_or_else(Model::default, |m| m.inner);
        let inner = Simulator::with_model(core, step.unwrap_or(core.map.resolution()), model)?;
        Ok(Self {
            inner,
            scene: scene.unbind(),
        })
    }

    /// Replaces the grid with a measured ``ElevationMap`` of the same shape,
    /// resolution and origin (closing the loop with a camera); the trowel buffer (unless
    /// ``buffer`` gives its bins, m³, which no camera sees), the target and the counters
    /// stay, so the ledger's total moves by what the world did that the model did not
    /// predict.
    #[pyo3(signature = (elevation_map, buffer = None))]
    fn observe(
        &mut self,
        #[pyo3(from_py_with = elevation_map)] elevation_map: PyRef<'_, PyElevationMap>,
        #[pyo3(from_py_with = convert::opt_buffer)] buffer: Option<Vec<f64>>,
    ) -> PyResult<()> {
        Ok(self.inner.observe(&elevation_map.inner, buffer.as_deref())?)
    }

    /// Sweeps the trailing edge's centre from ``start`` to ``goal`` ((x, y), metres,
    /// map frame). Cells off the map are skipped; a zero-length sweep changes nothing.
    fn sweep(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = convert::start)] start: [f64; 2],
        #[pyo3(from_py_with = convert::goal)] goal: [f64; 2],
    ) -> PyResult<PySweepResult> {
        let sim = &mut self.inner;
        Ok(py.detach(|| sim.sweep(start, goal))?.into())
    }

    /// The pitch (rad) the sweep from ``start`` to ``goal`` would take now, without
    /// running it.
    fn pitch_for(
        &self,
        #[pyo3(from_py_with = convert::start)] start: [f64; 2],
        #[pyo3(from_py_with = convert::goal)] goal: [f64; 2],
    ) -> PyResult<f64> {
        Ok(self.inner.pitch_for(start, goal)?)
    }

    /// The cells of the work area (their centres inside it), as a boolean grid the
    /// shape of ``elevation``: the cells the metrics count.
    #[getter]
    fn work_cells<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let map = self.inner.map();
        let mut mask = vec![false; map.data().len()];
        for (_, row) in self.inner.work_area().cells.rows(map.geometry()) {
            mask[row].fill(true);
        }
        PyArray1::from_vec(py, mask).reshape([map.rows(), map.cols()])
    }

    /// The cells the sweep from ``start`` to ``goal`` would sweep over, as a boolean
    /// grid the shape of ``elevation``, without running it (the swept cells of the
    /// paper's Table I).
    fn footprint<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = convert::start)] start: [f64; 2],
        #[pyo3(from_py_with = convert::goal)] goal: [f64; 2],
    ) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let mask = self.inner.footprint(start, goal)?;
        let map = self.inner.map();
        PyArray1::from_vec(py, mask).reshape([map.rows(), map.cols()])
    }

    /// Runs many sweeps, rows (x_start, y_start, x_goal, y_goal) of an (n, 4) array,
    /// without the GIL. All rows are checked before the first runs; Ctrl-C stops
    /// between sweeps, leaving the sweeps done so far applied (see ``sweep_count``).
    fn sweeps(&mut self, py: Python<'_>, sweeps: &Bound<'_, PyAny>) -> PyResult<Vec<PySweepResult>> {
        let todo = convert::sweeps(sweeps)?;
        for (i, (a, b)) in todo.iter().enumerate() {
            Simulator::check_sweep(*a, *b).map_err(|e| value_error(format!("sweep {i}: {e}")))?;
        }
        let mut out = Vec::with_capacity(todo.len());
        for chunk in todo.chunks(SIGNAL_CHECK_EVERY) {
            let sim = &mut self.inner;
            let done = py.detach(|| {
                chunk
                    .iter()
                    .map(|(a, b)| sim.sweep(*a, *b))
                    .collect::<Result<Vec<_>, _>>()
            })?;
            out.extend(done.into_iter().map(PySweepResult::from));
            py.check_signals()?;
        }
        Ok(out)
    }

    /// A copy of the current elevation grid, shape (rows, cols), metres.
    #[getter]
    fn elevation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        map_to_numpy(py, self.inner.map())
    }

    /// The current elevation as an ElevationMap (a copy).
    fn elevation_map(&self) -> PyElevationMap {
        PyElevationMap {
            inner: self.inner.map().clone(),
        }
    }

    /// Bin volumes of the trowel's accumulation buffer, m³ (a copy).
    #[getter]
    fn buffer<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.buffer())
    }

    /// Volume spilled (lost off the trowel) so far, m³.
    #[getter]
    fn spilled(&self) -> f64 {
        self.inner.spilled()
    }

    /// Height of the target plane the trowel moves in, metres.
    #[getter]
    fn target_height(&self) -> f64 {
        self.inner.target_height()
    }

    /// Where the planners plan and the metrics measure, (x0, y0, x1, y1) in the map
    /// frame: the scene's, or as set (one station's reach on a whole wall: the target
    /// plane stays the scene's, so the stations' seams meet).
    #[getter]
    fn work_area(&self) -> (f64, f64, f64, f64) {
        let [a, b, c, d] = self.inner.work_area().bounds;
        (a, b, c, d)
    }

    #[setter(work_area)]
    fn set_work_area(&mut self, bounds: (f64, f64, f64, f64)) -> PyResult<()> {
        Ok(self.inner.set_work_area([bounds.0, bounds.1, bounds.2, bounds.3])?)
    }

    #[getter]
    fn scene(&self, py: Python<'_>) -> Py<PyScene> {
        self.scene.clone_ref(py)
    }

    /// The model the simulator runs under (``Model()``: Algorithm 1); settable, for a
    /// closed loop that recalibrates.
    #[getter]
    fn model(&self) -> PyModel {
        PyModel {
            inner: *self.inner.model(),
        }
    }

    #[setter(model)]
    fn set_model(&mut self, #[pyo3(from_py_with = self::model)] model: Option<PyRef<'_, PyModel>>) -> PyResult<()> {
        let model = model.map_or_else(Model::default, |m| m.inner);
        Ok(self.inner.set_model(model)?)
    }

    /// The key of the model's per-cell draws (a whole number), or None (the default):
    /// each sweep takes their expectation. With a key the sweeps draw from its streams,
    /// each sweep's keyed by (key, sweeps so far) and each cell's by its index, as the
    /// simulated world with that seed does.
    #[getter]
    fn draws(&self) -> Option<u64> {
        self.inner.draws()
    }

    #[setter(draws)]
    fn set_draws(&mut self, key: &Bound<'_, PyAny>) -> PyResult<()> {
        let key = if key.is_none() {
            None
        } else {
            Some(convert::index(key, "draws")?)
        };
        self.inner.set_draws(key);
        Ok(())
    }

    /// The paper's terminal cost φ = Σ |G − T|·ρ² over the work area, m³.
    fn deviation(&self) -> f64 {
        self.inner.deviation()
    }

    /// The project's terminal cost over the work area, m³: Σ of each cell's expected
    /// deviation beyond ``tolerance`` (m) under an error N(0, ``sigma``²) (m) · ρ²
    /// (``Elites``' ``finish_tolerance``, ``finish_sigma``; both 0: :meth:`deviation`).
    #[pyo3(signature = (tolerance, sigma = 0.0))]
    fn finish_cost(&self, tolerance: f64, sigma: f64) -> PyResult<f64> {
        for (name, v) in [("tolerance", tolerance), ("sigma", sigma)] {
            if !(0.0..=0.1).contains(&v) {
                return Err(value_error(format!("{name} must lie in 0..0.1 m, got {v}")));
            }
        }
        Ok(crate::plan::Finish { tolerance, sigma }.over(&self.inner))
    }

    #[getter]
    fn step(&self) -> f64 {
        self.inner.step()
    }

    /// Sum of all sweep lengths so far, metres.
    #[getter]
    fn trowel_distance(&self) -> f64 {
        self.inner.trowel_distance()
    }

    #[getter]
    fn sweep_count(&self) -> u64 {
        self.inner.sweep_count()
    }

    /// Completed area, V_norm, RMSE (metres) and trowel distance, over the work area.
    fn metrics(&self) -> PyMetrics {
        self.inner.metrics().into()
    }

    /// The metrics over the cells where ``mask`` (a bool array of the map's shape) is
    /// set, instead of the work area: a seam band, a station's interior; V_norm against
    /// the scene's map.
    fn metrics_in(&self, mask: &Bound<'_, PyAny>) -> PyResult<PyMetrics> {
        let g = self.inner.map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        Ok(self.inner.metrics_in(&flat)?.into())
    }

    /// Plaster volume on the cells where ``mask`` (a bool array of the map's shape) is
    /// set, m³.
    fn volume_in(&self, mask: &Bound<'_, PyAny>) -> PyResult<f64> {
        let g = self.inner.map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        Ok(self.inner.volume_in(&flat)?)
    }

    /// Plaster below and above the band ``tolerance`` m either side of the target plane
    /// (default 0: the plane) on the cells where ``mask`` (a bool array of the map's
    /// shape) is set, m³: what filling the cells under it to its lower edge takes and
    /// what scraping those over it to its upper edge gives.
    #[pyo3(signature = (mask, tolerance = 0.0))]
    fn balance_in(&self, mask: &Bound<'_, PyAny>, tolerance: f64) -> PyResult<(f64, f64)> {
        let g = self.inner.map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        let b = self.inner.balance_in(&flat, tolerance)?;
        Ok((b.below, b.above))
    }

    /// An operator's top-up: ``volume`` m³ on the cells where ``mask`` is set and the
    /// grid is below the target, each cell's share its deficit's, off by ``spread``
    /// (default ``TOP_UP_SPREAD``) as drawn from ``seed``. Returns the volume added;
    /// the ledger's total rises by it.
    #[pyo3(signature = (mask, volume, spread = crate::sim::TOP_UP_SPREAD, seed = 0))]
    fn top_up(&mut self, mask: &Bound<'_, PyAny>, volume: f64, spread: f64, seed: u64) -> PyResult<f64> {
        let g = *self.inner.map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        Ok(self
            .inner
            .top_up(&flat, volume, spread, &mut crate::rng::Rng::new(seed))?)
    }

    /// Whether the blade is due for the bucket, the one rule the robot loop and the
    /// wall's simulation share: it holds ``MIN_RECOVERY`` or more, and the cells where
    /// ``mask`` (a bool array of the map's shape) is set hold their loss allowance
    /// (``LOSS_ALLOWANCE`` × their area) over what their low cells lack without it.
    fn empties_blade(&self, mask: &Bound<'_, PyAny>) -> PyResult<bool> {
        let g = self.inner.map().geometry();
        let flat = convert::bool_grid_of(mask, "mask", g.rows, g.cols)?;
        Ok(self.inner.empties_blade(&flat)?)
    }

    /// Empties the blade into the bucket: its load, m³, which leaves the ledger
    /// (recovered for reuse, not lost).
    fn empty_blade(&mut self) -> f64 {
        self.inner.empty_blade()
    }

    /// Volume on the grid, in the buffer and spilled, m³.
    fn ledger(&self) -> PyLedger {
        self.inner.ledger().into()
    }

    /// An independent copy of the simulator's full state.
    fn copy(&self, py: Python<'_>) -> Self {
        Self {
            inner: self.inner.clone(),
            scene: self.scene.clone_ref(py),
        }
    }

    fn __copy__(&self, py: Python<'_>) -> Self {
        self.copy(py)
    }

    fn __deepcopy__(&self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> Self {
        self.copy(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator(sweeps={}, trowel_distance={:.3} m, work_area={})",
            self.inner.sweep_count(),
            self.inner.trowel_distance(),
            fmt4(self.inner.work_area().bounds)
        )
    }
}

/// What trowelling ``area`` m² of wall may lose, m³: ``LOSS_ALLOWANCE`` × the area (a
/// region's share of eq. 3's ν, which its target plane sets aside).
#[pyfunction]
pub fn loss_allowance(area: f64) -> PyResult<f64> {
    Ok(crate::sim::loss_allowance(area)?)
}
