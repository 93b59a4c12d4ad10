//! Rollouts: a batch of plans simulated from one state, in parallel, each scored with
//! the paper's cost (terminal Σ |G − T| plus β_V·ΔV + β_d·d per sweep).
//!
//! Rollouts never copy the grid: every worker owns one scratch simulator, and a rollout
//! undoes its changes from the cells the simulator reports (see [`CellObserver`]); the
//! terminal cost is kept incrementally from the same reports, so a rollout costs what
//! its sweeps touch. A rollout does not depend on the worker that runs it, so the
//! costs are the same for any thread count.

use std::sync::Mutex;

use rayon::prelude::*;

use super::Sweep;
use crate::fields::Check;
use crate::rng::{normal_cdf, Rng};
use crate::sim::{CellObserver, Simulator, Walk};

/// The cost's weights, shared by every sampling planner: β_V per cm³ of plaster lost
/// from work area + buffer, β_d per metre of sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostWeights {
    pub beta_v: f64,
    pub beta_d: f64,
    /// How the terminal cost φ counts a cell's deviation (the default: |G − T|, the
    /// paper's).
    pub finish: Finish,
}

/// The deviation a cell's finish costs: the expected part of |G − T + ε| beyond
/// `tolerance`, with ε ~ N(0, `sigma`²) the error the result will have; with `sigma`
/// 0, max(|G − T| − tolerance, 0), and with both 0 the paper's |G − T|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finish {
    pub tolerance: f64,
    pub sigma: f64,
}

impl Finish {
    /// The paper's: every deviation counts, exactly.
    pub const EXACT: Self = Self {
        tolerance: 0.0,
        sigma: 0.0,
    };

    /// The terminal cost over `sim`'s work area, Σ cost(G − T)·ρ² (m³): what the
    /// planner ranks a state by, and the loop's stop rule weighs a sweep's gain by
    /// (under [`Finish::EXACT`] the paper's φ, [`Simulator::deviation`]).
    pub fn over(&self, sim: &Simulator) -> f64 {
        sim.work_sum(|e| self.cost(e))
    }

    #[inline(always)]
    pub fn cost(&self, e: f64) -> f64 {
        if self.sigma == 0.0 {
            (e.abs() - self.tolerance).max(0.0)
        } else {
            // E[(X − t)⁺] + E[(−X − t)⁺] for X ~ N(e, σ²): σ·g((±e − t)/σ)
            let s = self.sigma;
            s * (above((e - self.tolerance) / s) + above((-e - self.tolerance) / s))
        }
    }
}

/// Where the table of [`above`] ends: beyond ±8, g(z) is 0 or z to 10⁻¹⁶.
const Z_MAX: f64 = 8.0;
/// The table's points per unit of z: linear between them errs by at most
/// (1/256)²/8 · max g'' = 7.6·10⁻⁷ (σ = 1), the size of Φ's own approximation.
const TABLE_STEPS: f64 = 256.0;

/// g(z) = E[(Z + z)⁺] for Z ~ N(0, 1), that is z·Φ(z) + φ(z), from a table made once:
/// a rollout's terminal cost asks for it twice per changed cell, and the four
/// exponentials of the formula were half a plan's time under the loop's finish part.
#[inline(always)]
fn above(z: f64) -> f64 {
    static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    if z >= Z_MAX {
        return z;
    }
    if !(z > -Z_MAX) {
        return 0.0;
    }
    let table = TABLE.get_or_init(|| {
        let n = (2.0 * Z_MAX * TABLE_STEPS) as usize;
        (0..=n)
            .map(|k| {
                let z = -Z_MAX + k as f64 / TABLE_STEPS;
                z * normal_cdf(z) + (-0.5 * z * z).exp() * FRAC_1_SQRT_2PI
            })
            .collect()
    });
    let x = (z + Z_MAX) * TABLE_STEPS;
    let k = (x as usize).min(table.len() - 2);
    let f = x - k as f64;
    // g ≥ max(z, 0): the interpolation's last bit must not undercut the hinge
    (table[k] + f * (table[k + 1] - table[k])).max(z).max(0.0)
}

const FRAC_1_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

