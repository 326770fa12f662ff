"""Runs FlexibleArm and ArmController in the co-simulation engines of docs/engines.md, from the
shipped FMUs or from fmus/FlexibleArmSystem.ssp, and returns every run in one shape: a dict of
NumPy arrays sampled at the communication points t = h, 2h, ..., stop (the state after each
step), keyed "time" and by the plant's variable names.

Each engine is used as its documentation shows, through its own Python API. Where an engine is
known to fall short of the SSP, the work-around is here and says so:
- fmpy 0.3.32's simulate_ssp ignores ParameterBindings: `fmpy_ssp` reads the bindings of the
  chosen set from the SSD itself and hands them to fmpy as its `parameter_set` argument, with the
  component-qualified names fmpy expects (skipping, as libcosim and ecos do, a parameter that a
  component lacks).
- fmpy's simulate_ssp starts every connector at 0, so the plant's first step gets torque 0 (the
  arm, at rest, stays at rest), and it labels each row with the step's start time while the
  values are those at its end. The two offsets cancel exactly; `fmpy_ssp` checks the first
  premise (the row labelled 0 is the rest state) instead of assuming it.
- the FMU Manipulation Toolbox reads only components and connections from an SSP: `fmu_mt_ssp`
  adds the outputs and the chosen set's parameter values as the container's start values.
- ecos reads only SystemStructure.ssd: `ecos_ssp` runs a variant from the archive unpacked with
  the variant's SSD in its place.
- OMSimulator's Python package has no binding of oms_importFile or oms_activateVariant: `_Oms`
  calls its C library through ctypes, as that package does.
"""
import os
import pathlib
import shutil
import tempfile
import zipfile

import fmpy
import numpy as np

PLANT, CONTROLLER = "plant", "controller"
MEASURED = ["theta", "theta_dot", "delta[1]", "delta[2]", "delta_dot[1]", "delta_dot[2]"]
RECORDED = ["theta", "theta_dot", "delta[1]", "delta[2]"]
# The plant alone also reports its angular momentum, whose rate is the torque: a check of its own.
PLANT_RECORDED = RECORDED + ["angular_momentum"]
LAWS = {"computed_torque": 1, "composite": 2}
# The equations of the paper's cases, for plant and controller: 1 = paper (the FMUs' default is 2 = full; the SSP's
# parameter sets bind 1 too, packaging/src/ssp.rs).
PAPER_MODEL = 1
# The case SystemStructure.ssd binds; each case is also a variant SSD (packaging/src/ssp.rs).
DEFAULT_CASE = "Jh2_composite"


def case_name(J_h, law):
    """The name of the SSP parameter set of a paper case (packaging/src/ssp.rs)."""
    return f"Jh{J_h:g}_{law}"


def steps(stop, step):
    n = int(round(stop / step))
    return n, step * np.arange(1, n + 1)


def _result(time, columns):
    result = {"time": np.asarray(time, dtype=float)}
    result.update({name: np.asarray(values, dtype=float) for name, values in columns.items()})
    return result


SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def variant_file(case):
    """The SSD of a case inside the SSP: the default case is SystemStructure.ssd's."""
    return "SystemStructure.ssd" if case == DEFAULT_CASE else f"{case}.ssd"


def ssv_parameters(ssp, case):
    """{component: {variable: value}} as the case's SSD binds them (its one binding per
    component), read from the archive with lxml."""
    from lxml import etree
    bound = {}
    with zipfile.ZipFile(ssp) as archive:
        ssd = etree.fromstring(archive.read(variant_file(case)))
        for component in ssd.iterfind(".//ssd:Component", SSD_NS):
            bindings = component.findall("ssd:ParameterBindings/ssd:ParameterBinding", SSD_NS)
            assert len(bindings) == 1, f"{component.get('name')} has {len(bindings)} parameter bindings"
            ssv = etree.fromstring(archive.read(bindings[0].get("source")))
            assert ssv.get("name") == case, (bindings[0].get("source"), ssv.get("name"))
            values = bound.setdefault(component.get("name"), {})
            for p in ssv.iterfind(".//ssv:Parameter", SSD_NS):
                typed = p[0]
                kind = etree.QName(typed).localname
                text = typed.get("value")
                values[p.get("name")] = (text == "true" if kind == "Boolean" else int(text) if kind == "Integer"
                                         else float(text))
    return bound


def _setter(slave, value):
    """The fmpy FMU2Slave setter for a value of this Python type (bool before int: bool is one)."""
    if isinstance(value, bool):
        return slave.setBoolean
    return slave.setInteger if isinstance(value, int) else slave.setReal


def declared_ssv_parameters(ssp, case):
    """ssv_parameters, each name checked to be one its component declares (a set bound to a
    component holds nothing else: no importer meets a name the component lacks)."""
    declared = {PLANT: _names_in_ssp(ssp, "FlexibleArm"), CONTROLLER: _names_in_ssp(ssp, "ArmController")}
    bound = ssv_parameters(ssp, case)
    for component, values in bound.items():
        unknown = set(values) - declared[component]
        assert not unknown, f"{case}: {component} is given {sorted(unknown)}, which it does not declare"
    return bound


