"""The closed loop of a plant FMU and a controller FMU, connected by name.

Both FMUs run inside one fmpy container FMU whose native code exchanges the connected values at
every fixed communication step, so short steps cost no Python round trip each; Python only
samples the outputs. One container is built per (plant, controller, step) and process, and kept
for the life of the process."""
import atexit
import ctypes
import os
import pathlib
import re
import shutil
import tempfile
import zipfile

import attrs
import fmpy
import numpy as np
import pandas as pd
import fmpy.container_fmu
from fmpy.container_fmu import write_configuration
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                        fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)
from fmpy.model_description import (CoSimulation, DefaultExperiment, ModelDescription, ModelVariable,
                                    write_model_description)

from . import _fmus

# The items of the two Integer options (names accepted wherever a value is).
LAWS = {"computed_torque": 1, "composite": 2}
MODELS = {"paper": 1, "full": 2}
_ITEMS = {"law": LAWS, "model": MODELS}

_WORK = None
_LOOPS = {}


_DISCARD = re.compile(r"-> fmi2Discard")


class _Failed(Exception):
    def __init__(self, call, status, k, data):
        super().__init__(call)
        self.call, self.status, self.k, self.data = call, status, k, data


class SimulationError(RuntimeError):
    """An FMI call of the loop failed. `status` is the FMI status (2: fmi2Discard, the plant
    stopped because its state ran away; 3: fmi2Error), `time` the last communication point
    reached, `result` the samples up to it (a DataFrame)."""

    def __init__(self, message, status, time, result):
        super().__init__(message)
        self.status, self.time, self.result = status, time, result


def _work_dir():
    global _WORK
    if _WORK is None or not _WORK.exists():
        _fmus.remove_stale("flexarm-")
        _WORK = pathlib.Path(tempfile.mkdtemp(prefix=f"flexarm-{os.getpid()}-"))
        atexit.register(shutil.rmtree, _WORK, True)
    return _WORK


def _write_container(config, directory):
    """fmpy's create_container_fmu without the zip archive (the loop runs from the folder, and
    zipping was most of the cost of a new communication step) and for this platform only."""
    for component in config.components:
        with zipfile.ZipFile(component.filename) as archive:
            archive.extractall(directory / "resources" / pathlib.Path(component.filename).stem)
    config.modelDescription.coSimulation.modelIdentifier = "container_fmu"
    for i, variable in enumerate(config.modelDescription.modelVariables):
        variable.valueReference = i
    write_model_description(config.modelDescription, directory / "modelDescription.xml")
    write_configuration(config, directory / "resources" / "container.json")
    platform = fmpy.platform_tuple  # e.g. x86_64-linux: the folder of fmpy's container binaries
    binaries = pathlib.Path(fmpy.container_fmu.__file__).parent / "binaries" / platform
    if not binaries.is_dir():
        raise RuntimeError(f"fmpy has no container FMU binary for {platform}")
    target = directory / "binaries" / fmpy.platform
    target.mkdir(parents=True)
    for library in binaries.iterdir():
        shutil.copyfile(library, target / library.name)


def _container_type(variable):
    kinds = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}
    return kinds.get(variable.type)


def _as_float64(variable):
    # fmpy 0.3.32 writes connection types with FMI 2 names ("Real"); its container reads FMI 3 names.
    return attrs.evolve(variable, type="Float64")


@attrs.define
class _Exposed:
    name: str
    type: str  # "Real" or "Integer"
    vr: int
    start: object
    targets: list  # [(role, component variable)]