impl Default for CostWeights {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl CostWeights {
    /// Table II's β_V = β_d = 2: the default of every planner's `beta_v`, `beta_d`.
    pub const DEFAULT: Self = Self {
        beta_v: 2.0,
        beta_d: 2.0,
        finish: Finish::EXACT,
    };
    /// Each weight finite and ≥ 0 (a negative weight would reward losing plaster or
    /// sweeping far): the check of every planner table's `beta_v`, `beta_d`.
    pub const CHECK: Check = Check::FiniteNonNegative;
}

/// Watches a rollout: keeps the undo log and the changes of the wall's volume (what
/// stays on the wall is not lost: on one work area the wall is that area, on a
/// station of a whole wall the scene's area), of the work area's deficit
/// Σ max(T − G, 0)·ρ² and of its terminal cost φ = Σ finish(G − T)·ρ² (m³; the paper's
/// Σ |G − T|·ρ² under [`Finish::EXACT`]).
struct Watch<'m> {
    work: &'m [bool],
    wall: &'m [bool],
    target: f64,
    finish: Finish,
    cell_area: f64,
    log: Vec<(usize, f64)>,
    wall_volume: f64,
    work_volume: f64,
    deficit: f64,
    phi: f64,
}

impl<'m> Watch<'m> {
    fn new(work: &'m [bool], wall: &'m [bool], sim: &Simulator, finish: Finish, log: Vec<(usize, f64)>) -> Self {
        Self {
            work,
            wall,
            target: sim.target_height(),
            finish,
            cell_area: sim.map().geometry().cell_area(),
            log,
            wall_volume: 0.0,
            work_volume: 0.0,
            deficit: 0.0,
            phi: 0.0,
        }
    }

    /// The sums back to none, for the next rollout from the same state.
    fn reset(&mut self) {
        self.wall_volume = 0.0;
        self.work_volume = 0.0;
        self.deficit = 0.0;
        self.phi = 0.0;
    }
}

impl CellObserver for Watch<'_> {
    #[inline(always)]
    fn changed(&mut self, index: usize, old: f64, new: f64) {
        self.log.push((index, old));
        if self.wall[index] {
            self.wall_volume += (new - old) * self.cell_area;
        }
        if self.work[index] {
            let (a, b) = (old - self.target, new - self.target);
            self.work_volume += (new - old) * self.cell_area;
            self.deficit += ((-b).max(0.0) - (-a).max(0.0)) * self.cell_area;
            self.phi += (self.finish.cost(b) - self.finish.cost(a)) * self.cell_area;
        }
    }
}

/// Costs of one rollout: stage costs q_i and terminal cost φ (cm³); of the plaster lost
/// (what the stage costs charge β_V for), the fill that fell off, cm³ (under a model
/// whose deposition is below 1); and the plaster the work area and buffer then lack to
/// fill the work area to the target under the model, cm³ (beyond what they lacked
/// before: lost plaster the wall could not spare).
#[derive(Debug, Clone, PartialEq)]
pub struct Eval {
    pub stage: Vec<f64>,
    pub phi: f64,
    pub fell_off: f64,
    pub shortfall: f64,
    /// On a station of a whole wall: the part of the plaster lost that the wall can
    /// spare (it holds more than fills it to the target), cm³; 0 on one work area.
    pub spared: f64,
}

impl Eval {
    pub fn total(&self) -> f64 {
        self.phi + self.stage.iter().sum::<f64>()
    }

    /// The mean of rollouts of one plan (under different draws), term by term.
    fn mean(evals: &[Eval]) -> Eval {
        let n = evals.len() as f64;
        let avg = |f: &dyn Fn(&Eval) -> f64| evals.iter().map(f).sum::<f64>() / n;
        Eval {
            stage: (0..evals[0].stage.len()).map(|k| avg(&|e| e.stage[k])).collect(),
            phi: avg(&|e| e.phi),
            fell_off: avg(&|e| e.fell_off),
            shortfall: avg(&|e| e.shortfall),
            spared: avg(&|e| e.spared),
        }
    }
}

/// A pool thread's scratch state.
struct Worker {
    sim: Simulator,
    log: Vec<(usize, f64)>,
}

