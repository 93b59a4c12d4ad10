//! A simulated real world: the simulator with parameters the planner does not know (its
//! own trowel, so other thresholds; lateral edge spill, the [`Model`]'s) plus effects no
//! model of the planner's holds, applied to the cells each sweep changed:
//!
//! - **failed adhesion**: each cell filled from the buffer fails to hold with
//!   probability `adhesion_failure`; its fill falls off the wall and is lost;
//! - **residue**: the blade rides up on thick plaster: a scraped cell keeps `residue`
//!   of its excess over the plane (taken back from the buffer, no more than it holds);
//! - **smear**: deposition is gradual, not the model's all-or-nothing threshold: a
//!   cell under the blade that stayed below its plane gets `smear` of its deficit from
//!   the buffer (from each bin in proportion, no more than it holds);
//! - **finish**: a cell the blade worked (scraped or filled) is not left exactly flat:
//!   it ends `roughness`·N(0, 1) metres off the blade's plane, the plaster going to or
//!   coming from the buffer (no more than it holds), as trowel marks and plaster that
//!   tears or drags under the blade.
//!
//! And what the paper's real wall did beyond one stroke (sections IV-D and V), which
//! the one-step gap of Table I cannot show but whole episodes do:
//!
//! - **edge failure**: fills fail more near the work area's border ("distributing
//!   material to the edges of the work area has been observed to be challenging in all
//!   experiments ... insufficient adhesion"): a fill's failure probability rises by
//!   `edge_failure` of what adhesion leaves, linearly from [`EDGE_BAND`] inside the
//!   border to all of it at the border;
//! - **lift-off**: where a sweep ends the trowel lifts off, and `lift_off` of each bin's
//!   load falls from the blade onto the strip of cells the load sat on (the trowel's `b`
//!   ahead of the trailing edge, the bin's width): a ridge where the sweep ends on the
//!   wall, lost where that strip lies off the map ("partly due to pushing the plaster
//!   outside the work area": a sweep that ends at the border loses it);
//! - **lift-off loss**: of what falls at lift-off onto the wall, `lift_off_lost` does
//!   not stick and drops off it, lost ("all methods lose more material ... partly due
//!   to pushing the plaster outside the work area. Still, it also indicates that the
//!   accumulation and deposition processes are more complex": the real random row,
//!   whose sweeps mostly end inside, lost 23 % where the simulator's lost 15 %);
//! - **burrs**: "even in areas that are measured flat ... micro-imperfections like
//!   burrs can appear": each cell has a fixed offset, `burr`·N(0, 1) drawn once from
//!   the seed, that every pass working it leaves (from or to the buffer, as the
//!   finish), so no later pass removes it;
//! - **camera tilt**: the camera's extrinsic calibration is off: the world renders
//!   from the camera's pose turned by `camera_tilt` about an axis in its image plane
//!   (its direction drawn from the seed), while the planner ingests with the nominal
//!   pose; a systematic error that two frames share, so Table I's noise row (the
//!   difference of two) does not see it, and no pass can remove it.
//!
//! Volume is still accounted for: grid + buffer + spilled + lost is constant.

use crate::error::{Error, Result};
use crate::fields::Check;
use crate::rng::Rng;
use crate::sensing::{self, CameraModel, DepthNoise};
use crate::sim::scene::Scene;
use crate::sim::{CellObserver, Model, Simulator, SweepResult};
use nalgebra::Isometry3;

