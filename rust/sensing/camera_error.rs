//! The camera's systematic error, found from what the blade leaves (issue 45).
//!
//! A depth camera whose extrinsic calibration is off by a small turn sees every wall
//! through the same plane of error: a few millimetres across a map, shared by every
//! frame, so no difference of two maps and no pass of the trowel shows it. The blade is
//! the cell's most accurate straight edge: wherever a sweep scraped, it left the wall at
//! the blade's plane, give or take the finish. So after each sweep the cells the model
//! predicts the blade set (the sweep's footprint, eroded by [`ERODE_CELLS`], where the
//! model scraped the cell from at most [`EXCESS`] above the blade's plane onto a height
//! within [`BAND`] of it) say, measured minus predicted, what the camera adds there; and
//! bare wall that no sweep reached says it against the substrate's known height, 0.
//!
//! [`CameraError`] keeps those observations over the episode and fits them with
//! [`fit_plane`]: a plane over the map's frame, measured minus true, by iteratively
//! reweighted least squares with Huber's weights, then Tukey's biweight (burrs, failed fills and lift-off
//! ridges are outliers, not evidence), its covariance a sandwich clustered on
//! [`CLUSTER_SIZE`] blocks of the wall (neighbouring cells share burrs, plaster and the
//! camera's lateral shift, so cells are not independent). A prior (the cell's bare-wall
//! registration, or a resumed run's estimate) is combined with the data's fit by their
//! precisions. [`CameraPlane::correct`] takes the estimate out of a map: the plane, and
//! the sideways shift the same turn of the camera gives what it sees.

use crate::error::{Error, Result};
use crate::sim::{ElevationMap, Geometry, Simulator, SweepResult};
use nalgebra::{Matrix3, Vector3};

/// Cells a sweep's footprint is eroded by before its cells count as the blade's: the
/// camera's tilt shifts what it sees sideways (0.5° at 1 m: 9 mm), so a footprint's edge
/// cells may show the plaster beside it.
pub const ERODE_CELLS: usize = 3;
/// How far from the blade's plane the model may predict a cell it scraped, to be the
/// blade's (m): the completed area's tolerance (a model with residue leaves some).
pub const BAND: f64 = crate::COMPLETED_TOLERANCE;
/// How far above the blade's plane a cell may have been before the sweep, to be the
/// blade's (m): the blade rides up on thick plaster (residue), leaving a share of the
/// excess, so only cells near the plane already say where the plane is. Filled cells
/// are never the blade's: fills fail (more near the border), leaving cells low, which
/// biased the plane by -0.3 mm and its slope by 0.3-0.6 mm/m on an untilted camera
/// (paper walls 0-1, 10 actions; scraped cells within 1 mm: +0.1-0.3 mm, 0.1-0.4 mm/m).
pub const EXCESS: f64 = 0.001;
/// Side of the blocks of the wall whose cells the covariance treats as one cluster, m.
pub const CLUSTER_SIZE: f64 = 0.1;
/// Clusters needed for a fit: fewer cannot say how far the plane may be off.
pub const MIN_CLUSTERS: usize = 4;
/// Huber's threshold and Tukey's biweight's, in robust standard deviations (each 95 %
/// efficient on normal data).
pub const HUBER_K: f64 = 1.345;
pub const TUKEY_C: f64 = 4.685;
/// Smallest spread of the cells across the map, m: less is a line, with no slope across it.
pub const MIN_SPREAD: f64 = 0.001;
/// Most blade observations kept: beyond, every second one is dropped (deterministically),
/// so a run of thousands of sweeps stays within memory and a fit's time.
pub const MAX_OBSERVATIONS: usize = 2_000_000;

const MAX_ITERATIONS: usize = 50;
/// The robust scale's floor, m: exact data would otherwise divide by zero.
const MIN_SCALE: f64 = 1e-7;

/// A plane over the map's frame, measured minus true (m): `offset` at the frame's (0, 0)
/// (the point the map's `origin` is given from), `slope_x`, `slope_y` (m/m), and the
/// covariance of (offset, slope_x, slope_y) (zero for a known plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPlane {
    pub offset: f64,
    pub slope_x: f64,
    pub slope_y: f64,
    pub covariance: [[f64; 3]; 3],
}

impl Default for CameraPlane {
    fn default() -> Self {
        Self::ZERO
    }
}

impl CameraPlane {
    /// No error, known exactly.
    pub const ZERO: Self = Self {
        offset: 0.0,
        slope_x: 0.0,
        slope_y: 0.0,
        covariance: [[0.0; 3]; 3],
    };

