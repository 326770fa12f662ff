"""The side-by-side benchmark, the Python half: reads the native numbers that
`cargo bench --bench native` wrote (bench/out/native.json), runs the same closed loop through fmpy
(container FMU and a plain FMU2Slave Python loop) and as a straightforward SciPy solve_ivp
implementation (bench/scipy_arm.py), and writes bench/out/results.md, results.json,
work_precision.png and scaling.png. Run by bench/run.sh after the native bench."""
import json
import pathlib
import statistics
import sys
import tempfile
import time

import fmpy
import matplotlib
import numpy as np
from fmpy.fmi2 import FMU2Slave

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
FMUS = ROOT / "fmus"
import flexarm
from bench import scipy_arm

QUICK = "--quick" in sys.argv
CASES = [(2.0, "computed_torque", 1e-3), (2.0, "composite", 1e-3), (0.0, "computed_torque", 2e-4),
         (0.0, "composite", 2e-6)]
LAWS = {"computed_torque": 1, "composite": 2}
MEASURED = ["theta", "theta_dot", "delta[1]", "delta[2]", "delta_dot[1]", "delta_dot[2]"]


def timed(f, repeat=1):
    walls, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def fmpy_python_loop(J_h, law, h, t_end):
    """Plant and controller as two FMU2Slave instances, every value exchanged each step in Python."""
    out = {}
    for role, name in (("plant", "FlexibleArm"), ("controller", "ArmController")):
        path = FMUS / f"{name}.fmu"
        md = fmpy.read_model_description(path)
        unzip = fmpy.extract(path)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=role)
        fmu.instantiate()
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        out[role] = (fmu, vrs)
    plant, pv = out["plant"]
    ctrl, cv = out["controller"]
    plant.setReal([pv["J_h"]], [J_h])
    plant.setInteger([pv["model"]], [1])  # the paper's equations, scipy_arm's (the FMU's default is full)
    ctrl.setReal([cv["J_h"]], [J_h])
    ctrl.setInteger([cv["law"]], [LAWS[law]])
    for fmu in (plant, ctrl):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    p_out = [pv[n] for n in MEASURED]
    c_in = [cv[n] for n in MEASURED]
    c_torque, p_torque = [cv["torque"]], [pv["torque"]]
    steps = int(round(t_end / h))
    t0 = time.perf_counter()
    for i in range(steps):
        t = i * h
        y = plant.getReal(p_out)
        ctrl.setReal(c_in, y)
        plant.setReal(p_torque, ctrl.getReal(c_torque))
        plant.doStep(t, h)
        ctrl.doStep(t, h)
    wall = time.perf_counter() - t0
    y = plant.getReal(p_out)
    for fmu in (plant, ctrl):
        fmu.terminate()
        fmu.freeInstance()
    return wall, steps, y


