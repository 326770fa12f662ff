"""Step-size guidance for the closed loop of the FMUs, across the plant options and the number of
modes: the largest communication step at which the zero-order-hold sampled loop, linearized
about its equilibrium, is stable.

Everything comes from the FMUs themselves, through the library function the package gives any
user for their own arm, flexarm.max_stable_step (flexarm/stability.py): the plant's A, B are the
exact directional derivatives of its Model Exchange interface; the controller's feedback F is
minus the exact gradient of its `torque` with respect to its measured inputs (its
fmi2GetDirectionalDerivative), taken at the same point. The loop x+ = (Phi(h) - Gamma(h) F) x is
stable while the spectral radius is below one (a log scan, then bisection).

The operating point. Without gravity it is rest (theta = 0, delta = 0, no motion), the
equilibrium of every case; geometric stiffening then changes nothing in the linearization (its
terms are quadratic in theta_dot, so their derivatives vanish at rest, in the plant and in the
controller's K_eff alike); the table shows it, to the last digit. With g = 9.81 (a vertical
plane, theta from the horizontal) rest is not an equilibrium: the loop holds the arm at
theta_ref = 0 with the beam sagging. The point is the closed loop's static equilibrium
(velocities zero, accelerations zero with the controller's torque), found by Newton's method
on the plant's accelerations with the exact Jacobians: with the paper's equations it is theta =
0 exactly and delta = -g K_d^-1 G; with the full ones the controller's diagonal K leaves theta a
little off 0 (3.4e-4 rad for J_h = 2).

    python -m study.step_guidance [--fmus fmus] [--modes-fmus DIR] [--out DIR]
"""
import argparse
import itertools
import json
import math
import pathlib
import sys
import time

import numpy as np

import flexarm
import flexarm.stability
from study import stability

G = 9.81
OPTIONS = {"off": {}, "zeta = 0.05": "zeta", "geometric_stiffening": {"geometric_stiffening": True}, "g = 9.81": {"g": G}}
LAWS = {1: "computed_torque", 2: "composite"}
MODELS = {1: "paper", 2: "full"}
J_HS = (2.0, 0.0)
MODES = (1, 2, 3, 4)
H_MAX = 2.0  # the scan's longest step [s]; a bound equal to it means stable at every step scanned
KICK = (1e-3, 1e-4)  # the closed-loop checks start this far (theta [rad], delta[1] [m]) from the point


def option_parameters(option, n):
    spec = OPTIONS[option]
    if spec == "zeta":
        return {f"zeta[{j}]": 0.05 for j in range(1, n + 1)}
    return dict(spec)


def fmu_pair(n, fmus, modes_fmus):
    """(plant, controller) with n modes: the default pair for n = 2, else the variants."""
    if n == 2:
        return str(fmus / "FlexibleArm.fmu"), str(fmus / "ArmController.fmu")
    if modes_fmus is None:
        return None
    pair = (modes_fmus / f"FlexibleArm_{n}modes.fmu", modes_fmus / f"ArmController_{n}modes.fmu")
    return tuple(map(str, pair)) if all(p.exists() for p in pair) else None


def case(plant, controller, n, J_h, law, model, option):
    """One entry of the table: flexarm.max_stable_step's scan, with the point and the loop's matrices."""
    parameters = {"J_h": J_h, **option_parameters(option, n), "model": model, "law": law, "theta_ref": 0.0}
    op = flexarm.stability.operating_point(plant, controller, parameters)
    A, B, F = op["A"], op["B"], op["F"]
    bound = flexarm.stability.largest_stable_step_of(A, B, F, h_max=H_MAX)
    poles = np.linalg.eigvals(A - np.outer(B, F))
    return {"n": n, "J_h": J_h, "law": LAWS[law], "model": MODELS[model], "option": option,
            "stable_step": float(bound), "fast_pole_max": op["fast_pole_max"], "fastest_pole": float(np.max(np.abs(poles))),
            "continuous_stable": bool(np.max(poles.real) < 0), "A": A, "B": B, "F": F, "states": op["states"],
            "point": {k: float(v) for k, v in op["point"].items()}, "torque": op["torque"], "residual": op["residual"],
            "plant": plant, "controller": controller, "parameters": parameters}


def measure(fmus, modes_fmus=None, modes=MODES, log=print):
    """Every combination of N, J_h, law, model and option whose FMUs are at hand."""
    rows, missing = [], []
    for n in modes:
        pair = fmu_pair(n, pathlib.Path(fmus), None if modes_fmus is None else pathlib.Path(modes_fmus))
        if pair is None:
            missing.append(n)
            continue
        for J_h, law, model, option in itertools.product(J_HS, LAWS, MODELS, OPTIONS):
            rows.append(case(*pair, n, J_h, law, model, option))
    if missing:
        log(f"step guidance: no FMUs with {missing} modes (cargo run --release --bin package -- DIR --modes N; "
            "--modes-fmus DIR)")
    return rows


