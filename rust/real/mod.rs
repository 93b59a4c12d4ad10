//! The simulated real world and what the closed loop computes in it (Python's
//! `plastr.real`): the world itself ([`world`]: the simulator under parameters and
//! effects the planner does not know), the closed loop's settings ([`closed_loop`]), its
//! measurement fusion ([`fusion`]) and the one-step accuracy of Table I that calibration
//! scores models by ([`calibration`]).

pub mod calibration;
pub mod closed_loop;
pub mod fusion;
pub mod world;