def main():
    native = json.loads((OUT / "native.json").read_text())
    results = {"native": native}
    cases = []
    scipy_ref_tol = dict(method="DOP853", rtol=1e-12, atol=1e-16)
    with tempfile.TemporaryDirectory() as tmp:
        for (J_h, law, h), nat in zip(CASES, native["cases"]):
            assert nat["law"] == law and nat["J_h"] == J_h
            c = {"J_h": J_h, "law": law, "h": h, "native_wall": nat["wall"] * 5.0 / native["horizon"],
                 "native_steps_per_s": nat["steps_per_s"], "native_step_median": nat["step_median"],
                 "floor": nat["floor"] * 5.0 / native["horizon"]}
            arm = scipy_arm.Arm(J_h, law)
            # SciPy, RK45 at the FMU's default tolerance (rtol 1e-6, atol 1e-10); the stiff J_h = 0
            # composite loop (fast pole 3.1e5 rad/s) over 0.5 s only, scaled to 5 s.
            horizon = 0.5 if (J_h == 0.0 and law == "composite") or QUICK else 5.0
            wall, sol = timed(lambda: arm.closed_loop(horizon, "RK45", 1e-6, 1e-10), repeat=1 if horizon < 5 else 3)
            ref = arm.closed_loop(horizon, **scipy_ref_tol)
            c.update(scipy_horizon=horizon, scipy_wall=wall * 5.0 / horizon, scipy_nfev=int(sol.nfev),
                     scipy_err_theta=abs(sol.y[0, -1] - ref.y[0, -1]), scipy_err_delta1=abs(sol.y[1, -1] - ref.y[1, -1]))
            if horizon == 5.0:
                # The sampled loop (FMUs) against the continuous one (SciPy): the hold, not the integrators.
                c.update(hold_effect_theta=abs(nat["theta_end"] - ref.y[0, -1]),
                         hold_effect_delta1=abs(nat["delta1_end"] - ref.y[1, -1]))
            # fmpy container FMU: the study's native master loop.
            fmus = (str(FMUS / "FlexibleArm.fmu"), str(FMUS / "ArmController.fmu"))
            flexarm.loop(*fmus, step=h)  # built once, outside the timing
            t_cont = 0.5 if QUICK else 5.0
            wall, res = timed(lambda: flexarm.closed_loop(*fmus, parameters={"J_h": J_h, "law": law, "model": 1}, step=h,
                                                          stop=t_cont, output_interval=max(h, 1e-3)))
            c.update(container_wall=wall * 5.0 / t_cont, container_horizon=t_cont)
            # Plain fmpy FMU2Slave loop in Python.
            t_py = {1e-3: 5.0, 2e-4: 1.0, 2e-6: 0.02}[h] * (0.1 if QUICK else 1.0)
            wall, steps, y = fmpy_python_loop(J_h, law, h, t_py)
            per_native = nat["wall"] / nat["steps"]
            c.update(python_loop_horizon=t_py, python_loop_wall=wall * 5.0 / t_py, python_loop_steps=steps,
                     python_loop_us_per_step=wall / steps * 1e6, fmu_share_python_loop=per_native * steps / wall,
                     fmu_share_container=c["native_wall"] / c["container_wall"])
            c["ratio_scipy_native"] = c["scipy_wall"] / c["native_wall"]
            c["ratio_container_native"] = c["container_wall"] / c["native_wall"]
            c["ratio_python_native"] = c["python_loop_wall"] / c["native_wall"]
            c["ratio_native_floor"] = c["native_wall"] / c["floor"]
            cases.append(c)
            print(f"J_h = {J_h:g} {law:15s} h = {h:g}: native {c['native_wall']:.4f} s, container {c['container_wall']:.3f} s, "
                  f"python loop {c['python_loop_wall']:.2f} s (5 s equiv.), SciPy RK45 {c['scipy_wall']:.3f} s; "
                  f"SciPy/native {c['ratio_scipy_native']:.0f}x", flush=True)
    results["cases"] = cases
    results["work_precision"] = work_precision(native)
    plots(native, results["work_precision"])
    (OUT / "results.json").write_text(json.dumps(results, indent=1))
    write_markdown(native, results)
    print((OUT / "results.md").read_text())


def work_precision(native):
    """SciPy RK45 and DOP853 beside the FMU's integrator, (a) on the plant alone (the same ODE), (b) on the
    closed loop J_h = 2 composite (SciPy continuous, the FMUs sampled at 1 ms: each against its own
    tight reference)."""
    wp = {"open": {}, "closed": {}}
    tols = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12]
    arm = scipy_arm.Arm(2.0, "composite")
    ref = arm.open_loop(1.0, 5.0, "DOP853", 1e-13, 1e-17)
    ref_y = (ref.y[0, -1], ref.y[1, -1])
    wp["open"]["reference"] = ref_y
    fmu_ref = next(r for r in native["work_precision_open_loop"] if r["rtol"] == 1e-12)
    wp["open"]["fmu_1e-12_vs_scipy_reference"] = (abs(fmu_ref["theta"] - ref_y[0]), abs(fmu_ref["delta1"] - ref_y[1]))
    wp["open"]["FMU Dopri5"] = [(r["rtol"], r["wall"], abs(r["theta"] - ref_y[0]), abs(r["delta1"] - ref_y[1]))
                                for r in native["work_precision_open_loop"]]
    for method in ("RK45", "DOP853"):
        rows = []
        for tol in tols:
            wall, sol = timed(lambda: arm.open_loop(1.0, 5.0, method, tol, tol * 1e-4), repeat=1 if QUICK else 3)
            rows.append((tol, wall, abs(sol.y[0, -1] - ref_y[0]), abs(sol.y[1, -1] - ref_y[1]), int(sol.nfev)))
        wp["open"][method] = rows
    cref = arm.closed_loop(5.0, "DOP853", 1e-13, 1e-17)
    wp["closed"]["FMU Dopri5"] = [(r["rtol"], r["wall"], r["err_theta"], r["err_delta1"]) for r in native["work_precision"]]
    for method in ("RK45", "DOP853"):
        rows = []
        for tol in tols[:8]:
            wall, sol = timed(lambda: arm.closed_loop(5.0, method, tol, tol * 1e-4), repeat=1)
            rows.append((tol, wall, abs(sol.y[0, -1] - cref.y[0, -1]), abs(sol.y[1, -1] - cref.y[1, -1]), int(sol.nfev)))
        wp["closed"][method] = rows
    return wp


