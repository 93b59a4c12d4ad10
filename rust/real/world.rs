//! A simulated real world: the simulator under the world's own [`Model`] with draws on
//! (keyed by the world's seed), so each of its plaster processes is played out by the
//! simulator's update, as a planner's rollouts play them out (`rust/sim/model.rs` says
//! what each does), plus a camera whose errors no model of the plaster holds:
//!
//! - **camera tilt**: the camera's extrinsic calibration is off: the world renders
//!   from the camera's pose turned by `camera_tilt` about an axis in its image plane
//!   (its direction drawn from the seed), while the planner ingests with the nominal
//!   pose; a systematic error that two frames share, so Table I's noise row (the
//!   difference of two) does not see it, and no pass can remove it. Depth noise,
//!   quantisation and dropout are given with each frame ([`World::render_depth`]).
//!
//! The presets ([`WorldParams::for_surface`]) are the paper's real wall: models fitted
//! to its Table I (one stroke) and Table III (whole episodes: the edge failure,
//! lift-off and its loss, burrs the paper's sections IV-D and V describe).
//!
//! Volume is accounted for by the simulator's ledger: grid + buffer + spilled (what
//! fell off the wall or the map included) is constant.

use crate::error::{Error, Result};
use crate::fields::Check;
use crate::rng::Rng;
use crate::sensing::{self, CameraModel, DepthNoise};
use crate::sim::scene::Scene;
use crate::sim::{Model, Simulator, SweepResult};
use nalgebra::Isometry3;

crate::fields! {
    /// The camera's errors the world renders with, beyond each frame's noise.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct CameraErrors("") {
        /// Angle the camera's true pose is turned from the nominal one the planner
        /// ingests with, radians.
        camera_tilt: f64 = 0.0, Check::Within { min: 0.0, max: MAX_CAMERA_TILT };
    }
}

