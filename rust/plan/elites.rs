//! Elite search: the project's own planner (`plastr`), over the same simulator and the
//! same cost as PLASTR (terminal Σ |G − T| plus β_V·ΔV + β_d·d per sweep).
//!
//! Where PI² moves one plan by a cost-weighted average of noise, this keeps a set of
//! elites, the cheapest plans found so far, and samples around each of them with noise
//! that shrinks every iteration (an evolution strategy with several parents, after iCEM,
//! Pinneri et al. 2020, which keeps elites across iterations). It starts from a
//! population that mixes random sweeps with sweeps that the state suggests (from piles
//! to hollows, lanes across the area, a one-cell "idle" sweep that changes nothing),
//! and ends with a pattern search on the best sweep's centre and half-vector. Plaster
//! lost beyond what the wall can spare is charged once more (`conserve`).
//! [`Mechanisms`] switches each part for the ablation; docs/results.md has it, and
//! what was tried and dropped.
//!
//! Determinism: every random draw comes from a stream keyed by (seed, replan,
//! iteration, k), every ranking breaks ties by the candidate's position, and rollouts
//! do not depend on the thread, so a plan is bit-identical for any thread count.

use super::rollout::{CostWeights, Eval, Finish, Rollouts};
use super::sampler::{PlanReport, Previous, Sampler, Search};
use super::Sweep;
use crate::error::{Error, Result};
use crate::fields::Check;
use crate::rng::Rng;
use crate::sim::Simulator;

/// Key of the initial population's random stream, apart from the iterations'.
const INIT_STREAM: u64 = u64::MAX;
/// Key of the stream the rollouts' draws are keyed from, per plan.
const DRAW_STREAM: u64 = u64::MAX - 1;
/// The most draws per candidate (a typo guard: each is a rollout).
pub const MAX_DRAWS: usize = 1024;

/// The planner's name, `plastr.planner("plastr")`.
pub const NAME: &str = "plastr";

/// The parts of the search, each switchable for the ablation (all on by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mechanisms {
    /// Seed the first population with sweeps the state suggests (else random only).
    pub suggested: bool,
    /// Keep the elites across iterations (else each iteration's elites are its children).
    pub keep_elites: bool,
    /// Shrink the noise by `anneal` after each iteration (else it stays at `sigma`).
    pub anneal: bool,
    /// A pattern search on the best plan at the end.
    pub refine: bool,
    /// Rank plans that lose plaster the wall cannot spare (see `Eval::shortfall`) as
    /// if that loss were charged once more: the hole it leaves can never be filled, but
    /// a one-sweep φ cannot see that. Under the paper's φ only (`finish_tolerance` 0).
    pub conserve: bool,
    /// Do not charge β_V for the fill that falls off under a model whose deposition is
    /// below 1: any plan that fills loses it, whichever cells it fills, so charging it
    /// only makes filling look dearer than it gains (at β_V = 2 a fill of which less
    /// than 2/3 holds costs more than it lowers φ; docs/design.md). The spare that
    /// *conserve* reckons with already counts it.
    pub free_fill: bool,
    /// On a station of a whole wall, do not charge β_V for plaster lost that neither
    /// the station nor the wall needs (both hold more than fills them to the target,
    /// `Eval::spared`): a station that holds more than its share must shed it to be
    /// finished, and the blade carries only so much to the next one. On one work area
    /// (the paper's setting) nothing is spared and the cost is the paper's.
    pub free_surplus: bool,
}

impl Default for Mechanisms {
    fn default() -> Self {
        Self {
            suggested: true,
            keep_elites: true,
            anneal: true,
            refine: true,
            conserve: true,
            free_fill: true,
            free_surplus: true,
        }
    }
}

impl Mechanisms {
    /// Each mechanism by name, in declaration order.
    pub const NAMES: [&'static str; 7] = [
        "suggested",
        "keep_elites",
        "anneal",
        "refine",
        "conserve",
        "free_fill",
        "free_surplus",
    ];

    fn slots(&mut self) -> [&mut bool; 7] {
        [
            &mut self.suggested,
            &mut self.keep_elites,
            &mut self.anneal,
            &mut self.refine,
            &mut self.conserve,
            &mut self.free_fill,
            &mut self.free_surplus,
        ]
    }

