//! Trowel geometry (paper section II): pitch choice, thresholds τ_acc (eq. 1) and
//! τ_dep (eq. 2), and the accumulation bins across the trailing edge.

use crate::error::{at_least, count_within, positive, within, Error, Result};

/// A plastering trowel. Lengths in metres, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trowel {
    /// Trailing-edge width w.
    pub width: f64,
    /// Blade length l, from the trailing edge to the blade top.
    pub length: f64,
    /// Number of accumulation bins across the edge.
    pub bins: usize,
    /// Design distance b of eq. 2: how far from the edge the buffer must be filled
    /// before the trowel deposits.
    pub b: f64,
    /// Pitch clamp [pitch_min, pitch_max].
    pub pitch_min: f64,
    pub pitch_max: f64,
    /// Extra height the blade top keeps above the highest plaster it sweeps over.
    pub clearance: f64,
}

impl Default for Trowel {
    /// The defaults of DESIGN.md: 0.28 m × 0.12 m blade, 16 bins of 1.75 cm as in the
    /// paper, b = 2 cm, pitch in [2°, 45°], 1 mm clearance.
    fn default() -> Self {
        Self {
            width: 0.28,
            length: 0.12,
            bins: 16,
            b: 0.02,
            pitch_min: 2f64.to_radians(),
            pitch_max: 45f64.to_radians(),
            clearance: 0.001,
        }
    }
}

/// Most accumulation bins accepted.
pub const MAX_BINS: usize = 4096;

/// Largest trowel dimension accepted, metres.
pub const MAX_SIZE: f64 = 100.0;

impl Trowel {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        positive("trowel width", self.width)?;
        positive("trowel length", self.length)?;
        positive("trowel b", self.b)?;
        // a trowel is centimetres to a metre; beyond 100 m it is a unit mistake
        for (name, v) in [
            ("trowel width", self.width),
            ("trowel length", self.length),
            ("trowel b", self.b),
        ] {
            within(name, v, 0.0, MAX_SIZE)?;
        }
        at_least("trowel bins", self.bins, 1)?;
        count_within("trowel bins", self.bins, 1, MAX_BINS)?;
        let right = std::f64::consts::FRAC_PI_2;
        positive("trowel pitch_min", self.pitch_min)?;
        positive("trowel pitch_max", self.pitch_max)?;
        if self.pitch_max >= right {
            return Err(Error::OutOfRange {
                name: "trowel pitch_max",
                value: self.pitch_max,
                min: 0.0,
                max: right,
            });
        }
        if self.pitch_min > self.pitch_max {
            return Err(Error::OutOfRange {
                name: "trowel pitch_min",
                value: self.pitch_min,
                min: 0.0,
                max: self.pitch_max,
            });
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(Error::OutOfRange {
                name: "trowel clearance",
                value: self.clearance,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        Ok(())
    }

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