def plots(native, wp):
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    floor = 1e-17
    for row, (key, title) in enumerate((("open", "plant alone, T = 1 N m held, J_h = 2, 5 s (same ODE)"),
                                        ("closed", "closed loop J_h = 2 composite, 5 s (FMU: 1 ms hold; SciPy: continuous)"))):
        for col, (idx, var) in enumerate(((2, "theta"), (3, "delta_1"))):
            ax = axes[row, col]
            for name, style in (("FMU Dopri5", "o-"), ("RK45", "s--"), ("DOP853", "^--")):
                rows = wp[key][name]
                ax.loglog([r[1] for r in rows], [max(r[idx], floor) for r in rows], style, label=name)
                for r in rows[::3]:
                    ax.annotate(f"{r[0]:.0e}", (r[1], max(r[idx], floor)), fontsize=6)
            ax.set_xlabel("wall time [s]")
            ax.set_ylabel(f"|error of {var} at t = 5 s|")
            ax.set_title(title, fontsize=8)
            ax.grid(True, which="both", lw=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("Work-precision (labels: rtol; errors below 1e-17 drawn at 1e-17). 2-core machine")
    fig.tight_layout()
    fig.savefig(OUT / "work_precision.png", dpi=120)

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    sc = native["scaling"]
    ax = axes[0, 0]
    rows = [r for r in sc if r["kind"] == "time"]
    ax.loglog([r["t_end"] for r in rows], [r["wall"] for r in rows], "o-")
    ax.set_xlabel("simulated time [s]")
    ax.set_ylabel("wall time [s]")
    ax.set_title("closed loop J_h = 2 composite, h = 1 ms", fontsize=9)
    ax = axes[0, 1]
    rows = [r for r in sc if r["kind"] == "step"]
    ax.loglog([r["h"] for r in rows], [r["wall"] / r["t_end"] for r in rows], "o-", label="wall per simulated s")
    ax.loglog([r["h"] for r in rows], [r["wall"] / r["steps"] for r in rows], "s--", label="wall per step")
    ax.set_xlabel("communication step [s]")
    ax.set_ylabel("[s]")
    ax.legend(fontsize=7)
    ax.set_title("closed loop J_h = 2 composite vs communication step", fontsize=9)
    ax = axes[1, 0]
    rows = native["work_precision_open_loop"]
    ax.loglog([r["rtol"] for r in rows], [r["wall"] for r in rows], "o-", label="plant alone, 50 steps of 0.1 s")
    rows = native["work_precision"]
    ax.loglog([r["rtol"] for r in rows], [r["wall"] for r in rows], "s-", label="closed loop, 5000 steps of 1 ms")
    ax.set_xlabel("relative tolerance (fmi2SetupExperiment)")
    ax.set_ylabel("wall time for 5 s [s]")
    ax.legend(fontsize=7)
    ax.set_title("cost vs tolerance", fontsize=9)
    ax = axes[1, 1]
    sw = native["sweep"]
    ax.bar([f"{r['threads']} thread(s)" for r in sw], [r["steps"] / r["wall"] for r in sw])
    ax.set_ylabel("communication steps / s")
    ax.set_title(f"sweep: 40 J_h x 2 laws, {sw[0]['t_end']} s each", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "scaling.png", dpi=120)


def write_markdown(native, results):
    L = ["# Benchmark results", "",
         f"Machine: {native['cores']} cores. Native: `cargo bench --bench native`; the rest: `bench/bench.py`; "
         "both run by `bash bench/run.sh`. Medians; times for 5 s of simulated time unless noted.", ""]
    L += ["## Plant alone, one communication step (J_h = 2, composite-law torque, default tolerance)", "",
          "| h | fmi2SetReal | fmi2DoStep | fmi2GetReal (6) | all three | p90 all |", "|---|---|---|---|---|---|"]
    for p in native["plant"]:
        L.append(f"| {p['h']:g} s | {p['set_median']*1e9:.0f} ns | {p['dostep_median']*1e9:.0f} ns | "
                 f"{p['get_median']*1e9:.0f} ns | {p['all_median']*1e9:.0f} ns | {p['all_p90']*1e9:.0f} ns |")
    L += ["", f"Each timed piece includes one timer read ({native['timer_overhead_s']*1e9:.0f} ns).", ""]
    L += ["## Closed loop, 5 s, every value exchanged each step", "",
          "| case | h | native | steps/s | step median | container (fmpy) | fmpy Python loop | SciPy RK45 | "
          "floor | SciPy/native | container/native | Python loop/native | native/floor | FMUs' share of the Python loop |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in results["cases"]:
        L.append(f"| J_h = {c['J_h']:g}, {c['law']} | {c['h']:g} | {c['native_wall']:.4f} s | {c['native_steps_per_s']:.3g} | "
                 f"{c['native_step_median']*1e6:.2f} us | {c['container_wall']:.3f} s | {c['python_loop_wall']:.2f} s"
                 f"{'*' if c['python_loop_horizon'] < 5 else ''} | {c['scipy_wall']:.3f} s{'*' if c['scipy_horizon'] < 5 else ''} | "
                 f"{c['floor']:.4f} s | {c['ratio_scipy_native']:.0f}x | {c['ratio_container_native']:.1f}x | "
                 f"{c['ratio_python_native']:.0f}x | {c['ratio_native_floor']:.1f}x | {c['fmu_share_python_loop']*100:.1f} % |")
    L += ["", "\\* measured over a shorter horizon and scaled to 5 s.", "",
          "SciPy solves the continuous loop (law inside the right-hand side) at rtol 1e-6, atol 1e-10 (the FMUs' "
          "default); its error at the horizon against DOP853 at rtol 1e-12:", ""]
    for c in results["cases"]:
        extra = ""
        if "hold_effect_theta" in c:
            extra = (f"; the FMUs' sampled loop differs from the continuous one by {c['hold_effect_theta']:.1e} (theta), "
                     f"{c['hold_effect_delta1']:.1e} (delta_1): the hold, not the integrators")
        L.append(f"- J_h = {c['J_h']:g}, {c['law']}: theta {c['scipy_err_theta']:.1e}, delta_1 {c['scipy_err_delta1']:.1e}, "
                 f"{c['scipy_nfev']} evaluations{extra}")
    wp = results["work_precision"]
    L += ["", "## Work-precision (work_precision.png)", "",
          f"Plant alone (same ODE for all), error at 5 s against SciPy DOP853 at rtol 1e-13; the FMU at rtol 1e-12 "
          f"differs from that reference by {wp['open']['fmu_1e-12_vs_scipy_reference'][0]:.1e} (theta), "
          f"{wp['open']['fmu_1e-12_vs_scipy_reference'][1]:.1e} (delta_1) (Gauss vs adaptive quadrature of the matrices).", "",
          "| rtol | FMU wall | FMU err theta | FMU err delta_1 | RK45 wall | RK45 err theta | DOP853 wall | DOP853 err theta |",
          "|---|---|---|---|---|---|---|---|"]
    for f, r, d in zip(wp["open"]["FMU Dopri5"], wp["open"]["RK45"], wp["open"]["DOP853"]):
        L.append(f"| {f[0]:.0e} | {f[1]*1e6:.1f} us | {f[2]:.1e} | {f[3]:.1e} | {r[1]*1e3:.1f} ms | {r[2]:.1e} | "
                 f"{d[1]*1e3:.1f} ms | {d[2]:.1e} |")
    L += ["", "Closed loop J_h = 2 composite (FMU: sampled at 1 ms, against itself at rtol 1e-12; SciPy: continuous, "
          "against DOP853 at 1e-13):", "",
          "| rtol | FMU wall | FMU err theta | FMU err delta_1 | RK45 wall | RK45 err theta | DOP853 wall | DOP853 err theta |",
          "|---|---|---|---|---|---|---|---|"]
    for f, r, d in zip(wp["closed"]["FMU Dopri5"], wp["closed"]["RK45"], wp["closed"]["DOP853"]):
        L.append(f"| {f[0]:.0e} | {f[1]*1e3:.2f} ms | {f[2]:.1e} | {f[3]:.1e} | {r[1]*1e3:.0f} ms | {r[2]:.1e} | "
                 f"{d[1]*1e3:.0f} ms | {d[2]:.1e} |")
    L += ["", "## Scaling (scaling.png)", ""]
    for r in native["scaling"]:
        L.append(f"- {r['kind']}: T = {r['t_end']:g} s, h = {r['h']:g} s: {r['wall']:.4f} s, "
                 f"{r['wall']/r['steps']*1e6:.2f} us/step")
    for r in native["sweep"]:
        L.append(f"- sweep (80 runs over {r['t_end']} s, {r['steps']} steps), {r['threads']} thread(s): {r['wall']:.3f} s, "
                 f"{r['steps']/r['wall']:.3g} steps/s")
    L += ["", "## Targets", ""]
    for t in native["targets"]:
        L.append(f"- [{'met' if t['met'] else 'NOT met'}] {t['target']}: {t['value']}")
    worst = min(c["ratio_scipy_native"] for c in results["cases"])
    L.append(f"- [{'met' if worst >= 100 else 'NOT met'}] closed loop 5 s natively >= 100x faster than SciPy RK45 "
             f"(same tolerance setting): worst case {worst:.0f}x")
    share = max(c["fmu_share_python_loop"] for c in results["cases"])
    L.append(f"- [{'met' if share < 0.25 else 'NOT met'}] through fmpy's Python loop the FMUs' own share < 1/4: "
             f"at most {share*100:.1f} %")
    (OUT / "results.md").write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
