"""flexarm's verdicts: `stable` from the run's envelope and the sampled loop's spectral radius,
validity breaches by time and message, strict runs and sweeps, the largest stable step of any
arm (flexarm.max_stable_step) and closed_loop(step="auto"). Checked on a runaway, a loop just
past its largest stable step, a good run, and against the independent SciPy model of the arm."""
import logging
import math
import pathlib

import numpy as np
import pytest

import flexarm
from study import paper_study
from study import stability

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"


def variant(n):
    """(plant, controller) with n modes: fmus/*_<n>modes.fmu (cargo run --release --bin package --
    fmus --modes n), the default pair for n = 2; the test skips without them."""
    if n == 2:
        return str(FMUS / "FlexibleArm.fmu"), str(FMUS / "ArmController.fmu")
    pair = FMUS / f"FlexibleArm_{n}modes.fmu", FMUS / f"ArmController_{n}modes.fmu"
    if not all(p.is_file() for p in pair):
        pytest.skip(f"no {n}-mode FMUs in fmus/ (cargo run --release --bin package -- fmus --modes {n})")
    return tuple(map(str, pair))


def test_a_good_run_is_stable_ok_and_without_breaches(plant, controller):
    r = flexarm.closed_loop(plant, controller, {"J_h": 2.0, "law": "composite"}, step=1e-3, stop=5.0)
    m = flexarm.metrics(r)
    assert r.attrs["breaches"] == [] and m["breaches"] == 0
    assert m["stable"] and m["envelope_growth"] < 1.0
    # The radius at the run's step, from the FMUs' derivatives, equals that of the independent
    # SciPy model of the paper's equations (study/stability.py) to its quadrature's accuracy.
    gains = paper_study.controller_gains((plant, controller), 2.0)
    A, B = stability.plant_matrices(2.0)
    F = stability.feedback("composite", 2.0, gains)
    model1 = flexarm.metrics(flexarm.closed_loop(plant, controller, {"J_h": 2.0, "law": 2, "model": 1}, step=1e-3))
    assert model1["spectral_radius"] == pytest.approx(stability.spectral_radius(A, B, F, 1e-3), abs=1e-6)
    assert 0.99 < m["spectral_radius"] < 1.0
    assert flexarm.verdict(r, m) == "ok"


def test_the_runaway_at_50_ms_is_unstable_and_its_breaches_are_named(plant, controller, caplog):
    """Composite control at a 50 ms step on the paper's arm: delta_1 reaches 13.7 m and theta
    beyond 10 rad at 5 s for a pi/2 target, every call fmi2OK. The envelope grows, the sampled loop's
    radius is 1.51, the FMUs' warnings are the run's breaches (time and message), the status
    says all three, and strict=True raises ValidityError."""
    # The plant's hard limit (tip_deflection_limit = 0.5 L) refuses this run at t = 0.5 s; lifted
    # here, so that the verdicts, not the plant, have to see the runaway.
    with pytest.raises(flexarm.SimulationError) as refused:
        flexarm.closed_loop(plant, controller, {"law": "composite"}, step=0.05, stop=5.0)
    assert refused.value.status == 2 and "tip_deflection_limit" in str(refused.value)
    lifted = {"law": "composite", "tip_deflection_limit": 1e9}
    with caplog.at_level(logging.WARNING, logger="flexarm"):
        r = flexarm.closed_loop(plant, controller, lifted, step=0.05, stop=5.0)
    assert abs(r["delta[1]"]).max() > 10 and abs(r["theta"].iloc[-1]) > 10
    m = flexarm.metrics(r)
    assert not m["stable"]
    assert m["envelope_growth"] > 2
    assert m["spectral_radius"] == pytest.approx(1.5087, abs=1e-3)
    breaches = r.attrs["breaches"]
    assert breaches and breaches[0]["status"] == "Warning" and breaches[0]["time"] == pytest.approx(0.4)
    assert "tip deflection" in breaches[0]["message"] and m["breaches"] == len(breaches)
    assert "tip deflection" in caplog.text  # also on the Python logger "flexarm"
    status = flexarm.verdict(r, m)
    assert status.startswith("breach: t = 0.4 s (Warning): ") and "unstable: " in status and "off target: " in status
    with pytest.raises(flexarm.ValidityError) as failure:
        flexarm.closed_loop(plant, controller, lifted, step=0.05, stop=5.0, strict=True)
    assert failure.value.time == pytest.approx(0.4) and "tip deflection" in str(failure.value)
    assert failure.value.breaches == breaches and len(failure.value.result) == len(r)


