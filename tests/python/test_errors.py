"""Errors a user can act on: a failed FMI call names the call and carries the FMU's logged
reason; values the loop cannot take get one sentence naming the rule; Booleans take their
usual spellings; every N-mode FMU runs through closed_loop, metrics, sweep, the plots and the
report."""
import math
import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"


def test_a_refused_parameter_names_the_call_and_the_fmus_reason(plant, controller):
    with pytest.raises(flexarm.SimulationError) as failure:
        flexarm.closed_loop(plant, controller, {"L": -1}, stop=0.01)
    e = failure.value
    assert "parameter L = -1 must be finite and > 0" in str(e) and "fmi2SetReal(L = -1.0)" in str(e)
    assert e.call == "fmi2SetReal(L = -1.0)" and e.status == 3
    assert "parameter L = -1 must be finite and > 0" in e.reason
    # The loop is usable again after the refusal.
    assert flexarm.closed_loop(plant, controller, {"L": 1.2}, stop=0.01)["theta"].iloc[-1] > 0


@pytest.mark.parametrize("kwargs, sentence", [
    ({"step": 0}, "step must be a finite time > 0 s, got 0"),
    ({"step": -1e-3}, "step must be a finite time > 0 s, got -0.001"),
    ({"step": float("nan")}, "step must be a finite time > 0 s"),
    ({"stop": 0}, "stop must be a finite time > 0 s, got 0"),
    ({"stop": -1.0}, "stop must be a finite time > 0 s"),
    ({"stop": float("inf")}, "stop must be a finite time > 0 s, got inf"),
    ({"step": "fast"}, "step must be a number of seconds or 'auto', got 'fast'"),
    ({"stop": 0.0105}, "stop = 0.0105 s is not a whole number of steps of 0.001 s"),
    ({"output_interval": 0}, "output_interval must be a finite time > 0 s, got 0"),
    ({"output_interval": 1.5e-3}, "output_interval = 0.0015 s is not a whole number of steps of 0.001 s"),
    ({"parameters": {"theta_ref": float("nan")}}, "theta_ref = nan: a parameter's value must be a finite number"),
    ({"parameters": {"J_h": float("inf")}}, "J_h = inf: a parameter's value must be a finite number"),
    ({"parameters": {"J_h": "heavy"}}, "J_h is a Real parameter: give a number, got 'heavy'"),
    ({"parameters": {"kp": 3.0}}, "unknown parameters 'kp' (did you mean 'k_p'?)"),
    ({"parameters": {"m_paylod": 0.3}}, "unknown parameters 'm_paylod' (did you mean 'm_payload'?)"),
    ({"outputs": ["thta"]}, "unknown outputs 'thta' (did you mean 'theta'?)"),
    ({"parameters": {"law": "pid"}}, "law = 'pid' is not one of its items: 'computed_torque' (1), 'composite' (2)"),
    ({"parameters": {"law": 1.5}}, "law is an Integer parameter: give a whole number or one of"),
    ({"parameters": {"geometric_stiffening": "yes"}},
     "geometric_stiffening is a Boolean parameter: give True or False (or \"true\"/\"false\"), got 'yes'"),
    ({"parameters": {"geometric_stiffening": 2}}, "geometric_stiffening is a Boolean parameter"),
])
def test_a_value_the_loop_cannot_take_gets_one_sentence(plant, controller, kwargs, sentence):
    kwargs = {"stop": 0.01, **kwargs}
    with pytest.raises(ValueError) as failure:
        flexarm.closed_loop(plant, controller, **kwargs)
    text = str(failure.value)
    assert text.startswith(sentence) or sentence in text, text
    assert "\n" not in text and "Traceback" not in text


@pytest.mark.parametrize("spelling, value", [(True, True), ("true", True), ("TRUE", True), ("false", False),
                                             (False, False), (1, True), (np.bool_(True), True)])
