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
//! residue, imperfect and gradual deposition, failed fills, more of them near the
//! border, a finish and burrs in the cell update; lateral edge spill and lift-off after
//! the sweep); what falls off the wall or the map counts as spilled, so the ledger
//! still balances.

use std::sync::Arc;

use crate::error::{count_within, finite, positive, within, Error, Result};
use crate::rng::Rng;
use crate::sim::active::ActiveCells;
use crate::sim::grid::{ElevationMap, WorkArea};
use crate::sim::lift_off;
use crate::sim::material::{self, Balance};
use crate::sim::metrics::{self, Metrics};
use crate::sim::model::Model;
use crate::sim::observer::CellObserver;
use crate::sim::raster::{Raster, Rasterizer, Run, RunVisitor, SweptRect};
use crate::sim::scene::Scene;
use crate::sim::spill::{take_from, EdgeSpill, KeepScraped};
use crate::sim::trowel::Trowel;
use crate::sim::update::{EdgeBand, EveryCell, OffPlane, Update};

pub use crate::sim::update::smooth;

#[cfg(test)]
mod tests;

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
    /// The part of `spilled` that is fill which fell off (a model's `deposition` < 1,
    /// its failed fills).
    pub fell_off: f64,
    /// The part of `spilled` lost where the trowel lifted off (a model's `lift_off`).
    pub lifted_off: f64,
    /// The part of `spilled` the blade's edges spilled off the map (a model's
    /// `edge_spill`); what is left of `spilled` overflowed the full blade.
    pub edge_spilled: f64,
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
    /// The scene's work area, where the target plane is defined: the whole wall when
    /// `work` is one station's.
    wall: WorkArea,
    /// The scene's trowel with the model's b.
    trowel: Trowel,
    /// The scene trowel's b, for a model without one.
    scene_b: f64,
    model: Model,
    target_height: f64,
    step: f64,
    /// Σ G_0 · ρ² over the work area, for V_norm.
    initial_volume: f64,
    /// The scene's map G_0: V_norm over another work area or region (shared by copies).
    initial: Arc<ElevationMap>,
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
    /// The key of the model's per-cell draws ([`Simulator::set_draws`]); None: their
    /// expectation.
    draws: Option<u64>,
    /// Whether the draws are mirrored ([`Simulator::set_mirrored`]).
    mirrored: bool,
    /// Which walk a sweep takes (see [`Walk`]).
    walk: Walk,
}

/// Which of the two walks of a sweep's cells the simulator takes. Both call the same
/// cell update and give the same results to the last bit (grid, buffer, ledger,
/// reported changes); they differ in cost only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Walk {
    /// The cells off the target height alone, which the simulator then keeps as bit
    /// sets, where the model's cell update is Algorithm 1's and the sweep is sparse
    /// (fewer than half its cells off the plane); else every swept cell. Cheapest for
    /// sweeps that stay done.
    #[default]
    Active,
    /// Every swept cell, as Algorithm 1 is written, and no bits kept: cheaper where
    /// every change is undone (PLASTR's rollouts) and the reference the other is tested
    /// against.
    Reference,
}