def test_a_loop_just_past_its_largest_stable_step_oscillates_without_decay(plant, controller):
    """At 1.01 x max_stable_step the arm started at its target with a small kick does not settle:
    the oscillation grows (no bounded decay) and the verdict says unstable; at 0.9 x the same kick
    dies out and the verdict is stable. The truth here is the run itself: the late amplitude
    against the early one."""
    parameters = {"J_h": 2.0, "law": "composite", "theta_start": math.pi / 2, "delta_start[1]": 1e-3,
                  "tip_deflection_limit": 1e9}  # the verdicts, not the plant's hard limit, judge it
    bound = flexarm.max_stable_step(parameters, plant=plant, controller=controller)
    for factor, decays in ((0.9, True), (1.01, False)):
        h = bound * factor
        r = flexarm.closed_loop(plant, controller, parameters, step=h, stop=h * round(3.0 / h), output_interval=h)
        d1 = np.abs(r["delta[1]"].to_numpy())
        t = r["time"].to_numpy()
        early, late = d1[(t > 0.2) & (t < 0.7)].max(), d1[t > t[-1] - 0.5].max()
        m = flexarm.metrics(r)
        assert (late < 0.5 * early) == decays, (factor, early, late)
        assert m["stable"] == decays and (m["spectral_radius"] < 1.0) == decays
        assert (m["envelope_growth"] > flexarm.GROWTH_TOLERANCE) == (not decays)
        assert (flexarm.verdict(r, m) == "ok") == decays


def test_the_verdict_agrees_with_the_run_on_the_gravity_and_stiffening_arm():
    """The user's 3-mode arm (L 0.8, m_beam 0.35, EI 12, m_payload 0.25, J_payload 5e-4, J_h 0.3)
    with mode_shapes = 1, g = 9.81, zeta 0.02 and geometric stiffening under composite control:
    whatever the controller's design does with it, the verdict must match the run: a swing of
    theta over the last 2 s of a 10 s run means not stable and not ok; a settled run on target
    is stable and ok (or the FMUs refuse the configuration, naming why)."""
    plant, controller = variant(3)
    arm = {"L": 0.8, "m_beam": 0.35, "EI": 12.0, "m_payload": 0.25, "J_payload": 5e-4, "J_h": 0.3, "mode_shapes": 1,
           "g": 9.81, "geometric_stiffening": True, "law": "composite", **{f"zeta[{j}]": 0.02 for j in (1, 2, 3)}}
    try:
        r = flexarm.closed_loop(plant, controller, arm, step=2e-4, stop=10.0, outputs=["theta", "delta[1]",
                                                                                           "delta[2]", "delta[3]"])
    except flexarm.SimulationError as e:
        assert e.reason, "a refusal names its reason"
        return
    late = r[r["time"] > 8.0]["theta"]
    swing = late.max() - late.min()
    m = flexarm.metrics(r)
    if swing > 0.1:
        assert not m["stable"] and flexarm.verdict(r, m) != "ok"
    else:
        assert swing < 1e-3, f"neither a cycle nor settled: theta swings {swing:.3g} rad over the last 2 s"
        status = flexarm.verdict(r, m)
        assert m["stable"], status
        # Settled: nothing but a logged breach may keep it from "ok".
        assert status == "ok" or (status.startswith("breach: ") and "unstable" not in status), status


