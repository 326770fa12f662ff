"""The engine matrix (docs/engines.md): the closed loop and the plant alone in libcosim, ecos, the
FMU Manipulation Toolbox's container (run by fmpy), fmpy, OMSimulator and PyFMI, from the
shipped FMUs and from fmus/FlexibleArmSystem.ssp and its variants; each engine through a soft
validity breach and stopped by a hard one.

What each run is held to, none of it taken from the run itself:
- within a master scheme, the other engines: the Jacobi masters (libcosim, ecos, fmpy's
  simulate_ssp, the toolbox's parallel container, PyFMI's Master) agree with a Jacobi master written here from
  FMI 2.0 alone (engines.reference_jacobi) on the same time grid to 1e-12, and with each other
  to 1e-10 (libcosim counts time in integer nanoseconds: its steps differ from h by up to one
  rounding of t, which moves the barely damped second mode by up to 4e-11 of its peak); the
  Gauss-Seidel ones (the study's fmpy container, the toolbox's sequential container,
  OMSimulator's weakly coupled system) agree to 1e-12;
- the study's numbers (its own fmpy container run, flexarm.closed_loop) and the paper's.
"""
import math
import pathlib
import subprocess
import sys
import zipfile

import numpy as np
import pytest

import engines
from study import paper_study

# The matrix: (J_h, law, communication step) at the study's steps.
LOOPS = [(2.0, "computed_torque", 1e-3), (2.0, "composite", 1e-3), (0.0, "computed_torque", 2e-4)]
STOP = 5.0
SCHEME = 1e-12
ACROSS_GRIDS = 1e-10
# The Jacobi scheme hands the plant a torque one step older than Gauss-Seidel does; at the
# study's steps the paper's three numbers move by at most 2.3 % (delta_2 peak, J_h = 2 composite;
# measured: docs/engines.md).
JACOBI_VS_STUDY = 0.025
JACOBI = ["libcosim", "libcosim_ssp", "ecos", "ecos_ssp", "fmpy_ssp", "fmu_mt", "fmu_mt_ssp", "pyfmi_master"]
# OMSimulator's weakly coupled master steps the plant, then the controller with its new outputs.
GAUSS_SEIDEL = ["fmpy_container", "fmu_mt_sequential", "omsimulator", "omsimulator_ssp"]
GRID = {"libcosim": "ns", "libcosim_ssp": "ns"}  # the others add up the step
OMSIMULATOR_MISSING = engines.omsimulator_missing()
PYFMI_MISSING = engines.pyfmi_missing()


def numbers(result):
    """The paper's three numbers of a run: the peaks of delta_1 and delta_2, the 10-90 % rise time."""
    t, theta, d1, d2 = result["time"], result["theta"], result["delta[1]"], result["delta[2]"]
    rise = paper_study.crossing(t, theta, 0.9 * paper_study.THETA_REF) - paper_study.crossing(t, theta, 0.1 * paper_study.THETA_REF)
    return {"delta1_peak": float(d1[np.argmax(np.abs(d1))]), "delta2_peak": float(d2[np.argmax(np.abs(d2))]),
            "rise_time": float(rise)}


def difference(a, b):
    """Largest difference over the common samples, relative to each variable's peak."""
    n = min(len(a["time"]), len(b["time"]))
    np.testing.assert_allclose(a["time"][:n], b["time"][:n], rtol=0, atol=1e-9)
    return max(float(np.max(np.abs(a[v][:n] - b[v][:n])) / np.max(np.abs(b[v][:n]))) for v in engines.RECORDED)


@pytest.fixture(scope="module")
def ssp(plant):
    path = pathlib.Path(plant).parent / "FlexibleArmSystem.ssp"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build-fmus.sh first")
    return path


