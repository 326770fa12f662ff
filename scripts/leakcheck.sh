#!/usr/bin/env bash
# Memory check: examples/lifecycle.rs runs CYCLES full lifecycles of both FMI 2.0 FMUs
# (instantiate / setup / init / set inputs / step / get outputs / get+serialize+deserialize+
# set+free FMU states / free instance), and every fifth cycle both FMI 3.0 FMUs (Model Exchange
# and Co-Simulation in turn, n_modes 8, then 1, 2, 3; Configuration Mode, derivatives,
# dependencies, FMU states, a logged error, fmi3Reset), through the exported C functions under
# valgrind. Any definitely or indirectly lost block, or any memory error, fails with exit code 1.
#
# Usage: scripts/leakcheck.sh [CYCLES]     (default 10000; e.g. 500 for a quick CI run)
# Cost of 500 cycles under valgrind on 2 cores at load ~6: 143 s, 32 s of it the FMI 3.0
# lifecycles (the example prints both), after a build of about 1.5 min.
set -euo pipefail
cd "$(dirname "$0")/.."
cycles="${1:-10000}"

# Release build (what ships), with debug info so valgrind can name the allocation sites; in a
# target directory of its own, so the changed profile does not rebuild target/release.
export CARGO_TARGET_DIR="${LEAKCHECK_TARGET_DIR:-target/leakcheck}"
CARGO_PROFILE_RELEASE_DEBUG=1 cargo build --quiet --release --example lifecycle

exec valgrind \
    --leak-check=full \
    --show-leak-kinds=definite,indirect \
    --errors-for-leak-kinds=definite,indirect \
    --error-exitcode=1 \
    "$CARGO_TARGET_DIR/release/examples/lifecycle" "$cycles"
