//! The trowelling simulator (paper section II, Algorithm 1) and its volume ledger.
//!
//! State: the elevation grid, the trowel's accumulation buffer (one volume per bin, m³,
//! kept from sweep to sweep) and the volume spilled so far. A sweep moves the trailing
//! edge in the target plane (the target height) from start to goal; per cell, in step
//! order (see [`crate::sim::raster`]), with d = elevation − target height:
//!
//! * d > 0: the cell is scraped to the target height; the volume goes into the cell's bin
//!   while the buffer total is below τ_acc, else it is spilled (lost).
//! * d < 0: if the cell's bin holds at least τ_dep + |d|·ρ², the cell is filled to the
//!   target height from that bin; otherwise nothing happens.
//!
//! After every step the bins are smoothed with 0.25·[1 2 1], ends reflected, which
//! conserves volume. Grid + buffer + spilled volume is therefore constant.
//!
//! A [`Model`] other than the default adds the effects of its fields (a scale on τ_acc,
//! residue, imperfect and gradual deposition, lateral edge spill after the sweep); what falls off the wall or
//! the map counts as spilled, so the ledger still balances.

use crate::error::{count_within, finite, positive, within, Error, Result};
use crate::sim::active::{ActiveCells, LinesMut};
use crate::sim::grid::{ElevationMap, WorkArea};
use crate::sim::metrics::{self, Metrics};
use crate::sim::model::Model;
use crate::sim::raster::{CellVisitor, Rasterizer, Run, RunVisitor, SweptRect};
use crate::sim::scene::Scene;
use crate::sim::trowel::Trowel;

/// Told of every cell a sweep changes, in order, with its old and new elevation: the
/// planner keeps undo logs and incremental costs this way instead of copying or
/// rescanning the grid. (Under the default model a changed cell always ends at the
/// target height; under others a cell may change twice in one sweep.)
pub trait CellObserver {
    fn changed(&mut self, index: usize, old: f64, new: f64);
}

impl CellObserver for () {
    #[inline(always)]
    fn changed(&mut self, _: usize, _: f64, _: f64) {}
}

/// Passes changes on and keeps the scraped ones, for the edge spill after the sweep.
struct KeepScraped<'o, O> {
    inner: &'o mut O,
    scraped: &'o mut Vec<(usize, f64, f64)>,
}

impl<O: CellObserver> CellObserver for KeepScraped<'_, O> {
    #[inline(always)]
    fn changed(&mut self, index: usize, old: f64, new: f64) {
        if new < old {
            self.scraped.push((index, old, new));
        }
        self.inner.changed(index, old, new);
    }
}

/// The small part of the state (everything but the grid), to undo a rollout with.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    buffer: Vec<f64>,
    spilled: f64,
    distance: f64,
    sweeps: u64,
}

/// Longer sweeps are refused: they can only be unit mistakes.
pub const MAX_SWEEP_LENGTH: f64 = 1e6;

/// What one sweep did. Volumes in m³.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepResult {
    pub start: [f64; 2],
    pub goal: [f64; 2],
    /// Path length, metres (the whole path, also where it runs off the map).
    pub length: f64,
    /// Pitch α for the whole sweep, radians.
    pub pitch: f64,
    pub tau_acc: f64,
    pub tau_dep: f64,
    /// Edge steps of length ds (ceil(length / ds); 0 for a zero-length sweep).
    pub steps: u64,
    /// Map cells in the swept rectangle.
    pub cells: usize,
    /// Volume taken off the grid (including what was then spilled).
    pub scraped: f64,
    /// Volume laid onto the grid from the buffer (what holds of it, under a model with
    /// imperfect deposition).
    pub deposited: f64,
    /// Volume lost: the part of `scraped` that did not fit in the buffer, and under a
    /// model other than the default, fill that fell off and edge spill off the map.
    pub spilled: f64,
}

/// Where the volume is: grid + buffer + spilled = total, conserved by every sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ledger {
    pub grid: f64,
    pub buffer: f64,
    pub spilled: f64,
    pub total: f64,
}

#[derive(Debug, Clone)]
pub struct Simulator {
    map: ElevationMap,
    work: WorkArea,
    /// The scene's trowel with the model's b.
    trowel: Trowel,
    /// The scene trowel's b, for a model without one.
    scene_b: f64,
    model: Model,
    target_height: f64,
    step: f64,
    /// Σ G_0 · ρ² over the work area, for V_norm.
    initial_volume: f64,
    buffer: Vec<f64>,
    spilled: f64,
    distance: f64,
    sweeps: u64,
    /// After this many smoothing steps in a row the buffer is uniform to 1e-18.
    uniform_after: u64,
    raster: Rasterizer,
    /// Scratch: the cells a sweep scraped, for the model's edge spill.
    scraped: Vec<(usize, f64, f64)>,
    /// The cells off the target height: the only ones a sweep can change.
    active: ActiveCells,
    /// Every sweep through the reference walk (see [`Simulator::use_reference_walk`]).
    reference: bool,
}

/// A sweep that touches fewer than this share of its cells off the plane goes through
/// the walk of those cells ([`Raster::walk_active`]); denser ones through the walk of
/// every cell, which costs less per cell where nearly all of them need the update.
const SPARSE_SHARE: f64 = 0.5;

impl Simulator {
    /// A simulator at the scene's initial state, edge steps of one cell (ds = ρ).
    pub fn new(scene: &Scene) -> Self {
        Self::with_step(scene, scene.map.resolution()).expect("ds = resolution is always valid")
    }

    /// As [`Simulator::new`] with edge steps of `step` metres, within [ρ/16, 16·ρ]
    /// (finer steps only multiply the work, coarser ones skip the per-step smoothing).
    pub fn with_step(scene: &Scene, step: f64) -> Result<Self> {
        Self::with_model(scene, step, Model::default())
    }

    /// As [`Simulator::with_step`] under `model` instead of Algorithm 1 alone.
    pub fn with_model(scene: &Scene, step: f64, model: Model) -> Result<Self> {
        model.validate()?;
        let rho = scene.map.resolution();
        positive("step", step)?;
        if step < rho / 16.0 || step > 16.0 * rho {
            return Err(Error::OutOfRange {
                name: "step",
                value: step,
                min: rho / 16.0,
                max: 16.0 * rho,
            });
        }
        let bins = scene.trowel.bins;
        let slowest = (std::f64::consts::PI / (2.0 * bins as f64)).cos().powi(2);
        let uniform_after = if bins < 2 {
            0
        } else {
            (1e-18f64.ln() / slowest.ln()).ceil() as u64
        };
        let trowel = Trowel {
            b: model.b.unwrap_or(scene.trowel.b),
            ..scene.trowel
        };
        trowel.validate()?;
        Ok(Self {
            map: scene.map.clone(),
            work: scene.work_area,
            trowel,
            scene_b: scene.trowel.b,
            model,
            target_height: scene.target_height(),
            step,
            initial_volume: scene.map.volume_in(&scene.work_area.cells),
            buffer: vec![0.0; bins],
            spilled: 0.0,
            distance: 0.0,
            sweeps: 0,
            uniform_after,
            raster: Rasterizer::new(),
            scraped: Vec::new(),
            active: ActiveCells::new(scene.map.geometry()),
            reference: false,
        })
    }

