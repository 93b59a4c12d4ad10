//! Algorithm 1's cell update, written once: [`Update::cell`] is what both walks of a
//! sweep's cells call (see [`crate::sim::raster`]), with the per-step smoothing of the
//! buffer that follows each step.
//!
//! The walks differ in what they hand over, not in the update: the reference walk
//! ([`EveryCell`]) gives every swept cell and a bin index, the walk of the cells off
//! the target height ([`OffPlane`]) only those, under a model whose cell update is
//! Algorithm 1's, holding the current bin's volume in a register while the cells stay
//! in that bin. The update is generic over both, so each walk gets its own
//! monomorphised copy with the branches it cannot take compiled out, and the same
//! arithmetic in the same order: the walks' results agree to the last bit.

use crate::rng::Rng;
use crate::sim::active::LinesMut;
use crate::sim::grid::Geometry;
use crate::sim::model::EDGE_BAND;
use crate::sim::observer::CellObserver;
use crate::sim::raster::{CellVisitor, Raster, Run, RunVisitor};

/// The deposit floor errs low by 1 nm, so round-off in it never skips a cell that the
/// exact test would fill.
const FLOOR_SLACK: f64 = 1e-9;

/// Algorithm 1 applied to the cells of one sweep, and what it moved. Volumes in m³.
pub(crate) struct Update<'a, O> {
    pub grid: &'a mut [f64],
    pub observer: &'a mut O,
    /// Σ buffer, kept up to date cell by cell (the accumulation test needs it).
    pub total: f64,
    pub h: f64,
    pub cell_area: f64,
    pub tau_acc: f64,
    pub tau_dep: f64,
    /// The model's fraction of a fill that holds where it does not fail, of an excess
    /// the blade rides over, and of a deficit it smears (read only where the walk
    /// applies the model's effects).
    pub deposition: f64,
    pub residue: f64,
    pub smear: f64,
    /// The probability that a fill fails, raised near the wall's border by `edge`:
    /// drawn per cell with draws (`DRAWN`), else its expectation taken off
    /// `deposition`.
    pub fill_failure: f64,
    pub edge: Option<EdgeBand>,
    /// With draws: the worked cells' finish spread and burr (m), the key of this
    /// sweep's per-cell draws and that of the burrs (one per cell for every sweep).
    pub finish_spread: f64,
    pub burr: f64,
    pub draw_key: u64,
    pub burr_key: u64,
    /// The draws read mirrored: 1 − u for a uniform u, −z for a normal z.
    pub mirrored: bool,
    /// No cell below this elevation can be filled in the current step: even the fullest
    /// bin cannot pay τ_dep plus its deficit. Skips the bin lookup for most bare cells
    /// in the walk of every cell.
    pub deposit_floor: f64,
    pub scraped: f64,
    pub deposited: f64,
    pub spilled: f64,
    /// The part of `spilled` that is fill which did not hold (imperfect deposition).
    pub fell_off: f64,
}