    /// Switches mechanism `name` (one of [`Mechanisms::NAMES`]).
    pub fn set(&mut self, name: &str, on: bool) -> Result<()> {
        let i = Self::NAMES
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| Error::Unknown {
                what: "mechanism",
                name: name.to_string(),
                known: Self::NAMES.join(", "),
            })?;
        *self.slots()[i] = on;
        Ok(())
    }

    /// The planner's name: 'plastr', then '-no-<mechanism>' (hyphens for underscores)
    /// for each mechanism switched off, in declaration order.
    pub fn planner_name(&self) -> String {
        let mut name = NAME.to_string();
        for m in self.off() {
            name += &format!("-no-{}", m.replace('_', "-"));
        }
        name
    }

    /// The mechanisms of a name [`Mechanisms::planner_name`] makes; `None` for names
    /// of other planners (neither 'plastr' nor 'plastr-no-...').
    pub fn from_planner_name(name: &str) -> Option<Result<Self>> {
        let rest = name.strip_prefix(NAME)?;
        if !(rest.is_empty() || rest.starts_with("-no-")) {
            return None;
        }
        let mut m = Self::default();
        for part in rest.split("-no-").skip(1) {
            if let Err(e) = m.set(&part.replace('-', "_"), false) {
                return Some(Err(e));
            }
        }
        Some(Ok(m))
    }

    /// The mechanisms that are off, by name.
    pub fn off(&self) -> Vec<&'static str> {
        let mut copy = *self;
        Self::NAMES
            .into_iter()
            .zip(copy.slots())
            .filter(|(_, on)| !**on)
            .map(|(n, _)| n)
            .collect()
    }
}

crate::fields! {
    /// The elite search's parameters. Costs as PLASTR's: cm³ and metres.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct ElitesConfig("") {
        /// Sweeps planned ahead; the first is executed.
        horizon: usize = 1, Check::Count { min: 1, max: usize::MAX };
        /// Random plans in the first population, beside the suggested ones (at least 1).
        samples: usize = 64, Check::Count { min: 1, max: usize::MAX };
        /// Children sampled per iteration, spread over the elites.
        children: usize = 32, Check::Count { min: 0, max: usize::MAX };
        /// Elites kept.
        elites: usize = 4, Check::Count { min: 1, max: usize::MAX };
        /// Iterations of sampling children around the elites.
        iterations: usize = 12, Check::Count { min: 0, max: usize::MAX };
        /// Noise σ of the first iteration on each coordinate, metres...
        sigma: f64 = 0.05, Check::FiniteNonNegative;
        /// ...multiplied by this after each iteration.
        anneal: f64 = 0.75, Check::Positive { max: 1.0 };
        /// β_V, as PLASTR's: cost per cm³ of plaster lost.
        beta_v: f64 = CostWeights::DEFAULT.beta_v, CostWeights::CHECK;
        /// β_d, as PLASTR's: cost per metre swept.
        beta_d: f64 = CostWeights::DEFAULT.beta_d, CostWeights::CHECK;
        /// Deviation from the target the terminal cost does not count, metres (0: the
        /// paper's φ = Σ |G − T|).
        finish_tolerance: f64 = Finish::EXACT.tolerance, Check::Within { min: 0.0, max: 0.1 };
        /// The error a cell's result will have, metres: the terminal cost is the
        /// expected deviation beyond `finish_tolerance` under it (0: none, the deviation
        /// as predicted).
        finish_sigma: f64 = Finish::EXACT.sigma, Check::Within { min: 0.0, max: 0.1 };
        /// Rollouts per candidate under a model with per-cell randomness
        /// ([`crate::Model::is_random`]), each under its own draws and its cost their
        /// mean; every candidate of one plan is rolled out under the same draws
        /// (common random numbers, in antithetic pairs), so they differ by the plan,
        /// not the luck. 0: one rollout under the model's expectation (better with the
        /// closest model, worse with some calibrated ones: docs/design.md, "Draws or
        /// the expectation"). Under a model without randomness one rollout, as ever.
        draws: usize = 2, Check::Count { min: 0, max: MAX_DRAWS };
        /// The planner's random stream.
        seed: u64 = 0, Check::Any;
    }
    extra {
        /// The mechanisms on (the Python `off` names those that are not).
        mechanisms: Mechanisms = Mechanisms::default();
    }
}

impl ElitesConfig {
    /// β_V and β_d as the rollouts take them.
    pub fn cost(&self) -> CostWeights {
        CostWeights {
            beta_v: self.beta_v,
            beta_d: self.beta_d,
            finish: Finish {
                tolerance: self.finish_tolerance,
                sigma: self.finish_sigma,
            },
        }
    }

