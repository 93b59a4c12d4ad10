//! The simulator's tests: Algorithm 1's effects, the volume ledger, undo, the model's
//! effects and the two walks' agreement to the last bit.

use super::*;
use crate::rng::Rng;
use crate::scenario;
use crate::sim::scene::DEFAULT_NU;

fn scene_from(rows: usize, cols: usize, f: impl Fn(f64, f64) -> f64, nu: f64) -> Scene {
    let mut data = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            data.push(f((c as f64 + 0.5) * 0.003, (r as f64 + 0.5) * 0.003));
        }
    }
    Scene::new(
        ElevationMap::new(rows, cols, data, 0.003, [0.0, 0.0]).unwrap(),
        None,
        Trowel::default(),
        nu,
    )
    .unwrap()
}

#[test]
fn the_footprint_keeps_the_cells_already_at_the_target_height() {
    let scene = scene_from(
        100,
        150,
        |x, y| 0.004 + 0.003 * (40.0 * x).sin() * (30.0 * y).cos(),
        DEFAULT_NU,
    );
    let mut sim = Simulator::new(&scene);
    let (a, b) = ([0.05, 0.15], [0.4, 0.17]);
    let fresh = sim.footprint(a, b).unwrap();
    sim.sweep(a, b).unwrap();
    let h = sim.target_height();
    let at_plane = sim
        .map()
        .data()
        .iter()
        .zip(&fresh)
        .filter(|(&v, &f)| f && v == h)
        .count();
    assert!(at_plane > 100, "{at_plane}");
    assert_eq!(sim.footprint(a, b).unwrap(), fresh);
}

/// The one observer of these tests: every change the sweeps report, in order, and
/// optionally a copy of the grid kept from them, checking that each change starts from
/// the cell's real value.
#[derive(Default)]
struct Log {
    changes: Vec<(usize, f64, f64)>,
    grid: Option<Vec<f64>>,
}

impl Log {
    fn mirroring(grid: &[f64]) -> Self {
        Self {
            grid: Some(grid.to_vec()),
            ..Self::default()
        }
    }

    /// The (index, old value) pairs [`Simulator::restore`] takes.
    fn undo(&self) -> Vec<(usize, f64)> {
        self.changes.iter().map(|&(i, old, _)| (i, old)).collect()
    }

    fn bits(&self) -> Vec<u64> {
        let bits = self
            .changes
            .iter()
            .map(|&(i, old, new)| [i as u64, old.to_bits(), new.to_bits()]);
        bits.flatten().collect()
    }
}

impl CellObserver for Log {
    fn changed(&mut self, index: usize, old: f64, new: f64) {
        if let Some(grid) = &mut self.grid {
            assert_eq!(grid[index], old);
            grid[index] = new;
        }
        self.changes.push((index, old, new));
    }
}

/// Everything a sweep leaves, as bits: its result, the changes it reported, the grid,
/// the buffer and the ledger.
fn trace(sim: &mut Simulator, a: [f64; 2], b: [f64; 2]) -> Vec<u64> {
    let mut log = Log::default();
    let r = sim.sweep_observed(a, b, &mut log).unwrap();
    let mut t = log.bits();
    t.extend(
        [
            r.pitch,
            r.tau_acc,
            r.tau_dep,
            r.scraped,
            r.deposited,
            r.spilled,
            sim.spilled(),
        ]
        .map(f64::to_bits),
    );
    t.extend([r.steps, r.cells as u64]);
    t.extend(sim.map().data().iter().chain(sim.buffer()).map(|v| v.to_bits()));
    t
}

/// Sweeps of every kind over `scene`: random, along the axes and diagonals, from round
/// coordinates (work-area edges, as the planners make them), short, and partly or
/// wholly off the map.
fn varied_sweeps(scene: &Scene, n: usize, rng: &mut Rng) -> Vec<([f64; 2], [f64; 2])> {
    let [x0, y0, x1, y1] = scene.map.geometry().extent();
    let (w, h) = (x1 - x0, y1 - y0);
    let round = |v: f64| (v * 20.0).round() / 20.0;
    (0..n)
        .map(|i| {
            let a = [
                rng.range(x0 - 0.1 * w, x1 + 0.1 * w),
                rng.range(y0 - 0.1 * h, y1 + 0.1 * h),
            ];
            let d = rng.range(-0.6, 0.6);
            match i % 7 {
                0 => ([round(a[0]), round(a[1])], [round(a[0] + d), round(a[1])]),
                1 => ([round(a[0]), round(a[1])], [round(a[0]), round(a[1] + d)]),
                2 => (a, [a[0] + d, a[1] + d]),
                3 => (a, [a[0] + d, a[1] - d]),
                4 => (a, [a[0] + rng.range(-0.01, 0.01), a[1] + rng.range(-0.01, 0.01)]),
                _ => (a, [rng.range(x0, x1), rng.range(y0, y1)]),
            }
        })
        .collect()
}