crate::fields! {
    /// The world's effects beyond the planner's model (the module docs say what each
    /// does); the default is the 0.2.0 vertical wall of [`WorldParams::for_surface`]
    /// (`vertical-table-i`), the whole-episode effects none.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct WorldParams("") {
        /// Fraction of the plaster scraped within a bin of the trowel's edges that escapes
        /// sideways.
        edge_spill: f64 = 0.25, Check::FRACTION;
        /// Probability that a cell filled from the buffer does not hold.
        adhesion_failure: f64 = 0.35, Check::FRACTION;
        /// Fraction of a scraped cell's excess the blade leaves on the wall.
        residue: f64 = 0.35, Check::FRACTION;
        /// Fraction of a swept cell's deficit smeared into it when the model would not fill it.
        smear: f64 = 0.25, Check::FRACTION;
        /// Standard deviation of the finish a worked cell is left with, metres.
        roughness: f64 = 0.0009, Check::Within { min: 0.0, max: MAX_ROUGHNESS };
        /// Extra failure of fills at the work area's border, as a fraction of the fills
        /// adhesion leaves, falling linearly to none at [`EDGE_BAND`] inside it.
        edge_failure: f64 = 0.0, Check::FRACTION;
        /// Fraction of each bin's load that falls off where a sweep ends: onto the wall
        /// under it, lost where that is off the map.
        lift_off: f64 = 0.0, Check::FRACTION;
        /// Fraction of what falls at lift-off onto the wall that drops off it, lost.
        lift_off_lost: f64 = 0.0, Check::FRACTION;
        /// Standard deviation of each cell's fixed offset from the blade's plane that
        /// every pass leaves (burrs), metres.
        burr: f64 = 0.0, Check::Within { min: 0.0, max: MAX_ROUGHNESS };
        /// Angle the camera's true pose is turned from the nominal one the planner
        /// ingests with, radians.
        camera_tilt: f64 = 0.0, Check::Within { min: 0.0, max: MAX_CAMERA_TILT };
        /// Seed of the world's random effects and camera noise.
        seed: u64 = 0, Check::Any;
    }
}

/// The surfaces the world is set up for: each has the preset of
/// [`WorldParams::for_surface`], fitted to the paper's real Table III (whole episodes,
/// docs/results.md) with its Table I (one stroke) kept.
pub const SURFACES: [&str; 2] = ["vertical", "horizontal"];

/// Every preset's name: the surfaces' (the default worlds), and each surface's preset of
/// 0.2.0, fitted to Table I alone (`vertical-table-i`, `horizontal-table-i`: the default
/// worlds then, whose whole episodes ended far kinder than the paper's).
pub const PRESETS: [&str; 4] = ["vertical", "horizontal", "vertical-table-i", "horizontal-table-i"];

impl WorldParams {
    /// The effects of a preset of [`PRESETS`], none of them derived from physics.
    ///
    /// The Table-I presets (0.2.0): each surface's one-step gap (`plastr.calibration.accuracy`
    /// with the nominal model, 6 margin walls × 10 strips sweeps) matches its row of the
    /// paper's Table I: on the vertical wall the blade leaves more residue and smears
    /// more (errors both ways, mean +0.08 mm); on the horizontal one more fills fail to
    /// hold (the paper's +0.37 mm mean).
    ///
    /// The surfaces' presets (the defaults): the Table-I presets with the whole-episode
    /// effects and the transient ones rescaled, fitted by `scripts/fit_real_world.py` to
    /// the paper's real random and strips rows, pooled over both surfaces, with each
    /// surface's Table I kept within 15 % (docs/results.md, "The paper's real wall"):
    /// one value of each whole-episode effect for both surfaces, but the camera's tilt,
    /// since each surface had its own camera set-up.
    pub fn for_surface(surface: &str) -> Result<Self> {
        let vertical_table_i = Self::default();
        let horizontal_table_i = Self {
            residue: 0.15,
            smear: 0.0,
            adhesion_failure: 0.45,
            roughness: 0.0008,
            ..vertical_table_i
        };
        // scripts/fit_real_world.py, seed 0, 48 worlds scored (docs/results.md): the
        // whole-episode effects are one for both surfaces but the camera's tilt, the
        // transient ones the Table-I presets' × 0.78 (vertical) and × 0.387 (horizontal)
        let whole_episode = Self {
            edge_failure: 0.359,
            lift_off: 0.534,
            lift_off_lost: 0.459,
            burr: 0.00116,
            ..vertical_table_i
        };
        match surface {
            "vertical" => Ok(Self {
                adhesion_failure: 0.27299999999999996,
                residue: 0.27299999999999996,
                smear: 0.195,
                camera_tilt: 0.0071,
                ..whole_episode
            }),
            "horizontal" => Ok(Self {
                adhesion_failure: 0.17415,
                residue: 0.05805,
                smear: 0.0,
                roughness: 0.0008,
                camera_tilt: 0.00592,
                ..whole_episode
            }),
            "vertical-table-i" => Ok(vertical_table_i),
            "horizontal-table-i" => Ok(horizontal_table_i),
            _ => Err(Error::Unknown {
                what: "surface",
                name: surface.to_string(),
                known: PRESETS.join(", "),
            }),
        }
    }
}

