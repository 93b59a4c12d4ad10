//! plastr: planning for autonomous sampling-based plaster trowelling.
//!
//! The pure-Rust core: the simulator of the paper's section II ([`sim`]: grid, trowel,
//! rasteriser, Algorithm 1, scene, metrics), the planners ([`plan`]), the built-in
//! scenarios ([`scenario`]), the UR10 ([`robot`]), the depth camera ([`sensing`]), the
//! simulated real world ([`world`]), the one-step accuracy of Table I ([`calibration`])
//! the closed loop's measurement fusion ([`fusion`]) and the stations' scans merged into one map ([`merge`]). The Python bindings live in `python/` behind
//! the `python` cargo feature.

pub mod calibration;
pub mod closed_loop;
mod error;
pub mod fields;
pub mod fusion;
pub mod merge;
pub mod plan;
mod rng;
pub mod robot;
pub mod scenario;
pub mod sensing;
pub mod sim;
pub mod world;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use rng::Rng;
pub use sim::{
    smooth, CellRect, ElevationMap, Geometry, Ledger, Metrics, Model, Scene, Simulator, SweepResult, Trowel, Walk,
    WorkArea, COMPLETED_TOLERANCE, DEFAULT_NU, MAX_SWEEP_LENGTH,
};
