"""The packaged FlexibleArm.fmu driven by fmpy: validation, open-loop physics, FMU states."""
import pickle
import subprocess
import sys

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.optimize import minimize_scalar

from study import arm_reference

STATE = ["theta", "delta[1]", "delta[2]", "theta_dot", "delta_dot[1]", "delta_dot[2]"]


def torque_signal(times, values):
    return np.array(list(zip(times, values)), dtype=[("time", float), ("torque", float)])


def test_validate_fmu_reports_no_problems(plant):
    assert validate_fmu(plant) == []


def test_model_description_declares_the_interface(plant):
    md = fmpy.read_model_description(plant)
    variables = {v.name: v for v in md.modelVariables}
    assert variables["torque"].causality == "input"
    for name in STATE + ["tip_x", "tip_y", "tip_deflection"]:
        assert variables[name].causality == "output"
        assert variables[name].description
    assert variables["theta"].displayUnit == "deg"
    for name, start in dict(J_h=2, m_beam=0.2, m_payload=0.1, J_payload=0.001, L=1.2, EI=60).items():
        assert float(variables[name].start) == start
    # Only the tip acceleration and the clamp's reaction torque depend on the torque directly;
    # every other output on the states.
    states = {d.variable.derivative.name for d in md.derivatives}
    assert states == set(STATE)
    for out in md.outputs:
        knowns = {d.name for d in out.dependencies}
        direct = out.variable.name in ("tip_acceleration", "hub_reaction_torque")
        allowed = states | ({"torque"} if direct else set())
        assert out.dependencies and knowns <= allowed, out.variable.name
    assert "torque" in {d.name for o in md.outputs if o.variable.name == "tip_acceleration" for d in o.dependencies}
    # Model Exchange and Co-Simulation from one binary, both with directional derivatives.
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "FlexibleArm"
    assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.providesDirectionalDerivative
    assert md.defaultExperiment.stopTime == "5" and md.defaultExperiment.stepSize == "1e-3"


def test_stiff_beam_under_constant_torque_is_the_rigid_parabola(plant):
    torque = 2.0
    result = fmpy.simulate_fmu(plant, start_values={"EI": 6e6}, stop_time=1.0, output_interval=0.01,
                               input=torque_signal([0, 1], [torque, torque]), output=["theta"])
    M, _ = arm_reference.matrices(**arm_reference.PAPER)
    rigid = torque * result["time"] ** 2 / (2 * M[0, 0])
    np.testing.assert_allclose(result["theta"], rigid, rtol=1e-5, atol=1e-9)


def test_angular_momentum_is_the_integral_of_the_torque(plant):
    times = np.linspace(0, 2, 401)
    torque = 3.0 * np.sin(4 * times)
    result = fmpy.simulate_fmu(plant, stop_time=2.0, output_interval=0.005, output=["angular_momentum"],
                               input=torque_signal(times, torque))
    # fmpy holds each input sample up to the next (zero-order hold): the integral is a sum.
    impulse = np.concatenate([[0.0], np.cumsum(torque[:-1] * np.diff(times))])
    np.testing.assert_allclose(result["angular_momentum"], impulse, atol=1e-7)


def test_full_model_conserves_energy_over_10_s(plant):
    result = fmpy.simulate_fmu(plant, start_values={"model": 2}, stop_time=10.2, output_interval=0.01,
                               relative_tolerance=1e-11, output=["energy", "delta[1]"],
                               input=torque_signal([0, 0.2, 0.2, 10.2], [20, 20, 0, 0]))
    free = result["time"] >= 0.2 + 1e-9
    energy = result["energy"][free]
    assert np.ptp(result["delta[1]"][free]) > 1e-3, "the beam must be vibrating"
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-8