#[test]
fn the_walk_of_the_cells_off_the_plane_gives_the_reference_walks_results_to_the_bit() {
    let mut rng = Rng::new(17);
    let models = [
        Model::default(),
        Model {
            capacity: 0.3,
            b: Some(0.035),
            ..Model::default()
        },
        Model {
            edge_spill: 0.4,
            ..Model::default()
        },
    ];
    for n in 0..4 {
        let scene = scenario_scene(n);
        let rho = scene.map.resolution();
        for (m, model) in models.iter().enumerate() {
            let step = [rho, rho / 3.0, 2.5 * rho][(n + m) % 3];
            let mut fast = Simulator::with_model(&scene, step, *model).unwrap();
            let mut reference = fast.clone();
            reference.set_walk(Walk::Reference);
            // from the fresh wall to one mostly at the target height
            for (i, (a, b)) in varied_sweeps(&scene, 60, &mut rng).into_iter().enumerate() {
                assert_eq!(
                    trace(&mut fast, a, b),
                    trace(&mut reference, a, b),
                    "scene {n}, model {m}, sweep {i}: {a:?} -> {b:?}"
                );
                if i == 30 {
                    // measured again, as the closed loop does
                    let map = fast.map().clone();
                    fast.observe(&map, None).unwrap();
                }
            }
            let h = fast.target_height();
            let work: Vec<usize> = fast
                .work_area()
                .cells
                .rows(fast.map().geometry())
                .flat_map(|(_, r)| r)
                .collect();
            let flat = work.iter().filter(|&&i| fast.map().data()[i] == h).count();
            assert!(
                flat > work.len() / 3,
                "scene {n}, model {m}: {flat} of {} at the plane",
                work.len()
            );
            assert_eq!(
                fast.active,
                ActiveCells::of(fast.map().geometry(), fast.map().data(), h)
            );
        }
    }
}

#[test]
fn undoing_sweeps_keeps_the_cells_off_the_plane_known() {
    let scene = scenario_scene(1);
    let mut rng = Rng::new(4);
    for model in [
        Model::default(),
        Model {
            edge_spill: 0.5,
            residue: 0.2,
            ..Model::default()
        },
    ] {
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
        let mut reference = sim.clone();
        reference.set_walk(Walk::Reference);
        for round in 0..4 {
            let (cp, mut log) = (sim.checkpoint(), Log::default());
            for (a, b) in varied_sweeps(&scene, 8, &mut rng) {
                sim.sweep_observed(a, b, &mut log).unwrap();
            }
            sim.restore(&cp, &log.undo());
            let h = sim.target_height();
            if model.updates_cells_as_algorithm_1() {
                assert_eq!(
                    sim.active,
                    ActiveCells::of(sim.map().geometry(), sim.map().data(), h),
                    "round {round}"
                );
            } else {
                assert!(sim.active.is_stale()); // not kept: rebuilt if ever needed
            }
            for (a, b) in varied_sweeps(&scene, 3, &mut rng) {
                assert_eq!(trace(&mut sim, a, b), trace(&mut reference, a, b));
            }
        }
    }
}

#[test]
fn smoothing_conserves_volume_with_reflecting_ends() {
    let mut b = vec![1.0, 0.0, 0.0];
    smooth(&mut b, 1, u64::MAX);
    assert_eq!(b, vec![0.75, 0.25, 0.0]);
    smooth(&mut b, 1, u64::MAX);
    assert_eq!(b, vec![0.625, 0.3125, 0.0625]);
    let mut rng = Rng::new(3);
    let start: Vec<f64> = (0..16).map(|_| rng.uniform()).collect();
    let total: f64 = start.iter().sum();
    let mut a = start.clone();
    smooth(&mut a, 5000, u64::MAX);
    let mut u = start.clone();
    smooth(&mut u, 5000, 4294);
    for (x, y) in a.iter().zip(&u) {
        assert!((x - y).abs() < 1e-14, "{x} vs {y}");
        assert!((x - total / 16.0).abs() < 1e-14);
    }
    assert!((a.iter().sum::<f64>() - total).abs() < 1e-14);
}

#[test]
fn uniform_shortcut_matches_the_slowest_mode() {
    let sim = Simulator::new(&scene_from(10, 10, |_, _| 0.0, 0.0));
    // the slowest mode of 16 bins decays by cos²(π/32) a step: below 1e-18 first at m
    let (m, slowest) = (sim.uniform_after as i32, (std::f64::consts::PI / 32.0).cos().powi(2));
    assert!(slowest.powi(m) < 1e-18 && slowest.powi(m - 1) >= 1e-18 && (4000..4500).contains(&m));
}