def test_booleans_take_their_usual_spellings_and_reach_the_plant(plant, controller, spelling, value):
    """Stiffening on, the spinning beam is stiffer: delta_1's peak is smaller than without it."""
    r = flexarm.closed_loop(plant, controller, {"geometric_stiffening": spelling, "law": 1}, stop=0.5)
    assert r.attrs["parameters"]["geometric_stiffening"] is value
    off = flexarm.closed_loop(plant, controller, {"geometric_stiffening": False, "law": 1}, stop=0.5)
    on = flexarm.closed_loop(plant, controller, {"geometric_stiffening": True, "law": 1}, stop=0.5)
    assert r["delta[1]"].abs().max() == (on if value else off)["delta[1]"].abs().max()
    assert on["delta[1]"].abs().max() < off["delta[1]"].abs().max() * (1 - 1e-4)


def variants():
    out = []
    for n in range(1, 9):
        pair = (FMUS / "FlexibleArm.fmu", FMUS / "ArmController.fmu") if n == 2 else \
            (FMUS / f"FlexibleArm_{n}modes.fmu", FMUS / f"ArmController_{n}modes.fmu")
        out.append(pytest.param(n, *map(str, pair), marks=[] if all(p.is_file() for p in pair) else pytest.mark.skip(
            reason=f"no {n}-mode FMUs in fmus/ (cargo run --release --bin package -- fmus --modes {n})")))
    return out


@pytest.mark.parametrize("n, plant_n, controller_n", variants())
def test_every_n_mode_fmu_runs_through_metrics_sweep_plots_and_report(tmp_path, n, plant_n, controller_n):
    import matplotlib
    matplotlib.use("Agg")
    # Computed torque: its largest stable step stays above the default 1 ms for every N (the fast
    # LQR's does not: docs/modes.md).
    r = flexarm.closed_loop(plant_n, controller_n, {"J_h": 2.0, "law": "computed_torque"}, stop=1.0)
    assert [f"delta[{j}]" for j in range(1, n + 1)] == [c for c in r.columns if c.startswith("delta[")]
    m = flexarm.metrics(r)
    assert set(flexarm.METRICS) == set(m)
    assert m["delta1_peak"] == r["delta[1]"].to_numpy()[np.argmax(np.abs(r["delta[1]"].to_numpy()))]
    assert math.isnan(m["delta2_peak"]) if n == 1 else m["delta2_peak"] == r["delta[2]"].to_numpy()[
        np.argmax(np.abs(r["delta[2]"].to_numpy()))]
    table = flexarm.sweep({"J_h": [1.0, 2.0]}, laws=(1,), stop=1.0, plant=plant_n, controller=controller_n, processes=1)
    assert len(table) == 2 and not table["status"].str.startswith("error").any(), list(table["status"])
    assert table["delta1_peak"][1] == m["delta1_peak"]
    fig = flexarm.plot_run(r)
    assert len(fig.axes) == (3 if n == 1 else 4)  # theta, delta[1], delta[2] where there is one, torque
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), r["delta[1]"].to_numpy())
    flexarm.plot_sweep(table, "J_h", ["delta1_peak"])
    page = flexarm.sweep_report(table, tmp_path / "report")
    assert page.is_file() and (tmp_path / "report" / "sweep_J_h.png").is_file()
    import matplotlib.pyplot as plt
    plt.close("all")


def test_max_stable_step_carries_the_fmus_reason_for_a_refused_arm(plant, controller):
    with pytest.raises(flexarm.SimulationError) as failure:
        flexarm.max_stable_step({"L": -1.0}, law="composite", plant=plant, controller=controller)
    assert "parameter L = -1 must be finite and > 0" in failure.value.reason
    assert failure.value.call == "fmi2SetReal(L = -1.0)" and "fmi2SetReal(L = -1.0) failed" in str(failure.value)
    with pytest.raises(ValueError, match="unknown parameters 'm_paylod' \\(did you mean 'm_payload'\\?\\)"):
        flexarm.max_stable_step({"m_paylod": 0.3}, plant=plant, controller=controller)
