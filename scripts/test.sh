#!/usr/bin/env bash
# Every test: formatting and lints, the Rust tests, then the packaged FMUs through fmpy.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
cargo fmt --check
cargo clippy --quiet --all-targets -- -D warnings
cargo test --release
bash scripts/build-fmus.sh
"$root/.venv/bin/python" -m pytest -q tests/python "$@"