# ---------------------------------------------------------------------------------- libcosim
# libcosim logs to standard output; its FMI Library reports a known bug of its own as an error
# (docs/engines.md), which a caller that prints a table may silence with "FATAL".
COSIM_LOG_LEVEL = "ERROR"


def _cosim_quiet():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel[COSIM_LOG_LEVEL])


def _cosim_record(execution, plant_index, stop, step, each_step=None, names=RECORDED):
    """Runs `execution` to `stop` with a time-series observer (it reads only the variables it is
    told to, unlike the last-value observer) and returns the plant's variables `names`."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver
    n, time = steps(stop, step)
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(plant_index)}
    observer = CosimObserver.create_time_series(buffer_size=n + 2)
    execution.add_observer(observer)
    for name in names:
        observer.start_time_series(plant_index, refs[name], CosimVariableType.REAL)
    if each_step is None:
        assert execution.simulate_until(int(round(stop * 1e9))), "libcosim stopped early"
    else:
        for k in range(n):
            each_step(k)
            assert execution.step(), f"libcosim step {k} failed"
    columns = {}
    for name in names:
        times, step_numbers, values = observer.time_series_real_samples(plant_index, refs[name], from_step=1,
                                                                        sample_count=n)
        assert list(step_numbers) == list(range(1, n + 1)), f"libcosim sampled steps {step_numbers[:3]}..."
        np.testing.assert_allclose(np.asarray(times) * 1e-9, time, rtol=0, atol=1e-9)
        columns[name] = values
    return _result(time, columns)


def _cosim_set(execution, index, values):
    variables = {v.name.decode(): v for v in execution.slave_variables(index)}
    for name, value in values.items():
        if name not in variables:
            raise KeyError(f"libcosim does not expose {name!r} of slave {index} (FMI 2.0 Enumerations are ignored)")
        if isinstance(value, bool):
            assert execution.boolean_initial_value(index, variables[name].reference, value)
        elif isinstance(value, int):
            assert execution.integer_initial_value(index, variables[name].reference, value)
        else:
            assert execution.real_initial_value(index, variables[name].reference, value)


def libcosim(plant_fmu, controller_fmu, parameters, step, stop):
    """The loop built in libcosim's API: `parameters` is {component: {variable: value}}."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave
    _cosim_quiet()
    execution = CosimExecution.from_step_size(int(round(step * 1e9)))
    p = execution.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name=PLANT))
    c = execution.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu), instance_name=CONTROLLER))
    pv = {v.name.decode(): v.reference for v in execution.slave_variables(p)}
    cv = {v.name.decode(): v.reference for v in execution.slave_variables(c)}
    # connect_real_variables returns libcosim's status code (0: success), not a bool.
    for name in MEASURED:
        assert execution.connect_real_variables(p, pv[name], c, cv[name]) == 0, name
    assert execution.connect_real_variables(c, cv["torque"], p, pv["torque"]) == 0
    _cosim_set(execution, p, parameters.get(PLANT, {}))
    _cosim_set(execution, c, parameters.get(CONTROLLER, {}))
    return _cosim_record(execution, p, stop, step)


def libcosim_ssp(ssp, case, step, stop, work):
    """The SSP in libcosim: its Python API applies the first binding of each component, so the
    case's variant SSD (which binds that case alone) is the one loaded."""
    from libcosimpy.CosimExecution import CosimExecution
    _cosim_quiet()
    folder = pathlib.Path(work) / "ssp"
    if not folder.exists():
        zipfile.ZipFile(ssp).extractall(folder)
    execution = CosimExecution.from_ssp_file(str(folder / f"{case}.ssd"), step_size=int(round(step * 1e9)))
    plant = execution.slave_index_from_instance_name(PLANT)
    return _cosim_record(execution, plant, stop, step)


def libcosim_plant(plant_fmu, torque, step, stop, parameters=None):
    """The plant alone, its torque set before each step through libcosim's override manipulator."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimSlave import CosimLocalSlave
    _cosim_quiet()
    execution = CosimExecution.from_step_size(int(round(step * 1e9)))
    p = execution.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name=PLANT))
    ref = {v.name.decode(): v.reference for v in execution.slave_variables(p)}["torque"]
    _cosim_set(execution, p, parameters or {})
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    return _cosim_record(execution, p, stop, step,
                         each_step=lambda k: override.slave_real_values(p, [ref], [torque(k * step)]),
                         names=PLANT_RECORDED)


# -------------------------------------------------------------------------------------- ecos
class _Recorder:
    """An ecos listener that reads the plant's variables `names` after every step."""

    def __init__(self, sim, names=RECORDED):
        self.names = names
        from ecospy.EcosSimulation import SimulationListener

        rows = self.rows = []

        class Listener(SimulationListener):
            def post(self, info):
                rows.append([info.time] + [sim.get_real(f"{PLANT}::{n}") for n in names])

        sim.add_listener("recorder", Listener())

    def result(self, stop, step):
        n, time = steps(stop, step)
        rows = np.array(self.rows[:n])
        assert len(rows) == n, f"ecos made {len(rows)} steps, not {n}"
        np.testing.assert_allclose(rows[:, 0], time, rtol=0, atol=1e-9)
        return _result(time, {name: rows[:, 1 + i] for i, name in enumerate(self.names)})


