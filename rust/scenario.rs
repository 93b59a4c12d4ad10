//! Built-in scenarios: coarsely pre-applied plaster like the paper's starting
//! conditions, in two suites of 52 walls ([`Suite`]). 'margin' ([`generate`]): several
//! dollops, a few mm to a few cm high, with rough surfaces, all inside the work area, on
//! a bare surface with a margin around it. 'paper' ([`generate_family`] with
//! [`Family::default`]): hand-applied plaster on a map that is the paper's 0.6 m² work
//! area, its family calibrated to the paper's baseline rows.
//!
//! Everything is drawn from [`crate::rng::Rng`] streams keyed by the seed, so a seed
//! (and each built-in wall) is the same map on every machine and release.

use std::sync::Mutex;

use crate::error::{positive, within, Error, Result};
use crate::fields::Check;
use crate::recent::Recent;
use crate::rng::Rng;
use crate::sim::grid::{ElevationMap, Geometry};

/// Plaster heights saturate smoothly towards this, metres.
const MAX_HEIGHT: f64 = 0.045;

/// Size of the built-in suite (`builtin(0)` … `builtin(51)`), as the paper's 52 runs.
pub const BUILTIN_COUNT: usize = 52;

crate::fields! {
    /// Shape of a generated scene. Defaults: the paper's 1.0 m × 0.6 m work area, a
    /// 0.15 m margin, 3 mm cells.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct ScenarioSpec("") {
        /// Width of the work area, metres.
        work_width: f64 = 1.0, Check::POSITIVE;
        /// Height of the work area, metres.
        work_height: f64 = 0.6, Check::POSITIVE;
        /// Bare margin around the work area, metres.
        margin: f64 = 0.15, Check::NON_NEGATIVE;
        /// Cell size, metres.
        resolution: f64 = 0.003, Check::POSITIVE;
    }
}

/// A generated map and its work area (x0, y0, x1, y1), map origin at (0, 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub map: ElevationMap,
    pub work_area: [f64; 4],
}

/// Smooth noise in [-1, 1]: random values on a square lattice, smoothstep-interpolated.
struct ValueNoise {
    spacing: f64,
    nx: usize,
    values: Vec<f64>,
}

