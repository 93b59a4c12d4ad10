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
    /// does); the default is the vertical wall of [`WorldParams::for_surface`].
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
        /// Seed of the world's random effects and camera noise.
        seed: u64 = 0, Check::Any;
    }
}

/// The surfaces the world is set up for, each with effects whose one-step gap
/// (`plastr.calibration.accuracy` with the nominal model, 6 margin walls × 10 strips
/// sweeps, docs/results.md) matches its row of the paper's Table I.
pub const SURFACES: [&str; 2] = ["vertical", "horizontal"];

impl WorldParams {
    /// The effects of a `surface` of [`SURFACES`], set so that the gap matches the
    /// paper's row for it (not derived from physics): on the vertical wall (the
    /// default) the blade leaves more residue and smears more (errors both ways, mean
    /// +0.08 mm); on the horizontal one more fills fail to hold (the paper's +0.37 mm
    /// mean).
    pub fn for_surface(surface: &str) -> Result<Self> {
        match surface {
            "vertical" => Ok(Self::default()),
            "horizontal" => Ok(Self {
                residue: 0.15,
                smear: 0.0,
                adhesion_failure: 0.45,
                roughness: 0.0008,
                ..Self::default()
            }),
            _ => Err(Error::Unknown {
                what: "surface",
                name: surface.to_string(),
                known: SURFACES.join(", "),
            }),
        }
    }
}

/// Largest finish roughness accepted, metres: beyond it the "wall" is gravel.
pub const MAX_ROUGHNESS: f64 = 0.05;

/// Key of the camera's noise streams, apart from the sweeps' (seed, sweep count).
const SENSE_STREAM: u64 = u64::MAX;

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
}

impl World {
    /// `scene` carries the world's own trowel.
    pub fn new(scene: &Scene, params: WorldParams) -> Result<Self> {
        params.validate()?;
        let model = Model {
            edge_spill: params.edge_spill,
            ..Model::default()
        };
        Ok(Self {
            sim: Simulator::with_model(scene, scene.map.resolution(), model)?,
            params,
            lost: 0.0,
            frames: 0,
        })
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    pub fn lost(&self) -> f64 {
        self.lost
    }

    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// A depth frame of the wall as it is now (metres, NaN invalid), as
    /// [`sensing::render_depth`] with `noise`, its seed drawn from the stream of
    /// (seed, frame number): every frame has fresh noise, the same for the same seed.
    pub fn render_depth(
        &mut self,
        camera: &CameraModel,
        surface_from_camera: &Isometry3<f64>,
        noise: DepthNoise,
    ) -> Result<Vec<f64>> {
        let seed = Rng::keyed(&[self.params.seed, SENSE_STREAM, self.frames]).next_u64();
        let depth = sensing::render_depth(
            camera,
            surface_from_camera,
            self.sim.map(),
            &DepthNoise { seed, ..noise },
        )?;
        self.frames += 1;
        Ok(depth)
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
            if new > old && p.adhesion_failure > 0.0 && rng.uniform() < p.adhesion_failure {
                self.lost += (new - old) * area;
                self.sim.edit_cell(i, |_, _| (old, 0.0))?;
            } else if p.roughness > 0.0 {
                // a cell left high takes plaster from the buffer, one left low gives it;
                // no more than the buffer holds, no lower than the bare wall
                self.sim.edit_cell(i, |e, held| {
                    let dz = (p.roughness * rng.normal()).min(held / area).max(-e.max(0.0));
                    (e + dz, dz * area)
                })?;
            }
        }
        Ok(result)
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
        let surfaces = SURFACES.map(|s| WorldParams::for_surface(s).unwrap());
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
        assert_eq!(WorldParams::default(), WorldParams::for_surface("vertical").unwrap());
        assert!(WorldParams::for_surface("ceiling")
            .unwrap_err()
            .to_string()
            .contains("surface"));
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
        ] {
            let msg = World::new(&scene, params).unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
    }
}
