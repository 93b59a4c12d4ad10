//! The two walks of a sweep's cells, timed sweep by sweep in turn on the same sweeps, so
//! both see the same machine: the walk of the cells off the target plane (the default)
//! against the reference walk of every swept cell, whose results it gives to the last
//! bit (checked here for every sweep). The workload is benches/simulator.rs's: random
//! sweeps on the default scene restarted every 20 sweeps, from the fresh wall and from
//! the wall after 40 other random sweeps ("late in an episode").
//!
//!     cargo bench --bench walks

use std::time::Instant;

use _core::scenario::{self, ScenarioSpec};
use _core::{Rng, Scene, Simulator, Trowel, Walk, DEFAULT_NU};

const METRES: f64 = 400.0;
const REPEATS: usize = 5;

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` (the test command's check that
    // every target builds and runs) does not, and then one short run still compares the
    // walks, as criterion runs each benchmark once in its test mode
    let bench = std::env::args().any(|a| a == "--bench");
    let (length, repeats) = if bench { (METRES, REPEATS) } else { (2.0, 1) };
    let s = scenario::generate(&ScenarioSpec::default(), 0xB017_0000).unwrap();
    let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), DEFAULT_NU).unwrap();
    let mut rng = Rng::new(2024);
    let [x0, y0, x1, y1] = scene.work_area.bounds;
    let mut p = move || [rng.range(x0, x1), rng.range(y0, y1)];
    let sweeps: Vec<_> = (0..4040).map(|_| (p(), p())).collect();
    let fresh = Simulator::new(&scene);
    let mut late = fresh.clone();
    for &(a, b) in &sweeps[4000..] {
        late.sweep(a, b).unwrap();
    }
    for (name, start) in [("default scene", &fresh), ("late in an episode", &late)] {
        let mut ratios = vec![];
        let mut line = String::new();
        for _ in 0..repeats {
            let (mut metres, mut i, mut fast, mut reference) = (0.0, 0, 0.0, 0.0);
            while metres < length {
                let mut f = start.clone();
                let mut r = start.clone();
                r.set_walk(Walk::Reference);
                for _ in 0..20 {
                    let (a, b) = sweeps[i % 4000];
                    i += 1;
                    let t = Instant::now();
                    let x = f.sweep(a, b).unwrap();
                    fast += t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    let y = r.sweep(a, b).unwrap();
                    reference += t.elapsed().as_secs_f64();
                    assert_eq!((x, f.map()), (y, r.map()), "the walks differ");
                    metres += x.length;
                }
            }
            ratios.push(reference / fast);
            line = format!(
                "{:.3} ms/m, reference walk {:.3} ms/m",
                fast * 1e3 / metres,
                reference * 1e3 / metres
            );
        }
        ratios.sort_by(f64::total_cmp);
        println!(
            "{name}: {line} (last run); reference / default over {repeats} runs: median {:.2}, range {:.2}-{:.2}",
            ratios[repeats / 2],
            ratios[0],
            ratios[repeats - 1]
        );
    }
}