impl ValueNoise {
    fn new(rng: &mut Rng, width: f64, height: f64, spacing: f64) -> Self {
        let nx = (width / spacing).ceil() as usize + 2;
        let ny = (height / spacing).ceil() as usize + 2;
        Self {
            spacing,
            nx,
            values: (0..nx * ny).map(|_| rng.range(-1.0, 1.0)).collect(),
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (gx, gy) = ((x / self.spacing).max(0.0), (y / self.spacing).max(0.0));
        let (i, j) = (gx as usize, gy as usize);
        let ease = |t: f64| t * t * (3.0 - 2.0 * t);
        let (fx, fy) = (ease(gx - i as f64), ease(gy - j as f64));
        let v = |a: usize, b: usize| self.values[b * self.nx + a];
        let bottom = v(i, j) + (v(i + 1, j) - v(i, j)) * fx;
        let top = v(i, j + 1) + (v(i + 1, j + 1) - v(i, j + 1)) * fx;
        bottom + (top - bottom) * fy
    }
}

/// Generates one scene from `seed`.
pub fn generate(spec: &ScenarioSpec, seed: u64) -> Result<Scenario> {
    spec.validate()?;
    let rho = spec.resolution;
    let width = spec.work_width + 2.0 * spec.margin;
    let height = spec.work_height + 2.0 * spec.margin;
    let cols = (width / rho).round().max(1.0) as usize;
    let rows = (height / rho).round().max(1.0) as usize;
    let [x0, y0] = [spec.margin, spec.margin];
    let [x1, y1] = [x0 + spec.work_width, y0 + spec.work_height];
    let mut map = ElevationMap::zeros(rows, cols, rho, [0.0, 0.0])?;

    let mut rng = Rng::keyed(&[0x5CE4_A810, seed]);
    let coarse = ValueNoise::new(&mut rng, width, height, 0.025);
    let fine = ValueNoise::new(&mut rng, width, height, 0.008);
    let mut grain = Rng::keyed(&[0x6AA1_0000, seed]);
    // as many dollops per square metre as the paper's 0.6 m² work area shows (6 to 10)
    let area = spec.work_width * spec.work_height;
    let count = ((rng.range(8.0, 12.999) * area / 0.6).round() as usize).max(1);
    let inset = 0.06f64.min(spec.work_width / 4.0).min(spec.work_height / 4.0);

    let g = *map.geometry();
    let data = map.data_mut();
    for _ in 0..count {
        let cx = rng.range(x0 + inset, x1 - inset);
        let cy = rng.range(y0 + inset, y1 - inset);
        let rx = rng.range(0.05, 0.12);
        let ry = rx * rng.range(0.6, 1.5);
        let theta = rng.range(0.0, std::f64::consts::PI);
        let peak = rng.range(0.005, 0.020);
        let power = rng.range(0.5, 1.2);
        let (sin, cos) = theta.sin_cos();
        let reach = rx.max(ry);
        let Some((r_lo, c_lo)) = g.cell_at((cx - reach).max(x0), (cy - reach).max(y0)) else {
            continue;
        };
        let Some((r_hi, c_hi)) = g.cell_at((cx + reach).min(x1 - 1e-9), (cy + reach).min(y1 - 1e-9)) else {
            continue;
        };
        for r in r_lo..=r_hi {
            for c in c_lo..=c_hi {
                let [x, y] = g.cell_center(r, c);
                let (dx, dy) = (x - cx, y - cy);
                let (a, b) = ((dx * cos + dy * sin) / rx, (-dx * sin + dy * cos) / ry);
                let q = a * a + b * b;
                if q < 1.0 {
                    data[g.index(r, c)] += peak * (1.0 - q).powf(power);
                }
            }
        }
    }
    // rough surfaces: lumpy at 2.5 cm, grainy at 8 mm, only where there is plaster and
    // only inside the work area (the paper starts with all plaster inside it)
    for r in 0..rows {
        for c in 0..cols {
            let [x, y] = g.cell_center(r, c);
            let i = g.index(r, c);
            let inside = (x0..x1).contains(&x) && (y0..y1).contains(&y);
            let z = data[i];
            data[i] = if !inside {
                0.0
            } else if z > 0.0 {
                let rough = z * (1.0 + 0.25 * coarse.at(x, y)) + 0.0008 * fine.at(x, y) * (z / 0.002).min(1.0);
                // overlapping dollops slump rather than tower: soft cap at 4.5 cm
                (MAX_HEIGHT * (rough / MAX_HEIGHT).tanh()).max(0.0)
            } else {
                // bare wall as a depth camera sees it: a fraction of a millimetre of
                // relief and noise around the surface (so no two cells tie exactly)
                0.0004 * fine.at(x, y) + 0.0002 * grain.range(-1.0, 1.0)
            };
        }
    }
    Ok(Scenario {
        map,
        work_area: [x0, y0, x1, y1],
    })
}

/// Built-in wall `index` of `suite` (0 ≤ index < 52): the same map on every machine.
/// The walls made last are kept: an experiment loads its wall for every job, a study
/// for every row.
pub fn builtin(suite: Suite, index: usize) -> Result<Scenario> {
    /// How many walls are kept (a paper wall is 0.5 MB, a margin wall 1 MB).
    const KEPT: usize = 16;
    static MADE: Mutex<Recent<(Suite, usize), Scenario>> = Mutex::new(Recent::new(KEPT));
    let seed = suite.seed(index)?;
    Recent::get(&MADE, (suite, index), || match suite {
        Suite::Margin => generate(&ScenarioSpec::default(), seed),
        Suite::Paper => generate_family(&Family::default(), PAPER_WIDTH, PAPER_HEIGHT, PAPER_RESOLUTION, seed),
    })
}

// ------------------------------------------------------------------ the suites

/// The paper suite's geometry: the map *is* the work area, 0.875 m × 0.686 m = 0.600 m²
/// (the paper's 0.6 m²; its strips travel 13.72 m in 20 full-height sweeps, 0.686 m
/// each), 3 mm cells.
pub const PAPER_WIDTH: f64 = 0.875;
pub const PAPER_HEIGHT: f64 = 0.686;
pub const PAPER_RESOLUTION: f64 = 0.003;

/// The two built-in suites, [`BUILTIN_COUNT`] walls each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suite {
    /// The paper's simulation setting: map = work area, plaster drawn from
    /// [`Family::default`], whose ranges `scripts/calibrate_paper_suite.py` chose so
    /// that the three baselines land on the paper's simulated Table III rows.
    Paper,
    /// A 1.0 m × 0.6 m work area inside a bare 0.15 m margin, as the wall continues on
    /// the robot: sweeps near an edge lay plaster outside the work area, lost to the
    /// metrics. [`generate`] with the default [`ScenarioSpec`].
    Margin,
}