class Loop:
    """A built container: plant and controller at the fixed communication step `step`.

    `parameters`: every parameter of both FMUs by name (a name the two share sets both; prefix
    `plant.` or `controller.` to set one only) and the controller's unconnected inputs (held at
    the value given, else at their start value). `outputs`: every output and local of the plant,
    and the controller's, by name (`controller.` prefixed where the plant has the same name).
    `calculated`: the calculated parameters of both, read after initialization.

    reuse: keep the container's instance between runs and fmi2Reset it (True), or instantiate
    each run anew (False); both give the same results bit for bit (tests/python/test_flexarm.py)."""

    reuse = True

    def __init__(self, plant, controller, step):
        self.plant, self.controller, self.step = str(plant), str(controller), float(step)
        mds = {"plant": fmpy.read_model_description(self.plant), "controller": fmpy.read_model_description(self.controller)}
        variables = {role: {v.name: v for v in md.modelVariables} for role, md in mds.items()}
        components = {role: Component(name=role, filename=pathlib.Path(path), modelDescription=mds[role])
                      for role, path in (("plant", self.plant), ("controller", self.controller))}
        pv, cv = variables["plant"], variables["controller"]
        # Connections by name: plant outputs -> controller inputs, controller outputs -> plant inputs.
        p_to_c = [n for n, v in cv.items() if v.causality == "input" and n in pv and pv[n].causality == "output"]
        c_to_p = [n for n, v in pv.items() if v.causality == "input" and n in cv and cv[n].causality == "output"]
        if not c_to_p:
            raise ValueError("no controller output has the name of a plant input: nothing drives the plant")
        self.connected = {"plant->controller": p_to_c, "controller->plant": c_to_p}

        exposed = {}  # parameters (and unconnected inputs) first, then outputs and calculated parameters
        settable = {role: [v for v in variables[role].values()
                           if v.causality == "parameter" or (v.causality == "input" and v.name not in
                                                             (p_to_c if role == "controller" else c_to_p))]
                    for role in variables}
        names = list(dict.fromkeys([v.name for v in settable["plant"]] + [v.name for v in settable["controller"]]))
        for name in names:
            owners = [role for role in ("plant", "controller") if any(v.name == name for v in settable[role])]
            kinds = {_container_type(variables[r][name]) for r in owners}
            if len(kinds) != 1:
                raise ValueError(f"{name}: the plant and the controller declare it with different types")
            kind = kinds.pop()
            if kind is None:
                continue
            forms = [(name, owners)] + ([(f"{r}.{name}", [r]) for r in owners] if len(owners) == 2 else [])
            for exposed_name, roles in forms:
                exposed[exposed_name] = _Exposed(exposed_name, kind, 0, variables[roles[0]][name].start,
                                                 [(r, variables[r][name]) for r in roles])
        self.parameters = dict(exposed)
        self.outputs, self.calculated = {}, {}
        for role in ("plant", "controller"):
            for v in variables[role].values():
                kind = _container_type(v)
                if v.causality not in ("output", "local", "calculatedParameter") or kind is None:
                    continue
                name = v.name
                if role == "controller" and name in pv and name not in c_to_p:
                    name = f"controller.{name}"
                if name in exposed:
                    continue
                exposed[name] = _Exposed(name, kind, 0, None, [(role, v)])
                (self.calculated if v.causality == "calculatedParameter" else self.outputs)[name] = exposed[name]

        container_vars = [ModelVariable(type="Real", variability="continuous", causality="independent", name="time")]
        mappings = {}
        for e in exposed.values():
            if e.name in self.outputs:
                mv = ModelVariable(type=e.type, variability="continuous" if e.type == "Real" else "discrete",
                                   causality="output", initial="calculated", name=e.name)
            elif e.name in self.calculated:
                mv = ModelVariable(type=e.type, variability="fixed", causality="calculatedParameter",
                                   initial="calculated", name=e.name)
            else:
                mv = ModelVariable(type=e.type, variability="fixed", causality="parameter", initial="exact",
                                   name=e.name, start=str(e.start))
            container_vars.append(mv)
            mappings[mv] = [(components[r], v) for r, v in e.targets]
        connections = [Connection(components["plant"], [_as_float64(pv[n]) for n in p_to_c],
                                  components["controller"], [_as_float64(cv[n]) for n in p_to_c]),
                       Connection(components["controller"], [_as_float64(cv[n]) for n in c_to_p],
                                  components["plant"], [_as_float64(pv[n]) for n in c_to_p])]
        if not p_to_c:
            connections = connections[1:]
        md = ModelDescription(fmiVersion="2.0", modelName="FlexarmLoop", instantiationToken="",
                              defaultExperiment=DefaultExperiment(stopTime="5", stepSize=repr(self.step)),
                              coSimulation=CoSimulation(fixedInternalStepSize=self.step), modelVariables=container_vars)
        config = Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                               connections=connections, variableMappings=mappings)
        self.directory = pathlib.Path(tempfile.mkdtemp(prefix="loop-", dir=_work_dir()))
        _write_container(config, self.directory)
        # The container reads the value references create_container_fmu assigned (1, 2, ...).
        for mv in container_vars[1:]:
            target = exposed[mv.name]
            target.vr = mv.valueReference
        self.guid = fmpy.read_model_description(str(self.directory / "modelDescription.xml")).guid
        self._slave = None
        self._raw_functions = None
        self._live = False

    def slave(self):
        """The container's library, loaded once (each run instantiates a fresh instance)."""
        if self._slave is None:
            self._slave = FMU2Slave(guid=self.guid, unzipDirectory=str(self.directory), modelIdentifier="container_fmu",
                                    instanceName="flexarm")
        return self._slave

    def _execute(self, reals, ints, n, interval, vrs, messages=None):
        """One run of the container; raises _Failed. With `messages` (a list), the FMUs log and
        their messages of status fmi2Discard or worse are appended to it."""
        data = np.full((n + 1, len(vrs)), np.nan)
        slave = self.slave()
        fresh = True
        if self._live:
            self._live = False
            if messages is None and self.reuse:
                # fmi2Reset returns the container and both FMUs to their state after instantiation
                # (every start value), at a twentieth of the cost of a new instance.
                try:
                    slave.reset()
                    fresh = False
                except FMICallException:
                    slave.fmi2FreeInstance(slave.component)
            else:
                slave.fmi2FreeInstance(slave.component)
        if not fresh:
            pass
        elif messages is None:
            slave.instantiate()
        else:
            def log(env, name, status, category, message):
                if status >= 2:
                    messages.append(message.decode(errors="replace"))
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(log)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            slave.instantiate(callbacks=callbacks, loggingOn=True)
        k, call = 0, "fmi2Instantiate"
        try:
            slave.setupExperiment(startTime=0.0)
            for vr, v in reals:
                slave.setReal([vr], [v])
            for vr, v in ints:
                if isinstance(v, bool):
                    slave.setBoolean([vr], [v])
                else:
                    slave.setInteger([vr], [v])
            call = "initialization"
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            calc = [c for c in self.calculated.values() if c.type == "Real"]
            calculated = dict(zip([c.name for c in calc], slave.getReal([c.vr for c in calc]))) if calc else {}
            data[0] = slave.getReal(vrs)
            call = "fmi2DoStep"
            # The stepping loop calls the container's C functions directly (fmpy's wrappers cost
            # a few microseconds a call, most of a run's time at fine sampling).
            do_step, get_real = self._raw()
            component = slave.component
            refs = (ctypes.c_uint * len(vrs))(*vrs)
            values = (ctypes.c_double * len(vrs))()
            view = np.frombuffer(values, dtype=np.float64)
            for k in range(n):
                status = do_step(component, k * interval, interval, 1)
                if status > 1:
                    raise FMICallException("fmi2DoStep", status)
                status = get_real(component, refs, len(vrs), values)
                if status > 1:
                    raise FMICallException("fmi2GetReal", status)
                data[k + 1] = view
            k = n
            slave.terminate()
        except FMICallException as e:
            slave.fmi2FreeInstance(slave.component)
            raise _Failed(call, getattr(e, "status", 3), k, data) from e
        if self.reuse and messages is None:
            self._live = True  # kept for the next run (reset, not instantiated anew)
        else:
            slave.fmi2FreeInstance(slave.component)
        return data, calculated

    def _raw(self):
        if getattr(self, "_raw_functions", None) is None:
            dll = self.slave().dll
            address = lambda name: ctypes.cast(getattr(dll, name), ctypes.c_void_p).value  # noqa: E731
            do_step = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)(
                address("fmi2DoStep"))
            get_real = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                                        ctypes.POINTER(ctypes.c_double))(address("fmi2GetReal"))
            self._raw_functions = (do_step, get_real)
        return self._raw_functions

    def value(self, name, value):
        """The value to set for parameter `name` (law and model accept their item names)."""
        e = self.parameters[name]
        base = name.split(".", 1)[-1]
        if isinstance(value, str):
            if base not in _ITEMS or value not in _ITEMS[base]:
                raise ValueError(f"{name}: {value!r} is not one of {sorted(_ITEMS.get(base, {}))}")
            value = _ITEMS[base][value]
        if e.type == "Boolean":
            if value not in (True, False, 0, 1):
                raise ValueError(f"{name} is a Boolean parameter, got {value!r}")
            return bool(value)
        if e.type == "Integer":
            if float(value) != int(value):
                raise ValueError(f"{name} is an integer parameter, got {value!r}")
            return int(value)
        return float(value)

    def run(self, parameters=None, stop=5.0, output_interval=None, outputs=None):
        parameters = dict(parameters or {})
        unknown = sorted(set(parameters) - set(self.parameters))
        if unknown:
            raise ValueError(f"unknown parameters {unknown}; the loop's are {sorted(self.parameters)}")
        values = {n: self.value(n, v) for n, v in parameters.items()}
        # A name shared by both FMUs is set before its qualified forms, so plant.X / controller.X win.
        order = sorted(values, key=lambda n: "." in n)
        if output_interval is None:
            # The multiple of the step nearest 0.2 ms that divides the horizon.
            steps = round(stop / self.step)
            if steps < 1 or abs(steps * self.step - stop) > 1e-9 * stop:
                raise ValueError(f"stop {stop:g} is not a multiple of the step {self.step:g}")
            k = max(1, min(steps, round(2e-4 / self.step)))
            while steps % k:
                k -= 1
            interval = self.step * k
        else:
            interval = float(output_interval)
        per = interval / self.step
        if abs(per - round(per)) > 1e-9 * per or round(per) < 1:
            raise ValueError(f"output_interval {interval:g} is not a multiple of the step {self.step:g}")
        n = round(stop / interval)
        if n < 1 or abs(n * interval - stop) > 1e-9 * stop:
            raise ValueError(f"stop {stop:g} is not a multiple of the output interval {interval:g}")
        names = list(self.outputs) if outputs is None else list(outputs)
        missing = [o for o in names if o not in self.outputs]
        if missing:
            raise ValueError(f"unknown outputs {missing}; the loop's are {sorted(self.outputs)}")
        vrs = [self.outputs[o].vr for o in names]
        reals = [(self.parameters[n].vr, values[n]) for n in order if self.parameters[n].type == "Real"]
        # Booleans travel with the Integers (the setter tells them apart by their Python type).
        ints = [(self.parameters[n].vr, values[n]) for n in order if self.parameters[n].type in ("Integer", "Boolean")]
        times = np.arange(n + 1) * interval
        try:
            data, calculated = self._execute(reals, ints, n, interval, vrs)
        except _Failed as failed:
            # The container reports a component's fmi2Discard as fmi2Error. Run again (the same
            # inputs fail the same way) with logging on to learn which FMU said what.
            try:
                self._execute(reals, ints, n, interval, vrs, messages := [])
            except _Failed:
                pass
            discard = [m for m in messages if _DISCARD.search(m)]
            status = 2 if discard else failed.status
            detail = [m for m in messages if not _DISCARD.search(m)][-1:] + discard[-1:]
            frame = pd.DataFrame(failed.data[:failed.k + 1], columns=names)
            frame.insert(0, "time", times[:failed.k + 1])
            raise SimulationError(f"{failed.call} failed at t = {failed.k * interval:g} s"
                                  + (": " + "; ".join(detail) if detail else ""), status, failed.k * interval, frame)
        frame = pd.DataFrame(data, columns=names)
        frame.insert(0, "time", times)
        settings = {n: _number(self.parameters[n].start) for n in self.parameters}
        settings.update(values)
        for n in order:
            if "." not in n:
                for r, _ in self.parameters[n].targets:
                    if f"{r}.{n}" in settings:
                        settings[f"{r}.{n}"] = values[n]
        frame.attrs.update(parameters=settings, calculated=calculated, step=self.step, stop=float(stop),
                           output_interval=interval)
        return frame


