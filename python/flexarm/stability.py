"""The sampled loop's stability, from the FMUs themselves: the largest stable communication step
(max_stable_step) and the spectral radius at a given step (spectral_radius_at).

The master holds the controller's torque over each communication step (zero-order hold). About
the loop's equilibrium the sampled loop is x+ = (Phi(h) - Gamma(h) F) x with the plant's A, B
(the exact directional derivatives of its Model Exchange interface) and the controller's
feedback F (minus the exact gradient of its `torque` with respect to its measured inputs); it is
stable while the spectral radius of that matrix is below one.

The operating point: the arm held at theta_ref (theta_ref_dot = theta_ref_ddot = 0). Without
gravity that is rest at theta = theta_ref, delta = 0 (the arm moves in a horizontal plane, so
A and B do not depend on theta); with g != 0 it is the closed loop's static equilibrium near
it (velocities zero, accelerations zero under the controller's torque, found by Newton's method
on the plant's accelerations with the exact Jacobians)."""
import ctypes
import math

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)

from . import _fmus, _native
from ._loop import STATUS_NAMES, SimulationError

H_MIN = 1e-8  # the scan's shortest step [s]; 0 is returned when the loop is unstable even there
H_MAX = 2.0  # the scan's longest step [s]; a bound equal to it means stable at every step scanned
REFERENCE = ("theta_ref", "theta_ref_dot", "theta_ref_ddot")
_LIBRARIES = {}


def _augmented(A, B):
    m = A.shape[0]
    aug = np.zeros((m + 1, m + 1))
    aug[:m, :m], aug[:m, m] = A, B
    return aug


def expm(X):
    """The matrix exponential by scaling and squaring of the Taylor series: X / 2^s has a 1-norm
    of at most 1/2 and its series is summed to the 18th power (remainder below 1e-21), then
    squared s times. Numpy's small products only: SciPy's expm threads its BLAS calls, which on a
    busy machine made a 7 x 7 exponential cost 20 ms instead of 50 us."""
    X = np.asarray(X, dtype=float)
    norm = float(np.max(np.sum(np.abs(X), axis=0))) if X.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    Y = X / 2.0 ** s
    E = np.eye(X.shape[0]) + Y
    term = Y
    for k in range(2, 19):
        term = term @ Y / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _radius(E, F):
    m = E.shape[0] - 1
    return float(max(abs(np.linalg.eigvals(E[:m, :m] - np.outer(E[:m, m], F)))))


def spectral_radius(A, B, F, h):
    """Spectral radius of Phi(h) - Gamma(h) F, the loop dx/dt = A x + B T with T = -F x held
    over each step h (Phi, Gamma: the zero-order hold's, from one matrix exponential)."""
    return _radius(expm(_augmented(A, B) * h), F)


PER_OCTAVE = 15  # the scan's steps per doubling of h


def largest_stable_step_of(A, B, F, h_min=H_MIN, h_max=0.2):
    """The largest h at which that loop is stable: a log scan (PER_OCTAVE steps a doubling, from
    h_min) for the first unstable step, then bisection to 0.1 % (h_max if stable over the whole
    scan, 0 if unstable at h_min). The scan's exponentials after its first octave are squares of
    the one an octave below (exp(2 h X) = exp(h X)^2), so it costs PER_OCTAVE exponentials."""
    aug = _augmented(A, B)
    count = int(math.floor(math.log2(h_max / h_min) * PER_OCTAVE + 1e-9))
    grid = [h_min * 2.0 ** (i / PER_OCTAVE) for i in range(count + 1)]
    exponentials = []
    first = None
    for i, h in enumerate(grid):
        E = expm(aug * h) if i < PER_OCTAVE else exponentials[i - PER_OCTAVE] @ exponentials[i - PER_OCTAVE]
        exponentials.append(E)
        if _radius(E, F) >= 1.0:
            first = i
            break
    if first is None:
        return h_max
    if first == 0:
        return 0.0
    lo, hi = grid[first - 1], grid[first]
    while hi / lo > 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if spectral_radius(A, B, F, mid) < 1.0 else (lo, mid)
    return float(lo)


_DESCRIBED = {}  # file key -> (variables by name, ME, states, derivatives): read once per file version
_IDLE = {}  # (file key, class) -> instances terminated and ready for fmi2Reset