    /// The plane, checked: finite values and a symmetric covariance with no negative
    /// variance.
    pub fn new(offset: f64, slope_x: f64, slope_y: f64, covariance: [[f64; 3]; 3]) -> Result<Self> {
        crate::error::finite("offset", offset)?;
        crate::error::finite("slope_x", slope_x)?;
        crate::error::finite("slope_y", slope_y)?;
        for (i, row) in covariance.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                crate::error::finite("covariance", v)?;
                if (v - covariance[j][i]).abs() > 1e-12 * (v.abs() + covariance[j][i].abs()) + 1e-300 {
                    return Err(Error::Sensing(format!(
                        "the camera plane's covariance must be symmetric, got {v:?} at ({i}, {j}) and {:?} at ({j}, {i})",
                        covariance[j][i]
                    )));
                }
            }
            if row[i] < 0.0 {
                return Err(Error::Sensing(format!(
                    "the camera plane's covariance must not hold a negative variance, got {:?} at ({i}, {i})",
                    row[i]
                )));
            }
        }
        Ok(Self {
            offset,
            slope_x,
            slope_y,
            covariance,
        })
    }

    /// The error at (x, y) of the map's frame, m.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        self.offset + self.slope_x * x + self.slope_y * y
    }

    /// Standard errors of (offset, slope_x, slope_y).
    pub fn std_errors(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.covariance[i][i].max(0.0).sqrt())
    }

    /// The slope's magnitude, m/m.
    pub fn slope(&self) -> f64 {
        self.slope_x.hypot(self.slope_y)
    }

    /// The direction the error rises fastest in, radians from the map's x (0 without slope).
    pub fn direction(&self) -> f64 {
        self.slope_y.atan2(self.slope_x)
    }

    /// `map` with this error taken out, as a camera turned about its centre
    /// `camera_height` m above the map's plane makes it: the turn that tilts what it sees
    /// by the plane's slope also moves it sideways by `camera_height` × (slope_x,
    /// slope_y) (a point P is seen at C + R (P − C): to first order in the turn ω its
    /// height gains ω × (P − C)'s z, the plane, and it moves by (−h ω_y, h ω_x), h times
    /// the slope), so each cell takes the map's value where the cell was seen (bilinear,
    /// held at the border) less the plane there. 0: the plane alone.
    pub fn correct(&self, map: &ElevationMap, camera_height: f64) -> Result<ElevationMap> {
        crate::error::finite("camera_height", camera_height)?;
        let g = *map.geometry();
        let (dx, dy) = (camera_height * self.slope_x, camera_height * self.slope_y);
        let data = map.data();
        let sample = |x: f64, y: f64| -> f64 {
            // fractional cell coordinates, held within the grid's centres
            let fc = ((x - g.origin[0]) / g.resolution - 0.5).clamp(0.0, (g.cols - 1) as f64);
            let fr = ((y - g.origin[1]) / g.resolution - 0.5).clamp(0.0, (g.rows - 1) as f64);
            let (c0, r0) = (fc.floor() as usize, fr.floor() as usize);
            let (c1, r1) = ((c0 + 1).min(g.cols - 1), (r0 + 1).min(g.rows - 1));
            let (tc, tr) = (fc - c0 as f64, fr - r0 as f64);
            let at = |r: usize, c: usize| data[g.index(r, c)];
            (at(r0, c0) * (1.0 - tc) + at(r0, c1) * tc) * (1.0 - tr) + (at(r1, c0) * (1.0 - tc) + at(r1, c1) * tc) * tr
        };
        let mut out = map.clone();
        for (i, v) in out.data_mut().iter_mut().enumerate() {
            let [x, y] = g.centre_of(i);
            let (sx, sy) = (x + dx, y + dy);
            *v = if dx == 0.0 && dy == 0.0 {
                data[i]
            } else {
                sample(sx, sy)
            } - self.at(sx, sy);
        }
        Ok(out)
    }

    /// The pose that undoes this error when a depth frame is ingested with it, for a
    /// camera whose nominal pose is `surface_from_camera` and whose error is a turn
    /// about its centre (and a shift along the wall's normal for what of the offset the
    /// turn does not explain): the turn is the one taking the wall's normal to the plane's
    /// (about an axis in the wall, as a tilt of the extrinsics is), undone. Re-ingesting
    /// the frames with it corrects each point where it was seen, not a binned map: the
    /// map [`Self::correct`] gives, resampled by a fraction of a cell, blurs the cells'
    /// finish into their neighbours.
    pub fn corrected_pose(&self, surface_from_camera: &nalgebra::Isometry3<f64>) -> nalgebra::Isometry3<f64> {
        let normal = Vector3::new(-self.slope_x, -self.slope_y, 1.0).normalize();
        let turn = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &normal)
            .unwrap_or_else(nalgebra::UnitQuaternion::identity);
        let c = surface_from_camera.translation.vector;
        let at = c - turn * c; // the bare wall's point under the frame's origin, seen turned
        let explained = at.z - self.slope_x * at.x - self.slope_y * at.y;
        let lift = self.offset - explained;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(c - lift * Vector3::z()),
            turn.inverse() * surface_from_camera.rotation,
        )
    }

    fn params(&self) -> Vector3<f64> {
        Vector3::new(self.offset, self.slope_x, self.slope_y)
    }

    fn cov(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.covariance[i][j])
    }

    fn of(p: &Vector3<f64>, cov: &Matrix3<f64>) -> Self {
        // symmetrised: the products that made it round each half differently
        Self {
            offset: p[0],
            slope_x: p[1],
            slope_y: p[2],
            covariance: std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (cov[(i, j)] + cov[(j, i)]))),
        }
    }

    /// This plane (a prior) and `data` (a fit) combined by their precisions; the prior's
    /// covariance must be positive definite (a prior known exactly is no estimate).
    fn combined(&self, data: &CameraPlane) -> Result<Self> {
        let not_definite = || Error::Sensing("a camera plane's prior needs a positive definite covariance".to_string());
        let p0 = self.cov().try_inverse().ok_or_else(not_definite)?;
        let p1 = data.cov().try_inverse().ok_or_else(not_definite)?;
        let cov = (p0 + p1).try_inverse().ok_or_else(not_definite)?;
        let mean = cov * (p0 * self.params() + p1 * data.params());
        Ok(Self::of(&mean, &cov))
    }
}