impl Suite {
    /// Every suite; the first is the default (`plastr.scenarios.DEFAULT_SUITE`).
    pub const ALL: [Suite; 2] = [Suite::Paper, Suite::Margin];

    pub fn name(self) -> &'static str {
        match self {
            Suite::Paper => "paper",
            Suite::Margin => "margin",
        }
    }

    /// The generator seed of wall `index`: `builtin(suite, i)` is [`generate`] (margin)
    /// or [`generate_family`] (paper) from this seed.
    pub fn seed(self, index: usize) -> Result<u64> {
        if index >= BUILTIN_COUNT {
            return Err(Error::NoSuchScenario {
                index,
                count: BUILTIN_COUNT,
            });
        }
        let base = match self {
            Suite::Paper => 0xBA9E_0000,
            Suite::Margin => 0xB017_0000,
        };
        Ok(base + index as u64)
    }

    pub fn from_name(name: &str) -> Option<Suite> {
        Suite::ALL.into_iter().find(|s| s.name() == name)
    }
}

// ------------------------------------------------------------------ hand-applied plaster

crate::fields! {
    /// A family of hand-applied plaster: what one wall holds. Every field is a range
    /// `[lo, hi]`, 0 ≤ lo ≤ hi (counts at most [`MAX_ELEMENTS`], fractions, lengths and
    /// heights at most 1 m); each wall draws its own value from each range (uniformly,
    /// counts rounded), so a suite mixes sparse and dense, thin and thick walls. Lengths
    /// in metres. The default is the calibrated paper family
    /// (`scripts/calibrate_paper_suite.py`).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Family("") {
        /// Mean plaster thickness over the wall: how much plaster was applied. All the
        /// elements below are drawn as their ranges say, then scaled together by one factor
        /// so that their mean is this; their heights set the proportions.
        thickness: [f64; 2] = [0.0029, 0.0035], UNIT;
        /// Mean thickness of the rough base coat.
        base: [f64; 2] = [0.001, 0.0023], UNIT;
        /// Fraction of the wall the base coat covers, in irregular patches.
        coverage: [f64; 2] = [0.47, 0.87], UNIT;
        /// Relative thickness variation of the base coat (lumps about 4 cm across).
        lumps: [f64; 2] = [0.2, 0.6], UNIT;
        /// Number of dollops (thrown blobs, elliptical, peaked) per [`FAMILY_AREA`] of wall,
        /// as the other counts: a wall of another size gets them in proportion.
        dollops: [f64; 2] = [14.0, 23.0], COUNT;
        /// Dollop radius.
        dollop_radius: [f64; 2] = [0.052, 0.082], UNIT;
        /// Dollop peak height.
        dollop_height: [f64; 2] = [0.012, 0.032], UNIT;
        /// Number of trowel strokes: straight bands laid by a loaded trowel, thinning
        /// along the stroke, with ridges along both sides.
        strokes: [f64; 2] = [0.0, 4.2], COUNT;
        /// Stroke length.
        stroke_length: [f64; 2] = [0.15, 0.45], UNIT;
        /// Stroke width.
        stroke_width: [f64; 2] = [0.06, 0.14], UNIT;
        /// Stroke height.
        stroke_height: [f64; 2] = [0.002, 0.008], UNIT;
        /// Number of sprayed bands: roughly horizontal or vertical, Gaussian across,
        /// uneven along, crossing the wall.
        bands: [f64; 2] = [0.0, 2.2], COUNT;
        /// Band width.
        band_width: [f64; 2] = [0.05, 0.15], UNIT;
        /// Band height.
        band_height: [f64; 2] = [0.002, 0.008], UNIT;
        /// Amplitude of the fine grain on every plastered cell.
        grain: [f64; 2] = [0.0002, 0.0008], UNIT;
        /// Standard deviation of the depth camera's per-cell noise on the whole map (the
        /// paper's starting conditions are measured maps).
        noise: [f64; 2] = [0.0003, 0.0009], UNIT;
        /// Fraction of cells the camera got badly wrong (flying pixels, filled dropouts).
        outliers: [f64; 2] = [0.0, 0.002], UNIT;
        /// How far off the outliers are, up or down.
        outlier_size: [f64; 2] = [0.002, 0.008], UNIT;
    }
}