class Instance:
    """One instance of an FMU (Model Exchange if it has that interface, else Co-Simulation),
    initialized with `parameters` ({name: value}, values already checked), for evaluations.

    close() keeps the terminated instance for the next Instance of the same FMU, which resets it
    (fmi2Reset: every start value again) instead of instantiating anew; an instance that failed
    is freed."""

    def __init__(self, fmu, parameters):
        key = _fmus._file_key(fmu)
        md = _fmus.model_description(fmu)
        if key not in _DESCRIBED:
            me = md.modelExchange is not None
            _DESCRIBED[key] = ({v.name: v for v in md.modelVariables}, me,
                               [d.variable.derivative.name for d in md.derivatives] if me else [],
                               [d.variable.name for d in md.derivatives] if me else [])
        self.variables, self.me, self.states, self.derivatives = _DESCRIBED[key]
        kind, cls = (md.modelExchange, FMU2Model) if self.me else (md.coSimulation, FMU2Slave)
        self._key = (key, cls)
        if self._key not in _LIBRARIES:  # fmpy's wrapper of the library, made once (instances come and go)
            _LIBRARIES[self._key] = cls(guid=md.guid, unzipDirectory=_fmus.extracted(fmu),
                                        modelIdentifier=kind.modelIdentifier, instanceName="stability")
        self.fmu = _LIBRARIES[self._key]
        idle = _IDLE.get(self._key)
        reset = False
        if idle:
            self.component, self._callbacks, self.messages = idle.pop()
            self.messages.clear()
            self.fmu.component = self.component
            try:
                self.fmu.reset()
                reset = True
            except FMICallException:
                self.fmu.fmi2FreeInstance(self.component)
        if not reset:
            self.messages = []
            messages = self.messages

            def logger(env, name, status, category, message):
                messages.append({"time": 0.0, "status": STATUS_NAMES[status] if 0 <= status < 6 else str(status),
                                 "level": int(status), "category": category.decode(errors="replace") if category else "",
                                 "message": message.decode(errors="replace") if message else "",
                                 "phase": "initialization"})
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = callbacks
            self.fmu.instantiate(callbacks=callbacks)
            self.component = self.fmu.component
        self._open = True
        call = "fmi2SetupExperiment"
        try:
            self.fmu.setupExperiment(startTime=0.0)
            for name, value in parameters.items():
                call = f"fmi2Set{self.variables[name].type}({name} = {value!r})"
                set_parameter(self.fmu, self.variables[name], value)
            call = "fmi2EnterInitializationMode"
            self.fmu.enterInitializationMode()
            call = "fmi2ExitInitializationMode"
            self.fmu.exitInitializationMode()
            if self.me:
                call = "fmi2NewDiscreteStates"
                while self.fmu.newDiscreteStates()[0]:
                    pass
                self.fmu.enterContinuousTimeMode()
        except FMICallException as e:
            reasons = [m for m in self.messages if m["level"] >= 1]
            reason = reasons[-1]["message"] if reasons else None
            self.close(terminate=False)  # an instance in its Error state is freed, not terminated
            status = getattr(e, "status", 3)
            raise SimulationError(f"{md.modelName}: {call} failed ({STATUS_NAMES[min(status, 5)]}): "
                                  + (reason or "the FMU logged no reason"), status, 0.0, None, call=call,
                                  messages=self.messages, reason=reason) from None
        except Exception:
            self.close(terminate=False)
            raise

    def get(self, names):
        self.fmu.component = self.component
        return self.fmu.getReal([self.variables[n].valueReference for n in names])

    def set(self, values):
        self.fmu.component = self.component
        names = [n for n in values if n not in self.states]
        if names:
            self.fmu.setReal([self.variables[n].valueReference for n in names], [values[n] for n in names])
        if self.states and any(n in values for n in self.states):
            nx = len(self.states)
            x = (ctypes.c_double * nx)()
            self.fmu.getContinuousStates(x, nx)
            for i, n in enumerate(self.states):
                if n in values:
                    x[i] = values[n]
            self.fmu.setContinuousStates(x, nx)

    def jacobian(self, unknowns, knowns):
        """d unknowns / d knowns (names) from fmi2GetDirectionalDerivative, column by column (in
        one native call where the native loops can be had)."""
        self.fmu.component = self.component
        u = [self.variables[n].valueReference for n in unknowns]
        k = [self.variables[n].valueReference for n in knowns]
        J = np.zeros((len(unknowns), len(knowns)))
        native = _native.jacobian()
        if native is None or not u or not k:
            for j, known in enumerate(k):
                J[:, j] = self.fmu.getDirectionalDerivative(u, [known], [1.0])
            return J
        column = np.zeros(len(u))
        failed = ctypes.c_long(0)
        status = native(ctypes.cast(self.fmu.dll.fmi2GetDirectionalDerivative, ctypes.c_void_p).value,
                        self.component, (ctypes.c_uint * len(u))(*u), len(u), (ctypes.c_uint * len(k))(*k), len(k),
                        J.ctypes.data, column.ctypes.data, ctypes.byref(failed))
        if status > 1:
            raise FMICallException(function="fmi2GetDirectionalDerivative", status=status)
        return J

    def close(self, terminate=True):
        if self._open:
            self._open = False
            self.fmu.component = self.component
            if terminate:
                try:
                    self.fmu.terminate()
                except FMICallException:
                    self.fmu.fmi2FreeInstance(self.component)
                    return
                _IDLE.setdefault(self._key, []).append((self.component, self._callbacks, self.messages))
                return
            self.fmu.fmi2FreeInstance(self.component)