/// One cell's evidence: at (x, y) of the map's frame the camera read `residual` m more
/// than the reference (the blade's plane, or the bare wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub x: f64,
    pub y: f64,
    pub residual: f64,
}

fn median_of(values: &mut [f64]) -> f64 {
    crate::sensing::median(values)
}

/// The [`CLUSTER_SIZE`] block a cell lies in.
fn block(o: &Observation) -> (i64, i64) {
    ((o.x / CLUSTER_SIZE).floor() as i64, (o.y / CLUSTER_SIZE).floor() as i64)
}

/// The cells' centroid, and their spread across the thinnest way (m): the square root
/// of the smaller eigenvalue of their scatter. `obs` is not empty.
fn spread(obs: &[Observation]) -> ([f64; 2], f64) {
    let n = obs.len() as f64;
    let (cx, cy) = (
        obs.iter().map(|o| o.x).sum::<f64>() / n,
        obs.iter().map(|o| o.y).sum::<f64>() / n,
    );
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for o in obs {
        let (dx, dy) = (o.x - cx, o.y - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let (sxx, sxy, syy) = (sxx / n, sxy / n, syy / n);
    let least = 0.5 * (sxx + syy) - (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    ([cx, cy], least.max(0.0).sqrt())
}

/// The robust plane through `obs` (see the module): Huber IRLS from the median, the
/// scale the residuals' median absolute deviation, the covariance clustered on
/// [`CLUSTER_SIZE`] blocks. Errors on degenerate input: fewer than 3 cells, a
/// non-finite value, cells on a line (spread below [`MIN_SPREAD`] across), or fewer
/// than [`MIN_CLUSTERS`] blocks.
pub fn fit_plane(obs: &[Observation]) -> Result<CameraPlane> {
    if obs.len() < 3 {
        return Err(Error::Sensing(format!(
            "a camera plane needs at least 3 cells, got {}",
            obs.len()
        )));
    }
    if let Some(o) = obs
        .iter()
        .find(|o| !(o.x.is_finite() && o.y.is_finite() && o.residual.is_finite()))
    {
        return Err(Error::Sensing(format!(
            "a camera plane's cells must be finite, got x {:?}, y {:?}, residual {:?}",
            o.x, o.y, o.residual
        )));
    }
    // centred coordinates keep the normal equations well conditioned far from the origin
    let ([cx, cy], across) = spread(obs);
    if across < MIN_SPREAD {
        return Err(Error::Sensing(format!(
            "a camera plane's {} cells lie on a line (they spread {across:.2e} m across it, at least {MIN_SPREAD:?} is needed)",
            obs.len(),
        )));
    }
    let row = |o: &Observation| Vector3::new(1.0, o.x - cx, o.y - cy);
    let mut clusters: Vec<(i64, i64, usize)> = obs
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let (bx, by) = block(o);
            (bx, by, i)
        })
        .collect();
    clusters.sort_unstable();
    let groups: Vec<&[(i64, i64, usize)]> = clusters.chunk_by(|a, b| (a.0, a.1) == (b.0, b.1)).collect();
    if groups.len() < MIN_CLUSTERS {
        return Err(Error::Sensing(format!(
            "a camera plane's cells fall in {} blocks of {CLUSTER_SIZE} m, at least {MIN_CLUSTERS} are needed",
            groups.len()
        )));
    }
    // start at the median level, flat: an L1-like start the outliers cannot pull
    let mut scratch: Vec<f64> = obs.iter().map(|o| o.residual).collect();
    let mut theta = Vector3::new(median_of(&mut scratch), 0.0, 0.0);
    let mut weights = vec![1.0; obs.len()];
    let mut bread = Matrix3::zeros();
    // Huber's weights first (convex: found from any start), then Tukey's biweight from
    // there at Huber's last scale: it gives gross outliers no pull at all, where Huber's
    // still lets a fifth of them one side move the plane by a third of the noise
    let mut scale = MIN_SCALE;
    for tukey in [false, true] {
        for _ in 0..MAX_ITERATIONS {
            if !tukey {
                for (s, o) in scratch.iter_mut().zip(obs) {
                    *s = (o.residual - row(o).dot(&theta)).abs();
                }
                scale = (1.4826 * median_of(&mut scratch)).max(MIN_SCALE);
            }
            let (mut a, mut b) = (Matrix3::zeros(), Vector3::zeros());
            for (w, o) in weights.iter_mut().zip(obs) {
                let r = row(o);
                let e = (o.residual - r.dot(&theta)).abs();
                *w = if tukey {
                    (1.0 - (e / (TUKEY_C * scale)).powi(2)).max(0.0).powi(2)
                } else if e <= HUBER_K * scale {
                    1.0
                } else {
                    HUBER_K * scale / e
                };
                a += *w * r * r.transpose();
                b += *w * o.residual * r;
            }
            let next = a
                .try_inverse()
                .ok_or_else(|| Error::Sensing("a camera plane's weighted cells lie on a line".to_string()))?
                * b;
            let step = (next - theta).abs();
            theta = next;
            bread = a;
            if step[0] < 1e-10 && step[1] < 1e-10 && step[2] < 1e-10 {
                break;
            }
        }
    }
    // the sandwich: each block's score as one independent draw
    let mut meat = Matrix3::zeros();
    for g in &groups {
        let mut score = Vector3::zeros();
        for &(_, _, i) in g.iter() {
            let o = &obs[i];
            let r = row(o);
            score += weights[i] * (o.residual - r.dot(&theta)) * r;
        }
        meat += score * score.transpose();
    }
    let k = groups.len() as f64;
    let inv = bread
        .try_inverse()
        .ok_or_else(|| Error::Sensing("a camera plane's weighted cells lie on a line".to_string()))?;
    let centred = inv * meat * inv * (k / (k - 1.0));
    // back to the frame's origin: offset = θ0 − slope·centre
    let t = Matrix3::new(1.0, -cx, -cy, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let p = t * theta;
    Ok(CameraPlane::of(&p, &(t * centred * t.transpose())))
}

/// The camera's error as the closed loop learns it (see the module): the observations of
/// every sweep and of the bare wall, a prior, and the plane they fit.
#[derive(Debug, Clone)]
pub struct CameraError {
    geometry: Geometry,
    prior: Option<CameraPlane>,
    blade: Vec<Observation>,
    /// Cells known bare (no plaster: the substrate at 0), less those a sweep reached.
    bare: Vec<bool>,
    /// Per bare cell: the sum of its measurements and their count.
    bare_sum: Vec<f64>,
    bare_count: Vec<u32>,
    estimate: Option<CameraPlane>,
    dirty: bool,
}

impl CameraError {
    /// An estimator for maps on `geometry`; `bare`: the cells known bare (row-major,
    /// none if empty), `prior`: what is known before any map (None: nothing).
    pub fn new(geometry: Geometry, bare: Option<Vec<bool>>, prior: Option<CameraPlane>) -> Result<Self> {
        let cells = geometry.cell_count();
        let bare = bare.unwrap_or_else(|| vec![false; cells]);
        if bare.len() != cells {
            return Err(Error::Sensing(format!(
                "a bare mask of {} cells does not fit the map's {} x {}",
                bare.len(),
                geometry.rows,
                geometry.cols
            )));
        }
        if let Some(p) = &prior {
            // checked as a prior now, not at the first fit
            CameraPlane::new(p.offset, p.slope_x, p.slope_y, p.covariance)?;
            p.cov()
                .cholesky()
                .ok_or_else(|| Error::Sensing("a camera plane's prior needs a positive definite covariance".into()))?;
        }
        Ok(Self {
            geometry,
            prior,
            blade: Vec::new(),
            bare,
            bare_sum: vec![0.0; cells],
            bare_count: vec![0; cells],
            estimate: prior,
            dirty: false,
        })
    }

    fn check(&self, map: &ElevationMap, what: &str) -> Result<()> {
        let g = map.geometry();
        if *g != self.geometry {
            return Err(Error::Sensing(format!(
                "the {what} map ({} x {} at {} m) is not on the camera error's grid ({} x {} at {} m)",
                g.rows, g.cols, g.resolution, self.geometry.rows, self.geometry.cols, self.geometry.resolution
            )));
        }
        Ok(())
    }

    /// A raw measurement: its bare cells (those no sweep reached) are evidence.
    pub fn observe(&mut self, measured: &ElevationMap) -> Result<()> {
        self.check(measured, "measured")?;
        for (i, &z) in measured.data().iter().enumerate() {
            if self.bare[i] {
                self.bare_sum[i] += z;
                self.bare_count[i] += 1;
                self.dirty = true;
            }
        }
        Ok(())
    }

    /// After `sim` predicted `result` from the map `before` (the belief planned on), with
    /// the wall then measured raw as `measured`: the cells the model says the blade set
    /// are evidence (see the module), and the bare cells the sweep may have reached (a
    /// blade's length around its footprint, as lift-off and spill do) are no longer bare.
    /// Returns how many cells were the blade's.
    pub fn sweep(
        &mut self,
        sim: &Simulator,
        result: &SweepResult,
        before: &ElevationMap,
        measured: &ElevationMap,
    ) -> Result<usize> {
        let predicted = sim.map();
        for (m, what) in [(predicted, "predicted"), (before, "before"), (measured, "measured")] {
            self.check(m, what)?;
        }
        let g = self.geometry;
        let footprint = sim.footprint(result.start, result.goal)?;
        let reach = (sim.trowel().length / g.resolution).ceil() as usize + 1;
        let reached = crate::real::closed_loop::dilate(&footprint, g.rows, g.cols, reach);
        for (b, r) in self.bare.iter_mut().zip(&reached) {
            *b &= !r;
        }
        // eroded: the complement, dilated, complemented
        let outside: Vec<bool> = footprint.iter().map(|f| !f).collect();
        let inner = crate::real::closed_loop::dilate(&outside, g.rows, g.cols, ERODE_CELLS);
        let plane = sim.target_height();
        let mut added = 0;
        for i in 0..footprint.len() {
            let (p, q, z) = (predicted.data()[i], before.data()[i], measured.data()[i]);
            // scraped (the model lowered it) from at most EXCESS above the plane, onto it
            if footprint[i] && !inner[i] && p < q && q - plane <= EXCESS && (p - plane).abs() <= BAND {
                let [x, y] = g.centre_of(i);
                self.blade.push(Observation { x, y, residual: z - p });
                added += 1;
            }
        }
        if self.blade.len() > MAX_OBSERVATIONS {
            let kept: Vec<Observation> = self.blade.iter().step_by(2).copied().collect();
            self.blade = kept;
        }
        self.dirty |= added > 0;
        Ok(added)
    }

    /// Cells of evidence so far: the blade's and the bare ones (each bare cell once).
    pub fn cells(&self) -> (usize, usize) {
        let bare = self
            .bare
            .iter()
            .zip(&self.bare_count)
            .filter(|(b, &c)| **b && c > 0)
            .count();
        (self.blade.len(), bare)
    }

    fn observations(&self) -> Vec<Observation> {
        let g = self.geometry;
        let bare = (0..self.bare.len())
            .filter(|&i| self.bare[i] && self.bare_count[i] > 0)
            .map(|i| {
                let [x, y] = g.centre_of(i);
                Observation {
                    x,
                    y,
                    residual: self.bare_sum[i] / f64::from(self.bare_count[i]),
                }
            });
        self.blade.iter().copied().chain(bare).collect()
    }

    /// The plane the evidence and the prior fit; None while there is no prior and too
    /// little evidence for a fit ([`fit_plane`]'s conditions), the prior alone while
    /// the evidence is too little with one.
    pub fn estimate(&mut self) -> Result<Option<CameraPlane>> {
        if self.dirty {
            let obs = self.observations();
            let data = match fit_plane(&obs) {
                Ok(p) => Some(p),
                Err(_) if obs.len() < 3 || !self.enough(&obs) => None,
                Err(e) => return Err(e),
            };
            self.estimate = match (self.prior, data) {
                (Some(prior), Some(d)) => match d.cov().try_inverse() {
                    Some(_) => Some(prior.combined(&d)?),
                    None => Some(prior), // data that say nothing of a direction: the prior's
                },
                (prior, None) => prior,
                (None, d) => d,
            };
            self.dirty = false;
        }
        Ok(self.estimate)
    }

    /// Whether `obs` is enough for a fit: spread across and over enough blocks (the
    /// other failures of [`fit_plane`] are errors, not too little evidence).
    fn enough(&self, obs: &[Observation]) -> bool {
        let mut blocks: Vec<(i64, i64)> = obs.iter().map(block).collect();
        blocks.sort_unstable();
        blocks.dedup();
        blocks.len() >= MIN_CLUSTERS && spread(obs).1 >= MIN_SPREAD
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn grid_obs(truth: &CameraPlane, rng: &mut Rng, sigma: f64) -> Vec<Observation> {
        let mut out = Vec::new();
        for r in 0..100 {
            for c in 0..150 {
                let (x, y) = (0.2 + c as f64 * 0.006, 0.1 + r as f64 * 0.006);
                out.push(Observation {
                    x,
                    y,
                    residual: truth.at(x, y) + sigma * rng.normal(),
                });
            }
        }
        out
    }

    fn plane(offset: f64, sx: f64, sy: f64) -> CameraPlane {
        CameraPlane {
            offset,
            slope_x: sx,
            slope_y: sy,
            ..CameraPlane::ZERO
        }
    }

    #[test]
    fn the_robust_fit_recovers_a_plane_under_outliers() {
        let truth = plane(-0.002, 0.004, -0.0025);
        let mut rng = Rng::new(11);
        let mut obs = grid_obs(&truth, &mut rng, 0.0008);
        // a fifth of the cells are burrs and failed fills: one-sided, large
        for (k, o) in obs.iter_mut().enumerate() {
            if k % 5 == 0 {
                o.residual -= 0.004 + 0.003 * rng.uniform();
            }
        }
        let got = fit_plane(&obs).unwrap();
        assert!((got.slope_x - truth.slope_x).abs() < 1.5e-4, "{got:?}");
        assert!((got.slope_y - truth.slope_y).abs() < 1.5e-4, "{got:?}");
        let centre = |p: &CameraPlane| p.at(0.65, 0.4);
        assert!((centre(&got) - centre(&truth)).abs() < 3e-4, "{got:?}");
        // least squares would have been pulled a millimetre down
        let mean: f64 = obs.iter().map(|o| o.residual - truth.at(o.x, o.y)).sum::<f64>() / obs.len() as f64;
        assert!(mean < -0.0009);
        // the standard errors are positive and say the fit is within a few of them
        let se = got.std_errors();
        assert!(se.iter().all(|&s| s > 0.0));
        assert!((got.slope_x - truth.slope_x).abs() < 6.0 * se[1] + 1e-5);
    }

    #[test]
    fn noiseless_cells_give_the_plane_exactly_and_correct_removes_it() {
        let truth = plane(0.001, -0.003, 0.002);
        let obs = grid_obs(&truth, &mut Rng::new(1), 0.0);
        let got = fit_plane(&obs).unwrap();
        assert!((got.offset - truth.offset).abs() < 1e-12 && (got.slope_x - truth.slope_x).abs() < 1e-12);
        let map = ElevationMap::new(4, 5, vec![0.005; 20], 0.01, [0.3, 0.2]).unwrap();
        let fixed = truth.correct(&map, 0.0).unwrap();
        let g = *map.geometry();
        for (i, v) in fixed.data().iter().enumerate() {
            let [x, y] = g.centre_of(i);
            assert!((v - (0.005 - truth.at(x, y))).abs() < 1e-15);
        }
        // seen from 0.5 m: a ramp along x moves back by 0.5 × slope_x (1.5 mm, half a cell)
        let ramp = ElevationMap::new(
            4,
            5,
            (0..20).map(|i| 0.001 * (i % 5) as f64).collect(),
            0.003,
            [0.0, 0.0],
        )
        .unwrap();
        let flat = CameraPlane {
            offset: 0.0,
            slope_x: 0.003,
            slope_y: 0.0,
            ..CameraPlane::ZERO
        };
        let moved = flat.correct(&ramp, 0.5).unwrap();
        let at = |m: &ElevationMap, r: usize, c: usize| m.data()[r * 5 + c];
        let (x, y) = (0.0045 + 0.0015, 0.0015);
        assert!(
            (at(&moved, 0, 1) - (0.0015 - flat.at(x, y))).abs() < 1e-15,
            "{}",
            at(&moved, 0, 1)
        );
        assert!(
            (at(&moved, 0, 4) - (0.004 - flat.at(0.0135 + 0.0015, y))).abs() < 1e-15,
            "held at the border"
        );
        assert!(flat.correct(&ramp, f64::NAN).is_err());
        assert!((truth.slope() - 0.003f64.hypot(0.002)).abs() < 1e-15);
        assert!((truth.direction() - 0.002f64.atan2(-0.003)).abs() < 1e-15);
    }

    #[test]
    fn degenerate_input_is_refused_with_a_reason() {
        let line: Vec<Observation> = (0..500)
            .map(|k| Observation {
                x: k as f64 * 0.003,
                y: 0.4,
                residual: 0.0,
            })
            .collect();
        assert!(fit_plane(&line).unwrap_err().to_string().contains("line"));
        assert!(fit_plane(&line[..2]).unwrap_err().to_string().contains("at least 3"));
        let mut nan = grid_obs(&CameraPlane::ZERO, &mut Rng::new(2), 0.0);
        nan[7].residual = f64::NAN;
        assert!(fit_plane(&nan).unwrap_err().to_string().contains("finite"));
        let small: Vec<Observation> = (0..100)
            .map(|k| Observation {
                x: 0.01 + (k % 10) as f64 * 0.005,
                y: 0.01 + (k / 10) as f64 * 0.005,
                residual: 0.0,
            })
            .collect();
        assert!(fit_plane(&small).unwrap_err().to_string().contains("blocks"));
        assert!(CameraPlane::new(f64::NAN, 0.0, 0.0, [[0.0; 3]; 3])
            .unwrap_err()
            .to_string()
            .contains("offset"));
        let mut asym = [[1e-6, 0.0, 0.0], [0.0, 1e-6, 0.0], [0.0, 0.0, 1e-6]];
        asym[0][1] = 1e-7;
        assert!(CameraPlane::new(0.0, 0.0, 0.0, asym)
            .unwrap_err()
            .to_string()
            .contains("symmetric"));
        let g = Geometry::new(10, 10, 0.01, [0.0, 0.0]).unwrap();
        assert!(CameraError::new(g, None, Some(CameraPlane::ZERO))
            .unwrap_err()
            .to_string()
            .contains("definite"));
        assert!(CameraError::new(g, Some(vec![true; 3]), None)
            .unwrap_err()
            .to_string()
            .contains("bare mask"));
    }

    #[test]
    fn a_prior_is_combined_by_precision() {
        let truth = plane(0.0, 0.004, 0.0);
        let obs = grid_obs(&truth, &mut Rng::new(4), 0.001);
        let data = fit_plane(&obs).unwrap();
        let tight = CameraPlane {
            covariance: [[1e-12, 0.0, 0.0], [0.0, 1e-14, 0.0], [0.0, 0.0, 1e-14]],
            ..CameraPlane::ZERO
        };
        let loose = CameraPlane {
            covariance: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            ..CameraPlane::ZERO
        };
        assert!(tight.combined(&data).unwrap().slope() < 1e-4);
        let l = loose.combined(&data).unwrap();
        assert!((l.slope_x - data.slope_x).abs() < 1e-9);
        assert!(l.std_errors()[1] <= data.std_errors()[1]);
    }

    #[test]
    fn bare_cells_give_the_plane_until_a_sweep_reaches_them() {
        use crate::sim::{Scene, Trowel};
        let truth = plane(0.0015, -0.002, 0.003);
        let (rows, cols) = (120, 200);
        // plaster in the middle, a bare margin around
        let mut data = vec![0.0; rows * cols];
        for r in 30..90 {
            for c in 40..160 {
                data[r * cols + c] = 0.006;
            }
        }
        let map = ElevationMap::new(rows, cols, data, 0.005, [0.0, 0.0]).unwrap();
        let g = *map.geometry();
        let bare: Vec<bool> = (0..rows * cols).map(|i| map.data()[i] == 0.0).collect();
        let mut e = CameraError::new(g, Some(bare), None).unwrap();
        assert_eq!(e.estimate().unwrap(), None);
        let mut rng = Rng::new(8);
        let raw = ElevationMap::new(
            rows,
            cols,
            (0..rows * cols)
                .map(|i| {
                    let [x, y] = g.centre_of(i);
                    map.data()[i] + truth.at(x, y) + 0.0005 * rng.normal()
                })
                .collect(),
            0.005,
            [0.0, 0.0],
        )
        .unwrap();
        e.observe(&raw).unwrap();
        let got = e.estimate().unwrap().unwrap();
        assert!(
            (got.slope_x - truth.slope_x).abs() < 1e-4 && (got.slope_y - truth.slope_y).abs() < 1e-4,
            "{got:?}"
        );
        assert!((got.offset - truth.offset).abs() < 2e-4, "{got:?}");
        // a sweep over the whole map: nothing is bare any more
        let scene = Scene::new(map.clone(), None, Trowel::default(), 0.0).unwrap();
        let mut sim = Simulator::new(&scene);
        let before = sim.map().clone();
        let r = sim.sweep([0.5, 0.0], [0.5, 0.6]).unwrap();
        e.sweep(&sim, &r, &before, &raw).unwrap();
        let (_, bare_left) = e.cells();
        assert!(bare_left < rows * cols / 2);
    }

    #[test]
    fn the_worlds_own_plane_is_what_its_tilted_camera_makes_of_a_flat_wall() {
        use crate::real::world::{CameraErrors, World, WorldParams};
        use crate::sensing::{self, CameraModel, DepthNoise};
        use crate::sim::{Scene, Trowel};
        use nalgebra::{Isometry3, Translation3, UnitQuaternion};
        let (rows, cols) = (150, 220);
        let map = ElevationMap::new(rows, cols, vec![0.006; rows * cols], 0.004, [0.0, 0.0]).unwrap();
        let scene = Scene::new(map, None, Trowel::default(), 0.0).unwrap();
        let g0 = *scene.map.geometry();
        let camera = CameraModel::new(320.0, 320.0, 160.0, 120.0, 320, 240, &[0.05, -0.02, 0.0, 0.0, 0.001]).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(0.44, 0.3, 0.9),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        for seed in [1, 2, 3] {
            let params = WorldParams {
                camera: CameraErrors { camera_tilt: 0.01 },
                seed,
                ..WorldParams::default()
            };
            let mut world = World::new(&scene, params).unwrap();
            let want = world.camera_error(&pose).unwrap();
            let depth = world.render_depth(&camera, &pose, DepthNoise::NONE).unwrap();
            let points = sensing::depth_to_points(&depth, &camera, &pose).unwrap();
            let (seen, measured) = sensing::points_to_elevation(&points, None, scene.map.geometry()).unwrap();
            // the frame ingested with the corrected pose: flat, where it was
            let fixed = sensing::depth_to_points(&depth, &camera, &want.corrected_pose(&pose)).unwrap();
            let (flat, _) = sensing::points_to_elevation(&fixed, None, scene.map.geometry()).unwrap();
            let off = (0..flat.data().len())
                .filter(|&i| measured[i])
                .map(|i| (flat.data()[i] - 0.006).abs())
                .fold(0.0, f64::max);
            assert!(off < 1e-6, "{off}");
            // a flat wall seen tilted and put back: flat again
            let back = want.correct(&seen, 0.9).unwrap();
            let inner = |i: usize| {
                let (r, c) = g0.cell_of(i);
                measured[i] && (10..rows - 10).contains(&r) && (10..cols - 10).contains(&c)
            };
            let worst = (0..back.data().len())
                .filter(|&i| inner(i))
                .map(|i| (back.data()[i] - 0.006).abs())
                .fold(0.0, f64::max);
            assert!(worst < 3e-5, "{worst}"); // the bins' medians of a plane tilted across each cell
            let g = *seen.geometry();
            let obs: Vec<Observation> = (0..seen.data().len())
                .filter(|&i| measured[i])
                .map(|i| {
                    let [x, y] = g.centre_of(i);
                    Observation {
                        x,
                        y,
                        residual: seen.data()[i] - 0.006,
                    }
                })
                .collect();
            let got = fit_plane(&obs).unwrap();
            assert!(want.slope() > 0.009 && want.slope() < 0.011, "{want:?}");
            for (a, b) in [(got.slope_x, want.slope_x), (got.slope_y, want.slope_y)] {
                assert!((a - b).abs() < 2e-5, "{got:?} against {want:?}");
            }
            assert!(
                (got.at(0.44, 0.3) - want.at(0.44, 0.3)).abs() < 2e-5,
                "{got:?} against {want:?}"
            );
        }
        let level = World::new(&scene, WorldParams::default()).unwrap();
        assert_eq!(level.camera_error(&pose).unwrap(), CameraPlane::ZERO);
    }
}
