//! The paper's metrics (eqs. 6, 7 and completed area) over the work area.

use crate::sim::grid::{ElevationMap, WorkArea};

/// A cell is complete when it lies within this distance of the target, metres (±2 mm).
pub const COMPLETED_TOLERANCE: f64 = 0.002;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Fraction of work-area cells with |G − T| ≤ 2 mm.
    pub completed_area: f64,
    /// Σ G_t / Σ G_0 over the work area (eq. 6); NaN when the initial map holds no plaster.
    pub v_norm: f64,
    /// sqrt(mean (G − T)²) over the work area (eq. 7), metres.
    pub rmse: f64,
    /// Sum of the lengths of all sweeps so far, metres.
    pub trowel_distance: f64,
}

/// Evaluates `map` against the target plane `target`; `initial_volume` is Σ G_0 · ρ².
pub fn evaluate(
    map: &ElevationMap,
    work: &WorkArea,
    target: f64,
    initial_volume: f64,
    trowel_distance: f64,
) -> Metrics {
    let c = &work.cells;
    let data = map.data();
    let (mut sq, mut done) = (0.0, 0usize);
    for (_, row) in c.rows(map.geometry()) {
        for &g in &data[row] {
            let e = g - target;
            sq += e * e;
            done += usize::from(e.abs() <= COMPLETED_TOLERANCE);
        }
    }
    let n = c.count() as f64;
    let volume = map.volume_in(c);
    Metrics {
        completed_area: done as f64 / n,
        v_norm: if initial_volume != 0.0 {
            volume / initial_volume
        } else {
            f64::NAN
        },
        rmse: (sq / n).sqrt(),
        trowel_distance,
    }
}

/// As [`evaluate`] over the cells of `mask` (row-major, the map's length) against the
/// initial map `initial`; None when the mask holds no cell.
pub fn evaluate_mask(
    map: &ElevationMap,
    initial: &ElevationMap,
    mask: &[bool],
    target: f64,
    trowel_distance: f64,
) -> Option<Metrics> {
    let (mut sq, mut done, mut n, mut volume, mut volume0) = (0.0, 0usize, 0usize, 0.0, 0.0);
    for ((&g, &g0), _) in map.data().iter().zip(initial.data()).zip(mask).filter(|(_, &m)| m) {
        let e = g - target;
        sq += e * e;
        done += usize::from(e.abs() <= COMPLETED_TOLERANCE);
        n += 1;
        volume += g;
        volume0 += g0;
    }
    (n > 0).then(|| Metrics {
        completed_area: done as f64 / n as f64,
        v_norm: if volume0 != 0.0 { volume / volume0 } else { f64::NAN },
        rmse: (sq / n as f64).sqrt(),
        trowel_distance,
    })
}