    /// Replaces the grid with a measurement of the same geometry (closing the loop
    /// with a camera): the buffer, target, counters and initial volume stay. The
    /// ledger's total moves by what the world did that the model did not predict.
    pub fn observe(&mut self, measured: &ElevationMap, buffer: Option<&[f64]>) -> Result<()> {
        if let Some(b) = buffer {
            let bins = self.buffer.len();
            count_within("buffer bins", b.len(), bins, bins)?;
            for &v in b {
                within("buffer", finite("buffer", v)?, 0.0, f64::INFINITY)?;
            }
        }
        if measured.geometry() != self.map.geometry() {
            let (g, m) = (self.map.geometry(), measured.geometry());
            return Err(Error::Sensing(format!(
                "a measured map of shape ({}, {}), resolution {:?}, origin {:?} does not fit the simulator's ({}, {}), {:?}, {:?}",
                m.rows, m.cols, m.resolution, m.origin, g.rows, g.cols, g.resolution, g.origin
            )));
        }
        self.map = measured.clone();
        self.active.mark_stale();
        if let Some(b) = buffer {
            self.buffer.copy_from_slice(b);
        }
        Ok(())
    }

    /// The grid and the buffer, for the world's effects beyond Algorithm 1
    /// ([`crate::world`]); callers keep every value finite.
    pub(crate) fn state_mut(&mut self) -> (&mut ElevationMap, &mut [f64]) {
        self.active.mark_stale();
        (&mut self.map, &mut self.buffer)
    }

    /// Runs every sweep through the reference walk, which visits each swept cell
    /// (Algorithm 1 as written), instead of only the cells off the target height. The
    /// results are the same to the last bit; the tests and benches compare the two.
    #[doc(hidden)]
    pub fn use_reference_walk(&mut self, on: bool) {
        self.reference = on;
    }

    pub fn map(&self) -> &ElevationMap {
        &self.map
    }

    pub fn work_area(&self) -> &WorkArea {
        &self.work
    }

    /// The scene's trowel, with the model's b.
    pub fn trowel(&self) -> &Trowel {
        &self.trowel
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Runs on under `model` from now on (a closed loop that recalibrates).
    pub fn set_model(&mut self, model: Model) -> Result<()> {
        model.validate()?;
        let trowel = Trowel {
            b: model.b.unwrap_or(self.scene_b),
            ..self.trowel
        };
        trowel.validate()?;
        self.trowel = trowel;
        self.model = model;
        Ok(())
    }

    /// The paper's terminal cost φ: Σ |G − T|·ρ² over the work area, m³.
    pub fn deviation(&self) -> f64 {
        let g = self.map.geometry();
        let h = self.target_height;
        let data = self.map.data();
        let mut sum = 0.0;
        for (_, row) in self.work.cells.rows(g) {
            sum += data[row].iter().map(|e| (e - h).abs()).sum::<f64>();
        }
        sum * g.cell_area()
    }

    /// The target plane the trowel edge moves in, metres.
    pub fn target_height(&self) -> f64 {
        self.target_height
    }

    pub fn step(&self) -> f64 {
        self.step
    }

    /// Bin volumes, m³.
    pub fn buffer(&self) -> &[f64] {
        &self.buffer
    }

    pub fn spilled(&self) -> f64 {
        self.spilled
    }

    pub fn trowel_distance(&self) -> f64 {
        self.distance
    }

    pub fn sweep_count(&self) -> u64 {
        self.sweeps
    }

    pub fn ledger(&self) -> Ledger {
        let grid = self.map.volume();
        let buffer: f64 = self.buffer.iter().sum();
        Ledger {
            grid,
            buffer,
            spilled: self.spilled,
            total: grid + buffer + self.spilled,
        }
    }

    pub fn metrics(&self) -> Metrics {
        metrics::evaluate(
            &self.map,
            &self.work,
            self.target_height,
            self.initial_volume,
            self.distance,
        )
    }

    /// Checks a sweep's end points without running it.
    pub fn check_sweep(start: [f64; 2], goal: [f64; 2]) -> Result<()> {
        for (name, p) in [("start", start), ("goal", goal)] {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(Error::NonFinitePoint { name, point: p });
            }
        }
        let length = (goal[0] - start[0]).hypot(goal[1] - start[1]);
        finite("sweep length", length)?;
        if length > MAX_SWEEP_LENGTH {
            return Err(Error::SweepTooLong {
                length,
                limit: MAX_SWEEP_LENGTH,
            });
        }
        Ok(())
    }

    /// Sweeps the trailing edge's centre from `start` to `goal` (map frame, metres).
    ///
    /// Parts of the rectangle off the map touch no cells, but their steps still smooth
    /// the buffer. A zero-length sweep (start == goal) changes nothing.
    pub fn sweep(&mut self, start: [f64; 2], goal: [f64; 2]) -> Result<SweepResult> {
        self.sweep_observed(start, goal, &mut ())
    }

    /// The pitch a sweep from `start` to `goal` would take now (as in its
    /// [`SweepResult`]), without running it: what a robot needs to know in advance.
    pub fn pitch_for(&self, start: [f64; 2], goal: [f64; 2]) -> Result<f64> {
        Self::check_sweep(start, goal)?;
        let t = &self.trowel;
        let Some(rect) = SweptRect::new(start, goal, t.width, t.bins, self.step) else {
            return Ok(t.pitch_min);
        };
        let mut raster = Rasterizer::new();
        let h = self.target_height;
        let excess = raster
            .prepare(&rect, self.map.geometry())
            .scan_footprint(self.map.data(), h)
            .map_or(f64::NEG_INFINITY, |m| m - h);
        Ok(t.pitch_for(excess))
    }

