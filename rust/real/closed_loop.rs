//! The closed loop's settings (`plastr.Loop`): which parts of the loop use the
//! measurements, and their parameters; and what the loop reads off two measurements
//! that no camera sees directly, the trowel's load ([`measured_buffer`]). The loop
//! itself runs in Python (`plastr.real.closed_loop`); its settings are declared here so
//! that their defaults and checks are in one place.

use crate::error::{Error, Result};
use crate::fields::Check;
use crate::sim::{ElevationMap, Simulator, SweepResult};

/// The most pairs a calibration window holds or models a refit scores (a typo guard).
pub const MAX_CALIBRATION: usize = 100_000;

crate::fields! {
    /// How the closed loop uses its measurements; each part can be switched off for the
    /// ablation.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct LoopSettings("") {
        /// Fuse the model's prediction with each measurement into a per-cell estimate.
        fusion: bool = true, Check::Any;
        /// Refit the model online to the last executed sweeps.
        calibrate: bool = true, Check::Any;
        /// End the episode when the planned sweep's predicted gain is below what the
        /// camera resolves.
        stop: bool = true, Check::Any;
        /// The project's planner trowels to the finish asked for: its terminal cost does
        /// not count deviations within the completed area's tolerance (±2 mm), which a
        /// rough plaster and a noisy camera would not keep anyway (docs/design.md).
        finish: bool = true, Check::Any;
        /// Keep the planner's trowel buffer to what the measured maps say came off the
        /// wall ([`measured_buffer`]), not the model's open-loop prediction, which
        /// drifts from the blade's load with every sweep the world does not follow.
        /// Off by default since issue 46: with the stop rule on it cost 0.04 of
        /// completed area in the default world and in 0.2.0's (docs/results.md,
        /// "Knowing when it is done").
        buffer: bool = false, Check::Any;
        /// Estimate the camera's systematic error (a plane, measured minus true) from the
        /// cells each sweep's blade set and from bare wall no sweep reached
        /// (`crate::sensing::camera_error`), and correct every map by it before the rest
        /// of the loop reads it.
        camera: bool = true, Check::Any;
        /// The camera's per-cell noise, m (the paper's Table I noise row, 0.78 mm, is the
        /// difference of two measurements, so 0.78/√2).
        camera_sigma: f64 = 0.00055, Check::POSITIVE;
        /// The model's one-step error on swept cells (its swept RMSE), m.
        model_sigma: f64 = 0.002, Check::POSITIVE;
        /// What an untouched cell may change per sweep, m.
        drift_sigma: f64 = 0.0001, Check::NON_NEGATIVE;
        /// Pairs (the last executed sweeps) a refit is fitted to.
        calibration_window: usize = 12, Check::Count { min: 1, max: MAX_CALIBRATION };
        /// Most models a refit scores.
        calibration_evaluations: usize = 24, Check::Count { min: 1, max: MAX_CALIBRATION };
        /// Pairs needed before the first refit (fewer let a fit explain one sweep's noise).
        calibration_min_pairs: usize = 6, Check::Count { min: 1, max: MAX_CALIBRATION };
        /// The refit reads the model's per-cell spreads (failed fills, the finish) off
        /// its window too, not only the means; off by default: on 13 vertical paper
        /// walls a nominal start so refitted stopped 3 actions sooner and completed
        /// 0.027 less (docs/results.md), and a window of 12 sweeps holds few fills.
        calibration_spreads: bool = false, Check::Any;
        /// The stop rule's threshold, in standard deviations of what the camera reads
        /// of a sweep's change: `camera_sigma`·ρ²·√(cells swept). The planned sweep's
        /// expected gain (the fall of the finish cost, at the efficiency the last
        /// sweeps realised) must exceed it.
        stop_gain: f64 = 2.0, Check::Within { min: 0.0, max: 100.0 };
        /// Executed sweeps whose realised gain (measured) over their predicted one
        /// is the stop rule's efficiency.
        stop_window: usize = 3, Check::Count { min: 1, max: MAX_CALIBRATION };
    }
    also window_holds_min_pairs;
}

/// A refit needs `calibration_min_pairs` pairs within its window.
fn window_holds_min_pairs(s: &LoopSettings) -> Result<()> {
    if s.calibration_min_pairs > s.calibration_window {
        return Err(Error::Exceeds {
            name: "calibration_min_pairs",
            value: s.calibration_min_pairs,
            limit_name: "calibration_window",
            limit: s.calibration_window,
            why: "it would never calibrate",
        });
    }
    Ok(())
}

