//! libFuzzer target: random FMI 3.0 call sequences (Model Exchange, Co-Simulation with and
//! without event mode, n_modes in Configuration Mode) through the exported C functions.
//! The logic is the test kit's `fuzz::fmi3` (src/test_kit/fuzz/fmi3/), which
//! tests/fuzz_replay.rs also runs on the seed corpus.
#![no_main]

use flexarm_fmu::test_kit::fuzz::fmi3;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    fmi3::run(data);
});