/// Largest finish roughness (and burr) accepted, metres: beyond it the "wall" is gravel.
pub const MAX_ROUGHNESS: f64 = 0.05;

/// Largest camera tilt accepted, radians (about 3°: a calibration that far off would
/// be seen by eye).
pub const MAX_CAMERA_TILT: f64 = 0.05;

/// How far in from the work area's border the edge effects reach, metres: the
/// unfilled margins of the paper's Fig. 6 are a few centimetres wide.
pub const EDGE_BAND: f64 = 0.05;

/// Key of the camera's noise streams, apart from the sweeps' (seed, sweep count).
const SENSE_STREAM: u64 = u64::MAX;
/// Keys of the streams the burrs and the camera's tilt are drawn from, once per world.
const BURR_STREAM: u64 = u64::MAX - 1;
const TILT_STREAM: u64 = u64::MAX - 2;
/// Key of the operator's top-ups' streams (one per top-up, counted).
const TOP_UP_STREAM: u64 = u64::MAX - 3;

/// The edge effects' weight at a point `inside` metres within the border (negative:
/// outside it): 1 at and beyond the border, falling linearly to 0 at [`EDGE_BAND`].
fn edge_weight(inside: f64) -> f64 {
    (1.0 - inside / EDGE_BAND).clamp(0.0, 1.0)
}

/// How far `p` lies inside `bounds` (x0, y0, x1, y1), metres; negative outside.
fn inside(bounds: &[f64; 4], p: [f64; 2]) -> f64 {
    let [x0, y0, x1, y1] = *bounds;
    (p[0] - x0).min(x1 - p[0]).min(p[1] - y0).min(y1 - p[1])
}

#[derive(Default)]
struct Changes(Vec<(usize, f64, f64)>);

impl CellObserver for Changes {
    fn changed(&mut self, index: usize, old: f64, new: f64) {
        self.0.push((index, old, new));
    }
}

#[derive(Debug, Clone)]
pub struct World {
    sim: Simulator,
    params: WorldParams,
    /// Volume that fell off the wall (failed adhesion), m³.
    lost: f64,
    /// Depth frames rendered so far: each gets its own noise stream.
    frames: u64,
    /// Each cell's burr, metres (empty without burrs).
    burrs: Vec<f64>,
    /// Top-ups so far: each draws from its own stream.
    top_ups: u64,
    /// The camera's true pose from the nominal one (identity without tilt).
    tilt: Option<nalgebra::UnitQuaternion<f64>>,
}

impl World {
    /// `scene` carries the world's own trowel.
    pub fn new(scene: &Scene, params: WorldParams) -> Result<Self> {
        params.validate()?;
        let model = Model {
            edge_spill: params.edge_spill,
            ..Model::default()
        };
        let cells = scene.map.data().len();
        let burrs = if params.burr > 0.0 {
            let mut rng = Rng::keyed(&[params.seed, BURR_STREAM]);
            (0..cells).map(|_| params.burr * rng.normal()).collect()
        } else {
            Vec::new()
        };
        let tilt = (params.camera_tilt > 0.0).then(|| {
            let phi = Rng::keyed(&[params.seed, TILT_STREAM]).range(0.0, std::f64::consts::TAU);
            let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(phi.cos(), phi.sin(), 0.0));
            nalgebra::UnitQuaternion::from_axis_angle(&axis, params.camera_tilt)
        });
        Ok(Self {
            sim: Simulator::with_model(scene, scene.map.resolution(), model)?,
            params,
            lost: 0.0,
            frames: 0,
            burrs,
            top_ups: 0,
            tilt,
        })
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    pub fn lost(&self) -> f64 {
        self.lost
    }

