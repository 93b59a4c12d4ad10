//! The paper's PLASTR (Algorithm 2), [`Pi2`]: receding-horizon PI²/STOMP over
//! simulator rollouts.
//!
//! Each iteration perturbs the N-sweep plan θ into K noisy copies θ + ε_k, rolls each
//! out from the current state (grid and buffer) on rayon, and moves θ by the
//! cost-weighted average of the noise, per sweep index. Rollouts never copy the grid:
//! every worker owns one scratch simulator, and a rollout undoes its changes from the
//! cells the simulator reports (see [`CellObserver`]); the terminal cost is kept
//! incrementally from the same reports, so a rollout costs what its sweeps touch.
//!
//! Determinism: every random draw comes from a stream keyed by (seed, replan,
//! iteration, k), and rollouts are independent of the worker that runs them, so a plan
//! is bit-identical for any thread count.

use super::rollout::{CostWeights, Eval, Finish, Rollouts};
use super::sampler::{PlanReport, Previous, Sampler, Search};
use super::{heuristics, Strips, Sweep};
use crate::error::{Error, Result};
use crate::fields::{Check, FieldType, Kind, Value};
use crate::rng::Rng;
use crate::sim::Simulator;

/// Key of the initialisation streams, apart from the iterations' (seed, replan, t, k).
const INIT_STREAM: u64 = u64::MAX;

/// How a horizon's sweeps are first chosen (Table II).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Init {
    /// Uniform in the work area.
    Random,
    /// The Strips heuristic, applied to the state predicted at that sweep.
    Strips,
}

impl Init {
    pub const ALL: [Init; 2] = [Init::Random, Init::Strips];
    /// Each one's name, as `ALL`.
    pub const NAMES: [&'static str; 2] = ["random", "strips"];

    pub fn name(self) -> &'static str {
        match self {
            Init::Random => "random",
            Init::Strips => "strips",
        }
    }

    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|i| i.name() == name)
            .ok_or_else(|| Error::NotOneOf {
                name: "init",
                value: name.to_string(),
                choices: "'random' or 'strips'",
            })
    }
}

crate::fields! {
    /// PLASTR's parameters. Costs are in cm³ (volumes) and metres (lengths), as in the paper.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Pi2Config("") {
        /// How the horizon's sweeps are first chosen: 'random' or 'strips' (Table II).
        init: Init = Init::Random, Check::Any;
        /// Horizon N: sweeps planned ahead.
        horizon: usize = 5, Check::Count { min: 1, max: usize::MAX };
        /// Noisy samples K per iteration.
        samples: usize = 25, Check::Count { min: 1, max: usize::MAX };
        /// Exploration noise σ on each coordinate, metres.
        sigma: f64 = 0.1, Check::FiniteNonNegative;
        /// β_V: cost per cm³ of plaster lost from work area + buffer.
        beta_v: f64 = CostWeights::DEFAULT.beta_v, CostWeights::CHECK;
        /// β_d: cost per metre swept.
        beta_d: f64 = CostWeights::DEFAULT.beta_d, CostWeights::CHECK;
        /// The planner's random stream.
        seed: u64 = 0, Check::Any;
        /// The noiseless cost has converged when its relative change stays below this...
        tolerance: f64 = 1e-3, Check::FiniteNonNegative;
        /// ...for this many iterations in a row.
        patience: usize = 3, Check::Count { min: 1, max: usize::MAX };
        /// Iterations at most per plan.
        max_iterations: usize = 30, Check::Count { min: 1, max: usize::MAX };
        /// STOMP's sensitivity (its h) on min–max normalised costs.
        sensitivity: f64 = 10.0, Check::POSITIVE;
        /// The sections of the Strips initialisation.
        sections: usize = Strips::DEFAULT_SECTIONS, Check::Count { min: 1, max: usize::MAX };
    }
}

impl FieldType for Init {
    const KIND: Kind = Kind::Choice(&Init::NAMES);
    fn to_value(self) -> Value {
        Value::Choice(self.name())
    }
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::Choice(name) => Init::from_name(name).ok(),
            _ => None,
        }
    }
}