def _number(text):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return text
    return int(value) if value.is_integer() and "." not in str(text) and "e" not in str(text).lower() else value


def _key(path):
    p = pathlib.Path(path).resolve()
    s = p.stat()
    return str(p), s.st_mtime_ns, s.st_size


def loop(plant=None, controller=None, step=1e-3):
    """The Loop of these FMUs at this step, built once per process."""
    plant = plant or _fmus.plant_fmu()
    controller = controller or _fmus.controller_fmu()
    key = (_key(plant), _key(controller), float(step))
    if key not in _LOOPS:
        _LOOPS[key] = Loop(plant, controller, step)
    return _LOOPS[key]


def closed_loop(plant=None, controller=None, parameters=None, step=1e-3, stop=5.0, output_interval=None, outputs=None):
    """Runs plant and controller in closed loop at the fixed communication step `step` from 0 to
    `stop` and returns the sampled outputs as a pandas DataFrame (column `time` first).

    plant, controller: FMU paths (default: the packaged FlexibleArm.fmu and ArmController.fmu).
    Any controller whose inputs carry the names of plant outputs (any subset) and whose output
    carries the name of the plant's input connects; its other inputs keep their start values
    unless given in `parameters`.
    parameters: {name: value} for any parameter of either FMU. A name both declare (the arm's
    J_h, m_payload, ...) is set on both; `plant.J_h` or `controller.J_h` sets one only. `law` and
    `model` also take their item names ("computed_torque", "composite"; "paper", "full").
    output_interval: sampling of the outputs, a multiple of `step` (default: the multiple of
    step nearest 0.2 ms that divides `stop`, at least step). outputs: names to sample (default: all).

    The DataFrame's attrs hold the parameters in effect, the calculated parameters (the
    controller's gains), step, stop and output_interval. Raises SimulationError if an FMI call
    fails (its `result` holds the samples up to the failure)."""
    return loop(plant, controller, step).run(parameters, stop=stop, output_interval=output_interval, outputs=outputs)
