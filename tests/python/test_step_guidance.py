"""The step-size guidance across the options (study/step_guidance.py): its bounds from the FMUs'
exact derivatives agree with the independent SciPy model where both apply, its equilibrium with
gravity is one, and flexarm.linearize takes the Boolean option."""
import math
import pathlib

import numpy as np
import pytest

import flexarm
from study import paper_study
from study import stability
from study import step_guidance

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def rows():
    """N = 2 (the default FMUs), every J_h, law, model and option; no simulation."""
    return step_guidance.measure(ROOT / "fmus", modes=(2,), log=lambda *_: None)


def find(rows, J_h, law, model, option):
    return next(r for r in rows if (r["J_h"], r["law"], r["model"], r["option"]) == (J_h, law, model, option))


def _derivatives_with_fmpy(plant, stiffening, state):
    """The plant's derivatives at `state`, geometric_stiffening set through fmpy's own setBoolean
    (not through flexarm)."""
    import ctypes

    import fmpy
    from fmpy.fmi2 import FMU2Model
    md = fmpy.read_model_description(plant)
    variables = {v.name: v for v in md.modelVariables}
    fmu = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(plant), modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="fd")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.setInteger([variables["model"].valueReference], [1])
        fmu.setBoolean([variables["geometric_stiffening"].valueReference], [stiffening])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        while fmu.newDiscreteStates()[0]:
            pass
        fmu.enterContinuousTimeMode()
        names = [d.variable.derivative.name for d in md.derivatives]
        x = (ctypes.c_double * len(names))(*[state.get(n, 0.0) for n in names])
        fmu.setContinuousStates(x, len(names))
        dx = (ctypes.c_double * len(names))()
        fmu.getDerivatives(dx, len(names))
        return names, np.array(dx)
    finally:
        fmu.terminate()
        fmu.fmi2FreeInstance(fmu.component)


def test_linearize_sets_a_boolean_parameter(plant):
    """At rest the stiffening terms (quadratic in theta_dot) vanish to first order: A is the same
    with and without. Spinning at theta_dot = 5 rad/s they stiffen the beam: the column of A for
    delta[1] differs, and each equals the finite difference of the derivatives of an instance
    whose Boolean fmpy set itself."""
    off = flexarm.linearize(plant, parameters={"model": 1})
    on = flexarm.linearize(plant, parameters={"model": 1, "geometric_stiffening": True})
    np.testing.assert_array_equal(on.A, off.A)
    spinning = {"theta_dot": 5.0}
    columns = {}
    for stiffening in (False, True):
        lin = flexarm.linearize(plant, operating_point=spinning, parameters={"model": 1, "geometric_stiffening": stiffening})
        j = lin.states.index("delta[1]")
        eps = 1e-6
        names, up = _derivatives_with_fmpy(plant, stiffening, {**spinning, "delta[1]": eps})
        _, down = _derivatives_with_fmpy(plant, stiffening, {**spinning, "delta[1]": -eps})
        assert names == lin.states
        fd = (up - down) / (2 * eps)
        np.testing.assert_allclose(lin.A[:, j], fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(fd)))
        columns[stiffening] = lin.A[:, j]
    d_ddot = lin.states.index("delta_dot[1]")
    # Stiffening adds stiffness: d(delta_ddot_1)/d(delta_1) is more negative, visibly.
    assert columns[True][d_ddot] < columns[False][d_ddot] - 1.0
    with pytest.raises(ValueError):
        flexarm.linearize(plant, parameters={"geometric_stiffening": 2})


@pytest.mark.parametrize("J_h, law", paper_study.CASES)
def test_the_bounds_without_options_are_those_of_the_scipy_model(plant, controller, rows, J_h, law):
    gains = paper_study.controller_gains((plant, controller), J_h)
    scipy_bound, _ = stability.largest_stable_step(law, J_h, gains)
    assert find(rows, J_h, law, "paper", "off")["stable_step"] == pytest.approx(scipy_bound, rel=2e-3)


def test_geometric_stiffening_changes_nothing_at_rest(rows):
    assert step_guidance.stiffening_changes_nothing(rows) == 0.0


def test_the_gravity_point_is_the_held_equilibrium(rows):
    for r in (r for r in rows if r["option"] == "g = 9.81"):
        assert r["residual"] < 1e-10
        assert r["torque"] == pytest.approx(9.81 * (0.2 * 1.2 / 2 + 0.1 * 1.2), rel=1e-4)  # g (m L/2 + M_p L)
        assert r["point"]["delta[1]"] < -0.01  # the beam sags
        if r["model"] == "paper":
            # The paper's equations with the controller's diagonal K: held at theta_ref exactly,
            # and the linearized loop is that of rest (gravity's terms cancel).
            assert abs(r["point"]["theta"]) < 1e-12
            off = find(rows, r["J_h"], r["law"], "paper", "off")["stable_step"]
            assert r["stable_step"] == pytest.approx(off, rel=2e-3)


def test_damping_lifts_the_bound_and_a_run_confirms_it(rows):
    """zeta = 0.05: computed torque with J_h = 2 is then limited by the rigid loop only; the FMUs
    decay at 0.8 times the bound and grow at 1.25 times (composite, the cheaper check)."""
    assert find(rows, 2.0, "computed_torque", "paper", "zeta = 0.05")["stable_step"] > 10 * \
        find(rows, 2.0, "computed_torque", "paper", "off")["stable_step"]
    row = find(rows, 2.0, "composite", "full", "zeta = 0.05")
    assert step_guidance.growth(row, 0.8 * row["stable_step"]) < 0.01
    assert step_guidance.growth(row, 1.25 * row["stable_step"]) > 100 or math.isinf(
        step_guidance.growth(row, 1.25 * row["stable_step"]))


def test_the_command_writes_the_table(tmp_path):
    assert step_guidance.main(["--fmus", str(ROOT / "fmus"), "--modes", "2", "--no-check", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "step_guidance.md").read_text()
    assert "| 2 | 0 | composite | paper |" in text and "largest relative difference of the bounds 0.0e+00" in text
    import json
    cases = json.loads((tmp_path / "step_guidance.json").read_text())["cases"]
    assert len(cases) == 2 * 2 * 2 * len(step_guidance.OPTIONS)


def test_a_loop_unstable_at_every_step_scanned_reads_as_below_the_scan():
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0])
    assert stability.largest_stable_step_of(A, B, np.array([1e18, 1e9])) == 0.0
    assert step_guidance._bound(0.0) == "< 1e-08"