/// Rollouts from one state (grid and buffer), set up once for all its batches.
pub struct Rollouts<'p> {
    cost: CostWeights,
    pool: &'p rayon::ThreadPool,
    /// One scratch simulator and undo log per pool thread (by
    /// `current_thread_index`); the locks are never contended, they only let rayon's
    /// work stealing hand any rollout to any thread.
    workers: Vec<Mutex<Worker>>,
    work: Vec<bool>,
    /// The wall's cells ([`Simulator::wall_area`]): `work` itself unless the work area
    /// is one station's.
    wall: Option<Vec<bool>>,
    /// φ of the state, m³.
    phi0: f64,
    /// Plaster in work area and buffer beyond what fills the work area to the target
    /// under the model, m³ (negative when it lacks plaster): a fill keeps deposition ×
    /// (1 − fill_failure) of what it takes from the buffer (the rest falls off, or the
    /// fill fails outright), so a deficit needs 1/that of its volume.
    spare0: f64,
    /// The same over the whole wall, m³, on a station of one (else 0).
    wall_spare0: f64,
    /// What filling one m³ of deficit loses under the model, m³
    /// (1/(deposition·(1 − fill_failure)) − 1).
    refill: f64,
    /// Rollouts per plan under the model's draws and the key they are drawn from
    /// ([`Rollouts::with_draws`]); None: one rollout under the model's expectation.
    draws: Option<(usize, u64)>,
}

/// The least deposition the spare is reckoned with: below it a fill loses more than a
/// thousand times what holds, and no wall has plaster for that.
const MIN_DEPOSITION: f64 = 1e-3;

impl<'p> Rollouts<'p> {
    pub fn new(cost: CostWeights, pool: &'p rayon::ThreadPool, sim: &Simulator) -> Self {
        let g = *sim.map().geometry();
        let mut work = vec![false; g.cell_count()];
        let (mut phi0, mut spare0, mut deficit0) = (0.0, sim.buffer().iter().sum::<f64>() / g.cell_area(), 0.0);
        for (_, row) in sim.work_area().cells.rows(&g) {
            for i in row {
                work[i] = true;
                let e = sim.map().data()[i] - sim.target_height();
                phi0 += cost.finish.cost(e);
                spare0 += e;
                deficit0 += (-e).max(0.0);
            }
        }
        let m = sim.model();
        let refill = 1.0 / (m.deposition * (1.0 - m.fill_failure)).max(MIN_DEPOSITION) - 1.0;
        let mut wall_spare0 = 0.0;
        let wall = (sim.wall_area() != sim.work_area()).then(|| {
            let mut wall = vec![false; g.cell_count()];
            let (mut spare, mut deficit) = (sim.buffer().iter().sum::<f64>() / g.cell_area(), 0.0);
            for (_, row) in sim.wall_area().cells.rows(&g) {
                for i in row {
                    wall[i] = true;
                    let e = sim.map().data()[i] - sim.target_height();
                    spare += e;
                    deficit += (-e).max(0.0);
                }
            }
            wall_spare0 = (spare - refill * deficit) * g.cell_area();
            wall
        });
        Self {
            cost,
            pool,
            workers: (0..pool.current_num_threads())
                .map(|_| {
                    let mut sim = sim.clone();
                    // rollouts undo every change, which would cost the walk of the cells
                    // off the plane more to keep than it saves here (docs/results.md)
                    sim.set_walk(Walk::Reference);
                    Mutex::new(Worker { sim, log: vec![] })
                })
                .collect(),
            work,
            wall,
            phi0: phi0 * g.cell_area(),
            spare0: (spare0 - refill * deficit0) * g.cell_area(),
            wall_spare0,
            refill,
            draws: None,
        }
    }

    /// Rolls each plan out `count` times under a model with per-cell randomness, the
    /// d-th time under the draws of (`key`, ⌊d/2⌋) for every plan (common random
    /// numbers), mirrored for odd d (antithetic pairs: [`Simulator::set_mirrored`]), and
    /// scores it by the mean; under a model without randomness, once, as before.
    pub fn with_draws(mut self, count: usize, key: u64) -> Self {
        let random = self.workers[0]
            .get_mut()
            .unwrap_or_else(|e| e.into_inner())
            .sim
            .model()
            .is_random();
        self.draws = (random && count > 0).then_some((count, key));
        self
    }

