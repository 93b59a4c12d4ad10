//! Bindings of the simulated real world ([`crate::real`]), one file per core module.

pub mod calibration;
pub mod closed_loop;
pub mod world;