def dominant_frequencies(t, signals, count):
    """The `count` strongest spectral lines of the signals [rad/s], each refined by maximizing
    the windowed DFT magnitude around its FFT bin."""
    dt = t[1] - t[0]
    window = np.hanning(len(t))
    lines = []
    for x in signals:
        x = (x - x.mean()) * window
        spectrum = np.abs(np.fft.rfft(x, 8 * len(x)))
        omega = 2 * np.pi * np.fft.rfftfreq(8 * len(x), dt)
        peaks = [i for i in range(1, len(spectrum) - 1) if spectrum[i] >= spectrum[i - 1] and spectrum[i] > spectrum[i + 1]]
        best = sorted(peaks, key=lambda i: -spectrum[i])[:count]
        for i in best:
            magnitude = lambda w: -abs(np.sum(x * np.exp(-1j * w * t)))
            step = omega[1] - omega[0]
            w = minimize_scalar(magnitude, bounds=(omega[i] - step, omega[i] + step), method="bounded",
                                options={"xatol": 1e-6}).x
            lines.append((spectrum[i] / spectrum.max(), w))
    strongest = sorted(lines, reverse=True)
    found = []
    for _, w in strongest:
        if all(abs(w - f) > 1.0 for f in found):
            found.append(w)
    return sorted(found[:count])


@pytest.mark.parametrize("J_h, reference", [
    (2.0, lambda: arm_reference.free_frequencies(J_h=2.0)),
    (1e6, lambda: arm_reference.clamped_frequencies()),
])
def test_free_vibration_frequencies_are_the_linearized_eigenvalues(plant, J_h, reference):
    # A small torque doublet leaves the arm nearly at rest and vibrating in both modes. The
    # reference's stiffness is the paper's diagonal K: the plant runs the paper's equations.
    pulse = 1e-3 * (1 + J_h)
    result = fmpy.simulate_fmu(plant, start_values={"J_h": J_h, "model": 1}, stop_time=20.0, output_interval=1e-3,
                               relative_tolerance=1e-10, output=["delta[1]", "delta[2]"],
                               input=torque_signal([0, 0.005, 0.005, 0.01, 0.01, 20], [pulse, pulse, -pulse, -pulse, 0, 0]))
    free = result["time"] > 0.01
    t = result["time"][free]
    measured = dominant_frequencies(t, [result["delta[1]"][free], result["delta[2]"][free]], 2)
    expected = reference()
    np.testing.assert_allclose(measured, expected, rtol=2e-4)
    if J_h > 1e5:
        # The clamped limit: about 26.4 and 206.7 rad/s.
        np.testing.assert_allclose(measured, [26.4, 206.7], rtol=2e-3)


def run_slave(path, steps, torque, slave=None, t0=0.0, h=1e-3):
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if slave is None:
        unzipped = fmpy.extract(path)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="arm")
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
    t = t0
    for i in range(steps):
        slave.setReal([vr["torque"]], [torque(t)])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)  # raises unless fmi2OK
        t = t0 + (i + 1) * h
    return slave, [vr[name] for name in STATE], t


def test_get_set_fmu_state_round_trip_is_bit_identical(plant):
    slave, state_vrs, t = run_slave(plant, 300, lambda t: 5 * np.sin(9 * t))
    saved = slave.getFMUState()
    run_slave(plant, 200, lambda t: -2.0, slave, t)
    first = slave.getReal(state_vrs)
    slave.setFMUState(saved)
    run_slave(plant, 200, lambda t: -2.0, slave, t)
    assert slave.getReal(state_vrs) == first
    slave.freeFMUState(saved)
    slave.terminate()
    slave.freeInstance()


RESTORE = """
import pickle, sys
sys.path.insert(0, {here!r})
from test_flexible_arm import run_slave
from fmpy.fmi2 import FMU2Slave
import fmpy
path, blob, t = pickle.load(open(sys.argv[1], 'rb'))
md = fmpy.read_model_description(path)
slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path), modelIdentifier='FlexibleArm', instanceName='other')
slave.instantiate()
state = slave.deSerializeFMUstate(blob)
slave.setFMUState(state)
slave, vrs, _ = run_slave(path, 200, lambda t: -2.0, slave, t)
print(repr(slave.getReal(vrs)))
"""


def test_serialized_state_continues_bit_identically_in_a_fresh_process(plant, tmp_path):
    slave, state_vrs, t = run_slave(plant, 300, lambda t: 5 * np.sin(9 * t))
    blob = slave.serializeFMUstate(slave.getFMUState())
    run_slave(plant, 200, lambda t: -2.0, slave, t)
    here = str(__import__("pathlib").Path(__file__).parent)
    job = tmp_path / "state.pickle"
    job.write_bytes(pickle.dumps((plant, bytes(blob), t)))
    out = subprocess.run([sys.executable, "-c", RESTORE.format(here=here), str(job)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert eval(out.stdout.strip().splitlines()[-1]) == slave.getReal(state_vrs)
