"""The closed loop, the sampled loop's stability and the linearization on the FMI 3.0 FMUs
(fmus/fmi3/), for any number of modes.

fmpy's container FMU, which runs the FMI 2.0 loop in native code, cannot run these FMUs for
another n_modes than the description's start value: it instantiates its components and sets
their parameters without entering Configuration Mode, so the structural parameter n_modes
cannot be set through it. The FMI 3.0 loop therefore runs here, over two fmpy FMI 3.0
Co-Simulation instances, making the calls the container makes for the FMI 2.0 FMUs in the same
order: after initialization and after every fixed step of both FMUs (the plant first), the
plant's measured outputs go to the controller and its torque to the plant. The steps run in
native code (_loop3.c, compiled on first use), else in Python with the same calls; both give the
FMI 2.0 loop's samples bit for bit (tests/python/test_fmi3.py).

Every per-mode array appears element by element under the FMI 2.0 names (`delta[1]`, `a[2]`,
`omega_clamped[1]`, ...), so results, parameters and metrics read the same for both standards."""
import ctypes
import re
import zipfile

import attrs
import fmpy
import numpy as np
from fmpy.fmi3 import FMU3Model, FMU3Slave

from . import _fmus, _loop

STRUCTURAL = "n_modes"
_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
_SIZED = {}
_DEFAULTS = {}
_LOOPS = {}


def is_fmi3(path):
    """Whether the FMU at `path` is an FMI 3.0 FMU."""
    return _fmus.model_description(path).fmiVersion.startswith("3.")


def modes_range(path):
    """(min, max, start) of the structural parameter n_modes, from the XML (fmpy 0.3 does not
    read min and max of a UInt64)."""
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode()
    m = re.search(r'<UInt64 name="n_modes"[^>]*>', xml)
    if m is None:
        raise ValueError(f"{path} declares no structural parameter n_modes")
    element = m.group(0)
    return tuple(int(re.search(f'{key}="([0-9]+)"', element).group(1)) for key in ("min", "max", "start"))


def resolve_modes(path, n_modes):
    """n_modes checked against the FMU's range (None: its start value)."""
    lo, hi, start = modes_range(path)
    if n_modes is None:
        return start
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or not lo <= n_modes <= hi:
        raise ValueError(f"n_modes = {n_modes!r} is outside {lo}..{hi}: the FMU's arrays have 1 to 8 elements")
    return int(n_modes)


def sized_description(path, n_modes):
    """fmpy's model description of the FMI 3.0 FMU with every array sized for n_modes (read once
    per file version, n_modes and process; fmpy sizes arrays from the XML's start value only)."""
    key = (_fmus._file_key(path), n_modes)
    if key not in _SIZED:
        md = fmpy.read_model_description(str(path))
        for v in md.modelVariables:
            if v.name == STRUCTURAL:
                v.start = str(n_modes)
            elif v.dimensions:
                v.shape = (n_modes,)
        md.numberOfContinuousStates = sum(int(np.prod(u.variable.shape or (1,))) for u in md.derivatives)
        _SIZED[key] = md
    return _SIZED[key]


@attrs.define
class Element:
    """One value of an FMI 3.0 variable: a scalar (index None) or one element of an array."""
    name: str  # FMI 2.0 style: "theta", "delta[2]"
    variable: object  # fmpy's ModelVariable
    index: object  # 0-based element, or None for a scalar
    causality: str
    type: str  # "Real", "Integer", "Boolean"

    @property
    def valueReference(self):
        return self.variable.valueReference

    @property
    def start(self):
        """The description's start value of a scalar (arrays: flexarm.fmi3's defaults)."""
        return self.variable.start if self.index is None else None


def element_name(array, j):
    """The FMI 2.0 name of element j (0-based) of an array: delta[2], der(delta[2])."""
    m = re.fullmatch(r"der\((.+)\)", array)
    return f"der({m.group(1)}[{j + 1}])" if m else f"{array}[{j + 1}]"