    /// What the search ranks a rollout by: the paper's cost (φ + β_V·lost + β_d·d), less
    /// the fill that fell off with *free_fill* and the spared loss with *free_surplus*,
    /// plus the shortfall once more with *conserve*.
    fn ranking_cost(&self, e: &Eval) -> f64 {
        let m = self.mechanisms;
        let mut cost = e.total();
        if m.free_fill && e.fell_off > 0.0 {
            cost -= self.beta_v * e.fell_off;
        }
        // the shortfall's hole adds its volume to the paper's φ = Σ |G − T|, not to a
        // finish cost with a tolerance, where a lack spread over cells within it costs
        // next to nothing: charged there, it kept a plaster-short wall's high cells
        // unscraped (docs/design.md)
        if m.conserve && self.finish_tolerance == 0.0 {
            cost += self.beta_v * e.shortfall;
        }
        if m.free_surplus {
            cost -= self.beta_v * e.spared;
        }
        cost
    }
}

/// A plan and its cost; `order` is the position it was evaluated at, for ties.
#[derive(Debug, Clone)]
struct Candidate {
    plan: Vec<Sweep>,
    cost: f64,
    order: usize,
}

/// The cheapest `n` of `pool`, distinct plans only, cheapest first (ties: earlier first).
fn cheapest(mut pool: Vec<Candidate>, n: usize) -> Vec<Candidate> {
    pool.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.order.cmp(&b.order)));
    let mut out: Vec<Candidate> = Vec::with_capacity(n);
    for c in pool {
        if out.len() == n {
            break;
        }
        if c.cost.is_finite() && !out.iter().any(|o| o.plan == c.plan) {
            out.push(c);
        }
    }
    out
}

/// Most lanes suggested along each axis: on walls wider than this many half-trowels
/// they spread out, so the first population stays small.
const MAX_LANES: f64 = 32.0;

/// The sweeps the state suggests: from each of the most loaded blocks towards each of
/// the emptiest ones and along both axes, lanes across the whole area, and an idle
/// one-cell sweep on the most finished block.
fn suggested(sim: &Simulator) -> Vec<Sweep> {
    let map = sim.map();
    let area = sim.work_area();
    let g = map.geometry();
    let c = &area.cells;
    let h = sim.target_height();
    let rho = g.resolution;
    // blocks half a trowel wide
    let side = ((sim.trowel().width / 2.0 / rho).round() as usize).max(1);
    let (br, bc) = ((c.r1 - c.r0).div_ceil(side), (c.c1 - c.c0).div_ceil(side));
    let (mut excess, mut missing, mut error) = (vec![0.0; br * bc], vec![0.0; br * bc], vec![0.0; br * bc]);
    for (r, row) in c.rows(g) {
        let b0 = (r - c.r0) / side * bc;
        for (k, &v) in map.data()[row].iter().enumerate() {
            let b = b0 + k / side;
            let d = v - h;
            excess[b] += d.max(0.0);
            missing[b] += (-d).max(0.0);
            error[b] += d.abs();
        }
    }
    let centre = |b: usize| {
        let (r, col) = (b / bc, b % bc);
        let cell = |lo: usize, hi: usize, i: usize| (lo + i * side + (lo + ((i + 1) * side)).min(hi)) as f64 / 2.0;
        let x = g.origin[0] + cell(c.c0, c.c1, col) * rho;
        let y = g.origin[1] + cell(c.r0, c.r1, r) * rho;
        [x, y]
    };
    let ranked = |score: &[f64], n: usize| {
        let mut idx: Vec<usize> = (0..score.len()).filter(|&b| score[b] > 0.0).collect();
        idx.sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
        idx.truncate(n);
        idx
    };
    let step = side as f64 * rho;
    let mut out = vec![];
    for &e in &ranked(&excess, 3) {
        let a = centre(e);
        for &m in &ranked(&missing, 3) {
            out.push(Sweep::new(a, centre(m)));
        }
        for d in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
            out.push(Sweep::new(
                [a[0] - d[0] * step / 2.0, a[1] - d[1] * step / 2.0],
                [a[0] + d[0] * step, a[1] + d[1] * step],
            ));
        }
    }
    // lanes across the whole area, half a trowel apart (at most MAX_LANES), both ways
    // along both axes
    let [x0, y0, x1, y1] = area.bounds;
    let lanes = |lo: f64, hi: f64| {
        let n = ((hi - lo) / step).ceil().clamp(1.0, MAX_LANES) as usize;
        (0..n).map(move |k| lo + (k as f64 + 0.5) * (hi - lo) / n as f64)
    };
    for y in lanes(y0, y1) {
        out.push(Sweep::new([x0, y], [x1, y]));
        out.push(Sweep::new([x1, y], [x0, y]));
    }
    for x in lanes(x0, x1) {
        out.push(Sweep::new([x, y0], [x, y1]));
        out.push(Sweep::new([x, y1], [x, y0]));
    }
    let done = (0..error.len())
        .min_by(|&a, &b| error[a].total_cmp(&error[b]).then(a.cmp(&b)))
        .unwrap_or(0);
    let p = centre(done);
    out.push(Sweep::new(p, [p[0] + rho, p[1]]));
    out.into_iter().map(|s| s.clamped(area).at_least(rho, area)).collect()
}

