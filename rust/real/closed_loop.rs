//! The closed loop's settings (`plastr.Loop`): which parts of the loop use the
//! measurements, and their parameters. The loop itself runs in Python
//! (`plastr.world.closed_loop`); its settings are declared here so that their defaults
//! and checks are in one place.

use crate::error::{Error, Result};
use crate::fields::Check;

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
        /// The stop rule's threshold: predicted gain per swept cell, in units of
        /// `camera_sigma`.
        stop_gain: f64 = 0.25, Check::Within { min: 0.0, max: 100.0 };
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
            ..Self::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