def _ecos_run(sim, parameter_set, expected, stop, step):
    from ecospy.lib import EcosLib
    EcosLib.set_log_level("err")
    recorder = _Recorder(sim)
    assert sim.init(parameter_set=parameter_set) is not False, "ecos init failed"
    # ecos only warns when it cannot apply a parameter: check that each one took.
    for component, values in expected.items():
        for name, value in values.items():
            read = sim.get_bool if isinstance(value, bool) else sim.get_integer if isinstance(value, int) else sim.get_real
            got = read(f"{component}::{name}")
            if got != value:
                raise AssertionError(f"ecos did not apply {component}::{name} = {value} (reads {got})")
    sim.step_until(stop + step / 2)
    sim.terminate()
    return recorder.result(stop, step)


def ecos(plant_fmu, controller_fmu, parameters, step, stop):
    """The loop built in ecos's API; `parameters` goes in as a named parameter set."""
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    structure = EcosSimulationStructure()
    structure.add_model(PLANT, str(plant_fmu))
    structure.add_model(CONTROLLER, str(controller_fmu))
    for name in MEASURED:
        structure.make_real_connection(f"{PLANT}::{name}", f"{CONTROLLER}::{name}")
    structure.make_real_connection(f"{CONTROLLER}::torque", f"{PLANT}::torque")
    flat = {f"{c}::{n}": v for c, values in parameters.items() for n, v in values.items()}
    if flat:
        structure.add_parameter_set("case", flat)
    return _ecos_run(EcosSimulation(structure=structure, step_size=step), "case" if flat else None, parameters,
                     stop, step)


def ecos_ssp(ssp, case, step, stop):
    """The SSP in ecos. ecos reads SystemStructure.ssd alone and applies a binding only when its
    set is named in init(parameter_set=...): the default case runs from the archive; a variant
    from the archive unpacked with the variant's SSD as SystemStructure.ssd."""
    from ecospy.EcosSimulation import EcosSimulation
    expected = declared_ssv_parameters(ssp, case)
    path = str(ssp)
    if case != DEFAULT_CASE:
        path = tempfile.mkdtemp(prefix=f"ecos-{case}-")
        zipfile.ZipFile(ssp).extractall(path)
        shutil.copy(pathlib.Path(path) / variant_file(case), pathlib.Path(path) / "SystemStructure.ssd")
    return _ecos_run(EcosSimulation(step_size=step, ssp_path=path), case, expected, stop, step)


def ecos_plant(plant_fmu, torque, step, stop, parameters=None):
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    from ecospy.lib import EcosLib
    EcosLib.set_log_level("err")
    structure = EcosSimulationStructure()
    structure.add_model(PLANT, str(plant_fmu))
    if parameters:
        structure.add_parameter_set("plant", {f"{PLANT}::{n}": v for n, v in parameters.items()})
    sim = EcosSimulation(structure=structure, step_size=step)
    recorder = _Recorder(sim, PLANT_RECORDED)
    sim.init(parameter_set="plant" if parameters else None)
    for name, value in (parameters or {}).items():  # ecos only warns when one does not apply
        read = sim.get_bool if isinstance(value, bool) else sim.get_integer if isinstance(value, int) else sim.get_real
        assert read(f"{PLANT}::{name}") == value, name
    n, _ = steps(stop, step)
    for k in range(n):
        sim.set_real(f"{PLANT}::torque", torque(k * step))
        sim.step()
    sim.terminate()
    return recorder.result(stop, step)


