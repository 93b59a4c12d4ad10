//! Measurement fusion for the closed loop: the planner's map as a per-cell estimate with
//! a variance, a scalar Kalman filter per cell. After an executed sweep the model's
//! prediction replaces the estimate where the sweep may have changed the wall (its
//! footprint and a margin for what spills beyond it), with the model's one-step
//! variance; elsewhere the estimate stands. Each new measurement is then fused by the
//! two variances: a swept cell trusts the new measurement, an untouched one averages
//! its noise down.

use crate::error::{positive, Error, Result};
use crate::sim::ElevationMap;

/// Cells beyond a sweep's footprint that count as touched: edge spill lands one cell
/// beyond the blade, and the executed sweep may sit a cell off the planned one.
pub const MARGIN_CELLS: usize = 2;

#[derive(Debug, Clone)]
pub struct Estimate {
    map: ElevationMap,
    variance: Vec<f64>,
    camera_var: f64,
    model_var: f64,
    /// Variance an untouched cell gains per sweep: the wall is not quite static.
    drift_var: f64,
}

impl Estimate {
    /// The estimate after the first measurement: the measurement itself, with the
    /// camera's per-cell standard deviation `camera_sigma`; `model_sigma` is the model's
    /// one-step error on a swept cell (Table I's swept RMSE), `drift_sigma` what an
    /// untouched cell may change per sweep (metres).
    pub fn new(first: &ElevationMap, camera_sigma: f64, model_sigma: f64, drift_sigma: f64) -> Result<Self> {
        positive("camera_sigma", camera_sigma)?;
        positive("model_sigma", model_sigma)?;
        if !(drift_sigma.is_finite() && drift_sigma >= 0.0) {
            return Err(Error::OutOfRange {
                name: "drift_sigma",
                value: drift_sigma,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        let camera_var = camera_sigma * camera_sigma;
        Ok(Self {
            map: first.clone(),
            variance: vec![camera_var; first.data().len()],
            camera_var,
            model_var: model_sigma * model_sigma,
            drift_var: drift_sigma * drift_sigma,
        })
    }

    pub fn map(&self) -> &ElevationMap {
        &self.map
    }

    /// Per-cell variance, m², row-major.
    pub fn variance(&self) -> &[f64] {
        &self.variance
    }

    fn check(&self, other: &ElevationMap, what: &str) -> Result<()> {
        if other.geometry() != self.map.geometry() {
            return Err(Error::Sensing(format!(
                "the {what} map does not fit the estimate's grid"
            )));
        }
        Ok(())
    }

    /// The model's prediction after an executed sweep whose cells are `footprint`
    /// (row-major, as `Simulator::footprint`): it replaces the estimate on the footprint
    /// grown by [`MARGIN_CELLS`], with the model's variance.
    pub fn predict(&mut self, predicted: &ElevationMap, footprint: &[bool]) -> Result<()> {
        self.check(predicted, "predicted")?;
        let (rows, cols) = (self.map.rows(), self.map.cols());
        if footprint.len() != rows * cols {
            return Err(Error::Sensing(format!(
                "a footprint of {} cells does not fit the estimate's {rows} x {cols}",
                footprint.len()
            )));
        }
        // grow the footprint by the margin, rows then columns (a square neighbourhood)
        let m = MARGIN_CELLS;
        let mut wide = vec![false; footprint.len()];
        for r in 0..rows {
            for c in 0..cols {
                if footprint[r * cols + c] {
                    for w in &mut wide[r * cols + c.saturating_sub(m)..=r * cols + (c + m).min(cols - 1)] {
                        *w = true;
                    }
                }
            }
        }
        let mut touched = vec![false; footprint.len()];
        for r in 0..rows {
            for c in 0..cols {
                if wide[r * cols + c] {
                    for rr in r.saturating_sub(m)..=(r + m).min(rows - 1) {
                        touched[rr * cols + c] = true;
                    }
                }
            }
        }
        let data = self.map.data_mut();
        for (i, &t) in touched.iter().enumerate() {
            if t {
                data[i] = predicted.data()[i];
                self.variance[i] = self.model_var;
            } else {
                self.variance[i] += self.drift_var;
            }
        }
        Ok(())
    }

    /// The estimate seen through a camera whose error estimate grew by `by` (a plane,
    /// measured minus true, of a camera `camera_height` m above the map:
    /// `CameraPlane::correct`), the variances as they were. The loop corrects each map by
    /// its latest estimate, so what it fused before is moved to the same frame before
    /// the next map is fused.
    pub fn shift(&mut self, by: &crate::sensing::camera_error::CameraPlane, camera_height: f64) -> Result<()> {
        self.map = by.correct(&self.map, camera_height)?;
        Ok(())
    }

    /// Fuses a measurement (NaN: an unmeasured cell, skipped) by the variances.
    pub fn correct(&mut self, measured: &ElevationMap) -> Result<()> {
        self.check(measured, "measured")?;
        let r = self.camera_var;
        let data = self.map.data_mut();
        for ((x, p), &z) in data.iter_mut().zip(self.variance.iter_mut()).zip(measured.data()) {
            if z.is_finite() {
                let k = *p / (*p + r);
                *x += k * (z - *x);
                *p *= 1.0 - k;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn map(values: Vec<f64>) -> ElevationMap {
        ElevationMap::new(10, 10, values, 0.01, [0.0, 0.0]).unwrap()
    }

    #[test]
    fn untouched_cells_average_noise_down_and_swept_ones_trust_the_camera() {
        let mut rng = Rng::new(3);
        let sigma = 0.001;
        let truth = vec![0.005; 100];
        let noisy = |rng: &mut Rng, t: &[f64]| map(t.iter().map(|v| v + sigma * rng.normal()).collect());
        let mut e = Estimate::new(&noisy(&mut rng, &truth), sigma, 0.002, 0.0).unwrap();
        let mut footprint = vec![false; 100];
        footprint[0] = true; // one swept cell in the corner: rows/cols 0..=2 touched
        let swept_truth: Vec<f64> = (0..100)
            .map(|i| if i % 10 < 3 && i / 10 < 3 { 0.002 } else { 0.005 })
            .collect();
        for _ in 0..50 {
            // the model predicts 3 mm where the wall went to 2 mm
            let predicted = map((0..100)
                .map(|i| {
                    if swept_truth[i] < 0.004 {
                        0.003
                    } else {
                        e.map().data()[i]
                    }
                })
                .collect());
            e.predict(&predicted, &footprint).unwrap();
            e.correct(&noisy(&mut rng, &swept_truth)).unwrap();
        }
        let err = |i: usize| (e.map().data()[i] - swept_truth[i]).abs();
        // untouched: 51 measurements averaged, σ/√51 ≈ 0.14 mm
        let untouched: f64 = (0..100)
            .filter(|&i| swept_truth[i] > 0.004)
            .map(err)
            .fold(0.0, f64::max);
        assert!(untouched < 0.0006, "{untouched}");
        assert!(e.variance()[99] < sigma * sigma / 40.0);
        // swept: the last measurement nearly alone (model 2 mm vs camera 1 mm)
        assert!((e.variance()[0] - 1.0 / (1.0 / 4e-6 + 1.0 / 1e-6)).abs() < 1e-12);
        assert!(err(0) < 0.003);
        // misfits are errors
        let small = ElevationMap::new(2, 2, vec![0.0; 4], 0.01, [0.0, 0.0]).unwrap();
        assert!(e.correct(&small).is_err() && e.predict(&small, &footprint).is_err());
        assert!(e.predict(&map(vec![0.0; 100]), &[true; 3]).is_err());
        assert!(Estimate::new(&small, 0.0, 0.002, 0.0).is_err());
    }
}
