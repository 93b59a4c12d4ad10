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
use crate::sim::lift_off;
use crate::sim::update::EdgeBand;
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

/// Table I of a set of pairs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TableI {
    pub swept: Errors,
    pub noise: Errors,
    /// Over the swept cells the model changed (worked), measured − predicted.
    pub worked: Errors,
}

impl TableI {
    fn merge(&mut self, o: &TableI) {
        self.swept.merge(&o.swept);
        self.noise.merge(&o.noise);
        self.worked.merge(&o.worked);
    }
}

/// Cells a pair worked that an earlier pair of the same scene worked too: the sums of
/// their residuals (measured − predicted) then and now and of their products, whose
/// covariance is what survives passes (the model's burrs), measured − predicted.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Twice {
    pub cells: u64,
    pub sum_then: f64,
    pub sum_now: f64,
    pub sum_product: f64,
}

/// What a calibration reads off one pair under a model (the model's expectation: no
/// draws), beyond Table I: each statistic one field of the model is identified by.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairData {
    pub table: TableI,
    /// Σ error / √cells (predicted − measured) over each block of `block` × `block`
    /// cells of the grid holding measured work-area cells, in the grid's order: the
    /// residuals a least-squares fit of the model's means takes (each one's variance
    /// the cells', whatever the block's count).
    pub blocks: Vec<f64>,
    /// The swept cells the model filled from its bin from at least [`WITHIN`] below
    /// the plane: (deficit, measured rise, edge weight of the model's edge failure
    /// there, 0 inside the band): what the failed fills, their rise near the border and
    /// the deposition of the fills that hold are fitted from.
    pub fills: Vec<[f64; 3]>,
    /// Measured − predicted over the swept cells from at least [`WITHIN`] above the
    /// plane that the model scraped: their spread beyond the camera's is the finish's
    /// (and the burrs').
    pub scraped: Errors,
    pub twice: Twice,
    /// The share of the zone the sweep's lift-off drops onto that lies on the map
    /// (0: what falls at lift-off leaves the map, and no map shows its loss).
    pub lands: f64,
}

/// Whether pair `b` carries on from pair `a`: same scene, its before map `a`'s after
/// map, so the model's buffer after `a` is its buffer before `b`.
fn continues(a: &Pair<'_>, b: &Pair<'_>) -> bool {
    std::ptr::eq(a.scene, b.scene) && a.after.geometry() == b.before.geometry() && a.after.data() == b.before.data()
}