/// Table II's PLASTR configurations by name, in the table's order: (name,
/// initialisation, horizon N); the rest as in [`Pi2Config::default`], which is 'random'.
pub const PRESETS: [(&str, Init, usize); 3] = [
    ("greedy", Init::Strips, 1),
    ("strips", Init::Strips, 5),
    ("random", Init::Random, 5),
];

impl Pi2Config {
    /// The Table II configuration `name` (see [`PRESETS`]).
    pub fn preset(name: &str) -> Result<Self> {
        let (_, init, horizon) = PRESETS
            .iter()
            .find(|(n, _, _)| *n == name)
            .ok_or_else(|| Error::Unknown {
                what: "PLASTR preset",
                name: name.to_string(),
                known: PRESETS.map(|(n, _, _)| n).join(", "),
            })?;
        Ok(Self {
            init: *init,
            horizon: *horizon,
            ..Self::default()
        })
    }

    /// The name of the preset this configuration's initialisation and horizon make:
    /// N = 1 with the Strips initialisation is 'greedy'.
    pub fn preset_name(&self) -> &'static str {
        match (self.init, self.horizon) {
            (Init::Strips, 1) => "greedy",
            (Init::Strips, _) => "strips",
            (Init::Random, _) => "random",
        }
    }

    /// β_V and β_d as the rollouts take them.
    pub fn cost(&self) -> CostWeights {
        CostWeights {
            beta_v: self.beta_v,
            beta_d: self.beta_d,
            finish: Finish::EXACT,
        }
    }

    /// The Strips heuristic of the Strips initialisation (`sections` checked by
    /// `validate`, which every planner runs).
    pub fn strips(&self) -> Strips {
        Strips::new(self.sections).unwrap_or_default()
    }
}

/// One planning problem: a state to plan from, set up once for all its iterations.
pub struct Optimizer<'p> {
    config: &'p Pi2Config,
    rollouts: Rollouts<'p>,
    /// Which plan of the episode this is: the simulator's sweep count.
    replan: u64,
}

impl<'p> Optimizer<'p> {
    pub fn new(config: &'p Pi2Config, pool: &'p rayon::ThreadPool, sim: &Simulator) -> Self {
        Self {
            config,
            rollouts: Rollouts::new(config.cost(), pool, sim),
            replan: sim.sweep_count(),
        }
    }

    /// The sweep `index` of a fresh horizon, given the sweeps before it.
    fn init_sweep(&mut self, before: &[Sweep], index: usize) -> Sweep {
        let c = self.config;
        match c.init {
            Init::Random => {
                let keys = [c.seed, self.replan, INIT_STREAM, index as u64];
                heuristics::random_sweep(self.rollouts.state(), &keys)
            }
            // strips on the state predicted after the sweeps before it
            Init::Strips => {
                let phase = self.replan + index as u64;
                self.rollouts.predicted(before, |sim| c.strips().plan_phase(sim, phase))
            }
        }
    }

    /// A fresh horizon of N sweeps.
    pub fn initial(&mut self) -> Vec<Sweep> {
        let mut plan = Vec::with_capacity(self.config.horizon);
        for i in 0..self.config.horizon {
            let s = self.init_sweep(&plan, i);
            plan.push(s);
        }
        plan
    }

    /// The previous horizon shifted by one sweep, with a new last sweep.
    pub fn shifted(&mut self, previous: &[Sweep]) -> Vec<Sweep> {
        let mut plan: Vec<Sweep> = previous[1..].to_vec();
        let last = self.init_sweep(&plan, plan.len());
        plan.push(last);
        plan
    }

