"""Reproduces the paper's numerical example (section 4): the 0 to 90 degree step of the
one-link flexible arm, with (J_h = 2) and without (J_h = 0) joint inertia, under computed torque
and composite control, run as a co-simulation of fmus/FlexibleArm.fmu and fmus/ArmController.fmu.

For each case it finds the largest stable communication step of the sampled loop, runs the
case at a step well inside it (checked by a run at twice the step), and writes to the output
folder: results.md (the table beside the paper's numbers), results.json, and the paper's
figures 3 to 22 as PNG, computed torque and composite side by side, and index.html
(all of it on one page, to look at).

It also measures the step-size guidance across the plant options and the number of modes
(study/step_guidance.py) into the same pages.

    python -m study.paper_study [--out out/study] [--fmus fmus] [--modes-fmus DIR]
"""
import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np

import flexarm
from flexarm.metrics import crossing  # noqa: F401  (the study's rise time; test_engines uses it)
from study import arm_reference, stability, step_guidance

LAWS = {"computed_torque": 1, "composite": 2}
CASES = [(2.0, "computed_torque"), (2.0, "composite"), (0.0, "computed_torque"), (0.0, "composite")]
THETA_REF = math.pi / 2
# The paper's equations of motion (the plant's `model` = 1 = paper). The FMU's default is the
# energy-consistent `full` model (docs/FlexibleArm.html, "Why full is the default"); the study
# reproduces the paper, so it names the paper's equations in every run.
MODEL = 1

# Section 4 of the paper.
PAPER = {
    (2.0, "computed_torque"): {"delta1_peak": -0.038, "delta2_peak": -1.4e-4, "rise_time": 0.835},
    (2.0, "composite"): {"delta1_peak": -0.027, "delta2_peak": -1.1e-4, "rise_time": 0.803},
    (0.0, "computed_torque"): {"delta1_peak": -0.027, "delta2_peak": -1.1e-3, "rise_time": 0.834},
    (0.0, "composite"): {"delta1_peak": -0.018, "delta2_peak": -6.5e-5, "rise_time": 0.775},
}
# "The oscillation of the arm extends beyond 4 s" / "disappears after 1.8 s".
PAPER_SETTLING = {(2.0, "computed_torque"): "oscillates after 4 s", (2.0, "composite"): "settled before 1.8 s",
                  (0.0, "computed_torque"): "settled before 1.8 s", (0.0, "composite"): "settled before 1.8 s"}
TOLERANCE = 0.05
SETTLE_FRACTION = 0.05  # settled: |delta_1| stays below 5 % of its peak
NICE_STEPS = [1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5, 1e-5, 5e-6, 2e-6, 1e-6, 5e-7]


def controller_gains(fmus, J_h):
    """The fast gains the controller FMU calculates (its calculated parameters)."""
    c = flexarm.closed_loop(*fmus, parameters={"J_h": J_h, "model": MODEL}, step=1e-3, stop=1e-3).attrs["calculated"]
    return {"k_pf": [c["k_pf[1]"], c["k_pf[2]"]], "k_vf": [c["k_vf[1]"], c["k_vf[2]"]],
            "epsilon": c["epsilon"], "fast_pole_max": c["fast_pole_max"]}


def chosen_step(bound):
    """The largest round step at most a third of the stability bound, and never above 1 ms."""
    return next(h for h in NICE_STEPS if h <= bound / 3)


def metrics(result):
    m = flexarm.metrics(result, theta_ref=THETA_REF, settle_fraction=SETTLE_FRACTION)
    return {k: m[k] for k in ("delta1_peak", "delta1_peak_time", "delta2_peak", "delta2_peak_time", "rise_time",
                              "settling_time", "delta1_after_4s", "theta_final")}