impl LoopSettings {
    /// The paper's loop: plan on each raw measurement, the model fixed, all actions.
    pub fn plain() -> Self {
        Self {
            fusion: false,
            calibrate: false,
            stop: false,
            finish: false,
            buffer: false,
            camera: false,
            ..Self::default()
        }
    }
}

/// The trowel's load after a sweep as the measured maps say it (the loop's `buffer`
/// part). The blade's load cannot be measured, but what left the wall can, and so can
/// the fill that did not arrive. The blade held `held` (m³) before the sweep. It took
/// what the wall lost from `before` to `after` over the cells the sweep can have
/// changed (its footprint and a blade's length around it: what falls off the blade
/// ahead of the trailing edge, the edge spill beside it). It paid, besides, for the
/// fill the model predicted (`planned`, the map the model swept, against `sim`'s map
/// after it) where the maps show less arriving: that plaster fell off, or was never on
/// the blade, and either way is not on it now. And it lost `result.spilled` (spill,
/// fill the model lets fall off). The load left is spread over the bins as `sim`'s own
/// prediction (the model's, after the sweep) spreads it, evenly where the prediction
/// is empty; it is at least 0 and at most what the blade holds before it spills
/// (`result.tau_acc`), since camera noise reads either way. A camera's tilt or offset
/// is common to both maps and drops out of every difference.
pub fn measured_buffer(
    sim: &Simulator,
    result: &SweepResult,
    planned: &ElevationMap,
    before: &ElevationMap,
    after: &ElevationMap,
    held: f64,
) -> Result<Vec<f64>> {
    let g = *sim.map().geometry();
    for (name, m) in [("planned", planned), ("before", before), ("after", after)] {
        let o = m.geometry();
        if *o != g {
            return Err(Error::Sensing(format!(
                "the map {name} ({} x {} at {} m) is not on the simulator's grid ({} x {} at {} m)",
                o.rows, o.cols, o.resolution, g.rows, g.cols, g.resolution
            )));
        }
    }
    crate::error::finite("held", held)?;
    let footprint = sim.footprint(result.start, result.goal)?;
    let reach = (sim.trowel().length / g.resolution).ceil() as usize + 1;
    let region = dilate(&footprint, g.rows, g.cols, reach);
    // what the wall gained around the sweep, and of it, on the cells the model filled,
    // against what the model filled them with
    let (mut gained, mut filled, mut arrived) = (0.0, 0.0, 0.0);
    let cells = sim.map().data().iter().zip(planned.data());
    for ((r, (p, q)), (a, b)) in region.iter().zip(cells).zip(after.data().iter().zip(before.data())) {
        if !r {
            continue;
        }
        gained += a - b;
        if p > q {
            filled += p - q;
            arrived += a - b;
        }
    }
    let area = g.cell_area();
    let missing = (filled - arrived).max(0.0) * area;
    let load = (held - gained * area - missing - result.spilled).clamp(0.0, result.tau_acc.max(0.0));
    let predicted = sim.buffer();
    let total: f64 = predicted.iter().sum();
    let n = predicted.len() as f64;
    Ok(predicted
        .iter()
        .map(|&b| if total > 0.0 { load * b / total } else { load / n })
        .collect())
}

