"""Both FMUs as an fmpy user first meets them: validation and a run with the DefaultExperiment."""
import math

import fmpy
import numpy as np
from fmpy.validation import validate_fmu


def test_both_validate_and_run_their_default_experiment(plant, controller):
    for path in (plant, controller):
        assert validate_fmu(path) == []
        result = fmpy.simulate_fmu(path)
        assert math.isclose(result["time"][-1], 5.0)
        for name in result.dtype.names:
            assert np.all(np.isfinite(result[name])), name


def test_the_controller_alone_applies_its_law_to_its_start_values(controller):
    # At rest at theta = 0 with the 90 degree reference, both laws start with M11 * k_p * pi/2.
    m11 = 2.0 + 0.001 + 0.2 * 1.2**2 / 3 + 0.1 * 1.2**2
    for law in (1, 2):
        r = fmpy.simulate_fmu(controller, start_values={"law": law}, stop_time=0.01, output=["torque", "torque_fast"])
        slow = r["torque"] - r["torque_fast"]
        np.testing.assert_allclose(slow, m11 * 16 * math.pi / 2, rtol=1e-12)
        assert np.all(r["torque_fast"] == 0) == (law == 1)


def test_the_plants_default_model_is_full_and_survives_a_steady_torque_without_joint_inertia(plant):
    """`model` defaults to 2 = full (docs/FlexibleArm.html, "Why full is the default"): with
    J_h = 0 and 1 N m held for 2 s the default run finishes with the energy balance E = T theta
    (the work of a constant torque); the paper's equations run away (fmpy raises on fmi2Discard)."""
    md = fmpy.read_model_description(plant)
    assert next(v for v in md.modelVariables if v.name == "model").start == "2"
    torque = np.array([(0.0, 1.0), (2.0, 1.0)], dtype=[("time", float), ("torque", float)])
    r = fmpy.simulate_fmu(plant, start_values={"J_h": 0.0}, stop_time=2.0, output_interval=1e-3, input=torque,
                          output=["theta", "theta_dot", "energy"])
    assert math.isclose(r["time"][-1], 2.0) and abs(r["theta_dot"][-1]) < 10
    assert np.max(np.abs(r["energy"] - r["theta"])) <= 1e-6 * r["energy"][-1]
    calls = []
    try:
        paper = fmpy.simulate_fmu(plant, start_values={"J_h": 0.0, "model": 1}, stop_time=2.0, output_interval=1e-3,
                                  input=torque, output=["theta_dot"], fmi_call_logger=calls.append)
    except fmpy.fmi1.FMICallException:  # fmpy goes on after fmi2Discard; the next fmi2SetReal is refused
        assert any(c.startswith("fmi2DoStep(") and c.endswith("-> DISCARD") for c in calls), calls[-3:]
    else:
        assert np.max(np.abs(paper["theta_dot"])) > 100, "the paper's equations did not run away"