def test_a_sweep_does_not_call_ok_a_run_that_misses_its_target_or_breaches(plant, controller):
    """A run stopped at 0.5 s ends at theta = 0.95 rad, well short of pi/2: "off target"; the
    runaway's row names its first breach; strict=True raises ValidityError once all have run."""
    runs = [{"law": 2, "J_h": 2.0, "step": 1e-3}, {"law": 2, "J_h": 2.0, "step": 0.05, "tip_deflection_limit": 1e9}]
    short = flexarm.sweep(runs[:1], stop=0.5, plant=plant, controller=controller, processes=1)
    assert 0.9 < short["theta_final"][0] < 1.05 and short["stable"][0]
    assert short["status"][0] == f"off target: theta ends at {short['theta_final'][0]:.4g} rad, target 1.571 rad"
    frame = flexarm.sweep(runs, stop=5.0, plant=plant, controller=controller, processes=1)
    assert frame["status"][0] == "ok" and frame["stable"][0]
    assert frame["status"][1].startswith("breach: t = 0.4 s (Warning): ") and not frame["stable"][1]
    assert frame["breaches"][1] > 0 and frame["spectral_radius"][1] > 1
    with pytest.raises(flexarm.ValidityError, match="run 1 of the sweep"):
        flexarm.sweep(runs, stop=5.0, plant=plant, controller=controller, processes=1, strict=True)


@pytest.mark.parametrize("J_h, law", paper_study.CASES)
def test_max_stable_step_is_the_scipy_models_bound(plant, controller, J_h, law):
    gains = paper_study.controller_gains((plant, controller), J_h)
    scipy_bound, _ = stability.largest_stable_step(law, J_h, gains)
    bound = flexarm.max_stable_step({"J_h": J_h, "model": "paper"}, law=law, plant=plant, controller=controller)
    assert bound == pytest.approx(scipy_bound, rel=2e-3)


@pytest.mark.parametrize("n", [1, 4, 8])
def test_max_stable_step_for_n_modes_separates_stable_from_unstable(n):
    """For any N the bound is where the spectral radius crosses 1 (0.99 x below, 1.01 x above)."""
    plant, controller = variant(n)
    parameters = {"J_h": 1.0, "law": "composite"}
    bound = flexarm.max_stable_step(parameters, plant=plant, controller=controller)
    assert 0 < bound < flexarm.stability.H_MAX
    below = flexarm.stability.spectral_radius_at(0.99 * bound, parameters, plant, controller)
    above = flexarm.stability.spectral_radius_at(1.01 * bound, parameters, plant, controller)
    assert below < 1.0 < above


def test_step_auto_is_a_safe_fraction_of_the_bound_and_divides_the_run(plant, controller):
    parameters = {"J_h": 2.0, "law": "composite", "model": "paper"}
    bound = flexarm.max_stable_step(parameters, plant=plant, controller=controller)
    r = flexarm.closed_loop(plant, controller, parameters, step="auto", stop=5.0)
    h = r.attrs["step"]
    assert h <= flexarm.AUTO_FRACTION * bound and h <= flexarm._loop.AUTO_STEP_MAX
    assert h > 0.9 * min(flexarm.AUTO_FRACTION * bound, flexarm._loop.AUTO_STEP_MAX)
    assert abs(5.0 / h - round(5.0 / h)) < 1e-9
    assert flexarm.metrics(r)["stable"]
    # A bound of 10.2 ms: a third is 3.4 ms, above the 1 ms cap.
    assert h == pytest.approx(1e-3)
    light = {"J_h": 0.0, "law": "composite", "model": "paper"}
    bound = flexarm.max_stable_step(light, plant=plant, controller=controller)
    r = flexarm.closed_loop(plant, controller, light, step="auto", stop=0.01, outputs=["theta"])
    assert r.attrs["step"] <= bound / 3 and abs(0.01 / r.attrs["step"] - round(0.01 / r.attrs["step"])) < 1e-6