/// The check of a family's count ranges and of its other ranges.
const COUNT: Check = Check::Range { max: MAX_ELEMENTS };
const UNIT: Check = Check::Range { max: 1.0 };

/// Largest accepted value of a family's count ranges (a typo guard, not physics).
const MAX_ELEMENTS: f64 = 1000.0;
/// Largest generated wall side, metres (the noise lattices grow with the wall).
const MAX_WALL: f64 = 100.0;

/// One wall's draws: a uniform variate mapped into a family range.
fn draw(rng: &mut Rng, [lo, hi]: [f64; 2]) -> f64 {
    rng.range(lo, hi)
}

/// A count drawn from `range` (per [`FAMILY_AREA`] of wall), for a wall `per_area` times
/// that area: element counts scale with the wall, so a 7.5 m² wall gets 12.5 times the
/// dollops of the paper suite's 0.6 m² (exactly its own counts at that size).
fn count(rng: &mut Rng, range: [f64; 2], per_area: f64) -> usize {
    (draw(rng, range) * per_area).round() as usize
}

/// The wall area a [`Family`]'s counts are per: the paper suite's, m².
pub const FAMILY_AREA: f64 = PAPER_WIDTH * PAPER_HEIGHT;

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Adds `f(x, y)` to every cell of `data` whose centre lies in the box
/// `[x0, x1] × [y0, y1]` (cut to the map).
fn splat(g: &Geometry, data: &mut [f64], [x0, y0, x1, y1]: [f64; 4], f: impl Fn(f64, f64) -> f64) {
    let rho = g.resolution;
    let c_lo = ((x0 / rho - 0.5).ceil().max(0.0)) as usize;
    let r_lo = ((y0 / rho - 0.5).ceil().max(0.0)) as usize;
    let c_hi = ((x1 / rho - 0.5).floor()).min(g.cols as f64 - 1.0);
    let r_hi = ((y1 / rho - 0.5).floor()).min(g.rows as f64 - 1.0);
    if c_hi < 0.0 || r_hi < 0.0 {
        return;
    }
    for r in r_lo..=r_hi as usize {
        for c in c_lo..=c_hi as usize {
            let [x, y] = g.cell_center(r, c);
            data[g.index(r, c)] += f(x, y);
        }
    }
}