/// A sweep of random centre, direction and length (a cell to the area's diagonal), cut
/// to the area, from `rng`.
fn random_sweep(sim: &Simulator, rng: &mut Rng) -> Sweep {
    let area = sim.work_area();
    let [x0, y0, x1, y1] = area.bounds;
    let rho = sim.map().resolution();
    let c = [rng.range(x0, x1), rng.range(y0, y1)];
    let angle = rng.range(0.0, std::f64::consts::TAU);
    let half = rng.range(rho, (x1 - x0).hypot(y1 - y0)) / 2.0;
    let d = [half * angle.cos(), half * angle.sin()];
    Sweep::new([c[0] - d[0], c[1] - d[1]], [c[0] + d[0], c[1] + d[1]]).clamped(area)
}

/// `s` moved by `e` on start and goal.
fn perturbed(s: &Sweep, e: [f64; 4]) -> Sweep {
    let p = s.params();
    Sweep::from_params(std::array::from_fn(|j| p[j] + e[j]))
}

/// `s` moved by `e` on its centre (x, y) and half-vector (x, y): the pattern search's
/// axes, along which a sweep shifts, turns and changes length.
fn moved(s: &Sweep, e: [f64; 4]) -> Sweep {
    let [x0, y0, x1, y1] = s.params();
    let (cx, cy) = ((x0 + x1) / 2.0 + e[0], (y0 + y1) / 2.0 + e[1]);
    let (hx, hy) = ((x1 - x0) / 2.0 + e[2], (y1 - y0) / 2.0 + e[3]);
    Sweep::new([cx - hx, cy - hy], [cx + hx, cy + hy])
}

/// The elite-search planner, `plastr`: each plan starts afresh from the state.
pub type Elites = Sampler<ElitesConfig>;

impl Search for ElitesConfig {
    fn validate(&self) -> Result<()> {
        ElitesConfig::validate(self)
    }

    /// 'plastr', with the mechanisms switched off after it ('plastr-no-refine').
    fn name(&self) -> String {
        self.mechanisms.planner_name()
    }

