//! Planners (paper section III): the heuristic baselines of Table II, the paper's
//! PLASTR ([`Pi2`], Algorithm 2) and the project's own planner `plastr` ([`Elites`]).
//! Every planner is a [`Planner`]; [`by_name`] makes one from the name users type.
//! Every planner returns sweeps whose start and goal lie in the work area and that are
//! at least one cell long, and never changes the simulator it is given.

mod elites;
mod heuristics;
mod pi2;
mod pool;
mod registry;
mod rollout;
mod sampler;

pub use elites::{Elites, ElitesConfig, Mechanisms};
pub use heuristics::{HighToLow, Random, Strips};
pub use pi2::{Init, Iteration, Optimizer, Pi2, Pi2Config, PRESETS};
pub use pool::{threads, MAX_THREADS};
pub use registry::{by_name, names, PlannerName};
pub use rollout::{CostWeights, Finish};
pub use sampler::{PlanReport, Previous, Sampler, Search};

use crate::sim::grid::WorkArea;
use crate::sim::Simulator;

/// A planner: the next sweep for a simulator's state.
pub trait Planner: Send + Sync {
    /// The name users type for it (`"strips"`, `"plastr-greedy"`, `"plastr-no-refine"`).
    fn name(&self) -> String;

    /// The next sweep for `sim`'s state; `sim` is not changed. `stop` is asked between
    /// iterations of a long plan; when it says yes, planning ends and `None` is returned.
    fn plan_with(&mut self, sim: &Simulator, stop: &mut dyn FnMut() -> bool) -> Option<Sweep>;

    /// [`Planner::plan_with`] without interruption.
    fn plan(&mut self, sim: &Simulator) -> Sweep {
        self.plan_with(sim, &mut || false).expect("never stopped")
    }

    /// Forgets what earlier plans left (a new episode).
    fn reset(&mut self) {}

    /// What the last plan did, for planners that optimise.
    fn report(&self) -> Option<&PlanReport> {
        None
    }

    /// The worker threads it plans on.
    fn threads(&self) -> usize {
        1
    }

    /// Whether nothing is left to do on `sim`'s state by this planner's own measure,
    /// so an episode can end before its last action. Only the project's planner says
    /// so (on a wall at the target everywhere); the baselines and PI² keep to the
    /// paper's fixed number of actions.
    fn finished(&self, _sim: &Simulator) -> bool {
        false
    }
}

/// An action θ = (x_start, y_start, x_goal, y_goal): a straight sweep of the trailing
/// edge's centre, metres, map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    pub start: [f64; 2],
    pub goal: [f64; 2],
}

impl Sweep {
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> Self {
        Self { start, goal }
    }

    pub fn length(&self) -> f64 {
        (self.goal[0] - self.start[0]).hypot(self.goal[1] - self.start[1])
    }

    fn params(&self) -> [f64; 4] {
        [self.start[0], self.start[1], self.goal[0], self.goal[1]]
    }

    fn from_params(p: [f64; 4]) -> Self {
        Self {
            start: [p[0], p[1]],
            goal: [p[2], p[3]],
        }
    }

    /// Both ends moved into the work area.
    fn clamped(&self, area: &WorkArea) -> Self {
        let [x0, y0, x1, y1] = area.bounds;
        let c = |p: [f64; 2]| [p[0].clamp(x0, x1), p[1].clamp(y0, y1)];
        Self {
            start: c(self.start),
            goal: c(self.goal),
        }
    }

    /// The sweep, lengthened to `min_len` about its middle where it is shorter, moved
    /// (not cut) to lie inside the work area. If it cannot fit in its own direction
    /// (along x if it has none), it turns along the work area's longer side; only a
    /// work area shorter than `min_len` both ways gets its diagonal instead.
    fn at_least(&self, min_len: f64, area: &WorkArea) -> Self {
        let len = self.length();
        if len >= min_len {
            return *self;
        }
        let [x0, y0, x1, y1] = area.bounds;
        let u = if len > 0.0 {
            [
                (self.goal[0] - self.start[0]) / len,
                (self.goal[1] - self.start[1]) / len,
            ]
        } else {
            [1.0, 0.0]
        };
        let m = [
            (self.start[0] + self.goal[0]) / 2.0,
            (self.start[1] + self.goal[1]) / 2.0,
        ];
        // a segment of length min_len along d about m, shifted into the area if it fits
        let fitted = |d: [f64; 2]| {
            let half = [d[0] * min_len / 2.0, d[1] * min_len / 2.0];
            let mut c = m;
            for (k, (lo, hi)) in [(x0, x1), (y0, y1)].into_iter().enumerate() {
                let reach = half[k].abs();
                if 2.0 * reach > hi - lo {
                    return None;
                }
                c[k] = c[k].clamp(lo + reach, hi - reach);
            }
            let s = Self::new([c[0] - half[0], c[1] - half[1]], [c[0] + half[0], c[1] + half[1]]);
            Some(s.clamped(area)) // only round-off can reach past an edge
        };
        // along the longer side, keeping the sweep's sense of travel on that axis
        let sense = |v: f64| if v < 0.0 { -1.0 } else { 1.0 };
        let side = if x1 - x0 >= y1 - y0 {
            [sense(u[0]), 0.0]
        } else {
            [0.0, sense(u[1])]
        };
        fitted(u)
            .or_else(|| fitted(side))
            .unwrap_or_else(|| Self::new([x0, y0], [x1, y1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::Geometry;

    #[test]
    fn short_sweeps_are_lengthened_inside_the_area() {
        let g = Geometry::new(100, 100, 0.01, [0.0, 0.0]).unwrap();
        let area = WorkArea::new(&g, [0.2, 0.2, 0.8, 0.8]).unwrap();
        for s in [
            Sweep::new([0.5, 0.5], [0.5, 0.5]),
            Sweep::new([0.2, 0.2], [0.2, 0.2]),
            Sweep::new([0.8, 0.5], [0.801, 0.5]),
            Sweep::new([0.3, 0.8], [0.3, 0.8 + 1e-4]),
            // into a corner, steeply: cannot be slid along its own direction
            Sweep::new([0.2, 0.795], [0.2007, 0.8]),
        ] {
            let t = s.at_least(0.01, &area);
            assert!(t.length() >= 0.01 - 1e-12, "{s:?} -> {t:?}");
            assert_eq!(t, t.clamped(&area));
        }
        // a work area two cells wide: steep short sweeps turn along it when they must
        let narrow = WorkArea::new(&g, [0.0, 0.1, 0.02, 0.4]).unwrap();
        let t = Sweep::new([0.0, 0.3], [0.0199, 0.3001]).at_least(0.025, &narrow);
        assert!(t.length() >= 0.025 - 1e-12 && t == t.clamped(&narrow), "{t:?}");
        // smaller than min_len both ways: the diagonal
        let tiny = WorkArea::new(&g, [0.0, 0.0, 0.02, 0.02]).unwrap();
        let t = Sweep::new([0.01, 0.01], [0.01, 0.01]).at_least(0.05, &tiny);
        assert_eq!(t, Sweep::new([0.0, 0.0], [0.02, 0.02]));
        let long = Sweep::new([0.3, 0.3], [0.6, 0.7]);
        assert_eq!(long.at_least(0.01, &area), long);
    }
}
