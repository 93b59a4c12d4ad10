//! The paper's Table I protocol: how well a simulator (a scene's trowel and target under
//! a [`Model`]) predicts one executed sweep on the wall as measured. The simulator is set
//! to the measured map before the sweep (and the model's buffer, which no camera sees),
//! predicts the sweep, and is compared with the measured map after it, over the work
//! area's measured cells: `swept` over the cells of the swept rectangle, `noise` over
//! the rest, where the difference is the camera's (and the world's effects beyond the
//! rectangle's edges).
//!
//! Only sums leave here, so a calibration can score a model on many pairs cheaply.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::sim::{ElevationMap, Model, Scene, Simulator};

/// A cell's prediction is "within" when it lies within ±2 mm of the measurement, as in
/// the paper's Table I.
pub const WITHIN: f64 = 0.002;

/// One executed sweep between two measurements of the wall.
#[derive(Debug, Clone, Copy)]
pub struct Pair<'a> {
    /// The scene the sweep was planned on: its grid, work area, trowel and target.
    pub scene: &'a Scene,
    pub before: &'a ElevationMap,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub after: &'a ElevationMap,
    /// The model's predicted bins before the sweep; `None`: empty.
    pub buffer: Option<&'a [f64]>,
}

/// Sums of the prediction errors (predicted − measured, m) over some cells.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Errors {
    pub cells: u64,
    pub sum: f64,
    pub sum_sq: f64,
    /// Cells within ±[`WITHIN`].
    pub within: u64,
}

impl Errors {
    fn add(&mut self, e: f64) {
        self.cells += 1;
        self.sum += e;
        self.sum_sq += e * e;
        self.within += u64::from(e.abs() <= WITHIN);
    }

    fn merge(&mut self, o: &Errors) {
        self.cells += o.cells;
        self.sum += o.sum;
        self.sum_sq += o.sum_sq;
        self.within += o.within;
    }
}

/// Table I of a set of pairs, and what the model's per-cell spreads are fitted from.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TableI {
    pub swept: Errors,
    pub noise: Errors,
    /// Over the swept cells the model changed (worked), measured − predicted: its
    /// spread beyond the camera's noise is the finish's.
    pub worked: Errors,
    /// Swept cells the model filled from at least [`WITHIN`] below the plane, and of
    /// them those whose measured rise was less than half their deficit: fills that
    /// failed, told from noise by a margin of 2 mm against a camera's 0.5–0.8 mm.
    pub fills: u64,
    pub failed: u64,
}

fn one(pair: &Pair<'_>, model: &Model) -> Result<TableI> {
    let scene = pair.scene;
    let mut sim = Simulator::with_model(scene, scene.map.resolution(), *model)?;
    let zeros;
    let buffer = match pair.buffer {
        Some(b) => b,
        None => {
            zeros = vec![0.0; scene.trowel.bins];
            &zeros[..]
        }
    };
    sim.observe(pair.before, Some(buffer))?;
    if pair.after.geometry() != pair.before.geometry() {
        return Err(Error::Sensing(
            "a pair's after map must share its before map's grid".into(),
        ));
    }
    let footprint = sim.footprint(pair.start, pair.goal)?;
    sim.sweep(pair.start, pair.goal)?;
    let (predicted, measured, before) = (sim.map().data(), pair.after.data(), pair.before.data());
    let h = sim.target_height();
    let mut t = TableI::default();
    for (_, row) in sim.work_area().cells.rows(sim.map().geometry()) {
        for i in row {
            let e = predicted[i] - measured[i];
            if !e.is_finite() {
                continue; // an unmeasured cell (NaN in an ingested map)
            }
            if footprint[i] {
                t.swept.add(e);
                if predicted[i] != before[i] {
                    t.worked.add(-e);
                }
                let deficit = h - before[i];
                if predicted[i] > before[i] && deficit >= WITHIN {
                    t.fills += 1;
                    t.failed += u64::from(measured[i] - before[i] < 0.5 * deficit);
                }
            } else {
                t.noise.add(e);
            }
        }
    }
    Ok(t)
}

/// Table I of `pairs` under `model`: the pairs run in parallel, the sums are added in
/// the pairs' order, so the result does not depend on the thread count.
pub fn table_i(pairs: &[Pair<'_>], model: &Model) -> Result<TableI> {
    model.validate()?;
    let each: Vec<Result<TableI>> = pairs.par_iter().with_max_len(1).map(|p| one(p, model)).collect();
    let mut total = TableI::default();
    for t in each {
        let t = t?;
        total.swept.merge(&t.swept);
        total.noise.merge(&t.noise);
        total.worked.merge(&t.worked);
        total.fills += t.fills;
        total.failed += t.failed;
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;
    use crate::sim::Trowel;

    fn scene() -> Scene {
        let s = scenario::builtin(scenario::Suite::Margin, 1).unwrap();
        Scene::new(s.map, Some(s.work_area), Trowel::default(), crate::DEFAULT_NU).unwrap()
    }

    #[test]
    fn a_models_own_world_is_predicted_exactly_and_others_are_not() {
        let scene = scene();
        let truth = Model {
            b: Some(0.03),
            capacity: 0.6,
            edge_spill: 0.2,
            deposition: 0.8,
            residue: 0.2,
            smear: 0.2,
            ..Model::default()
        };
        let mut world = Simulator::with_model(&scene, scene.map.resolution(), truth).unwrap();
        let mut maps = vec![world.map().clone()];
        let mut buffers = vec![world.buffer().to_vec()];
        let sweeps = [
            ([0.3, 0.2], [0.3, 0.7]),
            ([0.5, 0.7], [0.5, 0.2]),
            ([0.2, 0.4], [1.0, 0.45]),
        ];
        for (a, b) in sweeps {
            world.sweep(a, b).unwrap();
            maps.push(world.map().clone());
            buffers.push(world.buffer().to_vec());
        }
        let pairs: Vec<Pair> = (0..3)
            .map(|i| Pair {
                scene: &scene,
                before: &maps[i],
                start: sweeps[i].0,
                goal: sweeps[i].1,
                after: &maps[i + 1],
                buffer: Some(&buffers[i]),
            })
            .collect();
        let exact = table_i(&pairs, &truth).unwrap();
        assert!(exact.swept.cells > 0 && exact.noise.cells > 0);
        assert_eq!(exact.swept.within, exact.swept.cells);
        assert!(exact.swept.sum_sq < 1e-24 && exact.noise.sum_sq < 1e-24);
        let nominal = table_i(&pairs, &Model::default()).unwrap();
        assert_eq!(nominal.swept.cells, exact.swept.cells);
        assert!(nominal.swept.sum_sq > 1e-9 && nominal.noise.sum_sq > 0.0); // the spill lands outside
                                                                            // a pair whose maps do not fit the scene is an error, not a panic
        let small = ElevationMap::new(2, 2, vec![0.0; 4], 0.003, [0.0, 0.0]).unwrap();
        let bad = Pair {
            after: &small,
            ..pairs[0]
        };
        assert!(table_i(&[bad], &Model::default()).is_err());
    }
}
