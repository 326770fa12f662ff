"""Linearization of an FMU from its directional derivatives (fmi2GetDirectionalDerivative, or
fmi3GetDirectionalDerivative for the FMI 3.0 FMUs)."""
import ctypes

import attrs
import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Model, FMU2Slave

from . import _fmus
from .stability import set_parameter  # noqa: F401 (part of this module's interface)


@attrs.define
class Linearization:
    """dx/dt = A x + B u, y = C x + D u about the operating point, with the names of x, u, y."""
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list
    inputs: list
    outputs: list


def provides_model_exchange(fmu):
    from . import _fmi3
    if _fmi3.is_fmi3(fmu):
        return _fmi3.provides_model_exchange(fmu)
    md = fmpy.read_model_description(str(fmu))
    return md.modelExchange is not None and bool(md.modelExchange.providesDirectionalDerivative)


def linearize(fmu, operating_point=None, parameters=None, inputs=None, outputs=None, time=0.0, n_modes=None):
    """A, B, C, D of an FMU about an operating point, column by column from
    fmi2GetDirectionalDerivative (exact, no finite differences here).

    fmu: path of an FMI 2.0 FMU. With a Model Exchange interface that provides directional
    derivatives, the states are the continuous states its ModelStructure declares; a
    co-simulation-only FMU that provides them gives D alone (a block without states, such as
    the controller).
    operating_point: {name: value} of states and inputs (default: the state after
    initialization and the inputs' start values). parameters: {name: value} set before
    initialization. inputs, outputs: names (default: every input, every output).
    n_modes: for an FMI 3.0 FMU, its structural parameter (1 to 8, default 2), set in
    Configuration Mode; the matrices are then from fmi3GetDirectionalDerivative, over the
    element names of the FMI 2.0 FMU of that N (delta[1], ...). An FMI 2.0 FMU's is fixed."""
    fmu = str(fmu)
    from . import _fmi3
    if _fmi3.is_fmi3(fmu):
        return _fmi3.linearize(fmu, operating_point, parameters, inputs, outputs, time, n_modes)
    if n_modes is not None:
        _fmi3.check_fixed_modes(fmu, n_modes)
    md = fmpy.read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    me = md.modelExchange is not None and md.modelExchange.providesDirectionalDerivative
    cs = md.coSimulation is not None and md.coSimulation.providesDirectionalDerivative
    derivatives = [u.variable for u in md.derivatives] if me else []
    states = [d.derivative for d in derivatives]
    if not me and not (cs and not md.derivatives):
        raise NotImplementedError(f"{fmu}: no Model Exchange interface with directional derivatives "
                                  "(providesDirectionalDerivative) to linearize from")
    inputs = [variables[n] for n in inputs] if inputs is not None else [v for v in md.modelVariables if v.causality == "input"]
    outputs = [variables[n] for n in outputs] if outputs is not None else [v for v in md.modelVariables if v.causality == "output"]
    point = dict(operating_point or {})
    unknown = sorted(set(point) - {v.name for v in states} - {v.name for v in inputs})
    if unknown:
        raise ValueError(f"operating point: {unknown} are neither states nor inputs")
    unzipped = _fmus.extracted(fmu)
    if me:
        fmu_ = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
                         instanceName="linearize")
    else:
        fmu_ = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                         instanceName="linearize")
    fmu_.instantiate()
    try:
        fmu_.setupExperiment(startTime=time)
        for name, value in (parameters or {}).items():
            set_parameter(fmu_, variables[name], value)
        fmu_.enterInitializationMode()
        fmu_.exitInitializationMode()
        nx = len(states)
        if me:
            while True:
                needed = fmu_.newDiscreteStates()[0]  # (newDiscreteStatesNeeded, terminate, ...)
                if not needed:
                    break
            fmu_.enterContinuousTimeMode()
            fmu_.setTime(time)
            x = (ctypes.c_double * nx)()
            fmu_.getContinuousStates(x, nx)
            order = [s.name for s in states]
            for name, value in point.items():
                if name in order:
                    x[order.index(name)] = value
            fmu_.setContinuousStates(x, nx)
        for v in inputs:
            if v.name in point:
                fmu_.setReal([v.valueReference], [point[v.name]])
        unknowns = [d.valueReference for d in derivatives] + [y.valueReference for y in outputs]
        knowns = [s.valueReference for s in states] + [u.valueReference for u in inputs]
        J = np.zeros((len(unknowns), len(knowns)))
        for j, known in enumerate(knowns):
            J[:, j] = fmu_.getDirectionalDerivative(unknowns, [known], [1.0])
        fmu_.terminate()
    finally:
        fmu_.fmi2FreeInstance(fmu_.component)
        fmu_.freeLibrary()  # one dlclose for its dlopen: the library stays loaded while others hold it
    return Linearization(A=J[:nx, :nx], B=J[:nx, nx:], C=J[nx:, :nx], D=J[nx:, nx:],
                         states=[s.name for s in states], inputs=[u.name for u in inputs],
                         outputs=[y.name for y in outputs])