/// A hand-applied wall of `family` from `seed`: a `width` × `height` map that is the
/// work area (no cell outside it), cells of `resolution`. Each kind of element draws
/// from its own stream keyed by the seed, so changing one range leaves the others'
/// draws as they were.
pub fn generate_family(family: &Family, width: f64, height: f64, resolution: f64, seed: u64) -> Result<Scenario> {
    family.validate()?;
    positive("work_width", width)?;
    positive("work_height", height)?;
    positive("resolution", resolution)?;
    within("work_width", width, 0.0, MAX_WALL)?;
    within("work_height", height, 0.0, MAX_WALL)?;
    // as many cells as cover the work area; every centre lies inside it
    let cols = (width / resolution).ceil() as usize;
    let rows = (height / resolution).ceil() as usize;
    let mut map = ElevationMap::zeros(rows, cols, resolution, [0.0, 0.0])?;
    let g = *map.geometry();
    let stream = |kind: u64| Rng::keyed(&[0x9A9E_5000, seed, kind]);
    let per_area = width * height / FAMILY_AREA;
    let data = map.data_mut();

    // base coat: patches where a 12 cm-scale noise exceeds the quantile that leaves
    // `coverage` of the wall covered, soft-edged, lumpy inside
    let mut rng = stream(0);
    let (thickness, coverage, lumps) = (
        draw(&mut rng, family.base),
        draw(&mut rng, family.coverage),
        draw(&mut rng, family.lumps),
    );
    let patches = ValueNoise::new(&mut rng, width, height, 0.12);
    let lumpy = ValueNoise::new(&mut rng, width, height, 0.04);
    let field: Vec<f64> = (0..data.len())
        .map(|i| {
            let [x, y] = g.centre_of(i);
            patches.at(x, y)
        })
        .collect();
    let mut sorted = field.clone();
    sorted.sort_by(f64::total_cmp);
    let k = ((1.0 - coverage) * sorted.len() as f64).floor() as usize;
    let threshold = if coverage <= 0.0 {
        f64::INFINITY
    } else {
        sorted[k.min(sorted.len() - 1)]
    };
    for (i, z) in data.iter_mut().enumerate() {
        let [x, y] = g.centre_of(i);
        let edge = smoothstep((field[i] - threshold) / 0.15 + 0.5);
        *z += thickness * edge * (1.0 + lumps * lumpy.at(x, y)).max(0.0);
    }

    // dollops: elliptical, peaked, centres anywhere on the wall
    let mut rng = stream(1);
    for _ in 0..count(&mut rng, family.dollops, per_area) {
        let (cx, cy) = (rng.range(0.0, width), rng.range(0.0, height));
        let rx = draw(&mut rng, family.dollop_radius);
        let ry = rx * rng.range(0.6, 1.5);
        let peak = draw(&mut rng, family.dollop_height);
        let power = rng.range(0.5, 1.2);
        let (sin, cos) = rng.range(0.0, std::f64::consts::PI).sin_cos();
        let reach = rx.max(ry);
        splat(&g, data, [cx - reach, cy - reach, cx + reach, cy + reach], |x, y| {
            let (dx, dy) = (x - cx, y - cy);
            let (a, b) = ((dx * cos + dy * sin) / rx, (-dx * sin + dy * cos) / ry);
            let q = a * a + b * b;
            if q < 1.0 {
                peak * (1.0 - q).powf(power)
            } else {
                0.0
            }
        });
    }

    // trowel strokes: thick where the loaded trowel set down, thinning along the
    // stroke, ridges along both sides, soft ends
    let mut rng = stream(2);
    for _ in 0..count(&mut rng, family.strokes, per_area) {
        let (sx, sy) = (rng.range(0.0, width), rng.range(0.0, height));
        let (length, w, h) = (
            draw(&mut rng, family.stroke_length),
            draw(&mut rng, family.stroke_width),
            draw(&mut rng, family.stroke_height),
        );
        let (sin, cos) = rng.range(0.0, std::f64::consts::TAU).sin_cos();
        let reach = length + w;
        splat(&g, data, [sx - reach, sy - reach, sx + reach, sy + reach], |x, y| {
            let (dx, dy) = (x - sx, y - sy);
            let (s, t) = (dx * cos + dy * sin, (-dx * sin + dy * cos).abs());
            if !(0.0..=length).contains(&s) || t > w / 2.0 {
                return 0.0;
            }
            let across = 0.7 + 0.8 * (2.0 * t / w).powi(6);
            let ends = smoothstep(s / 0.02) * smoothstep((length - s) / 0.02) * smoothstep((w / 2.0 - t) / 0.006);
            h * (1.0 - 0.6 * s / length) * across * ends
        });
    }

    // sprayed bands: a straight band across the wall, within 20° of horizontal or
    // vertical, Gaussian across (σ = width / 4), uneven along
    let mut rng = stream(3);
    for _ in 0..count(&mut rng, family.bands, per_area) {
        let (px, py) = (rng.range(0.0, width), rng.range(0.0, height));
        let (w, h) = (draw(&mut rng, family.band_width), draw(&mut rng, family.band_height));
        let tilt = rng.range(-20f64, 20.0).to_radians()
            + if rng.uniform() < 0.5 {
                0.0
            } else {
                std::f64::consts::FRAC_PI_2
            };
        let (sin, cos) = tilt.sin_cos();
        let uneven = ValueNoise::new(&mut rng, width, height, 0.05);
        let sigma = w / 4.0;
        splat(&g, data, [0.0, 0.0, width, height], |x, y| {
            let t = -(x - px) * sin + (y - py) * cos;
            if t.abs() > 3.0 * sigma {
                return 0.0;
            }
            h * (-0.5 * (t / sigma).powi(2)).exp() * (1.0 + 0.4 * uneven.at(x, y))
        });
    }

    // as much plaster as was applied
    let mut rng = stream(7);
    let thickness = draw(&mut rng, family.thickness);
    let applied = data.iter().sum::<f64>() / data.len() as f64;
    if applied > 0.0 {
        data.iter_mut().for_each(|z| *z *= thickness / applied);
    }

    // rough surfaces, as in the margin suite: lumpy at 2.5 cm, grainy at 8 mm, only
    // where there is plaster; then the whole map as a depth camera measures it
    let mut rng = stream(4);
    let (grain, noise) = (draw(&mut rng, family.grain), draw(&mut rng, family.noise));
    let coarse = ValueNoise::new(&mut rng, width, height, 0.025);
    let fine = ValueNoise::new(&mut rng, width, height, 0.008);
    let mut camera = stream(5);
    for (i, z) in data.iter_mut().enumerate() {
        let [x, y] = g.centre_of(i);
        let surface = if *z > 0.0 {
            let rough = *z * (1.0 + 0.25 * coarse.at(x, y)) + grain * fine.at(x, y) * (*z / 0.002).min(1.0);
            (MAX_HEIGHT * (rough / MAX_HEIGHT).tanh()).max(0.0)
        } else {
            0.0004 * fine.at(x, y)
        };
        *z = surface + noise * camera.normal();
    }
    let mut rng = stream(6);
    let spikes = (draw(&mut rng, family.outliers) * data.len() as f64).round() as usize;
    let [lo, hi] = family.outlier_size;
    for _ in 0..spikes {
        let i = ((rng.uniform() * data.len() as f64) as usize).min(data.len() - 1);
        let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        data[i] = (data[i] + sign * rng.range(lo, hi)).max(-MAX_HEIGHT);
    }
    Ok(Scenario {
        map,
        work_area: [0.0, 0.0, width, height],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::{Table, Value};
    use crate::sim::grid::WorkArea;

    #[test]
    fn builtin_scenarios_look_like_pre_applied_plaster() {
        for i in [0, 17, 51] {
            let s = builtin(Suite::Margin, i).unwrap();
            let m = &s.map;
            assert_eq!((m.rows(), m.cols()), (300, 433));
            let w = WorkArea::new(m.geometry(), s.work_area).unwrap();
            let total = m.volume();
            // all plaster inside the work area: the margin is bare
            assert!((m.volume_in(&w.cells) - total).abs() < 1e-12 * total.max(1.0));
            assert!((0..m.rows()).all(|r| (0..m.cols()).all(|c| w.cells.contains(r, c) || m.get(r, c) == Some(0.0))));
            let peak = m.data().iter().cloned().fold(0.0, f64::max);
            assert!((0.004..0.045).contains(&peak), "peak {peak}");
            let covered = m.data().iter().filter(|&&z| z > 0.001).count() as f64 / w.cells.count() as f64;
            assert!((0.15..0.95).contains(&covered), "covered {covered}");
            // bare wall carries at most 0.6 mm of relief and noise, as a measured map would
            assert!(m.data().iter().all(|z| z.is_finite() && *z >= -0.0006));
        }
        assert_eq!(builtin(Suite::Margin, 3).unwrap(), builtin(Suite::Margin, 3).unwrap());
        assert_ne!(
            builtin(Suite::Margin, 3).unwrap().map,
            builtin(Suite::Margin, 4).unwrap().map
        );
        assert!(builtin(Suite::Margin, 52).is_err());
    }

    #[test]
    fn paper_walls_are_the_work_area() {
        assert_eq!(Suite::ALL.map(Suite::name), ["paper", "margin"]);
        for i in [0, 25, 51] {
            let s = builtin(Suite::Paper, i).unwrap();
            let m = &s.map;
            assert_eq!((m.rows(), m.cols()), (229, 292));
            assert_eq!(s.work_area, [0.0, 0.0, PAPER_WIDTH, PAPER_HEIGHT]);
            let w = WorkArea::new(m.geometry(), s.work_area).unwrap();
            assert_eq!(w.cells.count(), m.rows() * m.cols(), "every cell is in the work area");
            assert!((PAPER_WIDTH * PAPER_HEIGHT - 0.6).abs() < 3e-4);
            assert!(m.data().iter().all(|z| z.is_finite() && z.abs() <= MAX_HEIGHT));
            assert!(m.volume() > 0.0);
        }
        assert_eq!(builtin(Suite::Paper, 9).unwrap(), builtin(Suite::Paper, 9).unwrap());
        assert_ne!(
            builtin(Suite::Paper, 9).unwrap().map,
            builtin(Suite::Margin, 9).unwrap().map
        );
        assert!(matches!(
            builtin(Suite::Paper, 52),
            Err(Error::NoSuchScenario { index: 52, count: 52 })
        ));
        assert_eq!(Suite::from_name("margin"), Some(Suite::Margin));
        assert_eq!(Suite::from_name("builtin"), None);
    }

    #[test]
    fn each_element_kind_draws_from_its_own_stream() {
        // no plaster but the dollops: a wall of dollops alone, noise-free
        let none = [0.0, 0.0];
        let dollops_only = Family {
            thickness: [0.002, 0.002],
            base: none,
            strokes: none,
            bands: none,
            grain: none,
            noise: none,
            outliers: none,
            ..Family::default()
        };
        let a = generate_family(&dollops_only, 0.5, 0.4, 0.004, 7).unwrap();
        // more bands leaves every dollop where it was: the difference is the bands alone
        let b = generate_family(
            &Family {
                bands: [2.0, 2.0],
                ..dollops_only
            },
            0.5,
            0.4,
            0.004,
            7,
        )
        .unwrap();
        // (scaled to the same thickness: b's dollops are a's, all by one factor < 1)
        let ratios: Vec<f64> = a
            .map
            .data()
            .iter()
            .zip(b.map.data())
            .filter(|(x, y)| **x > 0.001 && **y == 0.0)
            .map(|(x, y)| y / x)
            .collect();
        assert!(ratios.is_empty());
        let grew = a
            .map
            .data()
            .iter()
            .zip(b.map.data())
            .filter(|(x, y)| **x <= 0.0 && **y > 0.0)
            .count();
        assert!(grew > 100, "the bands add plaster where there was none ({grew} cells)");
        for m in [&a.map, &b.map] {
            let mean = m.volume() / (m.rows() * m.cols()) as f64 / m.geometry().cell_area();
            assert!((mean - 0.002).abs() < 2e-4, "mean thickness {mean}");
        }
        // an empty family is a bare wall seen by the camera: sub-millimetre relief
        let bare = Family {
            dollops: none,
            dollop_height: none,
            ..dollops_only
        };
        let c = generate_family(&bare, 0.5, 0.4, 0.004, 7).unwrap();
        assert!(c.map.data().iter().all(|z| z.abs() <= 0.0004 + 1e-12));
        assert_eq!((c.map.rows(), c.map.cols()), (100, 125));
    }

    #[test]
    fn bad_families_and_sizes_name_the_value() {
        let cases: [(Family, &str); 4] = [
            (
                Family {
                    base: [0.002, 0.001],
                    ..Family::default()
                },
                "base",
            ),
            (
                Family {
                    coverage: [0.5, 1.5],
                    ..Family::default()
                },
                "coverage",
            ),
            (
                Family {
                    dollops: [-1.0, 3.0],
                    ..Family::default()
                },
                "dollops",
            ),
            (
                Family {
                    noise: [0.0, f64::NAN],
                    ..Family::default()
                },
                "noise",
            ),
        ];
        for (family, name) in cases {
            let msg = generate_family(&family, 0.5, 0.5, 0.003, 1).unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
        let d = Family::default();
        for (w, h, r, name) in [
            (0.0, 0.5, 0.003, "work_width"),
            (0.5, 1e3, 0.003, "work_height"),
            (0.5, 0.5, -1.0, "resolution"),
        ] {
            let msg = generate_family(&d, w, h, r, 1).unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
        assert!(
            generate_family(&d, 50.0, 50.0, 1e-5, 1).is_err(),
            "2.5e13 cells are refused before allocating"
        );
        let mut f = Family::default();
        assert_eq!(f.set("bands", Value::Range([1.0, 2.0])), Ok(()));
        assert_eq!(f.bands, [1.0, 2.0]);
        assert_eq!(f.set("band", Value::Range([1.0, 2.0])), Err(false));
        assert_eq!(Family::FIELDS.len(), 18);
    }
}
