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

/// The sums the metrics are made of, cell by cell: one walk for any set of cells.
#[derive(Default)]
struct Sums {
    squares: f64,
    done: usize,
    cells: usize,
}

impl Sums {
    #[inline(always)]
    fn add(&mut self, g: f64, target: f64) {
        let e = g - target;
        self.squares += e * e;
        self.done += usize::from(e.abs() <= COMPLETED_TOLERANCE);
        self.cells += 1;
    }

    /// The metrics of the cells added, with V_norm = `volume` / `initial_volume`.
    fn metrics(&self, volume: f64, initial_volume: f64, trowel_distance: f64) -> Metrics {
        let n = self.cells as f64;
        Metrics {
            completed_area: self.done as f64 / n,
            v_norm: if initial_volume != 0.0 {
                volume / initial_volume
            } else {
                f64::NAN
            },
            rmse: (self.squares / n).sqrt(),
            trowel_distance,
        }
    }
}

/// Evaluates `map` against the target plane `target`; `initial_volume` is Σ G_0 · ρ².
pub fn evaluate(
    map: &ElevationMap,
    work: &WorkArea,
    target: f64,
    initial_volume: f64,
    trowel_distance: f64,
) -> Metrics {
    let data = map.data();
    let mut sums = Sums::default();
    for (_, row) in work.cells.rows(map.geometry()) {
        data[row].iter().for_each(|&g| sums.add(g, target));
    }
    sums.metrics(map.volume_in(&work.cells), initial_volume, trowel_distance)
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
    let (mut sums, mut volume, mut volume0) = (Sums::default(), 0.0, 0.0);
    for ((&g, &g0), _) in map.data().iter().zip(initial.data()).zip(mask).filter(|(_, &m)| m) {
        sums.add(g, target);
        volume += g;
        volume0 += g0;
    }
    (sums.cells > 0).then(|| sums.metrics(volume, volume0, trowel_distance))
}
