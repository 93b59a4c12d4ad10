//! The heuristic baselines of Table II: Random, High-to-low and Strips.
//!
//! Each is a pure function of the simulator's state and its parameters (checked once,
//! when the planner is made), so it plans the same sweep for the same state and can
//! also initialise PLASTR's horizon.

use super::{Planner, Sweep};
use crate::error::{at_least, length, Result};
use crate::rng::Rng;
use crate::sim::Simulator;

/// Random baseline: start and goal uniform in the work area, from the stream of
/// (seed, the simulator's sweep count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Random {
    pub seed: u64,
}

impl Random {
    pub fn plan(&self, sim: &Simulator) -> Sweep {
        random_sweep(sim, &[self.seed, sim.sweep_count()])
    }
}

/// High-to-low baseline: highest to lowest cell, `extension` metres added at each end,
/// clipped to the work area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HighToLow {
    extension: f64,
}

impl Default for HighToLow {
    fn default() -> Self {
        Self { extension: 0.1 }
    }
}

impl HighToLow {
    /// `extension`: a finite length ≥ 0, metres.
    pub fn new(extension: f64) -> Result<Self> {
        Ok(Self {
            extension: length("extension", extension)?,
        })
    }

    pub fn extension(&self) -> f64 {
        self.extension
    }

    pub fn plan(&self, sim: &Simulator) -> Sweep {
        high_to_low(sim, self.extension)
    }
}

/// Strips baseline over `sections` ≥ 1 vertical sections, the phase from the
/// simulator's sweep count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Strips {
    sections: usize,
}

impl Default for Strips {
    fn default() -> Self {
        Self {
            sections: Self::DEFAULT_SECTIONS,
        }
    }
}

impl Strips {
    /// The default number of sections, also that of PLASTR's Strips initialisation.
    pub const DEFAULT_SECTIONS: usize = 20;

    pub fn new(sections: usize) -> Result<Self> {
        Ok(Self {
            sections: at_least("sections", sections, 1)?,
        })
    }

    pub fn sections(&self) -> usize {
        self.sections
    }

    pub fn plan(&self, sim: &Simulator) -> Sweep {
        strips(sim, self.sections, None)
    }

    /// The sweep of phase `phase` (its parity: even collects, odd lays) instead of the
    /// simulator's sweep count's (PLASTR's initialisation of later horizon sweeps).
    pub fn plan_phase(&self, sim: &Simulator, phase: u64) -> Sweep {
        strips(sim, self.sections, Some(phase))
    }
}

/// The baselines' names as users type them (parsed by [`super::PlannerName`]).
pub const RANDOM: &str = "random";
pub const HIGH_TO_LOW: &str = "high-to-low";
pub const STRIPS: &str = "strips";

/// The baselines plan in one step, on the calling thread, and keep nothing between plans.
macro_rules! baseline_planner {
    ($($t:ty => $name:expr),*) => {$(
        impl Planner for $t {
            fn name(&self) -> String {
                $name.to_string()
            }

            fn plan_with(&mut self, sim: &Simulator, _stop: &mut dyn FnMut() -> bool) -> Option<Sweep> {
                Some(<$t>::plan(self, sim))
            }
        }
    )*};
}

baseline_planner!(Random => RANDOM, HighToLow => HIGH_TO_LOW, Strips => STRIPS);

/// Random: start and goal uniform in the work area, drawn from the stream keyed by
/// `keys` (planners key it by seed and sweep count). Redrawn while shorter than a cell.
pub(super) fn random_sweep(sim: &Simulator, keys: &[u64]) -> Sweep {
    let area = sim.work_area();
    let [x0, y0, x1, y1] = area.bounds;
    let min_len = sim.map().resolution();
    let mut rng = Rng::keyed(keys);
    let mut draw = || {
        Sweep::new(
            [rng.range(x0, x1), rng.range(y0, y1)],
            [rng.range(x0, x1), rng.range(y0, y1)],
        )
    };
    let mut s = draw();
    for _ in 0..64 {
        if s.length() >= min_len {
            return s;
        }
        s = draw();
    }
    s.at_least(min_len, area)
}

