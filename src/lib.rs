//! flexarm-fmu: the one-link flexible arm of the paper and its controllers as FMI 2.0
//! co-simulation FMUs.
//!
//! The physics (`arm`, `control`, `integrator`) is safe Rust that knows nothing of FMI;
//! `fmi2` is the one boundary with C.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod arm;
pub mod control;
pub mod fmi2;
pub mod integrator;
pub mod interface;
pub mod model;
pub mod models;
pub mod quadrature;
pub mod snapshot;
