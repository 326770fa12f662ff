//! flexarm-fmu: the one-link flexible arm of the paper and its controllers as FMI 2.0
//! co-simulation FMUs.
//!
//! The physics (`arm`, `control`, `integrator`) is safe Rust that knows nothing of FMI;
//! `fmi2` is the one boundary with C.

pub mod arm;
pub mod integrator;
pub mod quadrature;