def set_parameter(instance, variable, value):
    """Sets a Real, Integer (or Enumeration) or Boolean variable of an fmpy FMI 2.0 instance."""
    if variable.type == "Real":
        instance.setReal([variable.valueReference], [float(value)])
    elif variable.type == "Boolean":
        if value not in (True, False, 0, 1):
            raise ValueError(f"{variable.name} is a Boolean parameter, got {value!r}")
        instance.setBoolean([variable.valueReference], [bool(value)])
    else:
        instance.setInteger([variable.valueReference], [int(value)])


def provides_derivatives(plant, controller):
    """Whether the plant's Model Exchange interface and the controller provide directional
    derivatives (what the spectral radius needs)."""
    from . import _fmi3
    if _fmi3.is_fmi3(plant):
        return _fmi3.provides_derivatives(plant, controller)
    p, c = _fmus.model_description(plant), _fmus.model_description(controller)
    return bool(p.modelExchange is not None and p.modelExchange.providesDirectionalDerivative
                and any(bool(getattr(k, "providesDirectionalDerivative", False)) for k in (c.coSimulation, c.modelExchange)
                        if k is not None))


def split_parameters(parameters, plant, controller, n_modes=None):
    """{plant parameters}, {controller parameters}, {reference inputs}: the loop's parameters
    (checked as closed_loop checks them) as each FMU takes them."""
    from ._loop import loop
    lp = loop(plant, controller, 1e-3, n_modes)
    given = dict(parameters or {})
    lp._check_names(given, lp.parameters, "parameters")
    values = {n: lp.value(n, v) for n, v in given.items()}
    out = {"plant": {}, "controller": {}}
    for name in sorted(values, key=lambda n: "." in n):
        for role, variable in lp.parameters[name].targets:
            out[role][variable.name] = values[name]
    reference = {n: out["controller"].pop(n) for n in list(out["controller"]) if n in REFERENCE}
    return out["plant"], out["controller"], reference


class _Pair:
    """The plant and the controller, each initialized, for the loop's matrices at a point."""

    def __init__(self, plant, controller, plant_parameters, controller_parameters, n_modes=None):
        from . import _fmi3
        make = Instance if not _fmi3.is_fmi3(plant) else lambda fmu, p: _fmi3.Instance(fmu, p, n_modes)
        self.p = make(plant, plant_parameters)
        try:
            self.c = make(controller, controller_parameters)
        except Exception:
            self.p.close()
            raise
        self.n = len(self.p.states) // 2
        self.measured = [s for s in self.p.states if s in self.c.variables and self.c.variables[s].causality == "input"]
        self.torque_input = [v.name for v in self.p.variables.values() if v.causality == "input"]

    def torque(self, point, reference):
        self.c.set({**{s: point.get(s, 0.0) for s in self.measured}, **reference})
        return self.c.get(["torque"])[0]

    def matrices(self, point, reference):
        """A, B of the plant and F of the controller (T = -F x + ...) at the state `point`."""
        torque = self.torque(point, reference)
        self.p.set({**point, "torque": torque})
        J = self.p.jacobian(self.p.derivatives, self.p.states + ["torque"])
        A, B = J[:, :-1], J[:, -1]
        gradient = dict(zip(self.measured, self.c.jacobian(["torque"], self.measured)[0])) if self.measured else {}
        F = -np.array([gradient.get(s, 0.0) for s in self.p.states])
        return A, B, F, torque

    def equilibrium(self, theta, reference, iterations=20):
        """(state, torque, residual): the static equilibrium near theta with zero velocities."""
        states, n = self.p.states, self.n
        z = np.zeros(n)
        z[0] = theta
        residual = np.full(n, math.inf)
        for _ in range(iterations):
            point = dict(zip(states, list(z) + [0.0] * n))
            torque = self.torque(point, reference)
            self.p.set({**point, "torque": torque})
            residual = np.array(self.p.get(self.p.derivatives[n:]))
            if np.max(np.abs(residual)) < 1e-12:
                break
            A, B, F, _ = self.matrices(point, reference)
            z = z - np.linalg.solve((A - np.outer(B, F))[n:, :n], residual)
        point = dict(zip(states, list(z) + [0.0] * n))
        return point, self.torque(point, reference), float(np.max(np.abs(residual)))

    def close(self):
        self.p.close()
        self.c.close()