def elements(md):
    """{element name: Element} of a sized description, in the description's order."""
    out = {}
    for v in md.modelVariables:
        kind = _TYPES.get(v.type)
        if kind is None:
            continue
        if v.shape:
            for j in range(int(np.prod(v.shape))):
                name = element_name(v.name, j)
                out[name] = Element(name, v, j, v.causality, kind)
        else:
            out[v.name] = Element(v.name, v, None, v.causality, kind)
    return out


def _size(variable):
    return int(np.prod(variable.shape)) if variable.shape else 1


class Messages:
    """The FMU's log messages, as the FMI 2.0 loop records them (time, status, level, category,
    message, phase)."""

    def __init__(self):
        self.records, self.phase, self.time = [], "setup", None
        self.clock = None  # a ctypes.c_double the native loop keeps at the time of its step

    def callback(self):
        """The logMessage function (fmpy wraps it in fmi3LogMessageCallback itself)."""
        def log(env, status, category, message):
            text = message.decode(errors="replace") if message else ""
            when = self.clock.value if self.clock is not None else self.time
            m = _loop._AT_TIME.search(text) if self.phase == "step" else None
            if m:
                try:
                    when = float(m.group(1))
                except ValueError:
                    pass
            self.records.append({"time": when, "status": _loop.STATUS_NAMES[status] if 0 <= status < 6 else str(status),
                                 "level": int(status), "category": category.decode(errors="replace") if category else "",
                                 "message": text, "phase": self.phase})
        return log


class Configured:
    """One instance of an FMI 3.0 FMU with n_modes set in Configuration Mode: the library is
    loaded once (`library`), each run instantiates anew (`start`) and frees the instance (`free`)."""

    def __init__(self, path, n_modes, interface="CoSimulation", name="flexarm"):
        self.path, self.n_modes = str(path), n_modes
        self.md = sized_description(path, n_modes)
        self.elements = elements(self.md)
        self.by_name = {v.name: v for v in self.md.modelVariables}
        me = interface == "ModelExchange"
        kind = self.md.modelExchange if me else self.md.coSimulation
        if kind is None:
            raise NotImplementedError(f"{path} has no {interface} interface")
        cls = FMU3Model if me else FMU3Slave
        self.library = cls(guid=self.md.guid, unzipDirectory=_fmus.extracted(path), modelIdentifier=kind.modelIdentifier,
                           instanceName=name)
        self.messages = Messages()
        self._log = self.messages.callback()
        self.live = False

    def start(self):
        """Instantiates (logging on: the FMUs log nothing otherwise, warnings included) and sets
        n_modes in Configuration Mode."""
        self.messages.records.clear()
        self.messages.phase, self.messages.time = "setup", None
        lib = self.library
        lib.instantiate(loggingOn=True, logMessage=self._log)
        self.live = True
        # Every category but the trace of each call (logCalls), which would cost a callback per call.
        lib.setDebugLogging(False, ["logCalls"])
        lib.enterConfigurationMode()
        lib.setUInt64([self.by_name[STRUCTURAL].valueReference], [self.n_modes])
        lib.exitConfigurationMode()

    def set(self, values):
        """Sets parameters or inputs {element name: value} before initialization: an array's
        elements go in one call, its other elements at their start values for n_modes."""
        lib = self.library
        arrays = {}
        for name, value in values.items():
            e = self.elements[name]
            if e.index is None:
                call = {"Real": lib.setFloat64, "Integer": lib.setInt32, "Boolean": lib.setBoolean}[e.type]
                call([e.valueReference], [value])
            else:
                arrays.setdefault(e.variable.name, {})[e.index] = value
        for array, given in arrays.items():
            v = self.by_name[array]
            current = list(defaults(self.path, self.n_modes)[array])
            for j, value in given.items():
                current[j] = value
            {"Float64": lib.setFloat64, "Int32": lib.setInt32, "Boolean": lib.setBoolean}[v.type]([v.valueReference], current)

    def free(self):
        if self.live:
            self.live = False
            self.library.fmi3FreeInstance(self.library.component)


