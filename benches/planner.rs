//! One PLASTR (PI²) iteration: K = 25 noisy copies of an N = 5 sweep horizon rolled
//! out from the current state, plus the noiseless one, and the update. On 1 and 2
//! threads on the default scene, and on 2 threads on a 3.0 m × 2.5 m wall. Then one
//! whole plan of `plastr` (the elite search, defaults) on the first state of the
//! default scene, on 2 threads, beside one whole plan of PLASTR 'random'.
//!
//!     cargo bench --bench planner

use _core::plan::{Elites, ElitesConfig, Optimizer, Pi2, Pi2Config};
use _core::scenario::{self, ScenarioSpec};
use _core::{Scene, Simulator, Trowel, DEFAULT_NU};
use criterion::{criterion_group, criterion_main, Criterion};

fn simulator(spec: &ScenarioSpec, seed: u64) -> Simulator {
    let s = scenario::generate(spec, seed).unwrap();
    Simulator::new(&Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap())
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("PI2 iteration K=25 N=5");
    let config = Pi2Config::default();
    let default = simulator(&ScenarioSpec::default(), 0xB017_0000);
    let large = simulator(
        &ScenarioSpec {
            work_width: 2.7,
            work_height: 2.2,
            ..ScenarioSpec::default()
        },
        7,
    );
    // the same horizon on both walls (it lies in both work areas), so the large wall
    // measures what the wall's size costs, not longer random sweeps
    let pool1 = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let theta = Optimizer::new(&config, &pool1, &default).initial();
    for (name, sim, threads) in [
        ("default scene", &default, 1),
        ("default scene", &default, 2),
        ("large wall", &large, 2),
    ] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut opt = Optimizer::new(&config, &pool, sim);
        let mut t = 0;
        g.bench_function(format!("{name}, {threads} thread(s)"), |b| {
            b.iter(|| {
                let mut th = theta.clone();
                t += 1;
                opt.iterate(&mut th, t, true).cost
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("one plan, first state, 2 threads");
    g.sample_size(10);
    let mut elites = Elites::new(ElitesConfig::default(), 2).unwrap();
    g.bench_function("plastr", |b| b.iter(|| elites.plan(&default)));
    let mut random = Pi2::new(Pi2Config::default(), 2).unwrap();
    g.bench_function("plastr-random", |b| {
        b.iter(|| {
            random.reset(); // no warm start: the same plan every time
            random.plan(&default)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
