//! Simulator speed in time per trowelled metre (the paper's unit: 2.44 ms/m).
//!
//! Each criterion iteration is one metre of trowelling: random sweeps with start and
//! goal uniform in the default work area, on realistic plaster (a built-in scenario),
//! restarted from the initial plaster every 20 sweeps, as in one episode. Only the
//! sweeps are timed. Reported per iteration, so criterion's "time" reads directly as
//! time/metre. The 3.0 m × 2.5 m wall replays the same sweeps (they lie in its work
//! area too) on its own plaster: uniform sweeps over its near-square work area would
//! be more often diagonal, which costs more per metre whatever the wall's size.
//!
//! "late in an episode" starts every 20 sweeps from the default scene after 40 other
//! random sweeps (most of its cells at the target height, the rest mostly hollows the
//! buffer cannot fill). The "reference walk" cases run the same sweeps through the walk
//! that visits every swept cell (`Walk::Reference`), whose results the
//! default walk gives to the last bit: their ratio is the speed-up, measured in one run.
//!
//! Before timing it prints the sweep hash: FNV-1a over the bits of every result, grid
//! and buffer of 200 of these sweeps from each start, both walks, and under a model with
//! every effect, and in the simulated real world (`World`); a change that keeps the simulator's results keeps it
//! (`cargo bench --bench simulator -- hash` prints it alone).
//!
//!     cargo bench --bench simulator

use std::time::{Duration, Instant};

use _core::real::world::{World, WorldParams};
use _core::scenario::{self, ScenarioSpec};
use _core::{Model, Rng, Scene, Simulator, Trowel, Walk, DEFAULT_NU};
use criterion::{criterion_group, criterion_main, Criterion};

const EPISODE: usize = 20;

fn scene(spec: &ScenarioSpec, seed: u64) -> Scene {
    let s = scenario::generate(spec, seed).unwrap();
    Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap()
}

fn random_sweeps(scene: &Scene, n: usize) -> Vec<([f64; 2], [f64; 2])> {
    let mut rng = Rng::new(2024);
    let [x0, y0, x1, y1] = scene.work_area.bounds;
    let mut p = move || [rng.range(x0, x1), rng.range(y0, y1)];
    (0..n).map(|_| (p(), p())).collect()
}

/// Time for `metres` of random sweeps from `start`, only the sweeps timed.
fn per_metre(start: &Simulator, sweeps: &[([f64; 2], [f64; 2])], iters: u64) -> Duration {
    let target = iters as f64;
    let (mut elapsed, mut metres, mut i) = (Duration::ZERO, 0.0, 0usize);
    while metres < target {
        let mut sim = start.clone();
        for _ in 0..EPISODE {
            let (a, b) = sweeps[i % sweeps.len()];
            i += 1;
            let t = Instant::now();
            let r = sim.sweep(a, b).unwrap();
            elapsed += t.elapsed();
            metres += r.length;
        }
    }
    elapsed.mul_f64(target / metres)
}

/// FNV-1a, fed 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn add(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// The sweep hash (module docs) of 200 sweeps from `start`, restarted every episode.
fn hash_sweeps(h: &mut Fnv, start: &Simulator, sweeps: &[([f64; 2], [f64; 2])]) {
    for episode in sweeps.chunks(EPISODE).take(10) {
        let mut sim = start.clone();
        for &(a, b) in episode {
            let r = sim.sweep(a, b).unwrap();
            for v in [
                r.length,
                r.pitch,
                r.tau_acc,
                r.tau_dep,
                r.scraped,
                r.deposited,
                r.spilled,
            ] {
                h.add(v.to_bits());
            }
            h.add(r.steps);
            h.add(r.cells as u64);
        }
        let data = sim.map().data().iter().chain(sim.buffer());
        data.for_each(|v| h.add(v.to_bits()));
        h.add(sim.spilled().to_bits());
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulator per trowelled metre");
    let default = scene(&ScenarioSpec::default(), 0xB017_0000);
    let sweeps = random_sweeps(&default, 4000);
    let fresh = Simulator::new(&default);
    let mut late = fresh.clone();
    for &(a, b) in &random_sweeps(&default, 4040)[4000..] {
        late.sweep(a, b).unwrap();
    }
    let reference = |sim: &Simulator| {
        let mut sim = sim.clone();
        sim.set_walk(Walk::Reference);
        sim
    };
    let large_spec = ScenarioSpec {
        work_width: 2.7,
        work_height: 2.2,
        ..ScenarioSpec::default()
    };
    let large = Simulator::new(&scene(&large_spec, 7));
    let effects = Model {
        b: Some(0.03),
        capacity: 0.7,
        edge_spill: 0.3,
        deposition: 0.8,
        residue: 0.2,
        smear: 0.3,
        ..Model::default()
    };
    let modelled = Simulator::with_model(&default, default.map.resolution(), effects).unwrap();
    let spill = Model {
        edge_spill: 0.25,
        ..Model::default()
    };
    let spilling = Simulator::with_model(&default, default.map.resolution(), spill).unwrap();
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for start in [&fresh, &late, &large, &modelled, &spilling] {
        hash_sweeps(&mut h, start, &sweeps);
        hash_sweeps(&mut h, &reference(start), &sweeps);
    }
    // the simulator alone: Algorithm 1 and the models around it, unchanged since the
    // paper's Table III was simulated
    println!("sweep hash: {:016x}", h.0);
    // the simulated real world: the simulator under its model, with draws
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for episode in sweeps.chunks(EPISODE).take(10) {
        let mut world = World::new(
            &default,
            WorldParams {
                seed: 3,
                ..WorldParams::default()
            },
        )
        .unwrap();
        for &(a, b) in episode {
            h.add(world.sweep(a, b).unwrap().scraped.to_bits());
        }
        let sim = world.simulator();
        sim.map()
            .data()
            .iter()
            .chain(sim.buffer())
            .for_each(|v| h.add(v.to_bits()));
        h.add(world.lost().to_bits());
    }
    println!("world hash: {:016x}", h.0);
    for (name, start) in [
        ("default scene 1.3 m x 0.9 m", fresh.clone()),
        ("default scene, reference walk", reference(&fresh)),
        ("late in an episode", late.clone()),
        ("late in an episode, reference walk", reference(&late)),
    ] {
        g.bench_function(name, |b| b.iter_custom(|n| per_metre(&start, &sweeps, n)));
    }
    g.bench_function("large wall 3.0 m x 2.5 m", |b| {
        b.iter_custom(|n| per_metre(&large, &sweeps, n))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
