//! Replays the committed fuzz corpora (fuzz/corpus/fmi2_calls/ and fuzz/corpus/fmi3_calls/)
//! through the fuzz harnesses on the stable toolchain, as part of the normal `cargo test`: every
//! input must run without a failed assertion (no fmi2Fatal / fmi3Fatal, no status outside 0..=4,
//! no non-finite output after OK, ...). The coverage-guided fuzzer itself is scripts/fuzz.sh.
//!
//! To replay one file (e.g. a crash artifact) with a trace of every call and status:
//!   FUZZ_REPLAY_TRACE=fuzz/artifacts/fmi2_calls/crash-... cargo test --test fuzz_replay -- --nocapture
//! (an artifact of fmi3_calls replays through the FMI 3.0 harness: the path names the target).

use flexarm_fmu::test_kit::fuzz as harness;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs every file of the target's corpus; the findings, one line each.
fn replay(target: &str, run: fn(&[u8])) -> Vec<String> {
    let files = corpus(target);
    assert!(
        files.len() >= 10,
        "the seed corpus of {target} is missing: {} files",
        files.len()
    );
    let started = Instant::now();
    let mut failures = Vec::new();
    for file in &files {
        let data = std::fs::read(file).unwrap();
        let t = Instant::now();
        if let Err(panic) = std::panic::catch_unwind(|| run(&data)) {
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
    eprintln!(
        "{target}: replayed {} inputs in {:?}",
        files.len(),
        started.elapsed()
    );
    failures
}

/// The file FUZZ_REPLAY_TRACE names, traced through the harness its path names; true if set.
fn traced() -> bool {
    let Ok(file) = std::env::var("FUZZ_REPLAY_TRACE") else {
        return false;
    };
    let data = std::fs::read(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
    if file.contains("fmi3_calls") {
        harness::fmi3::run_with(&data, true);
    } else {
        harness::fmi2::run_with(&data, true);
    }
    true
}

#[test]
fn the_fmi2_seed_corpus_replays_without_findings() {
    if traced() {
        return;
    }
    let failures = replay("fmi2_calls", harness::fmi2::run);
    assert!(failures.is_empty(), "findings:\n{}", failures.join("\n"));
}

#[test]
fn the_fmi3_seed_corpus_replays_without_findings() {
    if std::env::var("FUZZ_REPLAY_TRACE").is_ok() {
        return;
    }
    let failures = replay("fmi3_calls", harness::fmi3::run);
    assert!(failures.is_empty(), "findings:\n{}", failures.join("\n"));
}

#[test]
fn empty_and_short_inputs_are_harmless() {
    for data in [&[][..], &[0], &[0, 0], &[31; 40], &[255; 300]] {
        harness::fmi2::run(data);
        harness::fmi3::run(data);
    }
}
