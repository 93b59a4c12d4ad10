//! One map of a wall from the scans of several stations (issue 27): each station's depth
//! camera sees part of the wall, [`ingest`] bins its points onto the whole wall's grid
//! (per cell the height, NaN where the scan saw nothing, and the height's expected
//! standard deviation) and [`fuse`] makes one map of them all.
//!
//! 1. **Alignment.** Each scan's registration (the station's surface pose, the camera's
//!    pose) leaves it a small offset and tilt against the others: a plane a + b·x + c·y
//!    in its heights. The planes are estimated together by weighted least squares over
//!    the overlaps (the cells two or more scans saw), each cell's own height eliminated,
//!    and removed. Overlaps fix the planes only relative to each other (one plane added to
//!    every scan changes no overlap), so the planes' mean is fixed at zero, the best
//!    guess where each station's error is its own; or scan `reference`'s plane is. A
//!    group of scans that overlaps none of the rest is fixed the same way on its own.
//! 2. **Fusion.** Per cell the observations are weighted by 1/σ², and those farther than
//!    k·σ from the weighted median are rejected (σ: of the distance, the observation's
//!    and the median's own, √(σᵢ² + σₘ²)); where that would reject
//!    them all (two scans that disagree cannot say which is wrong) all are kept. The
//!    cell's height is the weighted mean of the rest. The planes are refitted over the
//!    observations kept, `iterations` rounds.
//!
//! A scan's cell is the mean of its pixels within [`PIXEL_TRIM`] σ of their median, not
//! the median `sensing::bin_median` takes: depth comes in whole millimetres, and the
//! median of quantised depths is quantised too, an error of up to half a millimetre
//! that every scan of the cell repeats, while their mean keeps the noise's dither and
//! averages down.
//!
//! The noise model is the project's camera noise ([`DepthNoise`]: σ in depth, the same
//! at every range, and the depth quantum, variance σ² + q²/12 a pixel). A pixel's depth
//! error moves its point along its ray, which changes the point's height by d_z per
//! unit of depth (d the ray scaled to unit depth: |d_z| = 1 for a camera square to the
//! wall, otherwise cos(incidence) / cos(angle off the optical axis)). A cell's height,
//! the mean of n pixels, has variance (σ² + q²/12)·d_z²/n. Range and incidence enter
//! through n: a pixel's footprint on the wall grows with the range squared and with
//! 1/cos(incidence), so a far or oblique view puts fewer pixels in a cell and weighs
//! less.

use std::ops::Range;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::error::{count_within, Error, Result};
use crate::sensing::{fill_holes, median, points_on_rays, CameraModel, DepthNoise};
use crate::sim::grid::{CellRect, ElevationMap, Geometry};

/// Grid rows per parallel task. Sums are made per block and added in block order, so
/// the result is the same on any number of threads.
const BLOCK_ROWS: usize = 16;

/// Pixels farther than this many of their σ from their cell's median are left out of
/// the cell's mean (flying pixels at edges and steps).
pub const PIXEL_TRIM: f64 = 3.0;

/// Most rounds of plane fit and rejection [`MergeParams::iterations`] may ask for.
pub const MAX_ITERATIONS: usize = 50;

fn sensing_error(msg: impl Into<String>) -> Error {
    Error::Sensing(msg.into())
}

/// One scan on the wall's grid: the window of cells its points fell in and, per cell
/// of the window (row-major), the height (NaN: no point) and its expected standard
/// deviation (m).
#[derive(Debug, Clone, PartialEq)]
pub struct ScanCells {
    window: CellRect,
    height: Vec<f64>,
    sigma: Vec<f64>,
}

impl ScanCells {
    /// Checks that `window` lies on `grid`, that both vectors fill it, and that every
    /// height is NaN (unseen) or finite with a finite σ > 0.
    pub fn new(grid: &Geometry, window: CellRect, height: Vec<f64>, sigma: Vec<f64>) -> Result<Self> {
        if window.r0 >= window.r1 || window.c0 >= window.c1 || window.r1 > grid.rows || window.c1 > grid.cols {
            return Err(sensing_error(format!(
                "a scan's window rows {}..{}, columns {}..{} is empty or not on the {} x {} grid",
                window.r0, window.r1, window.c0, window.c1, grid.rows, grid.cols
            )));
        }
        for (what, len) in [("heights", height.len()), ("sigmas", sigma.len())] {
            if len != window.count() {
                return Err(sensing_error(format!(
                    "a scan's {what} hold {len} values for a window of {} cells",
                    window.count()
                )));
            }
        }
        for (i, (&h, &s)) in height.iter().zip(&sigma).enumerate() {
            if !(h.is_nan() || (h.is_finite() && s.is_finite() && s > 0.0)) {
                return Err(sensing_error(format!(
                    "a scan's cell {i} has height {h:?} and sigma {s:?}: a seen cell needs a finite height and a finite sigma > 0"
                )));
            }
        }
        Ok(Self { window, height, sigma })
    }

