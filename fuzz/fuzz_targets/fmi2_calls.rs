//! libFuzzer target: random FMI 2.0 call sequences through the exported C functions.
//! The logic is the test kit's `fuzz::fmi2` (src/test_kit/fuzz/fmi2/), which
//! tests/fuzz_replay.rs also runs on the seed corpus.
#![no_main]

use flexarm_fmu::test_kit::fuzz::fmi2;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    fmi2::run(data);
});
