//! Fuzzing the simulator and the rasteriser with proptest (cargo-fuzz needs a nightly
//! toolchain, which this project's machines do not have): arbitrary maps, trowels,
//! steps and sweeps, including non-finite and huge values. The core must return an
//! error or a result, never panic, and every accepted sweep must conserve volume.
//!
//! Budget: `PLASTR_FUZZ_CASES` cases (default 6 000, about 4 s of one core in the tests' build;
//! CI runs the default; `PLASTR_FUZZ_CASES=200000 cargo test --release fuzz` searches longer). Failing
//! inputs are kept in `rust/sim/corpus.proptest-regressions` (the corpus) and replayed first.

use proptest::prelude::*;

use crate::{ElevationMap, Rng, Scene, Simulator, Trowel};

fn cases() -> u32 {
    std::env::var("PLASTR_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6_000)
}

/// A coordinate: mostly on or near the map, sometimes far away, huge or not finite.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -0.2f64..1.2,
        1 => -1e4f64..1e4,
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(1e300), Just(-1e300), Just(0.0)],
    ]
}

fn positive_or_bad() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => 1e-3f64..0.5,
        1 => prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(f64::INFINITY), Just(1e300), Just(1e-300)],
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: crate::sim::proptest_corpus(),
        ..ProptestConfig::default()
    })]
    #[test]
    fn the_simulator_never_panics_and_conserves_volume(
        rows in 1usize..48, cols in 1usize..48,
        seed in any::<u64>(),
        res in prop_oneof![4 => 0.002f64..0.05, 1 => prop_oneof![Just(1e-6), Just(1e3), Just(0.0), Just(f64::NAN)]],
        relief in prop_oneof![Just(0.0), 0.0f64..0.05, Just(1e3)],
        width in positive_or_bad(), length in positive_or_bad(), bins in 0usize..40, b in positive_or_bad(),
        pitch_min in -0.1f64..0.5, pitch_max in 0.0f64..1.7, clearance in -0.01f64..0.01,
        step in prop_oneof![Just(None), (0.01f64..20.0).prop_map(Some)],
        nu in prop_oneof![-1e-4f64..1e-3, Just(f64::NAN)],
        work in proptest::option::of((coordinate(), coordinate(), coordinate(), coordinate())),
        sweeps in proptest::collection::vec((coordinate(), coordinate(), coordinate(), coordinate()), 1..10),
    ) {
        let mut rng = Rng::new(seed);
        let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-relief * 0.1, relief)).collect();
        let Ok(map) = ElevationMap::new(rows, cols, data, res, [0.0, 0.0]) else { return Ok(()) };
        let trowel = Trowel { width, length, bins, b, pitch_min, pitch_max, clearance };
        let work = work.map(|(a, b, c, d)| [a, b, c, d]);
        let Ok(scene) = Scene::new(map, work, trowel, nu) else { return Ok(()) };
        let sim = match step {
            None => Ok(Simulator::new(&scene)),
            Some(k) => Simulator::with_step(&scene, k * res),
        };
        let Ok(mut sim) = sim else { return Ok(()) };
        let total = sim.ledger().total;
        // relative to the volumes that can move (cells and the gap to the target height),
        // with a floor of 1e-15 m³ (a cube of 0.1 mm) for rounding on near-empty walls
        let g = sim.map().geometry();
        let moved = sim.map().data().iter().map(|v| v.abs() + sim.target_height().abs()).sum::<f64>() * g.cell_area();
        let tolerance = 1e-9 * (total.abs() + moved) + 1e-15;
        for (x0, y0, x1, y1) in sweeps {
            match sim.sweep([x0, y0], [x1, y1]) {
                Ok(r) => {
                    prop_assert!(r.scraped >= 0.0 && r.deposited >= 0.0 && r.spilled >= 0.0);
                    prop_assert!(r.spilled <= r.scraped * (1.0 + 1e-12) + 1e-18);
                }
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
            let l = sim.ledger();
            prop_assert!(l.grid.is_finite() && l.buffer.is_finite() && l.spilled.is_finite());
            prop_assert!((l.total - total).abs() <= tolerance, "volume {} -> {}", total, l.total);
            let m = sim.metrics();
            prop_assert!((0.0..=1.0).contains(&m.completed_area) && m.rmse.is_finite());
        }
    }
}
