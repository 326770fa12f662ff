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