    /// The cells a sweep from `start` to `goal` would sweep over (its rectangle's, each
    /// once), as a row-major mask of the grid, without running it: the swept cells of
    /// the paper's Table I.
    pub fn footprint(&self, start: [f64; 2], goal: [f64; 2]) -> Result<Vec<bool>> {
        Self::check_sweep(start, goal)?;
        let mut mask = vec![false; self.map.data().len()];
        let t = &self.trowel;
        if let Some(rect) = SweptRect::new(start, goal, t.width, t.bins, self.step) {
            struct Mark<'m>(&'m mut [bool]);
            impl RunVisitor for Mark<'_> {
                fn run(&mut self, run: &Run) {
                    for i in 0..run.len {
                        self.0[run.first + i * run.stride] = true;
                    }
                }
                fn end_steps(&mut self, _: u64) {}
            }
            // no scan_footprint: it would drop the cells already at the target height,
            // which a sweep leaves alone but still sweeps over
            let mut raster = Rasterizer::new();
            raster.prepare(&rect, self.map.geometry()).walk(&mut Mark(&mut mask));
        }
        Ok(mask)
    }

    /// Everything but the grid, to come back to with [`Simulator::restore`].
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            buffer: self.buffer.clone(),
            spilled: self.spilled,
            distance: self.distance,
            sweeps: self.sweeps,
        }
    }

    /// Undoes sweeps: `changes` are the (index, old value) pairs an observer saw since
    /// `checkpoint` was taken, in the order it saw them.
    pub fn restore(&mut self, checkpoint: &Checkpoint, changes: &[(usize, f64)]) {
        let grid = self.map.data_mut();
        for &(i, old) in changes.iter().rev() {
            grid[i] = old;
            self.active.set(i, old != self.target_height);
        }
        self.buffer.copy_from_slice(&checkpoint.buffer);
        self.spilled = checkpoint.spilled;
        self.distance = checkpoint.distance;
        self.sweeps = checkpoint.sweeps;
    }

    /// [`Simulator::sweep`], telling `observer` of every cell it changes.
    pub fn sweep_observed<O: CellObserver>(
        &mut self,
        start: [f64; 2],
        goal: [f64; 2],
        observer: &mut O,
    ) -> Result<SweepResult> {
        Self::check_sweep(start, goal)?;
        let t = self.trowel;
        let h = self.target_height;
        let Some(rect) = SweptRect::new(start, goal, t.width, t.bins, self.step) else {
            self.sweeps += 1;
            let pitch = t.pitch_min;
            return Ok(SweepResult {
                start,
                goal,
                length: 0.0,
                pitch,
                tau_acc: t.tau_acc(pitch),
                tau_dep: t.tau_dep(pitch),
                steps: 0,
                cells: 0,
                scraped: 0.0,
                deposited: 0.0,
                spilled: 0.0,
            });
        };
        // the cells off the plane are kept for the models whose cell update is
        // Algorithm 1's: for them the walk of those cells alone gives the reference
        // walk's results to the last bit
        let keep = !self.reference && self.model.updates_cells_as_algorithm_1();
        if !keep {
            self.active.mark_stale();
        } else if self.active.is_stale() {
            self.active.rebuild(self.map.data(), h);
        }
        let geometry = *self.map.geometry();
        let mut raster = self.raster.prepare(&rect, &geometry);
        let highest = if keep {
            raster.scan_active(&self.active, self.map.data(), h)
        } else {
            raster.scan_footprint(self.map.data(), h)
        };
        let fast = keep && (raster.active_count() as f64) < SPARSE_SHARE * raster.cell_count() as f64;
        let excess = highest.map_or(f64::NEG_INFINITY, |m| m - h);
        let pitch = t.pitch_for(excess);
        let (tau_acc, tau_dep) = (t.tau_acc(pitch) * self.model.capacity, t.tau_dep(pitch));
        let total = self.buffer.iter().sum();
        let mut scraped_cells = std::mem::take(&mut self.scraped);
        scraped_cells.clear();
        let spill = self.model.edge_spill > 0.0;
        macro_rules! plain_with {
            ($spill:literal) => {{
                let mut plain = Plain::<_, $spill> {
                    grid: self.map.data_mut(),
                    observer: &mut *observer,
                    scraped_cells: &mut scraped_cells,
                    total,
                    buffer: &mut self.buffer,
                    h,
                    cell_area: geometry.cell_area(),
                    tau_acc,
                    tau_dep,
                    uniform_after: self.uniform_after,
                    bin: 0,
                    held: 0.0,
                    scraped: 0.0,
                    deposited: 0.0,
                    spilled: 0.0,
                };
                plain.held = plain.buffer[0];
                raster.walk_active(&mut self.active, &mut plain);
                (plain.scraped, plain.deposited, plain.spilled)
            }};
        }
        macro_rules! apply_with {
            ($observer:expr) => {{
                let mut apply = Apply {
                    grid: self.map.data_mut(),
                    observer: $observer,
                    bits: (keep && !self.active.is_stale()).then(|| self.active.lines_mut(raster.columns())),
                    total,
                    buffer: &mut self.buffer,
                    h,
                    cell_area: geometry.cell_area(),
                    tau_acc,
                    tau_dep,
                    deposition: self.model.deposition,
                    residue: self.model.residue,
                    smear: self.model.smear,
                    deposit_floor: h,
                    uniform_after: self.uniform_after,
                    scraped: 0.0,
                    deposited: 0.0,
                    spilled: 0.0,
                };
                apply.update_deposit_floor();
                raster.walk(&mut apply);
                (apply.scraped, apply.deposited, apply.spilled)
            }};
        }
        let (scraped, deposited, mut spilled) = match (fast, spill) {
            (true, true) => plain_with!(true),
            (true, false) => plain_with!(false),
            (false, true) => apply_with!(&mut KeepScraped {
                inner: &mut *observer,
                scraped: &mut scraped_cells,
            }),
            (false, false) => apply_with!(&mut *observer),
        };
        let cells = raster.cell_count();
        if spill {
            spilled += self.spill_edges(start, goal, rect.length(), &scraped_cells, observer);
        }
        self.scraped = scraped_cells;
        self.spilled += spilled;
        self.distance += rect.length();
        self.sweeps += 1;
        Ok(SweepResult {
            start,
            goal,
            length: rect.length(),
            pitch,
            tau_acc,
            tau_dep,
            steps: rect.n_steps(),
            cells,
            scraped,
            deposited,
            spilled,
        })
    }
}

impl Simulator {
    /// The model's lateral edge spill after a sweep that scraped `scraped` (index, old,
    /// new): a fraction of what each cell within one bin of a side edge gave is taken
    /// from the buffer (from each bin in proportion) and laid one cell beyond that edge.
    /// Returns what fell off the map, m³.
    fn spill_edges<O: CellObserver>(
        &mut self,
        start: [f64; 2],
        goal: [f64; 2],
        length: f64,
        scraped: &[(usize, f64, f64)],
        observer: &mut O,
    ) -> f64 {
        let g = *self.map.geometry();
        let area = g.cell_area();
        let (ux, uy) = if length > 0.0 {
            ((goal[0] - start[0]) / length, (goal[1] - start[1]) / length)
        } else {
            (0.0, 1.0)
        };
        let half = self.trowel.width / 2.0;
        let edge = half - self.trowel.bin_width();
        let mut off_map = 0.0;
        for &(i, old, new) in scraped {
            let [x, y] = g.centre_of(i);
            let s = ux * (y - start[1]) - uy * (x - start[0]); // left of the motion is +
            if s.abs() <= edge {
                continue;
            }
            let held: f64 = self.buffer.iter().sum();
            let take = (self.model.edge_spill * (old - new) * area).min(held);
            if take <= 0.0 {
                continue;
            }
            take_from(&mut self.buffer, held, take);
            // just outside the edge: move sideways to one cell beyond it
            let out = s.signum() * (half + g.resolution) - s;
            match g.cell_at(x - uy * out, y + ux * out) {
                Some((r, c)) => {
                    let j = g.index(r, c);
                    let before = self.map.data()[j];
                    let after = before + take / area;
                    self.map.data_mut()[j] = after;
                    self.active.set(j, after != self.target_height);
                    observer.changed(j, before, after);
                }
                None => off_map += take,
            }
        }
        off_map
    }
}

