#!/usr/bin/env bash
# The main job: build both FMUs, then reproduce the paper's study into out/study.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
bash scripts/build-fmus.sh
# The assumed-modes frequencies for 1 to 8 modes against the exact frequency equation.
cargo run --quiet --release --example convergence -- out/study
"$root/.venv/bin/python" study/paper_study.py --out out/study --fmus fmus "$@"
