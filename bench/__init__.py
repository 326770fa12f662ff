"""The Python side of the benchmark (bench/run.sh)."""
