#!/usr/bin/env bash
# Coverage-guided fuzzing of the exported C functions (both FMUs, in-process) with cargo-fuzz /
# libFuzzer, one target per standard:
#   fmi2_calls  FMI 2.0, Model Exchange and Co-Simulation instances (harness src/test_kit/fuzz/fmi2/)
#   fmi3_calls  FMI 3.0, Model Exchange, Co-Simulation with and without event mode, n_modes in
#               Configuration Mode (harness src/test_kit/fuzz/fmi3/)
# The same harnesses replay the committed seed corpora fuzz/corpus/<target>/ in the normal
# `cargo test` (tests/fuzz_replay.rs).
#
# Usage: scripts/fuzz.sh [SECONDS] [TARGET|all] [extra libFuzzer flags...]   (default 60 s, all:
#        each target for SECONDS, one after the other)
#   e.g. scripts/fuzz.sh 1860 fmi2_calls     # a 31-minute run of the FMI 2.0 target
#        scripts/fuzz.sh 300 fmi3_calls -jobs=2 -workers=2
# Environment:
#   FUZZ_SANITIZER=address|none   (default address: AddressSanitizer + LeakSanitizer)
#   FUZZ_WORK_CORPUS=DIR          where new inputs go (default fuzz/target/corpus-work/<target>);
#                                 the committed corpus is read, never written
#   FUZZ_TIMEOUT=SECONDS          per-input timeout, reported as a finding (default 60)
#
# Needs: `cargo install cargo-fuzz`. cargo-fuzz passes nightly-only rustc flags (-Zsanitizer,
# sancov passes); on a stable toolchain RUSTC_BOOTSTRAP=1 lets it do so.
# A crash, leak or timeout stops the run and leaves its reproducer in fuzz/artifacts/<target>/;
# replay it with: RUSTC_BOOTSTRAP=1 cargo fuzz run <target> fuzz/artifacts/<target>/<file>
# (from fuzz/), or with the trace: FUZZ_REPLAY_TRACE=<file> cargo test --test fuzz_replay -- --nocapture
# Pick a grown corpus back into the committed one (a few dozen files; the hand-made seeds of
# fuzz/seeds/make_seeds.py and make_fmi3_seeds.py and the repro-* reproducers are kept): see
# fuzz/seeds/select_corpus.py.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

seconds="${1:-60}"
shift || true
target=all
if [[ $# -gt 0 && "$1" != -* ]]; then
  target="$1"
  shift
fi
case "$target" in
  all) targets=(fmi2_calls fmi3_calls) ;;
  fmi2_calls|fmi3_calls) targets=("$target") ;;
  *) echo "unknown fuzz target $target (fmi2_calls, fmi3_calls or all)" >&2; exit 2 ;;
esac
sanitizer="${FUZZ_SANITIZER:-address}"
timeout_s="${FUZZ_TIMEOUT:-60}"

export RUSTC_BOOTSTRAP=1
for t in "${targets[@]}"; do
  work="${FUZZ_WORK_CORPUS:-target/corpus-work/$t}"
  mkdir -p "$work"
  cargo fuzz run --sanitizer "$sanitizer" "$t" "$work" "corpus/$t" -- \
      -max_total_time="$seconds" \
      -timeout="$timeout_s" \
      -rss_limit_mb=2048 \
      -print_final_stats=1 \
      "$@"
done
