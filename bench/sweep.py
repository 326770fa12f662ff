"""The sweep benchmark: one flexarm.sweep of 400 closed-loop runs (5 s each, 1 ms step; J_h x
m_payload x both laws) serial, on 2 local processes and on a Dask LocalCluster of 2 worker
processes; the three results must be identical bit for bit. Then where one run's time goes
(instantiation and initialization with the Riccati design, the stepping loop, the metrics).
Writes bench/out/sweep.md and sweep.json. Run by bench/run.sh; alone: python -m bench.sweep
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
import flexarm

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


def cpu_timed(f):
    """CPU seconds of this process (the FMUs run in it): what a run costs whatever else runs."""
    t0 = time.process_time()
    out = f()
    return time.process_time() - t0, out


def children_cpu():
    t = os.times()
    return t.children_user + t.children_system


def workers_cpu(client):
    def cpu():
        import psutil
        t = psutil.Process().cpu_times()
        return t.user + t.system
    return sum(client.run(cpu).values())


def fmu_alone(path, n):
    """CPU time of instantiate + initialize + free of one FMU by itself (the controller's
    initialization is its Riccati design)."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="alone")

    def once():
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.terminate()
        slave.fmi2FreeInstance(slave.component)
    once()
    return statistics.median(cpu_timed(once)[0] for _ in range(n))