    /// The state the rollouts start from (a worker's scratch simulator, at rest).
    pub fn state(&mut self) -> &Simulator {
        &self.workers[0].get_mut().unwrap_or_else(|e| e.into_inner()).sim
    }

    /// `f` of the state predicted after `before`, which is then undone.
    pub fn predicted<T>(&mut self, before: &[Sweep], f: impl FnOnce(&Simulator) -> T) -> T {
        let Worker { sim, log } = self.workers[0].get_mut().unwrap_or_else(|e| e.into_inner());
        let wall = self.wall.as_deref().unwrap_or(&self.work);
        let mut watch = Watch::new(&self.work, wall, sim, self.cost.finish, std::mem::take(log));
        watch.log.clear();
        let checkpoint = sim.checkpoint();
        for s in before {
            let _ = sim.sweep_observed(s.start, s.goal, &mut watch);
        }
        let out = f(sim);
        sim.restore(&checkpoint, &watch.log);
        *log = watch.log;
        out
    }

    /// Rolls `plan` out on `sim` and undoes it.
    fn rollout(&self, sim: &mut Simulator, watch: &mut Watch<'_>, plan: &[Sweep]) -> Eval {
        let cost = self.cost;
        let checkpoint = sim.checkpoint();
        watch.log.clear();
        let held0 = sim.buffer().iter().sum::<f64>();
        let mut held = held0;
        let mut fell_off = 0.0;
        // what any sweep loses under the model whichever plan it is (see `spare`)
        let mut unchosen = 0.0;
        let mut lost = 0.0;
        let stage = plan
            .iter()
            .map(|s| {
                let w0 = watch.wall_volume;
                match sim.sweep_observed(s.start, s.goal, watch) {
                    Ok(r) => {
                        fell_off += r.fell_off * 1e6;
                        unchosen += r.lifted_off + r.edge_spilled;
                        let b0 = std::mem::replace(&mut held, sim.buffer().iter().sum::<f64>());
                        let removed = -((watch.wall_volume - w0) + (held - b0));
                        lost += removed;
                        cost.beta_v * removed * 1e6 + cost.beta_d * s.length()
                    }
                    Err(_) => f64::INFINITY, // a sweep the simulator refuses is never chosen
                }
            })
            .collect();
        let phi = (self.phi0 + watch.phi) * 1e6;
        // the shortfall is the plaster a plan chose to lose, a pile spilled off a full
        // blade: the ridge a sweep that ends on the wall lifts off and what its edges
        // spill are charged β_V once, in the stage, not once more (the fill that does
        // not hold, in `refill`); under Algorithm 1 there is neither
        let spare = self.spare0 + watch.work_volume + (held - held0) + unchosen - self.refill * watch.deficit;
        let shortfall = (self.spare0.min(0.0) - spare.min(0.0)).max(0.0) * 1e6;
        // the fill that fell off is free_fill's to refund, not this
        let spared = (lost - fell_off * 1e-6).min(self.wall_spare0).min(self.spare0).max(0.0) * 1e6;
        sim.restore(&checkpoint, &watch.log);
        Eval {
            stage,
            phi,
            fell_off,
            shortfall,
            spared,
        }
    }