    pub fn window(&self) -> CellRect {
        self.window
    }

    /// Heights over the window, row-major; NaN where the scan saw nothing.
    pub fn height(&self) -> &[f64] {
        &self.height
    }

    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The window's centre, metres: the planes are fitted about it (a well-conditioned
    /// offset and tilt) and reported about the map's origin.
    fn centre(&self, grid: &Geometry) -> [f64; 2] {
        let w = &self.window;
        let rho = grid.resolution;
        [
            grid.origin[0] + 0.5 * (w.c0 + w.c1) as f64 * rho,
            grid.origin[1] + 0.5 * (w.r0 + w.r1) as f64 * rho,
        ]
    }
}

/// Points of one scan in its camera's frame (OpenCV axes), placed on the wall by
/// `wall_from_camera` and binned onto `grid` (see the module for σ). Non-finite points
/// and points off the grid are left out.
pub fn ingest(
    points: &[[f64; 3]],
    wall_from_camera: &Isometry3<f64>,
    grid: &Geometry,
    noise: &DepthNoise,
) -> Result<ScanCells> {
    noise.validate()?;
    let pixel_var = noise.pixel_variance();
    if pixel_var <= 0.0 {
        return Err(sensing_error(
            "the camera's noise (sigma and quantum) is zero: the scans' weights need one",
        ));
    }
    let placed: Vec<Option<(usize, f64)>> = points
        .par_iter()
        .map(|p| {
            let q = wall_from_camera * Point3::new(p[0], p[1], p[2]);
            if !q.coords.iter().all(|v| v.is_finite()) {
                return None;
            }
            let (r, c) = grid.cell_at(q.x, q.y)?;
            Some((grid.index(r, c), q.z))
        })
        .collect();
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for &(i, _) in placed.iter().flatten() {
        let (r, c) = (i / grid.cols, i % grid.cols);
        (r0, r1, c0, c1) = (r0.min(r), r1.max(r + 1), c0.min(c), c1.max(c + 1));
    }
    if r0 == usize::MAX {
        return Err(sensing_error("no point of the scan falls inside the wall's grid"));
    }
    let window = CellRect { r0, r1, c0, c1 };
    let wcols = c1 - c0;
    let local = |i: usize| (i / grid.cols - r0) * wcols + (i % grid.cols - c0);
    // counting sort of the heights by cell, as sensing::bin_median does
    let n = window.count();
    let mut start = vec![0usize; n + 1];
    for &(i, _) in placed.iter().flatten() {
        start[local(i) + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut z = vec![0.0; start[n]];
    for &(i, h) in placed.iter().flatten() {
        let j = local(i);
        z[fill[j]] = h;
        fill[j] += 1;
    }
    let o = wall_from_camera.translation.vector;
    let axis = wall_from_camera.rotation * Vector3::z();
    let mut height = vec![f64::NAN; n];
    let mut sigma = vec![f64::NAN; n];
    // the rim: the first and last cell a scan saw in each row and each column lie on
    // its image's edge, partly covered, and the part seen is not the cell; the wall's
    // own edges do not count (the image goes on beyond them), nor do holes inside
    let hit = |j: usize| start[j + 1] > start[j];
    let mut rims = vec![false; n];
    let mut mark = |line: &mut dyn Iterator<Item = usize>, at_edge: &dyn Fn(usize) -> bool| {
        let seen: Vec<usize> = line.filter(|&j| hit(j)).collect();
        for &j in [seen.first(), seen.last()].into_iter().flatten() {
            if !at_edge(j) {
                rims[j] = true;
            }
        }
    };
    let (gr, gc) = (|j: usize| r0 + j / wcols, |j: usize| c0 + j % wcols);
    for lr in 0..r1 - r0 {
        mark(&mut (lr * wcols..(lr + 1) * wcols), &|j| {
            gc(j) == 0 || gc(j) + 1 == grid.cols
        });
    }
    for lc in 0..wcols {
        mark(&mut (lc..n).step_by(wcols), &|j| gr(j) == 0 || gr(j) + 1 == grid.rows);
    }
    for (j, s) in start.windows(2).enumerate() {
        let cell = &mut z[s[0]..s[1]];
        if cell.is_empty() || rims[j] {
            continue;
        }
        let med = median(cell);
        let [x, y] = grid.cell_center(r0 + j / wcols, c0 + j % wcols);
        let depth = axis.dot(&(Vector3::new(x, y, med) - o));
        let pixel_sd = pixel_var.sqrt() * ((med - o.z) / depth).abs();
        let (sum, kept) = cell
            .iter()
            .filter(|v| (*v - med).abs() <= PIXEL_TRIM * pixel_sd)
            .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
        // the median's two middle values may both lie beyond the trim: it stands alone
        let (h, kept) = if kept > 0 { (sum / kept as f64, kept) } else { (med, 1) };
        let sd = pixel_sd / (kept as f64).sqrt();
        if depth > 0.0 && sd.is_finite() && sd > 0.0 {
            (height[j], sigma[j]) = (h, sd);
        }
    }
    ScanCells::new(grid, window, height, sigma)
}

/// How [`fuse`] merges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MergeParams {
    /// Observations farther than k·σ from their cell's weighted median are rejected
    /// (> 0; ∞ rejects none).
    pub k: f64,
    /// The planes' gauge: None fixes their mean at zero, Some(i) scan i's plane.
    pub reference: Option<usize>,
    /// Rounds of plane fit and rejection (1..=[`MAX_ITERATIONS`]).
    pub iterations: usize,
    /// Estimate and remove the planes; false fuses the scans as registered.
    pub align: bool,
}

impl MergeParams {
    /// k = 3, the planes' mean fixed, 3 rounds, aligned.
    pub const DEFAULT: Self = Self {
        k: 3.0,
        reference: None,
        iterations: 3,
        align: true,
    };
}

impl Default for MergeParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The merged map on the wall's grid (row-major) and what the merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// Fused heights, NaN where no scan saw the cell.
    pub height: Vec<f64>,
    /// Scans used per cell (those not rejected).
    pub count: Vec<u32>,
    /// Weighted RMS of the used observations about the fused height (0 with one, NaN
    /// with none), m.
    pub spread: Vec<f64>,
    /// The fused height's expected standard deviation, 1/√Σw (NaN unseen), m.
    pub sigma: Vec<f64>,
    /// Per scan the plane (a, b, c) removed from its heights: a + b·x + c·y, map frame.
    pub planes: Vec<[f64; 3]>,
}

