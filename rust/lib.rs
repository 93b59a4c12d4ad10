//! plastr: planning for autonomous sampling-based plaster trowelling.
//!
//! The pure-Rust core: the elevation grid ([`ElevationMap`]), the trowel ([`Trowel`]),
//! the swept-rectangle rasteriser ([`raster`]), the simulator of the paper's
//! Algorithm 1 ([`Simulator`]), the metrics and the built-in scenarios. The Python
//! bindings live in `python/` behind the `python` cargo feature.

mod error;
#[cfg(test)]
mod fuzz;
mod grid;
mod metrics;
pub mod plan;
pub mod raster;
mod rng;
pub mod robot;
pub mod scenario;
mod scene;
pub mod sensing;
mod sim;
mod trowel;
pub mod world;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use grid::{CellRect, ElevationMap, Geometry, WorkArea};
pub use metrics::{evaluate as evaluate_metrics, Metrics, COMPLETED_TOLERANCE};
pub use rng::Rng;
pub use scene::{Scene, DEFAULT_NU};
pub use sim::{smooth, Ledger, Simulator, SweepResult, MAX_SWEEP_LENGTH};
pub use trowel::Trowel;
