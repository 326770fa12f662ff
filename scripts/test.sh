#!/usr/bin/env bash
# Every test: formatting and lints, the Rust tests, then the packaged FMUs through fmpy.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
cargo fmt --check
cargo clippy --quiet --all-targets --all-features -- -D warnings
# test-hooks: a test-only entry point that forces a panic inside the FMU (never packaged).
cargo test --release --features test-hooks
# No leak and no memory error over 500 full lifecycles of both FMUs (10,000 for the record:
# scripts/leakcheck.sh with no argument).
bash scripts/leakcheck.sh 500
bash scripts/build-fmus.sh
"$root/.venv/bin/python" -m pytest -q tests/python "$@"
