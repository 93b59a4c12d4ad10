//! Trowel geometry (paper section II): pitch choice, thresholds τ_acc (eq. 1) and
//! τ_dep (eq. 2), and the accumulation bins across the trailing edge.

use crate::error::{Error, Result};
use crate::fields::Check;

crate::fields! {
    /// A plastering trowel. Lengths in metres, angles in radians. The defaults are
    /// DESIGN.md's: 0.28 m × 0.12 m blade, 16 bins of 1.75 cm as in the paper, b = 2 cm,
    /// pitch in [2°, 45°], 1 mm clearance; a trowel is centimetres to a metre, so beyond
    /// [`MAX_SIZE`] a length is a unit mistake.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Trowel("trowel ") {
        /// Trailing-edge width w.
        width: f64 = 0.28, Check::Positive { max: MAX_SIZE };
        /// Blade length l, from the trailing edge to the blade top.
        length: f64 = 0.12, Check::Positive { max: MAX_SIZE };
        /// Number of accumulation bins across the edge.
        bins: usize = 16, Check::Count { min: 1, max: MAX_BINS };
        /// Design distance b of eq. 2: how far from the edge the buffer must be filled
        /// before the trowel deposits.
        b: f64 = 0.02, Check::Positive { max: MAX_SIZE };
        /// Least pitch, radians.
        pitch_min: f64 = 2f64.to_radians(), Check::POSITIVE;
        /// Greatest pitch, radians, below a right angle.
        pitch_max: f64 = 45f64.to_radians(), Check::POSITIVE;
        /// Extra height the blade top keeps above the highest plaster it sweeps over.
        clearance: f64 = 0.001, Check::NON_NEGATIVE;
    }
    also pitches_in_order;
}

/// Most accumulation bins accepted.
pub const MAX_BINS: usize = 4096;

/// Largest trowel dimension accepted, metres.
pub const MAX_SIZE: f64 = 100.0;

/// The pitch clamp is below a right angle and in order.
fn pitches_in_order(t: &Trowel) -> Result<()> {
    let right = std::f64::consts::FRAC_PI_2;
    if t.pitch_max >= right {
        return Err(Error::OutOfRange {
            name: "trowel pitch_max",
            value: t.pitch_max,
            min: 0.0,
            max: right,
        });
    }
    if t.pitch_min > t.pitch_max {
        return Err(Error::OutOfRange {
            name: "trowel pitch_min",
            value: t.pitch_min,
            min: 0.0,
            max: t.pitch_max,
        });
    }
    Ok(())
}

impl Trowel {
    /// Width of one accumulation bin, w / n_bins.
    pub fn bin_width(&self) -> f64 {
        self.width / self.bins as f64
    }

    /// The smallest pitch whose blade top (l·sin α above the edge) clears `excess` (the
    /// highest plaster above the edge's plane in the swept footprint) plus the
    /// clearance, clamped to [pitch_min, pitch_max].
    pub fn pitch_for(&self, excess: f64) -> f64 {
        let sin = ((excess + self.clearance) / self.length).clamp(0.0, 1.0);
        sin.asin().clamp(self.pitch_min, self.pitch_max)
    }

    /// Accumulation threshold τ_acc = w·l²·sin α·cos α / 2 (eq. 1), m³.
    pub fn tau_acc(&self, pitch: f64) -> f64 {
        self.width * self.length * self.length * pitch.sin() * pitch.cos() / 2.0
    }

    /// Deposition threshold τ_dep = (w / n_bins)·b²·tan α / 2 (eq. 2), m³ per bin.
    pub fn tau_dep(&self, pitch: f64) -> f64 {
        self.bin_width() * self.b * self.b * pitch.tan() / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_match_hand_computed_values() {
        let t = Trowel::default();
        // alpha = 30 deg: sin = 0.5, cos = sqrt(3)/2, tan = 1/sqrt(3)
        let a = 30f64.to_radians();
        let acc = 0.28 * 0.0144 * 0.5 * (3f64.sqrt() / 2.0) / 2.0; // 8.7295e-4 m^3
        let dep = 0.0175 * 0.0004 * (1.0 / 3f64.sqrt()) / 2.0; // 2.0207e-6 m^3
        assert!((t.tau_acc(a) - acc).abs() < 1e-15 && (t.tau_acc(a) - 8.729_536e-4).abs() < 1e-9);
        assert!((t.tau_dep(a) - dep).abs() < 1e-18 && (t.tau_dep(a) - 2.020_726e-6).abs() < 1e-11);
        assert!((t.bin_width() - 0.0175).abs() < 1e-15);
    }

    #[test]
    fn pitch_is_the_smallest_clearing_angle_within_the_clamp() {
        let t = Trowel::default();
        // 5 mm mound + 1 mm clearance: sin a = 0.006 / 0.12 = 0.05 -> 2.8659 deg
        assert!((t.pitch_for(0.005).to_degrees() - 0.05f64.asin().to_degrees()).abs() < 1e-12);
        assert!((t.pitch_for(0.005).to_degrees() - 2.865_983).abs() < 1e-5);
        assert_eq!(t.pitch_for(-0.01), t.pitch_min); // nothing above the plane
        assert_eq!(t.pitch_for(0.0), t.pitch_min); // 1 mm clearance needs only 0.48 deg
        assert_eq!(t.pitch_for(0.5), t.pitch_max); // taller than the blade
                                                   // the blade top clears the mound exactly at the chosen pitch
        let a = t.pitch_for(0.03);
        assert!((t.length * a.sin() - 0.031).abs() < 1e-12);
    }

    #[test]
    fn invalid_trowels_name_the_field() {
        let bad = [
            Trowel {
                width: 0.0,
                ..Trowel::default()
            },
            Trowel {
                length: -0.1,
                ..Trowel::default()
            },
            Trowel {
                bins: 0,
                ..Trowel::default()
            },
            Trowel {
                b: f64::NAN,
                ..Trowel::default()
            },
            Trowel {
                pitch_max: 2.0,
                ..Trowel::default()
            },
            Trowel {
                pitch_min: 0.9,
                ..Trowel::default()
            },
            Trowel {
                clearance: -1.0,
                ..Trowel::default()
            },
        ];
        let names = ["width", "length", "bins", "b", "pitch_max", "pitch_min", "clearance"];
        for (t, name) in bad.iter().zip(names) {
            let msg = t.validate().unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
        Trowel::default().validate().unwrap();
    }
}
