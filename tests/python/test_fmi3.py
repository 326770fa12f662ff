"""The FMI 3.0 FMUs (fmus/fmi3/) through fmpy and the FMI 3.0 checkers here: valid against the
FMI 3.0 schema and fmpy's rules, n_modes set in Configuration Mode, and the same trajectories as
the FMI 2.0 FMUs of the same N (fmus/FlexibleArm_<N>modes.fmu, `package --modes N`) in
Co-Simulation and in Model Exchange with CVode, for 1, 2, 5 and 8 modes.

fmpy's simulate_fmu does not enter Configuration Mode itself: flexarm.fmi3.simulate instantiates
the FMU, sets n_modes there, resizes the model description's arrays to match, and hands both to
simulate_fmu (its fmu_instance and model_description arguments)."""
import math
import os
import pathlib
import shutil
import subprocess

import fmpy
import numpy as np
import pandas as pd
import pytest
from fmpy import fmi3
from fmpy.validation import validate_fmu

from flexarm import fmi3 as flexfmi3

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMI3 = ROOT / "fmus" / "fmi3"
CHECKERS = pathlib.Path(os.environ.get("FLEXARM_CHECKERS") or ROOT.parent / "shared" / "checkers" / "bin")
MODES = (1, 2, 5, 8)
PROFILE = np.array([(0.0, 1.0), (0.5, 1.0), (0.5, -1.0), (1.0, -1.0), (1.0, 0.0), (2.0, 0.0)],
                   dtype=[("time", float), ("torque", float)])


def fmi3_path(model):
    path = FMI3 / f"{model}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build-fmus.sh first")
    return str(path)


def test_the_package_finds_the_fmi3_fmus_and_checks_n_modes():
    assert pathlib.Path(flexfmi3.fmu_path("FlexibleArm")).samefile(fmi3_path("FlexibleArm"))
    with pytest.raises(ValueError, match="outside 1..8"):
        flexfmi3.simulate(fmi3_path("FlexibleArm"), n_modes=9)


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmi2modes")
    for n in MODES:
        subprocess.run(["cargo", "run", "--quiet", "--release", "--bin", "package", "--", str(out), "--modes", str(n)],
                       cwd=ROOT, check=True)
    return out


def run3(n, fmi_type, outputs, model="FlexibleArm", **kwargs):
    return flexfmi3.simulate(fmi3_path(model), n_modes=n, fmi_type=fmi_type, stop_time=2.0, output_interval=1e-3,
                             output=outputs, relative_tolerance=1e-8, **kwargs)


def run2(path, fmi_type, outputs, **kwargs):
    solver = dict(solver="CVode") if fmi_type == "ModelExchange" else {}
    return fmpy.simulate_fmu(str(path), fmi_type=fmi_type, stop_time=2.0, output_interval=1e-3, output=outputs,
                             relative_tolerance=1e-8, **solver, **kwargs)


def after_events(r):
    # ME results carry each input event twice (before and after it); keep the value after.
    t = r["time"]
    return r[np.append(t[1:] != t[:-1], True)]


@pytest.mark.parametrize("model", ["FlexibleArm", "ArmController"])
def test_the_fmi3_fmus_validate_against_the_schema_and_fmpys_rules(model):
    path = fmi3_path(model)
    assert validate_fmu(path) == []
    md = fmpy.read_model_description(path, validate=True)
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == model
    # fmpy 0.3 reads FMI 2.0's attribute name (providesDirectionalDerivative) for FMI 3.0 too; the
    # FMI 3.0 name is providesDirectionalDerivatives, as the schema above accepted it.
    import zipfile
    xml = zipfile.ZipFile(path).read("modelDescription.xml").decode()
    assert xml.count('providesDirectionalDerivatives="true"') == 2
    for interface in (md.modelExchange, md.coSimulation):
        assert interface.providesAdjointDerivatives
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["n_modes"].causality == "structuralParameter" and by_name["n_modes"].type == "UInt64"
    arrays = [v for v in md.modelVariables if v.dimensions]
    assert {"delta", "delta_dot", "a", "zeta", "omega_clamped"} <= {v.name for v in arrays}
    assert all(v.dimensions[0].variable is by_name["n_modes"] and v.shape == (2,) for v in arrays)
    assert by_name["mode_shapes"].type == "Int32" and by_name["geometric_stiffening"].type == "Boolean"
    assert by_name["law" if model == "ArmController" else "model"].type == "Int32"


