"""The sweep benchmark: one flexarm.sweep of 400 closed-loop runs (5 s each, 1 ms step; J_h x
m_payload x both laws) serial, on 2 local processes and on a Dask LocalCluster of 2 worker
processes; the three results must be identical bit for bit. Then where one run's time goes
(instantiation and initialization with the Riccati design, the stepping loop, the metrics).
Beside the serial sweep, in the same run, the serial sweep of the reference revision (REFERENCE,
or `--reference REV`: checked out and its FMUs built on the spot), whose runs sampled the outputs
from Python after every step, each into a DataFrame, and instantiated the linearization's FMUs
anew: the reference of the target "a third of its serial time". `--no-reference` leaves it out.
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
from bench.load import busy_cores, core_scaling, parallel_verdict

QUICK = "--quick" in sys.argv
GRID = {"J_h": list(np.linspace(0.25, 2.5, 5 if QUICK else 20)), "m_payload": [0.05, 0.1, 0.2, 0.4, 0.8][:4 if QUICK else 10]}
GRID["m_payload"] = [0.05, 0.1, 0.2, 0.4] if QUICK else list(np.linspace(0.05, 0.5, 10))
STEP, STOP = 1e-3, 5.0
REFERENCE = "python-sampling"  # bench.table.NAMED_REVISIONS
THIRD = 0.37  # "about a third" of the reference's serial time, with a tenth of slack
ROUNDS = 1 if QUICK else 5  # times each sweep is timed (the figures are medians)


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


def pair_wall(f):
    """Wall seconds of f run twice at once, in this process and in a forked one that shares
    nothing with it: the work two cores give this sweep, with no coordination at all."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.write(write, repr(timed(f)[0]).encode())
        finally:
            os._exit(0)
    os.close(write)
    mine = timed(f)[0]
    os.waitpid(pid, 0)
    with os.fdopen(read) as pipe:
        other = float(pipe.read())
    return max(mine, other)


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


def arg_value(name, default):
    if name in sys.argv:
        i = sys.argv.index(name)
        if i + 1 >= len(sys.argv):
            sys.exit(f"{name} needs a value")
        return sys.argv[i + 1]
    return default


_REFERENCE_RUN = """
import json, sys, time
import flexarm
grid, step, stop, root = json.loads(sys.argv[1])
assert flexarm.__file__.startswith(root), f"flexarm imported from {flexarm.__file__}, not from {root}"
flexarm.loop(step=step)
c0, t0 = time.process_time(), time.perf_counter()
table = flexarm.sweep(grid, steps=(step,), stop=stop, processes=1, progress=False)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall": wall, "cpu": cpu, "runs": len(table), "ok_runs": int((table["status"] == "ok").sum())}))
"""


