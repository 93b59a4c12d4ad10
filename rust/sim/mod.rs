//! The simulator of the paper's section II, in one folder: the elevation grid and its
//! traversal ([`grid`]), the trowel (eqs. 1–2, [`trowel`]), the swept-rectangle
//! rasteriser that orders a sweep's cells ([`raster`]) and the cells off the target
//! height its default walk visits (`active`), Algorithm 1 with its volume
//! ledger ([`simulator`]: its cell update once for both walks in `update`, the edge
//! spill in `spill` and the lift-off in `lift_off`, all reporting changed cells to the `observer`) and the model's
//! effects beyond it ([`model`]), the scene it runs on ([`scene`]) and the paper's
//! metrics ([`metrics`]). Planners, the simulated world and the bindings use it through the
//! re-exports below.

mod active;
#[cfg(test)]
mod fuzz;
pub mod grid;
pub(crate) mod lift_off;
pub mod material;
pub mod metrics;
pub mod model;
mod observer;
pub mod raster;
pub mod scene;
pub mod simulator;
mod spill;
pub mod trowel;
pub(crate) mod update;

/// The one proptest corpus: failing inputs of every proptest in the core are kept here
/// and replayed first (a seed is a random-number state, so each test replays them all).
#[cfg(test)]
pub(crate) fn proptest_corpus() -> Option<Box<dyn proptest::test_runner::FailurePersistence>> {
    Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct(
        "rust/sim/corpus.proptest-regressions",
    )))
}

pub use grid::{CellRect, ElevationMap, Geometry, WorkArea};
pub use material::{loss_allowance, Balance, LOSS_ALLOWANCE, MIN_RECOVERY, TOP_UP_SPREAD};
pub use metrics::{Metrics, COMPLETED_TOLERANCE};
pub use model::Model;
pub use observer::CellObserver;
pub use scene::{Scene, DEFAULT_NU};
pub use simulator::{smooth, Ledger, Simulator, SweepResult, Walk, MAX_SWEEP_LENGTH};
pub use trowel::Trowel;