/// High-to-low: from the highest to the lowest cell of the work area (first in
/// row-major order on ties), extended by `extension` at each end, then clipped to the
/// work area. On a flat work area (highest = lowest) it sweeps along x through it.
fn high_to_low(sim: &Simulator, extension: f64) -> Sweep {
    let map = sim.map();
    let area = sim.work_area();
    let c = &area.cells;
    let g = map.geometry();
    let (mut hi, mut lo) = ((c.r0, c.c0), (c.r0, c.c0));
    let (mut vhi, mut vlo) = (f64::NEG_INFINITY, f64::INFINITY);
    for (r, row) in c.rows(g) {
        for (k, &v) in map.data()[row].iter().enumerate() {
            if v > vhi {
                (vhi, hi) = (v, (r, c.c0 + k));
            }
            if v < vlo {
                (vlo, lo) = (v, (r, c.c0 + k));
            }
        }
    }
    let (a, b) = (g.cell_center(hi.0, hi.1), g.cell_center(lo.0, lo.1));
    let [x0, y0, x1, y1] = area.bounds;
    let (a, b) = if a == b { ([x0, a[1]], [x1, a[1]]) } else { (a, b) };
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    // the extended segment a - e·u .. b + e·u, clipped (Liang–Barsky) to the area
    let (p, q) = (
        [a[0] - extension * u[0], a[1] - extension * u[1]],
        [b[0] + extension * u[0], b[1] + extension * u[1]],
    );
    let d = [q[0] - p[0], q[1] - p[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (dk, lo, hi, pk) in [(d[0], x0, x1, p[0]), (d[1], y0, y1, p[1])] {
        if dk != 0.0 {
            let (ta, tb) = ((lo - pk) / dk, (hi - pk) / dk);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    let at = |t: f64| [p[0] + t * d[0], p[1] + t * d[1]];
    Sweep::new(at(t0), at(t1)).clamped(area).at_least(g.resolution, area)
}

/// Strips: the work area in `sections` vertical sections; the sweep runs along a
/// section's centre line over the work area's height. Sweeps alternate by the
/// simulator's sweep count: even counts take the section with the most excess plaster
/// (Σ max(G − T, 0)) and sweep upwards (+y) to collect it, odd counts take the section
/// with the most missing plaster (Σ max(T − G, 0)) and sweep downwards to lay it.
/// Ties go to the leftmost section. `phase` overrides the sweep count's parity.
fn strips(sim: &Simulator, sections: usize, phase: Option<u64>) -> Sweep {
    let map = sim.map();
    let area = sim.work_area();
    let c = &area.cells;
    let g = map.geometry();
    let h = sim.target_height();
    let [x0, y0, x1, y1] = area.bounds;
    let width = (x1 - x0) / sections as f64;
    let collect = phase.unwrap_or(sim.sweep_count()) % 2 == 0;
    // per column the sum over its rows, top to bottom, then per section over its columns
    let mut column = vec![0.0; c.c1 - c.c0];
    for (_, row) in c.rows(g) {
        for (sum, &v) in column.iter_mut().zip(&map.data()[row]) {
            let d = v - h;
            *sum += if collect { d.max(0.0) } else { (-d).max(0.0) };
        }
    }
    let mut score = vec![0.0; sections];
    for (col, sum) in (c.c0..c.c1).zip(column) {
        let x = g.cell_center(0, col)[0];
        let s = (((x - x0) / width) as usize).min(sections - 1);
        score[s] += sum;
    }
    let best = score
        .iter()
        .enumerate()
        .fold(0, |b, (i, &v)| if v > score[b] { i } else { b });
    let x = x0 + (best as f64 + 0.5) * width;
    if collect {
        Sweep::new([x, y0], [x, y1])
    } else {
        Sweep::new([x, y1], [x, y0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::ElevationMap;
    use crate::sim::scene::Scene;
    use crate::sim::trowel::Trowel;

    fn scene(f: impl Fn(usize, usize) -> f64) -> Scene {
        let data = (0..100 * 200).map(|i| f(i / 200, i % 200)).collect();
        let map = ElevationMap::new(100, 200, data, 0.005, [0.0, 0.0]).unwrap();
        Scene::new(map, Some([0.1, 0.1, 0.9, 0.4]), Trowel::default(), 0.0).unwrap()
    }

    #[test]
    fn high_to_low_runs_from_the_peak_to_the_pit_extended_and_clipped() {
        // peak at cell (40, 60) -> (0.3025, 0.2025); pit at (40, 120) -> (0.6025, 0.2025)
        let s = scene(|r, c| match (r, c) {
            (40, 60) => 0.03,
            (40, 120) => 0.0,
            _ => 0.004,
        });
        let sim = Simulator::new(&s);
        let sw = high_to_low(&sim, 0.1);
        assert!(
            (sw.start[0] - 0.2025).abs() < 1e-12 && (sw.goal[0] - 0.7025).abs() < 1e-12,
            "{sw:?}"
        );
        assert!((sw.start[1] - 0.2025).abs() < 1e-12 && (sw.goal[1] - 0.2025).abs() < 1e-12);
        // extension past the work area is clipped to its edge
        let sw = high_to_low(&sim, 1.0);
        assert_eq!((sw.start[0], sw.goal[0]), (0.1, 0.9));
        // flat: along x through the (first) cell
        let flat = Simulator::new(&scene(|_, _| 0.004));
        let sw = high_to_low(&flat, 0.1);
        assert_eq!((sw.start[0], sw.goal[0]), (0.1, 0.9));
    }

    #[test]
    fn strips_alternate_between_most_excess_and_most_missing() {
        // a pile in section 3 (x in [0.22, 0.26)), a hole in section 15 (x in [0.70, 0.74))
        let s = scene(|r, c| {
            let x = (c as f64 + 0.5) * 0.005;
            if (20..80).contains(&r) && (0.225..0.255).contains(&x) {
                0.02
            } else if (20..80).contains(&r) && (0.705..0.735).contains(&x) {
                0.0
            } else {
                0.004
            }
        });
        let mut sim = Simulator::new(&s);
        let collect = strips(&sim, 20, None);
        assert!((collect.start[0] - 0.24).abs() < 1e-12 && collect.start[1] == 0.1 && collect.goal[1] == 0.4);
        sim.sweep([5.0, 5.0], [5.0, 5.0]).unwrap(); // one (empty) sweep flips the phase
        let lay = strips(&sim, 20, None);
        assert!(
            (lay.start[0] - 0.72).abs() < 1e-12 && lay.start[1] == 0.4 && lay.goal[1] == 0.1,
            "{lay:?}"
        );
        assert_eq!(strips(&sim, 20, Some(0)), collect);
    }

    #[test]
    fn bad_parameters_are_errors_not_panics() {
        assert_eq!(
            Strips::new(0).unwrap_err().to_string(),
            "sections must be at least 1, got 0"
        );
        for e in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(HighToLow::new(e)
                .unwrap_err()
                .to_string()
                .contains("extension must be a finite length >= 0"));
        }
        let sim = Simulator::new(&scene(|_, _| 0.004));
        assert_eq!(Strips::new(1).unwrap().plan(&sim), strips(&sim, 1, None));
        assert_eq!(HighToLow::new(0.0).unwrap().plan(&sim), high_to_low(&sim, 0.0));
        assert_eq!(Strips::default().sections(), 20);
        assert_eq!(HighToLow::default().extension(), 0.1);
    }

    #[test]
    fn random_sweeps_are_seeded_and_inside() {
        let sim = Simulator::new(&scene(|_, _| 0.004));
        let a = random_sweep(&sim, &[1, 0]);
        assert_eq!(a, random_sweep(&sim, &[1, 0]));
        assert_ne!(a, random_sweep(&sim, &[1, 1]));
        for k in 0..200 {
            let s = random_sweep(&sim, &[7, k]);
            assert!(s.length() >= 0.005);
            assert_eq!(s, s.clamped(sim.work_area()));
        }
    }
}
