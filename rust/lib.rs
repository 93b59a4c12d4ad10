//! plastr: planning for autonomous sampling-based plaster trowelling.
//!
//! The pure-Rust core: the simulator of the paper's section II ([`sim`]: grid, trowel,
//! rasteriser, Algorithm 1, scene, metrics), the planners ([`plan`]), the built-in
//! scenarios ([`scenario`]), the UR10 ([`robot`]), the depth camera and the stations'
//! scans merged into one map ([`sensing`]), and the simulated real world with the
//! closed loop's settings, its measurement fusion and the one-step accuracy of Table I
//! ([`real`]). The folders mirror the Python package's (`plastr.sim`'s wrappers at the
//! top, `plastr.real`, `plastr.sensing`, `plastr.robot`). The Python bindings live in
//! `python/` behind the `python` cargo feature, one file (or folder) per core area.

mod error;
pub mod fields;
pub mod plan;
pub mod real;
mod recent;
mod rng;
pub mod robot;
pub mod scenario;
pub mod sensing;
pub mod sim;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use rng::Rng;
pub use sim::{
    smooth, CellRect, ElevationMap, Geometry, Ledger, Metrics, Model, Scene, Simulator, SweepResult, Trowel, Walk,
    WorkArea, COMPLETED_TOLERANCE, DEFAULT_NU, MAX_SWEEP_LENGTH,
};