MEMO_SIZE = 256  # operating points kept per process (one per design: parameters, n_modes and FMU versions)
_MEMO = {}


def clear_memo():
    """Forgets the kept operating points (the next call for each design linearizes it anew)."""
    _MEMO.clear()


def operating_point(plant, controller, parameters=None, n_modes=None):
    """The linearized loop about the arm held at theta_ref (see the module's text), a dict: A, B
    (the plant's), F (the controller's feedback, T = -F x + ...), states (their names), point
    (the state), torque (there), residual (of the accelerations there) and the controller's
    calculated parameter fast_pole_max where it has one.

    It depends on the design alone (the FMU files, the parameters and n_modes), not on the step: each
    design is linearized once per process (the MEMO_SIZE last kept), and every call gets its own
    copy."""
    plant, controller = plant or _fmus.plant_fmu(), controller or _fmus.controller_fmu()
    key = (_fmus._file_key(plant), _fmus._file_key(controller), n_modes,
           tuple(sorted((str(k), type(v).__name__, repr(v)) for k, v in dict(parameters or {}).items())))
    if key not in _MEMO:
        op = _operating_point(plant, controller, parameters, n_modes)
        if len(_MEMO) >= MEMO_SIZE:
            del _MEMO[next(iter(_MEMO))]
        _MEMO[key] = op
    op = _MEMO[key]
    return {**op, "A": op["A"].copy(), "B": op["B"].copy(), "F": op["F"].copy(), "states": list(op["states"]),
            "point": dict(op["point"])}


def _operating_point(plant, controller, parameters, n_modes):
    if not provides_derivatives(plant, controller):
        raise NotImplementedError("the spectral radius needs directional derivatives of both FMUs (the plant's Model "
                                  "Exchange interface and the controller): one of them provides none")
    plant_parameters, controller_parameters, reference = split_parameters(parameters, plant, controller, n_modes)
    pair = _Pair(plant, controller, plant_parameters, controller_parameters, n_modes)
    try:
        theta_ref = reference.get("theta_ref", float(pair.c.variables["theta_ref"].start)
                                  if "theta_ref" in pair.c.variables else 0.0)
        reference = {**{n: 0.0 for n in REFERENCE if n in pair.c.variables}, "theta_ref": theta_ref}
        reference = {n: v for n, v in reference.items() if n in pair.c.variables}
        g = plant_parameters.get("g", float(pair.p.variables["g"].start) if "g" in pair.p.variables else 0.0)
        if g != 0.0:
            point, torque, residual = pair.equilibrium(theta_ref, reference)
            if not residual < 1e-8:
                raise ValueError(f"no static equilibrium of the loop near theta_ref = {theta_ref:g} rad was found "
                                 f"(residual {residual:.3g})")
        else:
            point, residual = dict(zip(pair.p.states, [theta_ref] + [0.0] * (2 * pair.n - 1))), 0.0
        A, B, F, torque = pair.matrices(point, reference)
        fast = pair.c.get(["fast_pole_max"])[0] if "fast_pole_max" in pair.c.variables else math.nan
        return {"A": A, "B": B, "F": F, "states": list(pair.p.states), "point": point, "torque": float(torque),
                "residual": residual, "fast_pole_max": float(fast)}
    finally:
        pair.close()


def max_stable_step(parameters=None, law=None, plant=None, controller=None, h_max=H_MAX, n_modes=None):
    """The largest communication step [s] at which the sampled closed loop of `plant` and
    `controller` with these parameters (closed_loop's names and values) is stable, about the arm
    held at theta_ref. `law` overrides parameters["law"]. h_max if stable at every step up to it,
    0 if unstable even at 1e-8 s. Any number of modes (the FMUs' own; n_modes for FMI 3.0 FMUs)."""
    parameters = dict(parameters or {})
    if law is not None:
        parameters["law"] = law
    op = operating_point(plant, controller, parameters, n_modes)
    return largest_stable_step_of(op["A"], op["B"], op["F"], h_max=h_max)


def spectral_radius_at(step, parameters=None, plant=None, controller=None, n_modes=None):
    """The spectral radius of the sampled loop at `step` (below 1: stable)."""
    op = operating_point(plant, controller, parameters, n_modes)
    return spectral_radius(op["A"], op["B"], op["F"], float(step))
