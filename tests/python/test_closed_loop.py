"""The closed loop: FlexibleArm with ArmController reproduces the paper (through the study), and
the plant takes any other controller with the same interface."""
import json
import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from study import paper_study


@pytest.fixture(scope="module")
def study(tmp_path_factory, plant, controller):
    out = tmp_path_factory.mktemp("study")
    assert paper_study.main(["--out", str(out), "--fmus", str(paper_study.pathlib.Path(plant).parent)]) == 0
    return out, json.loads((out / "results.json").read_text())


def case(study, J_h, law):
    return next(c for c in study[1]["cases"] if c["J_h"] == J_h and c["law"] == law)


@pytest.mark.parametrize("J_h, law", paper_study.CASES)
@pytest.mark.parametrize("quantity", ["delta1_peak", "delta2_peak", "rise_time"])
def test_each_case_matches_the_paper_within_5_percent(study, J_h, law, quantity):
    ours, paper = case(study, J_h, law)["metrics"][quantity], paper_study.PAPER[(J_h, law)][quantity]
    if (J_h, law, quantity) == (2.0, "computed_torque", "delta2_peak"):
        # The documented exception: the first, largest excursion is the torque step's transient,
        # larger than the paper's -1.4e-4; the next excursions are smaller than it.
        m = case(study, J_h, law)["metrics"]
        assert m["delta2_peak_time"] < 0.02 and ours < paper
        coarse = study[1]["delta2_sampling"]["0.01"]
        assert paper < coarse < 0, "sampled every 10 ms the transient reads above the paper's value"
        return
    assert abs(ours / paper - 1) <= 0.05, f"{quantity}: {ours} vs {paper}"


def test_oscillation_claims(study):
    assert case(study, 2.0, "computed_torque")["metrics"]["delta1_after_4s"] > paper_study.SETTLE_FRACTION
    for J_h, law in [(2.0, "composite"), (0.0, "computed_torque"), (0.0, "composite")]:
        assert case(study, J_h, law)["metrics"]["settling_time"] < 1.8


def test_steps_and_figures(study):
    out, results = study
    for c in results["cases"]:
        # The bound from the linearized sampled loop is checked by the FMUs themselves: inside it
        # (0.8x) the loop settles; and the step used is fine enough that doubling it moves the
        # metrics by less than 1 %. (That the step is a third of the bound is the study's rule,
        # not a finding, so it is not asserted.)
        assert c["change_at_double_step"] < 0.01
        assert c["growth"]["0.8"] < 1.0
        assert c["radius"]["0.8"] < 1.0
    # Past its bound each loop (but the barely damped one, see results.md) diverges in the FMUs.
    for J_h, law in [(2.0, "composite"), (0.0, "computed_torque"), (0.0, "composite")]:
        assert case(study, J_h, law)["growth"]["1.25"] > 1.0
    assert case(study, 2.0, "computed_torque")["radius"]["1.25"] > 1.0
    steps = {(c["J_h"], c["law"]): c["stable_step"] for c in results["cases"]}
    assert steps[(0.0, "composite")] < steps[(0.0, "computed_torque")] / 50 < steps[(2.0, "composite")] / 50
    figures = sorted(p.name for p in out.glob("fig*.png"))
    numbers = sorted(int(n) for f in figures for n in f[3:8].split("-"))
    assert numbers == list(range(3, 23))
    assert all((out / f).stat().st_size > 10_000 for f in figures)


def test_a_pd_controller_in_python_drives_the_same_plant(plant):
    """Replace ArmController by a PD law written here: the plant FMU needs no change. With a
    stiff beam the loop is the rigid critically damped one, theta = theta_d (1 - (1 + w t) e^{-w t})."""
    md = fmpy.read_model_description(plant)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(plant), modelIdentifier="FlexibleArm", instanceName="pd")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.setReal([vr["EI"]], [6e6])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    m11 = 2.0 + 0.001 + 0.2 * 1.2**2 / 3 + 0.1 * 1.2**2
    w, h, target = 4.0, 1e-4, math.pi / 2
    worst = 0.0
    for i in range(30000):
        t = i * h
        theta, theta_dot = slave.getReal([vr["theta"], vr["theta_dot"]])
        rigid = target * (1 - (1 + w * t) * math.exp(-w * t))
        worst = max(worst, abs(theta - rigid))
        slave.setReal([vr["torque"]], [m11 * (w * w * (target - theta) - 2 * w * theta_dot)])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    assert worst < 2e-3 * target, worst
    assert abs(slave.getReal([vr["theta"]])[0] - target) < 2e-3
    slave.terminate()
    slave.freeInstance()