def defaults(path, n_modes):
    """{array name: its start values for n_modes} of every array parameter of the FMU: the FMU
    gives them after Configuration Mode (`a` from the clamped-free roots of that N, ...)."""
    key = (_fmus._file_key(path), n_modes)
    if key not in _DEFAULTS:
        inst = Configured(path, n_modes, name="defaults")
        inst.start()
        try:
            inst.library.enterInitializationMode()
            out = {}
            for v in inst.md.modelVariables:
                if v.shape and v.causality == "parameter" and v.type in ("Float64", "Int32", "Boolean"):
                    get = {"Float64": inst.library.getFloat64, "Int32": inst.library.getInt32,
                           "Boolean": inst.library.getBoolean}[v.type]
                    out[v.name] = get([v.valueReference], _size(v))
            _DEFAULTS[key] = out
        finally:
            inst.free()
    return _DEFAULTS[key]


def _start_of(element, path, n_modes):
    if element.index is not None and element.causality == "parameter":
        return defaults(path, n_modes)[element.variable.name][element.index]
    return element.variable.start


class Loop3:
    """The closed loop of an FMI 3.0 plant and controller at the fixed communication step `step`
    with `n_modes` modes: the interface of flexarm.Loop (parameters, outputs, calculated,
    connected, run) over element names."""

    def __init__(self, plant, controller, step, n_modes):
        self.plant, self.controller, self.step = str(plant), str(controller), float(step)
        for role, path in (("plant", self.plant), ("controller", self.controller)):
            if not is_fmi3(path):
                raise ValueError(f"{path} is an FMI {_fmus.model_description(path).fmiVersion} FMU: the {role} of an "
                                 "FMI 3.0 loop must be an FMI 3.0 FMU too")
        self.n_modes = resolve_modes(self.plant, n_modes)
        resolve_modes(self.controller, self.n_modes)
        self.instances = {role: Configured(path, self.n_modes, name=role)
                          for role, path in (("plant", self.plant), ("controller", self.controller))}
        pe, ce = self.instances["plant"].elements, self.instances["controller"].elements
        pv = self.instances["plant"].by_name
        cv = self.instances["controller"].by_name
        p_to_c = [n for n, v in cv.items() if v.causality == "input" and n in pv and pv[n].causality == "output"]
        c_to_p = [n for n, v in pv.items() if v.causality == "input" and n in cv and cv[n].causality == "output"]
        if not c_to_p:
            raise ValueError("no controller output has the name of a plant input: nothing drives the plant")
        self.connected = {"plant->controller": [e for e in pe if pe[e].variable.name in p_to_c],
                          "controller->plant": [e for e in pe if pe[e].variable.name in c_to_p]}
        self._links = [(self.instances["plant"], [pv[n] for n in p_to_c], self.instances["controller"], [cv[n] for n in p_to_c]),
                       (self.instances["controller"], [cv[n] for n in c_to_p], self.instances["plant"], [pv[n] for n in c_to_p])]
        if not p_to_c:
            self._links = self._links[1:]
        connected_inputs = {"plant": set(c_to_p), "controller": set(p_to_c)}
        roles = {"plant": pe, "controller": ce}
        settable = {role: [e for e in els.values()
                           if e.causality == "parameter" or (e.causality == "input" and e.variable.name not in connected_inputs[role])]
                    for role, els in roles.items()}
        names = list(dict.fromkeys([e.name for e in settable["plant"]] + [e.name for e in settable["controller"]]))
        self.parameters = {}
        paths = {"plant": self.plant, "controller": self.controller}
        for name in names:
            owners = [r for r in ("plant", "controller") if any(e.name == name for e in settable[r])]
            kinds = {roles[r][name].type for r in owners}
            if len(kinds) != 1:
                raise ValueError(f"{name}: the plant and the controller declare it with different types")
            kind = kinds.pop()
            forms = [(name, owners)] + ([(f"{r}.{name}", [r]) for r in owners] if len(owners) == 2 else [])
            for exposed, rs in forms:
                self.parameters[exposed] = _loop._Exposed(exposed, kind, 0, _start_of(roles[rs[0]][name], paths[rs[0]], self.n_modes),
                                                          [(r, roles[r][name]) for r in rs])
        self.outputs, self.calculated = {}, {}
        for role in ("plant", "controller"):
            for e in roles[role].values():
                if e.causality not in ("output", "local", "calculatedParameter") or e.type != "Real":
                    continue
                name = e.name
                if role == "controller" and name in pe and e.variable.name not in c_to_p:
                    name = f"controller.{name}"
                if name in self.parameters:
                    continue
                exposed = _loop._Exposed(name, e.type, 0, None, [(role, e)])
                (self.calculated if e.causality == "calculatedParameter" else self.outputs)[name] = exposed

    # Checks and sampling as the FMI 2.0 loop does them.
    value = _loop.Loop.value
    _check_names = _loop.Loop._check_names
    _sampling = _loop.Loop._sampling

    def _read(self, exposed_names, table):
        """(getter per role, column order): reads every named element with one fmi3GetFloat64
        call per FMU, the arrays whole."""
        plan = {}
        for i, name in enumerate(exposed_names):
            role, e = table[name].targets[0]
            plan.setdefault(role, []).append((i, e))
        readers = []
        for role, items in plan.items():
            inst = self.instances[role]
            variables = list(dict.fromkeys(e.variable.name for _, e in items))
            offsets, total = {}, 0
            for name in variables:
                offsets[name] = total
                total += _size(inst.by_name[name])
            vrs = (ctypes.c_uint * len(variables))(*[inst.by_name[n].valueReference for n in variables])
            buffer = (ctypes.c_double * max(total, 1))()
            view = np.frombuffer(buffer, dtype=np.float64)
            columns = np.array([i for i, _ in items])
            picks = np.array([offsets[e.variable.name] + (e.index or 0) for _, e in items])
            readers.append((inst, vrs, len(variables), buffer, total, view, columns, picks))
        return readers

    def _execute(self, values, n, interval, names):
        per = round(interval / self.step)
        data = np.full((n + 1, len(names)), np.nan)
        insts = self.instances
        for inst in insts.values():
            inst.free()
        k, call = 0, "fmi3InstantiateCoSimulation"
        calculated = {}
        try:
            for role in ("plant", "controller"):
                call = f"fmi3InstantiateCoSimulation / Configuration Mode ({role}, n_modes = {self.n_modes})"
                insts[role].start()
            for role in ("plant", "controller"):
                given = {e.name: values[name] for name in values for r, e in self.parameters[name].targets if r == role}
                call = f"setting the {role}'s parameters {sorted(given)}"
                insts[role].set(given)
            for inst in insts.values():
                inst.messages.phase, inst.messages.time = "initialization", 0.0
            for role in ("plant", "controller"):
                call = f"fmi3EnterInitializationMode ({role})"
                insts[role].library.enterInitializationMode(startTime=0.0)
            links = []
            for src, svars, dst, dvars in self._links:
                total = sum(_size(v) for v in svars)
                buffer = (ctypes.c_double * total)()
                links.append((src.library, (ctypes.c_uint * len(svars))(*[v.valueReference for v in svars]), len(svars),
                              dst.library, (ctypes.c_uint * len(dvars))(*[v.valueReference for v in dvars]), len(dvars),
                              buffer, total))
            # The connections' values are passed on in Initialization Mode as well.
            call = "exchanging the connected values in Initialization Mode"
            self._exchange(links)
            for role in ("plant", "controller"):
                call = f"fmi3ExitInitializationMode ({role})"
                insts[role].library.exitInitializationMode()
            calc = list(self.calculated)
            if calc:
                calculated = dict(zip(calc, self._sample(self._read(calc, self.calculated))))
            readers = self._read(names, self.outputs)
            data[0] = self._sample(readers)
            for inst in insts.values():
                inst.messages.phase = "step"
            call = "fmi3DoStep"
            native = _native_loop() if self.sampling == "native" else None
            if native is not None:
                k = self._run_native(native, links, readers, n, per, data)
                return self._terminate(data, calculated)
            steppers = [(insts[r], insts[r].library.dll.fmi3DoStep, insts[r].library.component) for r in ("plant", "controller")]
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
            i = 0
            for k in range(n):
                for _ in range(per):
                    t = i * self.step
                    for inst, _, _ in steppers:
                        inst.messages.time = t
                    for inst, do_step, component in steppers:
                        call = f"fmi3DoStep ({'plant' if inst is insts['plant'] else 'controller'})"
                        status = do_step(component, ctypes.c_double(t), ctypes.c_double(self.step), ctypes.c_bool(True), *refs)
                        if status > 1:
                            raise _loop._Failed(call, status, k, data)
                    call = "exchanging the connected values"
                    self._exchange(links)
                    i += 1
                data[k + 1] = self._sample(readers)
            return self._terminate(data, calculated)
        except _loop._Failed:
            raise
        except Exception as e:
            status = getattr(e, "status", 3)
            raise _loop._Failed(call, status if isinstance(status, int) else 3, k, data) from e
        finally:
            for inst in insts.values():
                inst.messages.clock = None
                inst.free()

    def _terminate(self, data, calculated):
        for inst in self.instances.values():
            inst.messages.phase = "terminate"
        for role in ("plant", "controller"):
            try:
                self.instances[role].library.terminate()
            except Exception as e:
                status = getattr(e, "status", 3)
                raise _loop._Failed(f"fmi3Terminate ({role})", status if isinstance(status, int) else 3, len(data) - 1,
                                    data) from e
        return data, calculated

    # How the steps run: "native" (the C loop of _loop3.c, if it can be had) or "python" (a
    # ctypes call per FMI call); both make the same calls and give the same samples.
    sampling = "native"

    def _run_native(self, native, links, readers, n, per, data):
        """The steps and samples through _loop3.c; returns the number of samples taken or raises
        _Failed as the Python loop does."""
        insts = self.instances
        keep = []

        def address(function):
            return ctypes.cast(function, ctypes.c_void_p).value

        link_array = (_Link * max(len(links), 1))()
        for i, (src, svrs, ns, dst, dvrs, nd, buffer, total) in enumerate(links):
            link_array[i] = _Link(address(src.dll.fmi3GetFloat64), src.component, ctypes.addressof(svrs), ns,
                                  address(dst.dll.fmi3SetFloat64), dst.component, ctypes.addressof(dvrs), nd,
                                  ctypes.addressof(buffer), total)
        reader_array = (_Reader * max(len(readers), 1))()
        for i, (inst, vrs, nvr, buffer, total, view, columns, picks) in enumerate(readers):
            columns, picks = np.ascontiguousarray(columns, dtype=np.int64), np.ascontiguousarray(picks, dtype=np.int64)
            keep += [columns, picks]
            lib = inst.library
            reader_array[i] = _Reader(address(lib.dll.fmi3GetFloat64), lib.component, ctypes.addressof(vrs), nvr,
                                      ctypes.addressof(buffer), total, columns.ctypes.data, picks.ctypes.data,
                                      len(columns))
        progress, now, failed = ctypes.c_long(0), ctypes.c_double(0.0), ctypes.c_int(-1)
        for inst in insts.values():
            inst.messages.clock = now
        p, c = insts["plant"].library, insts["controller"].library
        status = native(address(p.dll.fmi3DoStep), p.component, address(c.dll.fmi3DoStep), c.component, self.step, per, n,
                        link_array, len(links), reader_array, len(readers), data.ctypes.data, data.shape[1],
                        ctypes.byref(progress), ctypes.byref(now), ctypes.byref(failed))
        if status > 1:
            call = ("fmi3DoStep (plant)", "fmi3DoStep (controller)", "exchanging the connected values",
                    "fmi3GetFloat64")[failed.value]
            raise _loop._Failed(call, status, progress.value, data)
        return progress.value

    @staticmethod
    def _exchange(links):
        for src, svrs, ns, dst, dvrs, nd, buffer, total in links:
            status = src.dll.fmi3GetFloat64(src.component, svrs, ctypes.c_size_t(ns), buffer, ctypes.c_size_t(total))
            if status > 1:
                raise _loop.FMICallException("fmi3GetFloat64", status)
            status = dst.dll.fmi3SetFloat64(dst.component, dvrs, ctypes.c_size_t(nd), buffer, ctypes.c_size_t(total))
            if status > 1:
                raise _loop.FMICallException("fmi3SetFloat64", status)

    @staticmethod
    def _sample(readers):
        row = np.empty(sum(len(r[6]) for r in readers))
        for inst, vrs, nvr, buffer, total, view, columns, picks in readers:
            lib = inst.library
            status = lib.dll.fmi3GetFloat64(lib.component, vrs, ctypes.c_size_t(nvr), buffer, ctypes.c_size_t(total))
            if status > 1:
                raise _loop.FMICallException("fmi3GetFloat64", status)
            row[columns] = view[picks]
        return row

    def run(self, parameters=None, stop=5.0, output_interval=None, outputs=None, strict=False, echo=True):
        """The run of closed_loop() on these FMI 3.0 FMUs (see there); the result's attrs also
        hold n_modes and fmi_version "3.0"."""
        return self.samples(parameters, stop, output_interval, outputs, strict, echo).frame()

    def samples(self, parameters=None, stop=5.0, output_interval=None, outputs=None, strict=False, echo=True):
        """run() without its DataFrame, as flexarm.Loop.samples."""
        parameters = dict(parameters or {})
        if STRUCTURAL in parameters:
            raise ValueError("n_modes is the FMUs' structural parameter: give it as closed_loop(..., n_modes=N), "
                             "not among the parameters")
        self._check_names(parameters, self.parameters, "parameters")
        values = {n: self.value(n, v) for n, v in parameters.items()}
        order = sorted(values, key=lambda n: "." in n)
        values = {n: values[n] for n in order}
        stop, interval, n = self._sampling(stop, output_interval)
        names = list(self.outputs) if outputs is None else list(outputs)
        self._check_names(names, self.outputs, "outputs")
        times = np.arange(n + 1) * interval
        try:
            data, calculated = self._execute(values, n, interval, names)
        except _loop._Failed as failed:
            _loop.raise_failure(failed, failed.status, self._messages(), names, times, interval, strict, "fmi3")
        return _loop.finish(self, data, names, times, values, order, calculated, self._messages(), stop, interval, strict,
                            echo, n_modes=self.n_modes, fmi_version="3.0")

    def _messages(self):
        records = self.instances["plant"].messages.records + self.instances["controller"].messages.records
        return sorted(records, key=lambda m: -1.0 if m["time"] is None else m["time"])


