//! The test kit (cargo feature `test-kit`, never in a packaged FMU): what the in-process tests,
//! the benchmark, the examples and the fuzz targets share to drive the FMUs through their
//! exported C functions the way an importer does.
//!
//! - `fmi2`: safe-signature wrappers of every fmi2* export and `Fmu`, an instance with a
//!   recording logger;
//! - `recorder`: that logger, which also checks the logger's contract, and the `Journal` it and
//!   the FMI 3.0 logger record into;
//! - `fmi3`: `Fmu3`, the same for the FMI 3.0 exports;
//! - `vrs`: the value-reference lists the tests share (the measurement coupling of the loop);
//! - `fuzz`: the fuzz harnesses of both standards, which the libFuzzer targets of `fuzz/` and
//!   the replay test `tests/fuzz_replay.rs` run.
//!
//! Like the exports it calls, the kit is a C boundary: it is the one module besides
//! `fmi2::exports` and `fmi3::exports` allowed `unsafe` (see lib.rs).

pub mod fmi2;
pub mod fmi3;
pub mod fuzz;
pub mod recorder;
pub mod vrs;

use libc::c_int;

/// The status values of both standards (fmi2Status and fmi3Status agree).
pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const FATAL: c_int = 4;

/// A small deterministic generator (xorshift64*), for random states without a dependency.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 53) as f64
    }

    /// Uniform in (-scale, scale).
    pub fn sym(&mut self, scale: f64) -> f64 {
        (2.0 * self.next() - 1.0) * scale
    }
}