@pytest.fixture(scope="module", params=LOOPS, ids=lambda c: f"Jh{c[0]:g}-{c[1]}-{c[2]:g}s")
def loop(request, plant, controller, ssp, tmp_path_factory):
    J_h, law, step = request.param
    work = tmp_path_factory.mktemp("engines")
    case = engines.case_name(J_h, law)
    parameters = {engines.PLANT: {"J_h": J_h, "model": engines.PAPER_MODEL},
                  engines.CONTROLLER: {"J_h": J_h, "law": engines.LAWS[law], "model": engines.PAPER_MODEL}}
    runs = {
        "libcosim": engines.libcosim(plant, controller, parameters, step, STOP),
        "libcosim_ssp": engines.libcosim_ssp(ssp, case, step, STOP, work),
        "ecos": engines.ecos(plant, controller, parameters, step, STOP),
        "ecos_ssp": engines.ecos_ssp(ssp, case, step, STOP),
        "fmpy_ssp": engines.fmpy_ssp(ssp, case, step, STOP),
        "fmu_mt": engines.fmu_mt(plant, controller, parameters, step, STOP, work, sequential=False),
        "fmu_mt_ssp": engines.fmu_mt_ssp(ssp, case, step, STOP, work),
        "fmu_mt_sequential": engines.fmu_mt(plant, controller, parameters, step, STOP, work, sequential=True),
        "fmpy_container": engines.fmpy_container(plant, controller, J_h, law, step, STOP, work),
    }
    if not OMSIMULATOR_MISSING:
        runs["omsimulator"] = engines.omsimulator(plant, controller, parameters, step, STOP, work)
        runs["omsimulator_ssp"] = engines.omsimulator_ssp(ssp, case, STOP, work)
    if not PYFMI_MISSING:
        runs["pyfmi_master"] = engines.pyfmi_master(plant, controller, parameters, step, STOP)
    references = {grid: engines.reference_jacobi(plant, controller, parameters, engines.time_grid(STOP, step, grid))
                  for grid in ("ns", "sum")}
    return {"J_h": J_h, "law": law, "runs": runs, "references": references}


def present(loop, names):
    return [name for name in names if name in loop["runs"]]


def test_jacobi_masters_agree_with_the_scheme_written_from_the_standard(loop):
    for name in present(loop, JACOBI):
        reference = loop["references"][GRID.get(name, "sum")]
        assert difference(loop["runs"][name], reference) <= SCHEME, name


def test_jacobi_masters_agree_with_each_other(loop):
    runs = loop["runs"]
    for name in present(loop, JACOBI):
        assert difference(runs[name], runs["ecos"]) <= ACROSS_GRIDS, name


def test_gauss_seidel_masters_agree(loop):
    runs = loop["runs"]
    for name in present(loop, GAUSS_SEIDEL):
        assert difference(runs[name], runs["fmpy_container"]) <= SCHEME, name
    # ... and the two schemes are told apart: the Jacobi delay is far above that agreement.
    assert difference(runs["ecos"], runs["fmpy_container"]) > 1e-4


def test_every_engine_reproduces_the_study_and_the_paper(loop):
    """The study's numbers are those of its fmpy container; the paper's within the study's 5 %
    (but the one documented delta_2 excursion, see README and test_closed_loop)."""
    study = numbers(loop["runs"]["fmpy_container"])
    paper = paper_study.PAPER[(loop["J_h"], loop["law"])]
    for name, run in loop["runs"].items():
        assert run.get("reached", STOP) == pytest.approx(STOP), (name, "stopped at", run["reached"])
        ours = numbers(run)
        for quantity, value in ours.items():
            allowed = SCHEME * 10 if name in GAUSS_SEIDEL else JACOBI_VS_STUDY
            assert abs(value / study[quantity] - 1) <= allowed, (name, quantity, value, study[quantity])
            if (loop["J_h"], loop["law"], quantity) == (2.0, "computed_torque", "delta2_peak"):
                assert value < paper[quantity], (name, value)  # the transient exceeds the paper's value
            else:
                assert abs(value / paper[quantity] - 1) <= paper_study.TOLERANCE, (name, quantity, value)


def test_the_slow_case_from_the_ssp_in_libcosim_and_ecos(ssp, tmp_path):
    """J_h = 0 under composite control needs 2 us steps (its fast pole is at 3.1e5 rad/s): too
    many for fmpy's Python loop, run in the two native engines over the first 1.2 s."""
    step, stop, case = 2e-6, 1.2, engines.case_name(0.0, "composite")
    runs = {"libcosim": engines.libcosim_ssp(ssp, case, step, stop, tmp_path),
            "ecos": engines.ecos_ssp(ssp, case, step, stop)}
    assert difference(runs["libcosim"], runs["ecos"]) <= ACROSS_GRIDS
    paper = paper_study.PAPER[(0.0, "composite")]
    for name, run in runs.items():
        for quantity, value in numbers(run).items():
            assert abs(value / paper[quantity] - 1) <= paper_study.TOLERANCE, (name, quantity, value)


