//! Planners (paper section III): the heuristic baselines of Table II and PLASTR
//! (Algorithm 2). Every planner returns sweeps whose start and goal lie in the work
//! area and that are at least one cell long, and never changes the simulator it is
//! given.

mod heuristics;
mod pi2;

pub use heuristics::{high_to_low, random_sweep, strips};
pub use pi2::{Init, Iteration, Optimizer, Pi2Config, PlanReport, Plastr};

use crate::grid::WorkArea;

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
        Self { start: [p[0], p[1]], goal: [p[2], p[3]] }
    }

    /// Both ends moved into the work area.
    fn clamped(&self, area: &WorkArea) -> Self {
        let [x0, y0, x1, y1] = area.bounds;
        let c = |p: [f64; 2]| [p[0].clamp(x0, x1), p[1].clamp(y0, y1)];
        Self { start: c(self.start), goal: c(self.goal) }
    }

    /// The sweep, lengthened about its middle to at least `min_len` where it is
    /// shorter (along x if it has no direction), kept inside the work area. Only a work
    /// area narrower than `min_len` in every direction can leave it shorter.
    fn at_least(&self, min_len: f64, area: &WorkArea) -> Self {
        let len = self.length();
        if len >= min_len {
            return *self;
        }
        let u = if len > 0.0 {
            [(self.goal[0] - self.start[0]) / len, (self.goal[1] - self.start[1]) / len]
        } else {
            [1.0, 0.0]
        };
        let m = [(self.start[0] + self.goal[0]) / 2.0, (self.start[1] + self.goal[1]) / 2.0];
        let half = min_len / 2.0;
        let s = Self::new([m[0] - u[0] * half, m[1] - u[1] * half], [m[0] + u[0] * half, m[1] + u[1] * half]).clamped(area);
        if s.length() >= min_len * (1.0 - 1e-9) {
            return s;
        }
        // against an edge: slide the sweep back inside from whichever end was cut
        let from_start = Self::new(s.start, [s.start[0] + u[0] * min_len, s.start[1] + u[1] * min_len]).clamped(area);
        let from_goal = Self::new([s.goal[0] - u[0] * min_len, s.goal[1] - u[1] * min_len], s.goal).clamped(area);
        if from_start.length() >= from_goal.length() {
            from_start
        } else {
            from_goal
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Geometry;

    #[test]
    fn short_sweeps_are_lengthened_inside_the_area() {
        let g = Geometry::new(100, 100, 0.01, [0.0, 0.0]).unwrap();
        let area = WorkArea::new(&g, [0.2, 0.2, 0.8, 0.8]).unwrap();
        for s in [
            Sweep::new([0.5, 0.5], [0.5, 0.5]),
            Sweep::new([0.2, 0.2], [0.2, 0.2]),
            Sweep::new([0.8, 0.5], [0.801, 0.5]),
            Sweep::new([0.3, 0.8], [0.3, 0.8 + 1e-4]),
        ] {
            let t = s.at_least(0.01, &area);
            assert!(t.length() >= 0.01 - 1e-12, "{s:?} -> {t:?}");
            assert_eq!(t, t.clamped(&area));
        }
        let long = Sweep::new([0.3, 0.3], [0.6, 0.7]);
        assert_eq!(long.at_least(0.01, &area), long);
    }
}