# ------------------------------------------------------------------------------------- fmpy
def fmpy_ssp(ssp, case, step, stop):
    """The SSP in fmpy.ssp.simulate_ssp (Jacobi: every component steps, then values move)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    parameters = [Parameter(name=f"{c}.{n}", value=v) for c, values in declared_ssv_parameters(ssp, case).items()
                  for n, v in values.items()]
    n, time = steps(stop, step)
    r = simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=ParameterSet(parameters=parameters))
    assert len(r) == n and np.allclose(r["time"], time - step, atol=1e-9)
    # Row k, labelled k h, holds the state after fmpy's step k + 1. Its first step, under the
    # torque 0 its connectors start with, leaves the arm at rest (checked here); from then on it
    # runs the loop of a master that exchanges values at initialization, one step late. So row k
    # is that master's state at k h: rows 1 .. n-1 are the states at h .. stop - h.
    assert all(r[0][f"{PLANT}.{name}"] == 0 for name in MEASURED), "fmpy's first step moved the arm"
    return _result(time[:-1], {name: r[f"{PLANT}.{name}"][1:] for name in RECORDED})


def _names_in_ssp(ssp, model):
    with zipfile.ZipFile(ssp) as z, tempfile.TemporaryDirectory() as tmp:
        path = z.extract(f"resources/{model}.fmu", tmp)
        return {v.name for v in fmpy.read_model_description(path).modelVariables}


def fmpy_container(plant_fmu, controller_fmu, J_h, law, step, stop, work):
    """The study's loop: fmpy's container FMU, as flexarm.closed_loop builds and runs it."""
    import flexarm
    r = flexarm.closed_loop(plant_fmu, controller_fmu, {"J_h": J_h, "law": LAWS[law], "model": PAPER_MODEL},
                            step=step, stop=stop, output_interval=step)
    return _from_fmpy(r.to_records(index=False), stop, step)


def _from_fmpy(r, stop, step, names=RECORDED):
    n, time = steps(stop, step)
    assert len(r) == n + 1 and np.allclose(r["time"][1:], time, atol=1e-9)
    return _result(time, {name: r[name][1:] for name in names})


def profile_table(switches, values):
    """An fmpy input table of a piecewise-constant torque (repeated time points: a true step)."""
    rows, t0 = [], 0.0
    for t, v in zip(list(switches) + [None], values):
        rows.append((t0, v))
        if t is not None:
            rows.append((t, v))
            t0 = t
    return np.array(rows, dtype=[("time", float), ("torque", float)])


def fmpy_plant(plant_fmu, table, step, stop):
    r = fmpy.simulate_fmu(str(plant_fmu), input=table, stop_time=stop, step_size=step, output_interval=step,
                          output=PLANT_RECORDED)
    return _from_fmpy(r, stop, step, PLANT_RECORDED)


# ------------------------------------------------------------------- FMU Manipulation Toolbox
def _fmu_mt_node(name, step, sequential):
    from fmu_manipulation_toolbox.assembly import AssemblyNode
    return AssemblyNode(name, step_size=step, sequential=sequential, auto_link=False, auto_input=False,
                        auto_output=False, auto_parameter=False)


def _fmu_mt_loop(node, plant, controller, start_values):
    for name in MEASURED:
        node.add_link(plant, name, controller, name)
    node.add_link(controller, "torque", plant, "torque")
    for name in RECORDED:
        node.add_output(plant, name, name)
    for fmu, values in start_values.items():
        for name, value in values.items():
            node.add_start_value(fmu, name, str(value).lower() if isinstance(value, bool) else repr(value))


def fmu_mt(plant_fmu, controller_fmu, parameters, step, stop, work, sequential):
    """A container of the FMU Manipulation Toolbox (its fmucontainer), run by fmpy. In parallel
    mode (the default) it is a Jacobi master; `sequential` steps plant then controller."""
    work = pathlib.Path(work) / ("fmu_mt_seq" if sequential else "fmu_mt")
    work.mkdir(parents=True, exist_ok=True)
    plant, controller = "FlexibleArm.fmu", "ArmController.fmu"
    shutil.copy(plant_fmu, work / plant)
    shutil.copy(controller_fmu, work / controller)
    node = _fmu_mt_node("loop.fmu", step, sequential)
    node.add_fmu(plant)
    node.add_fmu(controller)
    _fmu_mt_loop(node, plant, controller, {plant: parameters.get(PLANT, {}), controller: parameters.get(CONTROLLER, {})})
    node.make_fmu(work)
    return _from_fmpy(fmpy.simulate_fmu(str(work / "loop.fmu"), stop_time=stop, step_size=step,
                                        output_interval=step), stop, step)


def fmu_mt_ssp(ssp, case, step, stop, work):
    """The toolbox's own SSP import (Assembly of an .ssp), outputs and the case's values added."""
    from fmu_manipulation_toolbox.assembly import Assembly
    work = pathlib.Path(work) / "fmu_mt_ssp"
    work.mkdir(parents=True, exist_ok=True)
    shutil.copy(ssp, work / "system.ssp")
    assembly = Assembly("system.ssp", fmu_directory=work, default_step_size=step)
    node = assembly.root
    plant, controller = (next(f for f in node.fmu_names_list if m in f) for m in ("FlexibleArm", "ArmController"))
    assert len(node.links) == len(MEASURED) + 1, "the toolbox read the SSD's connections"
    node.links.clear()  # _fmu_mt_loop adds them again, with the outputs
    bound = declared_ssv_parameters(ssp, case)
    _fmu_mt_loop(node, plant, controller, {plant: bound[PLANT], controller: bound[CONTROLLER]})
    assembly.make_fmu()
    container = work / "system.fmu"
    return _from_fmpy(fmpy.simulate_fmu(str(container), stop_time=stop, step_size=step, output_interval=step),
                      stop, step)


def fmu_mt_plant(plant_fmu, table, step, stop, work):
    work = pathlib.Path(work) / "fmu_mt_plant"
    work.mkdir(parents=True, exist_ok=True)
    shutil.copy(plant_fmu, work / "FlexibleArm.fmu")
    node = _fmu_mt_node("plant.fmu", step, False)
    node.add_fmu("FlexibleArm.fmu")
    node.add_input("torque", "FlexibleArm.fmu", "torque")
    for name in RECORDED:
        node.add_output("FlexibleArm.fmu", name, name)
    node.make_fmu(work)
    return _from_fmpy(fmpy.simulate_fmu(str(work / "plant.fmu"), input=table, stop_time=stop, step_size=step,
                                        output_interval=step), stop, step)


# ------------------------------------------------------------------- a Jacobi master of our own
def time_grid(stop, step, grid):
    """Communication points as a master computes them: "ns" as libcosim does (integer
    nanoseconds, each converted to seconds), "sum" by adding the step (ecos)."""
    n, _ = steps(stop, step)
    if grid == "mul":
        return [k * step for k in range(n + 1)]
    if grid == "ns":
        ns = int(round(step * 1e9))
        return [k * ns / 1e9 for k in range(n + 1)]
    times = [0.0]
    for _ in range(n):
        times.append(times[-1] + step)
    return times


def reference_jacobi(plant_fmu, controller_fmu, parameters, times):
    """The Jacobi scheme written from FMI 2.0 alone, to tell the engines' rounding from their
    scheme: values are exchanged once at initialization, then every step both FMUs step from
    the same values, and all outputs are read before any input is set."""
    from fmpy.fmi2 import FMU2Slave
    slaves, refs = {}, {}
    for name, fmu in ((PLANT, plant_fmu), (CONTROLLER, controller_fmu)):
        md = fmpy.read_model_description(str(fmu))
        refs[name] = {v.name: v.valueReference for v in md.modelVariables}
        slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)), instanceName=name,
                          modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate()
        slave.setupExperiment(startTime=times[0])
        for variable, value in parameters.get(name, {}).items():
            _setter(slave, value)([refs[name][variable]], [value])
        slave.enterInitializationMode()
        slaves[name] = slave
    p, c, pv, cv = slaves[PLANT], slaves[CONTROLLER], refs[PLANT], refs[CONTROLLER]
    measured_p, measured_c = [pv[n] for n in MEASURED], [cv[n] for n in MEASURED]

    def exchange():
        x, torque = p.getReal(measured_p), c.getReal([cv["torque"]])
        c.setReal(measured_c, x)
        p.setReal([pv["torque"]], torque)

    exchange()
    for slave in slaves.values():
        slave.exitInitializationMode()
    recorded = [pv[n] for n in RECORDED]
    rows = []
    for t0, t1 in zip(times[:-1], times[1:]):
        for slave in slaves.values():
            slave.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
        rows.append(p.getReal(recorded))
        exchange()
    for slave in slaves.values():
        slave.terminate()
        slave.freeInstance()
    rows = np.array(rows)
    return _result(times[1:], {name: rows[:, i] for i, name in enumerate(RECORDED)})


def reference_plant(plant_fmu, torque, times, parameters=None):
    """The plant alone stepped through `times` with FMI 2.0's calls alone, `torque(t)` held over
    each step."""
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(str(plant_fmu))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(plant_fmu)), instanceName=PLANT,
                      modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    slave.setupExperiment(startTime=times[0])
    for name, value in (parameters or {}).items():
        _setter(slave, value)([refs[name]], [value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    recorded, rows = [refs[n] for n in PLANT_RECORDED], []
    for k, (t0, t1) in enumerate(zip(times[:-1], times[1:])):
        slave.setReal([refs["torque"]], [torque(t0)])
        slave.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
        rows.append(slave.getReal(recorded))
    slave.terminate()
    slave.freeInstance()
    rows = np.array(rows)
    return _result(times[1:], {name: rows[:, i] for i, name in enumerate(PLANT_RECORDED)})


# ---------------------------------------------------------------------------------- engine builds
# OMSimulator and PyFMI have no installable registry package: their builds live in an engines
# folder, FLEXARM_ENGINES, by default shared/engines beside the repository's folder (where CI
# keeps them; docs/engines.md says how to get them). scripts/env.sh reads the same variable.
ENGINES = pathlib.Path(os.environ.get("FLEXARM_ENGINES")
                       or pathlib.Path(__file__).resolve().parents[3] / "shared" / "engines")
OMSIMULATOR = ENGINES / "omsimulator"


def omsimulator_missing():
    """Why OMSimulator cannot run here, or None."""
    library = OMSIMULATOR / "lib" / "x86_64-linux-gnu" / "libOMSimulator.so"
    return None if library.exists() else ("no OMSimulator build in the engines folder (FLEXARM_ENGINES; "
                                          "docs/engines.md: getting OMSimulator and PyFMI)")


def pyfmi_missing():
    """Why PyFMI cannot be imported here, or None (scripts/env.sh installs it into .venv)."""
    try:
        import pyfmi  # noqa: F401
        import assimulo  # noqa: F401
    except ImportError as e:
        return f"PyFMI or Assimulo is not installed ({e}; docs/engines.md: getting OMSimulator and PyFMI)"
    return None


# ------------------------------------------------------------------------------ OMSimulator
class OmsError(RuntimeError):
    """An OMSimulator call returned oms_status_error or worse."""


class _Oms:
    """OMSimulator's C API (libOMSimulator.so) through ctypes, as its own Python package calls it;
    that package has no binding of oms_importFile, oms_activateVariant or oms_getFixedStepSize,
    which the SSP needs. Every call's status is checked: warning (1) goes on, error (3) raises."""

    WC, SC = 1, 2           # oms_system_enu_t of this build
    CVODE = 3               # oms_solver_sc_cvode

    _lib = None

    def __init__(self):
        import ctypes
        if _Oms._lib is None:
            lib = ctypes.CDLL(str(OMSIMULATOR / "lib" / "x86_64-linux-gnu" / "libOMSimulator.so"))
            s, d, i, b = ctypes.c_char_p, ctypes.c_double, ctypes.c_int, ctypes.c_bool
            p = ctypes.POINTER
            for name, args in {
                "oms_newModel": [s], "oms_addSystem": [s, i], "oms_addSubModel": [s, s],
                "oms_addConnection": [s, s, b], "oms_setFixedStepSize": [s, d], "oms_getFixedStepSize": [s, p(d)],
                "oms_setSolver": [s, i], "oms_setTolerance": [s, d], "oms_setVariableStepSize": [s, d, d, d], "oms_setStopTime": [s, d],
                "oms_setResultFile": [s, s, i], "oms_setTempDirectory": [s], "oms_instantiate": [s],
                "oms_initialize": [s], "oms_stepUntil": [s, d], "oms_terminate": [s], "oms_delete": [s],
                "oms_setReal": [s, d], "oms_setInteger": [s, i], "oms_setBoolean": [s, b],
                "oms_getReal": [s, p(d)], "oms_getInteger": [s, p(i)], "oms_getBoolean": [s, p(b)],
                "oms_importFile": [s, p(s)], "oms_doStep": [s], "oms_activateVariant": [s, s], "oms_getTime": [s, p(d)],
            }.items():
                f = getattr(lib, name)
                f.argtypes, f.restype = args, ctypes.c_int
            _Oms._lib = lib
        self.ctypes = ctypes
        self.lib = _Oms._lib

    def __call__(self, name, *args):
        encoded = [a.encode() if isinstance(a, str) else a for a in args]
        status = getattr(self.lib, name)(*encoded)
        if status >= 3:
            raise OmsError(f"{name}{args} returned status {status}")
        return status

    def get(self, kind, cref):
        c = self.ctypes
        value = {"Real": c.c_double, "Integer": c.c_int, "Boolean": c.c_bool}[kind]()
        self(f"oms_get{kind}", cref, c.byref(value))
        return value.value

    def set(self, cref, value):
        kind = "Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int) else "Real"
        self(f"oms_set{kind}", cref, value)

    def import_ssp(self, ssp):
        name = self.ctypes.c_char_p()
        self("oms_importFile", str(ssp), self.ctypes.byref(name))
        return name.value.decode()