/// `mask` (rows × cols) grown by `r` cells in every direction (a square), in two
/// passes of running counts: linear in the grid whatever `r`.
pub(crate) fn dilate(mask: &[bool], rows: usize, cols: usize, r: usize) -> Vec<bool> {
    let pass = |m: &[bool], along_rows: bool| -> Vec<bool> {
        let (lines, len) = if along_rows { (rows, cols) } else { (cols, rows) };
        let at = |line: usize, k: usize| if along_rows { line * cols + k } else { k * cols + line };
        let mut out = vec![false; m.len()];
        for line in 0..lines {
            // ones within [k − r, k + r], kept as the window slides
            let mut ones = (0..=r.min(len - 1)).filter(|&k| m[at(line, k)]).count();
            for k in 0..len {
                out[at(line, k)] = ones > 0;
                if k + r + 1 < len && m[at(line, k + r + 1)] {
                    ones += 1;
                }
                if k >= r && m[at(line, k - r)] {
                    ones -= 1;
                }
            }
        }
        out
    };
    pass(&pass(mask, true), false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::world::{World, WorldParams};
    use crate::scenario;
    use crate::sim::{Scene, Trowel};

    fn scene() -> Scene {
        let s = scenario::builtin(scenario::Suite::Margin, 3).unwrap();
        Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap()
    }

    #[test]
    fn dilation_grows_a_cell_into_a_square_cut_at_the_edges() {
        let (rows, cols) = (7, 9);
        let mut m = vec![false; rows * cols];
        m[3 * cols + 1] = true;
        let d = dilate(&m, rows, cols, 2);
        for r in 0..rows {
            for c in 0..cols {
                let want = (1..=5).contains(&r) && c <= 3;
                assert_eq!(d[r * cols + c], want, "({r}, {c})");
            }
        }
        assert_eq!(dilate(&m, rows, cols, 0), m);
        assert!(dilate(&m, rows, cols, 20).iter().all(|&x| x));
    }

    #[test]
    fn the_maps_of_the_models_own_sweep_give_its_own_buffer() {
        let mut sim = Simulator::new(&scene());
        sim.sweep([0.3, 0.2], [0.9, 0.25]).unwrap();
        let before = sim.map().clone();
        let held: f64 = sim.buffer().iter().sum();
        let r = sim.sweep([0.9, 0.35], [0.3, 0.4]).unwrap();
        let got = measured_buffer(&sim, &r, &before, &before, sim.map(), held).unwrap();
        for (a, b) in got.iter().zip(sim.buffer()) {
            assert!((a - b).abs() < 1e-12 * held.max(1e-9), "{a} against {b}");
        }
    }

    #[test]
    fn the_maps_follow_the_blade_where_the_model_does_not() {
        // a world whose fills fail, whose blade drops half its load onto the wall where
        // each sweep ends and leaves a rough finish with burrs; the model knows none of
        // it. What came off the wall and did not arrive where the model filled is off
        // the blade (none of what drops is lost here: lost plaster the maps cannot tell
        // from a load).
        let params = WorldParams {
            model: crate::sim::Model {
                fill_failure: 0.3,
                finish_spread: 0.0009,
                lift_off: 0.5,
                burr: 0.0006,
                ..Default::default()
            },
            ..WorldParams::default()
        };
        let mut world = World::new(&scene(), params).unwrap();
        let mut open = Simulator::new(&scene()); // the model's own buffer, never corrected
        let mut model = Simulator::new(&scene());
        let mut believed = 0.0;
        let sweeps = [
            ([0.3, 0.2], [0.9, 0.25]),
            ([0.9, 0.35], [0.3, 0.4]),
            ([0.4, 0.5], [0.8, 0.3]),
            ([0.2, 0.6], [1.0, 0.6]),
        ];
        for (k, (a, b)) in sweeps.into_iter().enumerate() {
            let before = world.simulator().map().clone();
            let bins = model.buffer().len();
            model
                .observe(&before, Some(&vec![believed / bins as f64; bins]))
                .unwrap();
            open.observe(&before, None).unwrap();
            let r = model.sweep(a, b).unwrap();
            open.sweep(a, b).unwrap();
            world.sweep(a, b).unwrap();
            believed = measured_buffer(&model, &r, &before, &before, world.simulator().map(), believed)
                .unwrap()
                .iter()
                .sum();
            let truth: f64 = world.simulator().buffer().iter().sum();
            let predicted: f64 = open.buffer().iter().sum();
            assert!(
                (believed - truth).abs() < 0.2 * (predicted - truth).abs() + 1e-7,
                "sweep {k}: believed {believed}, the blade's {truth}, the model's {predicted}"
            );
        }
    }

    #[test]
    fn bad_settings_name_the_field() {
        LoopSettings::default().validate().unwrap();
        LoopSettings::plain().validate().unwrap();
        let bad = [
            (
                LoopSettings {
                    calibration_window: 0,
                    ..Default::default()
                },
                "calibration_window must be at least 1",
            ),
            (
                LoopSettings {
                    calibration_min_pairs: 20,
                    ..Default::default()
                },
                "would never calibrate",
            ),
            (
                LoopSettings {
                    stop_gain: -1.0,
                    ..Default::default()
                },
                "stop_gain must lie in",
            ),
            (
                LoopSettings {
                    camera_sigma: 0.0,
                    ..Default::default()
                },
                "camera_sigma must be positive",
            ),
            (
                LoopSettings {
                    drift_sigma: f64::NAN,
                    ..Default::default()
                },
                "drift_sigma must lie in",
            ),
        ];
        for (s, msg) in bad {
            let err = s.validate().unwrap_err().to_string();
            assert!(err.contains(msg), "{err} should say {msg}");
        }
    }
}