impl<O: CellObserver> Update<'_, O> {
    /// The lowest elevation a bin holding `held` can still fill (any, when it smears).
    #[inline(always)]
    fn floor_for(&self, held: f64) -> f64 {
        if self.smear > 0.0 {
            return f64::NEG_INFINITY;
        }
        self.h - (held - self.tau_dep).max(0.0) / self.cell_area - FLOOR_SLACK
    }

    /// Algorithm 1 on cell `i`, whose bin `bin` gives (asked only when the update needs
    /// it); returns whether the cell is now at the target height.
    ///
    /// `EVERY`: the walk hands every swept cell, so those at the plane and those too low
    /// for any bin to fill (the deposit floor) are skipped here, and the model's effects
    /// beyond Algorithm 1 (residue, imperfect deposition, smear) apply; otherwise the
    /// cell is off the plane and the model's update is Algorithm 1's.
    ///
    /// `DRAWN` (with `EVERY`): the model's per-cell draws, keyed by (sweep, cell), so any
    /// walk order and any plan through the cell draw the same: a fill fails outright
    /// with probability `fill_failure` (more near the border, `edge`), and a worked cell
    /// ends `finish_spread`·N(0, 1) plus its burr (keyed by the cell alone) off where
    /// the update left it, the plaster from or to its bin (no more than the
    /// bin holds, no lower than the bare wall), also where the scraped plaster spills
    /// (the blade is full).
    #[inline(always)]
    pub fn cell<'b, const EVERY: bool, const DRAWN: bool>(
        &mut self,
        i: usize,
        bin: impl FnOnce() -> &'b mut f64,
    ) -> bool {
        let (h, area) = (self.h, self.cell_area);
        let e = self.grid[i];
        // the cell's draws, made only where the update uses them (a fill, a scrape
        // into a bin): most swept cells are at the plane or too low to fill
        let cell_draws = |key: u64| Rng::keyed(&[key, i as u64]);
        if e > h {
            // the blade may ride over part of the excess (the model's residue)
            let mut new = if EVERY && self.residue > 0.0 {
                h + self.residue * (e - h)
            } else {
                h
            };
            let v = (e - new) * area;
            self.grid[i] = new;
            self.observer.changed(i, e, new);
            self.scraped += v;
            if self.total < self.tau_acc {
                let b = bin();
                *b += v;
                self.total += v;
                if DRAWN {
                    new = self.finish(i, new, b, &mut cell_draws(self.draw_key));
                }
                if EVERY {
                    self.deposit_floor = self.deposit_floor.min(self.floor_for(*b));
                }
            } else {
                self.spilled += v;
                if DRAWN {
                    // the blade still works the cell: its finish and burr stay
                    new = self.finish(i, new, bin(), &mut cell_draws(self.draw_key));
                }
            }
            return new == h;
        }
        // off the plane and not above it: below it
        if EVERY && !(e < h && e >= self.deposit_floor) {
            return false;
        }
        // what a fill takes: −(e − h)·ρ², exactly
        let need = (h - e) * area;
        let b = bin();
        if *b >= self.tau_dep + need {
            *b -= need;
            self.total -= need;
            let mut draw = DRAWN.then(|| cell_draws(self.draw_key));
            let mirrored = self.mirrored;
            let failure = if EVERY { self.failure(i) } else { 0.0 };
            let failed = draw.as_mut().is_some_and(|rng| {
                let u = rng.uniform();
                (if mirrored { 1.0 - u } else { u }) < failure
            });
            // without draws a fill's failure is its expectation (× 1 exactly for none)
            let holds = match (failed, DRAWN) {
                (true, _) => 0.0,
                (false, true) => self.deposition,
                (false, false) => self.deposition * (1.0 - failure),
            };
            if EVERY && holds < 1.0 {
                // the bin pays the whole fill; the part that does not hold is lost
                let held = holds * need;
                let new = e + held / area;
                self.grid[i] = new;
                self.observer.changed(i, e, new);
                self.deposited += held;
                self.spilled += need - held;
                self.fell_off += need - held;
                if let (Some(rng), true) = (draw.as_mut(), held > 0.0) {
                    self.finish(i, new, b, rng);
                }
                return false;
            }
            self.grid[i] = h;
            self.observer.changed(i, e, h);
            self.deposited += need;
            if let Some(rng) = draw.as_mut() {
                return self.finish(i, h, b, rng) == h;
            }
            true
        } else {
            if EVERY && self.smear > 0.0 {
                // gradual deposition: the blade smears some plaster in all the same
                let v = (self.smear * need).min(*b);
                if v > 0.0 {
                    let new = e + v / area;
                    *b -= v;
                    self.total -= v;
                    self.grid[i] = new;
                    self.observer.changed(i, e, new);
                    self.deposited += v;
                }
            }
            false
        }
    }

    /// The probability that a fill at cell `i` fails: `fill_failure`, raised near the
    /// wall's border by the model's edge failure.
    #[inline(always)]
    fn failure(&self, i: usize) -> f64 {
        match &self.edge {
            None => self.fill_failure,
            Some(e) => self.fill_failure + (1.0 - self.fill_failure) * e.failure * e.weight(i),
        }
    }

    /// A worked cell at `at` ends `finish_spread`·N(0, 1) plus its burr off it (the quantised normal,
    /// [`Rng::quantised_normal`]), from or to bin `b`
    /// (see [`Update::cell`]); returns its elevation.
    #[inline(always)]
    fn finish(&mut self, i: usize, at: f64, b: &mut f64, rng: &mut Rng) -> f64 {
        let sign = if self.mirrored { -1.0 } else { 1.0 };
        let mut off = self.finish_spread * sign * rng.quantised_normal();
        if self.burr > 0.0 {
            // the cell's own burr: the same draw whichever pass works it (the quantised
            // normal, as the finish: Box–Muller for every worked cell of every rollout
            // made a plan under the world's model 10–20 % slower, docs/results.md)
            off += self.burr * sign * Rng::keyed(&[self.burr_key, i as u64]).quantised_normal();
        }
        let dz = off.min(*b / self.cell_area).max(-at.max(0.0));
        if dz == 0.0 {
            return at;
        }
        let new = at + dz;
        let v = dz * self.cell_area;
        *b -= v;
        self.total -= v;
        self.deposited += v;
        self.grid[i] = new;
        self.observer.changed(i, at, new);
        // a bin that got plaster back may fill cells its floor skipped
        self.deposit_floor = self.deposit_floor.min(self.floor_for(*b));
        new
    }
}