/// Takes `v` (m³, at most `held`; negative: gives) from the bins holding `held` in all,
/// each in proportion; a scale, not a subtraction, so no bin goes below zero by
/// round-off.
pub(crate) fn take_from(buffer: &mut [f64], held: f64, v: f64) {
    let scale = (1.0 - v / held).max(0.0);
    for b in buffer.iter_mut() {
        *b *= scale;
    }
}

/// The deposit floor errs low by 1 nm, so round-off in it never skips a cell that the
/// exact test would fill.
const FLOOR_SLACK: f64 = 1e-9;

/// Algorithm 1 applied to the cells of one sweep.
struct Apply<'a, O> {
    grid: &'a mut [f64],
    observer: &'a mut O,
    /// The kept bits of the cells off the plane, cleared for each cell brought onto it
    /// (only a model that updates cells as Algorithm 1 keeps them: its changed cells
    /// end on the plane).
    bits: Option<LinesMut<'a>>,
    buffer: &'a mut [f64],
    /// Σ buffer, kept up to date cell by cell (the accumulation test needs it).
    total: f64,
    h: f64,
    cell_area: f64,
    tau_acc: f64,
    tau_dep: f64,
    /// The model's fraction of a fill that holds, of an excess the blade rides over,
    /// and of a deficit it smears.
    deposition: f64,
    residue: f64,
    smear: f64,
    /// No cell below this elevation can be filled in the current step: even the fullest
    /// bin cannot pay τ_dep plus its deficit. Skips the bin lookup for most bare cells.
    deposit_floor: f64,
    uniform_after: u64,
    scraped: f64,
    deposited: f64,
    spilled: f64,
}

impl<O: CellObserver> Apply<'_, O> {
    fn update_deposit_floor(&mut self) {
        let fullest = self.buffer.iter().fold(0.0f64, |m, &v| m.max(v));
        self.set_deposit_floor(fullest);
    }

    fn set_deposit_floor(&mut self, fullest: f64) {
        self.deposit_floor = self.floor_for(fullest);
    }

    /// The lowest elevation a bin holding `held` can still fill (any, when it smears).
    #[inline(always)]
    fn floor_for(&self, held: f64) -> f64 {
        if self.smear > 0.0 {
            return f64::NEG_INFINITY;
        }
        self.h - (held - self.tau_dep).max(0.0) / self.cell_area - FLOOR_SLACK
    }
}

impl<O: CellObserver> RunVisitor for Apply<'_, O> {
    #[inline(always)]
    fn run(&mut self, run: &Run) {
        let (h, area, bins) = (self.h, self.cell_area, self.buffer.len());
        let mut idx = run.first;
        for i in 0..run.len {
            let e = self.grid[idx];
            if e > h {
                // the blade may ride over part of the excess (the model's residue)
                let new = if self.residue > 0.0 {
                    h + self.residue * (e - h)
                } else {
                    h
                };
                let v = (e - new) * area;
                self.grid[idx] = new;
                self.observer.changed(idx, e, new);
                if let Some(bits) = &mut self.bits {
                    bits.clear(run.line, run.j0 + i);
                }
                self.scraped += v;
                if self.total < self.tau_acc {
                    let b = run.bin(i, bins);
                    self.buffer[b] += v;
                    self.total += v;
                    self.deposit_floor = self.deposit_floor.min(self.floor_for(self.buffer[b]));
                } else {
                    self.spilled += v;
                }
            } else if e < h && e >= self.deposit_floor {
                let need = (h - e) * area;
                let b = run.bin(i, bins);
                if self.buffer[b] >= self.tau_dep + need {
                    self.buffer[b] -= need;
                    self.total -= need;
                    if self.deposition < 1.0 {
                        // the bin pays the whole fill; the part that does not hold is lost
                        let held = self.deposition * need;
                        let new = e + held / area;
                        self.grid[idx] = new;
                        self.observer.changed(idx, e, new);
                        self.deposited += held;
                        self.spilled += need - held;
                    } else {
                        self.grid[idx] = h;
                        self.observer.changed(idx, e, h);
                        self.deposited += need;
                        if let Some(bits) = &mut self.bits {
                            bits.clear(run.line, run.j0 + i);
                        }
                    }
                } else if self.smear > 0.0 {
                    // gradual deposition: the blade smears some plaster in all the same
                    let v = (self.smear * need).min(self.buffer[b]);
                    if v > 0.0 {
                        let new = e + v / area;
                        self.buffer[b] -= v;
                        self.total -= v;
                        self.grid[idx] = new;
                        self.observer.changed(idx, e, new);
                        self.deposited += v;
                    }
                }
            }
            idx += run.stride;
        }
    }

    fn end_steps(&mut self, count: u64) {
        let (total, fullest) = smooth_steps(self.buffer, count, self.uniform_after);
        self.total = total;
        self.set_deposit_floor(fullest);
    }
}

/// [`Apply`] for the cells off the plane when the model updates cells as Algorithm 1
/// does: the same arithmetic in the same order, so the same results to the last bit,
/// without the model's other branches and the deposit floor (a filter only), and with
/// the current bin's volume held in a register while the cells stay in that bin.
/// `SPILL`: keep the scraped cells for the model's edge spill, as `KeepScraped` does.
struct Plain<'a, O, const SPILL: bool> {
    grid: &'a mut [f64],
    observer: &'a mut O,
    scraped_cells: &'a mut Vec<(usize, f64, f64)>,
    buffer: &'a mut [f64],
    total: f64,
    h: f64,
    cell_area: f64,
    tau_acc: f64,
    tau_dep: f64,
    uniform_after: u64,
    /// The bin the last cell fell in and its volume (`buffer[bin]` is stale meanwhile).
    bin: usize,
    held: f64,
    scraped: f64,
    deposited: f64,
    spilled: f64,
}

impl<O: CellObserver, const SPILL: bool> CellVisitor for Plain<'_, O, SPILL> {
    #[inline(always)]
    fn cell(&mut self, i: usize, b: usize) -> bool {
        if b != self.bin {
            self.buffer[self.bin] = self.held;
            self.bin = b;
            self.held = self.buffer[b];
        }
        let (e, h) = (self.grid[i], self.h);
        // (e − h)·ρ²: what a scrape takes, and minus the `need` of a fill, exactly
        let v = (e - h) * self.cell_area;
        if e > h {
            self.grid[i] = h;
            self.observer.changed(i, e, h);
            self.scraped += v;
            if self.total < self.tau_acc {
                self.held += v;
                self.total += v;
            } else {
                self.spilled += v;
            }
            if SPILL {
                self.scraped_cells.push((i, e, h));
            }
            true
        } else if self.held >= self.tau_dep - v {
            self.held += v;
            self.total += v;
            self.grid[i] = h;
            self.observer.changed(i, e, h);
            self.deposited -= v;
            true
        } else {
            false
        }
    }

    fn end_steps(&mut self, count: u64) {
        self.buffer[self.bin] = self.held;
        self.total = smooth_steps(self.buffer, count, self.uniform_after).0;
        self.held = self.buffer[self.bin];
    }
}

