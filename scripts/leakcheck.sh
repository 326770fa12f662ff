#!/usr/bin/env bash
# Memory check: examples/lifecycle.rs runs CYCLES full lifecycles of both FMUs
# (instantiate / setup / init / set inputs / step / get outputs / get+serialize+deserialize+
# set+free FMU states / free instance) through the exported C functions under valgrind.
# Any definitely or indirectly lost block, or any memory error, fails with exit code 1.
#
# Usage: scripts/leakcheck.sh [CYCLES]     (default 10000; e.g. 500 for a quick CI run)
# Cost under valgrind: about 50 ms per cycle (both FMUs), i.e. ~8 min for 10,000 cycles.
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