class _Link(ctypes.Structure):
    _fields_ = [("get", ctypes.c_void_p), ("source", ctypes.c_void_p), ("source_vrs", ctypes.c_void_p),
                ("n_source", ctypes.c_size_t), ("set", ctypes.c_void_p), ("target", ctypes.c_void_p),
                ("target_vrs", ctypes.c_void_p), ("n_target", ctypes.c_size_t), ("buffer", ctypes.c_void_p),
                ("total", ctypes.c_size_t)]


class _Reader(ctypes.Structure):
    _fields_ = [("get", ctypes.c_void_p), ("instance", ctypes.c_void_p), ("vrs", ctypes.c_void_p), ("nvr", ctypes.c_size_t),
                ("buffer", ctypes.c_void_p), ("total", ctypes.c_size_t), ("columns", ctypes.c_void_p),
                ("picks", ctypes.c_void_p), ("count", ctypes.c_size_t)]


_NATIVE = {}


def _native_loop():
    """flexarm_loop3 of _loop3.c as a ctypes function (compiled once per machine), or None where
    no C compiler is at hand: the loop then runs in Python, with the same calls."""
    if "function" not in _NATIVE:
        _NATIVE["function"] = None
        import pathlib
        from . import _native
        try:
            path = _native._compile(pathlib.Path(__file__).resolve().parent / "_loop3.c", "loop3")
        except OSError as e:
            _loop.log.warning("flexarm: no native FMI 3.0 loop (%s); it runs in Python", e)
            path = None
        if path is not None:
            function = ctypes.CDLL(str(path)).flexarm_loop3
            function.restype = ctypes.c_int
            function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double,
                                 ctypes.c_long, ctypes.c_long, ctypes.POINTER(_Link), ctypes.c_size_t,
                                 ctypes.POINTER(_Reader), ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t,
                                 ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)]
            _NATIVE["function"] = function
    return _NATIVE["function"]