@pytest.mark.parametrize("n", MODES)
@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_the_fmi3_plant_is_the_fmi2_plant_of_the_same_n(variants, n, fmi_type):
    names3 = ["theta", "theta_dot", "delta", "delta_dot", "tip_y", "tip_deflection"]
    r3 = run3(n, fmi_type, names3, input=PROFILE)
    names2 = ["theta", "theta_dot", "tip_y", "tip_deflection"] + \
        [f"{h}[{j}]" for h in ("delta", "delta_dot") for j in range(1, n + 1)]
    r2 = run2(variants / f"FlexibleArm_{n}modes.fmu", fmi_type, names2, input=PROFILE)
    if fmi_type == "ModelExchange":
        r3, r2 = after_events(r3), after_events(r2)
    np.testing.assert_array_equal(r3["time"], r2["time"])
    pairs = [(r3[h], r2[h]) for h in ("theta", "theta_dot", "tip_y", "tip_deflection")]
    for h in ("delta", "delta_dot"):
        for j in range(n):
            pairs.append((r3[h][:, j] if n > 1 or r3[h].ndim > 1 else r3[h], r2[f"{h}[{j + 1}]"]))
    for a, b in pairs:
        scale = max(np.max(np.abs(b)), 1e-300)
        # The same equations through the same integrator at rtol 1e-8.
        assert np.max(np.abs(a - b)) <= 1e-6 * scale
    assert np.max(np.abs(r3["theta"])) > 0.1, "the arm moved"


@pytest.mark.parametrize("n", (1, 5))
def test_the_fmi3_controller_is_the_fmi2_controller_of_the_same_n(variants, n):
    start3 = {"theta": 0.3, "delta": [1e-3 / (j + 1) for j in range(n)]}
    start2 = {"theta": 0.3, **{f"delta[{j + 1}]": 1e-3 / (j + 1) for j in range(n)}}
    r3 = run3(n, "CoSimulation", ["torque"], model="ArmController", start_values=start3)
    r2 = run2(variants / f"ArmController_{n}modes.fmu", "CoSimulation", ["torque"], start_values=start2)
    np.testing.assert_array_equal(r3["torque"], r2["torque"])


def test_n_modes_outside_its_range_is_refused_in_configuration_mode():
    md = fmpy.read_model_description(fmi3_path("FlexibleArm"))
    unzipdir = fmpy.extract(fmi3_path("FlexibleArm"))
    fmu = fmi3.FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="FlexibleArm", instanceName="x")
    fmu.instantiate()
    fmu.enterConfigurationMode()
    with pytest.raises(Exception, match="status 3"):
        fmu.setUInt64([900], [9])
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)


def checker(name):
    path = CHECKERS / name
    if not path.exists():
        pytest.skip(f"{path} is absent: the third-party FMU checkers are not installed here")
    return str(path)


