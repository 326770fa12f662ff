//! Replays the committed fuzz corpus (fuzz/corpus/fmi2_calls/) through the fuzz harness on the
//! stable toolchain, as part of the normal `cargo test`: every input must run without a failed
//! assertion (no fmi2Fatal, no status outside 0..=4, no non-finite output after fmi2OK, ...).
//! The coverage-guided fuzzer itself is scripts/fuzz.sh.
//!
//! To replay one file (e.g. a crash artifact) with a trace of every call and status:
//!   FUZZ_REPLAY_TRACE=fuzz/artifacts/fmi2_calls/crash-... cargo test --test fuzz_replay -- --nocapture

use flexarm_fmu::test_kit::fuzz::fmi2 as harness;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn corpus() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/fmi2_calls");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn the_seed_corpus_replays_without_findings() {
    if let Ok(file) = std::env::var("FUZZ_REPLAY_TRACE") {
        let data = std::fs::read(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
        harness::run_with(&data, true);
        return;
    }
    let files = corpus();
    assert!(
        files.len() >= 10,
        "the seed corpus is missing: {} files",
        files.len()
    );
    let started = Instant::now();
    let mut failures = Vec::new();
    for file in &files {
        let data = std::fs::read(file).unwrap();
        let t = Instant::now();
        if let Err(panic) = std::panic::catch_unwind(|| harness::run(&data)) {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{}: {what}", file.display()));
        }
        let took = t.elapsed();
        if took.as_secs_f64() > 1.0 {
            eprintln!("slow corpus input {} took {took:?}", file.display());
        }
    }
    eprintln!("replayed {} inputs in {:?}", files.len(), started.elapsed());
    assert!(failures.is_empty(), "findings:\n{}", failures.join("\n"));
}

#[test]
fn empty_and_short_inputs_are_harmless() {
    for data in [&[][..], &[0], &[0, 0], &[31; 40], &[255; 300]] {
        harness::run(data);
    }
}