#[test]
fn scraping_a_mound_takes_it_to_the_target_height() {
    // 1 cm mound on a 4 mm layer; nu = 0 puts the target at the mean thickness
    let scene = scene_from(
        200,
        200,
        |x, y| if (x - 0.3).hypot(y - 0.3) < 0.05 { 0.014 } else { 0.004 },
        0.0,
    );
    let mut sim = Simulator::new(&scene);
    let h = sim.target_height();
    assert!(h > 0.004 && h < 0.005);
    let before = sim.map().clone();
    let r = sim.sweep([0.3, 0.05], [0.3, 0.55]).unwrap();
    // blade top clears the 1 cm mound above the plane
    let excess = 0.014 - h;
    assert!((r.pitch - ((excess + 0.001) / 0.12).asin()).abs() < 1e-12);
    assert!(r.scraped > 0.0 && r.spilled == 0.0);
    let g = *sim.map().geometry();
    let rect = SweptRect::new([0.3, 0.05], [0.3, 0.55], 0.28, 16, 0.003).unwrap();
    let mut scraped = 0.0;
    for row in 0..g.rows {
        for col in 0..g.cols {
            let (s, t) = rect.local(g.cell_center(row, col));
            let (b, a) = (before.get(row, col).unwrap(), sim.map().get(row, col).unwrap());
            if s > 1e-9 && s < 0.5 - 1e-9 && t.abs() < 0.14 - 1e-9 && b > h {
                assert_eq!(a, h, "cell ({row}, {col}) not scraped to the target height");
                scraped += (b - h) * g.cell_area();
            }
            if !(s > -1e-9 && s < 0.5 + 1e-9 && t.abs() < 0.14 + 1e-9) {
                assert_eq!(a, b, "cell ({row}, {col}) outside the sweep changed");
            }
        }
    }
    assert!((scraped - r.scraped).abs() < 1e-12);
}

#[test]
fn a_loaded_trowel_deposits_behind_the_mound() {
    // a ridge of plaster across the path, then bare surface; thick plaster away from
    // the path (y > 0.45) lifts the target plane so the load runs out part-way
    let scene = scene_from(
        200,
        300,
        |x, y| match (x, y) {
            (_, y) if y > 0.45 => 0.012,
            (x, _) if (0.2..0.26).contains(&x) => 0.02,
            _ => 0.0,
        },
        0.0,
    );
    let mut sim = Simulator::new(&scene);
    let h = sim.target_height();
    let r = sim.sweep([0.1, 0.3], [0.8, 0.3]).unwrap();
    assert!(r.scraped > 0.0 && r.deposited > 0.0, "{r:?}");
    // the first cells after the ridge are filled to the plane, far ones are not
    let g = *sim.map().geometry();
    let (row, near, far) = (100, g.cell_at(0.27, 0.3).unwrap().1, g.cell_at(0.79, 0.3).unwrap().1);
    assert_eq!(sim.map().get(row, near).unwrap(), h);
    assert_eq!(sim.map().get(row, far).unwrap(), 0.0);
    let buffered: f64 = sim.buffer().iter().sum();
    assert!((buffered - (r.scraped - r.spilled - r.deposited)).abs() < 1e-15);
}

#[test]
fn a_full_buffer_spills() {
    // a 3 cm slab is far more than tau_acc of a shallow pitch can hold
    let scene = scene_from(200, 300, |x, _| if x < 0.6 { 0.03 } else { 0.0 }, 0.0);
    let mut sim = Simulator::new(&scene);
    let r = sim.sweep([0.05, 0.3], [0.55, 0.3]).unwrap();
    assert!(r.spilled > 0.0);
    let held: f64 = sim.buffer().iter().sum();
    // accumulation stops once the total reaches tau_acc, give or take one cell
    assert!(
        held >= r.tau_acc && held <= r.tau_acc + 0.03 * 0.003 * 0.003 + 1e-15,
        "{held} vs {}",
        r.tau_acc
    );
    assert!((sim.spilled() - r.spilled).abs() == 0.0);
}

#[test]
fn zero_length_and_off_map_sweeps() {
    let mut sim = Simulator::new(&scenario_scene(0));
    sim.sweep([0.3, 0.3], [0.7, 0.5]).unwrap();
    let (map, buffer) = (sim.map().clone(), sim.buffer().to_vec());
    let r = sim.sweep([0.5, 0.5], [0.5, 0.5]).unwrap();
    assert_eq!((r.length, r.steps, r.cells, r.scraped), (0.0, 0, 0, 0.0));
    assert_eq!((sim.map(), sim.buffer()), (&map, &buffer[..]));
    // entirely off the map: grid untouched, buffer smoothed, nothing lost
    let total = sim.ledger().total;
    let r = sim.sweep([10.0, 10.0], [12.0, 10.0]).unwrap();
    assert_eq!(r.cells, 0);
    assert_eq!(sim.map(), &map);
    assert_ne!(sim.buffer(), &buffer[..]);
    assert!((sim.ledger().total - total).abs() < 1e-12 * total);
    assert!(matches!(
        sim.sweep([f64::NAN, 0.0], [0.0, 0.0]),
        Err(Error::NonFinitePoint { name: "start", .. })
    ));
    assert!(matches!(
        sim.sweep([0.0, 0.0], [1e7, 0.0]),
        Err(Error::SweepTooLong { .. })
    ));
    assert!(sim.sweep([0.0, 0.0], [f64::MAX, f64::MAX]).is_err());
}