/// The smoothing after `count` steps; returns the new total and fullest bin.
#[inline]
fn smooth_steps(buffer: &mut [f64], count: u64, uniform_after: u64) -> (f64, f64) {
    if count == 1 {
        // the common case, once per step: one pass for the smoothing, the total and
        // the fullest bin
        return smooth_once(buffer);
    }
    smooth(buffer, count, uniform_after);
    (buffer.iter().sum(), buffer.iter().fold(0.0f64, |m, &v| m.max(v)))
}

/// Applies the bin smoothing 0.25·[1 2 1] `count` times. The ends reflect (b₋₁ = b₀,
/// b_n = b_{n−1}), so the total is conserved. Once `count` reaches `uniform_after` the
/// result is the uniform buffer to 1e-18 relative, which is set directly: a long
/// stretch off the map costs O(bins), not O(bins · steps).
pub fn smooth(buffer: &mut [f64], count: u64, uniform_after: u64) {
    let n = buffer.len();
    if n < 2 || count == 0 {
        return;
    }
    if count >= uniform_after {
        let mean = buffer.iter().sum::<f64>() / n as f64;
        buffer.fill(mean);
        return;
    }
    for _ in 0..count {
        smooth_once(buffer);
    }
}

/// One smoothing step (see [`smooth`]); returns the new total and largest bin.
#[inline]
fn smooth_once(buffer: &mut [f64]) -> (f64, f64) {
    let n = buffer.len();
    let (mut total, mut fullest) = (0.0, 0.0f64);
    if n < 2 {
        // one bin: nothing to smooth (and 0.25·4·b would not round back to b exactly)
        return (buffer.iter().sum(), buffer.iter().fold(0.0f64, |m, &v| m.max(v)));
    }
    let mut prev = buffer[0];
    for i in 0..n {
        let cur = buffer[i];
        let next = if i + 1 < n { buffer[i + 1] } else { cur };
        let v = 0.25 * (prev + 2.0 * cur + next);
        buffer[i] = v;
        total += v;
        fullest = fullest.max(v);
        prev = cur;
    }
    (total, fullest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::scenario;
    use crate::sim::scene::DEFAULT_NU;

    fn scene_from(rows: usize, cols: usize, f: impl Fn(f64, f64) -> f64, nu: f64) -> Scene {
        let mut data = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                data.push(f((c as f64 + 0.5) * 0.003, (r as f64 + 0.5) * 0.003));
            }
        }
        Scene::new(
            ElevationMap::new(rows, cols, data, 0.003, [0.0, 0.0]).unwrap(),
            None,
            Trowel::default(),
            nu,
        )
        .unwrap()
    }

    #[test]
    fn the_footprint_keeps_the_cells_already_at_the_target_height() {
        let scene = scene_from(
            100,
            150,
            |x, y| 0.004 + 0.003 * (40.0 * x).sin() * (30.0 * y).cos(),
            DEFAULT_NU,
        );
        let mut sim = Simulator::new(&scene);
        let (a, b) = ([0.05, 0.15], [0.4, 0.17]);
        let fresh = sim.footprint(a, b).unwrap();
        sim.sweep(a, b).unwrap();
        let h = sim.target_height();
        let at_plane = sim
            .map()
            .data()
            .iter()
            .zip(&fresh)
            .filter(|(&v, &f)| f && v == h)
            .count();
        assert!(at_plane > 100, "{at_plane}");
        assert_eq!(sim.footprint(a, b).unwrap(), fresh);
    }

    /// Everything a sweep leaves, as bits: its result, the changes it reported, the grid,
    /// the buffer and the ledger.
    fn trace(sim: &mut Simulator, a: [f64; 2], b: [f64; 2]) -> Vec<u64> {
        struct Log(Vec<u64>);
        impl CellObserver for Log {
            fn changed(&mut self, index: usize, old: f64, new: f64) {
                self.0.extend([index as u64, old.to_bits(), new.to_bits()]);
            }
        }
        let mut log = Log(vec![]);
        let r = sim.sweep_observed(a, b, &mut log).unwrap();
        let mut t = log.0;
        t.extend(
            [
                r.pitch,
                r.tau_acc,
                r.tau_dep,
                r.scraped,
                r.deposited,
                r.spilled,
                sim.spilled(),
            ]
            .map(f64::to_bits),
        );
        t.extend([r.steps, r.cells as u64]);
        t.extend(sim.map().data().iter().chain(sim.buffer()).map(|v| v.to_bits()));
        t
    }

    /// Sweeps of every kind over `scene`: random, along the axes and diagonals, from round
    /// coordinates (work-area edges, as the planners make them), short, and partly or
    /// wholly off the map.
    fn varied_sweeps(scene: &Scene, n: usize, rng: &mut Rng) -> Vec<([f64; 2], [f64; 2])> {
        let [x0, y0, x1, y1] = scene.map.geometry().extent();
        let (w, h) = (x1 - x0, y1 - y0);
        let round = |v: f64| (v * 20.0).round() / 20.0;
        (0..n)
            .map(|i| {
                let a = [
                    rng.range(x0 - 0.1 * w, x1 + 0.1 * w),
                    rng.range(y0 - 0.1 * h, y1 + 0.1 * h),
                ];
                let d = rng.range(-0.6, 0.6);
                match i % 7 {
                    0 => ([round(a[0]), round(a[1])], [round(a[0] + d), round(a[1])]),
                    1 => ([round(a[0]), round(a[1])], [round(a[0]), round(a[1] + d)]),
                    2 => (a, [a[0] + d, a[1] + d]),
                    3 => (a, [a[0] + d, a[1] - d]),
                    4 => (a, [a[0] + rng.range(-0.01, 0.01), a[1] + rng.range(-0.01, 0.01)]),
                    _ => (a, [rng.range(x0, x1), rng.range(y0, y1)]),
                }
            })
            .collect()
    }

    #[test]
    fn the_walk_of_the_cells_off_the_plane_gives_the_reference_walks_results_to_the_bit() {
        let mut rng = Rng::new(17);
        let models = [
            Model::default(),
            Model {
                capacity: 0.3,
                b: Some(0.035),
                ..Model::default()
            },
            Model {
                edge_spill: 0.4,
                ..Model::default()
            },
        ];
        for n in 0..4 {
            let scene = scenario_scene(n);
            let rho = scene.map.resolution();
            for (m, model) in models.iter().enumerate() {
                let step = [rho, rho / 3.0, 2.5 * rho][(n + m) % 3];
                let mut fast = Simulator::with_model(&scene, step, *model).unwrap();
                let mut reference = fast.clone();
                reference.use_reference_walk(true);
                // from the fresh wall to one mostly at the target height
                for (i, (a, b)) in varied_sweeps(&scene, 60, &mut rng).into_iter().enumerate() {
                    assert_eq!(
                        trace(&mut fast, a, b),
                        trace(&mut reference, a, b),
                        "scene {n}, model {m}, sweep {i}: {a:?} -> {b:?}"
                    );
                    if i == 30 {
                        // measured again, as the closed loop does
                        let map = fast.map().clone();
                        fast.observe(&map, None).unwrap();
                    }
                }
                let h = fast.target_height();
                let work: Vec<usize> = fast
                    .work_area()
                    .cells
                    .rows(fast.map().geometry())
                    .flat_map(|(_, r)| r)
                    .collect();
                let flat = work.iter().filter(|&&i| fast.map().data()[i] == h).count();
                assert!(
                    flat > work.len() / 3,
                    "scene {n}, model {m}: {flat} of {} at the plane",
                    work.len()
                );
                assert_eq!(
                    fast.active,
                    ActiveCells::of(fast.map().geometry(), fast.map().data(), h)
                );
            }
        }
    }

    #[test]
    fn undoing_sweeps_keeps_the_cells_off_the_plane_known() {
        struct Log(Vec<(usize, f64)>);
        impl CellObserver for Log {
            fn changed(&mut self, index: usize, old: f64, _: f64) {
                self.0.push((index, old));
            }
        }
        let scene = scenario_scene(1);
        let mut rng = Rng::new(4);
        for model in [
            Model::default(),
            Model {
                edge_spill: 0.5,
                residue: 0.2,
                ..Model::default()
            },
        ] {
            let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
            let mut reference = sim.clone();
            reference.use_reference_walk(true);
            for round in 0..4 {
                let (cp, mut log) = (sim.checkpoint(), Log(vec![]));
                for (a, b) in varied_sweeps(&scene, 8, &mut rng) {
                    sim.sweep_observed(a, b, &mut log).unwrap();
                }
                sim.restore(&cp, &log.0);
                let h = sim.target_height();
                if model.updates_cells_as_algorithm_1() {
                    assert_eq!(
                        sim.active,
                        ActiveCells::of(sim.map().geometry(), sim.map().data(), h),
                        "round {round}"
                    );
                } else {
                    assert!(sim.active.is_stale()); // not kept: rebuilt if ever needed
                }
                for (a, b) in varied_sweeps(&scene, 3, &mut rng) {
                    assert_eq!(trace(&mut sim, a, b), trace(&mut reference, a, b));
                }
            }
        }
    }

    #[test]
    fn smoothing_conserves_volume_with_reflecting_ends() {
        let mut b = vec![1.0, 0.0, 0.0];
        smooth(&mut b, 1, u64::MAX);
        assert_eq!(b, vec![0.75, 0.25, 0.0]);
        smooth(&mut b, 1, u64::MAX);
        assert_eq!(b, vec![0.625, 0.3125, 0.0625]);
        let mut rng = Rng::new(3);
        let start: Vec<f64> = (0..16).map(|_| rng.uniform()).collect();
        let total: f64 = start.iter().sum();
        let mut a = start.clone();
        smooth(&mut a, 5000, u64::MAX);
        let mut u = start.clone();
        smooth(&mut u, 5000, 4294);
        for (x, y) in a.iter().zip(&u) {
            assert!((x - y).abs() < 1e-14, "{x} vs {y}");
            assert!((x - total / 16.0).abs() < 1e-14);
        }
        assert!((a.iter().sum::<f64>() - total).abs() < 1e-14);
    }

    #[test]
    fn uniform_shortcut_matches_the_slowest_mode() {
        let sim = Simulator::new(&scene_from(10, 10, |_, _| 0.0, 0.0));
        // the slowest mode of 16 bins decays by cos²(π/32) a step: below 1e-18 first at m
        let (m, slowest) = (sim.uniform_after as i32, (std::f64::consts::PI / 32.0).cos().powi(2));
        assert!(slowest.powi(m) < 1e-18 && slowest.powi(m - 1) >= 1e-18 && (4000..4500).contains(&m));
    }

    #[test]
    fn scraping_a_mound_takes_it_to_the_target_height() {
        // 1 cm mound on a 4 mm layer; nu = 0 puts the target at the mean thickness
        let scene = scene_from(
            200,
            200,
            |x, y| if (x - 0.3).hypot(y - 0.3) < 0.05 { 0.014 } else { 0.004 },
            0.0,
        );
        let mut sim = Simulator::new(&scene);
        let h = sim.target_height();
        assert!(h > 0.004 && h < 0.005);
        let before = sim.map().clone();
        let r = sim.sweep([0.3, 0.05], [0.3, 0.55]).unwrap();
        // blade top clears the 1 cm mound above the plane
        let excess = 0.014 - h;
        assert!((r.pitch - ((excess + 0.001) / 0.12).asin()).abs() < 1e-12);
        assert!(r.scraped > 0.0 && r.spilled == 0.0);
        let g = *sim.map().geometry();
        let rect = SweptRect::new([0.3, 0.05], [0.3, 0.55], 0.28, 16, 0.003).unwrap();
        let mut scraped = 0.0;
        for row in 0..g.rows {
            for col in 0..g.cols {
                let (s, t) = rect.local(g.cell_center(row, col));
                let (b, a) = (before.get(row, col).unwrap(), sim.map().get(row, col).unwrap());
                if s > 1e-9 && s < 0.5 - 1e-9 && t.abs() < 0.14 - 1e-9 && b > h {
                    assert_eq!(a, h, "cell ({row}, {col}) not scraped to the target height");
                    scraped += (b - h) * g.cell_area();
                }
                if !(s > -1e-9 && s < 0.5 + 1e-9 && t.abs() < 0.14 + 1e-9) {
                    assert_eq!(a, b, "cell ({row}, {col}) outside the sweep changed");
                }
            }
        }
        assert!((scraped - r.scraped).abs() < 1e-12);
    }

    #[test]
    fn a_loaded_trowel_deposits_behind_the_mound() {
        // a ridge of plaster across the path, then bare surface; thick plaster away from
        // the path (y > 0.45) lifts the target plane so the load runs out part-way
        let scene = scene_from(
            200,
            300,
            |x, y| match (x, y) {
                (_, y) if y > 0.45 => 0.012,
                (x, _) if (0.2..0.26).contains(&x) => 0.02,
                _ => 0.0,
            },
            0.0,
        );
        let mut sim = Simulator::new(&scene);
        let h = sim.target_height();
        let r = sim.sweep([0.1, 0.3], [0.8, 0.3]).unwrap();
        assert!(r.scraped > 0.0 && r.deposited > 0.0, "{r:?}");
        // the first cells after the ridge are filled to the plane, far ones are not
        let g = *sim.map().geometry();
        let (row, near, far) = (100, g.cell_at(0.27, 0.3).unwrap().1, g.cell_at(0.79, 0.3).unwrap().1);
        assert_eq!(sim.map().get(row, near).unwrap(), h);
        assert_eq!(sim.map().get(row, far).unwrap(), 0.0);
        let buffered: f64 = sim.buffer().iter().sum();
        assert!((buffered - (r.scraped - r.spilled - r.deposited)).abs() < 1e-15);
    }

    #[test]
    fn a_full_buffer_spills() {
        // a 3 cm slab is far more than tau_acc of a shallow pitch can hold
        let scene = scene_from(200, 300, |x, _| if x < 0.6 { 0.03 } else { 0.0 }, 0.0);
        let mut sim = Simulator::new(&scene);
        let r = sim.sweep([0.05, 0.3], [0.55, 0.3]).unwrap();
        assert!(r.spilled > 0.0);
        let held: f64 = sim.buffer().iter().sum();
        // accumulation stops once the total reaches tau_acc, give or take one cell
        assert!(
            held >= r.tau_acc && held <= r.tau_acc + 0.03 * 0.003 * 0.003 + 1e-15,
            "{held} vs {}",
            r.tau_acc
        );
        assert!((sim.spilled() - r.spilled).abs() == 0.0);
    }

    #[test]
    fn zero_length_and_off_map_sweeps() {
        let mut sim = Simulator::new(&scenario_scene(0));
        sim.sweep([0.3, 0.3], [0.7, 0.5]).unwrap();
        let (map, buffer) = (sim.map().clone(), sim.buffer().to_vec());
        let r = sim.sweep([0.5, 0.5], [0.5, 0.5]).unwrap();
        assert_eq!((r.length, r.steps, r.cells, r.scraped), (0.0, 0, 0, 0.0));
        assert_eq!((sim.map(), sim.buffer()), (&map, &buffer[..]));
        // entirely off the map: grid untouched, buffer smoothed, nothing lost
        let total = sim.ledger().total;
        let r = sim.sweep([10.0, 10.0], [12.0, 10.0]).unwrap();
        assert_eq!(r.cells, 0);
        assert_eq!(sim.map(), &map);
        assert_ne!(sim.buffer(), &buffer[..]);
        assert!((sim.ledger().total - total).abs() < 1e-12 * total);
        assert!(matches!(
            sim.sweep([f64::NAN, 0.0], [0.0, 0.0]),
            Err(Error::NonFinitePoint { name: "start", .. })
        ));
        assert!(matches!(
            sim.sweep([0.0, 0.0], [1e7, 0.0]),
            Err(Error::SweepTooLong { .. })
        ));
        assert!(sim.sweep([0.0, 0.0], [f64::MAX, f64::MAX]).is_err());
    }

    fn scenario_scene(i: usize) -> Scene {
        let s = scenario::builtin(scenario::Suite::Margin, i).unwrap();
        Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap()
    }

    #[test]
    fn volume_is_conserved_over_random_sweeps() {
        let scene = scenario_scene(1);
        let mut sim = Simulator::new(&scene);
        let total = sim.ledger().total;
        let mut rng = Rng::new(5);
        let [x0, y0, x1, y1] = scene.work_area.bounds;
        for _ in 0..300 {
            let p = |rng: &mut Rng| [rng.range(x0 - 0.3, x1 + 0.3), rng.range(y0 - 0.3, y1 + 0.3)];
            let (a, b) = (p(&mut rng), p(&mut rng));
            let r = sim.sweep(a, b).unwrap();
            assert!(r.scraped >= r.spilled && r.spilled >= 0.0 && r.deposited >= 0.0);
        }
        let l = sim.ledger();
        assert!((l.total - total).abs() <= 1e-9 * total, "{} vs {total}", l.total);
        assert!(l.spilled > 0.0);
        let m = sim.metrics();
        assert!(m.completed_area > 0.0 && m.v_norm < 1.0 && m.trowel_distance > 0.0);
    }

    #[test]
    fn observed_sweeps_undo_exactly() {
        struct Log(Vec<(usize, f64)>);
        impl CellObserver for Log {
            fn changed(&mut self, index: usize, old: f64, _: f64) {
                self.0.push((index, old));
            }
        }
        let mut sim = Simulator::new(&scenario_scene(2));
        sim.sweep([0.2, 0.2], [0.9, 0.7]).unwrap();
        let (before, cp) = (sim.clone(), sim.checkpoint());
        let mut log = Log(vec![]);
        let mut rng = Rng::new(8);
        for _ in 0..10 {
            let (a, b) = (
                [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
                [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
            );
            let mut plain = sim.clone();
            let r = sim.sweep_observed(a, b, &mut log).unwrap();
            assert_eq!(plain.sweep(a, b).unwrap(), r); // observing changes nothing
        }
        // a cell that reaches the plane stays there: each is logged once, from off the plane
        let h = sim.target_height();
        let mut seen = std::collections::HashSet::new();
        assert!(log
            .0
            .iter()
            .all(|&(i, old)| seen.insert(i) && old != h && sim.map().data()[i] == h));
        sim.restore(&cp, &log.0);
        assert_eq!(sim.map(), before.map());
        assert_eq!(
            (sim.buffer(), sim.spilled(), sim.sweep_count()),
            (before.buffer(), before.spilled(), before.sweep_count())
        );
    }

    /// A model's sweeps undo exactly too, though cells then change twice or end off the
    /// plane; and every reported change is the cell's real old and new value.
    #[test]
    fn a_models_sweeps_undo_exactly() {
        struct Log(Vec<(usize, f64)>, Vec<f64>);
        impl CellObserver for Log {
            fn changed(&mut self, index: usize, old: f64, new: f64) {
                assert_eq!(self.1[index], old);
                self.1[index] = new;
                self.0.push((index, old));
            }
        }
        let model = Model {
            b: Some(0.03),
            capacity: 0.7,
            edge_spill: 0.3,
            deposition: 0.8,
            residue: 0.2,
            smear: 0.3,
        };
        let scene = scenario_scene(2);
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
        sim.sweep([0.2, 0.2], [0.9, 0.7]).unwrap();
        let (before, cp) = (sim.clone(), sim.checkpoint());
        let mut log = Log(vec![], sim.map().data().to_vec());
        let mut rng = Rng::new(8);
        for _ in 0..10 {
            let (a, b) = (
                [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
                [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
            );
            let mut plain = sim.clone();
            let r = sim.sweep_observed(a, b, &mut log).unwrap();
            assert_eq!(plain.sweep(a, b).unwrap(), r);
            assert_eq!(plain.map(), sim.map());
        }
        assert_eq!(log.1, sim.map().data());
        sim.restore(&cp, &log.0);
        assert_eq!(sim.map(), before.map());
        assert_eq!(sim.buffer(), before.buffer());
    }

    /// Each of the model's parameters does what it says, and the default is Algorithm 1.
    #[test]
    fn the_models_effects() {
        let scene = scenario_scene(3);
        let (a, b) = ([0.3, 0.25], [0.3, 0.75]);
        let run = |model: Model| {
            let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
            let r: Vec<SweepResult> = (0..4)
                .map(|i| {
                    sim.sweep([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
                        .unwrap()
                })
                .collect();
            (sim, r)
        };
        let (nominal, rn) = run(Model::default());
        let (plain, rp) = {
            let mut sim = Simulator::new(&scene);
            let r: Vec<SweepResult> = (0..4)
                .map(|i| {
                    sim.sweep([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
                        .unwrap()
                })
                .collect();
            (sim, r)
        };
        assert_eq!((nominal.map(), &rn), (plain.map(), &rp));
        // capacity scales τ_acc
        let (_, rc) = run(Model {
            capacity: 0.5,
            ..Model::default()
        });
        assert_eq!(rc[0].tau_acc, rn[0].tau_acc * 0.5);
        // b replaces the trowel's: τ_dep goes with b²
        let (sb, rb) = run(Model {
            b: Some(0.04),
            ..Model::default()
        });
        assert_eq!(sb.trowel().b, 0.04);
        assert!((rb[0].tau_dep / rn[0].tau_dep - 4.0).abs() < 1e-12);
        // imperfect deposition: fills end below the plane, what falls off is spilled
        let (sd, rd) = run(Model {
            deposition: 0.5,
            ..Model::default()
        });
        let h = sd.target_height();
        let deposited: f64 = rd.iter().map(|r| r.deposited).sum();
        assert!(deposited > 0.0 && sd.spilled() > nominal.spilled());
        let filled_part = sd
            .map()
            .data()
            .iter()
            .zip(scene.map.data())
            .any(|(&now, &was)| was < now && now < h);
        assert!(filled_part);
        // residue: scraped cells end above the plane; smear: deficits partly filled
        let (sr, _) = run(Model {
            residue: 0.3,
            ..Model::default()
        });
        let (sm, _) = run(Model {
            smear: 0.3,
            ..Model::default()
        });
        let above = |sim: &Simulator| sim.map().data().iter().filter(|&&v| v > h).count();
        let h = nominal.target_height();
        assert!(above(&sr) > above(&nominal));
        let raised = |sim: &Simulator| {
            sim.map()
                .data()
                .iter()
                .zip(scene.map.data())
                .filter(|(&now, &was)| was < now && now < h)
                .count()
        };
        assert!(raised(&sm) > raised(&nominal));
        // edge spill: plaster lands just outside the swept strip's sides
        let (ss, _) = run(Model {
            edge_spill: 0.5,
            ..Model::default()
        });
        let mut swept = vec![false; scene.map.data().len()];
        for i in 0..4 {
            let f = nominal
                .footprint([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
                .unwrap();
            swept.iter_mut().zip(f).for_each(|(s, f)| *s |= f);
        }
        let outside = |sim: &Simulator| -> f64 {
            sim.map()
                .data()
                .iter()
                .zip(&swept)
                .filter(|(_, &s)| !s)
                .map(|(v, _)| v)
                .sum()
        };
        assert_eq!(outside(&nominal), outside(&plain));
        // more than 1 cm³ landed outside
        assert!(outside(&ss) > outside(&nominal) + 1e-6 / scene.map.geometry().cell_area());
    }

    #[test]
    fn step_must_be_sensible() {
        let scene = scenario_scene(0);
        assert!(Simulator::with_step(&scene, 0.0).is_err());
        let bad = Model {
            deposition: 2.0,
            ..Model::default()
        };
        assert!(Simulator::with_model(&scene, scene.map.resolution(), bad)
            .unwrap_err()
            .to_string()
            .contains("deposition"));
        assert!(Simulator::with_step(&scene, 1e-6)
            .unwrap_err()
            .to_string()
            .contains("step"));
        assert!(Simulator::with_step(&scene, 0.006).is_ok());
    }

    #[test]
    fn the_pitch_is_known_before_the_sweep() {
        let s = scene_from(120, 320, |x, y| 0.004 + 0.01 * (x * 9.0).sin() * (y * 7.0).cos(), 0.0);
        for (a, b) in [
            ([0.1, 0.1], [0.5, 0.3]),
            ([0.2, 0.2], [0.2, 0.2]),
            ([0.0, 0.3], [0.9, 0.3]),
        ] {
            let mut sim = Simulator::new(&s);
            let pitch = sim.pitch_for(a, b).unwrap();
            assert_eq!(pitch, sim.sweep(a, b).unwrap().pitch);
        }
        assert!(Simulator::new(&s).pitch_for([f64::NAN, 0.0], [0.1, 0.1]).is_err());
    }

    mod props {
        use super::*;
        use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest, ProptestConfig};

        proptest! {
            #![proptest_config(ProptestConfig {
                cases: 200,
                failure_persistence: crate::sim::proptest_corpus(),
                ..ProptestConfig::default()
            })]
            #[test]
            fn any_sweeps_on_any_map_conserve_volume(
                rows in 1usize..40, cols in 1usize..40,
                seed in any::<u64>(),
                res in 0.002f64..0.02,
                width in 0.01f64..0.4, length in 0.02f64..0.3, bins in 1usize..24, b in 0.001f64..0.05,
                nu in -1e-5f64..1e-4,
                sweeps in proptest::collection::vec((-0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0), 1..12),
                capacity in 0.1f64..4.0, edge_spill in 0.0f64..1.0, deposition in 0.0f64..1.0, nominal in any::<bool>(),
            ) {
                let mut rng = Rng::new(seed);
                let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-0.005, 0.04)).collect();
                let map = ElevationMap::new(rows, cols, data, res, [rng.range(-0.2, 0.2), rng.range(-0.2, 0.2)]).unwrap();
                let trowel = Trowel { width, length, bins, b, ..Trowel::default() };
                let scene = Scene::new(map, None, trowel, nu).unwrap();
                // Algorithm 1, or any model: volume is accounted for either way
                let model = if nominal {
                    Model::default()
                } else {
                    Model { b: Some(b * 1.5), capacity, edge_spill, deposition, residue: deposition / 3.0, smear: capacity / 8.0 }
                };
                let mut sim = Simulator::with_model(&scene, res, model).unwrap();
                let l0 = sim.ledger();
                // the volumes in play: the plaster, and what filling or cutting to the plane moves
                let plane = sim.target_height().abs() * (rows * cols) as f64;
                let scale = (sim.map().data().iter().map(|v| v.abs()).sum::<f64>() + plane) * res * res;
                for (a, b, c, d) in sweeps {
                    sim.sweep([a, b], [c, d]).unwrap();
                }
                let l = sim.ledger();
                prop_assert!((l.total - l0.total).abs() <= 1e-9 * scale.max(1e-12), "{} vs {}", l.total, l0.total);
                prop_assert!(l.spilled >= 0.0 && sim.buffer().iter().all(|v| *v >= -1e-18));
            }

            #[test]
            fn any_sweeps_on_any_map_give_the_reference_walks_results(
                rows in 1usize..40, cols in 1usize..40,
                seed in any::<u64>(),
                res in 0.002f64..0.02,
                width in 0.01f64..0.4, bins in 1usize..24,
                step in 0.1f64..4.0,
                sweeps in proptest::collection::vec((-0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0), 1..16),
                capacity in 0.1f64..4.0, edge_spill in 0.0f64..1.0,
            ) {
                let mut rng = Rng::new(seed);
                let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-0.005, 0.04)).collect();
                let map = ElevationMap::new(rows, cols, data, res, [rng.range(-0.2, 0.2), rng.range(-0.2, 0.2)]).unwrap();
                let trowel = Trowel { width, bins, ..Trowel::default() };
                let scene = Scene::new(map, None, trowel, 0.0).unwrap();
                let model = Model { capacity, edge_spill, ..Model::default() };
                let mut fast = Simulator::with_model(&scene, step * res, model).unwrap();
                let mut reference = fast.clone();
                reference.use_reference_walk(true);
                for (a, b, c, d) in sweeps {
                    prop_assert_eq!(trace(&mut fast, [a, b], [c, d]), trace(&mut reference, [a, b], [c, d]));
                }
            }
        }
    }
}
