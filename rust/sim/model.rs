//! What the simulator assumes about trowel and plaster beyond the scene's trowel: the
//! parameters a calibration fits (`plastr.calibration.fit`, in the range each field's
//! `search` names). The default is Algorithm 1 exactly; each parameter adds one effect
//! the paper names as future work.

use super::trowel::MAX_SIZE;
use crate::fields::{Check, Search};

/// Largest accumulation-capacity scale accepted: beyond it τ_acc is no limit at all.
pub const MAX_CAPACITY: f64 = 100.0;

/// Largest finish spread accepted, metres (the world's largest roughness).
pub const MAX_SPREAD: f64 = 0.05;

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
        /// deposition of 1 − `fill_failure` on every fill. Fitted from the recordings'
        /// fills, not searched.
        fill_failure: f64 = 0.0, Check::FRACTION;
        /// Finish spread: a cell the blade worked ends off its plane by this standard
        /// deviation (metres), the plaster to or from the buffer (the world's roughness).
        /// Drawn per cell with draws; without, its expectation: none. Fitted from the
        /// recordings' swept cells, not searched.
        finish_spread: f64 = 0.0, Check::Within { min: 0.0, max: MAX_SPREAD };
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
    }

    /// Whether the model draws per cell ([`Model::fill_failure`], [`Model::finish_spread`]):
    /// only then do a rollout's draws change anything.
    pub fn is_random(&self) -> bool {
        self.fill_failure > 0.0 || self.finish_spread > 0.0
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
        ];
        for (m, name) in bad {
            let msg = m.validate().unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
        Model::default().validate().unwrap();
    }
}
