//! Sensing: a pinhole camera with OpenCV's distortion model (and the Azure Kinect SDK's
//! two lens models), depth images turned into elevation maps (and back: a depth camera
//! rendered over an elevation map).
//!
//! Conventions (OpenCV's): pixel (u, v) has its centre at column u, row v; normalised
//! coordinates x = (u − cx)/fx, y = (v − cy)/fy; depth is the point's z in the camera
//! frame (as a Kinect reports it), not the range. Distortion coefficients in OpenCV's
//! order k1, k2, p1, p2, k3, k4, k5, k6: radial (1 + k1r² + k2r⁴ + k3r⁶)/(1 + k4r² +
//! k5r⁴ + k6r⁶) plus tangential p1, p2 (plumb-bob with 5, rational with 8), taken about
//! the centre of distortion (codx, cody; zero in OpenCV) as the Azure Kinect SDK's
//! `transformation_project_internal` does.
//! `surface_from_camera` poses put camera points in the surface (map) frame, where z
//! is the height above the surface. The scans of several stations merged into one map
//! are [`merge`] (Python's `plastr.sensing` mirrors the two).

use std::sync::{Arc, Mutex};

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::error::{finite, within};
use crate::error::{Error, Result};
use crate::recent::Recent;
use crate::rng::Rng;
use crate::sim::grid::{ElevationMap, Geometry};

pub mod camera_error;
pub mod merge;

fn sensing_error(msg: impl Into<String>) -> Error {
    Error::Sensing(msg.into())
}

/// The lens models the Azure Kinect SDK projects with. They differ only in the
/// tangential cross term: Brown–Conrady (OpenCV's model) has 2·p1·x·y, Rational 6KT
/// (early devices) p1·x·y.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lens {
    BrownConrady,
    Rational6KT,
}

impl Lens {
    pub const NAMES: [&'static str; 2] = ["brown_conrady", "rational_6kt"];

    pub fn name(self) -> &'static str {
        match self {
            Lens::BrownConrady => Self::NAMES[0],
            Lens::Rational6KT => Self::NAMES[1],
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "brown_conrady" => Ok(Lens::BrownConrady),
            "rational_6kt" => Ok(Lens::Rational6KT),
            _ => Err(sensing_error(format!(
                "unknown lens model {name:?}; known: {}",
                Self::NAMES.join(", ")
            ))),
        }
    }

    /// The factor of the tangential cross terms p1·x·y and p2·x·y.
    fn cross(self) -> f64 {
        match self {
            Lens::BrownConrady => 2.0,
            Lens::Rational6KT => 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
    /// k1, k2, p1, p2, k3, k4, k5, k6 (missing ones are zero).
    pub distortion: [f64; 8],
    pub lens: Lens,
    /// The centre of distortion (codx, cody), normalised coordinates.
    pub centre: [f64; 2],
    /// Points farther than this from the centre of distortion (normalised) have no
    /// pixel and pixels whose ray lies beyond it no ray; ∞ for none.
    pub metric_radius: f64,
}

impl CameraModel {
    /// `distortion` holds 0, 4, 5 or 8 coefficients in OpenCV's order; Brown–Conrady
    /// about the optical axis, no radius bound (OpenCV's model; see [`Self::with_lens`]).
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: usize, height: usize, distortion: &[f64]) -> Result<Self> {
        for (name, v) in [("fx", fx), ("fy", fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(sensing_error(format!(
                    "{name} must be a finite focal length > 0 (pixels), got {v:?}"
                )));
            }
        }
        for (name, v) in [("cx", cx), ("cy", cy)] {
            if !v.is_finite() {
                return Err(sensing_error(format!("{name} must be finite, got {v:?}")));
            }
        }
        if width == 0 || height == 0 || width > 1 << 15 || height > 1 << 15 {
            return Err(sensing_error(format!(
                "image size must be 1..32768 pixels per side, got {width} x {height}"
            )));
        }
        if ![0, 4, 5, 8].contains(&distortion.len()) {
            return Err(sensing_error(format!(
                "distortion must hold 0, 4, 5 or 8 coefficients (k1, k2, p1, p2[, k3[, k4, k5, k6]]), got {}",
                distortion.len()
            )));
        }
        if let Some(v) = distortion.iter().find(|v| !v.is_finite()) {
            return Err(sensing_error(format!(
                "distortion coefficients must be finite, got {v:?}"
            )));
        }
        let mut d = [0.0; 8];
        d[..distortion.len()].copy_from_slice(distortion);
        Ok(Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
            distortion: d,
            lens: Lens::BrownConrady,
            centre: [0.0, 0.0],
            metric_radius: f64::INFINITY,
        })
    }

    /// This camera with the Azure Kinect SDK's lens model, centre of distortion
    /// (finite) and metric radius (> 0, ∞ for none).
    pub fn with_lens(self, lens: Lens, centre: [f64; 2], metric_radius: f64) -> Result<Self> {
        for (name, v) in [("codx", centre[0]), ("cody", centre[1])] {
            finite(name, v)?;
        }
        if !(metric_radius > 0.0) {
            return Err(sensing_error(format!(
                "metric_radius must be > 0 (normalised; inf for no bound), got {metric_radius:?}"
            )));
        }
        Ok(Self {
            lens,
            centre,
            metric_radius,
            ..self
        })
    }