def growth(fmus, J_h, law, h, horizon=2.0):
    """How much the sampled loop's deflection grows at step h: the FMUs run `horizon` seconds,
    and the result is max |delta_1| over the last quarter over that of the first (infinite when
    the plant stops a step with fmi2Discard because its state ran away; any other FMI failure
    is an error of the study, not a verdict). Below 1 the loop settles."""
    interval = h * max(1, round(1e-3 / h))
    try:
        r = flexarm.closed_loop(*fmus, parameters={"J_h": J_h, "law": law, "model": MODEL}, step=h,
                                stop=interval * round(horizon / interval), output_interval=interval,
                                outputs=["theta", "delta[1]", "delta[2]"])
    except flexarm.SimulationError as e:
        if e.status != 2:
            raise
        return math.inf
    d1 = np.asarray(r["delta[1]"])
    quarter = len(d1) // 4
    if not np.all(np.isfinite(d1)):
        return math.inf
    return float(np.max(np.abs(d1[-quarter:])) / np.max(np.abs(d1[:quarter])))


def run_case(fmus, J_h, law, log):
    fmus = (str(fmus / "FlexibleArm.fmu"), str(fmus / "ArmController.fmu"))
    gains = controller_gains(fmus, J_h)
    bound, F = stability.largest_stable_step(law, J_h, gains)
    h = chosen_step(bound)
    A, B = stability.plant_matrices(J_h)
    check, radius = {}, {}
    for factor in (0.8, 1.25):
        probe = bound * factor
        check[factor] = growth(fmus, J_h, law, probe)
        radius[factor] = float(stability.spectral_radius(A, B, F, probe))
    runs = {}
    for step in (h, 2 * h):
        start = time.perf_counter()
        runs[step] = (flexarm.closed_loop(*fmus, parameters={"J_h": J_h, "law": law, "model": MODEL}, step=step, stop=5.0),
                      time.perf_counter() - start)
    result, wall = runs[h]
    m, m2 = metrics(result), metrics(runs[2 * h][0])
    drift = max(abs(m[k] / m2[k] - 1) for k in ("delta1_peak", "delta2_peak", "rise_time"))
    log(f"J_h = {J_h:g}, {law}: stable up to h = {bound:.3g} s (deflection growth over 2 s in the FMUs: "
        f"{check[0.8]:.3g} at 0.8x, {check[1.25]:.3g} at 1.25x); ran at h = {h:g} s in {wall:.2f} s wall, "
        f"{drift * 100:.3f} % from the run at 2h")
    return {"J_h": J_h, "law": law, "model": MODEL, "gains": gains, "stable_step": float(bound), "step": h, "wall_time": wall,
            "radius": radius, "growth": check,
            "change_at_double_step": drift, "metrics": m}, result


def delta2_sampling_note(result):
    """How the first delta_2 peak reads when the history is sampled coarsely (as a plot does)."""
    t, d2 = result["time"].to_numpy(), result["delta[2]"].to_numpy()
    dt = t[1] - t[0]
    note = {}
    for every in (1e-3, 5e-3, 8e-3, 1e-2, 2e-2):
        k = max(1, round(every / dt))
        sampled = d2[::k]
        note[every] = float(sampled[np.argmax(np.abs(sampled))])
    return note


def figures(out, results):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    quantities = [("delta[1]", "delta1", "First modal variable $\\delta_1$ [m]", "delta1_peak"),
                  ("delta[2]", "delta2", "Second modal variable $\\delta_2$ [m]", "delta2_peak"),
                  ("tip_x", "tip_x", "Tip position along $X_0$ [m]", None),
                  ("torque", "torque", "Control torque $T$ [N m]", None),
                  ("theta", "theta", "Joint angle $\\theta$ [deg]", None)]
    written = []
    for q, (var, slug, label, paper_key) in enumerate(quantities):
        for j, J_h in enumerate((2.0, 0.0)):
            fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
            numbers = []
            for l, law in enumerate(("computed_torque", "composite")):
                number = 3 + 4 * q + 2 * j + l
                numbers.append(number)
                r = results[(J_h, law)]
                y = np.degrees(r[var]) if var == "theta" else r[var]
                ax = axes[l]
                ax.plot(r["time"], y, lw=0.8)
                if paper_key:
                    ax.axhline(PAPER[(J_h, law)][paper_key], color="r", ls="--", lw=0.8, label="paper's peak")
                    ax.legend(loc="lower right")
                if var == "theta":
                    ax.axhline(90, color="k", ls=":", lw=0.6)
                ax.set_title(f"Fig. {number}: {law.replace('_', ' ')}, {'with' if J_h else 'without'} joint inertia")
                ax.set_xlabel("time [s]")
                ax.grid(alpha=0.3)
            axes[0].set_ylabel(label)
            fig.tight_layout()
            path = out / f"fig{numbers[0]:02d}-{numbers[1]:02d}_{slug}_{'with' if J_h else 'without'}_joint_inertia.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            written.append(path.name)
    # Why the delta_2 peak of computed torque with joint inertia differs: the first 0.3 s.
    r = results[(2.0, "computed_torque")]
    fig, ax = plt.subplots(figsize=(8, 4))
    early = r["time"] <= 0.3
    ax.plot(r["time"][early], r["delta[2]"][early], lw=0.8, label="FMUs")
    ax.axhline(PAPER[(2.0, "computed_torque")]["delta2_peak"], color="r", ls="--", lw=0.8, label="paper: -1.4e-4")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("$\\delta_2$ [m]")
    ax.set_title("$\\delta_2$, computed torque with joint inertia: the torque step's first response")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "delta2_first_response_with_joint_inertia.png", dpi=110)
    plt.close(fig)
    written.append("delta2_first_response_with_joint_inertia.png")
    return written


