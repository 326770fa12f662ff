#!/usr/bin/env bash
# Coverage-guided fuzzing of the exported FMI 2.0 C functions (both FMUs, Model Exchange and
# Co-Simulation instances, in-process) with cargo-fuzz / libFuzzer. The harness is src/test_kit/fuzz/fmi2/; the same harness replays
# the committed seed corpus fuzz/corpus/fmi2_calls/ in the normal `cargo test` (tests/fuzz_replay.rs).
#
# Usage: scripts/fuzz.sh [SECONDS] [extra libFuzzer flags...]     (default 60 s)
#   e.g. scripts/fuzz.sh 1860                # a 31-minute run
#        scripts/fuzz.sh 300 -jobs=2 -workers=2
# Environment:
#   FUZZ_SANITIZER=address|none   (default address: AddressSanitizer + LeakSanitizer)
#   FUZZ_WORK_CORPUS=DIR          where new inputs go (default fuzz/target/corpus-work/fmi2_calls);
#                                 the committed corpus is read, never written
#   FUZZ_TIMEOUT=SECONDS          per-input timeout, reported as a finding (default 60)
#
# Needs: `cargo install cargo-fuzz`. cargo-fuzz passes nightly-only rustc flags (-Zsanitizer,
# sancov passes); on a stable toolchain RUSTC_BOOTSTRAP=1 lets it do so.
# A crash, leak or timeout stops the run and leaves its reproducer in fuzz/artifacts/fmi2_calls/;
# replay it with: RUSTC_BOOTSTRAP=1 cargo fuzz run fmi2_calls fuzz/artifacts/fmi2_calls/<file>
# (from fuzz/), or with the trace: FUZZ_REPLAY_TRACE=<file> cargo test --test fuzz_replay -- --nocapture
# Pick a grown corpus back into the committed one (a few dozen files; the hand-made seeds of
# fuzz/seeds/make_seeds.py and the repro-* reproducers are kept): see fuzz/seeds/select_corpus.py.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

seconds="${1:-60}"
shift || true
sanitizer="${FUZZ_SANITIZER:-address}"
work="${FUZZ_WORK_CORPUS:-target/corpus-work/fmi2_calls}"
timeout_s="${FUZZ_TIMEOUT:-60}"
mkdir -p "$work"

export RUSTC_BOOTSTRAP=1
exec cargo fuzz run --sanitizer "$sanitizer" fmi2_calls "$work" corpus/fmi2_calls -- \
    -max_total_time="$seconds" \
    -timeout="$timeout_s" \
    -rss_limit_mb=2048 \
    -print_final_stats=1 \
    "$@"