def _oms_run(oms, model, system, stop, step, each_step=None, names=RECORDED, on_step=None):
    """Instantiates, initializes and steps `model` to `stop` one communication step at a time,
    reading the plant's variables `names` after each; stops at the first step
    OMSimulator fails and returns what it had, with the time reached."""
    oms("oms_setResultFile", model, "", 1)
    oms("oms_instantiate", model)
    if on_step is None:
        on_step = {}
    for cref, value in on_step.items():
        oms.set(cref, value)
    oms("oms_initialize", model)
    n, time = steps(stop, step)
    rows, reached = [], 0.0
    try:
        for k in range(n):
            if each_step is not None:
                each_step(k)
            # One step (oms_doStep; a strongly coupled system's is at most its maximum step):
            # stepUntil k h compares the target with OMSimulator's summed time and can take
            # two steps or none.
            oms("oms_doStep", model)
            now = oms.ctypes.c_double()
            oms("oms_getTime", model, oms.ctypes.byref(now))
            if abs(now.value - time[k]) > 1e-9:
                raise AssertionError(f"OMSimulator is at t = {now.value}, not {time[k]}")
            rows.append([oms.get("Real", f"{system}.plant.{name}") for name in names])
            reached = time[k]
    except OmsError:
        pass
    finally:
        # After a refused step an FMU may refuse fmi2Terminate too: the run is over either way.
        oms.lib.oms_terminate(model.encode())
        oms("oms_delete", model)
    rows = np.array(rows).reshape(len(rows), len(names))
    result = _result(time[:len(rows)], {name: rows[:, i] for i, name in enumerate(names)})
    result["reached"] = reached
    return result


