//! Built-in scenarios: coarsely pre-applied plaster like the paper's starting
//! conditions — several dollops, a few mm to a few cm high, with rough surfaces, all
//! inside the work area, on a bare surface with a margin around it.
//!
//! Everything is drawn from [`crate::rng::Rng`] streams keyed by the seed, so a seed
//! (and each of the 52 built-in scenarios) is the same map on every machine and release.

use crate::error::{positive, Error, Result};
use crate::grid::ElevationMap;
use crate::rng::Rng;

/// Plaster heights saturate smoothly towards this, metres.
const MAX_HEIGHT: f64 = 0.045;

/// Size of the built-in suite (`builtin(0)` … `builtin(51)`), as the paper's 52 runs.
pub const BUILTIN_COUNT: usize = 52;

/// Shape of a generated scene. Defaults: the paper's 1.0 m × 0.6 m work area, a 0.15 m
/// margin, 3 mm cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenarioSpec {
    pub work_width: f64,
    pub work_height: f64,
    pub margin: f64,
    pub resolution: f64,
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        Self { work_width: 1.0, work_height: 0.6, margin: 0.15, resolution: 0.003 }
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
        Self { spacing, nx, values: (0..nx * ny).map(|_| rng.range(-1.0, 1.0)).collect() }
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
    positive("work_width", spec.work_width)?;
    positive("work_height", spec.work_height)?;
    positive("resolution", spec.resolution)?;
    if !(spec.margin.is_finite() && spec.margin >= 0.0) {
        return Err(Error::OutOfRange { name: "margin", value: spec.margin, min: 0.0, max: f64::INFINITY });
    }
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
        let Some((r_lo, c_lo)) = g.cell_at((cx - reach).max(x0), (cy - reach).max(y0)) else { continue };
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
    Ok(Scenario { map, work_area: [x0, y0, x1, y1] })
}

/// Built-in scenario `index` of the fixed suite (0 ≤ index < 52), default spec.
pub fn builtin(index: usize) -> Result<Scenario> {
    if index >= BUILTIN_COUNT {
        return Err(Error::NoSuchScenario { index, count: BUILTIN_COUNT });
    }
    generate(&ScenarioSpec::default(), 0xB017_0000 + index as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::WorkArea;

    #[test]
    fn builtin_scenarios_look_like_pre_applied_plaster() {
        for i in [0, 17, 51] {
            let s = builtin(i).unwrap();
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
        assert_eq!(builtin(3).unwrap(), builtin(3).unwrap());
        assert_ne!(builtin(3).unwrap().map, builtin(4).unwrap().map);
        assert!(builtin(52).is_err());
    }
}