    /// An operator adds `volume` m³ on the cells of `mask` below the target, each cell's
    /// share off by [`crate::sim::TOP_UP_SPREAD`] (`Simulator::top_up`), as the world
    /// draws it. Returns the volume added.
    pub fn top_up(&mut self, mask: &[bool], volume: f64) -> Result<f64> {
        let mut rng = Rng::keyed(&[self.params.seed, TOP_UP_STREAM, self.top_ups]);
        let added = self.sim.top_up(mask, volume, crate::sim::TOP_UP_SPREAD, &mut rng)?;
        self.top_ups += 1;
        Ok(added)
    }

    /// Empties the blade into the bucket (`Simulator::empty_blade`): its load, m³.
    pub fn empty_blade(&mut self) -> f64 {
        self.sim.empty_blade()
    }

    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// A depth frame of the wall as it is now (metres, NaN invalid), as
    /// [`sensing::render_depth`] with `noise`, its seed drawn from the stream of
    /// (seed, frame number): every frame has fresh noise, the same for the same seed.
    /// The frame is seen from `surface_from_camera` turned by the camera's tilt (the
    /// pose the caller knows is the nominal one).
    pub fn render_depth(
        &mut self,
        camera: &CameraModel,
        surface_from_camera: &Isometry3<f64>,
        noise: DepthNoise,
    ) -> Result<Vec<f64>> {
        let seed = Rng::keyed(&[self.params.seed, SENSE_STREAM, self.frames]).next_u64();
        let true_pose = match self.tilt {
            Some(t) => surface_from_camera * Isometry3::from_parts(nalgebra::Translation3::identity(), t),
            None => *surface_from_camera,
        };
        let depth = sensing::render_depth(camera, &true_pose, self.sim.map(), &DepthNoise { seed, ..noise })?;
        self.frames += 1;
        Ok(depth)
    }

    /// The error the camera's tilt puts on every map ingested with the nominal pose
    /// `surface_from_camera`: measured minus true, exactly a plane. A point P of the wall
    /// is seen at C + R (P − C), C the camera's centre and R the nominal rotation times
    /// the tilt's inverse times the nominal's inverse, so the bare wall (z = 0) is seen as
    /// the plane through C − R C with normal R e_z (on plaster a few mm thick the offset
    /// differs by under a nanometre). Known exactly: zero covariance. It does not depend
    /// on the camera's intrinsics: the frames are rendered and ingested with the same.
    pub fn camera_error(&self, surface_from_camera: &Isometry3<f64>) -> Result<sensing::camera_error::CameraPlane> {
        let Some(t) = self.tilt else {
            return Ok(sensing::camera_error::CameraPlane::ZERO);
        };
        let q = surface_from_camera.rotation;
        let r = q * t.inverse() * q.inverse();
        let c = surface_from_camera.translation.vector;
        let at = c - r * c;
        let n = r * nalgebra::Vector3::z();
        let (sx, sy) = (-n.x / n.z, -n.y / n.z);
        sensing::camera_error::CameraPlane::new(at.z - sx * at.x - sy * at.y, sx, sy, [[0.0; 3]; 3])
    }