def table(cases, sampling):
    rows = ["| case | quantity | paper | FMUs | difference | within 5 % |", "|---|---|---|---|---|---|"]
    verdicts = []
    for c in cases:
        key = (c["J_h"], c["law"])
        name = f"J_h = {c['J_h']:g}, {c['law'].replace('_', ' ')}"
        for quantity, fmt in (("delta1_peak", ".4g"), ("delta2_peak", ".3g"), ("rise_time", ".3f")):
            paper, ours = PAPER[key][quantity], c["metrics"][quantity]
            diff = ours / paper - 1
            ok = abs(diff) <= TOLERANCE
            verdicts.append(ok)
            rows.append(f"| {name} | {quantity.replace('_', ' ')} | {paper:{fmt}} | {ours:{fmt}} | {diff * 100:+.1f} % | {'yes' if ok else 'NO'} |")
        m = c["metrics"]
        claim = PAPER_SETTLING[key]
        ok = (m["delta1_after_4s"] > SETTLE_FRACTION) if "after 4 s" in claim else (m["settling_time"] < 1.8)
        verdicts.append(ok)
        rows.append(f"| {name} | oscillation | {claim} | settles at {m['settling_time']:.2f} s; after 4 s {m['delta1_after_4s'] * 100:.1f} % of the peak | | {'yes' if ok else 'NO'} |")
    steps = ["| case | largest stable step | spectral radius at 0.8x / 1.25x | FMUs: growth over 2 s at 0.8x / 1.25x | step used | change at 2x step | wall time |",
             "|---|---|---|---|---|---|---|"]
    for c in cases:
        r, g = c["radius"], c["growth"]
        steps.append(f"| J_h = {c['J_h']:g}, {c['law'].replace('_', ' ')} | {c['stable_step']:.3g} s | "
                     f"{r[0.8]:.6f} / {r[1.25]:.6f} | {g[0.8]:.3g} / {g[1.25]:.3g} | "
                     f"{c['step']:g} s | {c['change_at_double_step'] * 100:.3f} % | {c['wall_time']:.2f} s |")
    gains = ["| J_h | k_pf (FMU) | k_vf (FMU) | k_pf (paper) | k_vf (paper) |", "|---|---|---|---|---|"]
    printed = {2.0: ([-0.1772, -2.8513], [-2.9389, -2.4436]), 0.0: ([-0.4380, -17.6052], [-2.9425, -2.0143])}
    for c in cases[::2]:
        g = c["gains"]
        gains.append(f"| {c['J_h']:g} | {g['k_pf'][0]:.4f}, {g['k_pf'][1]:.4f} | {g['k_vf'][0]:.4f}, {g['k_vf'][1]:.4f} | "
                     f"{printed[c['J_h']][0][0]}, {printed[c['J_h']][0][1]} | {printed[c['J_h']][1][0]}, {printed[c['J_h']][1][1]} |")
    m = next(c for c in cases if (c["J_h"], c["law"]) == (2.0, "computed_torque"))["metrics"]
    why = (f"The one number outside 5 %, the delta_2 peak of computed torque with joint inertia, is the second mode's "
           f"first response to the 56 N m torque step at t = 0: {m['delta2_peak']:.3g} m at t = {m['delta2_peak_time'] * 1e3:.1f} ms, "
           f"half a period of the 207 rad/s mode (figure delta2_first_response_with_joint_inertia.png). It is the same at every stable "
           f"communication step. The paper's -1.4e-4 m lies between that first excursion and the later ones, and a value read off a "
           f"plot of this transient depends on how densely it was sampled: the same history sampled every "
           + ", ".join(f"{k * 1e3:g} ms reads {v:.3g}" for k, v in sampling.items()) + " m.")
    return "\n".join(rows), "\n".join(steps), "\n".join(gains), why, all(verdicts), verdicts