/// A world: the plaster's model, the camera's errors and the seed of the model's draws
/// and the camera's noise. The default is the 0.2.0 vertical wall of
/// [`WorldParams::for_surface`] (`vertical-table-i`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldParams {
    /// The world's own model of the plaster (its `b`, where given, the world trowel's;
    /// None: the scene's).
    pub model: Model,
    pub camera: CameraErrors,
    pub seed: u64,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            model: Model {
                edge_spill: 0.25,
                fill_failure: 0.35,
                residue: 0.35,
                smear: 0.25,
                finish_spread: 0.0009,
                ..Model::default()
            },
            camera: CameraErrors::default(),
            seed: 0,
        }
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
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        self.camera.validate()
    }

    /// The world of a preset of [`PRESETS`], none of it derived from physics.
    ///
    /// The Table-I presets (0.2.0): each surface's one-step gap (`plastr.calibration.accuracy`
    /// with the nominal model, 6 margin walls × 10 strips sweeps) matches its row of the
    /// paper's Table I: on the vertical wall the blade leaves more residue and smears
    /// more (errors both ways, mean +0.08 mm); on the horizontal one more fills fail to
    /// hold (the paper's +0.37 mm mean).
    ///
    /// The surfaces' presets (the defaults): the Table-I presets with the whole-episode
    /// processes and the transient ones rescaled, fitted by `scripts/fit_real_world.py`
    /// to the paper's real random and strips rows, pooled over both surfaces, with each
    /// surface's Table I kept within 15 % (docs/results.md, "The paper's real wall"):
    /// one value of each whole-episode process for both surfaces, but the camera's tilt,
    /// since each surface had its own camera set-up.
    pub fn for_surface(surface: &str) -> Result<Self> {
        let vertical_table_i = Self::default();
        let v = vertical_table_i.model;
        let horizontal_table_i = Self {
            model: Model {
                residue: 0.15,
                smear: 0.0,
                fill_failure: 0.45,
                finish_spread: 0.0008,
                ..v
            },
            ..vertical_table_i
        };
        // scripts/fit_real_world.py, seed 0, 16 worlds scored from 0.3.0's fit (0.4.0,
        // after the processes moved into the model; docs/results.md): the whole-episode
        // processes are one for both surfaces but the camera's tilt (which the fit found
        // the same), the transient ones the Table-I presets' × 0.989 (vertical) and
        // × 0.44 (horizontal)
        let whole_episode = Model {
            edge_failure: 0.333,
            lift_off: 0.447,
            lift_off_lost: 0.546,
            burr: 0.000651,
            ..v
        };
        let tilted = |camera_tilt: f64, model: Model| Self {
            model,
            camera: CameraErrors { camera_tilt },
            ..vertical_table_i
        };
        match surface {
            "vertical" => Ok(tilted(
                0.00611,
                Model {
                    fill_failure: 0.34614999999999996,
                    residue: 0.34614999999999996,
                    smear: 0.24725,
                    ..whole_episode
                },
            )),
            "horizontal" => Ok(tilted(
                0.00611,
                Model {
                    fill_failure: 0.198,
                    residue: 0.066,
                    smear: 0.0,
                    finish_spread: 0.0008,
                    ..whole_episode
                },
            )),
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

/// Largest camera tilt accepted, radians (about 3°: a calibration that far off would
/// be seen by eye).
pub const MAX_CAMERA_TILT: f64 = 0.05;

/// Key of the camera's noise streams, apart from the sweeps' (seed, sweep count).
const SENSE_STREAM: u64 = u64::MAX;
/// Key of the stream the camera's tilt is drawn from, once per world (u64::MAX − 1 is
/// the simulator's burrs').
const TILT_STREAM: u64 = u64::MAX - 2;
/// Key of the operator's top-ups' streams (one per top-up, counted).
const TOP_UP_STREAM: u64 = u64::MAX - 3;

#[derive(Debug, Clone)]
pub struct World {
    sim: Simulator,
    params: WorldParams,
    /// Of the simulator's spilled volume, what fell off the wall: fills that did not
    /// hold and what dropped at lift-off, m³.
    lost: f64,
    /// Depth frames rendered so far: each gets its own noise stream.
    frames: u64,
    /// Top-ups so far: each draws from its own stream.
    top_ups: u64,
    /// The camera's true pose from the nominal one (identity without tilt).
    tilt: Option<nalgebra::UnitQuaternion<f64>>,
}

impl World {
    /// The simulator on `scene` under the world's model, its draws keyed by the seed.
    pub fn new(scene: &Scene, params: WorldParams) -> Result<Self> {
        params.validate()?;
        let tilt = (params.camera.camera_tilt > 0.0).then(|| {
            let phi = Rng::keyed(&[params.seed, TILT_STREAM]).range(0.0, std::f64::consts::TAU);
            let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(phi.cos(), phi.sin(), 0.0));
            nalgebra::UnitQuaternion::from_axis_angle(&axis, params.camera.camera_tilt)
        });
        let mut sim = Simulator::with_model(scene, scene.map.resolution(), params.model)?;
        sim.set_draws(Some(params.seed));
        Ok(Self {
            sim,
            params,
            lost: 0.0,
            frames: 0,
            top_ups: 0,
            tilt,
        })
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// Of the ledger's spilled volume, what fell off the wall (failed fills, lift-off
    /// losses), m³.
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

    /// Executes a sweep: the simulator's, under the world's model and draws.
    pub fn sweep(&mut self, start: [f64; 2], goal: [f64; 2]) -> Result<SweepResult> {
        let r = self.sim.sweep(start, goal)?;
        self.lost += r.fell_off + r.lifted_off;
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;
    use crate::sim::trowel::Trowel;

    fn scene() -> Scene {
        let s = scenario::builtin(scenario::Suite::Margin, 3).unwrap();
        Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap()
    }

    fn world(model: Model) -> World {
        let params = WorldParams {
            model,
            camera: CameraErrors::default(),
            seed: 9,
        };
        World::new(&scene(), params).unwrap()
    }

    fn sweeps(w: &mut World) {
        let mut rng = Rng::keyed(&[5]);
        for _ in 0..40 {
            let p: [f64; 4] = std::array::from_fn(|_| rng.range(0.2, 1.0));
            w.sweep([p[0], p[1] * 0.7], [p[2], p[3] * 0.7]).unwrap();
        }
    }

    #[test]
    fn each_process_conserves_volume_and_differs_from_algorithm_1() {
        let mut ideal = world(Model::default());
        sweeps(&mut ideal);
        let surfaces = PRESETS.map(|s| WorldParams::for_surface(s).unwrap().model);
        let m = Model::default();
        let single = [
            Model { edge_spill: 0.3, ..m },
            Model { fill_failure: 0.3, ..m },
            Model { residue: 0.3, ..m },
            Model { smear: 0.3, ..m },
            Model {
                finish_spread: 0.001,
                ..m
            },
            Model { edge_failure: 0.5, ..m },
            Model { lift_off: 0.5, ..m },
            Model {
                lift_off: 0.5,
                lift_off_lost: 0.5,
                ..m
            },
            Model { burr: 0.001, ..m },
        ];
        for model in single.into_iter().chain(surfaces) {
            let mut real = world(model);
            let before = real.simulator().ledger().total;
            sweeps(&mut real);
            let s = real.simulator();
            assert!((s.ledger().total - before).abs() < 1e-9 * before, "{model:?}");
            assert!(real.lost() <= s.spilled() + 1e-15, "{model:?}");
            assert_ne!(s.map(), ideal.simulator().map(), "{model:?}");
            assert!(s.buffer().iter().all(|&b| b >= 0.0), "{model:?}");
            assert!(
                s.metrics().completed_area < ideal.simulator().metrics().completed_area + 0.05,
                "{model:?}"
            );
        }
        assert_eq!(ideal.lost(), 0.0);
        let mut failing = world(Model { fill_failure: 0.3, ..m });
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
    fn the_world_is_the_simulator_under_its_model_with_the_seeds_draws() {
        let params = WorldParams::for_surface("vertical").unwrap();
        let mut w = World::new(&scene(), WorldParams { seed: 4, ..params }).unwrap();
        let mut sim = Simulator::with_model(&scene(), scene().map.resolution(), params.model).unwrap();
        sim.set_draws(Some(4));
        sweeps(&mut w);
        let mut rng = Rng::keyed(&[5]);
        for _ in 0..40 {
            let p: [f64; 4] = std::array::from_fn(|_| rng.range(0.2, 1.0));
            sim.sweep([p[0], p[1] * 0.7], [p[2], p[3] * 0.7]).unwrap();
        }
        assert_eq!(w.simulator().map(), sim.map());
        assert_eq!(w.simulator().buffer(), sim.buffer());
    }

    #[test]
    fn lift_off_leaves_a_ridge_on_the_wall_and_loses_what_falls_off_the_map() {
        let mut w = world(Model {
            lift_off: 0.5,
            ..Model::default()
        });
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
        let held = w.simulator().ledger().total;
        let r = w.sweep([0.9, 0.45], [g.extent()[2], 0.45]).unwrap();
        assert!(w.lost() > 0.0 && r.lifted_off == w.lost());
        assert!((w.simulator().ledger().total - held).abs() < 1e-9 * held);
    }

    #[test]
    fn lift_off_loss_drops_that_share_of_the_ridge_off_the_wall() {
        let ridge = |lost: f64| {
            let mut w = world(Model {
                lift_off: 0.5,
                lift_off_lost: lost,
                ..Model::default()
            });
            let held = w.simulator().ledger().total;
            // loads the blade, then ends well inside the map
            w.sweep([0.3, 0.45], [0.6, 0.45]).unwrap();
            assert!(
                (w.simulator().ledger().total - held).abs() < 1e-9 * held,
                "the ledger holds"
            );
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
        let mut w = world(Model {
            edge_failure: 1.0,
            ..Model::default()
        });
        // well inside the border (more than EDGE_BAND plus half the blade from it)
        w.sweep([0.5, 0.45], [0.7, 0.45]).unwrap();
        assert_eq!(w.lost(), 0.0);
        let before = w.simulator().ledger().total;
        sweeps(&mut w);
        assert!(w.lost() > 0.0);
        assert!((w.simulator().ledger().total - before).abs() < 1e-9 * before);
    }

    #[test]
    fn a_burr_stays_whatever_pass_works_its_cell() {
        let mut w = world(Model {
            burr: 0.0005,
            ..Model::default()
        });
        let h = w.simulator().target_height();
        // two passes over the same cells, the second after the blade is loaded
        w.sweep([0.2, 0.41], [0.8, 0.41]).unwrap();
        let mut offsets = Vec::new();
        for _ in 0..2 {
            w.sweep([0.3, 0.41], [0.7, 0.41]).unwrap();
            offsets.push(w.simulator().map().data().to_vec());
        }
        // the cells the passes left off the plane keep the same offset, their burr
        let worked: Vec<usize> = (0..offsets[0].len())
            .filter(|&i| offsets[0][i] != h && (offsets[0][i] - h).abs() < 0.002)
            .collect();
        assert!(worked.len() > 50, "{}", worked.len());
        let kept = worked.iter().filter(|&&i| offsets[0][i] == offsets[1][i]).count();
        assert!(kept * 10 > worked.len() * 9, "{kept} of {}", worked.len());
    }

    #[test]
    fn the_camera_tilt_changes_what_is_seen_not_the_wall() {
        let camera = CameraModel::new(500.0, 500.0, 80.0, 60.0, 160, 120, &[]).unwrap();
        let pose = Isometry3::new(
            nalgebra::Vector3::new(0.5, 0.35, 0.9),
            nalgebra::Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        let noise = DepthNoise::NONE;
        let mut level = world(Model::default());
        let mut tilted = World::new(
            &scene(),
            WorldParams {
                model: Model::default(),
                camera: CameraErrors { camera_tilt: 0.01 },
                seed: 9,
            },
        )
        .unwrap();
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
        let bad = |model: Model, camera_tilt: f64| {
            let params = WorldParams {
                model,
                camera: CameraErrors { camera_tilt },
                seed: 0,
            };
            World::new(&scene(), params).unwrap_err().to_string()
        };
        let m = Model::default();
        assert!(bad(Model { edge_spill: 1.5, ..m }, 0.0).contains("edge_spill"));
        assert!(bad(Model { burr: 0.1, ..m }, 0.0).contains("burr"));
        assert!(bad(m, 0.5).contains("camera_tilt"));
    }
}