/// Where fills fail more: within [`EDGE_BAND`] of the wall's border (the model's
/// `edge_failure`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct EdgeBand {
    /// The fraction of the fills `fill_failure` leaves that fail at the border.
    pub failure: f64,
    /// The wall's border (x0, y0, x1, y1), and the grid's geometry to place cells in it.
    pub bounds: [f64; 4],
    pub geometry: Geometry,
}

impl EdgeBand {
    /// The edge's weight at cell `i`: 1 at and beyond the border, falling linearly to 0
    /// at [`EDGE_BAND`] inside it.
    #[inline]
    pub fn weight(&self, i: usize) -> f64 {
        let [x, y] = self.geometry.centre_of(i);
        let [x0, y0, x1, y1] = self.bounds;
        let inside = (x - x0).min(x1 - x).min(y - y0).min(y1 - y);
        (1.0 - inside / EDGE_BAND).clamp(0.0, 1.0)
    }
}

/// The reference walk's visitor: every swept cell, with the model's effects (and its
/// draws, `DRAWN`).
pub(crate) struct EveryCell<'a, O, const DRAWN: bool> {
    pub update: Update<'a, O>,
    pub buffer: &'a mut [f64],
    /// The kept bits of the cells off the plane, cleared for each cell brought onto it
    /// (only a model that updates cells as Algorithm 1 keeps them).
    pub bits: Option<LinesMut<'a>>,
    pub uniform_after: u64,
}

impl<'a, O: CellObserver, const DRAWN: bool> EveryCell<'a, O, DRAWN> {
    /// `update` over every cell of `raster`'s sweep (the reference walk); returns it,
    /// its sums added up.
    pub fn walk(
        update: Update<'a, O>,
        buffer: &'a mut [f64],
        bits: Option<LinesMut<'a>>,
        uniform_after: u64,
        raster: &mut Raster<'_>,
    ) -> Update<'a, O> {
        let mut cells = Self {
            update,
            buffer,
            bits,
            uniform_after,
        };
        cells.update_deposit_floor();
        raster.walk(&mut cells);
        cells.update
    }

    pub fn update_deposit_floor(&mut self) {
        let fullest = self.buffer.iter().fold(0.0f64, |m, &v| m.max(v));
        self.update.deposit_floor = self.update.floor_for(fullest);
    }
}

impl<O: CellObserver, const DRAWN: bool> RunVisitor for EveryCell<'_, O, DRAWN> {
    #[inline(always)]
    fn run(&mut self, run: &Run) {
        let bins = self.buffer.len();
        let mut idx = run.first;
        for i in 0..run.len {
            let buffer = &mut *self.buffer;
            if self.update.cell::<true, DRAWN>(idx, || &mut buffer[run.bin(i, bins)]) {
                if let Some(bits) = &mut self.bits {
                    bits.clear(run.line, run.j0 + i);
                }
            }
            idx += run.stride;
        }
    }

    fn end_steps(&mut self, count: u64) {
        let (total, fullest) = smooth_steps(self.buffer, count, self.uniform_after);
        self.update.total = total;
        self.update.deposit_floor = self.update.floor_for(fullest);
    }
}

/// The walk of the cells off the plane's visitor: the same update without the model's
/// other branches and the deposit floor (a filter only), with the current bin's volume
/// held in a register while the cells stay in that bin.
pub(crate) struct OffPlane<'a, O> {
    pub update: Update<'a, O>,
    pub buffer: &'a mut [f64],
    pub uniform_after: u64,
    /// The bin the last cell fell in and its volume (`buffer[bin]` is stale meanwhile).
    pub bin: usize,
    pub held: f64,
}

impl<O: CellObserver> CellVisitor for OffPlane<'_, O> {
    #[inline(always)]
    fn cell(&mut self, i: usize, b: usize) -> bool {
        if b != self.bin {
            self.buffer[self.bin] = self.held;
            self.bin = b;
            self.held = self.buffer[b];
        }
        let held = &mut self.held;
        self.update.cell::<false, false>(i, || held)
    }

    fn end_steps(&mut self, count: u64) {
        self.buffer[self.bin] = self.held;
        self.update.total = smooth_steps(self.buffer, count, self.uniform_after).0;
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
