//! The fuzz harnesses over the exported C functions, one per standard, each split by group of
//! calls: `fmi2` (the libFuzzer target fmi2_calls) and `fmi3` (fmi3_calls). The targets of
//! `fuzz/fuzz_targets/` and the stable replay test `tests/fuzz_replay.rs` call the same `run`;
//! `bytes` decodes an input for both.
//!
//! The harnesses go through the safe wrappers of the kit only: they are not a C boundary.
#![deny(unsafe_code)]

pub mod bytes;
pub mod fmi2;
pub mod fmi3;