def loop(plant, controller, step, n_modes=None):
    """The Loop3 of these FMI 3.0 FMUs at this step and n_modes, built once per process."""
    step = _loop._positive("step", step)
    n = resolve_modes(str(plant), n_modes)
    key = (_fmus._file_key(plant), _fmus._file_key(controller), step, n)
    if key not in _LOOPS:
        _LOOPS[key] = Loop3(plant, controller, step, n)
    return _LOOPS[key]


def check_fixed_modes(path, n_modes):
    """An FMI 2.0 FMU's number of modes is fixed: n_modes, if given, must be it."""
    md = _fmus.model_description(path)
    fixed = max(0, len(md.derivatives) // 2 - 1)
    if n_modes != fixed:
        raise ValueError(f"{path} is an FMI 2.0 FMU with {fixed} modes fixed: n_modes = {n_modes!r} needs the FMI 3.0 "
                         f"FMUs (fmus/fmi3/) or the FMI 2.0 FMU of that N (package --modes {n_modes})")


def _xml_provides(path, attribute):
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode()
    return f'{attribute}="true"' in xml


def provides_derivatives(plant, controller):
    """Whether both FMI 3.0 FMUs provide directional derivatives (fmpy 0.3.32 reads FMI 2.0's
    attribute name for FMI 3.0 and reports False, so the XML is read here)."""
    return all(_xml_provides(p, "providesDirectionalDerivatives") for p in (plant, controller))


def provides_model_exchange(fmu):
    """Whether the FMI 3.0 FMU has a Model Exchange interface with directional derivatives."""
    md = _fmus.model_description(fmu)
    return md.modelExchange is not None and _xml_provides(fmu, "providesDirectionalDerivatives")


def _cast(element, value):
    if element.type == "Boolean":
        if value not in (True, False, 0, 1):
            raise ValueError(f"{element.name} is a Boolean parameter, got {value!r}")
        return bool(value)
    return int(value) if element.type == "Integer" else float(value)


class Instance:
    """One FMI 3.0 instance (Model Exchange if the FMU has it, in Continuous-Time Mode after
    initialization; else Co-Simulation), configured for n_modes and initialized with `parameters`
    ({element name: value}), for evaluations: flexarm.stability's Instance over element names."""

    def __init__(self, fmu, parameters, n_modes=None, time=0.0):
        n_modes = resolve_modes(str(fmu), n_modes)
        md = sized_description(fmu, n_modes)
        self.me = md.modelExchange is not None
        self.inst = Configured(fmu, n_modes, "ModelExchange" if self.me else "CoSimulation", name="stability")
        self.variables = self.inst.elements
        self.states = [element_name(d.variable.derivative.name, j) if d.variable.shape else d.variable.derivative.name
                       for d in md.derivatives for j in range(_size(d.variable))] if self.me else []
        self.derivatives = [element_name(d.variable.name, j) if d.variable.shape else d.variable.name
                            for d in md.derivatives for j in range(_size(d.variable))] if self.me else []
        self.messages = self.inst.messages.records
        call = "fmi3InstantiateModelExchange / Configuration Mode"
        try:
            self.inst.start()
            self.inst.messages.phase, self.inst.messages.time = "initialization", 0.0
            call = f"setting the parameters {sorted(parameters)}"
            self.inst.set({n: _cast(self.variables[n], v) for n, v in parameters.items()})
            lib = self.inst.library
            call = "fmi3EnterInitializationMode"
            lib.enterInitializationMode(startTime=time)
            call = "fmi3ExitInitializationMode"
            lib.exitInitializationMode()
            if self.me:
                call = "fmi3UpdateDiscreteStates"
                while lib.updateDiscreteStates()[0]:
                    pass
                call = "fmi3EnterContinuousTimeMode"
                lib.enterContinuousTimeMode()
        except Exception as e:
            reasons = [m for m in self.messages if m["level"] >= 1]
            reason = reasons[-1]["message"] if reasons else None
            self.inst.free()
            status = getattr(e, "status", 3)
            status = status if isinstance(status, int) else 3
            raise _loop.SimulationError(f"{md.modelName}: {call} failed ({_loop.STATUS_NAMES[min(status, 5)]}): "
                                        + (reason or str(e) or "the FMU logged no reason"), status, 0.0, None, call=call,
                                        messages=self.messages, reason=reason) from None
        self._open = True

    def _values(self, array_names):
        lib = self.inst.library
        by = self.inst.by_name
        flat = lib.getFloat64([by[a].valueReference for a in array_names], sum(_size(by[a]) for a in array_names))
        out, i = {}, 0
        for a in array_names:
            out[a] = flat[i:i + _size(by[a])]
            i += _size(by[a])
        return out

    def get(self, names):
        arrays = list(dict.fromkeys(self.variables[n].variable.name for n in names))
        values = self._values(arrays)
        return [values[self.variables[n].variable.name][self.variables[n].index or 0] for n in names]

    def set(self, values):
        lib = self.inst.library
        others = {n: v for n, v in values.items() if n not in self.states}
        if others:
            arrays = list(dict.fromkeys(self.variables[n].variable.name for n in others))
            current = self._values(arrays)
            for n, v in others.items():
                e = self.variables[n]
                current[e.variable.name][e.index or 0] = float(v)
            lib.setFloat64([self.inst.by_name[a].valueReference for a in arrays], [x for a in arrays for x in current[a]])
        if self.states and any(n in values for n in self.states):
            nx = len(self.states)
            x = (ctypes.c_double * nx)()
            lib.getContinuousStates(x, nx)
            for i, n in enumerate(self.states):
                if n in values:
                    x[i] = values[n]
            lib.setContinuousStates(x, nx)

    def jacobian(self, unknowns, knowns):
        """d unknowns / d knowns (element names) from fmi3GetDirectionalDerivative, one column
        per known element (the seed is that element's unit vector over its array)."""
        by = self.inst.by_name
        arrays = list(dict.fromkeys(self.variables[n].variable.name for n in unknowns))
        offsets, total = {}, 0
        for a in arrays:
            offsets[a] = total
            total += _size(by[a])
        rows = [offsets[self.variables[n].variable.name] + (self.variables[n].index or 0) for n in unknowns]
        J = np.zeros((len(unknowns), len(knowns)))
        for j, name in enumerate(knowns):
            e = self.variables[name]
            seed = [0.0] * _size(e.variable)
            seed[e.index or 0] = 1.0
            column = self.inst.library.getDirectionalDerivative([by[a].valueReference for a in arrays],
                                                                [e.valueReference], seed, total)
            J[:, j] = np.asarray(column)[rows]
        return J

    def close(self, terminate=True):
        if self._open:
            self._open = False
            if terminate:
                self.inst.library.terminate()
            self.inst.free()


def linearize(fmu, operating_point=None, parameters=None, inputs=None, outputs=None, time=0.0, n_modes=None):
    """flexarm.linearize of an FMI 3.0 FMU with n_modes modes (element names: delta[2], ...),
    from fmi3GetDirectionalDerivative of its Model Exchange interface."""
    from .linearize import Linearization
    fmu = str(fmu)
    if not _xml_provides(fmu, "providesDirectionalDerivatives"):
        raise NotImplementedError(f"{fmu}: provides no directional derivatives to linearize from")
    inst = Instance(fmu, dict(parameters or {}), n_modes, time=float(time))
    try:
        variables = inst.variables
        states = inst.states
        ins = list(inputs) if inputs is not None else [n for n, e in variables.items() if e.causality == "input" and e.type == "Real"]
        outs = list(outputs) if outputs is not None else [n for n, e in variables.items() if e.causality == "output" and e.type == "Real"]
        for n in ins + outs:
            if n not in variables:
                raise ValueError(f"{n!r} is not a variable of {fmu} with n_modes = {inst.inst.n_modes}")
        point = dict(operating_point or {})
        unknown = sorted(set(point) - set(states) - set(ins))
        if unknown:
            raise ValueError(f"operating point: {unknown} are neither states nor inputs")
        if point:
            inst.set(point)
        J = inst.jacobian(inst.derivatives + outs, states + ins)
    finally:
        inst.close()
    nx = len(states)
    return Linearization(A=J[:nx, :nx], B=J[:nx, nx:], C=J[nx:, :nx], D=J[nx:, nx:], states=list(states), inputs=ins,
                         outputs=outs)