fn scenario_scene(i: usize) -> Scene {
    let s = scenario::builtin(scenario::Suite::Margin, i).unwrap();
    Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap()
}

#[test]
fn volume_is_conserved_over_random_sweeps() {
    let scene = scenario_scene(1);
    let mut sim = Simulator::new(&scene);
    let total = sim.ledger().total;
    let mut rng = Rng::new(5);
    let [x0, y0, x1, y1] = scene.work_area.bounds;
    for _ in 0..300 {
        let p = |rng: &mut Rng| [rng.range(x0 - 0.3, x1 + 0.3), rng.range(y0 - 0.3, y1 + 0.3)];
        let (a, b) = (p(&mut rng), p(&mut rng));
        let r = sim.sweep(a, b).unwrap();
        assert!(r.scraped >= r.spilled && r.spilled >= 0.0 && r.deposited >= 0.0);
    }
    let l = sim.ledger();
    assert!((l.total - total).abs() <= 1e-9 * total, "{} vs {total}", l.total);
    assert!(l.spilled > 0.0);
    let m = sim.metrics();
    assert!(m.completed_area > 0.0 && m.v_norm < 1.0 && m.trowel_distance > 0.0);
}

#[test]
fn observed_sweeps_undo_exactly() {
    let mut sim = Simulator::new(&scenario_scene(2));
    sim.sweep([0.2, 0.2], [0.9, 0.7]).unwrap();
    let (before, cp) = (sim.clone(), sim.checkpoint());
    let mut log = Log::default();
    let mut rng = Rng::new(8);
    for _ in 0..10 {
        let (a, b) = (
            [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
            [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
        );
        let mut plain = sim.clone();
        let r = sim.sweep_observed(a, b, &mut log).unwrap();
        assert_eq!(plain.sweep(a, b).unwrap(), r); // observing changes nothing
    }
    // a cell that reaches the plane stays there: each is logged once, from off the plane
    let h = sim.target_height();
    let mut seen = std::collections::HashSet::new();
    let undo = log.undo();
    assert!(undo
        .iter()
        .all(|&(i, old)| seen.insert(i) && old != h && sim.map().data()[i] == h));
    sim.restore(&cp, &undo);
    assert_eq!(sim.map(), before.map());
    assert_eq!(
        (sim.buffer(), sim.spilled(), sim.sweep_count()),
        (before.buffer(), before.spilled(), before.sweep_count())
    );
}

/// A model's sweeps undo exactly too, though cells then change twice or end off the
/// plane; and every reported change is the cell's real old and new value.
#[test]
fn a_models_sweeps_undo_exactly() {
    let model = Model {
        b: Some(0.03),
        capacity: 0.7,
        edge_spill: 0.3,
        deposition: 0.8,
        residue: 0.2,
        smear: 0.3,
        fill_failure: 0.3,
        finish_spread: 0.001,
        edge_failure: 0.4,
        lift_off: 0.3,
        lift_off_lost: 0.3,
        burr: 0.0005,
    };
    let scene = scenario_scene(2);
    let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
    sim.set_draws(Some(11)); // the draws of a rollout: undone like every other change
    sim.sweep([0.2, 0.2], [0.9, 0.7]).unwrap();
    let (before, cp) = (sim.clone(), sim.checkpoint());
    let mut log = Log::mirroring(sim.map().data());
    let mut rng = Rng::new(8);
    for _ in 0..10 {
        let (a, b) = (
            [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
            [rng.range(0.1, 1.2), rng.range(0.1, 0.8)],
        );
        let mut plain = sim.clone();
        let r = sim.sweep_observed(a, b, &mut log).unwrap();
        assert_eq!(plain.sweep(a, b).unwrap(), r);
        assert_eq!(plain.map(), sim.map());
    }
    assert_eq!(log.grid.as_deref(), Some(sim.map().data()));
    sim.restore(&cp, &log.undo());
    assert_eq!(sim.map(), before.map());
    assert_eq!(sim.buffer(), before.buffer());
}

/// Each of the model's parameters does what it says, and the default is Algorithm 1.
#[test]
fn the_models_effects() {
    let scene = scenario_scene(3);
    let (a, b) = ([0.3, 0.25], [0.3, 0.75]);
    let run = |model: Model| {
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
        let r: Vec<SweepResult> = (0..4)
            .map(|i| {
                sim.sweep([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
                    .unwrap()
            })
            .collect();
        (sim, r)
    };
    let (nominal, rn) = run(Model::default());
    let (plain, rp) = {
        let mut sim = Simulator::new(&scene);
        let r: Vec<SweepResult> = (0..4)
            .map(|i| {
                sim.sweep([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
                    .unwrap()
            })
            .collect();
        (sim, r)
    };
    assert_eq!((nominal.map(), &rn), (plain.map(), &rp));
    // capacity scales τ_acc
    let (_, rc) = run(Model {
        capacity: 0.5,
        ..Model::default()
    });
    assert_eq!(rc[0].tau_acc, rn[0].tau_acc * 0.5);
    // b replaces the trowel's: τ_dep goes with b²
    let (sb, rb) = run(Model {
        b: Some(0.04),
        ..Model::default()
    });
    assert_eq!(sb.trowel().b, 0.04);
    assert!((rb[0].tau_dep / rn[0].tau_dep - 4.0).abs() < 1e-12);
    // imperfect deposition: fills end below the plane, what falls off is spilled
    let (sd, rd) = run(Model {
        deposition: 0.5,
        ..Model::default()
    });
    let h = sd.target_height();
    let deposited: f64 = rd.iter().map(|r| r.deposited).sum();
    assert!(deposited > 0.0 && sd.spilled() > nominal.spilled());
    let filled_part = sd
        .map()
        .data()
        .iter()
        .zip(scene.map.data())
        .any(|(&now, &was)| was < now && now < h);
    assert!(filled_part);
    // residue: scraped cells end above the plane; smear: deficits partly filled
    let (sr, _) = run(Model {
        residue: 0.3,
        ..Model::default()
    });
    let (sm, _) = run(Model {
        smear: 0.3,
        ..Model::default()
    });
    let above = |sim: &Simulator| sim.map().data().iter().filter(|&&v| v > h).count();
    let h = nominal.target_height();
    assert!(above(&sr) > above(&nominal));
    let raised = |sim: &Simulator| {
        sim.map()
            .data()
            .iter()
            .zip(scene.map.data())
            .filter(|(&now, &was)| was < now && now < h)
            .count()
    };
    assert!(raised(&sm) > raised(&nominal));
    // edge spill: plaster lands just outside the swept strip's sides
    let (ss, _) = run(Model {
        edge_spill: 0.5,
        ..Model::default()
    });
    let mut swept = vec![false; scene.map.data().len()];
    for i in 0..4 {
        let f = nominal
            .footprint([a[0] + 0.1 * i as f64, a[1]], [b[0] + 0.1 * i as f64, b[1]])
            .unwrap();
        swept.iter_mut().zip(f).for_each(|(s, f)| *s |= f);
    }
    let outside = |sim: &Simulator| -> f64 {
        sim.map()
            .data()
            .iter()
            .zip(&swept)
            .filter(|(_, &s)| !s)
            .map(|(v, _)| v)
            .sum()
    };
    assert_eq!(outside(&nominal), outside(&plain));
    // more than 1 cm³ landed outside
    assert!(outside(&ss) > outside(&nominal) + 1e-6 / scene.map.geometry().cell_area());
}

#[test]
fn step_must_be_sensible() {
    let scene = scenario_scene(0);
    assert!(Simulator::with_step(&scene, 0.0).is_err());
    let bad = Model {
        deposition: 2.0,
        ..Model::default()
    };
    assert!(Simulator::with_model(&scene, scene.map.resolution(), bad)
        .unwrap_err()
        .to_string()
        .contains("deposition"));
    assert!(Simulator::with_step(&scene, 1e-6)
        .unwrap_err()
        .to_string()
        .contains("step"));
    assert!(Simulator::with_step(&scene, 0.006).is_ok());
}

#[test]
fn the_pitch_is_known_before_the_sweep() {
    let s = scene_from(120, 320, |x, y| 0.004 + 0.01 * (x * 9.0).sin() * (y * 7.0).cos(), 0.0);
    for (a, b) in [
        ([0.1, 0.1], [0.5, 0.3]),
        ([0.2, 0.2], [0.2, 0.2]),
        ([0.0, 0.3], [0.9, 0.3]),
    ] {
        let mut sim = Simulator::new(&s);
        let pitch = sim.pitch_for(a, b).unwrap();
        assert_eq!(pitch, sim.sweep(a, b).unwrap().pitch);
    }
    assert!(Simulator::new(&s).pitch_for([f64::NAN, 0.0], [0.1, 0.1]).is_err());
}

mod props {
    use super::*;
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest, ProptestConfig};

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 200,
            failure_persistence: crate::sim::proptest_corpus(),
            ..ProptestConfig::default()
        })]
        #[test]
        fn any_sweeps_on_any_map_conserve_volume(
            rows in 1usize..40, cols in 1usize..40,
            seed in any::<u64>(),
            res in 0.002f64..0.02,
            width in 0.01f64..0.4, length in 0.02f64..0.3, bins in 1usize..24, b in 0.001f64..0.05,
            nu in -1e-5f64..1e-4,
            sweeps in proptest::collection::vec((-0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0), 1..12),
            capacity in 0.1f64..4.0, edge_spill in 0.0f64..1.0, deposition in 0.0f64..1.0, nominal in any::<bool>(),
            fill_failure in 0.0f64..1.0, finish_spread in 0.0f64..0.01, draws in proptest::option::of(any::<u64>()),
        ) {
            let mut rng = Rng::new(seed);
            let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-0.005, 0.04)).collect();
            let map = ElevationMap::new(rows, cols, data, res, [rng.range(-0.2, 0.2), rng.range(-0.2, 0.2)]).unwrap();
            let trowel = Trowel { width, length, bins, b, ..Trowel::default() };
            let scene = Scene::new(map, None, trowel, nu).unwrap();
            // Algorithm 1, or any model: volume is accounted for either way
            let model = if nominal {
                Model::default()
            } else {
                Model {
                    b: Some(b * 1.5), capacity, edge_spill, deposition, residue: deposition / 3.0, smear: capacity / 8.0,
                    fill_failure, finish_spread, edge_failure: 1.0 - deposition, lift_off: edge_spill / 2.0,
                    lift_off_lost: deposition, burr: finish_spread / 2.0,
                }
            };
            let mut sim = Simulator::with_model(&scene, res, model).unwrap();
            sim.set_draws(draws);
            let l0 = sim.ledger();
            // the volumes in play: the plaster, and what filling or cutting to the plane moves
            let plane = sim.target_height().abs() * (rows * cols) as f64;
            let scale = (sim.map().data().iter().map(|v| v.abs()).sum::<f64>() + plane) * res * res;
            for (a, b, c, d) in sweeps {
                sim.sweep([a, b], [c, d]).unwrap();
            }
            let l = sim.ledger();
            prop_assert!((l.total - l0.total).abs() <= 1e-9 * scale.max(1e-12), "{} vs {}", l.total, l0.total);
            prop_assert!(l.spilled >= 0.0 && sim.buffer().iter().all(|v| *v >= -1e-18));
        }

        #[test]
        fn any_sweeps_on_any_map_give_the_reference_walks_results(
            rows in 1usize..40, cols in 1usize..40,
            seed in any::<u64>(),
            res in 0.002f64..0.02,
            width in 0.01f64..0.4, bins in 1usize..24,
            step in 0.1f64..4.0,
            sweeps in proptest::collection::vec((-0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0, -0.5f64..1.0), 1..16),
            capacity in 0.1f64..4.0, edge_spill in 0.0f64..1.0,
        ) {
            let mut rng = Rng::new(seed);
            let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-0.005, 0.04)).collect();
            let map = ElevationMap::new(rows, cols, data, res, [rng.range(-0.2, 0.2), rng.range(-0.2, 0.2)]).unwrap();
            let trowel = Trowel { width, bins, ..Trowel::default() };
            let scene = Scene::new(map, None, trowel, 0.0).unwrap();
            let model = Model { capacity, edge_spill, ..Model::default() };
            let mut fast = Simulator::with_model(&scene, step * res, model).unwrap();
            let mut reference = fast.clone();
            reference.set_walk(Walk::Reference);
            for (a, b, c, d) in sweeps {
                prop_assert_eq!(trace(&mut fast, [a, b], [c, d]), trace(&mut reference, [a, b], [c, d]));
            }
        }
    }
}

