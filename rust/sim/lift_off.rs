//! The model's lift-off ([`crate::sim::Model`]'s `lift_off`, `lift_off_lost`): where a
//! sweep ends the trowel lifts off the wall, and part of each bin's load falls from the
//! blade onto the strip of cells that load sat on, the trowel's `b` ahead of the
//! trailing edge; what falls off the map, and the share of the rest that does not stick,
//! is lost.

use crate::sim::active::ActiveCells;
use crate::sim::grid::ElevationMap;
use crate::sim::observer::CellObserver;
use crate::sim::spill::lay;
use crate::sim::trowel::Trowel;

/// Points per side of the lattice that measures the share of a bin's strip over the map.
const LATTICE: usize = 8;

/// Drops `fraction` of each bin of `buffer` where the sweep from `start` ends at `goal`
/// (by `trowel`): evenly onto the cells whose centres lie in the bin's strip of the zone
/// ahead of the trailing edge, less the part of the strip off the map and `lost` of the
/// rest. Each change is told to `observer` and kept in `active` against the target
/// height `plane`. Returns the volume lost, m³.
#[allow(clippy::too_many_arguments)]
pub(crate) fn apply<O: CellObserver>(
    start: [f64; 2],
    goal: [f64; 2],
    trowel: &Trowel,
    (fraction, lost): (f64, f64),
    map: &mut ElevationMap,
    active: &mut ActiveCells,
    buffer: &mut [f64],
    plane: f64,
    observer: &mut O,
) -> f64 {
    let (dx, dy) = (goal[0] - start[0], goal[1] - start[1]);
    let len = dx.hypot(dy);
    if len <= 0.0 || fraction <= 0.0 {
        return 0.0;
    }
    let (u, n) = ([dx / len, dy / len], [-dy / len, dx / len]);
    let g = *map.geometry();
    let (half, bw, depth, bins) = (trowel.width / 2.0, trowel.bin_width(), trowel.b, trowel.bins);
    let at = |s: f64, l: f64| [goal[0] + s * u[0] + l * n[0], goal[1] + s * u[1] + l * n[1]];
    // the cells whose centres lie in each bin's strip of the zone
    let mut strips = vec![Vec::new(); bins];
    let corners = [at(0.0, -half), at(0.0, half), at(depth, -half), at(depth, half)];
    let (lo, hi) = corners
        .iter()
        .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), c| {
            ([lo[0].min(c[0]), lo[1].min(c[1])], [hi[0].max(c[0]), hi[1].max(c[1])])
        });
    let span = |lo: f64, hi: f64, o: f64, count: usize| {
        let first = ((lo - o) / g.resolution - 0.5).ceil().max(0.0) as usize;
        let last = (((hi - o) / g.resolution - 0.5).floor() + 1.0).clamp(0.0, count as f64) as usize;
        first..last.max(first)
    };
    for r in span(lo[1], hi[1], g.origin[1], g.rows) {
        for c in span(lo[0], hi[0], g.origin[0], g.cols) {
            let p = g.cell_center(r, c);
            let d = [p[0] - goal[0], p[1] - goal[1]];
            let (s, l) = (d[0] * u[0] + d[1] * u[1], d[0] * n[0] + d[1] * n[1]);
            if (0.0..depth).contains(&s) && (-half..half).contains(&l) {
                let k = (((l + half) / bw) as usize).min(bins - 1);
                strips[k].push(g.index(r, c));
            }
        }
    }
    let [ex0, ey0, ex1, ey1] = g.extent();
    let area = g.cell_area();
    let mut gone = 0.0;
    for (k, cells) in strips.iter().enumerate() {
        let load = buffer[k] * fraction;
        if load <= 0.0 {
            continue;
        }
        buffer[k] -= load;
        // the share of the strip over the map, from a lattice of points in it
        let on = (0..LATTICE * LATTICE)
            .filter(|j| {
                let s = (j / LATTICE) as f64 + 0.5;
                let l = (j % LATTICE) as f64 + 0.5;
                let p = at(s / LATTICE as f64 * depth, -half + (k as f64 + l / LATTICE as f64) * bw);
                (ex0..ex1).contains(&p[0]) && (ey0..ey1).contains(&p[1])
            })
            .count() as f64
            / (LATTICE * LATTICE) as f64;
        let kept = if cells.is_empty() {
            0.0
        } else {
            load * on * (1.0 - lost)
        };
        let dz = kept / cells.len().max(1) as f64 / area;
        for &i in cells.iter().filter(|_| dz > 0.0) {
            lay(i, dz, map, active, plane, observer);
        }
        gone += load - kept;
    }
    gone
}

/// The share of the zone a sweep from `start` to `goal` drops its lift-off onto (the
/// trowel's `b` ahead of the trailing edge, its width) that lies over the map of
/// `geometry`, by the lattice [`apply`] measures each bin's strip with: 0 where all of
/// it falls off the map, so that no map shows what the lift-off loses on the wall.
pub fn share_on_map(start: [f64; 2], goal: [f64; 2], trowel: &Trowel, geometry: &crate::sim::Geometry) -> f64 {
    let (dx, dy) = (goal[0] - start[0], goal[1] - start[1]);
    let len = dx.hypot(dy);
    if len <= 0.0 {
        return 0.0;
    }
    let (u, n) = ([dx / len, dy / len], [-dy / len, dx / len]);
    let (half, depth) = (trowel.width / 2.0, trowel.b);
    let [ex0, ey0, ex1, ey1] = geometry.extent();
    let side = LATTICE * trowel.bins;
    let on = (0..LATTICE * side)
        .filter(|j| {
            let s = ((j / side) as f64 + 0.5) / LATTICE as f64 * depth;
            let l = -half + ((j % side) as f64 + 0.5) / side as f64 * trowel.width;
            let p = [goal[0] + s * u[0] + l * n[0], goal[1] + s * u[1] + l * n[1]];
            (ex0..ex1).contains(&p[0]) && (ey0..ey1).contains(&p[1])
        })
        .count();
    on as f64 / (LATTICE * side) as f64
}