# The plant alone: a torque of +1, -1, then 0 N m; the switches fall between communication
# points, so every engine holds the same value over each step.
PLANT_STEP, PLANT_STOP = 1e-3, 2.0
SWITCHES, LEVELS = (0.5, 1.0), (1.0, -1.0, 0.0)


# libcosim: integer nanoseconds; ecos and the toolbox's container: adds up the step; fmpy: start + k h.
PLANT_GRID = {"libcosim": "ns", "libcosim_ssp_fmu": "ns", "ecos": "sum", "fmpy": "mul", "fmpy_ssp_fmu": "mul",
              "fmu_mt": "sum", "omsimulator": "sum", "pyfmi": "sum"}


def torque(t):
    return LEVELS[sum(t >= s for s in SWITCHES)]


def test_the_plant_alone_under_a_torque_profile(plant, ssp, tmp_path):
    embedded = zipfile.ZipFile(ssp).extract("resources/FlexibleArm.fmu", tmp_path)
    table = engines.profile_table(SWITCHES, LEVELS)
    runs = {"libcosim": engines.libcosim_plant(plant, torque, PLANT_STEP, PLANT_STOP),
            "libcosim_ssp_fmu": engines.libcosim_plant(embedded, torque, PLANT_STEP, PLANT_STOP),
            "ecos": engines.ecos_plant(plant, torque, PLANT_STEP, PLANT_STOP),
            "fmpy": engines.fmpy_plant(plant, table, PLANT_STEP, PLANT_STOP),
            "fmpy_ssp_fmu": engines.fmpy_plant(embedded, table, PLANT_STEP, PLANT_STOP),
            "fmu_mt": engines.fmu_mt_plant(plant, table, PLANT_STEP, PLANT_STOP, tmp_path)}
    if not OMSIMULATOR_MISSING:
        runs["omsimulator"] = engines.omsimulator_plant(plant, torque, PLANT_STEP, PLANT_STOP, tmp_path)
    if not PYFMI_MISSING:
        runs["pyfmi"] = engines.pyfmi_plant(plant, torque, PLANT_STEP, PLANT_STOP)
    # Each engine against the plant stepped here on that engine's time grid.
    references = {grid: engines.reference_plant(plant, torque, engines.time_grid(PLANT_STOP, PLANT_STEP, grid))
                  for grid in ("ns", "sum", "mul")}
    for name, run in runs.items():
        assert difference(run, references[PLANT_GRID[name]]) <= SCHEME, name
        assert difference(run, runs["fmpy"]) <= ACROSS_GRIDS, name
    # Independent of every engine: the angular momentum about the hub is the torque's integral.
    t = runs["fmpy"]["time"]
    impulse = np.cumsum([torque(k * PLANT_STEP) * PLANT_STEP for k in range(len(t))])
    for name, run in runs.items():
        if "angular_momentum" in run:
            np.testing.assert_allclose(run["angular_momentum"], impulse, rtol=0, atol=1e-6, err_msg=name)
    # The arm turned: a test of a torque that never arrived would pass the checks above.
    assert runs["ecos"]["theta"][-1] > 0.01