def _oms_model(oms, work, name, kind, step):
    oms("oms_setTempDirectory", str(work))
    oms("oms_newModel", name)
    oms("oms_addSystem", f"{name}.root", oms.WC if kind == "cs" else oms.SC)
    if kind == "cs":
        oms("oms_setFixedStepSize", f"{name}.root", step)
        # The tolerance OMSimulator passes to fmi2SetupExperiment: the FMUs' own default, which
        # the other engines leave them at (the plant's integrator follows it).
        oms("oms_setTolerance", f"{name}.root", CS_TOLERANCE)
    else:
        # Model Exchange: a strongly coupled system, integrated by its CVODE.
        oms("oms_setSolver", f"{name}.root", oms.CVODE)
        oms("oms_setTolerance", f"{name}.root", ME_TOLERANCE)
        oms("oms_setVariableStepSize", f"{name}.root", 1e-6, 1e-12, step)
    return f"{name}.root"


# CVODE's relative tolerance for Model Exchange runs (OMSimulator, PyFMI).
ME_TOLERANCE = 1e-10
# FlexibleArm's DefaultExperiment tolerance, which its integrator uses when none is set.
CS_TOLERANCE = 1e-6


def omsimulator(plant_fmu, controller_fmu, parameters, step, stop, work, kind="cs"):
    """The loop built with OMSimulator's API: a weakly coupled system of the two co-simulation
    FMUs stepped at `step` ("cs"), or a strongly coupled system of the two Model Exchange FMUs
    integrated together by CVODE ("me": continuous coupling, sampled at `step`)."""
    oms = _Oms()
    system = _oms_model(oms, work, "loop", kind, step)
    oms("oms_addSubModel", f"{system}.{PLANT}", str(plant_fmu))
    oms("oms_addSubModel", f"{system}.{CONTROLLER}", str(controller_fmu))
    for name in MEASURED:
        oms("oms_addConnection", f"{system}.{PLANT}.{name}", f"{system}.{CONTROLLER}.{name}", False)
    oms("oms_addConnection", f"{system}.{CONTROLLER}.torque", f"{system}.{PLANT}.torque", False)
    oms("oms_setStopTime", "loop", stop)
    values = {f"{system}.{c}.{n}": v for c, vs in parameters.items() for n, v in vs.items()}
    return _oms_run(oms, "loop", system, stop, step, on_step=values)


