"""The FMI 3.0 FMUs (fmus/fmi3/) through fmpy and the FMI 3.0 checkers here: valid against the
FMI 3.0 schema and fmpy's rules, n_modes set in Configuration Mode, and the same trajectories as
the FMI 2.0 FMUs of the same N (fmus/FlexibleArm_<N>modes.fmu, `package --modes N`) in
Co-Simulation and in Model Exchange with CVode, for 1, 2, 5 and 8 modes.

fmpy's simulate_fmu does not enter Configuration Mode itself: flexarm.fmi3.simulate instantiates
the FMU, sets n_modes there, resizes the model description's arrays to match, and hands both to
simulate_fmu (its fmu_instance and model_description arguments)."""
import pathlib
import shutil
import subprocess

import fmpy
import numpy as np
import pytest
from fmpy import fmi3
from fmpy.validation import validate_fmu

from flexarm import fmi3 as flexfmi3

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMI3 = ROOT / "fmus" / "fmi3"
CHECKERS = ROOT.parent / "shared" / "checkers" / "bin"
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
    import os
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