DEFAULT_OBSERVERS = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
execution = CosimExecution.from_ssp_file(sys.argv[1])
last = CosimObserver.create_last_value()
execution.add_observer(last)
execution.add_observer(CosimObserver.create_to_dir(sys.argv[2]))
assert execution.simulate_until(int(5e9))
plant = execution.slave_index_from_instance_name("plant")
refs = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
print("RESULT", execution.status().current_time * 1e-9, last.last_real_values(plant, [refs["theta"]])[0])
"""


def test_libcosim_default_observers_run_the_system_to_the_end(ssp, tmp_path):
    """libcosim's last-value and file observers read every variable, in Initialization Mode too;
    an FMI error there aborts the process, hence the subprocess."""
    run = subprocess.run([sys.executable, "-c", DEFAULT_OBSERVERS, str(ssp), str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    result = next(line for line in run.stdout.splitlines() if line.startswith("RESULT"))  # libcosim logs there too
    time, theta = map(float, result.split()[1:])
    assert time == pytest.approx(5.0) and theta == pytest.approx(math.pi / 2, abs=0.01)
    files = sorted(p.name for p in tmp_path.glob("*.csv"))
    assert len(files) == 2, files


@pytest.mark.parametrize("name", ["FlexibleArm", "ArmController"])
def test_the_toolbox_checks_each_fmu_clean(name, plant):
    fmu = pathlib.Path(plant).parent / f"{name}.fmu"
    run = subprocess.run([str(pathlib.Path(sys.executable).parent / "fmutool"), "-input", str(fmu), "-check"],
                         capture_output=True, text=True, timeout=120)
    report = run.stdout + run.stderr
    assert run.returncode == 0, report
    assert "compliant with FMI-2.0" in report and "No semantic error" in report, report
    assert not any(word in report for word in ("ERROR", "WARNING")), report


CASES = [engines.case_name(J_h, law) for J_h in (2.0, 0.0) for law in ("composite", "computed_torque")]


def test_every_file_of_the_ssp_is_valid_ssp_1_0(ssp):
    """Against the SSP 1.0 schemas (the copies fmpy ships): the default SSD, one variant SSD
    per case, one parameter set per case and component."""
    from fmpy.ssp.ssd import validate_tree
    from lxml import etree
    with zipfile.ZipFile(ssp) as archive:
        names = archive.namelist()
        descriptions = sorted(n for n in names if n.endswith(".ssd"))
        sets = sorted(n for n in names if n.endswith(".ssv"))
        assert descriptions == sorted(["SystemStructure.ssd"] + [f"{case}.ssd" for case in CASES]), names
        assert sets == sorted(f"resources/{case}_{c}.ssv" for case in CASES for c in ("plant", "controller")), names
        for name in descriptions + sets:
            schema = "SystemStructureDescription.xsd" if name.endswith(".ssd") else "SystemStructureParameterValues.xsd"
            validate_tree(etree.fromstring(archive.read(name)), schema)


@pytest.mark.parametrize("case", CASES)
def test_each_case_binds_one_set_per_component_with_only_names_it_declares(ssp, case):
    """One binding per component (engines.ssv_parameters checks it), each name declared by its
    component (declared_ssv_parameters), the arm the same for both, and the case's values."""
    bound = engines.declared_ssv_parameters(ssp, case)
    plant, controller = bound[engines.PLANT], bound[engines.CONTROLLER]
    shared = set(plant) & set(controller)
    assert {"J_h", "m_beam", "m_payload", "J_payload", "L", "EI", "a[1]", "a[2]"} <= shared
    assert all(plant[n] == controller[n] for n in shared), case
    J_h, law = float(case[2]), case.split("_", 1)[1]
    assert plant["J_h"] == J_h and plant["model"] == engines.PAPER_MODEL
    assert controller["law"] == engines.LAWS[law] and "law" not in plant


