//! What the simulator assumes about trowel and plaster beyond the scene's trowel: the
//! parameters a calibration fits (`plastr.real.calibration.fit`, every field within the
//! range its `search` names). The default is Algorithm 1 exactly; each parameter adds one effect
//! the paper names as future work.

use super::trowel::MAX_SIZE;
use crate::fields::{Check, Search};

/// Largest accumulation-capacity scale accepted: beyond it τ_acc is no limit at all.
pub const MAX_CAPACITY: f64 = 100.0;

/// Largest finish spread (and burr) accepted, metres: beyond it the "wall" is gravel.
pub const MAX_SPREAD: f64 = 0.05;

/// How far in from the wall's border [`Model::edge_failure`] reaches, metres: the
/// unfilled margins of the paper's Fig. 6 are a few centimetres wide.
pub const EDGE_BAND: f64 = 0.05;

crate::fields! {
    /// What the simulator assumes beyond the scene's trowel; the default is Algorithm 1.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Model("model ") {
        /// Design distance b of eq. 2, metres, in place of the scene trowel's; `None`: the
        /// trowel's.
        b: Option<f64> = None, Check::Positive { max: MAX_SIZE }, search Search::factor(0.25, 4.0);
        /// Scale on the accumulation threshold τ_acc of eq. 1 (1: eq. 1): what a blade of
        /// another length or a stiffer plaster holds before it spills.
        capacity: f64 = 1.0, Check::Positive { max: MAX_CAPACITY }, search Search::factor(0.25, 4.0);
        /// Lateral edge spill: of the plaster scraped within one bin of the trowel's side
        /// edges, this fraction escapes sideways off the buffer and lands one cell beyond
        /// the edge, at the same place along the sweep (0: none).
        edge_spill: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 0.8);
        /// Imperfect deposition: a cell filled from the buffer keeps this fraction of its
        /// fill; the rest falls off the wall and is lost (1: all holds).
        deposition: f64 = 1.0, Check::FRACTION, search Search::linear(0.2, 1.0);
        /// Residue: the blade rides over this fraction of a cell's excess and leaves it
        /// (0: scraped to the plane).
        residue: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 0.6);
        /// Gradual deposition: a cell below the plane that its bin cannot fill (eq. 2)
        /// gets this fraction of its deficit from the bin, as far as the bin holds it (0:
        /// the threshold is all-or-nothing).
        smear: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 0.6);
        /// Failed fills: a fill does not hold at all at a cell with this probability,
        /// and falls off (the world's failed adhesion, a per-cell draw, which no
        /// `deposition` gives). A simulator with draws ([`crate::Simulator::set_draws`],
        /// a rollout's) draws it per cell; one without takes its expectation, a
        /// deposition of 1 − `fill_failure` on every fill. Fitted from the likelihood of
        /// the recordings' fills, within its `search` range.
        fill_failure: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 0.9);
        /// Finish spread: a cell the blade worked ends off its plane by this standard
        /// deviation (metres), the plaster to or from the buffer (trowel marks, plaster
        /// that tears or drags under the blade). Drawn per cell with draws; without, its
        /// expectation: none. Fitted from the spread of the recordings' scraped cells, within its
        /// `search` range.
        finish_spread: f64 = 0.0, Check::Within { min: 0.0, max: MAX_SPREAD }, search Search::linear(0.0, 0.005);
        /// Edge failure: fills fail more near the wall's border (the paper, IV-D:
        /// "distributing material to the edges of the work area has been observed to be
        /// challenging ... insufficient adhesion"): a fill's failure probability rises by
        /// this fraction of what `fill_failure` leaves, linearly from [`EDGE_BAND`] inside
        /// the border to all of it at the border. Drawn with the failed fills; without
        /// draws, its expectation.
        edge_failure: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 1.0);
        /// Lift-off: where a sweep ends the trowel lifts off, and this fraction of each
        /// bin's load falls from the blade onto the strip of cells it sat on (the
        /// trowel's b ahead of the trailing edge, the bin's width): a ridge where the
        /// sweep ends on the wall, lost where that strip lies off the map (the paper, V:
        /// "partly due to pushing the plaster outside the work area"). No draw.
        lift_off: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 1.0);
        /// Lift-off loss: of what falls at lift-off onto the wall, this fraction does not
        /// stick and drops off it, lost. No draw.
        lift_off_lost: f64 = 0.0, Check::FRACTION, search Search::linear(0.0, 1.0);
        /// Burrs: each cell has a fixed offset from the blade's plane, this standard
        /// deviation (metres) times a normal drawn once per cell from the draws' key,
        /// that every pass working the cell leaves (to or from the buffer, as the
        /// finish), so that no later pass removes it (the paper, V: "micro-imperfections
        /// like burrs"). With draws only; without, its expectation: none.
        burr: f64 = 0.0, Check::Within { min: 0.0, max: MAX_SPREAD }, search Search::linear(0.0, 0.005);
    }
}

impl Model {
    /// Whether a swept cell is updated as in Algorithm 1 (no residue, deposition that
    /// holds, no smear); b, capacity and edge spill act around that update.
    pub fn updates_cells_as_algorithm_1(&self) -> bool {
        self.residue == 0.0
            && self.deposition == 1.0
            && self.smear == 0.0
            && self.fill_failure == 0.0
            && self.finish_spread == 0.0
            && self.edge_failure == 0.0
            && self.burr == 0.0
    }

    /// Whether the model draws per cell ([`Model::fill_failure`] and
    /// [`Model::edge_failure`], [`Model::finish_spread`], [`Model::burr`]): only then do a
    /// rollout's draws change anything.
    pub fn is_random(&self) -> bool {
        self.fill_failure > 0.0 || self.finish_spread > 0.0 || self.edge_failure > 0.0 || self.burr > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_models_name_the_field() {
        let bad = [
            (
                Model {
                    b: Some(0.0),
                    ..Model::default()
                },
                "model b",
            ),
            (
                Model {
                    capacity: f64::NAN,
                    ..Model::default()
                },
                "model capacity",
            ),
            (
                Model {
                    capacity: 1e3,
                    ..Model::default()
                },
                "model capacity",
            ),
            (
                Model {
                    edge_spill: 1.5,
                    ..Model::default()
                },
                "model edge_spill",
            ),
            (
                Model {
                    deposition: -0.1,
                    ..Model::default()
                },
                "model deposition",
            ),
            (
                Model {
                    residue: 1.1,
                    ..Model::default()
                },
                "model residue",
            ),
            (
                Model {
                    smear: f64::NAN,
                    ..Model::default()
                },
                "model smear",
            ),
            (
                Model {
                    edge_failure: 1.5,
                    ..Model::default()
                },
                "model edge_failure",
            ),
            (
                Model {
                    lift_off: -0.5,
                    ..Model::default()
                },
                "model lift_off",
            ),
            (
                Model {
                    lift_off_lost: f64::NAN,
                    ..Model::default()
                },
                "model lift_off_lost",
            ),
            (
                Model {
                    burr: 0.1,
                    ..Model::default()
                },
                "model burr",
            ),
        ];
        for (m, name) in bad {
            let msg = m.validate().unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
        Model::default().validate().unwrap();
    }
}