/// An edit after a sweep is paid from the buffer's bins in proportion, keeps the ledger
/// when it lays what it takes, keeps the cells off the plane known, and refuses a cell
/// off the grid or a value that is not finite.
#[test]
fn an_edit_is_paid_from_the_buffer_and_kept_in_the_bits() {
    let scene = scenario_scene(1);
    let mut sim = Simulator::new(&scene);
    sim.sweep([0.2, 0.3], [1.0, 0.5]).unwrap();
    let (total, buffer) = (sim.ledger().total, sim.buffer().to_vec());
    let held: f64 = buffer.iter().sum();
    assert!(held > 0.0);
    let (h, area) = (sim.target_height(), scene.map.geometry().cell_area());
    let i = (0..sim.map().data().len()).find(|&i| sim.map().data()[i] == h).unwrap();
    let v = held / 4.0;
    let new = sim.edit_cell(i, |e, all| (e + v / area, (all / 4.0).min(v))).unwrap();
    assert_eq!((new, sim.map().data()[i]), (h + v / area, h + v / area));
    for (now, was) in sim.buffer().iter().zip(&buffer) {
        assert!(
            (now - 0.75 * was).abs() <= 1e-15 * was.abs().max(1e-12),
            "{now} vs {was}"
        );
    }
    assert!((sim.ledger().total - total).abs() < 1e-12 * total);
    // back to the plane, with its volume lost to the wall: the ledger's total moves
    sim.edit_cell(i, |_, _| (h, 0.0)).unwrap();
    assert!((total - v - sim.ledger().total).abs() < 1e-12 * total);
    sim.sweep([0.3, 0.2], [0.9, 0.6]).unwrap();
    assert_eq!(sim.active, ActiveCells::of(sim.map().geometry(), sim.map().data(), h));
    let cells = sim.map().data().len();
    assert!(sim.edit_cell(cells, |e, _| (e, 0.0)).is_err());
    assert!(sim.edit_cell(0, |_, _| (f64::NAN, 0.0)).is_err());
    assert!(sim.edit_cell(0, |e, _| (e, f64::INFINITY)).is_err());
}