    /// Rolls out every plan, in parallel, in whatever order the pool's threads pick
    /// them up; a rollout does not depend on the thread, so neither does the result.
    pub fn evaluate(&self, plans: &[Vec<Sweep>]) -> Vec<Eval> {
        let (work, workers) = (&self.work, &self.workers);
        let wall = self.wall.as_deref().unwrap_or(work);
        self.pool.install(|| {
            plans
                .par_iter()
                .with_max_len(1)
                .map(|plan| {
                    let w = rayon::current_thread_index().unwrap_or(0);
                    let mut worker = workers[w].lock().unwrap_or_else(|e| e.into_inner());
                    let Worker { sim, log } = &mut *worker;
                    let mut watch = Watch::new(work, wall, sim, self.cost.finish, std::mem::take(log));
                    let eval = match self.draws {
                        None => self.rollout(sim, &mut watch, plan),
                        Some((count, key)) => {
                            let evals: Vec<Eval> = (0..count as u64)
                                .map(|d| {
                                    sim.set_draws(Some(Rng::keyed(&[key, d / 2]).next_u64()));
                                    sim.set_mirrored(d % 2 == 1);
                                    let e = self.rollout(sim, &mut watch, plan);
                                    // the Watch's sums are the rollout's own: start each afresh
                                    watch.reset();
                                    e
                                })
                                .collect();
                            sim.set_draws(None);
                            sim.set_mirrored(false);
                            Eval::mean(&evals)
                        }
                    };
                    *log = watch.log;
                    eval
                })
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_finish_cost_is_the_expected_deviation_beyond_the_tolerance() {
        // Φ to the approximation's 1.5e-7
        for (z, p) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746),
            (-1.96, 0.024_997_895),
            (3.0, 0.998_650_102),
        ] {
            assert!((normal_cdf(z) - p).abs() < 2e-7, "{z}: {}", normal_cdf(z));
        }
        // σ = 0: the paper's |e| (bit for bit) or the hinge beyond the tolerance
        for e in [-0.004, -0.001, 0.0, 0.0005, 0.003] {
            assert_eq!(Finish::EXACT.cost(e), e.abs());
            let hinge = Finish {
                tolerance: 0.002,
                sigma: 0.0,
            };
            assert_eq!(hinge.cost(e), (e.abs() - 0.002).max(0.0));
        }
        // σ > 0: even in e, above the hinge, towards it far from the target, and never
        // flat, so a cell within the tolerance is still worth bringing to the target
        let f = Finish {
            tolerance: 0.002,
            sigma: 0.00055,
        };
        let hinge = |e: f64| (e.abs() - 0.002).max(0.0);
        let mut last = f.cost(0.0);
        for k in 1..100 {
            let e = k as f64 * 1e-4;
            assert!((f.cost(e) - f.cost(-e)).abs() < 1e-15);
            assert!(f.cost(e) >= hinge(e) && f.cost(e) > last, "{e}");
            last = f.cost(e);
        }
        assert!((f.cost(0.01) - hinge(0.01)).abs() < 1e-12);
        // the table against the formula, everywhere, to its bound (σ = 1)
        for k in -1000..=1000 {
            let z = k as f64 * 0.0097;
            let exact = z * normal_cdf(z) + (-0.5 * z * z).exp() * FRAC_1_SQRT_2PI;
            assert!((above(z) - exact).abs() < 1e-6, "{z}: {} against {exact}", above(z));
        }
        assert!(
            f.cost(0.0015) - f.cost(0.0) > 1e-5,
            "1.5 mm is worth less than 0 mm, but worth something"
        );
    }
}

#[cfg(test)]
mod station_tests {
    use super::*;
    use crate::sim::{ElevationMap, Scene, Trowel};

    /// A wall 0.9 m × 0.3 m at its target but for a low mound across it at x 0.1–0.2 m
    /// and a trough at x 0.25–0.4 m above y = 0.15 m: a station below y = 0.15 m
    /// sweeping along y = 0.1 m (the blade reaching 0.14 m either side) carries plaster
    /// from the mound into the trough, out of the station but onto the wall.
    fn wall() -> Scene {
        let (rows, cols) = (100, 300);
        let data = (0..rows * cols)
            .map(|i| {
                let (x, y) = ((i % cols) as f64 * 0.003, (i / cols) as f64 * 0.003);
                let mound = if (0.1..0.2).contains(&x) { 0.0005 } else { 0.0 };
                let trough = if (0.25..0.4).contains(&x) && y > 0.15 {
                    -0.0005
                } else {
                    0.0
                };
                0.004 + mound + trough
            })
            .collect();
        let map = ElevationMap::new(rows, cols, data, 0.003, [0.0, 0.0]).unwrap();
        Scene::new(map, None, Trowel::default(), 0.0).unwrap()
    }