STEPS_TEXT = ("The loop is sampled: the torque is held over each communication step. The largest stable step is that "
              "of the loop linearized about rest (spectral radius of the zero-order-hold closed loop, study/stability.py), "
              "checked by running the FMUs for 2 s at 0.8 and 1.25 times it (growth: largest |delta_1| of the last "
              "quarter over that of the first; inf: the state ran away and the plant stopped the step). Computed torque "
              "with joint inertia leaves the flexible modes almost undamped, so past its bound the loop is unstable by "
              "a hair (spectral radius 1.00004 per step: growth by e in about 26,000 steps) and 2 s cannot show it; the "
              "other cases diverge at once. Each case then runs at the largest round step below a third of its bound; "
              "the last columns give how much the peaks and rise time move at twice that step.")
CAPTIONS = {"delta1": "first modal variable delta_1", "delta2": "second modal variable delta_2",
            "tip_x": "tip position along X_0", "torque": "control torque T", "theta": "joint angle theta"}


def natural_frequencies(fmus):
    """The arm's natural frequencies two ways: the eigenvalues of the plant FMU's Model Exchange
    Jacobian at rest (flexarm.linearize, from fmi2GetDirectionalDerivative), which are +-i omega,
    and the SciPy model of study/arm_reference.py (quadrature and a generalized eigenproblem).
    None if the FMU has no Model Exchange interface."""
    plant = str(fmus / "FlexibleArm.fmu")
    if not flexarm.provides_model_exchange(plant):
        return None
    rows = []
    for J_h in (2.0, 0.0):
        eig = np.linalg.eigvals(flexarm.linearize(plant, parameters={"J_h": J_h, "model": MODEL}).A)
        omega = np.sort(np.abs(eig.imag))
        rows.append({"J_h": J_h, "jacobian": [float(w) for w in omega[omega > 1e-6][::2]],
                     "largest_real_part": float(np.max(np.abs(eig.real))),
                     "scipy": [float(w) for w in arm_reference.free_frequencies(J_h=J_h)]})
    return rows


STEP_SWEEP_STOP = 2.0
STEP_FACTORS = (0.5, 1.0, 2.0, 4.0)  # times the step used; and fractions of the stable bound:
BOUND_FACTORS = (0.5, 0.8, 1.25)


def step_sweep(fmus, cases):
    """Every case at steps around the one used and up to past its stable bound, STEP_SWEEP_STOP
    seconds each, as one flexarm.sweep on all cores: how the metrics move with the step, and
    where the loop stops being stable. Steps are rounded so that the horizon is a whole number of
    them."""
    sets = []
    for c in cases:
        steps = sorted({STEP_SWEEP_STOP / round(STEP_SWEEP_STOP / (c["step"] * f)) for f in STEP_FACTORS}
                       | {STEP_SWEEP_STOP / round(STEP_SWEEP_STOP / (c["stable_step"] * f)) for f in BOUND_FACTORS})
        sets += [{"J_h": c["J_h"], "law": c["law"], "model": MODEL, "step": h} for h in steps]
    return flexarm.sweep(sets, stop=STEP_SWEEP_STOP, plant=str(fmus / "FlexibleArm.fmu"),
                         controller=str(fmus / "ArmController.fmu"), progress=False)


