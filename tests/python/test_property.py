"""A seeded property test over random arms: each closed loop at half its largest stable step
(flexarm.max_stable_step) stays near its target, without a validity breach that stops it, or
the FMUs refuse the configuration with a reason (a SimulationError carrying the FMU's message).

The arms are drawn in these ranges (the paper's arm and the families of arms users study with it):
L 0.5 to 1.5 m, m_beam 0.1 to 0.5 kg, EI 10 to 100 N m2, m_payload 0 to 0.5 kg, J_payload 0 to
1e-3 kg m2, J_h 0 to 2 kg m2 (0 included), N = 1 to 8 modes (the N-mode FMUs), model paper or
full, mode_shapes given or payload, g 0 or 9.81 m/s2, zeta 0 to 0.05, geometric stiffening off
or on, computed torque or composite control. Where the sampled loop is unstable at every step
down to 1e-8 s, the continuous-time loop (the FMUs' exact derivatives) must be stable: only its
sampling is then at fault. A run lasts 3 s (the rigid loop settles in about
1.5 s), or 200000 steps where half the bound is shorter than 15 us; a run that short must not
grow and must close in on the target."""
import math
import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"
SEEDS = range(12)
HORIZON = 3.0
MAX_STEPS = 200_000


def arm(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    parameters = {
        "L": float(rng.uniform(0.5, 1.5)), "m_beam": float(rng.uniform(0.1, 0.5)), "EI": float(rng.uniform(10, 100)),
        "m_payload": float(rng.uniform(0, 0.5)), "J_payload": float(rng.uniform(0, 1e-3)),
        "J_h": 0.0 if rng.random() < 0.25 else float(rng.uniform(0, 2)),
        "model": int(rng.integers(1, 3)), "mode_shapes": int(rng.integers(1, 3)),
        "g": 9.81 if rng.random() < 0.5 else 0.0, "geometric_stiffening": bool(rng.random() < 0.5),
        "law": int(rng.integers(1, 3)),
    }
    zeta = float(rng.uniform(0, 0.05))
    parameters.update({f"zeta[{j}]": zeta for j in range(1, n + 1)})
    return n, parameters


def fmus(n):
    pair = (FMUS / "FlexibleArm.fmu", FMUS / "ArmController.fmu") if n == 2 else \
        (FMUS / f"FlexibleArm_{n}modes.fmu", FMUS / f"ArmController_{n}modes.fmu")
    if not all(p.is_file() for p in pair):
        pytest.skip(f"no {n}-mode FMUs in fmus/ (cargo run --release --bin package -- fmus --modes {n})")
    return tuple(map(str, pair))


@pytest.mark.parametrize("seed", SEEDS)
def test_a_random_arm_at_half_its_largest_stable_step_reaches_its_target_or_is_refused(seed):
    n, parameters = arm(seed)
    plant, controller = fmus(n)
    try:
        bound = flexarm.max_stable_step(parameters, plant=plant, controller=controller)
    except flexarm.SimulationError as e:
        assert e.reason, f"seed {seed}: refused without a reason: {e}"
        return
    if bound == 0:
        # Unstable at every step down to the scan's 1e-8 s. Only the sampling may be the cause:
        # the continuous-time loop must hold (composite control without joint inertia on many
        # modes places fast poles near 1e8 rad/s: such a loop needs steps below 1e-8 s).
        op = flexarm.stability.operating_point(plant, controller, parameters)
        poles = np.linalg.eigvals(op["A"] - np.outer(op["B"], op["F"]))
        assert np.max(poles.real) < 0, (f"seed {seed} (N = {n}, {parameters}): the continuous-time loop has a pole at "
                                        f"{poles[np.argmax(poles.real)]:.4g} and the FMUs accepted it")
        return
    h = bound / 2
    stop = min(HORIZON, MAX_STEPS * h)
    every = max(1, math.floor(stop / h) // 2000)  # about 2000 samples
    count = max(1, math.floor(stop / h) // every) * every
    try:
        r = flexarm.closed_loop(plant, controller, parameters, step=h, stop=count * h,
                                output_interval=h * every, outputs=["theta"] + [f"delta[{j}]" for j in range(1, n + 1)])
    except flexarm.SimulationError as e:
        pytest.fail(f"seed {seed} (N = {n}, {parameters}, step {h:.3g} s): the loop failed: {e}")
    m = flexarm.metrics(r)
    what = f"seed {seed} (N = {n}, {parameters}, step {h:.3g} s, {r['time'].iloc[-1]:g} s): {flexarm.verdict(r, m)}"
    assert m["stable"] and m["spectral_radius"] < 1.0, what
    theta_ref = math.pi / 2
    error = np.abs(r["theta"].to_numpy() - theta_ref)
    if r["time"].iloc[-1] >= HORIZON - 1e-9:
        assert error[-1] <= 0.02 * theta_ref, what
    else:
        assert error[-1] < error[0], what