/// One chain of pairs, each carrying on from the one before: one simulator under
/// `model`, set to each before map; the first pair's buffer is its recorded one (or
/// empty), every later one's the model's own prediction, since no camera sees the
/// load. Returns each pair's data and its worked cells' residuals.
fn chain(pairs: &[Pair<'_>], model: &Model, block: usize) -> Result<Vec<(PairData, Vec<(usize, f64)>)>> {
    let scene = pairs[0].scene;
    let mut sim = Simulator::with_model(scene, scene.map.resolution(), *model)?;
    let zeros = vec![0.0; scene.trowel.bins];
    let mut out = Vec::with_capacity(pairs.len());
    for (k, pair) in pairs.iter().enumerate() {
        let buffer = if k == 0 {
            Some(pair.buffer.unwrap_or(&zeros))
        } else {
            None
        };
        sim.observe(pair.before, buffer)?;
        if pair.after.geometry() != pair.before.geometry() {
            return Err(Error::Sensing(
                "a pair's after map must share its before map's grid".into(),
            ));
        }
        out.push(one(&mut sim, pair, model, block)?);
    }
    Ok(out)
}

fn one(sim: &mut Simulator, pair: &Pair<'_>, model: &Model, block: usize) -> Result<(PairData, Vec<(usize, f64)>)> {
    let footprint = sim.footprint(pair.start, pair.goal)?;
    let g = *sim.map().geometry();
    let lands = lift_off::share_on_map(pair.start, pair.goal, sim.trowel(), &g);
    sim.sweep(pair.start, pair.goal)?;
    let (predicted, measured, before) = (sim.map().data(), pair.after.data(), pair.before.data());
    let h = sim.target_height();
    let edge = EdgeBand {
        failure: model.edge_failure,
        bounds: sim.work_area().bounds,
        geometry: g,
    };
    let block_cols = g.cols.div_ceil(block);
    let mut sums = vec![(0.0, 0u32); g.rows.div_ceil(block) * block_cols];
    let mut d = PairData {
        lands,
        ..PairData::default()
    };
    let mut worked = Vec::new();
    for (r, row) in sim.work_area().cells.rows(&g) {
        for i in row {
            let e = predicted[i] - measured[i];
            if !e.is_finite() {
                continue; // an unmeasured cell (NaN in an ingested map)
            }
            let s = &mut sums[(r / block) * block_cols + (i % g.cols) / block];
            s.0 += e;
            s.1 += 1;
            if !footprint[i] {
                d.table.noise.add(e);
                continue;
            }
            d.table.swept.add(e);
            if predicted[i] == before[i] {
                continue;
            }
            d.table.worked.add(-e);
            worked.push((i, -e));
            let deficit = h - before[i];
            let rise = predicted[i] - before[i];
            if rise > 0.0 && deficit >= WITHIN {
                // a fill from the bin rises by the expected hold of its deficit exactly
                // (a smear, by what the bin could spare)
                let w = edge.weight(i);
                let failure = model.fill_failure + (1.0 - model.fill_failure) * model.edge_failure * w;
                let hold = model.deposition * (1.0 - failure);
                if (rise - hold * deficit).abs() <= 1e-9 * deficit {
                    d.fills.push([deficit, measured[i] - before[i], w]);
                }
            } else if -deficit >= WITHIN {
                d.scraped.add(-e);
            }
        }
    }
    d.blocks = sums
        .iter()
        .filter(|s| s.1 > 0)
        .map(|&(sum, n)| sum / f64::from(n).sqrt())
        .collect();
    Ok((d, worked))
}

/// [`PairData`] of each of `pairs` under `model`, residuals over blocks of `block`
/// cells a side. Consecutive pairs that carry on from each other (same scene, before
/// map the last after map: a recording) form a chain the model's buffer is carried
/// along; the chains run in parallel, and the results do not depend on the thread
/// count.
pub fn fit_data(pairs: &[Pair<'_>], model: &Model, block: usize) -> Result<Vec<PairData>> {
    model.validate()?;
    if block == 0 {
        return Err(Error::Sensing("a calibration block must hold at least one cell".into()));
    }
    let mut starts = vec![0];
    starts.extend((1..pairs.len()).filter(|&k| !continues(&pairs[k - 1], &pairs[k])));
    starts.push(pairs.len());
    let chains: Vec<&[Pair<'_>]> = starts
        .windows(2)
        .filter(|w| w[0] < w[1])
        .map(|w| &pairs[w[0]..w[1]])
        .collect();
    let each: Vec<_> = chains
        .par_iter()
        .with_max_len(1)
        .map(|c| chain(c, model, block))
        .collect();
    let mut out = Vec::with_capacity(pairs.len());
    // a cell worked by an earlier pair of the scene: the residual it had then
    let mut last: Vec<(*const Scene, Vec<f64>)> = vec![];
    let mut k = 0;
    for c in each {
        for (mut d, worked) in c? {
            let scene: *const Scene = pairs[k].scene;
            let slot = match last.iter().position(|(s, _)| *s == scene) {
                Some(j) => j,
                None => {
                    last.push((scene, vec![f64::NAN; pairs[k].before.data().len()]));
                    last.len() - 1
                }
            };
            let then = &mut last[slot].1;
            for (i, r) in worked {
                if then[i].is_finite() {
                    let t = &mut d.twice;
                    t.cells += 1;
                    t.sum_then += then[i];
                    t.sum_now += r;
                    t.sum_product += then[i] * r;
                }
                then[i] = r;
            }
            out.push(d);
            k += 1;
        }
    }
    Ok(out)
}

/// Table I of `pairs` under `model` ([`fit_data`]'s, summed in the pairs' order).
pub fn table_i(pairs: &[Pair<'_>], model: &Model) -> Result<TableI> {
    let mut total = TableI::default();
    for d in fit_data(pairs, model, 1)? {
        total.merge(&d.table);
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
        // along a recording the model carries its own buffer: the recorded ones after
        // the first are not needed (and a broken chain would start empty, and miss)
        let unbuffered: Vec<Pair> = pairs
            .iter()
            .enumerate()
            .map(|(i, p)| Pair {
                buffer: if i == 0 { p.buffer } else { None },
                ..*p
            })
            .collect();
        assert_eq!(table_i(&unbuffered, &truth).unwrap(), exact);
        let data = fit_data(&unbuffered, &truth, 4).unwrap();
        assert!(data.iter().all(|d| d.blocks.iter().all(|&b| b.abs() < 1e-12)));
        // the last sweep ends on the map, and a cell the first two both worked shows
        assert!(data[1].twice.cells > 0 && data[2].lands > 0.0);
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
