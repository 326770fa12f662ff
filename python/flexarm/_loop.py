"""The closed loop of a plant FMU and a controller FMU, connected by name.

Both FMUs run inside one fmpy container FMU whose native code exchanges the connected values at
every fixed communication step, so short steps cost no Python round trip each; Python only
samples the outputs. One container is built per (plant, controller, step) and process, and kept
for the life of the process."""
import atexit
import ctypes
import difflib
import logging
import math
import numbers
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

from . import _fmus, _native

# The items of the two Integer options (names accepted wherever a value is).
LAWS = {"computed_torque": 1, "composite": 2}
MODELS = {"paper": 1, "full": 2}
_ITEMS = {"law": LAWS, "model": MODELS}

_WORK = None
_LOOPS = {}


_DISCARD = re.compile(r"-> fmi2Discard")
_AT_TIME = re.compile(r"\bat t = ([-+0-9.eE]+)")
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
log = logging.getLogger("flexarm")


class _Failed(Exception):
    def __init__(self, call, status, k, data):
        super().__init__(call)
        self.call, self.status, self.k, self.data = call, status, k, data


class SimulationError(RuntimeError):
    """An FMI call of the loop failed. `status` is the FMI status (2: fmi2Discard, the plant
    stopped because its state ran away or left the model's validity; 3: fmi2Error), `time` the
    last output sample reached (the failed step may lie later in the output interval after it:
    the FMU's reason names the step), `result` the samples up to it (a DataFrame), `call` the
    call that failed, `messages` what the FMUs logged (dicts: time, status, category, message),
    `reason` the FMU's logged reason (its last message of status Warning or worse)."""

    def __init__(self, message, status, time, result, call=None, messages=(), reason=None):
        super().__init__(message)
        self.status, self.time, self.result = status, time, result
        self.call, self.messages, self.reason = call, list(messages), reason


class ValidityError(SimulationError):
    """A run left the model's validity (strict=True): a breach logged with status Warning (a
    soft breach: the FMUs went on) or a step refused with fmi2Discard. `breaches` lists them
    (time, status, category, message); `result` holds the samples (all of them after a soft
    breach, up to the refused step after a hard one)."""

    def __init__(self, message, status, time, result, breaches, call=None):
        super().__init__(message, status, time, result, call=call, messages=breaches,
                         reason=breaches[0]["message"] if breaches else None)
        self.breaches = list(breaches)


