//! flexarm-fmu: the one-link flexible arm of the paper and its controllers as FMI 2.0 and
//! FMI 3.0 FMUs, Model Exchange and Co-Simulation from one continuous-model core
//! (`block::Block`).
//!
//! The physics (`arm`, `control`, `integrator`) is safe Rust that knows nothing of FMI;
//! `fmi2` and `fmi3` are the FMI layers, and their `exports` the boundaries with C.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]
// The physics and the safe FMI layers are safe Rust; only the C boundaries may use `unsafe`, each
// with its own allow: `fmi2::exports`, `fmi3::exports`, their shared pointer helpers
// `fmi_common::exports`, and the test kit that calls them.
#![deny(unsafe_code)]

pub mod arm;
pub mod block;
pub mod blocks;
pub mod byte_codec;
pub mod control;
pub mod fmi2;
pub mod fmi3;
pub mod fmi_common;
pub mod integrator;
pub mod interface;
pub mod quadrature;
#[cfg(feature = "test-kit")]
#[allow(unsafe_code)]
pub mod test_kit;