    #[test]
    fn plaster_carried_out_of_a_station_onto_the_wall_is_not_lost() {
        let pool = crate::plan::pool::pool(1).unwrap();
        let (a, b) = ([0.05, 0.1], [0.45, 0.1]);
        let plan = vec![vec![Sweep::new(a, b)]];
        let cost = CostWeights::DEFAULT;
        let station = [0.0, 0.0, 0.9, 0.15];
        // the station on the whole wall: what the sweep lays above y = 0.15 m stays on the wall
        let mut on_wall = Simulator::new(&wall());
        on_wall.set_work_area(station).unwrap();
        let mut probe = on_wall.clone();
        probe.sweep(a, b).unwrap();
        assert_eq!(probe.spilled(), 0.0, "nothing spilled off the blade");
        let wall_cost = Rollouts::new(cost, &pool, &on_wall).evaluate(&plan);
        // the same area as a scene of its own: there that deposit is lost off the work area
        // (ν set so that its target plane is the wall's, eq. 3)
        let flat = Scene::new(wall().map, Some(station), Trowel::default(), 0.0).unwrap();
        let nu = (flat.target_height() - on_wall.target_height()) * flat.work_area.area(flat.map.geometry());
        let own_sim = Simulator::new(&Scene { nu, ..flat });
        assert!((own_sim.target_height() - on_wall.target_height()).abs() < 1e-15);
        let own = Rollouts::new(cost, &pool, &own_sim).evaluate(&plan);
        let distance = cost.beta_d * plan[0][0].length();
        assert!((wall_cost[0].stage[0] - distance).abs() < 1e-9, "{:?}", wall_cost[0]);
        assert!(own[0].stage[0] > distance + 1e-3, "{:?}", own[0]);
        // φ is the station's alone either way
        assert!((own[0].phi - wall_cost[0].phi).abs() < 1e-9);
    }

    #[test]
    fn a_stations_loss_is_spared_only_where_station_and_wall_hold_more_than_they_need() {
        let pool = crate::plan::pool::pool(1).unwrap();
        // a tall mound the blade cannot hold (it spills), on a wall otherwise at the target
        let (rows, cols) = (100, 300);
        let scene = |mound: f64, trough: f64, nu: f64| {
            let data = (0..rows * cols)
                .map(|i| {
                    let x = (i % cols) as f64 * 0.003;
                    0.004
                        + if (0.1..0.3).contains(&x) {
                            mound
                        } else if x > 0.6 {
                            -trough
                        } else {
                            0.0
                        }
                })
                .collect();
            let map = ElevationMap::new(rows, cols, data, 0.003, [0.0, 0.0]).unwrap();
            Scene::new(map, None, Trowel::default(), nu).unwrap()
        };
        let plan = vec![vec![Sweep::new([0.05, 0.15], [0.4, 0.15])]];
        let cost = CostWeights::DEFAULT;
        let station = [0.0, 0.0, 0.45, 0.3];
        let eval = |s: &Scene, area: Option<[f64; 4]>| {
            let mut sim = Simulator::new(s);
            if let Some(a) = area {
                sim.set_work_area(a).unwrap();
            }
            let mut probe = sim.clone();
            probe.sweep(plan[0][0].start, plan[0][0].goal).unwrap();
            (
                Rollouts::new(cost, &pool, &sim).evaluate(&plan).remove(0),
                probe.spilled() * 1e6,
            )
        };
        // the wall holds ν = 600 cm³ more than fills it (eq. 3), the station far more:
        // what the blade spills is spared
        let (e, spilled) = eval(&scene(0.008, 0.0, 600e-6), Some(station));
        assert!(spilled > 1.0, "the blade spills: {spilled}");
        assert!((e.spared - spilled).abs() < 1e-6, "{e:?} {spilled}");
        // ... but no more than the wall's spare
        let (small, spilled) = eval(&scene(0.008, 0.0, 10e-6), Some(station));
        assert!(
            spilled > 10.0 && (small.spared - 10.0).abs() < 1e-6,
            "{small:?} {spilled}"
        );
        // one work area: nothing is spared, the paper's cost
        let (alone, _) = eval(&scene(0.008, 0.0, 600e-6), None);
        assert_eq!(alone.spared, 0.0);
        // a wall that lacks plaster (ν < 0): nothing to spare, however much the station holds
        let (short, spilled) = eval(&scene(0.008, 0.0, -100e-6), Some(station));
        assert!(spilled > 1.0);
        assert_eq!(short.spared, 0.0, "{short:?}");
        // a station that lacks plaster on a wall that has it to spare: nothing either
        let (lacking, _) = eval(&scene(0.008, 0.004, 600e-6), Some([0.5, 0.0, 0.9, 0.3]));
        assert_eq!(lacking.spared, 0.0, "{lacking:?}");
    }
}