    pub fn sweep(&mut self, start: [f64; 2], goal: [f64; 2]) -> Result<SweepResult> {
        // the blade's cells: the edge spill lands outside them
        let footprint = self.sim.footprint(start, goal)?;
        let mut changes = Changes::default();
        let result = self.sim.sweep_observed(start, goal, &mut changes)?;
        let count = self.sim.sweep_count();
        let p = self.params;
        let area = self.sim.map().geometry().cell_area();
        let mut rng = Rng::keyed(&[p.seed, count]);
        let geometry = *self.sim.map().geometry();
        // the wall's border (a station's plaster that leaves it for the next one is not lost)
        let bounds = self.sim.wall_area().bounds;
        // every effect changes cells through the simulator, which pays for it from the
        // buffer and keeps track of the cells off the plane
        if p.smear > 0.0 {
            let h = self.sim.target_height();
            let mut changed = vec![false; footprint.len()];
            for &(i, _, _) in &changes.0 {
                changed[i] = true;
            }
            for (i, _) in footprint.iter().enumerate().filter(|(i, &f)| f && !changed[*i]) {
                self.sim.edit_cell(i, |e, held| {
                    let v = (p.smear * (h - e) * area).min(held);
                    if v > 0.0 {
                        (e + v / area, v)
                    } else {
                        (e, 0.0)
                    }
                })?;
            }
        }
        let failure = |i: usize| {
            if p.edge_failure > 0.0 {
                let w = edge_weight(inside(&bounds, geometry.centre_of(i)));
                p.adhesion_failure + (1.0 - p.adhesion_failure) * p.edge_failure * w
            } else {
                p.adhesion_failure
            }
        };
        let fails = p.adhesion_failure > 0.0 || p.edge_failure > 0.0;
        for &(i, old, new) in &changes.0 {
            if !footprint[i] {
                continue;
            }
            if new < old && p.residue > 0.0 {
                self.sim.edit_cell(i, |e, held| {
                    let v = (p.residue * (old - new) * area).min(held);
                    if v > 0.0 {
                        (new + v / area, v)
                    } else {
                        (e, 0.0)
                    }
                })?;
            }
            if new > old && fails && rng.uniform() < failure(i) {
                self.lost += (new - old) * area;
                self.sim.edit_cell(i, |_, _| (old, 0.0))?;
            } else if p.roughness > 0.0 || !self.burrs.is_empty() {
                // a cell left high takes plaster from the buffer, one left low gives it;
                // no more than the buffer holds, no lower than the bare wall
                let finish = if p.roughness > 0.0 {
                    p.roughness * rng.normal()
                } else {
                    0.0
                };
                let off = if self.burrs.is_empty() {
                    finish
                } else {
                    self.burrs[i] + finish
                };
                self.sim.edit_cell(i, |e, held| {
                    let dz = off.min(held / area).max(-e.max(0.0));
                    (e + dz, dz * area)
                })?;
            }
        }
        if p.lift_off > 0.0 {
            self.lift_off(start, goal)?;
        }
        Ok(result)
    }

