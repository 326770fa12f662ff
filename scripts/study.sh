#!/usr/bin/env bash
# The main job: build both FMUs, then reproduce the paper's study into out/study.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
bash scripts/build-fmus.sh
# The assumed-modes frequencies for 1 to 8 modes against the exact frequency equation.
cargo run --quiet --release --example convergence -- out/study
# The FMUs with 1, 3 and 4 modes for the step-size guidance across N (study/step_guidance.py).
for n in 1 3 4; do
    cargo run --quiet --release --bin package -- target/fmus-modes --modes "$n" >/dev/null
done
"$root/.venv/bin/python" -m study.paper_study --out out/study --fmus fmus --modes-fmus target/fmus-modes "$@"
