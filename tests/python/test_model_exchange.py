"""Both FMUs through fmpy's Model Exchange interface: CVode on the FMU's derivatives reproduces
the FMU's own Co-Simulation stepper, the linearization from fmi2GetDirectionalDerivative has the
arm's natural frequencies (computed independently by arm_reference, with SciPy), and the
controller's Jacobian is its gain vector."""
import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model

from study import arm_reference

STATES = ["theta", "delta[1]", "delta[2]", "theta_dot", "delta_dot[1]", "delta_dot[2]"]
OUTPUTS = STATES + ["tip_x", "tip_y", "tip_deflection"]
# A torque step profile: repeated time points make fmpy step the input, not ramp it.
PROFILE = np.array([(0.0, 1.0), (0.5, 1.0), (0.5, -1.0), (1.0, -1.0), (1.0, 0.0), (2.0, 0.0)],
                   dtype=[("time", float), ("torque", float)])


def run(plant, fmi_type, tolerance, **start):
    kwargs = dict(solver="CVode") if fmi_type == "ModelExchange" else {}
    r = fmpy.simulate_fmu(plant, fmi_type=fmi_type, input=PROFILE, stop_time=2.0, output_interval=1e-3,
                          output=OUTPUTS, relative_tolerance=tolerance, start_values=start, **kwargs)
    # ME results carry each input event twice (before and after); keep the value after it.
    t = r["time"]
    keep = np.append(t[1:] != t[:-1], True)
    return r[keep]


@pytest.mark.parametrize("model", [1, 2])
def test_cvode_on_model_exchange_reproduces_co_simulation(plant, model):
    gaps = {}
    for tolerance in (1e-6, 1e-9):
        cs, me = run(plant, "CoSimulation", tolerance, model=model), run(plant, "ModelExchange", tolerance, model=model)
        np.testing.assert_array_equal(cs["time"], me["time"])
        for name in OUTPUTS:
            scale = np.max(np.abs(cs[name]))
            gap = np.max(np.abs(cs[name] - me[name])) / scale
            # Global error of a variable-step BDF at this tolerance, for the weakest (second) mode.
            assert gap < 2e4 * tolerance, f"{name} at rtol {tolerance}: {gap:.2e} of its range"
            gaps[name, tolerance] = gap
    # Both converge to one solution: the gap shrinks with the tolerance (a wrong derivative would not).
    for name in OUTPUTS:
        assert gaps[name, 1e-9] < gaps[name, 1e-6] / 100, (name, gaps[name, 1e-9], gaps[name, 1e-6])


def model_exchange(fmu_path, start=None):
    md = fmpy.read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(fmu_path),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName="linearize")
    m.instantiate()
    m.setupExperiment(startTime=0.0)
    for name, value in (start or {}).items():
        (m.setInteger if isinstance(value, int) else m.setReal)([vr[name]], [value])
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    return md, vr, m


@pytest.mark.parametrize("J_h", [2.0, 0.0])
def test_the_jacobian_at_rest_has_the_natural_frequencies(plant, J_h):
    # The reference is the paper's equations (diagonal K): model = 1, not the default.
    md, vr, m = model_exchange(plant, {"J_h": J_h, "model": 1})
    states = [d.variable.derivative.valueReference for d in md.derivatives]
    ders = [d.variable.valueReference for d in md.derivatives]
    A = np.column_stack([m.getDirectionalDerivative(ders, [s], [1.0]) for s in states])
    eig = np.linalg.eigvals(A)
    omega = np.sort(np.abs(eig.imag))[2::2]
    reference = arm_reference.free_frequencies(J_h=J_h)
    np.testing.assert_allclose(omega, reference, rtol=1e-6)
    assert np.max(np.abs(eig.real)) < 1e-9 * reference[-1]
    assert np.sort(np.abs(eig))[:2].max() < 1e-9 * reference[-1], "the rigid mode is a double zero"
    m.terminate()
    m.freeInstance()


@pytest.mark.parametrize("law", [1, 2])
def test_the_controller_jacobian_is_the_gain_of_its_linear_law(controller, law):
    md = fmpy.read_model_description(controller)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(controller),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName="gains")
    m.instantiate()
    m.setupExperiment(startTime=0.0)
    m.setInteger([vr["law"]], [law])
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    gradient = np.array([m.getDirectionalDerivative([vr["torque"]], [vr[n]], [1.0])[0] for n in inputs])
    rng = np.random.default_rng(3)
    u = rng.normal(size=len(inputs))
    m.setReal([vr[n] for n in inputs], list(u))
    torque = m.getReal([vr["torque"]])[0]
    # The law is linear and homogeneous in its inputs: torque = gradient . u.
    assert torque == pytest.approx(gradient @ u, rel=1e-12)
    # Computed torque, the slow part of both: M11 (theta_ref_ddot + k_v e' + k_p e) with the
    # paper's k_p = 16, k_v = 8, so its gradient on the reference is M11 (16, 8, 1).
    g = {n: gradient[inputs.index(n)] for n in inputs}
    m11 = arm_reference.matrices(**arm_reference.PAPER)[0][0, 0]
    expected = [16 * m11, 8 * m11, m11] if law == 1 else None
    if law == 1:
        np.testing.assert_allclose([g["theta_ref"], g["theta_ref_dot"], g["theta_ref_ddot"]], expected, rtol=1e-12)
        np.testing.assert_allclose([g["theta"], g["theta_dot"]], [-16 * m11, -8 * m11], rtol=1e-12)
    deflections = [gradient[inputs.index(n)] for n in inputs if n.startswith("delta")]
    assert all(g == 0 for g in deflections) == (law == 1)
    m.terminate()
    m.freeInstance()