def describe_breach(b):
    """One line for a breach record: its time, status and message."""
    when = f"t = {b['time']:g} s" if b.get("time") is not None else "initialization"
    return f"{when} ({b['status']}): {b['message']}"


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
        if any(md.fmiVersion.startswith("3.") for md in mds.values()):
            raise NotImplementedError("fmpy's container FMU sets its components' start values right after instantiation, "
                                      "without Configuration Mode, so it cannot set an FMI 3.0 FMU's structural parameter "
                                      "n_modes: flexarm.loop and closed_loop run FMI 3.0 FMUs in the loop of flexarm.fmi3")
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
        self._defaults = None  # the parameters' start values as a run's attrs report them
        self._raw_functions = None
        self._live = False

    # How the outputs are sampled: "native" (the C loop of _sampler.c, if it can be had) or
    # "python" (a ctypes call per sample); both make the same calls and give the same samples.
    sampling = "native"

    def slave(self):
        """The container's library, loaded once (each run instantiates a fresh instance or resets it)."""
        if self._slave is None:
            self._slave = FMU2Slave(guid=self.guid, unzipDirectory=str(self.directory), modelIdentifier="container_fmu",
                                    instanceName="flexarm")
            self._messages = []
            self._progress = ctypes.c_long(0)
            self._interval = 0.0
            self._phase = "setup"
            loop = self

            def logger(env, name, status, category, message):
                # Every message of either FMU (the container passes them on with their status).
                text = message.decode(errors="replace") if message else ""
                t = None
                if loop._phase == "step":
                    t = loop._progress.value * loop._interval
                    m = _AT_TIME.search(text)
                    if m:
                        try:
                            t = float(m.group(1))
                        except ValueError:
                            pass
                elif loop._phase == "initialization":
                    t = 0.0
                loop._messages.append({"time": t, "status": STATUS_NAMES[status] if 0 <= status < 6 else str(status),
                                       "level": int(status), "category": category.decode(errors="replace") if category else "",
                                       "message": text, "phase": loop._phase})

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = callbacks  # kept alive as long as the library may call it
        return self._slave

    def _instantiate(self, logging_on):
        self.slave().instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def _execute(self, reals, ints, n, interval, vrs, logging_on=False):
        """One run of the container; raises _Failed. The FMUs' messages are collected in
        self._messages; with logging_on, the container logs every call of its FMUs too."""
        data = np.full((n + 1, len(vrs)), np.nan)
        slave = self.slave()
        self._messages.clear()
        self._phase, self._interval = "setup", interval
        fresh = True
        if self._live:
            self._live = False
            if not logging_on and self.reuse:
                # fmi2Reset returns the container and both FMUs to their state after instantiation
                # (every start value), at a twentieth of the cost of a new instance.
                try:
                    slave.reset()
                    fresh = False
                except FMICallException:
                    slave.fmi2FreeInstance(slave.component)
            else:
                slave.fmi2FreeInstance(slave.component)
        if fresh:
            self._instantiate(logging_on)
        k, call = 0, "fmi2SetupExperiment"
        calculated = {}
        try:
            slave.setupExperiment(startTime=0.0)
            for vr, v, name in reals:
                call = f"fmi2SetReal({name} = {v!r})"
                slave.setReal([vr], [v])
            for vr, v, name in ints:
                call = f"fmi2Set{'Boolean' if isinstance(v, bool) else 'Integer'}({name} = {v!r})"
                if isinstance(v, bool):
                    slave.setBoolean([vr], [v])
                else:
                    slave.setInteger([vr], [v])
            self._phase = "initialization"
            call = "fmi2EnterInitializationMode"
            slave.enterInitializationMode()
            call = "fmi2ExitInitializationMode"
            slave.exitInitializationMode()
            calc = [c for c in self.calculated.values() if c.type == "Real"]
            calculated = dict(zip([c.name for c in calc], slave.getReal([c.vr for c in calc]))) if calc else {}
            data[0] = slave.getReal(vrs)
            self._phase = "step"
            call = "fmi2DoStep"
            component = slave.component
            refs = (ctypes.c_uint * len(vrs))(*vrs)
            native = _native.sampler() if self.sampling == "native" else None
            if native is not None:
                failed = ctypes.c_int(0)
                do_step, get_real = self._raw_addresses()
                status = native(do_step, get_real, component, interval, n, refs, len(vrs),
                                data.ctypes.data, ctypes.byref(self._progress), ctypes.byref(failed))
                k = self._progress.value
                if status > 1:
                    call = "fmi2DoStep" if failed.value == 0 else "fmi2GetReal"
                    raise FMICallException(call, status)
            else:
                # ctypes calls of the container's C functions (fmpy's wrappers cost a few
                # microseconds a call more).
                do_step, get_real = self._raw()
                values = (ctypes.c_double * len(vrs))()
                view = np.frombuffer(values, dtype=np.float64)
                for k in range(n):
                    self._progress.value = k
                    status = do_step(component, k * interval, interval, 1)
                    if status > 1:
                        raise FMICallException("fmi2DoStep", status)
                    status = get_real(component, refs, len(vrs), values)
                    if status > 1:
                        call = "fmi2GetReal"
                        raise FMICallException("fmi2GetReal", status)
                    data[k + 1] = view
                k = n
            self._phase = "terminate"
            call = "fmi2Terminate"
            slave.terminate()
        except FMICallException as e:
            slave.fmi2FreeInstance(slave.component)
            raise _Failed(call, getattr(e, "status", 3), k, data) from e
        finally:
            self._phase = "setup"
        if self.reuse and not logging_on:
            self._live = True  # kept for the next run (reset, not instantiated anew)
        else:
            slave.fmi2FreeInstance(slave.component)
        return data, calculated

    def _raw(self):
        if getattr(self, "_raw_functions", None) is None:
            do_step_address, get_real_address = self._raw_addresses()
            do_step = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)(
                do_step_address)
            get_real = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                                        ctypes.POINTER(ctypes.c_double))(get_real_address)
            self._raw_functions = (do_step, get_real)
        return self._raw_functions

    def _raw_addresses(self):
        dll = self.slave().dll
        return tuple(ctypes.cast(getattr(dll, name), ctypes.c_void_p).value for name in ("fmi2DoStep", "fmi2GetReal"))

    def value(self, name, value):
        """The value to set for parameter `name`, checked: a finite number for a Real; an integer
        or, for law and model, an item name for an Integer; True/False (also 0/1 and "true"/"false")
        for a Boolean. Raises ValueError with one sentence naming the rule otherwise."""
        e = self.parameters[name]
        base = name.split(".", 1)[-1]
        if e.type == "Boolean":
            if isinstance(value, str) and value.strip().lower() in ("true", "false"):
                return value.strip().lower() == "true"
            if isinstance(value, (bool, np.bool_)) or (isinstance(value, numbers.Integral) and value in (0, 1)):
                return bool(value)
            raise ValueError(f"{name} is a Boolean parameter: give True or False (or \"true\"/\"false\"), "
                             f"got {value!r}")
        if e.type == "Integer":
            items = _ITEMS.get(base)
            if isinstance(value, str):
                if items and value in items:
                    return items[value]
                if items:
                    choices = ", ".join(f"{k!r} ({v})" for k, v in items.items())
                    raise ValueError(f"{name} = {value!r} is not one of its items: {choices}")
                raise ValueError(f"{name} is an Integer parameter: give a whole number, got {value!r}")
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
                    or float(value) != int(value):
                raise ValueError(f"{name} is an Integer parameter: give a whole number"
                                 + (f" or one of {sorted(items)}" if items else "") + f", got {value!r}")
            return int(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{name} is a Real parameter: give a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r}: a parameter's value must be a finite number")
        return value

    def _check_names(self, given, known, what):
        unknown = [n for n in given if n not in known]
        if unknown:
            hints = []
            for n in unknown:
                close = difflib.get_close_matches(str(n), list(known), n=1, cutoff=0.6)
                hints.append(f"{n!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
            raise ValueError(f"unknown {what} {', '.join(hints)}: the loop's {what} are listed in "
                             f"flexarm.loop(plant, controller, step).{'parameters' if what == 'parameters' else 'outputs'}")

    def _sampling(self, stop, output_interval):
        """(interval, number of samples) for a run to `stop`, checked."""
        stop = _positive("stop", stop)
        if output_interval is None:
            # The multiple of the step nearest 0.2 ms that divides the horizon.
            steps = round(stop / self.step)
            if steps < 1 or abs(steps * self.step - stop) > 1e-9 * stop:
                raise ValueError(f"stop = {stop:g} s is not a whole number of steps of {self.step:g} s: give a stop "
                                 "that is (or step='auto', which picks a step that divides it)")
            k = max(1, min(steps, round(2e-4 / self.step)))
            while steps % k:
                k -= 1
            interval = self.step * k
        else:
            interval = _positive("output_interval", output_interval)
        per = interval / self.step
        if abs(per - round(per)) > 1e-9 * per or round(per) < 1:
            raise ValueError(f"output_interval = {interval:g} s is not a whole number of steps of {self.step:g} s")
        n = round(stop / interval)
        if n < 1 or abs(n * interval - stop) > 1e-9 * stop:
            raise ValueError(f"stop = {stop:g} s is not a whole number of output intervals of {interval:g} s")
        return stop, interval, n

    def run(self, parameters=None, stop=5.0, output_interval=None, outputs=None, strict=False, echo=True):
        """The run of closed_loop() on this container (see there)."""
        return self.samples(parameters, stop, output_interval, outputs, strict, echo).frame()

    def samples(self, parameters=None, stop=5.0, output_interval=None, outputs=None, strict=False, echo=True):
        """run() without its DataFrame: the same samples as Samples (what a sweep's metrics read)."""
        parameters = dict(parameters or {})
        self._check_names(parameters, self.parameters, "parameters")
        values = {n: self.value(n, v) for n, v in parameters.items()}
        # A name shared by both FMUs is set before its qualified forms, so plant.X / controller.X win.
        order = sorted(values, key=lambda n: "." in n)
        stop, interval, n = self._sampling(stop, output_interval)
        names = list(self.outputs) if outputs is None else list(outputs)
        self._check_names(names, self.outputs, "outputs")
        vrs = [self.outputs[o].vr for o in names]
        reals = [(self.parameters[n].vr, values[n], n) for n in order if self.parameters[n].type == "Real"]
        # Booleans travel with the Integers (the setter tells them apart by their Python type).
        ints = [(self.parameters[n].vr, values[n], n) for n in order if self.parameters[n].type in ("Integer", "Boolean")]
        times = np.arange(n + 1) * interval
        try:
            data, calculated = self._execute(reals, ints, n, interval, vrs)
        except _Failed as failed:
            messages = list(self._messages)
            status = failed.status
            if failed.call == "fmi2DoStep":
                # The container reports a component's fmi2Discard as fmi2Error. A message the FMU
                # logged with status Discard says so; else the container's log of the FMUs' calls
                # (logging on) tells them apart: the same inputs fail the same way.
                if any(m["level"] == 2 for m in messages):
                    status = 2
                else:
                    try:
                        self._execute(reals, ints, n, interval, vrs, logging_on=True)
                    except _Failed:
                        pass
                    if any(_DISCARD.search(m["message"]) for m in self._messages):
                        status = 2
            raise_failure(failed, status, messages, names, times, interval, strict, "fmi2")
        return finish(self, data, names, times, values, order, calculated, list(self._messages), stop, interval, strict,
                      echo)


def raise_failure(failed, status, messages, names, times, interval, strict, standard):
    """Raises the SimulationError (ValidityError for a refused step with strict) of a failed run
    of a loop, with the samples up to the failure and the FMUs' logged reason."""
    reasons = [m for m in messages if m["level"] >= 1 and m["phase"] != "terminate"]
    worst = [m for m in reasons if m["level"] >= 2] or reasons
    reason = worst[-1]["message"] if worst else None
    frame = pd.DataFrame(failed.data[:failed.k + 1], columns=names)
    frame.insert(0, "time", times[:failed.k + 1])
    when = failed.k * interval
    text = f"{failed.call} failed" + (f" after the sample at t = {when:g} s" if failed.call.startswith(f"{standard}DoStep") else "")
    text += f" ({f'{standard}Discard' if status == 2 else STATUS_NAMES[min(status, 5)]})"
    text += f": {reason}" if reason else ": the FMUs logged no reason"
    breaches = [m for m in messages if m["level"] >= 1 and m["phase"] in ("initialization", "step")]
    if status == 2 and strict:
        raise ValidityError(text, status, when, frame, breaches, call=failed.call) from None
    raise SimulationError(text, status, when, frame, call=failed.call, messages=messages, reason=reason) from None


def finish(lp, data, names, times, values, order, calculated, messages, stop, interval, strict, echo, **attrs):
    """The Samples of a completed run of the loop `lp`, with the attrs of closed_loop's DataFrame;
    logs and, with strict, raises the breaches."""
    defaults = getattr(lp, "_defaults", None)
    if defaults is None:
        defaults = lp._defaults = {n: _number(lp.parameters[n].start) for n in lp.parameters}
    settings = dict(defaults)
    settings.update(values)
    for n in order:
        if "." not in n:
            for r, _ in lp.parameters[n].targets:
                if f"{r}.{n}" in settings:
                    settings[f"{r}.{n}"] = values[n]
    breaches = [m for m in messages if m["level"] >= 1 and m["phase"] in ("initialization", "step")]
    run = Samples(times, data, names, dict(parameters=settings, given=values, calculated=calculated, step=lp.step,
                                           stop=float(stop), output_interval=interval, plant=lp.plant,
                                           controller=lp.controller, breaches=breaches, messages=messages, **attrs))
    if echo:
        for b in breaches:
            log.warning("flexarm: %s", describe_breach(b))
    if strict and breaches:
        more = f" (and {len(breaches) - 1} more)" if len(breaches) > 1 else ""
        raise ValidityError(f"the run left the model's validity at {describe_breach(breaches[0])}{more}",
                            1, breaches[0]["time"], run.frame(), breaches)
    return run


class Samples:
    """A run's samples as numpy arrays, `time` first, with the attrs its DataFrame carries:
    metrics() and verdict() read these as they read the DataFrame (frame() builds it)."""

    def __init__(self, times, data, names, attrs):
        self.times, self.data, self.names, self.attrs = times, data, list(names), attrs
        self.columns = ["time"] + self.names
        self.arrays = {"time": times, **{name: data[:, i] for i, name in enumerate(self.names)}}

    def __contains__(self, name):
        return name in self.arrays

    def frame(self):
        frame = pd.DataFrame(self.data, columns=self.names)
        frame.insert(0, "time", self.times)
        frame.attrs.update(self.attrs)
        return frame


def _positive(what, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{what} must be a number of seconds, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{what} must be a finite time > 0 s, got {value!r}")
    return value


def _number(text):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return text
    return int(value) if value.is_integer() and "." not in str(text) and "e" not in str(text).lower() else value


_key = _fmus._file_key


def loop(plant=None, controller=None, step=1e-3, n_modes=None):
    """The Loop of these FMUs at this step, built once per process. FMI 3.0 FMUs get the loop of
    flexarm.fmi3 with `n_modes` modes (None: 2); an FMI 2.0 FMU has its number of modes fixed,
    which `n_modes`, if given, must equal."""
    plant = plant or _fmus.plant_fmu()
    controller = controller or _fmus.controller_fmu()
    step = _positive("step", step)
    try:
        key = (_key(plant), _key(controller), step)
    except FileNotFoundError as e:
        raise FileNotFoundError(f"FMU {e.filename} does not exist") from None
    from . import _fmi3
    if _fmi3.is_fmi3(plant) or _fmi3.is_fmi3(controller):
        return _fmi3.loop(plant, controller, step, n_modes)
    if n_modes is not None:
        _fmi3.check_fixed_modes(plant, n_modes)
    if key not in _LOOPS:
        _LOOPS[key] = Loop(plant, controller, step)
    return _LOOPS[key]


# closed_loop(step="auto") runs at this fraction of flexarm.max_stable_step, and never above
# AUTO_STEP_MAX (the default step).
AUTO_FRACTION = 1 / 3
AUTO_STEP_MAX = 1e-3


def auto_step(parameters=None, plant=None, controller=None, stop=5.0, output_interval=None, n_modes=None):
    """The step closed_loop(step="auto") takes: the largest that divides `output_interval` (or
    `stop`) and is at most AUTO_FRACTION x max_stable_step and AUTO_STEP_MAX."""
    from .stability import max_stable_step
    bound = max_stable_step(parameters, plant=plant, controller=controller, n_modes=n_modes)
    if bound <= 0:
        raise ValueError("step='auto': the sampled loop of these parameters is unstable at every step down to "
                         "1e-8 s (flexarm.max_stable_step is 0): the design cannot hold this arm")
    target = min(AUTO_FRACTION * bound, AUTO_STEP_MAX)
    span = _positive("output_interval" if output_interval is not None else "stop",
                     output_interval if output_interval is not None else stop)
    return span / math.ceil(span / target * (1 - 1e-12))


def closed_loop(plant=None, controller=None, parameters=None, step=1e-3, stop=5.0, output_interval=None, outputs=None,
                strict=False, n_modes=None):
    """Runs plant and controller in closed loop at the fixed communication step `step` from 0 to
    `stop` and returns the sampled outputs as a pandas DataFrame (column `time` first).

    plant, controller: FMU paths (default: the packaged FlexibleArm.fmu and ArmController.fmu).
    Any controller whose inputs carry the names of plant outputs (any subset) and whose output
    carries the name of the plant's input connects; its other inputs keep their start values
    unless given in `parameters`.
    parameters: {name: value} for any parameter of either FMU. A name both declare (the arm's
    J_h, m_payload, ...) is set on both; `plant.J_h` or `controller.J_h` sets one only. `law` and
    `model` also take their item names ("computed_torque", "composite"; "paper", "full");
    Booleans take True/False or "true"/"false".
    step: the communication step [s], or "auto": AUTO_FRACTION (a third) of the largest stable
    step of this arm's sampled loop (flexarm.max_stable_step), at most AUTO_STEP_MAX (1 ms), made
    to divide the output interval (or stop).
    output_interval: sampling of the outputs, a multiple of `step` (default: the multiple of
    step nearest 0.2 ms that divides `stop`, at least step). outputs: names to sample (default: all).
    strict: raise flexarm.ValidityError when the FMUs report a validity breach (a logged
    Warning, or a step refused with fmi2Discard) instead of returning the run.

    The DataFrame's attrs hold the parameters in effect, the calculated parameters (the
    controller's gains), step, stop, output_interval, the FMUs' paths and `breaches`: the
    validity breaches the FMUs logged (time, status, category, message; also logged to the
    Python logger "flexarm").
    n_modes: the number of modes of FMI 3.0 FMUs (fmus/fmi3/, 1 to 8, default 2; the result's
    attrs then hold n_modes and fmi_version "3.0"); for FMI 2.0 FMUs, if given, it must be the
    FMU's own. Raises SimulationError if an FMI call fails (its message carries
    the call and the FMU's logged reason; `result` holds the samples up to the failure) and
    ValueError, with one sentence naming the rule, for a value the loop cannot take."""
    if isinstance(step, str):
        if step != "auto":
            raise ValueError(f"step must be a number of seconds or 'auto', got {step!r}")
        step = auto_step(parameters, plant, controller, stop=stop, output_interval=output_interval, n_modes=n_modes)
    return loop(plant, controller, step, n_modes).run(parameters, stop=stop, output_interval=output_interval, outputs=outputs,
                                             strict=strict)