impl Merged {
    /// The merged map as an elevation map, the unseen cells filled from their
    /// neighbours as `sensing::bin_median` fills a scan's holes.
    pub fn elevation_map(&self, grid: &Geometry) -> Result<ElevationMap> {
        let known: Vec<bool> = self.count.iter().map(|&c| c > 0).collect();
        let mut values: Vec<f64> = self
            .height
            .iter()
            .map(|h| if h.is_finite() { *h } else { 0.0 })
            .collect();
        fill_holes(&mut values, &known, grid.rows, grid.cols);
        ElevationMap::new(grid.rows, grid.cols, values, grid.resolution, grid.origin)
    }
}

/// Every scan's observations by grid cell (cells row-major, a cell's in scan order).
struct Observations {
    start: Vec<usize>,
    scan: Vec<u32>,
    height: Vec<f64>,
    weight: Vec<f64>,
    sigma: Vec<f64>,
}

impl Observations {
    fn gather(grid: &Geometry, scans: &[ScanCells]) -> Self {
        let n = grid.rows * grid.cols;
        let mut start = vec![0usize; n + 1];
        for s in scans {
            let cells = s.window.rows(grid).flat_map(|(_, cells)| cells);
            for (i, h) in cells.zip(&s.height) {
                if h.is_finite() {
                    start[i + 1] += 1;
                }
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let total = start[n];
        let mut fill = start.clone();
        let (mut scan, mut height, mut weight, mut sigma) =
            (vec![0u32; total], vec![0.0; total], vec![0.0; total], vec![0.0; total]);
        for (k, s) in scans.iter().enumerate() {
            let cells = s.window.rows(grid).flat_map(|(_, cells)| cells);
            for (i, (&h, &sd)) in cells.zip(s.height.iter().zip(&s.sigma)) {
                if h.is_finite() {
                    let j = fill[i];
                    (scan[j], height[j], weight[j], sigma[j]) = (k as u32, h, 1.0 / (sd * sd), sd);
                    fill[i] += 1;
                }
            }
        }
        Self {
            start,
            scan,
            height,
            weight,
            sigma,
        }
    }
}

/// The grid's cells in blocks of [`BLOCK_ROWS`] rows.
fn blocks(grid: &Geometry) -> Vec<Range<usize>> {
    (0..grid.rows)
        .step_by(BLOCK_ROWS)
        .map(|r| r * grid.cols..(r + BLOCK_ROWS).min(grid.rows) * grid.cols)
        .collect()
}

fn plane_at(p: &[f64; 3], x: f64, y: f64) -> f64 {
    p[0] + p[1] * x + p[2] * y
}

/// The weighted median of (value, weight) observations (sorted in place): the value
/// where the cumulative weight passes half, the mean of two where it stops at half
/// exactly; and its standard deviation (1/√w of that one, of the mean of the two).
fn weighted_median(obs: &mut [(f64, f64)]) -> (f64, f64) {
    obs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = obs.iter().map(|o| o.1).sum();
    let mut cum = 0.0;
    for (i, o) in obs.iter().enumerate() {
        cum += o.1;
        if (cum - 0.5 * total).abs() <= 1e-12 * total && i + 1 < obs.len() {
            let next = obs[i + 1];
            return (0.5 * (o.0 + next.0), 0.5 * (1.0 / o.1 + 1.0 / next.1).sqrt());
        }
        if cum > 0.5 * total {
            return (o.0, (1.0 / o.1).sqrt());
        }
    }
    let last = obs[obs.len() - 1];
    (last.0, (1.0 / last.1).sqrt())
}

/// Which observations each cell keeps with `planes` removed (see the module).
fn select(grid: &Geometry, obs: &Observations, planes: &[[f64; 3]], k: f64) -> Vec<bool> {
    let parts: Vec<Vec<bool>> = blocks(grid)
        .into_par_iter()
        .map(|cells| {
            let mut keep = Vec::with_capacity(obs.start[cells.end] - obs.start[cells.start]);
            let mut scratch: Vec<(f64, f64)> = Vec::new();
            for i in cells {
                let (lo, hi) = (obs.start[i], obs.start[i + 1]);
                if hi - lo <= 1 {
                    keep.resize(keep.len() + hi - lo, true);
                    continue;
                }
                let [x, y] = grid.cell_center(i / grid.cols, i % grid.cols);
                let value = |j: usize| obs.height[j] - plane_at(&planes[obs.scan[j] as usize], x, y);
                scratch.clear();
                scratch.extend((lo..hi).map(|j| (value(j), obs.weight[j])));
                let (m, sm) = weighted_median(&mut scratch);
                let first = keep.len();
                // the median is noisy too: the distance's σ is both
                keep.extend((lo..hi).map(|j| (value(j) - m).abs() <= k * obs.sigma[j].hypot(sm)));
                if !keep[first..].iter().any(|&b| b) {
                    keep[first..].fill(true);
                }
            }
            keep
        })
        .collect();
    parts.concat()
}

/// The planes (map frame) that best align the kept observations, in the gauge of
/// `reference` (see the module).
fn align(
    grid: &Geometry,
    obs: &Observations,
    keep: &[bool],
    centres: &[[f64; 2]],
    reference: Option<usize>,
) -> Vec<[f64; 3]> {
    let s = centres.len();
    let n = 3 * s;
    // per cell Σ w (r − r̄)², r = h − θ·φ: the normal equations ΦᵀMΦ θ = ΦᵀM h with
    // M = diag(w) − w wᵀ / Σw (each cell's height eliminated)
    let sums: Vec<(Vec<f64>, Vec<f64>)> = blocks(grid)
        .into_par_iter()
        .map(|cells| {
            let (mut a, mut b) = (vec![0.0; n * n], vec![0.0; n]);
            let mut kept: Vec<(usize, f64, f64, [f64; 3])> = Vec::new();
            for i in cells {
                let [x, y] = grid.cell_center(i / grid.cols, i % grid.cols);
                kept.clear();
                kept.extend((obs.start[i]..obs.start[i + 1]).filter(|&j| keep[j]).map(|j| {
                    let sc = obs.scan[j] as usize;
                    let [cx, cy] = centres[sc];
                    (sc, obs.height[j], obs.weight[j], [1.0, x - cx, y - cy])
                }));
                if kept.len() < 2 {
                    continue;
                }
                let total: f64 = kept.iter().map(|o| o.2).sum();
                let mean = kept.iter().map(|o| o.2 * o.1).sum::<f64>() / total;
                for &(si, hi, wi, fi) in &kept {
                    for (p, f) in fi.iter().enumerate() {
                        b[3 * si + p] += wi * (hi - mean) * f;
                    }
                    for &(sj, _, wj, fj) in &kept {
                        let m = if si == sj { wi } else { 0.0 } - wi * wj / total;
                        for (p, fp) in fi.iter().enumerate() {
                            for (q, fq) in fj.iter().enumerate() {
                                a[(3 * si + p) * n + 3 * sj + q] += m * fp * fq;
                            }
                        }
                    }
                }
            }
            (a, b)
        })
        .collect();
    let (mut a, mut b) = (DMatrix::<f64>::zeros(n, n), DVector::<f64>::zeros(n));
    for (pa, pb) in &sums {
        a += DMatrix::from_row_slice(n, n, pa);
        b += DVector::from_column_slice(pb);
    }
    // which scans overlap: a cell shared makes their blocks' constant term negative
    let mut group: Vec<usize> = (0..s).collect();
    fn root(group: &mut [usize], mut i: usize) -> usize {
        while group[i] != i {
            group[i] = group[group[i]];
            i = group[i];
        }
        i
    }
    for i in 0..s {
        for j in i + 1..s {
            if a[(3 * i, 3 * j)] != 0.0 {
                let (ri, rj) = (root(&mut group, i), root(&mut group, j));
                group[ri] = rj;
            }
        }
    }
    let scale = a.diagonal().amax();
    let mut planes = vec![[0.0; 3]; s];
    if scale > 0.0 {
        // the gauge leaves the system singular: a small ridge makes it solvable and
        // the gauge is then fixed exactly below
        for d in 0..n {
            a[(d, d)] += 1e-9 * scale;
        }
        let theta = match a.clone().cholesky() {
            Some(c) => c.solve(&b),
            None => a.lu().solve(&b).unwrap_or_else(|| DVector::zeros(n)),
        };
        for (k, p) in planes.iter_mut().enumerate() {
            let [cx, cy] = centres[k];
            let (t0, t1, t2) = (theta[3 * k], theta[3 * k + 1], theta[3 * k + 2]);
            *p = [t0 - t1 * cx - t2 * cy, t1, t2];
        }
    }
    let roots: Vec<usize> = (0..s).map(|i| root(&mut group, i)).collect();
    for r in 0..s {
        let members: Vec<usize> = (0..s).filter(|&i| roots[i] == r).collect();
        if members.is_empty() {
            continue;
        }
        let gauge = match reference.filter(|i| members.contains(i)) {
            Some(i) => planes[i],
            None => {
                let mut m = [0.0; 3];
                for &i in &members {
                    for (mk, pk) in m.iter_mut().zip(planes[i]) {
                        *mk += pk / members.len() as f64;
                    }
                }
                m
            }
        };
        for &i in &members {
            for (pk, gk) in planes[i].iter_mut().zip(gauge) {
                *pk -= gk;
            }
        }
    }
    planes
}

/// The scans merged on `grid` (see the module).
pub fn fuse(grid: &Geometry, scans: &[ScanCells], params: &MergeParams) -> Result<Merged> {
    if scans.is_empty() {
        return Err(Error::TooFew {
            name: "scans",
            value: 0,
            min: 1,
        });
    }
    if params.k.is_nan() || params.k <= 0.0 {
        return Err(Error::NotPositive {
            name: "k",
            value: params.k,
        });
    }
    count_within("iterations", params.iterations, 1, MAX_ITERATIONS)?;
    if let Some(r) = params.reference {
        count_within("reference", r, 0, scans.len() - 1)?;
    }
    if scans.len() > u32::MAX as usize {
        return Err(Error::CountOutOfRange {
            name: "scans",
            value: scans.len(),
            min: 1,
            max: u32::MAX as usize,
        });
    }
    for (i, s) in scans.iter().enumerate() {
        let w = s.window;
        if w.r1 > grid.rows || w.c1 > grid.cols {
            return Err(sensing_error(format!(
                "scan {i}'s window rows {}..{}, columns {}..{} is not on the {} x {} grid",
                w.r0, w.r1, w.c0, w.c1, grid.rows, grid.cols
            )));
        }
    }
    let obs = Observations::gather(grid, scans);
    let centres: Vec<[f64; 2]> = scans.iter().map(|s| s.centre(grid)).collect();
    let mut planes = vec![[0.0; 3]; scans.len()];
    let mut keep = vec![true; obs.height.len()];
    if params.align {
        for _ in 0..params.iterations {
            planes = align(grid, &obs, &keep, &centres, params.reference);
            keep = select(grid, &obs, &planes, params.k);
        }
    } else {
        keep = select(grid, &obs, &planes, params.k);
    }
    let parts: Vec<Vec<(f64, u32, f64, f64)>> = blocks(grid)
        .into_par_iter()
        .map(|cells| {
            cells
                .map(|i| {
                    let [x, y] = grid.cell_center(i / grid.cols, i % grid.cols);
                    let used = (obs.start[i]..obs.start[i + 1]).filter(|&j| keep[j]).map(|j| {
                        let v = obs.height[j] - plane_at(&planes[obs.scan[j] as usize], x, y);
                        (v, obs.weight[j])
                    });
                    let (mut sw, mut swv, mut n) = (0.0, 0.0, 0u32);
                    for (v, w) in used.clone() {
                        (sw, swv, n) = (sw + w, swv + w * v, n + 1);
                    }
                    if n == 0 {
                        return (f64::NAN, 0, f64::NAN, f64::NAN);
                    }
                    let fused = swv / sw;
                    let var = used.map(|(v, w)| w * (v - fused) * (v - fused)).sum::<f64>() / sw;
                    (fused, n, var.sqrt(), 1.0 / sw.sqrt())
                })
                .collect()
        })
        .collect();
    let cells = parts.concat();
    Ok(Merged {
        height: cells.iter().map(|c| c.0).collect(),
        count: cells.iter().map(|c| c.1).collect(),
        spread: cells.iter().map(|c| c.2).collect(),
        sigma: cells.iter().map(|c| c.3).collect(),
        planes,
    })
}

/// What one station's camera saw: its points in its frame (OpenCV axes), or a depth
/// image (metres, NaN invalid, row-major) and the camera.
#[derive(Debug, Clone)]
pub enum Seen {
    Points(Vec<[f64; 3]>),
    Depth(Vec<f64>, CameraModel),
}

/// One station's scan: what its camera saw and the camera's pose on the wall.
#[derive(Debug, Clone)]
pub struct Scan {
    pub seen: Seen,
    pub wall_from_camera: Isometry3<f64>,
}

/// [`ingest`] each scan and [`fuse`] them; depth images of one camera share its rays. A
/// scan's errors name it by its index.
pub fn merge(scans: &[Scan], grid: &Geometry, noise: &DepthNoise, params: &MergeParams) -> Result<Merged> {
    let named = |i: usize| {
        move |e: Error| match e {
            Error::Sensing(m) => sensing_error(format!("scan {i}: {m}")),
            other => other,
        }
    };
    // each camera's rays once (most of the work of unprojecting), then the scans in parallel
    let mut rays: Vec<(&CameraModel, Arc<Vec<[f64; 2]>>)> = Vec::new();
    let mut whose = vec![0; scans.len()];
    for (i, scan) in scans.iter().enumerate() {
        if let Seen::Depth(depth, camera) = &scan.seen {
            camera.check_image(depth.len(), "depth image").map_err(named(i))?;
            whose[i] = match rays.iter().position(|(c, _)| *c == camera) {
                Some(k) => k,
                None => {
                    rays.push((camera, camera.rays()));
                    rays.len() - 1
                }
            };
        }
    }
    let cells = scans
        .par_iter()
        .enumerate()
        .map(|(i, scan)| {
            let at = &scan.wall_from_camera;
            match &scan.seen {
                Seen::Points(points) => ingest(points, at, grid, noise),
                Seen::Depth(depth, _) => ingest(
                    &points_on_rays(depth, &rays[whose[i]].1, &Isometry3::identity()),
                    at,
                    grid,
                    noise,
                ),
            }
            .map_err(named(i))
        })
        .collect::<Result<Vec<_>>>()?;
    fuse(grid, &cells, params)
}

#[cfg(test)]
mod tests;