    /// One iteration of Algorithm 2 at iteration number `t`: evaluates θ (noiseless)
    /// and K noisy copies, then moves θ (when `update`). Returns Q(θ) before the move
    /// and the cheapest plan evaluated (θ itself or a sample) with its cost.
    pub fn iterate(&mut self, theta: &mut [Sweep], t: u64, update: bool) -> Iteration {
        let c = self.config;
        let area = *self.rollouts.state().work_area();
        let n = theta.len();
        let mut noise: Vec<Vec<[f64; 4]>> = Vec::with_capacity(c.samples);
        let mut plans: Vec<Vec<Sweep>> = Vec::with_capacity(c.samples + 1);
        for k in 0..c.samples {
            let mut rng = Rng::keyed(&[c.seed, self.replan, t, k as u64]);
            let mut eps = Vec::with_capacity(n);
            let mut plan = Vec::with_capacity(n);
            for s in theta.iter() {
                let p = s.params();
                let e: [f64; 4] = std::array::from_fn(|_| c.sigma * rng.normal());
                let noisy = Sweep::from_params(std::array::from_fn(|j| p[j] + e[j])).clamped(&area);
                let q = noisy.params();
                // the noise actually applied, after projection into the work area
                eps.push(std::array::from_fn(|j| q[j] - p[j]));
                plan.push(noisy);
            }
            noise.push(eps);
            plans.push(plan);
        }
        plans.push(theta.to_vec());
        let evals = self.rollouts.evaluate(&plans);
        let q = evals[c.samples].total();
        // ties go to θ itself (last), then to the lowest k
        let cheapest = (0..=c.samples)
            .rev()
            .min_by(|&a, &b| evals[a].total().total_cmp(&evals[b].total()))
            .unwrap_or(c.samples);
        let best = (evals[cheapest].total(), plans.swap_remove(cheapest));
        if update {
            let weights = sweep_weights(&evals[..c.samples], c.sensitivity);
            for (i, s) in theta.iter_mut().enumerate() {
                let p = s.params();
                let delta: [f64; 4] =
                    std::array::from_fn(|j| (0..c.samples).map(|k| weights[i][k] * noise[k][i][j]).sum());
                *s = Sweep::from_params(std::array::from_fn(|j| p[j] + delta[j])).clamped(&area);
            }
        }
        Iteration { cost: q, best }
    }
}

/// What one iteration found.
pub struct Iteration {
    /// Q(θ): the noiseless cost of the plan the iteration started from.
    pub cost: f64,
    /// The cheapest plan evaluated in the iteration (θ or a sample) and its cost.
    pub best: (f64, Vec<Sweep>),
}

/// STOMP weights P_{k,i} ∝ exp(−h·(S_{k,i} − min_k S)/(max_k S − min_k S)), h the
/// sensitivity, of the
/// cost-to-go S_{k,i} = φ_k + Σ_{n≥i} q_{k,n}, per sweep index i; uniform where all
/// samples cost the same.
fn sweep_weights(evals: &[Eval], sensitivity: f64) -> Vec<Vec<f64>> {
    let n = evals.first().map_or(0, |e| e.stage.len());
    (0..n)
        .map(|i| {
            let s: Vec<f64> = evals.iter().map(|e| e.phi + e.stage[i..].iter().sum::<f64>()).collect();
            weights(&s, sensitivity)
        })
        .collect()
}