def test_a_payload_edited_in_a_case_reaches_plant_and_controller(ssp, tmp_path):
    """A payload edited in both sets of a case is the plant's and the controller's design's
    payload, and the loop then moves differently, in ecos and in fmpy alike."""
    edited = tmp_path / "edited.ssp"
    case = engines.DEFAULT_CASE
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(edited, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename.startswith(f"resources/{case}_"):
                old = b'name="m_payload"><ssv:Real value="0.1"/>'
                assert old in data
                data = data.replace(old, b'name="m_payload"><ssv:Real value="0.3"/>')
            target.writestr(item, data)
    from ecospy.EcosSimulation import EcosSimulation
    sim = EcosSimulation(step_size=1e-3, ssp_path=str(edited))
    sim.init(parameter_set=case)
    assert sim.get_real("plant::m_payload") == sim.get_real("controller::m_payload") == 0.3
    sim.terminate()
    stop = 1.0
    runs = [engines.ecos_ssp(path, case, 1e-3, stop) for path in (ssp, edited)]
    assert difference(runs[1], runs[0]) > 1e-3
    assert difference(engines.fmpy_ssp(edited, case, 1e-3, stop), runs[1]) <= SCHEME


def test_omsimulator_refuses_an_ssd_without_its_annotation(ssp, tmp_path):
    """Why the SSD carries OMSimulator's annotation: without it the import fails."""
    if OMSIMULATOR_MISSING:
        pytest.skip(OMSIMULATOR_MISSING)
    stripped = tmp_path / "stripped.ssp"
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(stripped, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                start, end = data.index(b"    <ssd:Annotations>"), data.index(b"  </ssd:System>")
                data = data[:start] + data[end:]
            target.writestr(item, data)
    script = (f"import sys; sys.path.insert(0, {str(pathlib.Path(__file__).parent)!r}); import engines\n"
              f"print('IMPORTED', engines._Oms().import_ssp({str(stripped)!r}))")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and "IMPORTED" not in run.stdout, run.stdout[-2000:]
    assert "NewSystem" in run.stdout + run.stderr, (run.stdout + run.stderr)[-2000:]


@pytest.mark.parametrize("model", [1, 2], ids=["paper", "full"])
def test_the_plants_option_is_selected_in_libcosim_and_ecos(plant, model):
    """`model` (1 = paper, 2 = full) reaches the plant in both engines that ignore Enumerations:
    each run equals the plant stepped here with the same option on the engine's grid, and the
    two options move the arm differently (so a dropped option would show)."""
    parameters = {"model": model}
    runs = {"libcosim": engines.libcosim_plant(plant, torque, PLANT_STEP, PLANT_STOP, parameters),
            "ecos": engines.ecos_plant(plant, torque, PLANT_STEP, PLANT_STOP, parameters)}
    for name, run in runs.items():
        grid = engines.time_grid(PLANT_STOP, PLANT_STEP, PLANT_GRID[name])
        assert difference(run, engines.reference_plant(plant, torque, grid, parameters)) <= SCHEME, name
        other = engines.reference_plant(plant, torque, grid, {"model": 3 - model})
        assert difference(run, other) > 1e-6, name


# ---------------------------------------------------------------------- OMSimulator and PyFMI
def test_omsimulator_runs_each_loop_from_the_fmus_and_from_the_ssp_variant(loop, ssp):
    """Both runs are in the Gauss-Seidel checks above; here: each ran to the end, and the SSP's
    variant brought its own step (the org.openmodelica annotation) and its case's parameters."""
    if OMSIMULATOR_MISSING:
        pytest.skip(OMSIMULATOR_MISSING)
    step = next(s for J_h, law, s in LOOPS if (J_h, law) == (loop["J_h"], loop["law"]))
    assert loop["runs"]["omsimulator_ssp"]["step"] == step
    for name in ("omsimulator", "omsimulator_ssp"):
        assert loop["runs"][name]["reached"] == pytest.approx(STOP), name


def test_pyfmi_master_runs_each_loop(loop):
    """PyFMI's Master is in the Jacobi checks above (its linear correction off)."""
    if PYFMI_MISSING:
        pytest.skip(PYFMI_MISSING)
    assert "pyfmi_master" in loop["runs"]


def test_the_slow_variant_in_omsimulator(ssp, plant, controller, tmp_path):
    """The J_h = 0 composite variant at its 2 us step, over its first 0.05 s (OMSimulator's
    steps cost 0.1 ms each): the variant's step and parameters reach OMSimulator, which then
    equals the study's Gauss-Seidel container."""
    if OMSIMULATOR_MISSING:
        pytest.skip(OMSIMULATOR_MISSING)
    stop, case = 0.05, engines.case_name(0.0, "composite")
    run = engines.omsimulator_ssp(ssp, case, stop, tmp_path)
    assert run["step"] == 2e-6 and run["reached"] == pytest.approx(stop)
    study = engines.fmpy_container(plant, controller, 0.0, "composite", 2e-6, stop, tmp_path)
    assert difference(run, study) <= SCHEME
    # A loop that kept the default case (J_h = 2) would be far from it.
    other = engines.fmpy_container(plant, controller, 2.0, "composite", 2e-6, stop, tmp_path)
    assert difference(run, other) > 1e-3


ME_LOOPS = [(2.0, "computed_torque"), (2.0, "composite")]


@pytest.mark.parametrize("J_h, law", ME_LOOPS, ids=[f"Jh{j:g}-{law}" for j, law in ME_LOOPS])
def test_omsimulator_model_exchange_loop(J_h, law, plant, controller, tmp_path):
    """Both Model Exchange FMUs in one strongly coupled system, integrated by CVODE: the loop is
    continuous (no sampling delay), so it lies within the study's 2.5 % of the sampled loops
    and within the paper's 5 %."""
    if OMSIMULATOR_MISSING:
        pytest.skip(OMSIMULATOR_MISSING)
    parameters = {engines.PLANT: {"J_h": J_h, "model": engines.PAPER_MODEL},
                  engines.CONTROLLER: {"J_h": J_h, "law": engines.LAWS[law], "model": engines.PAPER_MODEL}}
    run = engines.omsimulator(plant, controller, parameters, 1e-3, STOP, tmp_path, kind="me")
    assert run["reached"] == pytest.approx(STOP)
    study = numbers(engines.fmpy_container(plant, controller, J_h, law, 1e-3, STOP, tmp_path))
    paper = paper_study.PAPER[(J_h, law)]
    for quantity, value in numbers(run).items():
        assert abs(value / study[quantity] - 1) <= JACOBI_VS_STUDY, (quantity, value, study[quantity])
        if (J_h, law, quantity) != (2.0, "computed_torque", "delta2_peak"):
            assert abs(value / paper[quantity] - 1) <= paper_study.TOLERANCE, (quantity, value)


# Model Exchange of the plant alone: a constant torque, since neither engine restarts its CVODE
# at a jump of an input set from outside (measured: OMSimulator's momentum is then 1e-4 off).
ME_TORQUE = 1.0
# Against the co-simulation FMU's own integrator (tolerance 1e-6): measured 1.9e-5 (PyFMI).
ME_VS_CS = 1e-4


@pytest.mark.parametrize("engine", ["omsimulator", "pyfmi"])
def test_the_plant_as_model_exchange(engine, plant, tmp_path):
    missing = OMSIMULATOR_MISSING if engine == "omsimulator" else PYFMI_MISSING
    if missing:
        pytest.skip(missing)
    constant = lambda t: ME_TORQUE  # noqa: E731
    if engine == "omsimulator":
        run = engines.omsimulator_plant(plant, constant, PLANT_STEP, PLANT_STOP, tmp_path, kind="me")
    else:
        run = engines.pyfmi_plant(plant, constant, PLANT_STEP, PLANT_STOP, kind="ME")
    reference = engines.reference_plant(plant, constant, engines.time_grid(PLANT_STOP, PLANT_STEP, "mul"))
    assert difference(run, reference) <= ME_VS_CS
    np.testing.assert_allclose(run["angular_momentum"], ME_TORQUE * run["time"], rtol=0, atol=1e-6)


# ------------------------------------------------------------------------- validity breaches
# A soft breach (a validity warning) is logged through the FMI logger with status fmi2Warning
# while the call returns fmi2OK, so every engine goes on; a hard one ends the step with
# fmi2Discard naming it, and every engine stops. The plant alone: under 8 N m the hub-speed
# warning comes at t = 5.921 s; under 1e6 N m the tip passes the hard deflection limit.
SOFT = {"torque": 8.0, "stop": 7.0, "message": "the hub speed |theta_dot|"}
HARD = {"torque": 1e6, "stop": 1.0, "messages": ("tip_deflection_limit", "is not finite")}
# Two engines keep an FMU's messages only above their default log level: ecos logs every FMU
# message at its debug level; PyFMI's default log_level 2 keeps errors only, 3 warnings, 4 the
# message of a refused step (status fmi2Discard).
RAISED_LOG_LEVEL = {"ecos": "debug", "pyfmi": "4"}
MISSING = {"omsimulator": OMSIMULATOR_MISSING, "pyfmi": PYFMI_MISSING}


def breach_run(engine, plant, scenario, work, log_level=None):
    """`engine` running the plant alone under the scenario's torque, in a process of its own
    (what it prints at the chosen log level is its output): (time reached, output)."""
    if MISSING.get(engine):
        pytest.skip(MISSING[engine])
    args = [sys.executable, str(pathlib.Path(engines.__file__)), engine, plant, repr(scenario["torque"]), "1e-3",
            repr(scenario["stop"]), str(work)] + ([log_level] if log_level else [])
    run = subprocess.run(args, capture_output=True, text=True, timeout=600)
    output = run.stdout + run.stderr
    reached = [line for line in run.stdout.splitlines() if line.startswith("REACHED")]
    assert run.returncode == 0 and reached, output[-3000:]
    return float(reached[-1].split()[1]), output


@pytest.mark.parametrize("engine", engines.BREACH_ENGINES)
def test_every_engine_runs_through_a_soft_breach_and_shows_it(engine, plant, tmp_path):
    reached, output = breach_run(engine, plant, SOFT, tmp_path, RAISED_LOG_LEVEL.get(engine))
    assert SOFT["message"] in output, output[-3000:]
    assert reached == pytest.approx(SOFT["stop"]), (engine, "stopped at", reached)


@pytest.mark.parametrize("engine", engines.BREACH_ENGINES)
def test_every_engine_stops_at_a_hard_breach_and_names_it(engine, plant, tmp_path):
    reached, output = breach_run(engine, plant, HARD, tmp_path, RAISED_LOG_LEVEL.get(engine))
    assert any(m in output for m in HARD["messages"]), output[-3000:]
    assert reached < HARD["stop"] - 1e-9, (engine, "ran on to", reached)