def perturbed_start(row):
    """Plant start parameters: the linearization point plus a small kick of theta and delta[1]."""
    point = row["point"]
    start = {"theta_start": point.get("theta", 0.0) + KICK[0], "theta_dot_start": 0.0}
    for j in range(1, row["n"] + 1):
        start[f"delta_start[{j}]"] = point.get(f"delta[{j}]", 0.0) + (KICK[1] if j == 1 else 0.0)
    return start


def growth(row, h, horizon=2.0):
    """The FMUs in closed loop (flexarm.closed_loop) at step h from the equilibrium plus a kick,
    holding theta_ref = 0: max |delta_1 - delta_1*| over the last quarter of `horizon` over the
    kick of delta_1 (inf when the plant stops with fmi2Discard). Measured against the kick, not
    against the first quarter, because an unstable loop with gravity runs away within the first
    quarter and then swings through a large bounded motion that a ratio of quarters misreads."""
    interval = h * max(1, round(1e-3 / h))
    stop = interval * round(horizon / interval)
    parameters = {**row["parameters"], **perturbed_start(row), "theta_ref": 0.0}
    try:
        r = flexarm.closed_loop(row["plant"], row["controller"], parameters=parameters, step=h, stop=stop,
                                output_interval=interval, outputs=["theta", "delta[1]"])
    except flexarm.SimulationError as e:
        if e.status != 2:
            raise
        return math.inf
    d1 = np.asarray(r["delta[1]"]) - row["point"].get("delta[1]", 0.0)
    if not np.all(np.isfinite(d1)):
        return math.inf
    quarter = len(d1) // 4
    return float(np.max(np.abs(d1[-quarter:])) / KICK[1])


# The entries checked by simulation: cheap enough (bounds of a millisecond or more, 2 s runs) and
# one of each kind: each option, both laws and models, a variant with more modes.
CHECKS = [(2, 2.0, "composite", "paper", "off"), (2, 2.0, "composite", "full", "zeta = 0.05"),
          (2, 2.0, "computed_torque", "paper", "zeta = 0.05"), (2, 2.0, "composite", "full", "g = 9.81"),
          (2, 2.0, "composite", "paper", "geometric_stiffening"), (2, 0.0, "computed_torque", "full", "g = 9.81"),
          (1, 2.0, "composite", "full", "off"), (3, 2.0, "composite", "paper", "off")]


def check(rows, log=print):
    found = {(r["n"], r["J_h"], r["law"], r["model"], r["option"]): r for r in rows}
    checked = []
    for key in CHECKS:
        row = found.get(key)
        if row is None:
            continue
        entry = {"n": key[0], "J_h": key[1], "law": key[2], "model": key[3], "option": key[4],
                 "stable_step": row["stable_step"]}
        for factor in (0.8, 1.25):
            h = row["stable_step"] * factor
            entry[f"radius_{factor}"] = float(stability.spectral_radius(row["A"], row["B"], row["F"], h))
            entry[f"growth_{factor}"] = growth(row, h)
        log(f"step guidance check N = {key[0]}, J_h = {key[1]:g}, {key[2]}, {key[3]}, {key[4]}: bound "
            f"{row['stable_step']:.4g} s; growth {entry['growth_0.8']:.3g} at 0.8x, {entry['growth_1.25']:.3g} at 1.25x")
        checked.append(entry)
    return checked


def table_rows(rows):
    """One row per (N, J_h, law, model), one column per option: the stable bound [s]."""
    grouped = {}
    for r in rows:
        grouped.setdefault((r["n"], r["J_h"], r["law"], r["model"]), {})[r["option"]] = r
    out = []
    for (n, J_h, law, model), by_option in grouped.items():
        off = by_option["off"]
        composite = law == "composite"
        out.append([n, f"{J_h:g}", law.replace("_", " "), model]
                   + [_bound(by_option[o]["stable_step"]) if o in by_option else "" for o in OPTIONS]
                   + [f"{off['fastest_pole']:.4g}", f"{off['fast_pole_max']:.4g}" if composite else "",
                      f"{off['stable_step'] * off['fast_pole_max']:.3g}" if composite else ""])
    return out


def _bound(h):
    if h <= stability.H_MIN:
        return f"< {stability.H_MIN:g}"
    return "stable up to the scan's end" if h >= H_MAX else f"{h:.3g}"


HEADER = ["N", "J_h", "law", "model"] + [f"{o} [s]" for o in OPTIONS] + ["fastest pole of the continuous loop, off [rad/s]",
                                                                   "fast_pole_max [rad/s]", "off bound x fast_pole_max"]
CHECK_HEADER = ["N", "J_h", "law", "model", "option", "bound [s]", "spectral radius 0.8x / 1.25x",
                "FMUs: growth over 2 s at 0.8x / 1.25x"]


def check_rows(checked):
    return [[c["n"], f"{c['J_h']:g}", c["law"].replace("_", " "), c["model"], c["option"], f"{c['stable_step']:.4g}",
             f"{c['radius_0.8']:.6f} / {c['radius_1.25']:.6f}", f"{c['growth_0.8']:.3g} / {c['growth_1.25']:.3g}"]
            for c in checked]