/// exp(−h·(s − min)/(max − min)), h the sensitivity, over the finite costs, normalised; a sample that
/// could not be simulated (infinite cost) gets no weight; equal costs share it evenly.
fn weights(s: &[f64], sensitivity: f64) -> Vec<f64> {
    let finite = s.iter().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let span = hi - lo;
    let w: Vec<f64> = if lo > hi {
        vec![1.0; s.len()] // nothing finite: no preference
    } else if span > 0.0 {
        s.iter()
            .map(|&v| {
                if v.is_finite() {
                    (-sensitivity * (v - lo) / span).exp()
                } else {
                    0.0
                }
            })
            .collect()
    } else {
        s.iter().map(|v| f64::from(u8::from(v.is_finite()))).collect()
    };
    let total: f64 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

/// The paper's PLASTR planner (Algorithm 2): PI² with a warm start, the previous
/// horizon, kept for the episode.
pub type Pi2 = Sampler<Pi2Config>;

impl Search for Pi2Config {
    fn validate(&self) -> Result<()> {
        Pi2Config::validate(self)
    }

    /// The Table II name: plastr-greedy (strips init, N = 1), plastr-strips, plastr-random.
    fn name(&self) -> String {
        format!("plastr-{}", self.preset_name())
    }

    /// The horizon is warm-started from the previous plan when `sim` is one sweep
    /// further than it was then (shifted, new last sweep initialised) or at the same
    /// sweep (the same horizon again); otherwise it starts fresh.
    fn search(
        &self,
        pool: &rayon::ThreadPool,
        sim: &Simulator,
        previous: Option<&Previous>,
        stop: &mut dyn FnMut() -> bool,
    ) -> Option<PlanReport> {
        let c = self;
        let replan = sim.sweep_count();
        let mut opt = Optimizer::new(c, pool, sim);
        let mut theta = match previous {
            Some((at, prev)) if *at + 1 == replan && prev.horizon.len() == c.horizon => opt.shifted(&prev.horizon),
            Some((at, prev)) if *at == replan && prev.horizon.len() == c.horizon => prev.horizon.clone(),
            _ => opt.initial(),
        };
        let (mut best, mut best_q) = (theta.clone(), f64::INFINITY);
        let mut costs = Vec::new();
        let mut calm = 0;
        for t in 0..c.max_iterations as u64 {
            if stop() {
                return None;
            }
            let last_iteration = t + 1 == c.max_iterations as u64;
            let Iteration {
                cost: q,
                best: (cheapest_q, cheapest),
            } = opt.iterate(&mut theta, t, !last_iteration);
            // every sample is a fully evaluated plan: keep the cheapest one seen
            if cheapest_q < best_q {
                (best, best_q) = (cheapest, cheapest_q);
            }
            if let Some(&prev) = costs.last() {
                let change: f64 = (prev - q) / f64::max(f64::abs(prev), 1e-12);
                calm = if change.abs() < c.tolerance { calm + 1 } else { 0 };
            }
            costs.push(q);
            if calm >= c.patience {
                break;
            }
        }
        Some(PlanReport {
            horizon: best,
            iterations: costs.len(),
            costs,
            best_cost: best_q,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;
    use crate::sim::scene::{Scene, DEFAULT_NU};
    use crate::sim::trowel::Trowel;

    fn sim(i: usize) -> Simulator {
        let s = scenario::builtin(scenario::Suite::Margin, i).unwrap();
        Simulator::new(&Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap())
    }

    fn eval(phi: f64, stage: &[f64]) -> Eval {
        Eval {
            phi,
            stage: stage.to_vec(),
            fell_off: 0.0,
            shortfall: 0.0,
            spared: 0.0,
        }
    }

    #[test]
    fn weights_match_a_hand_worked_example() {
        // S = 1, 2, 3 -> normalised 0, 0.5, 1 -> exp(0), exp(-5), exp(-10), normalised
        let w = weights(&[1.0, 2.0, 3.0], 10.0);
        let z = 1.0 + (-5f64).exp() + (-10f64).exp();
        let want = [1.0 / z, (-5f64).exp() / z, (-10f64).exp() / z];
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
        assert_eq!(weights(&[4.0, 4.0], 10.0), vec![0.5, 0.5]);
        assert_eq!(weights(&[1.0, f64::INFINITY], 10.0), vec![1.0, 0.0]);
        // cost-to-go per sweep index: S_{k,0} = phi + q0 + q1, S_{k,1} = phi + q1
        let e = [eval(10.0, &[1.0, 5.0]), eval(12.0, &[3.0, 0.0])];
        let w = sweep_weights(&e, 10.0);
        // index 0: S = 16, 15 -> sample 1 best; index 1: S = 15, 12 -> sample 1 best
        assert!(w[0][1] > 0.99 && w[1][1] > 0.99);
        assert!((w[0][0] - (-10f64).exp() / (1.0 + (-10f64).exp())).abs() < 1e-15);
    }

    #[test]
    fn plans_are_identical_for_any_thread_count() {
        let s = sim(4);
        let cfg = Pi2Config {
            max_iterations: 4,
            ..Pi2Config::default()
        };
        let mut a = Pi2::new(cfg.clone(), 1).unwrap();
        let mut b = Pi2::new(cfg, 3).unwrap();
        let (pa, pb) = (a.plan(&s), b.plan(&s));
        assert_eq!(pa, pb);
        assert_eq!(a.report(), b.report());
    }

    #[test]
    fn a_plan_never_changes_the_simulator_and_stays_in_the_work_area() {
        let s = sim(5);
        let before = s.clone();
        for preset in ["greedy", "strips", "random"] {
            let mut p = Pi2::new(
                Pi2Config {
                    max_iterations: 3,
                    ..Pi2Config::preset(preset).unwrap()
                },
                2,
            )
            .unwrap();
            let sw = p.plan(&s);
            assert_eq!(s.map(), before.map());
            assert_eq!(s.buffer(), before.buffer());
            let r = p.report().unwrap();
            for h in &r.horizon {
                assert_eq!(*h, h.clamped(s.work_area()));
            }
            assert!(sw.length() >= s.map().resolution());
            assert!(r.best_cost <= r.costs.iter().cloned().fold(f64::INFINITY, f64::min));
        }
    }

    #[test]
    fn the_horizon_is_shifted_after_a_sweep() {
        let mut s = sim(6);
        let mut p = Pi2::new(
            Pi2Config {
                init: Init::Strips,
                max_iterations: 2,
                ..Pi2Config::default()
            },
            2,
        )
        .unwrap();
        let first = p.plan(&s);
        let prev = p.report().unwrap().horizon.clone();
        s.sweep(first.start, first.goal).unwrap();
        let mut opt = Optimizer::new(p.config(), p.pool(), &s);
        let shifted = opt.shifted(&prev);
        assert_eq!(&shifted[..4], &prev[1..]);
        // the new last sweep is the strips sweep on the state predicted after the others
        let mut predicted = s.clone();
        for w in &shifted[..4] {
            predicted.sweep(w.start, w.goal).unwrap();
        }
        assert_eq!(
            shifted[4],
            Strips::default().plan_phase(&predicted, s.sweep_count() + 4)
        );
    }

    #[test]
    fn on_a_finished_wall_the_optimum_is_the_shortest_sweep() {
        // flat at the target (nu = 0): sweeps change nothing, so Q = beta_d * sum of
        // lengths, whose optimum is zero length; PI² must shrink the horizon towards it
        let map = crate::ElevationMap::new(150, 200, vec![0.004; 150 * 200], 0.005, [0.0, 0.0]).unwrap();
        let s = Simulator::new(&Scene::new(map, None, Trowel::default(), 0.0).unwrap());
        let mut p = Pi2::new(
            Pi2Config {
                max_iterations: 40,
                patience: 40,
                ..Pi2Config::default()
            },
            2,
        )
        .unwrap();
        p.plan(&s);
        let r = p.report().unwrap();
        let length: f64 = r.horizon.iter().map(Sweep::length).sum();
        assert!((r.best_cost - 2.0 * length).abs() < 1e-9, "Q is the length cost alone");
        assert!(r.costs.iter().all(|&q| r.best_cost <= q));
        assert!(r.best_cost < 0.2 * r.costs[0], "{:?}", r.costs);
    }

    #[test]
    fn optimising_lowers_the_noiseless_cost() {
        let s = sim(7);
        let mut p = Pi2::new(
            Pi2Config {
                horizon: 1,
                max_iterations: 25,
                patience: 25,
                ..Pi2Config::default()
            },
            2,
        )
        .unwrap();
        p.plan(&s);
        let r = p.report().unwrap();
        assert!(r.best_cost < r.costs[0] * 0.99, "{:?}", r.costs);
        assert!(r.costs.windows(2).filter(|w| w[1] < w[0]).count() >= 3);
    }

    #[test]
    fn bad_configs_are_refused() {
        for bad in [
            Pi2Config {
                samples: 0,
                ..Pi2Config::default()
            },
            Pi2Config {
                horizon: 0,
                ..Pi2Config::default()
            },
            Pi2Config {
                sigma: -0.1,
                ..Pi2Config::default()
            },
            Pi2Config {
                beta_v: f64::NAN,
                ..Pi2Config::default()
            },
        ] {
            assert!(Pi2::new(bad, 1).is_err());
        }
        assert!(Pi2::new(Pi2Config::default(), 0).is_err());
        assert!(Pi2Config::preset("fast")
            .unwrap_err()
            .to_string()
            .contains("unknown PLASTR preset 'fast'"));
        assert_eq!(Pi2Config::preset("random").unwrap(), Pi2Config::default());
        for (name, _, _) in PRESETS {
            assert_eq!(Pi2Config::preset(name).unwrap().preset_name(), name);
        }
    }
}