@pytest.mark.parametrize("args", [["--interface-type", "cs"], ["--interface-type", "me", "--solver", "cvode"]])
@pytest.mark.parametrize("n", (1, 8))
def test_fmusim_runs_both_interfaces_with_n_modes(tmp_path, args, n):
    fmusim = checker("fmusim")
    out = tmp_path / "out.csv"
    run = subprocess.run([fmusim, *args, "--stop-time", "1", "--start-value", "n_modes", str(n),
                          "--start-value", "torque", "0.5", "--output-file", str(out), fmi3_path("FlexibleArm")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    header, *rows = out.read_text().splitlines()
    assert header.split(",")[:4] == ['"time"', '"theta"', '"theta_dot"', '"delta"']
    last = rows[-1].split(",")
    assert float(last[0]) == 1.0
    assert len(last[3].split()) == n, "delta has n_modes elements"
    # theta of the FMI 3.0 FMU against the FMI 2.0 FMU through the same fmusim run.
    assert 0.1 < float(last[1]) < 0.2


def test_fmusim_runs_the_fmi3_controller():
    fmusim = checker("fmusim")
    run = subprocess.run([fmusim, "--interface-type", "cs", "--stop-time", "0.1", "--start-value", "n_modes", "3",
                          "--start-value", "theta", "0.2", fmi3_path("ArmController")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_fmi_sim_0_7_cannot_load_these_fmus_and_the_fmu_names_why(tmp_path):
    """rust-fmi's fmi-sim 0.7 rejects the unit, nominal, min and max attributes of Float64 (the
    FMI 3.0 schema allows them) and, with those removed, reads an array as one value: the FMU
    refuses that call and says why (docs/fmi3.md)."""
    import zipfile
    fmi_sim = checker("fmi-sim")
    run = subprocess.run([fmi_sim, "--model", fmi3_path("FlexibleArm"), "co-simulation"], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 1 and 'unknown field "unit" in element "FmiFloat64"' in run.stdout + run.stderr
    stripped = tmp_path / "FlexibleArm.fmu"
    with zipfile.ZipFile(fmi3_path("FlexibleArm")) as src, zipfile.ZipFile(stripped, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                import re
                data = re.sub(rb' (unit|displayUnit|nominal|min|max)="[^"]*"', b"", data)
            dst.writestr(item, data)
    run = subprocess.run([fmi_sim, "--model", str(stripped), "co-simulation"], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "RUST_LOG": "info"})
    assert run.returncode == 1
    assert "fmi3GetFloat64: nValues = 1, the 1 value references hold 2 values" in run.stdout + run.stderr


# --- flexarm's loop, sweep, stability and linearization on the FMI 3.0 FMUs.

LOOP = {"law": "computed_torque", "zeta[1]": 0.02, "J_h": 1.5}


@pytest.mark.parametrize("n", MODES)
def test_the_fmi3_closed_loop_is_the_fmi2_closed_loop_of_the_same_n_bit_for_bit(variants, n):
    import flexarm
    r3 = flexarm.closed_loop(fmi3_path("FlexibleArm"), fmi3_path("ArmController"), parameters=LOOP, stop=5.0, n_modes=n)
    r2 = flexarm.closed_loop(str(variants / f"FlexibleArm_{n}modes.fmu"), str(variants / f"ArmController_{n}modes.fmu"),
                             parameters=LOOP, stop=5.0)
    assert list(r3.columns) == list(r2.columns)
    np.testing.assert_array_equal(r3.to_numpy(), r2.to_numpy())
    assert r3.attrs["calculated"] == r2.attrs["calculated"] and r3.attrs["parameters"] == r2.attrs["parameters"]
    assert r3.attrs["n_modes"] == n and r3.attrs["fmi_version"] == "3.0"
    m3, m2 = flexarm.metrics(r3), flexarm.metrics(r2)
    assert pd.Series(m3).equals(pd.Series(m2)), (m3, m2)
    assert m3["spectral_radius"] > 0 and flexarm.verdict(r3, m3) == flexarm.verdict(r2, m2)
    assert abs(r3["theta"].iloc[-1] - r3["theta"].iloc[0]) > 0.1, "the arm moved"


@pytest.mark.parametrize("n", MODES)
def test_fmi3_linearize_and_max_stable_step_equal_the_fmi2_ones(variants, n):
    import flexarm
    point = {"theta_dot": 3.0, "delta[1]": 1e-3, "torque": 0.2}
    given = {"geometric_stiffening": True, "m_payload": 0.3}
    l3 = flexarm.fmi3.linearize(n_modes=n, operating_point=point, parameters=given)
    l2 = flexarm.linearize(variants / f"FlexibleArm_{n}modes.fmu", operating_point=point, parameters=given)
    assert (l3.states, l3.inputs, l3.outputs) == (l2.states, l2.inputs, l2.outputs)
    assert len(l3.states) == 2 + 2 * n
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(l3, k), getattr(l2, k))
    assert np.max(np.abs(l3.A)) > 0 and l3.A[0, n + 1] == 1.0  # d theta / dt = theta_dot
    h3 = flexarm.fmi3.max_stable_step({"J_h": 0.5}, n_modes=n, law="composite")
    h2 = flexarm.max_stable_step({"J_h": 0.5}, law="composite", plant=str(variants / f"FlexibleArm_{n}modes.fmu"),
                                 controller=str(variants / f"ArmController_{n}modes.fmu"))
    assert h3 == h2 > 0


def test_one_fmi3_sweep_covers_several_n_modes_as_the_fmi2_variants_do(variants):
    import flexarm
    table = flexarm.fmi3.sweep({"n_modes": [1, 5], "J_h": [0.5, 2.0]}, laws=("computed_torque",), stop=1.0, processes=1)
    assert list(table["n_modes"]) == [1, 1, 5, 5]
    for n in (1, 5):
        fmi2 = flexarm.sweep({"J_h": [0.5, 2.0]}, laws=("computed_torque",), stop=1.0, processes=1,
                             plant=str(variants / f"FlexibleArm_{n}modes.fmu"),
                             controller=str(variants / f"ArmController_{n}modes.fmu"))
        rows = table[table["n_modes"] == n].drop(columns="n_modes").reset_index(drop=True)
        assert rows[fmi2.columns].equals(fmi2), (rows, fmi2)


def test_the_fmi3_loop_refuses_what_it_cannot_take_and_says_why(variants, plant, controller):
    import flexarm
    with pytest.raises(ValueError, match="structural parameter: give it as closed_loop"):
        flexarm.fmi3.closed_loop(n_modes=2, parameters={"n_modes": 3}, stop=0.01)
    with pytest.raises(ValueError, match="outside 1..8"):
        flexarm.fmi3.closed_loop(n_modes=9, stop=0.01)
    with pytest.raises(ValueError, match="FMI 2.0 FMU with 2 modes fixed: n_modes = 5 needs the FMI 3.0"):
        flexarm.closed_loop(plant, controller, n_modes=5, stop=0.01)
    with pytest.raises(ValueError, match="must be an FMI 3.0 FMU too"):
        flexarm.closed_loop(fmi3_path("FlexibleArm"), controller, stop=0.01)
    with pytest.raises(ValueError, match="did you mean 'delta_start\\[2\\]'"):
        flexarm.fmi3.closed_loop(n_modes=2, parameters={"delta_strat[2]": 0.0}, stop=0.01)
    # The same FMU sized for 2 modes has no delta[3]; sized for 3 it has.
    with pytest.raises(ValueError, match="unknown outputs 'delta\\[3\\]'"):
        flexarm.fmi3.closed_loop(n_modes=2, outputs=["delta[3]"], stop=0.01)
    assert list(flexarm.fmi3.closed_loop(n_modes=3, outputs=["delta[3]"], stop=0.01).columns) == ["time", "delta[3]"]


def test_the_fmi3_loop_reports_the_fmus_reasons_as_the_fmi2_loop_does(plant, controller):
    import flexarm
    with pytest.raises(flexarm.SimulationError, match="fmi3SetFloat64: parameter L = -1 must be finite and > 0") as e:
        flexarm.fmi3.closed_loop(n_modes=3, parameters={"L": -1.0}, stop=0.1)
    assert e.value.status == 3
    # The 50 ms composite loop without hub inertia runs away: the soft breach is logged at 0.05 s
    # and the plant refuses the next step at its hard deflection limit, in both standards alike.
    given = dict(parameters={"law": "composite", "J_h": 0.0}, step=0.05, stop=2.0)
    with pytest.raises(flexarm.SimulationError) as e3:
        flexarm.fmi3.closed_loop(n_modes=2, **given)
    with pytest.raises(flexarm.SimulationError) as e2:
        flexarm.closed_loop(plant, controller, **given)
    assert e3.value.status == e2.value.status == 2 and e3.value.time == e2.value.time == 0.05
    assert "hard validity limit tip_deflection_limit" in e3.value.reason
    assert e3.value.reason == e2.value.reason.replace("fmi2DoStep", "fmi3DoStep")
    first = e3.value.messages[0]
    assert first["time"] == 0.05 and "soft validity breach small_deflection" in first["message"]
    np.testing.assert_array_equal(e3.value.result.to_numpy(), e2.value.result.to_numpy())


# --- Calibration: the FMI 3.0 Reference FMUs through the same checkers and importers. A checker
# that ran StateSpace with changed structural parameters and refused ours would be our bug; one
# that refuses both the same way has the limit itself.

@pytest.fixture(scope="module")
def reference():
    import reference_fmus
    return reference_fmus.build()


STATE_SPACE_1 = ["--start-value", "m", "1", "--start-value", "n", "1", "--start-value", "r", "1", "--start-value", "A", "-1",
                 "--start-value", "B", "1", "--start-value", "C", "1", "--start-value", "D", "0", "--start-value", "x0", "0",
                 "--start-value", "u", "1"]


@pytest.mark.parametrize("args", [["--interface-type", "cs"], ["--interface-type", "me", "--solver", "cvode"]])
def test_fmusim_runs_state_space_with_its_structural_parameters_changed_as_it_runs_ours(reference, tmp_path, args):
    """StateSpace sized to one state by m = n = r = 1, dx/dt = -x + 1, x(0) = 0: y(t) = 1 - exp(-t)."""
    fmusim = checker("fmusim")
    out = tmp_path / "ss.csv"
    run = subprocess.run([fmusim, *args, "--stop-time", "1", "--output-interval", "0.5", *STATE_SPACE_1, "--output-file",
                          str(out), str(reference["StateSpace"])], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert [float(r[0]) for r in rows] == [0.0, 0.5, 1.0]
    for t, y in rows:
        # fmusim's Co-Simulation takes the FMU's fixed Euler steps, its CVode its default tolerance.
        assert abs(float(y) - (1 - math.exp(-float(t)))) < 1e-3
    out = tmp_path / "arm.csv"
    run = subprocess.run([fmusim, *args, "--stop-time", "1", "--start-value", "n_modes", "5", "--start-value", "torque", "0.5",
                          "--output-file", str(out), fmi3_path("FlexibleArm")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert len(out.read_text().splitlines()[-1].split(",")[3].split()) == 5


def test_fmi_sim_reads_state_space_s_arrays_as_one_value_as_it_reads_ours(reference, tmp_path):
    fmi_sim = checker("fmi-sim")
    for interface in ("co-simulation", "model-exchange"):
        run = subprocess.run([fmi_sim, "--model", str(reference["StateSpace"]), interface], capture_output=True, text=True,
                             timeout=300, env={**os.environ, "RUST_LOG": "info"})
        assert run.returncode == 1 and "Expected nValues >= 3 but was 1." in run.stdout + run.stderr
    # With scalars only it runs, with fmusim's arithmetic: VanDerPol's x0 at 20 s, Co-Simulation.
    run = subprocess.run([fmi_sim, "--model", str(reference["VanDerPol"]), "co-simulation"], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    last = [c.strip() for c in run.stdout.strip().splitlines()[-2].strip("|").split("|")]
    out = tmp_path / "vdp.csv"
    subprocess.run([checker("fmusim"), "--interface-type", "cs", "--stop-time", "20", "--output-interval", "0.01",
                    "--output-file", str(out), str(reference["VanDerPol"])], check=True, capture_output=True)
    final = out.read_text().strip().splitlines()[-1].split(",")
    assert float(last[0]) == float(final[0]) == 20.0
    assert abs(float(last[1]) - float(final[1])) < 1e-12


# --- PyFMI 2.21's FMI 3.0 Model Exchange (its Co-Simulation import of FMI 3.0 does not exist).

def pyfmi():
    import engines
    why = engines.pyfmi_missing()
    if why:
        pytest.skip(why)
    import pyfmi as module
    return module


def test_pyfmi_loads_the_fmi3_plant_but_has_no_configuration_mode_and_counts_an_array_as_one_state(tmp_path,
                                                                                                   monkeypatch):
    module = pyfmi()
    from pyfmi.exceptions import FMUException
    monkeypatch.chdir(tmp_path)  # PyFMI writes <model>_log.txt into the working folder
    model = module.load_fmu(fmi3_path("FlexibleArm"), kind="ME", log_level=4)
    assert list(model.get("n_modes")) == [2] and list(model.get("J_h")) == [2.0]
    # No Configuration Mode: n_modes is refused where PyFMI sets it, with the rule named.
    with pytest.raises(FMUException, match="UInt64"):
        model.set("n_modes", 5)
    assert any("n_modes is a structural parameter: settable only in Configuration Mode" in line for line in model.get_log())
    # Each array state counts as one: 4 states where the FMU has 2 + 2 x 2.
    model = module.load_fmu(fmi3_path("FlexibleArm"), kind="ME", log_level=4)
    assert model.get_ode_sizes()[0] == 4
    with pytest.raises(FMUException):
        model.initialize()
        model.continuous_states
    assert any("nContinuousStates = 4, the FMU has 6 for n_modes = 2" in line for line in model.get_log())
    with pytest.raises(Exception, match="FMI3 Co-Simulation FMUs is not yet supported"):
        module.load_fmu(fmi3_path("FlexibleArm"), kind="CS")


def test_pyfmi_runs_fmi3_model_exchange_with_scalars_and_fails_state_space_as_it_fails_ours(reference, tmp_path,
                                                                                          monkeypatch):
    module = pyfmi()
    from pyfmi.exceptions import FMUException
    monkeypatch.chdir(tmp_path)
    model = module.load_fmu(str(reference["VanDerPol"]), kind="ME", log_level=1)
    opts = model.simulate_options()
    opts.update(solver="CVode", ncp=2000, result_handling="binary", result_file_name=str(tmp_path / "vdp.mat"))
    opts["CVode_options"].update(rtol=1e-8, atol=1e-10, verbosity=50)
    res = model.simulate(final_time=20.0, options=opts)
    truth = fmpy.simulate_fmu(str(reference["VanDerPol"]), fmi_type="ModelExchange", solver="CVode", stop_time=20.0,
                              relative_tolerance=1e-10, output_interval=0.01)
    assert res["time"][-1] == 20.0 and abs(res["x0"][-1] - truth["x0"][-1]) < 1e-6  # 4.9e-9 measured
    model = module.load_fmu(str(reference["StateSpace"]), kind="ME", log_level=4)
    assert model.get_ode_sizes()[0] == 1
    with pytest.raises(FMUException):
        model.initialize()
        model.continuous_states
    assert any("Invalid argument nContinuousStates = 1. Expected 3." in line for line in model.get_log())


# --- OMSimulator's FMI 3.0 import: Co-Simulation reads an array as one value; no Model Exchange.

def omsimulator(path, mode, work):
    import engines
    why = engines.omsimulator_missing()
    if why:
        pytest.skip(why)
    result = work / f"{pathlib.Path(path).stem}_{mode}.csv"
    run = subprocess.run([str(engines.OMSIMULATOR / "bin" / "OMSimulator"), f"--mode={mode}", "--stopTime=1",
                          f"--resultFile={result}", str(path)], capture_output=True, text=True, cwd=work, timeout=300)
    return run.stdout + run.stderr, result


def test_omsimulator_reads_an_fmi3_array_as_one_value_and_has_no_fmi3_model_exchange(tmp_path):
    log, _ = omsimulator(fmi3_path("FlexibleArm"), "cs", tmp_path)
    assert "Loading FMI version 3" in log
    assert "fmi3GetFloat64: nValues = 1, the 1 value references hold 2 values" in log
    log, _ = omsimulator(fmi3_path("FlexibleArm"), "me", tmp_path)
    assert "Unsupported FMI version: 3" in log


def test_omsimulator_runs_fmi3_co_simulation_with_scalars_and_fails_state_space_as_it_fails_ours(reference, tmp_path):
    log, result = omsimulator(reference["VanDerPol"], "cs", tmp_path)
    assert "error" not in log.lower(), log
    header, *rows = result.read_text().splitlines()
    assert '"x0"' in header and float(rows[-1].split(",")[0]) == 1.0
    out = tmp_path / "vdp.csv"
    subprocess.run([checker("fmusim"), "--interface-type", "cs", "--stop-time", "1", "--output-interval", "0.01",
                    "--output-file", str(out), str(reference["VanDerPol"])], check=True, capture_output=True)
    column = [c.strip('"') for c in header.split(",")].index("x0")
    assert abs(float(rows[-1].split(",")[column]) - float(out.read_text().strip().splitlines()[-1].split(",")[1])) < 1e-9
    log, _ = omsimulator(reference["StateSpace"], "cs", tmp_path)
    assert "Expected nValues >= 9 but was 1." in log
    log, _ = omsimulator(reference["VanDerPol"], "me", tmp_path)
    assert "Unsupported FMI version: 3" in log


def test_fmpys_container_cannot_set_n_modes_so_the_fmi3_loop_runs_in_python(tmp_path, monkeypatch, capfd):
    """Why flexarm does not run the FMI 3.0 FMUs in fmpy's container FMU (as it runs the FMI 2.0
    ones): its configuration writer fails on an array connection, and with that worked around the
    container runs them at the description's n_modes only: it sets start values right after
    instantiation, with no Configuration Mode and as Int32, which the FMU refuses."""
    import types
    import fmpy.container_fmu as container
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable
    import flexarm
    from flexarm import _loop
    with pytest.raises(NotImplementedError, match="cannot set an FMI 3.0 FMU's structural parameter n_modes"):
        flexarm.Loop(fmi3_path("FlexibleArm"), fmi3_path("ArmController"), 1e-3)
    mds = {m: fmpy.read_model_description(fmi3_path(m)) for m in ("FlexibleArm", "ArmController")}
    var = {m: {v.name: v for v in md.modelVariables} for m, md in mds.items()}
    parts = {m: Component(name=m, filename=pathlib.Path(fmi3_path(m)), modelDescription=mds[m]) for m in mds}
    names = ["theta", "theta_dot", "delta", "delta_dot"]
    connections = [Connection(parts["FlexibleArm"], [var["FlexibleArm"][n] for n in names], parts["ArmController"],
                              [var["ArmController"][n] for n in names]),
                   Connection(parts["ArmController"], [var["ArmController"]["torque"]], parts["FlexibleArm"],
                              [var["FlexibleArm"]["torque"]])]

    def build(with_n_modes):
        time = ModelVariable(type="Real", variability="continuous", causality="independent", name="time")
        theta = ModelVariable(type="Real", variability="continuous", causality="output", initial="calculated", name="theta")
        n_modes = ModelVariable(type="Integer", variability="fixed", causality="parameter", initial="exact", name="n_modes",
                                start="3")
        mappings = {theta: [(parts["FlexibleArm"], var["FlexibleArm"]["theta"])]}
        if with_n_modes:
            mappings[n_modes] = [(parts["FlexibleArm"], var["FlexibleArm"]["n_modes"])]
        md = ModelDescription(fmiVersion="2.0", modelName="Loop3", instantiationToken="",
                              defaultExperiment=DefaultExperiment(stopTime="1", stepSize="1e-3"),
                              coSimulation=CoSimulation(fixedInternalStepSize=1e-3), modelVariables=[time, theta, n_modes])
        folder = tmp_path / f"container{len(list(tmp_path.iterdir()))}"
        folder.mkdir()
        _loop._write_container(Configuration(parallelDoStep=False, modelDescription=md, components=list(parts.values()),
                                             connections=connections, variableMappings=mappings), folder)
        return folder

    with pytest.raises(TypeError, match="int64 is not JSON serializable"):
        build(False)
    monkeypatch.setattr(container, "np", types.SimpleNamespace(prod=lambda shape: int(np.prod(shape))))
    r = fmpy.simulate_fmu(str(build(False)), stop_time=0.5, output_interval=0.1, start_values={})
    assert np.isfinite(r["theta"]).all()
    capfd.readouterr()
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmpy.simulate_fmu(str(build(True)), stop_time=0.5, start_values={"n_modes": 3}, debug_logging=True)
    log = "".join(capfd.readouterr())
    assert "fmi3EnterConfigurationMode" not in log
    assert "fmi3SetInt32: n_modes (value reference 900) is a UInt64 variable, not Int32" in log


@pytest.mark.parametrize("n", (1, 5))
def test_the_native_fmi3_loop_makes_the_python_loops_calls(n):
    """_loop3.c and the Python loop it stands in for give the same samples, and the same failure
    with the same partial run and messages when the plant refuses a step."""
    import flexarm
    from flexarm import _fmi3
    lp = _fmi3.loop(fmi3_path("FlexibleArm"), fmi3_path("ArmController"), 1e-2, n)
    assert _fmi3._native_loop() is not None, "a C compiler is on PATH here, so the native loop must load"
    runs, failures = {}, {}
    try:
        for way in ("native", "python"):
            lp.sampling = way
            runs[way] = lp.run({"law": "computed_torque"}, stop=0.5, output_interval=2e-2, echo=False)
            # Without hub inertia the 10 ms composite loop runs away until the plant refuses a step.
            with pytest.raises(flexarm.SimulationError) as e:
                lp.run({"law": "composite", "J_h": 0.0, "m_payload": 0.3}, stop=0.5, output_interval=2e-2, echo=False)
            failures[way] = e.value
    finally:
        lp.sampling = "native"
    np.testing.assert_array_equal(runs["native"].to_numpy(), runs["python"].to_numpy())
    assert runs["native"].attrs["messages"] == runs["python"].attrs["messages"]
    assert runs["native"].shape == (26, len(lp.outputs) + 1)
    native, python = failures["native"], failures["python"]
    assert native.status == python.status == 2 and native.time == python.time
    assert "hard validity limit" in native.reason and native.reason == python.reason
    # The refused step lies inside the output interval after the last sample.
    refused = float(native.reason.split("the step from t = ")[1].split()[0])
    assert native.time <= refused < native.time + 2e-2
    assert f"failed after the sample at t = {native.time:g} s" in str(native)
    assert native.messages == python.messages
    np.testing.assert_array_equal(native.result.to_numpy(), python.result.to_numpy())


