#!/usr/bin/env bash
# The main job: build both FMUs, then reproduce the paper's study into out/study.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
bash scripts/build-fmus.sh
"$root/.venv/bin/python" study/paper_study.py --out out/study --fmus fmus "$@"