    /// `lift_off` of each bin's load falls where the sweep from `start` ends at `goal`:
    /// evenly onto the cells whose centres lie in the bin's strip of the zone the load
    /// sat on (`b` ahead of the trailing edge), the part of the strip off the map lost.
    fn lift_off(&mut self, start: [f64; 2], goal: [f64; 2]) -> Result<()> {
        let (dx, dy) = (goal[0] - start[0], goal[1] - start[1]);
        let len = dx.hypot(dy);
        if len <= 0.0 {
            return Ok(());
        }
        let (u, n) = ([dx / len, dy / len], [-dy / len, dx / len]);
        let t = *self.sim.trowel();
        let g = *self.sim.map().geometry();
        let (half, bw, depth) = (t.width / 2.0, t.bin_width(), t.b);
        let at = |s: f64, l: f64| [goal[0] + s * u[0] + l * n[0], goal[1] + s * u[1] + l * n[1]];
        // the cells whose centres lie in each bin's strip of the zone
        let mut strips = vec![Vec::new(); t.bins];
        let corners = [at(0.0, -half), at(0.0, half), at(depth, -half), at(depth, half)];
        let (lo, hi) = corners
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), c| {
                ([lo[0].min(c[0]), lo[1].min(c[1])], [hi[0].max(c[0]), hi[1].max(c[1])])
            });
        let span = |lo: f64, hi: f64, o: f64, count: usize| {
            let first = ((lo - o) / g.resolution - 0.5).ceil().max(0.0) as usize;
            let last = (((hi - o) / g.resolution - 0.5).floor() + 1.0).clamp(0.0, count as f64) as usize;
            first..last.max(first)
        };
        for r in span(lo[1], hi[1], g.origin[1], g.rows) {
            for c in span(lo[0], hi[0], g.origin[0], g.cols) {
                let p = g.cell_center(r, c);
                let d = [p[0] - goal[0], p[1] - goal[1]];
                let (s, l) = (d[0] * u[0] + d[1] * u[1], d[0] * n[0] + d[1] * n[1]);
                if (0.0..depth).contains(&s) && (-half..half).contains(&l) {
                    let k = (((l + half) / bw) as usize).min(t.bins - 1);
                    strips[k].push(g.index(r, c));
                }
            }
        }
        // the share of each strip over the map, from a lattice of points in it
        const LATTICE: usize = 8;
        let [ex0, ey0, ex1, ey1] = g.extent();
        let loads: Vec<f64> = self.sim.buffer().iter().map(|b| b * self.params.lift_off).collect();
        self.sim.shed(&vec![self.params.lift_off; t.bins])?;
        let area = g.cell_area();
        for (k, cells) in strips.iter().enumerate() {
            let on = (0..LATTICE * LATTICE)
                .filter(|j| {
                    let s = (j / LATTICE) as f64 + 0.5;
                    let l = (j % LATTICE) as f64 + 0.5;
                    let p = at(s / LATTICE as f64 * depth, -half + (k as f64 + l / LATTICE as f64) * bw);
                    (ex0..ex1).contains(&p[0]) && (ey0..ey1).contains(&p[1])
                })
                .count() as f64
                / (LATTICE * LATTICE) as f64;
            let kept = if cells.is_empty() {
                0.0
            } else {
                loads[k] * on * (1.0 - self.params.lift_off_lost)
            };
            for &i in cells {
                let dz = kept / cells.len() as f64 / area;
                self.sim.edit_cell(i, |e, _| (e + dz, 0.0))?;
            }
            self.lost += loads[k] - kept;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;
    use crate::sim::trowel::Trowel;

    fn world(params: WorldParams) -> World {
        let s = scenario::builtin(scenario::Suite::Margin, 3).unwrap();
        let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap();
        World::new(&scene, WorldParams { seed: 9, ..params }).unwrap()
    }

    const IDEAL: WorldParams = WorldParams {
        edge_spill: 0.0,
        adhesion_failure: 0.0,
        residue: 0.0,
        smear: 0.0,
        roughness: 0.0,
        edge_failure: 0.0,
        lift_off: 0.0,
        lift_off_lost: 0.0,
        burr: 0.0,
        camera_tilt: 0.0,
        seed: 0,
    };

    fn total(w: &World) -> f64 {
        w.simulator().ledger().total + w.lost()
    }

    fn sweeps(w: &mut World) {
        let mut rng = Rng::keyed(&[5]);
        for _ in 0..40 {
            let p: [f64; 4] = std::array::from_fn(|_| rng.range(0.2, 1.0));
            w.sweep([p[0], p[1] * 0.7], [p[2], p[3] * 0.7]).unwrap();
        }
    }

    #[test]
    fn each_effect_conserves_volume_and_differs_from_the_model() {
        let mut ideal = world(IDEAL);
        sweeps(&mut ideal);
        let surfaces = PRESETS.map(|s| WorldParams::for_surface(s).unwrap());
        let single = [
            WorldParams {
                edge_spill: 0.3,
                ..IDEAL
            },
            WorldParams {
                adhesion_failure: 0.3,
                ..IDEAL
            },
            WorldParams { residue: 0.3, ..IDEAL },
            WorldParams { smear: 0.3, ..IDEAL },
            WorldParams {
                roughness: 0.001,
                ..IDEAL
            },
            WorldParams {
                edge_failure: 0.5,
                ..IDEAL
            },
            WorldParams { lift_off: 0.5, ..IDEAL },
            WorldParams {
                lift_off: 0.5,
                lift_off_lost: 0.5,
                ..IDEAL
            },
            WorldParams { burr: 0.001, ..IDEAL },
        ];
        for params in single.into_iter().chain(surfaces) {
            let mut real = world(params);
            let before = total(&real);
            sweeps(&mut real);
            assert!((total(&real) - before).abs() < 1e-9 * before, "{params:?}");
            assert_ne!(real.simulator().map(), ideal.simulator().map(), "{params:?}");
            assert!(real.simulator().buffer().iter().all(|&b| b >= 0.0), "{params:?}");
            assert!(
                real.simulator().metrics().completed_area < ideal.simulator().metrics().completed_area + 0.05,
                "{params:?}"
            );
        }
        assert_eq!(ideal.lost(), 0.0);
        let mut failing = world(WorldParams {
            adhesion_failure: 0.3,
            ..IDEAL
        });
        sweeps(&mut failing);
        assert!(failing.lost() > 0.0);
        assert_eq!(
            WorldParams::default(),
            WorldParams::for_surface("vertical-table-i").unwrap()
        );
        for s in SURFACES {
            assert!(PRESETS.contains(&s) && PRESETS.contains(&format!("{s}-table-i").as_str()));
        }
        assert!(WorldParams::for_surface("ceiling")
            .unwrap_err()
            .to_string()
            .contains("surface"));
    }

    #[test]
    fn lift_off_leaves_a_ridge_on_the_wall_and_loses_what_falls_off_the_map() {
        let mut w = world(WorldParams { lift_off: 0.5, ..IDEAL });
        let g = *w.simulator().map().geometry();
        // loads the blade, then ends well inside the map (x from 0 to 1.3 m)
        w.sweep([0.3, 0.45], [0.6, 0.45]).unwrap();
        let before = w.simulator().map().clone();
        let load: f64 = w.simulator().buffer().iter().sum();
        assert!(load > 0.0);
        w.sweep([0.6, 0.45], [0.8, 0.45]).unwrap();
        assert_eq!(w.lost(), 0.0, "all of it lands on the map");
        // the ridge: the cells just ahead of the goal rose, none further on
        let rise = |x: f64| {
            let (r, c) = g.cell_at(x, 0.45).unwrap();
            w.simulator().map().data()[g.index(r, c)] - before.data()[g.index(r, c)]
        };
        assert!(rise(0.81) > 0.0 && rise(0.9) == 0.0);
        // a sweep that ends at the map's edge: its load falls off and is lost
        let held = total(&w);
        w.sweep([0.9, 0.45], [g.extent()[2], 0.45]).unwrap();
        assert!(w.lost() > 0.0);
        assert!((total(&w) - held).abs() < 1e-9 * held);
    }

    #[test]
    fn lift_off_loss_drops_that_share_of_the_ridge_off_the_wall() {
        let ridge = |lost: f64| {
            let mut w = world(WorldParams {
                lift_off: 0.5,
                lift_off_lost: lost,
                ..IDEAL
            });
            let held = total(&w);
            // loads the blade, then ends well inside the map
            w.sweep([0.3, 0.45], [0.6, 0.45]).unwrap();
            assert!((total(&w) - held).abs() < 1e-9 * held, "the ledger holds");
            (w.simulator().ledger().grid, w.lost())
        };
        let (kept, none) = ridge(0.0);
        let (half, lost) = ridge(0.4);
        assert_eq!(none, 0.0);
        // the sweep scrapes and fills the same in both; only the ridge differs
        assert!(lost > 0.0);
        assert!(
            ((kept - half) - lost).abs() < 1e-12,
            "what drops is what the wall lacks"
        );
        let (_, all) = ridge(1.0);
        assert!((all - lost / 0.4).abs() < 1e-12 * all.max(1e-12) + 1e-15);
    }

    #[test]
    fn edge_failure_loses_plaster_near_the_border_only() {
        for params in [WorldParams {
            edge_failure: 1.0,
            ..IDEAL
        }] {
            let mut w = world(params);
            // well inside the border (more than EDGE_BAND plus half the blade from it)
            w.sweep([0.5, 0.45], [0.7, 0.45]).unwrap();
            assert_eq!(w.lost(), 0.0, "{params:?}");
            let before = total(&w);
            sweeps(&mut w);
            assert!(w.lost() > 0.0, "{params:?}");
            assert!((total(&w) - before).abs() < 1e-9 * before, "{params:?}");
        }
    }

    #[test]
    fn a_burr_stays_whatever_pass_works_its_cell() {
        let mut w = world(WorldParams { burr: 0.001, ..IDEAL });
        let h = w.simulator().target_height();
        let mut offsets = Vec::new();
        for y in [0.40, 0.42] {
            w.sweep([0.3, y], [0.7, y]).unwrap();
            offsets.push(w.simulator().map().data().to_vec());
        }
        // cells both passes worked to the plane keep the same offset, the cell's burr
        let g = w.simulator().map().geometry();
        let (row, col) = g.cell_at(0.5, 0.41).unwrap();
        let i = g.index(row, col);
        assert!((offsets[0][i] - h - w.burrs[i]).abs() < 1e-12);
        assert_eq!(offsets[0][i], offsets[1][i]);
        assert!(w.burrs[i] != 0.0);
    }

    #[test]
    fn the_camera_tilt_changes_what_is_seen_not_the_wall() {
        let camera = CameraModel::new(500.0, 500.0, 80.0, 60.0, 160, 120, &[]).unwrap();
        let pose = Isometry3::new(
            nalgebra::Vector3::new(0.5, 0.35, 0.9),
            nalgebra::Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        let noise = DepthNoise::NONE;
        let mut level = world(IDEAL);
        let mut tilted = world(WorldParams {
            camera_tilt: 0.01,
            ..IDEAL
        });
        let (a, b) = (
            level.render_depth(&camera, &pose, noise).unwrap(),
            tilted.render_depth(&camera, &pose, noise).unwrap(),
        );
        assert_eq!(level.simulator().map(), tilted.simulator().map());
        let moved = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (*x - *y).abs() > 1e-4);
        assert!(moved.count() > a.len() / 4);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let s = scenario::builtin(scenario::Suite::Margin, 0).unwrap();
        let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap();
        assert!(World::new(
            &scene,
            WorldParams {
                edge_spill: 1.5,
                ..IDEAL
            }
        )
        .is_err());
        for (params, name) in [
            (
                WorldParams {
                    adhesion_failure: f64::NAN,
                    ..IDEAL
                },
                "adhesion_failure",
            ),
            (WorldParams { residue: -0.1, ..IDEAL }, "residue"),
            (WorldParams { smear: 2.0, ..IDEAL }, "smear"),
            (
                WorldParams {
                    roughness: 1.0,
                    ..IDEAL
                },
                "roughness",
            ),
            (
                WorldParams {
                    edge_failure: 1.5,
                    ..IDEAL
                },
                "edge_failure",
            ),
            (
                WorldParams {
                    lift_off: -0.5,
                    ..IDEAL
                },
                "lift_off",
            ),
            (
                WorldParams {
                    lift_off_lost: 1.5,
                    ..IDEAL
                },
                "lift_off_lost",
            ),
            (WorldParams { burr: 0.1, ..IDEAL }, "burr"),
            (
                WorldParams {
                    camera_tilt: 0.5,
                    ..IDEAL
                },
                "camera_tilt",
            ),
        ] {
            let msg = World::new(&scene, params).unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
    }
}