    fn search(
        &self,
        pool: &rayon::ThreadPool,
        sim: &Simulator,
        _previous: Option<&Previous>,
        stop: &mut dyn FnMut() -> bool,
    ) -> Option<PlanReport> {
        let c = self;
        let m = c.mechanisms;
        let n = c.horizon;
        let replan = sim.sweep_count();
        let area = *sim.work_area();
        let rho = sim.map().resolution();
        let rollouts = Rollouts::new(c.cost(), pool, sim)
            .with_draws(c.draws, Rng::keyed(&[c.seed, replan, DRAW_STREAM]).next_u64());
        let mut order = 0;
        let mut evaluate = |plans: Vec<Vec<Sweep>>| -> Vec<Candidate> {
            let evals = rollouts.evaluate(&plans);
            plans
                .into_iter()
                .zip(evals)
                .map(|(plan, e)| {
                    order += 1;
                    Candidate {
                        plan,
                        cost: c.ranking_cost(&e),
                        order,
                    }
                })
                .collect()
        };
        // the idle tail of a plan that is shorter than the horizon: one-cell sweeps
        // where its last sweep ended
        let pad = |mut plan: Vec<Sweep>| {
            while plan.len() < n {
                let p = plan.last().map_or([area.bounds[0], area.bounds[1]], |s| s.goal);
                plan.push(Sweep::new(p, [p[0] + rho, p[1]]).clamped(&area).at_least(rho, &area));
            }
            plan.truncate(n);
            plan
        };

        // the first population: suggested sweeps, then random ones
        let mut first: Vec<Vec<Sweep>> = vec![];
        if m.suggested {
            first.extend(suggested(sim).into_iter().map(|s| pad(vec![s])));
        }
        let mut rng = Rng::keyed(&[c.seed, replan, INIT_STREAM]);
        for _ in 0..c.samples {
            first.push(pad((0..n).map(|_| random_sweep(sim, &mut rng)).collect()));
        }
        let mut elites = cheapest(evaluate(first), c.elites);
        let mut costs = vec![elites.first().map_or(f64::INFINITY, |e| e.cost)];
        let mut best = elites.first().cloned();

        let mut sigma = c.sigma;
        for t in 0..c.iterations as u64 {
            if stop() {
                return None;
            }
            if elites.is_empty() {
                break;
            }
            let mut rng = Rng::keyed(&[c.seed, replan, t]);
            let children: Vec<Vec<Sweep>> = (0..c.children)
                .map(|k| {
                    let parent = &elites[k % elites.len()].plan;
                    parent
                        .iter()
                        .map(|s| {
                            let e = std::array::from_fn(|_| sigma * rng.normal());
                            perturbed(s, e).clamped(&area)
                        })
                        .collect()
                })
                .collect();
            let mut pool = evaluate(children);
            if m.keep_elites {
                pool.extend(elites.iter().cloned());
            }
            elites = cheapest(pool, c.elites);
            if let Some(e) = elites.first() {
                if best.as_ref().is_none_or(|b| e.cost < b.cost) {
                    best = Some(e.clone());
                }
            }
            costs.push(best.as_ref().map_or(f64::INFINITY, |b| b.cost));
            if m.anneal {
                sigma *= c.anneal;
            }
        }

        // nothing the simulator could run (sweeps longer than it allows on a huge
        // area): a one-cell sweep in the corner, which it can
        let mut best = best.unwrap_or_else(|| Candidate {
            plan: pad(vec![]),
            cost: f64::INFINITY,
            order: 0,
        });
        if m.refine && best.cost.is_finite() {
            // pattern search on the first sweep's centre and half-vector, steps halving
            let mut delta = sigma.max(rho);
            for _ in 0..3 {
                if stop() {
                    return None;
                }
                let moves: Vec<Vec<Sweep>> = (0..8)
                    .map(|j| {
                        let mut e = [0.0; 4];
                        e[j / 2] = if j % 2 == 0 { delta } else { -delta };
                        let mut plan = best.plan.clone();
                        plan[0] = moved(&plan[0], e).clamped(&area);
                        plan
                    })
                    .collect();
                let mut pool = evaluate(moves);
                pool.push(best.clone());
                best = cheapest(pool, 1).remove(0);
                costs.push(best.cost);
                delta /= 2.0;
            }
        }

        Some(PlanReport {
            horizon: best.plan,
            iterations: costs.len(),
            costs,
            best_cost: best.cost,
        })
    }