#[test]
fn a_station_work_area_keeps_the_scenes_target_and_measures_its_own_cells() {
    let scene = scene_from(
        120,
        200,
        |x, y| 0.004 + 0.003 * (40.0 * x).sin() * (30.0 * y).cos(),
        DEFAULT_NU,
    );
    let mut sim = Simulator::new(&scene);
    let target = sim.target_height();
    let whole = sim.metrics();
    let station = [0.15, 0.06, 0.45, 0.3];
    sim.set_work_area(station).unwrap();
    assert_eq!(sim.target_height(), target, "the seams must meet: one target plane");
    assert_eq!(sim.work_area().bounds, station);
    sim.sweep([0.2, 0.1], [0.4, 0.12]).unwrap();
    // the work area's metrics are the mask's of its cells
    let g = *sim.map().geometry();
    let mut mask = vec![false; g.cell_count()];
    for (_, row) in sim.work_area().cells.rows(&g) {
        mask[row].iter_mut().for_each(|m| *m = true);
    }
    let (a, b) = (sim.metrics(), sim.metrics_in(&mask).unwrap());
    assert_eq!(a.completed_area, b.completed_area);
    assert!(
        (a.rmse - b.rmse).abs() < 1e-15 && (a.v_norm - b.v_norm).abs() < 1e-12,
        "{a:?} {b:?}"
    );
    assert!(
        a.completed_area > whole.completed_area,
        "the sweep finished part of the station"
    );
    // V_norm is against the scene's map: untouched cells keep 1
    let mut far = vec![false; g.cell_count()];
    far[g.cell_count() - 1] = true;
    assert_eq!(sim.metrics_in(&far).unwrap().v_norm, 1.0);
    // bad areas and masks are refused, the state kept
    assert!(sim.set_work_area([0.1, 0.1, 0.1, 0.2]).is_err());
    assert!(sim.set_work_area([0.0, 0.0, 1.0, 0.2]).is_err());
    assert_eq!(sim.work_area().bounds, station);
    let everywhere = vec![true; g.cell_count()];
    assert!((sim.volume_in(&everywhere).unwrap() - sim.ledger().grid).abs() < 1e-15);
    let rest: Vec<bool> = mask.iter().map(|m| !m).collect();
    let parts = sim.volume_in(&mask).unwrap() + sim.volume_in(&rest).unwrap();
    assert!((parts - sim.ledger().grid).abs() < 1e-15);
    assert!(sim.metrics_in(&mask[1..]).is_err() && sim.volume_in(&mask[1..]).is_err());
    assert!(sim.metrics_in(&vec![false; g.cell_count()]).is_err());
}

