"""The sweep benchmark: one flexarm.sweep of 400 closed-loop runs (5 s each, 1 ms step; J_h x
m_payload x both laws) serial, on 2 local processes and on a Dask LocalCluster of 2 worker
processes; the three results must be identical bit for bit. Then where one run's time goes
(instantiation and initialization with the Riccati design, the stepping loop, the metrics).
Writes bench/out/sweep.md and sweep.json. Run by bench/run.sh; alone: python bench/sweep.py
[--quick] (--quick: 40 runs)."""
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
sys.path.insert(0, str(ROOT / "python"))
import flexarm  # noqa: E402

QUICK = "--quick" in sys.argv
GRID = {"J_h": list(np.linspace(0.25, 2.5, 5 if QUICK else 20)), "m_payload": [0.05, 0.1, 0.2, 0.4, 0.8][:4 if QUICK else 10]}
GRID["m_payload"] = [0.05, 0.1, 0.2, 0.4] if QUICK else list(np.linspace(0.05, 0.5, 10))
STEP, STOP = 1e-3, 5.0


def load():
    return os.getloadavg()


def timed(f):
    t0 = time.perf_counter()
    out = f()
    return time.perf_counter() - t0, out


def breakdown(n=20):
    """Per run, serial in this process: instantiate + initialize (controller's Riccati design) +
    one step; the whole run with the sampling of the outputs; the metrics."""
    lp = flexarm.loop(step=STEP)
    params = {"J_h": 1.0, "law": 2}
    init = [timed(lambda: lp.run(params, stop=STEP, output_interval=STEP, outputs=["theta", "delta[1]", "delta[2]"]))[0]
            for _ in range(n)]
    full = [timed(lambda: lp.run(params, stop=STOP, output_interval=STEP, outputs=["theta", "delta[1]", "delta[2]", "torque"]))
            for _ in range(n)]
    frame = full[-1][1]
    metric = [timed(lambda: flexarm.metrics(frame))[0] for _ in range(n)]
    steps = int(round(STOP / STEP))
    # The native cost of the same 5000 closed-loop steps (container's C loop and both FMUs),
    # measured by running with one output sample at the end only.
    native = [timed(lambda: lp.run(params, stop=STOP, output_interval=STOP, outputs=["theta"]))[0] for _ in range(n)]
    return {"instantiate_initialize_one_step": statistics.median(init), "run_sampled_every_step": statistics.median([w for w, _ in full]),
            "run_one_sample": statistics.median(native), "metrics": statistics.median(metric), "steps": steps}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    todo = flexarm.runs(GRID, laws=(1, 2), steps=(STEP,))
    n = len(todo)
    result = {"runs": n, "step": STEP, "stop": STOP, "cores": os.cpu_count(), "load_before": load()}
    flexarm.loop(step=STEP)  # the container, built once before any timing (forked workers inherit it)
    wall1, serial = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, processes=1, progress=False))
    result["load_after_serial"] = load()
    wall2, local = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, processes=2, progress=False))
    result["load_after_local"] = load()
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        cold, dask1 = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, client=client, progress=False))
        wall3, dask2 = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, client=client, progress=False))
    result["load_after_dask"] = load()
    for other in (local, dask1, dask2):
        pd.testing.assert_frame_equal(serial, other, check_exact=True)
    result.update(serial=wall1, local_2=wall2, dask_2_cold=cold, dask_2=wall3,
                  speedup_local=wall1 / wall2, speedup_dask=wall1 / wall3, identical=True,
                  ok_runs=int((serial["status"] == "ok").sum()), breakdown=breakdown(5 if QUICK else 20))
    try:
        result["uptime"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        pass
    b = result["breakdown"]
    per_run = wall1 / n
    lines = [
        "# Sweep benchmark (flexarm.sweep)", "",
        f"{n} closed-loop runs (J_h x m_payload x both laws, {STOP:g} s each at a {STEP * 1e3:g} ms step, outputs "
        f"sampled every step, the study's metrics), on a machine with {result['cores']} cores. "
        f"Load average before: {result['load_before'][0]:.2f} (1 min); {result.get('uptime', '')}.", "",
        "| where | wall | speedup over serial | target |", "|---|---|---|---|",
        f"| serial (1 process) | {wall1:.2f} s | 1 | |",
        f"| 2 local processes | {wall2:.2f} s | {wall1 / wall2:.2f}x | >= 1.8x: {'met' if wall1 / wall2 >= 1.8 else 'NOT met'} |",
        f"| Dask LocalCluster, 2 worker processes (warm) | {wall3:.2f} s | {wall1 / wall3:.2f}x | >= 1.6x: {'met' if wall1 / wall3 >= 1.6 else 'NOT met'} |",
        f"| the same, first sweep (workers build their container) | {cold:.2f} s | {wall1 / cold:.2f}x | |", "",
        "The three DataFrames are identical bit for bit (pandas assert_frame_equal, check_exact).", "",
        "Where one run's time goes (serial, medians):", "",
        f"- instantiate + initialize (the controller's Riccati design) + one step: {b['instantiate_initialize_one_step'] * 1e3:.2f} ms",
        f"- the {b['steps']} steps with one output sample at the end (the container's C loop and both FMUs): "
        f"{b['run_one_sample'] * 1e3:.2f} ms",
        f"- the same run sampling 4 outputs after every step (what the sweep does): {b['run_sampled_every_step'] * 1e3:.2f} ms, "
        f"so Python's per-sample calls cost {(b['run_sampled_every_step'] - b['run_one_sample']) * 1e3:.2f} ms",
        f"- the metrics: {b['metrics'] * 1e3:.2f} ms",
        f"- the whole sweep per run, serial: {per_run * 1e3:.2f} ms (pool, pickling and DataFrame: "
        f"{(per_run - b['run_sampled_every_step'] - b['metrics']) * 1e3:.2f} ms)", "",
        f"Load average after the serial, local and Dask sweeps: {result['load_after_serial'][0]:.2f}, "
        f"{result['load_after_local'][0]:.2f}, {result['load_after_dask'][0]:.2f}: other work on the machine's cores "
        "takes from the parallel runs first, so speedups measured on a loaded machine are lower bounds.",
    ]
    (OUT / "sweep.json").write_text(json.dumps(result, indent=1))
    (OUT / "sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
