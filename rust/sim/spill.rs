//! The model's lateral edge spill (the paper's future work, [`crate::sim::Model`]'s
//! `edge_spill`): after a sweep, part of what the cells along the trowel's side edges
//! gave leaves the buffer sideways and lands just beyond the edge.

use crate::sim::active::ActiveCells;
use crate::sim::grid::ElevationMap;
use crate::sim::observer::CellObserver;
use crate::sim::trowel::Trowel;

/// Passes changes on and keeps the scraped ones, for the edge spill after the sweep.
pub(crate) struct KeepScraped<'o, O> {
    pub inner: &'o mut O,
    pub scraped: &'o mut Vec<(usize, f64, f64)>,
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

/// The edge spill of one sweep: where its side edges run and what share spills.
pub(crate) struct EdgeSpill {
    start: [f64; 2],
    /// Unit direction of motion.
    u: [f64; 2],
    /// Half the trowel's width, and the lateral offset beyond which a cell lies within
    /// one bin of a side edge.
    half: f64,
    edge: f64,
    fraction: f64,
}

impl EdgeSpill {
    /// For a sweep of `length` from `start` to `goal` by `trowel`, spilling `fraction`.
    pub fn new(start: [f64; 2], goal: [f64; 2], length: f64, trowel: &Trowel, fraction: f64) -> Self {
        let u = if length > 0.0 {
            [(goal[0] - start[0]) / length, (goal[1] - start[1]) / length]
        } else {
            [0.0, 1.0]
        };
        let half = trowel.width / 2.0;
        Self {
            start,
            u,
            half,
            edge: half - trowel.bin_width(),
            fraction,
        }
    }

    /// Spills from the cells the sweep scraped (`scraped`: index, old, new): the fraction
    /// of what each cell within one bin of a side edge gave is taken from `buffer` (from
    /// each bin in proportion) and laid one cell beyond that edge, each change told to
    /// `observer` and kept in `active` against the target height `plane`. Returns what
    /// fell off the map, m³.
    pub fn apply<O: CellObserver>(
        &self,
        scraped: &[(usize, f64, f64)],
        map: &mut ElevationMap,
        active: &mut ActiveCells,
        buffer: &mut [f64],
        plane: f64,
        observer: &mut O,
    ) -> f64 {
        let g = *map.geometry();
        let area = g.cell_area();
        let ([ux, uy], start, half) = (self.u, self.start, self.half);
        let mut off_map = 0.0;
        for &(i, old, new) in scraped {
            let [x, y] = g.centre_of(i);
            let s = ux * (y - start[1]) - uy * (x - start[0]); // left of the motion is +
            if s.abs() <= self.edge {
                continue;
            }
            let held: f64 = buffer.iter().sum();
            let take = (self.fraction * (old - new) * area).min(held);
            if take <= 0.0 {
                continue;
            }
            take_from(buffer, held, take);
            // just outside the edge: move sideways to one cell beyond it
            let out = s.signum() * (half + g.resolution) - s;
            match g.cell_at(x - uy * out, y + ux * out) {
                Some((r, c)) => lay(g.index(r, c), take / area, map, active, plane, observer),
                None => off_map += take,
            }
        }
        off_map
    }
}

/// Lays `dz` (m) of plaster that left the blade outside the walk (edge spill, lift-off)
/// on cell `i` of `map`, keeping it in `active` against the target height `plane` and
/// telling `observer`.
#[inline]
pub(crate) fn lay<O: CellObserver>(
    i: usize,
    dz: f64,
    map: &mut ElevationMap,
    active: &mut ActiveCells,
    plane: f64,
    observer: &mut O,
) {
    let before = map.data()[i];
    let after = before + dz;
    map.data_mut()[i] = after;
    active.set(i, after != plane);
    observer.changed(i, before, after);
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
