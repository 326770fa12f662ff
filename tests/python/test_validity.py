"""Graded validity through fmpy at its default settings (debug logging off): a soft breach is a
logger message with status fmi2Warning and the run goes on to the end; a hard one ends the run at
the step that would pass it, with the reason in the log. Both interfaces."""
import concurrent.futures
import multiprocessing

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

WARNING, DISCARD = 1, 2


def _simulate(plant, torque, stop, fmi_type):
    log = []

    def logger(component, instance, status, category, message):
        log.append((status, category.decode(), message.decode()))

    try:
        result = fmpy.simulate_fmu(plant, fmi_type=fmi_type, stop_time=stop, output_interval=1e-3,
                                   step_size=1e-3, start_values={"torque": torque}, logger=logger,
                                   output=["theta", "theta_dot", "tip_deflection"])
    except (FMICallException, RuntimeError) as error:  # ME: CVode's "right-hand side routine failed"
        return None, log, f"{type(error).__name__}: {error}"
    return result, log, None


def simulate(plant, torque, stop, fmi_type):
    """fmpy.simulate_fmu as a user calls it, with a logger that keeps (status, category, message),
    in a process of its own: fmpy 0.3.32's logger proxy keeps a pointer to the callback after the
    run, and a later plain run in the same process crashed through it."""
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        return pool.submit(_simulate, plant, torque, stop, fmi_type).result()


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_a_soft_breach_is_logged_and_the_run_goes_on(plant, fmi_type):
    # The paper's arm alone under 8 N m: the hub passes 0.8 omega_clamped[1] = 21.1 rad/s at 5.92 s.
    result, log, error = simulate(plant, 8.0, 7.0, fmi_type)
    assert error is None, log
    assert result["time"][-1] == pytest.approx(7.0)
    soft = [entry for entry in log if "soft validity breach" in entry[2]]
    assert len(soft) == 1, log
    status, category, message = soft[0]
    assert (status, category) == (WARNING, "logStatusWarning")
    assert "soft validity breach hub_speed" in message and "passes 0.8 x the first clamped frequency" in message
    time = float(message.split("at t = ")[1].split(",")[0])
    assert 5.920 <= time <= 5.922, message
    # The breach is the rule's: the hub speed has just passed 0.8 x 26.435 rad/s.
    speed = float(message.split("|theta_dot| = ")[1].split(" ")[0])
    assert 0.8 * 26.435 < speed < 0.8 * 26.435 + 0.01, message


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_a_hard_breach_ends_the_run_with_the_reason(plant, fmi_type):
    # 1e6 N m bends the tip past tip_deflection_limit x L = 0.6 m within 2 ms.
    result, log, error = simulate(plant, 1e6, 1.0, fmi_type)
    hard = [entry for entry in log if "hard validity limit tip_deflection_limit" in entry[2]]
    assert hard and hard[0][:2] == (DISCARD, "logStatusDiscard"), log
    if fmi_type == "CoSimulation":
        # fmi2Discard, and fmi2Terminated says the slave cannot go on: fmpy ends the run at
        # fmi2LastSuccessfulTime, the start of the refused step.
        assert error is None, error
        assert result["time"][-1] == pytest.approx(1e-3)
        assert abs(result["tip_deflection"][-1]) < 0.6
        assert hard[0][2].startswith("fmi2DoStep: the step from t = 0.001 by h = 0.001 is refused"), hard
    else:
        # fmi2GetDerivatives refuses the state: CVode stops ("the right-hand side routine failed").
        assert error is not None, log
        assert hard[0][2].startswith("fmi2GetDerivatives"), hard
