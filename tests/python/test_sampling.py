"""The native sampling loop (python/flexarm/_sampler.c): the same samples, bit for bit, as the
per-step Python loop it replaces, for every sampling, in a run that fails part way and with the
breaches logged at the same times."""
import pandas as pd
import pytest

import flexarm
from flexarm import _native


@pytest.fixture
def loops(plant, controller):
    """The same loop sampled natively and from Python (the sampling is a class default; each
    instance here sets its own)."""
    native, python = flexarm.Loop(plant, controller, 1e-3), flexarm.Loop(plant, controller, 1e-3)
    native.sampling, python.sampling = "native", "python"
    return native, python


def test_the_native_loop_is_available_here():
    assert _native.sampler() is not None, "no C compiler: the native sampling loop could not be built"


@pytest.mark.parametrize("interval", [None, 1e-3, 5e-3, 0.25])
def test_native_and_python_sampling_give_the_same_table(loops, interval):
    native, python = loops
    parameters = {"J_h": 0.5, "law": "composite", "m_payload": 0.3}
    a = native.run(parameters, stop=2.0, output_interval=interval)
    b = python.run(parameters, stop=2.0, output_interval=interval)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert a.attrs["output_interval"] == b.attrs["output_interval"]


def test_a_failing_run_fails_the_same_way_and_its_breaches_come_at_the_same_times(plant, controller):
    """J_h = 2, composite on the paper's equations at 12.5 ms: warnings, then fmi2Discard."""
    failures = {}
    for sampling in ("native", "python"):
        lp = flexarm.Loop(plant, controller, 0.0125)
        lp.sampling = sampling
        with pytest.raises(flexarm.SimulationError) as e:
            lp.run({"J_h": 2.0, "law": 2, "model": 1}, stop=2.5, output_interval=0.0125)
        failures[sampling] = e.value
    a, b = failures["native"], failures["python"]
    assert a.status == b.status == 2 and a.time == b.time and str(a) == str(b)
    pd.testing.assert_frame_equal(a.result, b.result, check_exact=True)
    assert [(m["time"], m["message"]) for m in a.messages] == [(m["time"], m["message"]) for m in b.messages]
    # A breach logged inside a step carries the step's time (the FMU's own "at t = ..." first).
    warnings = [m for m in a.messages if m["status"] == "Warning"]
    assert warnings and all(m["time"] is not None and 0 < m["time"] < a.time + 0.0125 for m in warnings)