def omsimulator_ssp(ssp, case, stop, work):
    """The SSP in OMSimulator: imported whole, the case's variant activated by name (the default
    case is SystemStructure.ssd itself); the communication step is the SSD's own (its
    org.openmodelica annotation), read back and returned as result["step"]."""
    oms = _Oms()
    oms("oms_setTempDirectory", str(work))
    model = oms.import_ssp(ssp)
    variant = f"{model}_{case}"
    default = case == DEFAULT_CASE
    if not default:
        oms("oms_activateVariant", model, variant)
        model = variant
    system = f"{model}.FlexibleArmSystem"
    step = oms.ctypes.c_double()
    oms("oms_getFixedStepSize", system, oms.ctypes.byref(step))
    step = step.value
    oms("oms_setStopTime", model, stop)
    result = _oms_run(oms, model, system, stop, step)
    result["step"] = step
    return result


def omsimulator_plant(plant_fmu, torque, step, stop, work, kind="cs", parameters=None, names=PLANT_RECORDED):
    """The plant alone in OMSimulator, its torque input set before each step."""
    oms = _Oms()
    system = _oms_model(oms, work, "alone", kind, step)
    oms("oms_addSubModel", f"{system}.{PLANT}", str(plant_fmu))
    oms("oms_setStopTime", "alone", stop)
    values = {f"{system}.{PLANT}.{n}": v for n, v in (parameters or {}).items()}
    values[f"{system}.{PLANT}.torque"] = torque(0.0)
    return _oms_run(oms, "alone", system, stop, step, names=names, on_step=values,
                    each_step=lambda k: oms.set(f"{system}.{PLANT}.torque", torque(k * step)))


# ----------------------------------------------------------------------------------- PyFMI
def _pyfmi_load(fmu, kind, parameters, name):
    from pyfmi import load_fmu
    model = load_fmu(str(fmu), kind=kind, log_file_name=str(pathlib.Path(tempfile.gettempdir()) / f"pyfmi-{name}.txt"))
    for variable, value in (parameters or {}).items():
        model.set(variable, value)
    return model


def _pyfmi_result(res, names, stop, step, prefix=""):
    n, time = steps(stop, step)
    t = np.asarray(res[f"{prefix}time"] if prefix else res["time"], dtype=float)
    assert len(t) == n + 1 and np.allclose(t[1:], time, atol=1e-9), f"PyFMI sampled {len(t)} points"
    return _result(time, {name: np.asarray(res[f"{prefix}{name}"] if prefix else res[name], dtype=float)[1:]
                          for name in names})


def pyfmi_plant(plant_fmu, torque, step, stop, kind="CS", parameters=None, names=PLANT_RECORDED):
    """The plant alone through PyFMI's load_fmu and simulate: "CS" steps the co-simulation FMU
    at `step` (its default algorithm), "ME" integrates the Model Exchange FMU with Assimulo's
    CVode, sampled at `step`; the torque is PyFMI's input function of time."""
    model = _pyfmi_load(plant_fmu, kind, parameters, "plant")
    options = model.simulate_options()
    options.update({"ncp": int(round(stop / step)), "result_handling": "memory"})
    if kind == "CS":
        options["silent_mode"] = True
    else:
        options["solver"] = "CVode"
        options["CVode_options"].update({"rtol": ME_TOLERANCE, "atol": ME_TOLERANCE * 1e-2, "verbosity": 50})
    res = model.simulate(final_time=stop, input=("torque", torque), options=options)
    result = _pyfmi_result(res, names, stop, step)
    result["log"] = [str(line) for line in model.get_log()]
    return result


