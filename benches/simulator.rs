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
//! that visits every swept cell (`Simulator::use_reference_walk`), whose results the
//! default walk gives to the last bit: their ratio is the speed-up, measured in one run.
//!
//!     cargo bench --bench simulator

use std::time::{Duration, Instant};

use _core::scenario::{self, ScenarioSpec};
use _core::{Rng, Scene, Simulator, Trowel, DEFAULT_NU};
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
        sim.use_reference_walk(true);
        sim
    };
    for (name, start) in [
        ("default scene 1.3 m x 0.9 m", fresh.clone()),
        ("default scene, reference walk", reference(&fresh)),
        ("late in an episode", late.clone()),
        ("late in an episode, reference walk", reference(&late)),
    ] {
        g.bench_function(name, |b| b.iter_custom(|n| per_metre(&start, &sweeps, n)));
    }
    let large_spec = ScenarioSpec {
        work_width: 2.7,
        work_height: 2.2,
        ..ScenarioSpec::default()
    };
    let large = Simulator::new(&scene(&large_spec, 7));
    g.bench_function("large wall 3.0 m x 2.5 m", |b| {
        b.iter_custom(|n| per_metre(&large, &sweeps, n))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