def reference_build(rev):
    """The reference revision checked out (bench.table's worktree) and its FMUs packaged into its
    fmus/ with a target directory of its own: (sha, checkout)."""
    from bench import table
    sha, path = table.baseline_checkout(rev)
    env = dict(os.environ, CARGO_TARGET_DIR=str(table.baseline_target(sha)))
    print(f"sweep: building the reference {rev} ...", flush=True)
    subprocess.run(["cargo", "run", "--quiet", "--release", "--bin", "package", "--", "fmus"], cwd=path, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    return sha, path


def reference_sweep(path):
    """The reference revision's serial sweep of GRID in a process of its own (its flexarm and its
    FMUs): wall and CPU seconds."""
    src = path / "python"
    env = dict(os.environ, PYTHONPATH=str(src), FLEXARM_FMUS=str(path / "fmus"))
    grid = {k: [float(v) for v in vs] for k, vs in GRID.items()}
    out = subprocess.run([sys.executable, "-c", _REFERENCE_RUN, json.dumps([grid, STEP, STOP, str(src)])], env=env,
                         cwd=path, check=True, text=True, stdout=subprocess.PIPE).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    todo = flexarm.runs(GRID, laws=(1, 2), steps=(STEP,))
    n = len(todo)
    result = {"runs": n, "step": STEP, "stop": STOP, "cores": os.cpu_count(), "load_before": load()}
    busy = result["busy"] = {}  # cores busy with other work before each timed part (bench.load)
    scaling = result["core_scaling"] = {}  # what two processes at once did before each parallel part
    reference = None if "--no-reference" in sys.argv else arg_value("--reference", REFERENCE)
    if reference:
        sha, path = reference_build(reference)
        busy["reference"] = busy_cores()
        result["reference"] = {"rev": reference, "sha": sha, "load_before": load()}
        result["reference"].update(reference_sweep(path))
    flexarm.loop(step=STEP)  # the container, built once before any timing (forked workers inherit it)

    def sweep(**where):
        return flexarm.sweep(GRID, steps=(STEP,), stop=STOP, progress=False, **where)

    # ROUNDS rounds, each the serial, local and Dask sweeps one after the other, so that each
    # speedup is a ratio of times taken seconds apart (the median of the rounds'); every sweep
    # linearizes its designs anew (forked workers would inherit the serial sweep's kept operating
    # points, Dask workers their own). Each round starts its own cluster after the serial and
    # local sweeps and closes it after the Dask ones, so that an idle cluster's threads (its
    # heartbeats and monitors) take nothing from the sweeps that are not Dask's.
    from dask.distributed import Client, LocalCluster
    scaling["before"] = core_scaling()
    times = {part: {"wall": [], "cpu": []} for part in ("serial", "local", "dask")}
    times["pair"] = {"wall": []}  # two serial sweeps at once (pair_wall)
    times["dask"]["client_cpu"] = []  # this process: the client and the LocalCluster's scheduler
    sweep(processes=1)  # untimed: the first sweep in a process pays its lazy imports and first calls
    busy["serial"], cold = busy_cores(), None
    for _ in range(ROUNDS):
        flexarm.stability.clear_memo()
        c0 = time.process_time()
        wall, serial = timed(lambda: sweep(processes=1))
        times["serial"]["wall"].append(wall)
        times["serial"]["cpu"].append(time.process_time() - c0)
        flexarm.stability.clear_memo()
        times["pair"]["wall"].append(pair_wall(lambda: sweep(processes=1)))
        flexarm.stability.clear_memo()
        c0, k0 = time.process_time(), children_cpu()
        wall, local = timed(lambda: sweep(processes=2))
        times["local"]["wall"].append(wall)
        times["local"]["cpu"].append(time.process_time() - c0 + children_cpu() - k0)
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
                Client(cluster) as client:
            first, dask1 = timed(lambda: sweep(client=client))  # ships the FMUs, imports flexarm
            cold = first if cold is None else cold
            client.run(flexarm.stability.clear_memo)
            w0, c0 = workers_cpu(client), time.process_time()
            wall, dask2 = timed(lambda: sweep(client=client))
            times["dask"]["client_cpu"].append(time.process_time() - c0)
            times["dask"]["wall"].append(wall)
            times["dask"]["cpu"].append(workers_cpu(client) - w0)
    scaling["after"] = core_scaling()
    result["load_after_sweeps"] = load()
    result["rounds"] = times
    busy["local"] = busy["dask"] = busy["serial"]
    (wall1, wall2, wall3), (cpu1, cpu2, cpu3) = ([statistics.median(times[p][kind]) for p in ("serial", "local", "dask")]
                                                 for kind in ("wall", "cpu"))
    speedup = {p: statistics.median(s / w for s, w in zip(times["serial"]["wall"], times[p]["wall"]))
               for p in ("local", "dask")}
    # The parallel verdicts need the two serial sweeps at once, run in the same rounds on the same
    # work, to show two whole cores: a host that takes the cores' time or caches would fail a
    # figure the code meets. The tight-loop probes at either end are reported beside them.
    ceiling = statistics.median(2 * s / w for s, w in zip(times["serial"]["wall"], times["pair"]["wall"]))
    for other in (local, dask1, dask2):
        pd.testing.assert_frame_equal(serial, other, check_exact=True)
    cpu_client = statistics.median(times["dask"]["client_cpu"])
    result.update(cpu_serial=cpu1, cpu_local_2=cpu2, cpu_dask_2_workers=cpu3, cpu_dask_client=cpu_client,
                  projected_local=2 * cpu1 / cpu2, projected_dask=2 * cpu1 / (cpu3 + cpu_client))
    result.update(serial=wall1, local_2=wall2, dask_2_cold=cold, dask_2=wall3,
                  speedup_local=speedup["local"], speedup_dask=speedup["dask"], pair_scaling=ceiling, identical=True,
                  ok_runs=int((serial["status"] == "ok").sum()))
    busy["breakdown"] = busy_cores()
    result["breakdown"] = breakdown(5 if QUICK else 20)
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
        f"| 2 local processes | {wall2:.2f} s | {speedup['local']:.2f}x | >= 1.85x: {parallel_verdict(speedup['local'], 1.85, ceiling)} |",
        f"| Dask LocalCluster, 2 worker processes (warm) | {wall3:.2f} s | {speedup['dask']:.2f}x | >= 1.7x: {parallel_verdict(speedup['dask'], 1.7, ceiling)} |",
        f"| the same, first sweep (workers build their container) | {cold:.2f} s | {wall1 / cold:.2f}x | |", "",
        "The three DataFrames are identical bit for bit (pandas assert_frame_equal, check_exact).", "",
        ("The sweeps ran once each. " if ROUNDS == 1 else f"The sweeps ran in {ROUNDS} rounds of serial, local and "
         "Dask, one after the other: the times are the medians, a speedup the median of the rounds' ratios. ")
        + (f"Just before and just after the rounds, two processes started together did {scaling['before']:.2f}x and "
           f"{scaling['after']:.2f}x the work of one alone in the same time (bench.load.core_scaling; 2 where the "
           "machine has its two cores to itself, on a loop that fits in their caches)."
           if None not in scaling.values() else "")
        + (f" Two serial sweeps at once, in two processes sharing nothing, did {ceiling:.2f}x the work of one (the "
           "median of the rounds' 2 x serial / their wall): what the two cores gave this work itself, with no "
           "coordination to pay for."), "",
    ]
    ref = result.get("reference")
    if ref:
        lines += [
            f"The same {n} runs serial on the reference revision {ref['rev']} ({ref['sha'][:7]}: the outputs sampled from "
            "Python after every step, a DataFrame a run, the linearization's FMUs instantiated a run; its FMUs built "
            f"in this run), just before the serial sweep above: {ref['wall']:.2f} s wall, {ref['cpu']:.2f} s CPU "
            f"(load average {ref['load_before'][0]:.2f} before it). This tree's serial sweep takes "
            f"{wall1 / ref['wall']:.3f} of its wall time and {cpu1 / ref['cpu']:.3f} of its CPU time (target: about a "
            f"third, <= {THIRD:.2f}: {'met' if cpu1 / ref['cpu'] <= THIRD else 'NOT met'} by CPU time).", ""]
    lines += [

        "Wall-clock speedups need the machine to itself. What does not depend on the load is the CPU time each "
        f"sweep consumed: serial {cpu1:.2f} s; on 2 local processes {cpu2:.2f} s in all (parent and workers); on the "
        f"2 Dask workers {cpu3:.2f} s, and {cpu_client:.2f} s more in the client's process, where the LocalCluster's "
        "scheduler runs (both on the same 2 cores). With the work spread evenly over 2 idle "
        f"cores ({n} runs of ~{cpu1 / n * 1e3:.0f} ms, in {len(sys.modules['flexarm.sweep']._batches(todo, 2))} batches of "
        "decreasing size), the speedup is at most 2 x serial CPU / "
        f"parallel CPU: {2 * cpu1 / cpu2:.2f}x on local processes, {2 * cpu1 / (cpu3 + cpu_client):.2f}x on Dask.", "",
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
        f"Load average after the sweeps: {result['load_after_sweeps'][0]:.2f}: other work on the machine's cores "
        "takes from the parallel runs first, so speedups measured on a loaded machine are lower bounds.",
    ]
    (OUT / "sweep.json").write_text(json.dumps(result, indent=1))
    (OUT / "sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