def pyfmi_master(plant_fmu, controller_fmu, parameters, step, stop, linear_correction=False):
    """The loop in PyFMI's Master (a Jacobi master of co-simulation FMUs; its linear correction
    off, so the scheme stays Jacobi)."""
    from pyfmi.master import Master
    plant = _pyfmi_load(plant_fmu, "CS", parameters.get(PLANT), PLANT)
    controller = _pyfmi_load(controller_fmu, "CS", parameters.get(CONTROLLER), CONTROLLER)
    connections = [(plant, name, controller, name) for name in MEASURED] + [(controller, "torque", plant, "torque")]
    master = Master([plant, controller], connections)
    options = master.simulate_options()
    options.update({"step_size": step, "result_handling": "memory", "linear_correction": linear_correction})
    res = master.simulate(final_time=stop, options=options)
    return _pyfmi_result(res[plant], RECORDED, stop, step)


# ---------------------------------------------------------------- validity breaches, engine by engine
BREACH_ENGINES = ["libcosim", "ecos", "fmu_mt", "fmpy", "omsimulator", "pyfmi"]


def plant_under_constant_torque(engine, plant_fmu, torque, step, stop, work, log_level=None):
    """The plant alone under a constant `torque` in `engine`, at the engine's default log level
    (nothing silenced here) or at `log_level` (ecos: its level name; PyFMI: load_fmu's number);
    returns the time the run reached (stop when it went
    through) and the lines the engine keeps in a log of its own rather than printing (PyFMI)."""
    work = pathlib.Path(work)
    work.mkdir(parents=True, exist_ok=True)
    n, time = steps(stop, step)
    kept = []
    reached = 0.0
    if engine == "libcosim":
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimSlave import CosimLocalSlave
        execution = CosimExecution.from_step_size(int(round(step * 1e9)))
        p = execution.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name=PLANT))
        ref = {v.name.decode(): v.reference for v in execution.slave_variables(p)}["torque"]
        assert execution.real_initial_value(p, ref, torque)
        for k in range(n):
            if not execution.step():
                break
            reached = time[k]
    elif engine == "ecos":
        from ecospy.EcosSimulation import EcosSimulation
        from ecospy.EcosSimulationStructure import EcosSimulationStructure
        from ecospy.lib import EcosLib
        if log_level is not None:
            EcosLib.set_log_level(log_level)
        structure = EcosSimulationStructure()
        structure.add_model(PLANT, str(plant_fmu))
        structure.add_parameter_set("torque", {f"{PLANT}::torque": torque})
        sim = EcosSimulation(structure=structure, step_size=step)
        sim.init(parameter_set="torque")
        # ecos goes on calling fmi2DoStep after a refused step (it does not read the status):
        # the run has ended where the plant's state stopped moving.
        theta = sim.get_real(f"{PLANT}::theta")
        for k in range(n):
            t = sim.step()
            moved, theta = sim.get_real(f"{PLANT}::theta") != theta, sim.get_real(f"{PLANT}::theta")
            if not t or abs(t - time[k]) > 1e-9 or not moved:
                break
            reached = time[k]
        sim.terminate()
    elif engine in ("fmpy", "fmu_mt"):
        fmu = plant_fmu
        if engine == "fmu_mt":
            shutil.copy(plant_fmu, work / "FlexibleArm.fmu")
            node = _fmu_mt_node("plant.fmu", step, False)
            node.add_fmu("FlexibleArm.fmu")
            node.add_input("torque", "FlexibleArm.fmu", "torque")
            node.add_output("FlexibleArm.fmu", "theta", "theta")
            node.make_fmu(work)
            fmu = work / "plant.fmu"
        try:
            r = fmpy.simulate_fmu(str(fmu), start_values={"torque": torque}, stop_time=stop, step_size=step,
                                  output_interval=step, output=["theta"])
            reached = float(r["time"][-1])
        except Exception as e:  # fmpy raises on a refused step
            print(f"{engine}: {type(e).__name__}: {e}")
    elif engine == "omsimulator":
        reached = omsimulator_plant(plant_fmu, lambda t: torque, step, stop, work, names=["theta"])["reached"]
    elif engine == "pyfmi":
        from pyfmi import load_fmu
        levels = {} if log_level is None else {"log_level": int(log_level)}
        model = load_fmu(str(plant_fmu), kind="CS", log_file_name=str(work / "pyfmi-log.txt"), **levels)
        model.set("torque", torque)
        options = model.simulate_options()
        options.update({"ncp": n, "result_handling": "memory", "silent_mode": True})
        try:
            res = model.simulate(final_time=stop, options=options)
            reached = float(res["time"][-1])
        except Exception as e:  # PyFMI raises on a refused step
            print(f"pyfmi: {type(e).__name__}: {e}")
            reached = float(model.time)
        kept = [str(line) for line in model.get_log()]
    else:
        raise ValueError(f"no engine {engine!r}")
    return reached, kept


if __name__ == "__main__":
    # python engines.py ENGINE PLANT_FMU TORQUE STEP STOP WORK [LOG_LEVEL]: the run above in a
    # process of its own, so that a test sees what the engine prints.
    import sys
    engine, fmu, torque, step, stop, work = sys.argv[1:7]
    level = sys.argv[7] if len(sys.argv) > 7 else None
    reached, kept = plant_under_constant_torque(engine, fmu, float(torque), float(step), float(stop), work, level)
    for line in kept:
        print("KEPT", line)
    print("REACHED", reached, flush=True)