#[test]
fn a_new_state_pays_for_its_bits_when_it_is_set_not_at_the_first_sweep() {
    // the default walk under Algorithm 1 keeps the bits: built by the constructor and
    // by observe, carried by a clone, so a sweep's cost does not grow with the map
    let s = scenario::builtin(scenario::Suite::Margin, 2).unwrap();
    let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap();
    let mut sim = Simulator::new(&scene);
    assert!(!sim.active.is_stale());
    assert_eq!(
        sim.active,
        ActiveCells::of(scene.map.geometry(), scene.map.data(), sim.target_height())
    );
    let clone = sim.clone();
    assert!(!clone.active.is_stale());
    sim.sweep([0.3, 0.3], [1.0, 0.4]).unwrap();
    sim.observe(&scene.map, None).unwrap();
    assert!(!sim.active.is_stale() && sim.active == clone.active);
    // a model whose cell update is not Algorithm 1's never reads them: left for later
    let lossy = Model {
        residue: 0.2,
        ..Model::default()
    };
    let mut other = Simulator::with_model(&scene, scene.map.resolution(), lossy).unwrap();
    assert!(other.active.is_stale());
    other.set_model(Model::default()).unwrap();
    let mut reference = Simulator::new(&scene);
    reference.set_walk(Walk::Reference);
    for (a, b) in [([0.3, 0.3], [1.0, 0.4]), ([0.9, 0.2], [0.2, 0.6])] {
        let (x, y) = (other.sweep(a, b).unwrap(), reference.sweep(a, b).unwrap());
        assert_eq!((x.scraped, x.deposited), (y.scraped, y.deposited));
    }
    assert_eq!(other.map().data(), reference.map().data());
}

