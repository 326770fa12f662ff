#!/usr/bin/env bash
# Issue 5's benchmark, side by side in one run: the native bench (Rust, through the exported FMI
# functions), then fmpy (container FMU and Python loop) and SciPy, then the plots and tables in
# bench/out/. `bash bench/run.sh --quick` for a short smoke run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/env.sh
cargo bench --bench native -- "$@"
cargo run --quiet --release --bin package
"$root/.venv/bin/python" bench/bench.py "$@"
# flexarm.sweep: 400 closed-loop runs serial, on 2 processes and on a Dask LocalCluster (bench/out/sweep.md).
"$root/.venv/bin/python" bench/sweep.py "$@"
