//! What the simulator assumes about trowel and plaster beyond the scene's trowel: the
//! parameters a calibration fits (`plastr.calibration.fit`). The default is Algorithm 1
//! exactly; each parameter adds one effect the paper names as future work.

use crate::error::{positive, within, Result};

/// Largest accumulation-capacity scale accepted: beyond it τ_acc is no limit at all.
pub const MAX_CAPACITY: f64 = 100.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Design distance b of eq. 2, metres, in place of the scene trowel's; `None`: the
    /// trowel's.
    pub b: Option<f64>,
    /// Scale on the accumulation threshold τ_acc of eq. 1 (1: eq. 1): what a blade of
    /// another length or a stiffer plaster holds before it spills.
    pub capacity: f64,
    /// Lateral edge spill: of the plaster scraped within one bin of the trowel's side
    /// edges, this fraction escapes sideways off the buffer and lands one cell beyond
    /// the edge, at the same place along the sweep (0: none).
    pub edge_spill: f64,
    /// Imperfect deposition: a cell filled from the buffer keeps this fraction of its
    /// fill; the rest falls off the wall and is lost (1: all holds).
    pub deposition: f64,
    /// Residue: the blade rides over this fraction of a cell's excess and leaves it
    /// (0: scraped to the plane).
    pub residue: f64,
    /// Gradual deposition: a cell below the plane that its bin cannot fill (eq. 2)
    /// gets this fraction of its deficit from the bin, as far as the bin holds it (0:
    /// the threshold is all-or-nothing).
    pub smear: f64,
}

impl Default for Model {
    /// Algorithm 1 as the paper gives it.
    fn default() -> Self {
        Self {
            b: None,
            capacity: 1.0,
            edge_spill: 0.0,
            deposition: 1.0,
            residue: 0.0,
            smear: 0.0,
        }
    }
}

impl Model {
    /// Whether a swept cell is updated as in Algorithm 1 (no residue, deposition that
    /// holds, no smear); b, capacity and edge spill act around that update.
    pub fn updates_cells_as_algorithm_1(&self) -> bool {
        self.residue == 0.0 && self.deposition == 1.0 && self.smear == 0.0
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        if let Some(b) = self.b {
            positive("model b", b)?;
            within("model b", b, 0.0, super::trowel::MAX_SIZE)?;
        }
        positive("model capacity", self.capacity)?;
        within("model capacity", self.capacity, 0.0, MAX_CAPACITY)?;
        within("model edge_spill", self.edge_spill, 0.0, 1.0)?;
        within("model deposition", self.deposition, 0.0, 1.0)?;
        within("model residue", self.residue, 0.0, 1.0)?;
        within("model smear", self.smear, 0.0, 1.0)?;
        Ok(())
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
