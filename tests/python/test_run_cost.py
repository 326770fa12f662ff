"""What a sweep's run saves must change nothing: the metrics of a run's arrays (Loop.samples)
against those of its DataFrame, the Jacobian in one native call against the column-by-column
calls, reset and reused stability instances against fresh ones, and an operating point kept
for its design against one linearized anew; each bit for bit."""
import math

import numpy as np
import pandas as pd
import pytest

import flexarm
from flexarm import _native, stability

OUTPUTS = ["theta", "delta[1]", "delta[2]", "torque"]


def same(a, b):
    """Equal bit for bit, NaN equal to NaN."""
    return type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


@pytest.mark.parametrize("parameters", [{"J_h": 0.5, "law": "composite"}, {"J_h": 2.0, "law": 1, "m_payload": 0.4},
                                        {"J_h": 1.0, "g": -9.81, "geometric_stiffening": True}])
def test_the_metrics_of_the_samples_are_those_of_the_frame(plant, controller, parameters):
    lp = flexarm.loop(plant, controller, 1e-3)
    run = lp.samples(parameters, stop=3.0, output_interval=1e-3, outputs=OUTPUTS, echo=False)
    frame = lp.run(parameters, stop=3.0, output_interval=1e-3, outputs=OUTPUTS, echo=False)
    pd.testing.assert_frame_equal(run.frame(), frame, check_exact=True)
    a, b = flexarm.metrics(run), flexarm.metrics(frame)
    assert a.keys() == b.keys() and all(same(a[k], b[k]) for k in a), (a, b)
    assert flexarm.verdict(run, a) == flexarm.verdict(frame, b)


def test_the_native_jacobian_is_the_column_by_column_one(plant, controller, monkeypatch):
    assert _native.jacobian() is not None, "no C compiler: the native loops could not be built"
    parameters = {"J_h": 1.0, "law": 2}
    native = stability.operating_point(plant, controller, parameters)
    stability.clear_memo()
    monkeypatch.setattr(_native, "jacobian", lambda: None)
    python = stability.operating_point(plant, controller, parameters)
    for name in ("A", "B", "F"):
        assert np.array_equal(native[name], python[name]), name
        assert np.any(native[name] != 0.0), name


def test_reused_instances_and_kept_designs_give_fresh_results(plant, controller):
    """Designs in a row through reset instances (one refused on the way, whose instance is
    freed), then each again from the kept linearization: every spectral radius equal to the one
    of instances made for it alone."""
    designs = [{"J_h": 0.5, "law": 2}, {"J_h": 2.0, "law": 1, "g": -9.81}, {"L": -1.0}, {"J_h": 1.5, "law": 2}]
    seen = []
    for parameters in designs + designs:
        try:
            seen.append(stability.spectral_radius_at(2e-3, parameters, plant, controller))
        except flexarm.SimulationError as e:
            seen.append(e.call)
    stability.clear_memo()
    fresh = []
    for parameters in designs:
        stability._IDLE.clear()
        try:
            fresh.append(stability.spectral_radius_at(2e-3, parameters, plant, controller))
        except flexarm.SimulationError as e:
            fresh.append(e.call)
    assert seen == fresh + fresh
    assert isinstance(fresh[2], str) and fresh[2].startswith("fmi2SetReal(L")
    # A kept linearization is a copy: changing what a call returned changes no later call.
    op = stability.operating_point(plant, controller, designs[0])
    op["A"][:] = 0.0
    assert stability.spectral_radius_at(2e-3, designs[0], plant, controller) == fresh[0]
