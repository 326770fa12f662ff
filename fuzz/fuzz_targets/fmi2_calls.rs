//! libFuzzer target: random FMI 2.0 call sequences through the exported C functions.
//! The logic is in harness.rs, which tests/fuzz_replay.rs also runs on the seed corpus.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "harness.rs"]
mod harness;

fuzz_target!(|data: &[u8]| {
    harness::run(data);
});