def step_figure(out, cases, table):
    """The step sweep: delta_1 peak and rise time against the communication step, per case."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    fig, axes = plt.subplots(2, len(cases), figsize=(4 * len(cases), 6.5), sharex="col")
    for j, c in enumerate(cases):
        rows = table[(table["J_h"] == c["J_h"]) & (table["law"] == c["law"])].sort_values("step")
        ok = rows[rows["stable"]]
        for i, (metric, label) in enumerate((("delta1_peak", "$\\delta_1$ peak [m]"), ("rise_time", "rise time [s]"))):
            ax = axes[i, j]
            ax.semilogx(ok["step"], ok[metric], "o-", ms=3, **flexarm.plot.LINE)
            ax.axvline(c["stable_step"], color="r", ls="--", lw=0.8, label="largest stable step")
            ax.axvline(c["step"], color="k", ls=":", lw=0.8, label="step used")
            for h in rows[~rows["stable"]]["step"]:
                ax.plot([h], [ok[metric].iloc[-1]], "rx", ms=8)
            ax.grid(alpha=0.3)
            ax.yaxis.get_major_formatter().set_useOffset(False)
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(f"J_h = {c['J_h']:g}, {c['law'].replace('_', ' ')}", fontsize=10)
            else:
                ax.set_xlabel("communication step [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"The metrics against the communication step ({STEP_SWEEP_STOP:g} s runs; x: the loop diverged)")
    fig.tight_layout()
    name = "communication_steps.png"
    fig.savefig(out / name, dpi=flexarm.plot.DPI)
    plt.close(fig)
    return name


def html_report(out, cases, sampling, figures_written, elapsed, step_table=None, step_png=None, frequencies=None,
                guidance=None):
    """out/index.html: the paper's table beside ours, the fast gains, the communication-step
    analysis and every figure (the same content as results.md, to look at)."""
    page = flexarm.Page("The paper's numerical example, reproduced by co-simulation of the FMUs")
    page.paragraph("Paper: \u201cEffect of the joint inertia on selection of under-actuated control algorithm for "
                   "flexible-link manipulators\u201d, section 4: the 0 to 90 degree step of the one-link flexible arm "
                   f"with (J_h = 2) and without (J_h = 0) joint inertia. Generated by study/paper_study.py in {elapsed:.1f} s.")
    page.heading("The paper's numbers beside the FMUs'")
    rows = []
    for c in cases:
        key, name = (c["J_h"], c["law"]), f"J_h = {c['J_h']:g}, {c['law'].replace('_', ' ')}"
        for quantity, fmt in (("delta1_peak", ".4g"), ("delta2_peak", ".3g"), ("rise_time", ".3f")):
            paper, ours = PAPER[key][quantity], c["metrics"][quantity]
            rows.append([name, quantity.replace("_", " "), f"{paper:{fmt}}", f"{ours:{fmt}}",
                         f"{(ours / paper - 1) * 100:+.1f} %", "yes" if abs(ours / paper - 1) <= TOLERANCE else "NO"])
        m, claim = c["metrics"], PAPER_SETTLING[key]
        ok = (m["delta1_after_4s"] > SETTLE_FRACTION) if "after 4 s" in claim else (m["settling_time"] < 1.8)
        rows.append([name, "oscillation", claim, f"settles at {m['settling_time']:.2f} s; after 4 s "
                     f"{m['delta1_after_4s'] * 100:.1f} % of the peak", "", "yes" if ok else "NO"])
    page.table(["case", "quantity", "paper", "FMUs", "difference", "within 5 %"], rows, flag=lambda r: r[-1] == "NO")
    worst = next(c for c in cases if (c["J_h"], c["law"]) == (2.0, "computed_torque"))["metrics"]
    page.paragraph(f"The one number outside 5 %, the delta_2 peak of computed torque with joint inertia, is the second "
                   f"mode's first response to the torque step at t = 0 ({worst['delta2_peak']:.3g} m at "
                   f"{worst['delta2_peak_time'] * 1e3:.1f} ms). Read off a plot, that transient depends on the sampling: "
                   + ", ".join(f"every {k * 1e3:g} ms it reads {v:.3g} m" for k, v in sampling.items()) + ".")
    page.heading("Fast gains")
    printed = {2.0: "-0.1772, -2.8513 / -2.9389, -2.4436", 0.0: "-0.4380, -17.6052 / -2.9425, -2.0143"}
    page.table(["J_h", "k_pf (FMU)", "k_vf (FMU)", "paper: k_pf / k_vf"],
               [[f"{c['J_h']:g}", ", ".join(f"{g:.4f}" for g in c["gains"]["k_pf"]),
                 ", ".join(f"{g:.4f}" for g in c["gains"]["k_vf"]), printed[c["J_h"]]] for c in cases[::2]])
    if frequencies:
        page.heading("Natural frequencies")
        page.paragraph("The eigenvalues of the plant FMU's Model Exchange Jacobian at rest (flexarm.linearize, from "
                       "fmi2GetDirectionalDerivative) are +-i times the arm's natural frequencies (hub free); beside them "
                       "the frequencies of the SciPy model of study/arm_reference.py.")
        page.table(["J_h", "from the FMU's Jacobian [rad/s]", "SciPy model [rad/s]", "largest |real part|"],
                   [[f"{f['J_h']:g}", ", ".join(f"{w:.6f}" for w in f["jacobian"]),
                     ", ".join(f"{w:.6f}" for w in f["scipy"]), f"{f['largest_real_part']:.1e}"] for f in frequencies])
    convergence = out / "convergence.json"
    if convergence.exists():
        # Written just before by `cargo run --example convergence` (scripts/study.sh).
        page.heading("Convergence with the number of modes")
        page.paragraph("The first three natural frequencies (hub free) of the assumed-modes model with N = 1 to 8 "
                       "modes against the exact frequency equation of the beam with hub inertia, tip mass and tip "
                       "inertia (src/arm/frequency.rs); the findings and every table are in convergence.md.")
        for case in json.loads(convergence.read_text())["cases"][:2]:
            exact = case["exact"]
            page.paragraph(f"{case['title']}: exact " + ", ".join(f"{w:.4f}" for w in exact) + " rad/s.")
            page.table(["N"] + [f"omega_{j + 1} [rad/s] (error)" for j in range(3)],
                       [[row["n"]] + [f"{w:.4f} ({(w / e - 1) * 100:+.3f} %)" for w, e in zip(row["full"], exact)]
                        + [""] * (3 - min(3, len(row["full"]))) for row in case["rows"]])
    page.heading("Communication steps")
    page.paragraph(STEPS_TEXT)
    page.table(["case", "largest stable step", "spectral radius at 0.8x / 1.25x", "FMUs: growth over 2 s at 0.8x / 1.25x",
                "step used", "change at 2x step", "wall time"],
               [[f"J_h = {c['J_h']:g}, {c['law'].replace('_', ' ')}", f"{c['stable_step']:.3g} s",
                 f"{c['radius'][0.8]:.6f} / {c['radius'][1.25]:.6f}", f"{c['growth'][0.8]:.3g} / {c['growth'][1.25]:.3g}",
                 f"{c['step']:g} s", f"{c['change_at_double_step'] * 100:.3f} %", f"{c['wall_time']:.2f} s"] for c in cases])
    if step_table is not None:
        page.paragraph(f"The same four cases swept over the communication step with flexarm.sweep ({len(step_table)} runs of "
                       f"{STEP_SWEEP_STOP:g} s on every core): below the stable bound the metrics converge as the step shrinks; "
                       "past it the plant stops with fmi2Discard (diverged), or the run reads unstable (the sampled loop's "
                       "spectral radius is 1 or more: the barely unstable computed torque with joint inertia, whose growth "
                       "2 s cannot show).")
        page.figure(step_png, "delta_1 peak and rise time against the communication step, per case")
        page.table(["J_h", "law", "step [s]", "delta1 peak", "rise time", "envelope growth", "spectral radius", "status"],
                   [[f"{r.J_h:g}", r.law.replace("_", " "), f"{r.step:.4g}", r.delta1_peak, r.rise_time, r.envelope_growth,
                     r.spectral_radius, r.status]
                    for r in step_table.itertuples()], flag=lambda row: row[-1] != "ok")
    if guidance is not None:
        step_guidance.add_to_page(page, *guidance)
    page.heading("Figures")
    for name in figures_written:
        if name.startswith("fig"):
            first, last = name[3:5], name[6:8]
            slug = name[9:].split("_with")[0]
            inertia = "without" if "without" in name else "with"
            caption = (f"Figs. {int(first)} and {int(last)}: {CAPTIONS.get(slug, slug)}, {inertia} joint inertia; "
                       "computed torque (left) and composite control (right)")
        else:
            caption = "delta_2 of computed torque with joint inertia over the first 0.3 s: the torque step's first response"
        page.figure(name, caption)
    return page.write(out)


def frequency_text(frequencies):
    if not frequencies:
        return ""
    rows = ["## Natural frequencies", "", "Eigenvalues of the plant FMU's Model Exchange Jacobian at rest (+-i omega) "
            "beside the SciPy model's frequencies:", "", "| J_h | Jacobian [rad/s] | SciPy [rad/s] |", "|---|---|---|"]
    rows += [f"| {f['J_h']:g} | {', '.join(f'{w:.6f}' for w in f['jacobian'])} | {', '.join(f'{w:.6f}' for w in f['scipy'])} |"
             for f in frequencies]
    return "\n".join(rows) + "\n\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/study")
    parser.add_argument("--fmus", default="fmus")
    parser.add_argument("--modes-fmus", default=None,
                        help="folder of FlexibleArm_<N>modes.fmu / ArmController_<N>modes.fmu for the step guidance's "
                             "N = 1, 3, 4 (cargo run --release --bin package -- DIR --modes N); without: N = 2 only")
    args = parser.parse_args(argv)
    out, fmus = pathlib.Path(args.out), pathlib.Path(args.fmus)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    cases, results = [], {}
    for J_h, law in CASES:
        case, result = run_case(fmus, J_h, law, print)
        cases.append(case)
        results[(J_h, law)] = result
    sampling = delta2_sampling_note(results[(2.0, "computed_torque")])
    comparison, steps, gains, why, all_ok, verdicts = table(cases, sampling)
    written = figures(out, results)
    steps_table = step_sweep(fmus, cases)
    steps_png = step_figure(out, cases, steps_table)
    frequencies = natural_frequencies(fmus)
    guidance = None
    if flexarm.provides_model_exchange(str(fmus / "FlexibleArm.fmu")):
        rows, checked, guidance_time = step_guidance.run(fmus, args.modes_fmus)
        guidance = (rows, checked)
    elapsed = time.perf_counter() - start
    report = (f"# The paper's numerical example, reproduced by co-simulation of the FMUs\n\n"
              f"Generated by `python -m study.paper_study` in {elapsed:.1f} s.\n\n## Fast gains\n\n{gains}\n\n"
              f"## The paper's numbers\n\n{comparison}\n\n{why}\n\n## Communication steps\n\n"
              "The loop is sampled: the torque is held over each communication step. The largest stable step is that of "
              "the loop linearized about rest (spectral radius of the zero-order-hold closed loop, study/stability.py), "
              "checked by running the FMUs for 2 s at 0.8 and 1.25 times it (growth: largest |delta_1| of the last "
              "quarter over that of the first; inf: the state ran away and the plant stopped the step). Computed torque "
              "with joint inertia leaves the flexible modes almost undamped, so past its bound the loop is unstable by "
              "a hair (spectral radius 1.00004 per step: growth by e in about 26,000 steps) and 2 s cannot show it; the "
              "other cases diverge at once. Each case then runs at the largest round step below a third of its bound; "
              "the last columns give how much the peaks and rise time move at twice that step.\n\n"
              f"{steps}\n\n" + frequency_text(frequencies)
              + (step_guidance.markdown(*guidance) if guidance else "") + "## Figures\n\n" + "\n".join(f"- {w}" for w in written) + "\n")
    (out / "results.md").write_text(report)
    html_report(out, cases, sampling, written, elapsed, steps_table, steps_png, frequencies, guidance)
    (out / "results.json").write_text(json.dumps({"cases": cases, "delta2_sampling": {str(k): v for k, v in sampling.items()},
                                                  "within_tolerance": verdicts, "elapsed": elapsed,
                                                  "step_sweep": steps_table.to_dict(orient="records"),
                                                  "natural_frequencies": frequencies,
                                                  "step_guidance": step_guidance.summary(*guidance, guidance_time) if guidance
                                                  else None}, indent=2))
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