#[test]
fn a_models_draws_fail_whole_fills_and_spread_the_finish_and_average_to_its_expectation() {
    let scene = scenario_scene(3);
    let model = Model {
        fill_failure: 0.4,
        finish_spread: 0.0008,
        ..Model::default()
    };
    let sweeps = [
        ([0.2, 0.3], [1.1, 0.35]),
        ([1.1, 0.5], [0.2, 0.45]),
        ([0.3, 0.6], [1.0, 0.2]),
    ];
    let run = |key: Option<u64>| {
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
        sim.set_draws(key);
        let r: Vec<SweepResult> = sweeps.iter().map(|&(a, b)| sim.sweep(a, b).unwrap()).collect();
        (sim, r)
    };
    // without draws: the expectation, a deposition of 0.6 on every fill, no spread
    let (mean, mr) = run(None);
    let (expected, er) = {
        let m = Model {
            deposition: 0.6,
            ..Model::default()
        };
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), m).unwrap();
        let r: Vec<SweepResult> = sweeps.iter().map(|&(a, b)| sim.sweep(a, b).unwrap()).collect();
        (sim, r)
    };
    assert_eq!(mr, er);
    assert_eq!(mean.map(), expected.map());
    // with draws: the same key gives the same sweeps, another key others
    let (a, ra) = run(Some(1));
    let (a2, ra2) = run(Some(1));
    assert_eq!((a.map(), &ra), (a2.map(), &ra2));
    let (b, _) = run(Some(2));
    assert_ne!(a.map(), b.map());
    // a failed fill falls off whole: each cell the first sweep filled either reached
    // the plane (then spread around it) or stayed as it was
    let mut first = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
    first.set_draws(Some(1));
    let before = first.map().clone();
    let r = first.sweep(sweeps[0].0, sweeps[0].1).unwrap();
    let h = first.target_height();
    let (mut failed, mut held) = (0, 0);
    for (e0, e1) in before.data().iter().zip(first.map().data()) {
        if *e0 < h && e1 != e0 {
            held += 1;
            assert!((e1 - h).abs() < 0.006, "a fill ends near the plane: {e0} -> {e1}");
        } else if *e0 < h {
            failed += 1;
        }
    }
    assert!(held > 50 && failed > 0 && r.fell_off > 0.0, "{held} {failed} {r:?}");
    // over many keys the fall-off averages to the expectation's (the same fills paid)
    let keys = 64;
    let fell: f64 = (0..keys)
        .map(|k| {
            let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
            sim.set_draws(Some(100 + k));
            sim.sweep(sweeps[0].0, sweeps[0].1).unwrap().fell_off
        })
        .sum::<f64>()
        / keys as f64;
    let expect = mr[0].fell_off;
    assert!((fell - expect).abs() < 0.15 * expect, "{fell} against {expect}");
    // a model without randomness ignores draws, bit for bit
    let mut plain = Simulator::new(&scene);
    let mut keyed = Simulator::new(&scene);
    keyed.set_draws(Some(5));
    for &(a, b) in &sweeps {
        assert_eq!(plain.sweep(a, b).unwrap(), keyed.sweep(a, b).unwrap());
    }
    assert_eq!(plain.map(), keyed.map());
}

#[test]
fn mirrored_draws_are_the_antithetic_twin_of_the_same_keys() {
    let scene = scenario_scene(3);
    let (a, b) = ([0.2, 0.3], [1.1, 0.35]);
    let first = |model: Model, mirrored: bool| {
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), model).unwrap();
        sim.set_draws(Some(1));
        sim.set_mirrored(mirrored);
        let before = sim.map().clone();
        let r = sim.sweep(a, b).unwrap();
        (before, sim, r)
    };
    // at a failure probability of one half a cell's fill fails in exactly one of the twins:
    // where the first sweep of both fills the same cells, their failed cells part them
    let halves = Model {
        fill_failure: 0.5,
        ..Model::default()
    };
    let (before, plain, _) = first(halves, false);
    let (_, twin, _) = first(halves, true);
    let h = plain.target_height();
    let (mut both, mut one) = (0, 0);
    for ((e0, p), t) in before.data().iter().zip(plain.map().data()).zip(twin.map().data()) {
        if *e0 < h {
            match (p != e0, t != e0) {
                (true, true) => both += 1,
                (false, false) => {}
                _ => one += 1,
            }
        }
    }
    // no low cell's fill holds in both (u and 1 − u are not both at least one half)
    assert!(both == 0 && one > 1000, "{one} {both}");
    // a finish spread alone: the twins' offsets are opposite, so where neither is cut
    // short by its bin or the bare wall the mean of the pair is the spread-free finish
    let spread = Model {
        finish_spread: 0.0005,
        ..Model::default()
    };
    let (_, p, _) = first(spread, false);
    let (_, t, _) = first(spread, true);
    let flat = {
        let mut sim = Simulator::with_model(&scene, scene.map.resolution(), Model::default()).unwrap();
        sim.sweep(a, b).unwrap();
        sim
    };
    let worked: Vec<f64> = p
        .map()
        .data()
        .iter()
        .zip(t.map().data())
        .zip(flat.map().data())
        .filter(|((x, y), _)| (**x - h).abs() > 1e-12 && (**y - h).abs() > 1e-12)
        .map(|((x, y), f)| 0.5 * (x + y) - f)
        .collect();
    let centred = worked.iter().filter(|d| d.abs() < 1e-9).count();
    assert!(
        worked.len() > 50 && centred * 2 > worked.len(),
        "{centred} of {}",
        worked.len()
    );
    // not mirrored: the plain draws, as before
    let (_, again, _) = first(halves, false);
    assert_eq!(again.map(), plain.map());
}
