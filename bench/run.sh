#!/usr/bin/env bash
# The benchmark, side by side in one run: the native bench (Rust, through the exported FMI
# functions), fmpy (container FMU and Python loop) and SciPy, the sweep, and last the table a user
# reads (bench/out/table.md, docs/performance.md says how to read it): the FMU binaries timed by one
# C master in alternating rounds beside the Reference FMU VanDerPol built with -O3.
#
#   bash bench/run.sh                  the whole run
#   bash bench/run.sh --quick          a short smoke run of every part
#   bash bench/run.sh --table          the table alone (builds, then about a minute)
#   bash bench/run.sh --baseline REV   the table also for revision REV, built on the spot (REV: a git
#                                      revision or a name of bench/table.py's NAMED_REVISIONS, e.g. paper-default)
#
# VanDerPol's sources: $REFERENCE_FMUS (a checkout or a git directory of modelica/Reference-FMUs),
# else a clone of it into target/; without either the table says the anchor is left out.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
table_only=0
args=()
for a in "$@"; do
    case "$a" in
        --table) table_only=1 ;;
        *) args+=("$a") ;;
    esac
done
bash scripts/env.sh
if [ "$table_only" = 0 ]; then
    quick=()
    for a in "${args[@]}"; do [ "$a" = --quick ] && quick=(--quick); done
    cargo bench --bench native -- "${quick[@]}"
    cargo run --quiet --release --bin package
    "$root/.venv/bin/python" -m bench.bench "${quick[@]}"
    # flexarm.sweep: 400 closed-loop runs serial, on 2 processes and on a Dask LocalCluster (bench/out/sweep.md).
    "$root/.venv/bin/python" -m bench.sweep "${quick[@]}"
fi
with_bench=()
[ "$table_only" = 0 ] && with_bench=(--with-bench)
"$root/.venv/bin/python" -m bench.table "${args[@]}" "${with_bench[@]}"