    /// Every cell of the work area is exactly at the target: the terminal cost
    /// Σ |G − T| is 0, its least, so no sweep can lower it, and what a sweep could
    /// still change (plaster carried, distance) is of no use to the wall. The search
    /// would only idle (its one-cell sweep), so the episode can end.
    fn finished(&self, sim: &Simulator) -> bool {
        let g = sim.map().geometry();
        let (data, target) = (sim.map().data(), sim.target_height());
        sim.work_area()
            .cells
            .rows(g)
            .all(|(_, row)| data[row].iter().all(|&v| v == target))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;
    use crate::sim::scene::{Scene, DEFAULT_NU};
    use crate::sim::trowel::Trowel;

    fn sim(suite: scenario::Suite, i: usize) -> Simulator {
        let s = scenario::builtin(suite, i).unwrap();
        Simulator::new(&Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap())
    }

    fn quick() -> ElitesConfig {
        ElitesConfig {
            samples: 24,
            children: 12,
            iterations: 4,
            ..ElitesConfig::default()
        }
    }

    #[test]
    fn plans_are_identical_for_any_thread_count() {
        let mut s = sim(scenario::Suite::Margin, 3);
        for config in [quick(), ElitesConfig { horizon: 2, ..quick() }] {
            let mut a = Elites::new(config.clone(), 1).unwrap();
            let mut b = Elites::new(config, 3).unwrap();
            for _ in 0..3 {
                let (pa, pb) = (a.plan(&s), b.plan(&s));
                assert_eq!(pa, pb);
                assert_eq!(a.report(), b.report());
                s.sweep(pa.start, pa.goal).unwrap();
            }
        }
    }

    #[test]
    fn a_plan_never_changes_the_simulator_and_stays_in_the_work_area() {
        for (suite, i) in [(scenario::Suite::Margin, 5), (scenario::Suite::Paper, 2)] {
            let s = sim(suite, i);
            let before = s.clone();
            for off in [vec![], Mechanisms::NAMES.to_vec()] {
                let mut config = quick();
                for m in off {
                    config.mechanisms.set(m, false).unwrap();
                }
                let mut p = Elites::new(config, 2).unwrap();
                let sw = p.plan(&s);
                assert_eq!(s.map(), before.map());
                assert_eq!(s.buffer(), before.buffer());
                assert_eq!(sw, sw.clamped(s.work_area()));
                assert!(sw.length() >= s.map().resolution());
                let r = p.report().unwrap();
                assert!(r.horizon.iter().all(|h| *h == h.clamped(s.work_area())));
                // the best cost never rises and is the last one reported
                assert!(r.costs.windows(2).all(|w| w[1] <= w[0]), "{:?}", r.costs);
                assert_eq!(r.best_cost, *r.costs.last().unwrap());
            }
        }
    }

    #[test]
    fn it_finds_cheaper_sweeps_than_the_suggested_ones_and_idles_on_a_finished_wall() {
        let s = sim(scenario::Suite::Margin, 7);
        let mut p = Elites::new(ElitesConfig::default(), 2).unwrap();
        p.plan(&s);
        let r = p.report().unwrap();
        assert!(r.best_cost < r.costs[0], "{:?}", r.costs);
        // flat at the target (nu = 0): nothing to gain, so the one-cell idle sweep wins
        let map = crate::ElevationMap::new(150, 200, vec![0.004; 150 * 200], 0.005, [0.0, 0.0]).unwrap();
        let flat = Simulator::new(&Scene::new(map, None, Trowel::default(), 0.0).unwrap());
        let sw = p.plan(&flat);
        assert!(sw.length() < 0.01, "{sw:?}");
        // which is why a wall at the target everywhere is finished, and only then (at
        // 2⁻⁸ m the mean, hence the target, is exact; at 4 mm it is not)
        use crate::plan::{Pi2, Pi2Config, Planner};
        assert!(!p.finished(&flat) && !p.finished(&s));
        let map = crate::ElevationMap::new(150, 200, vec![0.00390625; 150 * 200], 0.005, [0.0, 0.0]).unwrap();
        let flat = Simulator::new(&Scene::new(map, None, Trowel::default(), 0.0).unwrap());
        assert!(p.finished(&flat));
        let mut bumped = flat.clone();
        bumped.sweep([0.2, 0.2], [0.21, 0.2]).unwrap();
        assert_eq!(bumped.map(), flat.map(), "a sweep on a finished wall changes nothing");
        let mut off = flat.map().clone();
        off.data_mut()[75 * 200 + 100] += 1e-9;
        let nearly = Simulator::new(&Scene::new(off, None, Trowel::default(), 0.0).unwrap());
        assert!(!p.finished(&nearly), "one cell a nanometre high is not finished");
        // the paper's planner keeps to its fixed number of actions
        assert!(!Pi2::new(Pi2Config::default(), 1).unwrap().finished(&flat));
    }

    /// Paper wall `i` planned on under `model`.
    fn sim_under(i: usize, model: crate::sim::Model) -> Simulator {
        let s = scenario::builtin(scenario::Suite::Paper, i).unwrap();
        let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap();
        Simulator::with_model(&scene, scene.map.resolution(), model).unwrap()
    }

    #[test]
    fn a_random_model_is_rolled_out_under_common_draws_for_every_candidate() {
        use crate::plan::rollout::Rollouts;
        let random = crate::sim::Model {
            fill_failure: 0.35,
            finish_spread: 0.0009,
            ..Default::default()
        };
        let s = sim_under(2, random);
        let pool = crate::plan::pool::pool(2).unwrap();
        let cost = ElitesConfig::default().cost();
        let a = Sweep::new([0.1, 0.2], [0.8, 0.25]);
        let b = Sweep::new([0.1, 0.5], [0.8, 0.45]);
        let plans = vec![vec![a], vec![b], vec![a]];
        let drawn = |count, key| Rollouts::new(cost, &pool, &s).with_draws(count, key).evaluate(&plans);
        let e = drawn(4, 7);
        // the same plan under the same draws costs the same, whatever else is rolled out
        assert_eq!(e[0], e[2]);
        assert_eq!(drawn(4, 7), e, "deterministic");
        assert_eq!(drawn(4, 7)[1], drawn(4, 7)[1]);
        assert_ne!(drawn(4, 8)[0], e[0], "other draws, another cost");
        // the mean of the draws, not their expectation (no draws)
        let mean = Rollouts::new(cost, &pool, &s).evaluate(&plans);
        assert_ne!(mean[0], e[0]);
        let one: Vec<Eval> = (0..4)
            .map(|d| {
                let mut t = s.clone();
                t.set_draws(Some(crate::rng::Rng::keyed(&[7, d / 2]).next_u64()));
                t.set_mirrored(d % 2 == 1);
                Rollouts::new(cost, &pool, &t).evaluate(&plans[..1]).remove(0)
            })
            .collect();
        let phi = one.iter().map(|x| x.phi).sum::<f64>() / 4.0;
        assert!((e[0].phi - phi).abs() < 1e-9 * phi, "{} {phi}", e[0].phi);
        // the planner drawing under the random model: the same plan for any thread count
        let config = ElitesConfig { draws: 2, ..quick() };
        let (pa, pb) = (
            Elites::new(config.clone(), 1).unwrap().plan(&s),
            Elites::new(config, 3).unwrap().plan(&s),
        );
        assert_eq!(pa, pb);
        // and under a model without randomness, draws change nothing
        let nominal = sim_under(2, Default::default());
        assert_eq!(
            Rollouts::new(cost, &pool, &nominal).with_draws(4, 7).evaluate(&plans),
            Rollouts::new(cost, &pool, &nominal).evaluate(&plans)
        );
    }

    #[test]
    fn fill_that_falls_off_is_not_charged_and_never_shortens_the_spare() {
        use crate::plan::rollout::Rollouts;
        let lossy = crate::sim::Model {
            deposition: 0.4,
            ..Default::default()
        };
        let (s, nominal) = (sim_under(1, lossy), sim_under(1, Default::default()));
        let a = Elites::new(quick(), 2).unwrap().plan(&s);
        assert!(a.length() > 0.3, "{a:?}");
        // the sweep fills, and loses what did not hold (fell_off); its shortfall does not
        // count that loss (the spare already reckons each deficit at 1/0.4 of its volume)
        let pool = crate::plan::pool::pool(1).unwrap();
        let config = ElitesConfig::default();
        let plans: Vec<Vec<Sweep>> = vec![vec![a]];
        let e = Rollouts::new(config.cost(), &pool, &s).evaluate(&plans).remove(0);
        assert!(e.fell_off > 0.0, "the long sweep fills: {e:?}");
        assert!(e.shortfall < 1e-6, "{e:?}");
        // the paper's cost charges it at β_V; free_fill takes exactly that charge off
        let mut charged = config.clone();
        charged.mechanisms.set("free_fill", false).unwrap();
        let gap = charged.ranking_cost(&e) - config.ranking_cost(&e);
        assert!((gap - config.beta_v * e.fell_off).abs() < 1e-9, "{gap} {e:?}");
        let e = Rollouts::new(config.cost(), &pool, &nominal).evaluate(&plans).remove(0);
        assert_eq!(e.fell_off, 0.0, "nothing falls off under Algorithm 1: {e:?}");
        assert_eq!(
            charged.ranking_cost(&e),
            config.ranking_cost(&e),
            "so nothing changes there"
        );
    }

    #[test]
    fn conserve_charges_what_overflowed_the_blade_and_only_under_the_papers_phi() {
        use crate::plan::rollout::Rollouts;
        // a world that loses plaster at every sweep's end and edges, and where fills fail
        let lossy = crate::sim::Model {
            lift_off: 0.5,
            lift_off_lost: 1.0,
            edge_spill: 0.5,
            fill_failure: 0.3,
            ..Default::default()
        };
        let s = sim_under(1, lossy);
        // a lane along the wall's border: it scrapes, fills, spills off its edge and
        // ends on the wall
        let [x0, y0, x1, _] = s.map().geometry().extent();
        let edge = y0 + s.trowel().width / 2.0 + 0.0005; // the blade's side edge just inside
        let a = Sweep::new([x0 + 0.1, edge], [x1 - 0.1, edge]);
        let pool = crate::plan::pool::pool(1).unwrap();
        let config = ElitesConfig::default();
        let plans: Vec<Vec<Sweep>> = vec![vec![a]];
        let e = Rollouts::new(config.cost(), &pool, &s).evaluate(&plans).remove(0);
        let mut t = s.clone();
        let r = t.sweep(a.start, a.goal).unwrap();
        assert!(r.lifted_off > 0.0 && r.edge_spilled > 0.0, "{r:?}");
        let overflow = r.spilled - r.fell_off - r.lifted_off - r.edge_spilled;
        assert!(overflow >= -1e-15, "{r:?}");
        // the ridge and the edge spill are charged β_V once, in the stage: the
        // shortfall is at most what overflowed the full blade
        assert!(e.shortfall <= overflow * 1e6 + 1e-9, "{e:?} {r:?}");
        let stage_lost = (e.stage[0] - config.beta_d * a.length()) / config.beta_v;
        assert!(
            stage_lost > (r.lifted_off + r.edge_spilled) * 1e6 * 0.99,
            "{stage_lost} {r:?}"
        );
        // under a finish tolerance conserve charges nothing more, under φ it does
        let finish = ElitesConfig {
            finish_tolerance: crate::COMPLETED_TOLERANCE,
            ..config
        };
        let shortfall = Eval {
            shortfall: 1.0,
            ..e.clone()
        };
        let more = config.ranking_cost(&shortfall) - config.ranking_cost(&e);
        assert!((more - config.beta_v * (1.0 - e.shortfall)).abs() < 1e-9, "{more}");
        assert_eq!(finish.ranking_cost(&shortfall), finish.ranking_cost(&e));
    }

    #[test]
    fn a_finish_tolerance_leaves_deviations_within_it_uncounted() {
        // 1.5 mm bumps on a flat wall at the target: within a 2 mm tolerance there is
        // nothing to gain and the search idles; without one it scrapes them
        let (rows, cols) = (150, 200);
        let mut data = vec![0.00390625; rows * cols];
        for r in (40..110).step_by(7) {
            for c in (40..160).step_by(9) {
                data[r * cols + c] += 0.0015;
            }
        }
        let map = crate::ElevationMap::new(rows, cols, data, 0.005, [0.0, 0.0]).unwrap();
        let s = Simulator::new(&Scene::new(map, None, Trowel::default(), 0.0).unwrap());
        let exact = Elites::new(quick(), 1).unwrap().plan(&s);
        let finish = ElitesConfig {
            finish_tolerance: crate::COMPLETED_TOLERANCE,
            ..quick()
        };
        let mut p = Elites::new(finish, 1).unwrap();
        let idle = p.plan(&s);
        assert!(exact.length() > 0.1, "{exact:?}");
        assert!(idle.length() < 0.01, "{idle:?}");
        let r = p.report().unwrap();
        assert_eq!(r.best_cost, r.horizon[0].length() * 2.0, "only the distance is charged");
        let bad = ElitesConfig {
            finish_tolerance: -1.0,
            ..quick()
        };
        assert!(Elites::new(bad, 1).is_err());
    }

    #[test]
    fn stop_ends_planning_between_iterations() {
        let s = sim(scenario::Suite::Margin, 1);
        let mut p = Elites::new(quick(), 1).unwrap();
        let mut asked = 0;
        assert_eq!(
            p.plan_with(&s, &mut || {
                asked += 1;
                asked > 2
            }),
            None
        );
        assert_eq!(asked, 3);
        assert!(p.report().is_none());
    }

    #[test]
    fn names_round_trip_and_bad_configs_are_refused() {
        let mut m = Mechanisms::default();
        assert_eq!(m.planner_name(), "plastr");
        m.set("keep_elites", false).unwrap();
        m.set("refine", false).unwrap();
        assert_eq!(m.planner_name(), "plastr-no-keep-elites-no-refine");
        assert_eq!(Mechanisms::from_planner_name(&m.planner_name()).unwrap().unwrap(), m);
        assert!(Mechanisms::from_planner_name("plastr-greedy").is_none());
        assert!(Mechanisms::from_planner_name("random").is_none());
        let e = Mechanisms::from_planner_name("plastr-no-magic").unwrap().unwrap_err();
        assert!(e.to_string().contains("unknown mechanism 'magic'"), "{e}");
        for bad in [
            ElitesConfig {
                samples: 0,
                ..ElitesConfig::default()
            },
            ElitesConfig {
                elites: 0,
                ..ElitesConfig::default()
            },
            ElitesConfig {
                anneal: 1.5,
                ..ElitesConfig::default()
            },
            ElitesConfig {
                sigma: f64::NAN,
                ..ElitesConfig::default()
            },
            ElitesConfig {
                beta_d: -1.0,
                ..ElitesConfig::default()
            },
        ] {
            assert!(Elites::new(bad, 1).is_err());
        }
        assert!(Elites::new(ElitesConfig::default(), 0).is_err());
    }
}