/// The key of the burrs' stream, apart from the sweeps' (key, sweep count).
const BURR_STREAM: u64 = u64::MAX - 1;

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
        let mut sim = Self {
            map: scene.map.clone(),
            work: scene.work_area,
            wall: scene.work_area,
            trowel,
            scene_b: scene.trowel.b,
            model,
            target_height: scene.target_height(),
            step,
            initial_volume: scene.map.volume_in(&scene.work_area.cells),
            initial: Arc::new(scene.map.clone()),
            buffer: vec![0.0; bins],
            spilled: 0.0,
            distance: 0.0,
            sweeps: 0,
            uniform_after,
            raster: Rasterizer::new(),
            scraped: Vec::new(),
            active: ActiveCells::new(scene.map.geometry()),
            walk: Walk::Active,
            draws: None,
            mirrored: false,
        };
        sim.refresh_active();
        Ok(sim)
    }

    /// The bits of the cells off the plane, computed now where the sweeps keep them
    /// (the default walk, a model whose cell update is Algorithm 1's), else left for
    /// the first sweep that needs them: a new state pays for them once, when it is
    /// set, and a sweep, even the first from a clone of it, pays only for its cells.
    fn refresh_active(&mut self) {
        if self.walk == Walk::Active && self.model.updates_cells_as_algorithm_1() {
            self.active.rebuild(self.map.data(), self.target_height);
        } else {
            self.active.mark_stale();
        }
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
        self.refresh_active();
        if let Some(b) = buffer {
            self.buffer.copy_from_slice(b);
        }
        Ok(())
    }

    /// Changes cell `index` after a sweep, for an effect the simulator does not model
    /// (the simulated world's, [`crate::real::world`]). `edit(elevation, held)`, given the
    /// cell's elevation and the buffer's total, returns the cell's new elevation and the
    /// volume it takes from the buffer (m³, at most `held`; negative: gives to it),
    /// which every bin pays in proportion (spread evenly when the buffer holds
    /// nothing). What the edit adds to or removes from the wall beyond that moves the
    /// ledger's total, as in [`Simulator::observe`]. Returns the new elevation.
    pub fn edit_cell(&mut self, index: usize, edit: impl FnOnce(f64, f64) -> (f64, f64)) -> Result<f64> {
        let cells = self.map.data().len();
        count_within("cell index", index, 0, cells - 1)?;
        let held: f64 = self.buffer.iter().sum();
        let (new, v) = edit(self.map.data()[index], held);
        finite("edited elevation", new)?;
        finite("edited buffer volume", v)?;
        if v != 0.0 {
            if held > 0.0 {
                take_from(&mut self.buffer, held, v);
            } else {
                let n = self.buffer.len() as f64;
                for b in self.buffer.iter_mut() {
                    *b -= v / n;
                }
            }
        }
        self.map.data_mut()[index] = new;
        self.active.set(index, new != self.target_height);
        Ok(new)
    }

    /// Takes `fractions[k]` of bin k off the blade, for an effect the simulator does not
    /// model (the world's plaster carried over the work area's border). The volume
    /// leaves the ledger's total, as in [`Simulator::edit_cell`]; returns it, m³.
    pub fn shed(&mut self, fractions: &[f64]) -> Result<f64> {
        let bins = self.buffer.len();
        count_within("shed fractions", fractions.len(), bins, bins)?;
        for &f in fractions {
            within("shed fraction", finite("shed fraction", f)?, 0.0, 1.0)?;
        }
        let mut shed = 0.0;
        for (b, &f) in self.buffer.iter_mut().zip(fractions) {
            let v = f * *b;
            *b -= v;
            shed += v;
        }
        Ok(shed)
    }

    /// Draws the model's per-cell randomness ([`Model::fill_failure`],
    /// [`Model::finish_spread`]) from the streams of `key` from now on, each sweep's keyed
    /// by (key, sweeps so far) and each cell's by its index: a rollout's draws, the same
    /// for every plan rolled out from one state with one key (common random numbers).
    /// None (the default): every sweep takes their expectation. Under a model without
    /// randomness it changes nothing.
    pub fn set_draws(&mut self, key: Option<u64>) {
        self.draws = key;
    }

    pub fn draws(&self) -> Option<u64> {
        self.draws
    }

    /// Mirrors the draws of the key ([`Simulator::set_draws`]): each uniform u read as
    /// 1 − u and each normal z as −z, the antithetic twin of the same key's draws. A
    /// pair of rollouts under one key, plain and mirrored, has every cell's finish
    /// offsets cancel and its failed fills at the expected rate in the mean, so a plan
    /// is not ranked by the luck of the cells it crosses.
    pub fn set_mirrored(&mut self, on: bool) {
        self.mirrored = on;
    }

    /// Which walk every sweep takes from now on; the results are the same to the last
    /// bit either way.
    pub fn set_walk(&mut self, walk: Walk) {
        self.walk = walk;
    }

    pub fn walk(&self) -> Walk {
        self.walk
    }

    /// `set_walk(Walk::Reference)` when `on`, else `set_walk(Walk::Active)`: the name
    /// of before [`Simulator::set_walk`], kept for one release.
    #[deprecated(note = "use Simulator::set_walk(Walk::Reference)")]
    pub fn use_reference_walk(&mut self, on: bool) {
        self.set_walk(if on { Walk::Reference } else { Walk::Active });
    }

    pub fn map(&self) -> &ElevationMap {
        &self.map
    }

    pub fn work_area(&self) -> &WorkArea {
        &self.work
    }

    /// The scene's work area: the wall the target plane is defined over, which
    /// [`Simulator::set_work_area`] does not change. Plaster that leaves the work area
    /// but stays in it is not lost (it lands in the next station's cells).
    pub fn wall_area(&self) -> &WorkArea {
        &self.wall
    }

    /// Plans and measures over `bounds` (x0, y0, x1, y1) of the map from now on: one
    /// station's reach on a whole wall. The target plane stays the scene's (the seams
    /// between stations meet), and V_norm is over the new area from the scene's map.
    pub fn set_work_area(&mut self, bounds: [f64; 4]) -> Result<()> {
        let work = WorkArea::new(self.map.geometry(), bounds)?;
        self.initial_volume = self.initial.volume_in(&work.cells);
        self.work = work;
        Ok(())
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
        self.work_sum(f64::abs)
    }

    /// Σ f(G − T)·ρ² over the work area (m³ for a deviation f): the paper's φ with
    /// |·| ([`Simulator::deviation`]), a planner's finish cost with its own
    /// (`crate::plan::Finish::over`).
    pub fn work_sum(&self, f: impl Fn(f64) -> f64) -> f64 {
        let g = self.map.geometry();
        let h = self.target_height;
        let data = self.map.data();
        let mut sum = 0.0;
        for (_, row) in self.work.cells.rows(g) {
            sum += data[row].iter().map(|e| f(e - h)).sum::<f64>();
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

    /// The metrics over the cells of `mask` (row-major over the map; at least one set)
    /// instead of the work area: a seam band, a station's interior, the cells no
    /// station reaches.
    pub fn metrics_in(&self, mask: &[bool]) -> Result<Metrics> {
        let cells = self.map.data().len();
        count_within("mask cells", mask.len(), cells, cells)?;
        metrics::evaluate_mask(&self.map, &self.initial, mask, self.target_height, self.distance).ok_or(Error::TooFew {
            name: "cells in the mask",
            value: 0,
            min: 1,
        })
    }

    /// Plaster volume on the cells of `mask` (row-major over the map), m³: where the
    /// ledger's grid volume lies.
    pub fn volume_in(&self, mask: &[bool]) -> Result<f64> {
        let cells = self.map.data().len();
        count_within("mask cells", mask.len(), cells, cells)?;
        // a fold from +0: an empty sum of f64 is -0, which prints as "-0 %"
        let data = self.map.data().iter().zip(mask).filter(|(_, &m)| m);
        let sum = data.fold(0.0, |a, (g, _)| a + g);
        Ok(sum * self.map.geometry().cell_area())
    }

    /// Plaster below and above the band `tolerance` either side of the target plane
    /// on the cells of `mask` (row-major over the map), m³ ([`material::balance`]).
    pub fn balance_in(&self, mask: &[bool], tolerance: f64) -> Result<Balance> {
        material::balance(&self.map, mask, self.target_height, tolerance)
    }

    /// An operator's top-up of `volume` m³ on the cells of `mask` below the target
    /// plane, off by `spread` ([`material::top_up`], drawn from `rng`): the grid gains
    /// it, so the ledger's total rises by it. Returns the volume added.
    pub fn top_up(&mut self, mask: &[bool], volume: f64, spread: f64, rng: &mut Rng) -> Result<f64> {
        let added = material::top_up(&self.map, mask, self.target_height, volume, spread, rng)?;
        let data = self.map.data_mut();
        for &(i, h) in &added {
            data[i] += h;
        }
        self.refresh_active();
        Ok(added.iter().map(|&(_, h)| h).sum::<f64>() * self.map.geometry().cell_area())
    }

    /// Whether the blade is due for the bucket ([`material::empties_blade`]): it holds
    /// [`material::MIN_RECOVERY`] or more, and the cells of `mask` (row-major over the
    /// map) hold their loss allowance over what their low cells lack without it.
    pub fn empties_blade(&self, mask: &[bool]) -> Result<bool> {
        let balance = self.balance_in(mask, 0.0)?;
        let cells = mask.iter().filter(|&&m| m).count();
        let allowance = material::loss_allowance(cells as f64 * self.map.geometry().cell_area())?;
        Ok(material::empties_blade(self.buffer.iter().sum(), balance, allowance))
    }

    /// Empties the blade into the bucket: its load, m³, leaves the ledger (recovered,
    /// not lost: the plaster is reused).
    pub fn empty_blade(&mut self) -> f64 {
        let load = self.buffer.iter().sum();
        self.buffer.iter_mut().for_each(|b| *b = 0.0);
        load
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
                fell_off: 0.0,
                lifted_off: 0.0,
                edge_spilled: 0.0,
            });
        };
        // the cells off the plane are kept for the models whose cell update is
        // Algorithm 1's: for them the walk of those cells alone gives the reference
        // walk's results to the last bit
        let keep = self.walk == Walk::Active && self.model.updates_cells_as_algorithm_1();
        if !keep {
            self.active.mark_stale();
        } else if self.active.is_stale() {
            self.active.rebuild(self.map.data(), h);
        }
        let geometry = *self.map.geometry();
        // taken out for the sweep, so the walk below can borrow the rest of `self`
        let mut rasterizer = std::mem::take(&mut self.raster);
        let mut raster = rasterizer.prepare(&rect, &geometry);
        let highest = if keep {
            raster.scan_active(&self.active, self.map.data(), h)
        } else {
            raster.scan_footprint(self.map.data(), h)
        };
        let fast = keep && (raster.active_count() as f64) < SPARSE_SHARE * raster.cell_count() as f64;
        let excess = highest.map_or(f64::NEG_INFINITY, |m| m - h);
        let pitch = t.pitch_for(excess);
        let (tau_acc, tau_dep) = (t.tau_acc(pitch) * self.model.capacity, t.tau_dep(pitch));
        let mut scraped_cells = std::mem::take(&mut self.scraped);
        scraped_cells.clear();
        let spill = self.model.edge_spill > 0.0;
        let (scraped, deposited, mut spilled, fell_off) = if spill {
            let mut keeping = KeepScraped {
                inner: &mut *observer,
                scraped: &mut scraped_cells,
            };
            self.walk_cells(&mut raster, fast, keep, (tau_acc, tau_dep), &mut keeping)
        } else {
            self.walk_cells(&mut raster, fast, keep, (tau_acc, tau_dep), &mut *observer)
        };
        let cells = raster.cell_count();
        self.raster = rasterizer;
        let mut edge_spilled = 0.0;
        if spill {
            let edges = EdgeSpill::new(start, goal, rect.length(), &self.trowel, self.model.edge_spill);
            edge_spilled = edges.apply(
                &scraped_cells,
                &mut self.map,
                &mut self.active,
                &mut self.buffer,
                h,
                observer,
            );
            spilled += edge_spilled;
        }
        self.scraped = scraped_cells;
        let m = self.model;
        let lifted_off = if m.lift_off > 0.0 {
            lift_off::apply(
                start,
                goal,
                &self.trowel,
                (m.lift_off, m.lift_off_lost),
                &mut self.map,
                &mut self.active,
                &mut self.buffer,
                h,
                observer,
            )
        } else {
            0.0
        };
        spilled += lifted_off;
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
            fell_off,
            lifted_off,
            edge_spilled,
        })
    }

    /// Algorithm 1 over the sweep's cells (see [`crate::sim::update`]): through the walk
    /// of the cells off the plane when `fast`, else through every cell, clearing the
    /// kept bits too when `keep`. Returns the volumes scraped, deposited, spilled and
    /// (of the spilled) fallen off.
    fn walk_cells<O: CellObserver>(
        &mut self,
        raster: &mut Raster,
        fast: bool,
        keep: bool,
        (tau_acc, tau_dep): (f64, f64),
        observer: &mut O,
    ) -> (f64, f64, f64, f64) {
        let (h, geometry) = (self.target_height, *self.map.geometry());
        let m = self.model;
        let drawn = self
            .draws
            .filter(|_| m.is_random())
            .map(|key| Rng::keyed(&[key, self.sweeps]).next_u64());
        // the burrs: one draw per cell for the whole run under one key
        let burr_key = match (self.draws, m.burr > 0.0) {
            (Some(key), true) => Rng::keyed(&[key, BURR_STREAM]).next_u64(),
            _ => 0,
        };
        let update = Update {
            grid: self.map.data_mut(),
            observer,
            total: self.buffer.iter().sum(),
            h,
            cell_area: geometry.cell_area(),
            tau_acc,
            tau_dep,
            deposition: m.deposition,
            residue: m.residue,
            smear: m.smear,
            fill_failure: m.fill_failure,
            edge: (m.edge_failure > 0.0).then_some(EdgeBand {
                failure: m.edge_failure,
                bounds: self.wall.bounds,
                geometry,
            }),
            finish_spread: m.finish_spread,
            burr: m.burr,
            draw_key: drawn.unwrap_or(0),
            burr_key,
            mirrored: self.mirrored,
            deposit_floor: h,
            scraped: 0.0,
            deposited: 0.0,
            spilled: 0.0,
            fell_off: 0.0,
        };
        let done = if fast {
            let held = self.buffer[0];
            let mut cells = OffPlane {
                update,
                buffer: &mut self.buffer,
                uniform_after: self.uniform_after,
                bin: 0,
                held,
            };
            raster.walk_active(&mut self.active, &mut cells);
            cells.update
        } else {
            let bits = (keep && !self.active.is_stale()).then(|| self.active.lines_mut(raster.columns()));
            let (buffer, uniform_after) = (&mut self.buffer, self.uniform_after);
            if drawn.is_some() {
                EveryCell::<_, true>::walk(update, buffer, bits, uniform_after, raster)
            } else {
                EveryCell::<_, false>::walk(update, buffer, bits, uniform_after, raster)
            }
        };
        (done.scraped, done.deposited, done.spilled, done.fell_off)
    }
}
