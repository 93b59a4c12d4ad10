//! A simulated real world: Algorithm 1 with parameters the planner does not know (its
//! own trowel: other b and so other thresholds) plus two effects the planner's model
//! lacks, applied to what each sweep changed:
//!
//! - **lateral spill**: of the plaster scraped within one bin of the trowel's edges, a
//!   fraction `edge_spill` escapes sideways off the buffer and lands just outside the
//!   edge (one cell beyond it, at the same place along the sweep), leaving a ridge;
//! - **failed adhesion**: each cell filled from the buffer fails to hold with
//!   probability `adhesion_failure`; its fill falls off the wall and is lost.
//!
//! Volume is still accounted for: grid + buffer + spilled + lost is constant.

use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::sensing::{self, CameraModel, DepthNoise};
use crate::sim::scene::Scene;
use crate::sim::{CellObserver, Simulator, SweepResult};
use nalgebra::Isometry3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldParams {
    pub edge_spill: f64,
    pub adhesion_failure: f64,
    pub seed: u64,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            edge_spill: 0.15,
            adhesion_failure: 0.1,
            seed: 0,
        }
    }
}

/// Key of the camera's noise streams, apart from the sweeps' (seed, sweep count).
const SENSE_STREAM: u64 = u64::MAX;

impl WorldParams {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("edge_spill", self.edge_spill),
            ("adhesion_failure", self.adhesion_failure),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::OutOfRange {
                    name,
                    value: v,
                    min: 0.0,
                    max: 1.0,
                });
            }
        }
        Ok(())
    }
}

#[derive(Default)]
struct Changes(Vec<(usize, f64)>);

impl CellObserver for Changes {
    fn changed(&mut self, index: usize, old: f64) {
        self.0.push((index, old));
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
        Ok(Self {
            sim: Simulator::new(scene),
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
        let mut changes = Changes::default();
        let result = self.sim.sweep_observed(start, goal, &mut changes)?;
        let count = self.sim.sweep_count();
        let trowel = *self.sim.trowel();
        let (map, buffer) = self.sim.state_mut();
        let g = *map.geometry();
        let area = g.cell_area();
        let length = result.length;
        let (ux, uy) = if length > 0.0 {
            ((goal[0] - start[0]) / length, (goal[1] - start[1]) / length)
        } else {
            (0.0, 1.0)
        };
        let half = trowel.width / 2.0;
        let edge = half - trowel.bin_width();
        let mut rng = Rng::keyed(&[self.params.seed, count]);
        for &(i, old) in &changes.0 {
            let new = map.data()[i];
            let [x, y] = g.centre_of(i);
            if new < old && self.params.edge_spill > 0.0 {
                let s = ux * (y - start[1]) - uy * (x - start[0]); // left of the motion is +
                if s.abs() > edge {
                    let held: f64 = buffer.iter().sum();
                    let take = (self.params.edge_spill * (old - new) * area).min(held);
                    if take > 0.0 {
                        for b in buffer.iter_mut() {
                            *b -= *b / held * take;
                        }
                        // just outside the edge: move sideways to one cell beyond it
                        let out = s.signum() * (half + g.resolution) - s;
                        let (tx, ty) = (x - uy * out, y + ux * out);
                        match g.cell_at(tx, ty) {
                            Some((r, c)) => map.data_mut()[g.index(r, c)] += take / area,
                            None => self.lost += take,
                        }
                    }
                }
            } else if new > old && self.params.adhesion_failure > 0.0 && rng.uniform() < self.params.adhesion_failure {
                self.lost += (new - old) * area;
                map.data_mut()[i] = old;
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

    fn world(edge_spill: f64, adhesion_failure: f64) -> World {
        let s = scenario::builtin(scenario::Suite::Margin, 3).unwrap();
        let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap();
        World::new(
            &scene,
            WorldParams {
                edge_spill,
                adhesion_failure,
                seed: 9,
            },
        )
        .unwrap()
    }

    fn total(w: &World) -> f64 {
        w.simulator().ledger().total + w.lost()
    }

    #[test]
    fn the_world_conserves_volume_and_differs_from_the_model() {
        let mut ideal = world(0.0, 0.0);
        let mut real = world(0.3, 0.3);
        let before = total(&real);
        let mut rng = Rng::keyed(&[5]);
        for _ in 0..40 {
            let p: [f64; 4] = std::array::from_fn(|_| rng.range(0.2, 1.0));
            ideal.sweep([p[0], p[1] * 0.7], [p[2], p[3] * 0.7]).unwrap();
            real.sweep([p[0], p[1] * 0.7], [p[2], p[3] * 0.7]).unwrap();
        }
        assert!((total(&real) - before).abs() < 1e-9 * before);
        assert!(real.lost() > 0.0 && ideal.lost() == 0.0);
        assert_ne!(real.simulator().map(), ideal.simulator().map());
        assert!(real.simulator().metrics().completed_area < ideal.simulator().metrics().completed_area + 0.05);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let s = scenario::builtin(scenario::Suite::Margin, 0).unwrap();
        let scene = Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap();
        assert!(World::new(
            &scene,
            WorldParams {
                edge_spill: 1.5,
                adhesion_failure: 0.0,
                seed: 0
            }
        )
        .is_err());
        assert!(World::new(
            &scene,
            WorldParams {
                edge_spill: 0.0,
                adhesion_failure: f64::NAN,
                seed: 0
            }
        )
        .is_err());
    }
}