    /// The radial factor at squared radius `r2` about the centre of distortion.
    fn radial(&self, r2: f64) -> f64 {
        let [k1, k2, _, _, k3, k4, k5, k6] = self.distortion;
        (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    }

    /// (x, y) relative to the centre of distortion and its squared radius.
    fn about_centre(&self, x: f64, y: f64) -> (f64, f64, f64) {
        let (xp, yp) = (x - self.centre[0], y - self.centre[1]);
        (xp, yp, xp * xp + yp * yp)
    }

    fn within_radius(&self, r2: f64) -> bool {
        r2 <= self.metric_radius * self.metric_radius
    }

    /// Normalised ideal coordinates to distorted ones (the SDK's formula: distortion
    /// about the centre of distortion, which is then added back).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [_, _, p1, p2, ..] = self.distortion;
        let (xp, yp, r2) = self.about_centre(x, y);
        let radial = self.radial(r2);
        let t = self.lens.cross();
        (
            xp * radial + t * p1 * xp * yp + p2 * (r2 + 2.0 * xp * xp) + self.centre[0],
            yp * radial + p1 * (r2 + 2.0 * yp * yp) + t * p2 * xp * yp + self.centre[1],
        )
    }

    /// Distorted normalised coordinates back to ideal ones: Newton's method on
    /// `distort` (converges in a few steps over any sensible field of view). NaN where
    /// there is no inverse or it lies beyond the metric radius.
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        if self.distortion.iter().all(|&k| k == 0.0) {
            let (_, _, r2) = self.about_centre(xd, yd);
            return if self.within_radius(r2) {
                (xd, yd)
            } else {
                (f64::NAN, f64::NAN)
            };
        }
        let (x, y) = self.newton(xd, yd);
        // beyond where the model folds over there is no inverse: Newton wanders off or
        // lands on the mirrored branch (radial factor < 0, or a fold: Jacobian ≤ 0);
        // such a pixel has no ray
        let (fx, fy) = self.distort(x, y);
        let h = 1e-7;
        let (ax, ay) = self.distort(x + h, y);
        let (bx, by) = self.distort(x, y + h);
        let det = ((ax - fx) * (by - fy) - (bx - fx) * (ay - fy)) / (h * h);
        let (_, _, r2) = self.about_centre(x, y);
        if (fx - xd).hypot(fy - yd) < 1e-9
            && x.is_finite()
            && y.is_finite()
            && self.radial(r2) > 0.0
            && det > 0.0
            && self.within_radius(r2)
        {
            (x, y)
        } else {
            (f64::NAN, f64::NAN)
        }
    }

    fn newton(&self, xd: f64, yd: f64) -> (f64, f64) {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..30 {
            let (fx, fy) = self.distort(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex.abs() < 1e-15 && ey.abs() < 1e-15 {
                break;
            }
            // numerical Jacobian of the distortion
            let h = 1e-7;
            let (ax, ay) = self.distort(x + h, y);
            let (bx, by) = self.distort(x, y + h);
            let (j11, j21, j12, j22) = ((ax - fx) / h, (ay - fy) / h, (bx - fx) / h, (by - fy) / h);
            let det = j11 * j22 - j12 * j21;
            if det.abs() < 1e-12 {
                break;
            }
            x -= (j22 * ex - j12 * ey) / det;
            y -= (-j21 * ex + j11 * ey) / det;
        }
        (x, y)
    }

    /// Pixel of a camera-frame point in front of the camera and within the metric
    /// radius.
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64)> {
        if p.z <= 0.0 {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        if !self.within_radius(self.about_centre(x, y).2) {
            return None;
        }
        let (xd, yd) = self.distort(x, y);
        Some((self.fx * xd + self.cx, self.fy * yd + self.cy))
    }

    /// The ideal normalised coordinates (x, y) of the ray through pixel (u, v); NaN
    /// where the pixel has none.
    pub fn ray(&self, u: f64, v: f64) -> [f64; 2] {
        let (x, y) = self.undistort((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        [x, y]
    }

    /// The camera-frame point at depth `z` (> 0) seen at pixel (u, v), if the pixel
    /// has a ray.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> Option<Vector3<f64>> {
        let [x, y] = self.ray(u, v);
        (z > 0.0 && x.is_finite()).then(|| Vector3::new(x * z, y * z, z))
    }

    /// The ray of every pixel's centre, row-major. Under distortion each is a Newton
    /// solve, most of the work of rendering or reading a depth frame, and a world or a
    /// station renders and reads many frames with one camera: the rays of the cameras
    /// used last are kept (the same numbers, computed once).
    pub fn rays(&self) -> Arc<Vec<[f64; 2]>> {
        /// How many cameras' rays are kept (a few MB each).
        const KEPT: usize = 4;
        static RAYS: Mutex<Recent<Vec<u64>, Arc<Vec<[f64; 2]>>>> = Mutex::new(Recent::new(KEPT));
        // the camera to the bit (0.0 and -0.0 are two cameras here)
        let key: Vec<u64> = [self.fx, self.fy, self.cx, self.cy, self.metric_radius]
            .iter()
            .chain(&self.distortion)
            .chain(&self.centre)
            .map(|v| v.to_bits())
            .chain([self.width as u64, self.height as u64, self.lens as u64])
            .collect();
        Recent::get(&RAYS, key, || {
            Ok::<_, std::convert::Infallible>(Arc::new(
                (0..self.height)
                    .into_par_iter()
                    .flat_map_iter(|v| (0..self.width).map(move |u| self.ray(u as f64, v as f64)))
                    .collect(),
            ))
        })
        .unwrap_or_else(|never| match never {})
    }

    pub(crate) fn check_image(&self, len: usize, what: &str) -> Result<()> {
        if len != self.width * self.height {
            return Err(sensing_error(format!(
                "{what} has {len} pixels but the camera is {} x {} ({} pixels)",
                self.width,
                self.height,
                self.width * self.height
            )));
        }
        Ok(())
    }
}

/// The valid pixels of `depth` (metres; NaN, infinite or ≤ 0 is invalid) that have a
/// ray as points in the surface frame.
pub fn depth_to_points(
    depth: &[f64],
    camera: &CameraModel,
    surface_from_camera: &Isometry3<f64>,
) -> Result<Vec<[f64; 3]>> {
    camera.check_image(depth.len(), "depth image")?;
    Ok(points_on_rays(depth, &camera.rays(), surface_from_camera))
}

/// As [`depth_to_points`] with the camera's rays ([`CameraModel::rays`]) given: several
/// images of one camera share them (finding a ray is most of the work).
pub(crate) fn points_on_rays(depth: &[f64], rays: &[[f64; 2]], surface_from_camera: &Isometry3<f64>) -> Vec<[f64; 3]> {
    depth
        .par_iter()
        .zip(rays.par_iter())
        .filter(|(z, r)| z.is_finite() && **z > 0.0 && r[0].is_finite())
        .map(|(&z, r)| {
            let p = surface_from_camera * Point3::new(r[0] * z, r[1] * z, z);
            [p.x, p.y, p.z]
        })
        .collect()
}

/// Per cell of `grid` the median height of the points that fall in it, and whether any
/// did; cells without points are filled from their neighbours (nearest measured cells
/// first, each the mean of its already known 8-neighbours).
pub fn bin_median(points: &[[f64; 3]], grid: &Geometry) -> Result<(Vec<f64>, Vec<bool>)> {
    let (rows, cols) = (grid.rows, grid.cols);
    let n = rows * cols;
    let cell = |p: &[f64; 3]| -> Option<usize> {
        let (r, c) = grid.cell_at(p[0], p[1]).filter(|_| p[2].is_finite())?;
        Some(grid.index(r, c))
    };
    // counting sort of the heights by cell
    let mut start = vec![0usize; n + 1];
    let cells: Vec<Option<usize>> = points.iter().map(cell).collect();
    for c in cells.iter().flatten() {
        start[c + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut z = vec![0.0; start[n]];
    for (p, c) in points.iter().zip(&cells) {
        if let Some(c) = c {
            z[fill[*c]] = p[2];
            fill[*c] += 1;
        }
    }
    if start[n] == 0 {
        return Err(sensing_error("no valid depth point falls inside the elevation grid"));
    }
    let mut elevation = vec![0.0; n];
    let mut measured = vec![false; n];
    for i in 0..n {
        let s = &mut z[start[i]..start[i + 1]];
        if s.is_empty() {
            continue;
        }
        elevation[i] = median(s);
        measured[i] = true;
    }
    fill_holes(&mut elevation, &measured, rows, cols);
    Ok((elevation, measured))
}

/// The median of a non-empty slice (reordered), the mean of the middle two for an even count.
pub(crate) fn median(s: &mut [f64]) -> f64 {
    let m = s.len() / 2;
    let (_, hi, _) = s.select_nth_unstable_by(m, f64::total_cmp);
    let hi = *hi;
    if s.len() % 2 == 1 {
        hi
    } else {
        (s[..m].iter().cloned().fold(f64::NEG_INFINITY, f64::max) + hi) / 2.0
    }
}

/// Fills the cells not in `known` in layers outwards from the known ones, breadth
/// first: each layer is the unknown neighbours of the cells filled just before, each
/// cell the mean of its 8-neighbours known before its layer. Linear in the grid.
pub(crate) fn fill_holes(values: &mut [f64], known: &[bool], rows: usize, cols: usize) {
    let neighbours = |i: usize| {
        let (r, c) = ((i / cols) as i64, (i % cols) as i64);
        (-1i64..=1)
            .flat_map(move |dr| (-1i64..=1).map(move |dc| (r + dr, c + dc)))
            .filter(move |&(rr, cc)| (rr, cc) != (r, c) && rr >= 0 && cc >= 0 && rr < rows as i64 && cc < cols as i64)
            .map(move |(rr, cc)| rr as usize * cols + cc as usize)
    };
    let mut done = known.to_vec();
    let mut queued = known.to_vec();
    let mut layer: Vec<usize> = Vec::new();
    for i in (0..rows * cols).filter(|&i| known[i]) {
        for j in neighbours(i) {
            if !queued[j] {
                queued[j] = true;
                layer.push(j);
            }
        }
    }
    while !layer.is_empty() {
        let filled: Vec<(usize, f64)> = layer
            .iter()
            .map(|&i| {
                let (sum, n) = neighbours(i)
                    .filter(|&j| done[j])
                    .fold((0.0, 0usize), |(s, n), j| (s + values[j], n + 1));
                (i, sum / n.max(1) as f64)
            })
            .collect();
        let mut next = Vec::new();
        for &(i, v) in &filled {
            values[i] = v;
            done[i] = true;
        }
        for &(i, _) in &filled {
            for j in neighbours(i) {
                if !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        layer = next;
    }
}

/// What a simulated depth camera gets wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthNoise {
    /// Standard deviation of the depth error, metres.
    pub sigma: f64,
    /// Depth quantum (0: none), metres; a Kinect reports whole millimetres.
    pub quantum: f64,
    /// Probability that a pixel is invalid.
    pub dropout: f64,
    /// Pixels seeing the surface more obliquely than this (rad from the normal) are invalid.
    pub max_incidence: f64,
    pub seed: u64,
}

impl DepthNoise {
    pub const NONE: Self = Self {
        sigma: 0.0,
        quantum: 0.0,
        dropout: 0.0,
        max_incidence: std::f64::consts::FRAC_PI_2,
        seed: 0,
    };

    /// The variance of one pixel's depth: the Gaussian noise and the quantisation's
    /// q²/12 (the noise dithers it, so it averages down like noise).
    pub fn pixel_variance(&self) -> f64 {
        self.sigma * self.sigma + self.quantum * self.quantum / 12.0
    }

    /// sigma and quantum finite and ≥ 0, dropout in [0, 1], max_incidence in [0, π/2].
    pub fn validate(&self) -> Result<()> {
        within("sigma", finite("sigma", self.sigma)?, 0.0, f64::INFINITY)?;
        within("quantum", finite("quantum", self.quantum)?, 0.0, f64::INFINITY)?;
        within("dropout", self.dropout, 0.0, 1.0)?;
        within("max_incidence", self.max_incidence, 0.0, std::f64::consts::FRAC_PI_2)?;
        Ok(())
    }
}

impl Default for DepthNoise {
    fn default() -> Self {
        Self::NONE
    }
}

/// The elevation map on `grid` (and the mask of measured cells) of `points` in the
/// camera frame seen from `surface_from_camera` (None: already in the surface frame),
/// binned by [`bin_median`].
pub fn points_to_elevation(
    points: &[[f64; 3]],
    surface_from_camera: Option<&Isometry3<f64>>,
    grid: &Geometry,
) -> Result<(ElevationMap, Vec<bool>)> {
    let (elevation, measured) = match surface_from_camera {
        None => bin_median(points, grid)?,
        Some(pose) => {
            let moved: Vec<[f64; 3]> = points
                .iter()
                .map(|p| {
                    let q = pose * Point3::new(p[0], p[1], p[2]);
                    [q.x, q.y, q.z]
                })
                .collect();
            bin_median(&moved, grid)?
        }
    };
    let map = ElevationMap::new(grid.rows, grid.cols, elevation, grid.resolution, grid.origin)?;
    Ok((map, measured))
}

/// Height of `map` at (x, y): bilinear between cell centres, edges extended.
#[inline]
fn height(map: &ElevationMap, x: f64, y: f64) -> f64 {
    let g = map.geometry();
    let rho = map.resolution();
    let [ox, oy] = map.origin();
    let fx = ((x - ox) / rho - 0.5).clamp(0.0, (g.cols - 1) as f64);
    let fy = ((y - oy) / rho - 0.5).clamp(0.0, (g.rows - 1) as f64);
    // fx, fy ≥ 0: the cast is floor, without floor's libm call (the baseline x86-64
    // has no rounding instruction), which took a tenth of a frame's rendering
    let (c0, r0) = (fx as usize, fy as usize);
    let (c1, r1) = ((c0 + 1).min(g.cols - 1), (r0 + 1).min(g.rows - 1));
    let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
    let d = map.data();
    let at = |r: usize, c: usize| d[r * g.cols + c];
    (1.0 - ty) * ((1.0 - tx) * at(r0, c0) + tx * at(r0, c1)) + ty * ((1.0 - tx) * at(r1, c0) + tx * at(r1, c1))
}

/// Where `f` crosses zero in [a, b] (f(a) = fa > 0 ≥ fb = f(b)), to 10 nm along the
/// ray (far below any depth camera's resolution): regula falsi with the Illinois
/// rule, which halves the value kept at an end that stays, so both ends close in
/// (a few evaluations where bisection took twenty), a bisection step wherever the
/// secant would not land strictly inside.
fn crossing(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64, mut fb: f64) -> f64 {
    const TOLERANCE: f64 = 1e-8;
    let mut kept = 0i8; // +1: a was kept last step, -1: b
    for _ in 0..100 {
        if b - a <= TOLERANCE {
            break;
        }
        let mut m = b - fb * (b - a) / (fb - fa);
        if !(m > a && m < b) {
            m = 0.5 * (a + b);
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fm > 0.0 {
            (a, fa) = (m, fm);
            if kept == -1 {
                fb *= 0.5;
            }
            kept = -1;
        } else {
            (b, fb) = (m, fm);
            if kept == 1 {
                fa *= 0.5;
            }
            kept = 1;
        }
        // a secant step that lands within the tolerance of the root ends it: the
        // bracket's far end may stay put, but the root is within |f(m)| / |f'|
        if fm.abs() < 1e-13 {
            return m;
        }
    }
    0.5 * (a + b)
}

/// The range of a map's heights over square tiles of cells, each tile's with the row
/// and column after it (the cells bilinear [`height`] reads there): it bounds where on
/// its way over the map a ray can meet the surface, so the march starts near the
/// crossing instead of at the map's highest pile.
struct Tiles {
    cols: usize,
    rows: usize,
    range: Vec<(f64, f64)>,
}

impl Tiles {
    /// Cells per tile side: small enough to bound a ray's stretch tightly, large
    /// enough that a ray's stretch crosses few tiles.
    const SIDE: usize = 8;

    fn new(map: &ElevationMap) -> Self {
        let g = map.geometry();
        let d = map.data();
        let (rows, cols) = (g.rows.div_ceil(Self::SIDE), g.cols.div_ceil(Self::SIDE));
        let mut range = vec![(f64::INFINITY, f64::NEG_INFINITY); rows * cols];
        for (tr, row) in range.chunks_mut(cols).enumerate() {
            for (tc, t) in row.iter_mut().enumerate() {
                for r in tr * Self::SIDE..((tr + 1) * Self::SIDE + 1).min(g.rows) {
                    for &v in &d[r * g.cols + tc * Self::SIDE..((tc + 1) * Self::SIDE + 1).min(g.cols) + r * g.cols] {
                        *t = (t.0.min(v), t.1.max(v));
                    }
                }
            }
        }
        Self { cols, rows, range }
    }

    /// The lowest and highest height [`height`] gives anywhere in x0..=x1, y0..=y1.
    fn over(&self, map: &ElevationMap, [x0, y0, x1, y1]: [f64; 4]) -> (f64, f64) {
        let g = map.geometry();
        let rho = map.resolution();
        let [ox, oy] = map.origin();
        // the tile of each end's floor cell, as height() finds it
        let tile = |v: f64, o: f64, n: usize, tiles: usize| {
            ((((v - o) / rho - 0.5).clamp(0.0, (n - 1) as f64) as usize) / Self::SIDE).min(tiles - 1)
        };
        let (c0, c1) = (tile(x0, ox, g.cols, self.cols), tile(x1, ox, g.cols, self.cols));
        let (r0, r1) = (tile(y0, oy, g.rows, self.rows), tile(y1, oy, g.rows, self.rows));
        let mut out = (f64::INFINITY, f64::NEG_INFINITY);
        for r in r0..=r1 {
            for &(lo, hi) in &self.range[r * self.cols + c0..=r * self.cols + c1] {
                out = (out.0.min(lo), out.1.max(hi));
            }
        }
        out
    }
}

/// Half-cell steps a ray may take over the map before it counts as grazing.
const MAX_MARCH_STEPS: f64 = 1e5;

/// The depth image (metres, NaN where invalid) of a camera at `surface_from_camera`
/// looking at the surface `map`: each pixel's ray is marched over the height field in
/// half-cell steps and the crossing refined by bisection. Deterministic for a seed.
pub fn render_depth(
    camera: &CameraModel,
    surface_from_camera: &Isometry3<f64>,
    map: &ElevationMap,
    noise: &DepthNoise,
) -> Result<Vec<f64>> {
    noise.validate()?;
    let rays = camera.rays();
    let (lo, hi) = map
        .data()
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let o = surface_from_camera.translation.vector;
    let rho = map.resolution();
    let [ex0, ey0, ex1, ey1] = map.geometry().extent();
    let tiles = Tiles::new(map);
    Ok(rays
        .par_iter()
        .enumerate()
        .map(|(i, r)| {
            let d = surface_from_camera.rotation * Vector3::new(r[0], r[1], 1.0); // z_cam = 1 per unit t
            if d.z >= 0.0 || o.z <= hi {
                return f64::NAN; // looking away from the surface, or the camera is inside the plaster
            }
            let f = |t: f64| o.z + t * d.z - height(map, o.x + t * d.x, o.y + t * d.y);
            let (mut t0, mut t1) = ((o.z - hi - 1e-6) / -d.z, (o.z - lo + 1e-6) / -d.z);
            // only over the map: beyond it there is no surface (slab test per axis)
            for (p, v, lo_x, hi_x) in [(o.x, d.x, ex0, ex1), (o.y, d.y, ey0, ey1)] {
                if v.abs() < 1e-300 {
                    if p < lo_x || p > hi_x {
                        return f64::NAN;
                    }
                } else {
                    let (a, b) = ((lo_x - p) / v, (hi_x - p) / v);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
            }
            if !(t0 < t1) {
                return f64::NAN;
            }
            let dt = (0.5 * rho / d.xy().norm().max(1e-12)).min(t1 - t0).max(1e-9);
            if (t1 - t0) / dt > MAX_MARCH_STEPS {
                return f64::NAN; // a grazing ray: no depth camera measures these either
            }
            // the stretch of the ray over the heights beneath it, twice: each pass
            // narrows the stretch, and with it the tiles it crosses
            for _ in 0..2 {
                let (xa, ya, xb, yb) = (o.x + t0 * d.x, o.y + t0 * d.y, o.x + t1 * d.x, o.y + t1 * d.y);
                let (lo, hi) = tiles.over(map, [xa.min(xb), ya.min(yb), xa.max(xb), ya.max(yb)]);
                t0 = t0.max((o.z - hi - 1e-6) / -d.z);
                t1 = t1.min((o.z - lo + 1e-6) / -d.z);
            }
            let (mut a, mut fa) = (t0, f(t0));
            let mut hit = None;
            while a < t1 {
                let b = (a + dt).min(t1);
                let fb = f(b);
                if fb <= 0.0 {
                    hit = Some((a, b, fa, fb));
                    break;
                }
                (a, fa) = (b, fb);
            }
            let Some((a, b, fa, fb)) = hit else { return f64::NAN };
            let t = crossing(f, a, b, fa, fb);
            let mut rng = Rng::keyed(&[noise.seed, i as u64]);
            // incidence: the ray against the surface normal (from the height gradient)
            let (px, py) = (o.x + t * d.x, o.y + t * d.y);
            let gx = (height(map, px + 0.5 * rho, py) - height(map, px - 0.5 * rho, py)) / rho;
            let gy = (height(map, px, py + 0.5 * rho) - height(map, px, py - 0.5 * rho)) / rho;
            let n = Vector3::new(-gx, -gy, 1.0).normalize();
            let incidence = (-d.normalize()).dot(&n).clamp(-1.0, 1.0).acos();
            if incidence > noise.max_incidence || rng.uniform() < noise.dropout {
                return f64::NAN;
            }
            let mut z = t + noise.sigma * rng.normal();
            if noise.quantum > 0.0 {
                z = (z / noise.quantum).round() * noise.quantum;
            }
            if z > 0.0 {
                z
            } else {
                f64::NAN
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn camera(distortion: &[f64]) -> CameraModel {
        CameraModel::new(500.0, 505.0, 319.5, 241.0, 640, 480, distortion).unwrap()
    }

    #[test]
    fn the_tiles_bound_every_height_the_map_interpolates_in_a_box() {
        let mut rng = Rng::new(3);
        let (rows, cols) = (37, 53); // not whole tiles
        let data: Vec<f64> = (0..rows * cols).map(|_| rng.range(-0.005, 0.03)).collect();
        let map = ElevationMap::new(rows, cols, data, 0.003, [0.1, -0.2]).unwrap();
        let tiles = Tiles::new(&map);
        let [ex0, ey0, ex1, ey1] = map.geometry().extent();
        for _ in 0..300 {
            // boxes on the map, across its edges and beyond them
            let (xa, xb) = (rng.range(ex0 - 0.02, ex1 + 0.02), rng.range(ex0 - 0.02, ex1 + 0.02));
            let (ya, yb) = (rng.range(ey0 - 0.02, ey1 + 0.02), rng.range(ey0 - 0.02, ey1 + 0.02));
            let b = [xa.min(xb), ya.min(yb), xa.max(xb), ya.max(yb)];
            let (lo, hi) = tiles.over(&map, b);
            for _ in 0..40 {
                let v = height(&map, rng.range(b[0], b[2]), rng.range(b[1], b[3]));
                assert!(lo <= v && v <= hi, "{v} outside [{lo}, {hi}] over {b:?}");
            }
        }
    }

    #[test]
    fn a_cameras_rays_are_computed_once_and_are_each_pixels_ray() {
        let c = camera(&[0.12, -0.25, 0.001, -0.0015, 0.08]);
        let (a, b) = (c.rays(), c.rays());
        assert!(Arc::ptr_eq(&a, &b), "kept");
        assert_eq!(a.len(), 640 * 480);
        for (i, r) in a.iter().enumerate().step_by(997) {
            let want = c.ray((i % 640) as f64, (i / 640) as f64);
            assert_eq!(r.map(f64::to_bits), want.map(f64::to_bits), "pixel {i}");
        }
        // another camera (here only -0.0 for 0.0) has rays of its own
        let mut other = c.clone();
        other.distortion[5] = -0.0;
        assert!(!Arc::ptr_eq(&other.rays(), &a));
        // and the least recently used is dropped, not the ones in use
        for k in 0..8 {
            camera(&[0.01 * k as f64, 0.0, 0.0, 0.0]).rays();
        }
        assert!(!Arc::ptr_eq(&c.rays(), &a), "dropped after 8 other cameras");
        assert!(Arc::ptr_eq(&c.rays(), &c.rays()));
    }

    #[test]
    fn undistort_inverts_distort() {
        let c = camera(&[0.12, -0.25, 0.001, -0.0015, 0.08, 0.02, -0.01, 0.005]);
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.6, 0.45), (0.5, 0.5)] {
            let (xd, yd) = c.distort(x, y);
            let (xu, yu) = c.undistort(xd, yd);
            assert!((xu - x).abs() < 1e-12 && (yu - y).abs() < 1e-12, "{x} {y} -> {xu} {yu}");
        }
    }

    #[test]
    fn the_centre_of_distortion_and_the_lens_models_follow_the_sdk() {
        let d = [0.43, 0.07, -9e-5, 6.4e-5, 0.004, 0.77, 0.15, 0.02];
        let centre = [-4.8e-4, -5.5e-5];
        for lens in [Lens::BrownConrady, Lens::Rational6KT] {
            let c = camera(&d).with_lens(lens, centre, 1.2).unwrap();
            let (x, y) = (0.31, -0.22);
            // the SDK's formula, with Rational 6KT's cross term lacking the factor 2
            let (xp, yp) = (x - centre[0], y - centre[1]);
            let rs = xp * xp + yp * yp;
            let radial = (1.0 + d[0] * rs + d[1] * rs * rs + d[4] * rs * rs * rs)
                / (1.0 + d[5] * rs + d[6] * rs * rs + d[7] * rs * rs * rs);
            let t = if lens == Lens::Rational6KT { 1.0 } else { 2.0 };
            let xd = xp * radial + (rs + 2.0 * xp * xp) * d[3] + t * xp * yp * d[2] + centre[0];
            let yd = yp * radial + (rs + 2.0 * yp * yp) * d[2] + t * xp * yp * d[3] + centre[1];
            let (u, v) = c.project(&Vector3::new(x, y, 1.0)).unwrap();
            assert!((u - (xd * c.fx + c.cx)).abs() < 1e-9 && (v - (yd * c.fy + c.cy)).abs() < 1e-9);
            let p = c.unproject(u, v, 0.9).unwrap();
            assert!((p - Vector3::new(x * 0.9, y * 0.9, 0.9)).norm() < 1e-12, "{p:?}");
            // beyond the metric radius (about the centre) nothing projects or unprojects
            assert!(c.project(&Vector3::new(centre[0] + 1.21, centre[1], 1.0)).is_none());
            assert!(c.project(&Vector3::new(centre[0] + 1.19, centre[1], 1.0)).is_some());
            let (xf, yf) = c.distort(centre[0] + 1.25, centre[1]);
            assert!(c.ray(xf * c.fx + c.cx, yf * c.fy + c.cy)[0].is_nan());
        }
        // OpenCV's model is Brown–Conrady about the axis, without a bound
        let plain = camera(&d);
        assert_eq!(
            plain
                .clone()
                .with_lens(Lens::BrownConrady, [0.0, 0.0], f64::INFINITY)
                .unwrap(),
            plain
        );
        assert!(plain
            .clone()
            .with_lens(Lens::BrownConrady, [f64::NAN, 0.0], 1.0)
            .is_err());
        assert!(plain.clone().with_lens(Lens::BrownConrady, [0.0, 0.0], 0.0).is_err());
        assert!(Lens::parse("theta").is_err());
        assert!(Lens::NAMES.iter().all(|n| Lens::parse(n).unwrap().name() == *n));
    }

    #[test]
    fn a_flat_surface_is_rendered_and_ingested_back() {
        let c = camera(&[0.1, -0.2, 0.0, 0.0, 0.05]);
        let map = ElevationMap::new(100, 150, vec![0.004; 100 * 150], 0.003, [0.0, 0.0]).unwrap();
        // camera 0.8 m above the map's middle, looking straight down (z_cam = -z_surface)
        let pose = Isometry3::from_parts(
            Translation3::new(0.225, 0.15, 0.8),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let depth = render_depth(&c, &pose, &map, &DepthNoise::NONE).unwrap();
        let valid: Vec<f64> = depth.iter().cloned().filter(|v| v.is_finite()).collect();
        assert!(valid.len() > 30_000, "{}", valid.len()); // the map covers part of the image; beyond it is no surface
        assert!(valid.iter().all(|z| (z - 0.796).abs() < 1e-7)); // the bisection stops at 10 nm
        let pts = depth_to_points(&depth, &c, &pose).unwrap();
        let (elev, measured) = bin_median(&pts, &Geometry::new(100, 150, 0.003, [0.0, 0.0]).unwrap()).unwrap();
        assert!(measured.iter().all(|&m| m));
        assert!(elev.iter().all(|z| (z - 0.004).abs() < 1e-7));
    }

    #[test]
    fn holes_are_filled_from_neighbours_and_bad_input_refused() {
        let pts = [[0.5, 0.5, 1.0], [2.5, 0.5, 3.0]];
        let (elev, measured) = bin_median(&pts, &Geometry::new(1, 3, 1.0, [0.0, 0.0]).unwrap()).unwrap();
        assert_eq!(measured, vec![true, false, true]);
        assert_eq!(elev, vec![1.0, 2.0, 3.0]);
        assert!(bin_median(&[[9.0, 9.0, 0.0]], &Geometry::new(1, 3, 1.0, [0.0, 0.0]).unwrap(),).is_err());
        assert!(CameraModel::new(0.0, 1.0, 0.0, 0.0, 10, 10, &[]).is_err());
        assert!(CameraModel::new(1.0, 1.0, 0.0, 0.0, 10, 10, &[0.1, 0.2, 0.3]).is_err());
        assert!(depth_to_points(&[1.0; 5], &camera(&[]), &Isometry3::identity()).is_err());
    }

    #[test]
    fn grazing_rays_sparse_grids_and_folding_lenses_finish_quickly() {
        let start = std::time::Instant::now();
        // a camera looking along the surface: every ray grazes it
        let c = CameraModel::new(500.0, 500.0, 319.5, 240.0 - 5e-8, 640, 480, &[]).unwrap();
        let map = ElevationMap::new(100, 100, vec![0.001; 100 * 100], 0.003, [0.0, 0.0]).unwrap();
        let sideways = Isometry3::from_parts(
            Translation3::new(-1.0, 0.15, 0.002),
            UnitQuaternion::from_euler_angles(-std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::FRAC_PI_2),
        );
        let depth = render_depth(&c, &sideways, &map, &DepthNoise::NONE).unwrap();
        assert_eq!(depth.len(), 640 * 480);
        // one point on a 1000 x 1000 grid: the holes fill in linear time
        let (elev, measured) =
            bin_median(&[[0.5, 0.5, 2.0]], &Geometry::new(1000, 1000, 1.0, [0.0, 0.0]).unwrap()).unwrap();
        assert!(elev.iter().all(|&z| z == 2.0) && measured.iter().filter(|&&m| m).count() == 1);
        // a guard against the unbounded march and the quadratic fill, not a speed target:
        // both finish in seconds unoptimised, however loaded the machine; either one
        // unbounded would take hours
        assert!(start.elapsed().as_secs_f64() < 60.0, "{:?}", start.elapsed());
        // a strongly barrel-distorted lens folds over at the image corners: no ray there
        let folding = CameraModel::new(500.0, 500.0, 319.5, 239.5, 640, 480, &[-0.6, 0.0, 0.0, 0.0, 0.0]).unwrap();
        let rays = folding.rays();
        assert!(rays[0][0].is_nan(), "{:?}", rays[0]);
        for r in rays.iter().filter(|r| r[0].is_finite()) {
            let (u, v) = folding.project(&Vector3::new(r[0], r[1], 1.0)).unwrap();
            assert!(u > -1.0 && u < 641.0 && v > -1.0 && v < 481.0);
        }
    }

    #[test]
    fn bad_noise_is_an_error_and_poses_move_points() {
        let c = camera(&[]);
        let map = ElevationMap::zeros(10, 10, 0.01, [0.0, 0.0]).unwrap();
        let pose = Isometry3::translation(0.05, 0.05, 0.5);
        for bad in [
            DepthNoise {
                sigma: -1.0,
                ..DepthNoise::NONE
            },
            DepthNoise {
                quantum: f64::NAN,
                ..DepthNoise::NONE
            },
            DepthNoise {
                dropout: 1.5,
                ..DepthNoise::NONE
            },
            DepthNoise {
                max_incidence: 2.0,
                ..DepthNoise::NONE
            },
        ] {
            assert!(render_depth(&c, &pose, &map, &bad).is_err(), "{bad:?}");
        }
        let g = Geometry::new(1, 2, 1.0, [0.0, 0.0]).unwrap();
        let shift = Isometry3::translation(1.0, 0.0, 0.5);
        let (m, measured) = points_to_elevation(&[[0.5, 0.5, 1.0]], Some(&shift), &g).unwrap();
        assert_eq!((m.data(), measured), (&[1.5, 1.5][..], vec![false, true]));
    }

    #[test]
    fn the_median_ignores_outliers() {
        let pts = [
            [0.5, 0.5, 1.0],
            [0.5, 0.5, 1.1],
            [0.5, 0.5, 50.0],
            [0.5, 0.5, 0.9],
            [0.5, 0.5, 1.05],
        ];
        let (elev, _) = bin_median(&pts, &Geometry::new(1, 1, 1.0, [0.0, 0.0]).unwrap()).unwrap();
        assert_eq!(elev, vec![1.05]);
    }
}