TEXT = ("The largest communication step at which the zero-order-hold sampled loop of the FMUs, linearized "
        "about its equilibrium, is stable (spectral radius of Phi(h) - Gamma(h) F below 1; study/step_guidance.py). "
        "A and B are the plant FMU's exact directional derivatives (flexarm.linearize, Model Exchange), F minus the "
        "controller FMU's exact torque gradient at the same point; both FMUs get the same option values (the names "
        "are shared). Without gravity the point is rest; geometric stiffening then changes nothing (its terms are "
        "quadratic in theta_dot and vanish to first order at rest, in the plant and in the controller): its column "
        "equals 'off'. With g = 9.81 (vertical plane) the point is the held equilibrium at theta_ref = 0, the beam "
        "sagging (Newton's method on the plant's accelerations under the controller's torque). zeta = 0.05: every "
        "mode. A third of the bound or less is the step to use (the paper study runs its cases there; see its "
        "change at twice the step above). Computed torque "
        "with J_h = 2 and no damping is only marginally unstable past its bound (its flexible modes are almost "
        "undamped): a bound there says where the decay stops, not where a run visibly diverges.")


def stiffening_changes_nothing(rows):
    """The largest relative difference between the bounds with geometric stiffening and without."""
    found = {(r["n"], r["J_h"], r["law"], r["model"], r["option"]): r["stable_step"] for r in rows}
    def difference(v, off):
        return abs(v / off - 1) if off > 0 else (0.0 if v == off else math.inf)
    return max(difference(v, found[k[:4] + ("off",)]) for k, v in found.items() if k[4] == "geometric_stiffening")


def to_markdown(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def summary(rows, checked, elapsed):
    """What results.json keeps (no matrices)."""
    keep = ("n", "J_h", "law", "model", "option", "stable_step", "fast_pole_max", "fastest_pole", "continuous_stable", "point",
            "torque", "residual")
    return {"cases": [{k: r[k] for k in keep} for r in rows], "checks": checked, "elapsed": elapsed}


def rigid_bound(k_p=16.0, k_v=8.0):
    """The bound of the rigid arm under computed torque: the double integrator with the PD held."""
    return stability.largest_stable_step_of(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]),
                                            np.array([k_p, k_v]), h_max=H_MAX)


def identity_note(rows):
    products = [r["stable_step"] * r["fast_pole_max"] for r in rows
                if r["law"] == "composite" and r["option"] == "off" and r["stable_step"] > stability.H_MIN]
    return (f"Geometric stiffening against off: largest relative difference of the bounds "
            f"{stiffening_changes_nothing(rows):.1e}. The rigid arm alone under computed torque (k_p = 16, k_v = 8) "
            f"is stable up to {rigid_bound():.3g} s: with damping, computed torque with J_h = 2 comes close to it. "
            f"fast_pole_max (the controller's calculated parameter, composite rows): the bound times it lies between "
            f"{min(products):.3g} and {max(products):.3g}, near the 2 of a pole -a placed by feedback through an "
            "integrator (dx/dt = -a x(t_k) held over the step: stable for a h < 2).")


def markdown(rows, checked):
    return ("## Step-size guidance across the options\n\n" + TEXT + "\n\n" + to_markdown(HEADER, table_rows(rows))
            + "\n\n" + identity_note(rows)
            + "\n\nChecked by running the FMUs in closed loop (flexarm.closed_loop, 2 s from the equilibrium plus a "
              "kick of 1e-3 rad and 1e-4 m; growth: largest |delta_1 - delta_1*| of the last quarter over the 1e-4 m "
              "kick; inf: the plant stopped with fmi2Discard):\n\n" + to_markdown(CHECK_HEADER, check_rows(checked))
            + "\n\n")


def add_to_page(page, rows, checked):
    page.heading("Step-size guidance across the options")
    page.paragraph(TEXT)
    page.table(HEADER, table_rows(rows))
    page.paragraph(identity_note(rows))
    page.paragraph("Checked by running the FMUs in closed loop (flexarm.closed_loop, 2 s from the equilibrium plus a "
                   "kick of 1e-3 rad and 1e-4 m; growth: largest |delta_1 - delta_1*| of the last quarter over the "
                   "1e-4 m kick; inf: the plant stopped with fmi2Discard):")
    page.table(CHECK_HEADER, check_rows(checked))


def run(fmus, modes_fmus=None, log=print, modes=MODES, simulate=True):
    start = time.perf_counter()
    rows = measure(fmus, modes_fmus, modes=modes, log=log)
    checked = check(rows, log=log) if simulate else []
    return rows, checked, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", default="fmus")
    parser.add_argument("--modes-fmus", default=None)
    parser.add_argument("--out", default=None)
    parser.add_argument("--modes", type=int, nargs="+", default=list(MODES), help="the N to measure (1 to 8)")
    parser.add_argument("--no-check", action="store_true", help="skip the closed-loop runs")
    args = parser.parse_args(argv)
    rows, checked, elapsed = run(args.fmus, args.modes_fmus, modes=args.modes, simulate=not args.no_check)
    text = markdown(rows, checked)
    print(text)
    print(f"({elapsed:.1f} s)")
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "step_guidance.md").write_text(text)
        (out / "step_guidance.json").write_text(json.dumps(summary(rows, checked, elapsed), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