def breakdown(n=20):
    """Per run, serial in this process: instantiate + initialize (controller's Riccati design) +
    one step; the whole run with the sampling of the outputs; the metrics."""
    lp = flexarm.loop(step=STEP)
    params = {"J_h": 1.0, "law": 2}
    init = [cpu_timed(lambda: lp.run(params, stop=STEP, output_interval=STEP, outputs=["theta", "delta[1]", "delta[2]"]))[0]
            for _ in range(n)]
    full = [cpu_timed(lambda: lp.run(params, stop=STOP, output_interval=STEP, outputs=["theta", "delta[1]", "delta[2]", "torque"]))
            for _ in range(n)]
    frame = full[-1][1]
    metric = [cpu_timed(lambda: (flexarm.stability.clear_memo(), flexarm.metrics(frame)))[0] for _ in range(n)]
    steps = int(round(STOP / STEP))
    # The native cost of the same 5000 closed-loop steps (container's C loop and both FMUs),
    # measured by running with one output sample at the end only.
    native = [cpu_timed(lambda: lp.run(params, stop=STOP, output_interval=STOP, outputs=["theta"]))[0] for _ in range(n)]
    # The same sampling from Python, a ctypes call per step (the loop's other way, bit for bit the same).
    python_loop = flexarm.Loop(lp.plant, lp.controller, STEP)
    python_loop.sampling = "python"
    per_step = [cpu_timed(lambda: python_loop.run(params, stop=STOP, output_interval=STEP,
                                                  outputs=["theta", "delta[1]", "delta[2]", "torque"]))[0]
                for _ in range(n)]
    # Each from a cold memo (stability keeps the operating point of every design it linearized).
    spectral = [cpu_timed(lambda: (flexarm.stability.clear_memo(), flexarm.metrics(frame, spectral=True)))[0]
                for _ in range(n)]
    no_spectral = [cpu_timed(lambda: flexarm.metrics(frame, spectral=False))[0] for _ in range(n)]
    design = fmu_alone(flexarm.controller_fmu(), n)
    plant_init = fmu_alone(flexarm.plant_fmu(), n)
    return {"controller_alone": design, "plant_alone": plant_init, "instantiate_initialize_one_step": statistics.median(init), "run_sampled_every_step": statistics.median([w for w, _ in full]),
            "run_one_sample": statistics.median(native), "metrics": statistics.median(metric), "steps": steps,
            "run_sampled_every_step_from_python": statistics.median(per_step),
            "metrics_spectral_radius": statistics.median(spectral) - statistics.median(no_spectral),
            "native_sampler": flexarm._native.sampler() is not None}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    todo = flexarm.runs(GRID, laws=(1, 2), steps=(STEP,))
    n = len(todo)
    result = {"runs": n, "step": STEP, "stop": STOP, "cores": os.cpu_count(), "load_before": load()}
    flexarm.loop(step=STEP)  # the container, built once before any timing (forked workers inherit it)
    c0 = time.process_time()
    wall1, serial = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, processes=1, progress=False))
    cpu1 = time.process_time() - c0
    result["load_after_serial"] = load()
    c0, k0 = time.process_time(), children_cpu()
    # Every sweep linearizes its designs anew: the forked workers would inherit the serial
    # sweep's kept operating points, and the Dask workers the first Dask sweep's.
    flexarm.stability.clear_memo()
    wall2, local = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, processes=2, progress=False))
    cpu2 = time.process_time() - c0 + children_cpu() - k0
    result["load_after_local"] = load()
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        cold, dask1 = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, client=client, progress=False))
        client.run(flexarm.stability.clear_memo)
        w0 = workers_cpu(client)
        wall3, dask2 = timed(lambda: flexarm.sweep(GRID, steps=(STEP,), stop=STOP, client=client, progress=False))
        cpu3 = workers_cpu(client) - w0
    result["load_after_dask"] = load()
    for other in (local, dask1, dask2):
        pd.testing.assert_frame_equal(serial, other, check_exact=True)
    result.update(cpu_serial=cpu1, cpu_local_2=cpu2, cpu_dask_2_workers=cpu3,
                  projected_local=2 * cpu1 / cpu2, projected_dask=2 * cpu1 / cpu3)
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
        f"| 2 local processes | {wall2:.2f} s | {wall1 / wall2:.2f}x | >= 1.85x: {'met' if wall1 / wall2 >= 1.85 else 'NOT met'} |",
        f"| Dask LocalCluster, 2 worker processes (warm) | {wall3:.2f} s | {wall1 / wall3:.2f}x | >= 1.7x: {'met' if wall1 / wall3 >= 1.7 else 'NOT met'} |",
        f"| the same, first sweep (workers build their container) | {cold:.2f} s | {wall1 / cold:.2f}x | |", "",
        "The three DataFrames are identical bit for bit (pandas assert_frame_equal, check_exact).", "",
        "Wall-clock speedups need the machine to itself. What does not depend on the load is the CPU time each "
        f"sweep consumed: serial {cpu1:.2f} s; on 2 local processes {cpu2:.2f} s in all (parent and workers); on the "
        f"2 Dask workers {cpu3:.2f} s (the client's own share not counted). With the work spread evenly over 2 idle "
        f"cores ({n} runs of ~{cpu1 / n * 1e3:.0f} ms, in about 8 batches a worker), the speedup is at most 2 x serial CPU / "
        f"parallel CPU: {2 * cpu1 / cpu2:.2f}x on local processes, {2 * cpu1 / cpu3:.2f}x on Dask.", "",
        "Where one run's time goes (serial, CPU time, medians):", "",
        f"- reset + initialize (the controller's Riccati design) + one step, both FMUs in the container (a run "
        "reuses the container's instance through fmi2Reset; a new instance costs about 3.5 ms more): "
        f"{b['instantiate_initialize_one_step'] * 1e3:.2f} ms; of which, measured alone, the controller's instantiate + "
        f"initialize (its Riccati design) {b['controller_alone'] * 1e3:.3f} ms and the plant's {b['plant_alone'] * 1e3:.3f} ms "
        "(the rest: the container and Python)",
        f"- the {b['steps']} steps with one output sample at the end (the container's C loop and both FMUs): "
        f"{b['run_one_sample'] * 1e3:.2f} ms",
        f"- the same run sampling 4 outputs after every step (what the sweep does), in the native sampling loop "
        f"(python/flexarm/_sampler.c{'' if b['native_sampler'] else ': NOT available here, sampled from Python'}): "
        f"{b['run_sampled_every_step'] * 1e3:.2f} ms, {b['run_sampled_every_step'] / b['run_one_sample']:.2f}x the native "
        f"loop's (target <= 1.5x: {'met' if b['run_sampled_every_step'] <= 1.5 * b['run_one_sample'] else 'NOT met'})",
        f"- the same sampling from Python (a ctypes call per step, the same samples bit for bit): "
        f"{b['run_sampled_every_step_from_python'] * 1e3:.2f} ms, {b['run_sampled_every_step_from_python'] / b['run_one_sample']:.2f}x",
        f"- the metrics and verdicts: {b['metrics'] * 1e3:.2f} ms, of which the sampled loop's spectral radius (both FMUs "
        f"instantiated, initialized and differentiated at the target) {b['metrics_spectral_radius'] * 1e3:.2f} ms",
        f"- the whole sweep per run, serial: {cpu1 / n * 1e3:.2f} ms CPU ({per_run * 1e3:.2f} ms wall)", "",
        f"Load average after the serial, local and Dask sweeps: {result['load_after_serial'][0]:.2f}, "
        f"{result['load_after_local'][0]:.2f}, {result['load_after_dask'][0]:.2f}: other work on the machine's cores "
        "takes from the parallel runs first, so speedups measured on a loaded machine are lower bounds.",
    ]
    (OUT / "sweep.json").write_text(json.dumps(result, indent=1))
    (OUT / "sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
