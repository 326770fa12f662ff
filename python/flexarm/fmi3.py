"""The FMI 3.0 FMUs (fmus/fmi3/) through fmpy, for any number of modes.

fmpy's simulate_fmu neither enters Configuration Mode nor resizes arrays: `simulate` instantiates
the FMU, sets the structural parameter n_modes there, sizes the model description's arrays for
it, and hands both to simulate_fmu. Array variables come back as columns of shape (n_modes,).

    from flexarm import fmi3
    r = fmi3.simulate(fmi3.fmu_path("FlexibleArm"), n_modes=5, stop_time=2.0,
                      start_values={"torque": 0.5}, output=["theta", "delta"])
    r["delta"][:, 4]      # the fifth mode's deflection

The loop, the sweep, the stability step and the linearization take the FMI 3.0 FMUs with n_modes
as an argument (flexarm.closed_loop(..., n_modes=N) with these FMUs does the same):

    run = fmi3.closed_loop(n_modes=5, parameters={"law": "computed_torque"}, stop=2.0)
    lin = fmi3.linearize(n_modes=5)       # A, B, C, D from fmi3GetDirectionalDerivative

fmpy's container FMU, which runs the FMI 2.0 loop natively, cannot set a structural parameter, so
the FMI 3.0 loop runs over two fmpy instances (flexarm._fmi3, its steps in native code), with the
container's calls in its order: its samples equal the FMI 2.0 loop's of the same N bit for bit.
"""
import pathlib
import shutil

import fmpy
from fmpy import fmi3 as _fmpy3

from . import _fmi3 as _impl
from ._fmus import fmu_dir


def fmu_path(model):
    """Path of the FMI 3.0 FMU of `model` ("FlexibleArm" or "ArmController"), beside the FMI 2.0 ones."""
    path = pathlib.Path(fmu_dir()) / "fmi3" / f"{model}.fmu"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run scripts/build-fmus.sh in the repository")
    return str(path)


def _paths(plant, controller):
    return plant or fmu_path("FlexibleArm"), controller or fmu_path("ArmController")


def closed_loop(n_modes=2, plant=None, controller=None, **kwargs):
    """flexarm.closed_loop on the FMI 3.0 FMUs (default: fmus/fmi3/) with n_modes modes."""
    from ._loop import closed_loop as run
    plant, controller = _paths(plant, controller)
    return run(plant, controller, n_modes=n_modes, **kwargs)


def sweep(parameters=None, n_modes=2, plant=None, controller=None, **kwargs):
    """flexarm.sweep on the FMI 3.0 FMUs; a grid or set may name its own n_modes."""
    from .sweep import sweep as run
    plant, controller = _paths(plant, controller)
    return run(parameters, plant=plant, controller=controller, n_modes=n_modes, **kwargs)


def max_stable_step(parameters=None, n_modes=2, law=None, plant=None, controller=None, **kwargs):
    """flexarm.max_stable_step on the FMI 3.0 FMUs with n_modes modes."""
    from .stability import max_stable_step as bound
    plant, controller = _paths(plant, controller)
    return bound(parameters, law=law, plant=plant, controller=controller, n_modes=n_modes, **kwargs)


def linearize(fmu=None, n_modes=2, **kwargs):
    """flexarm.linearize of an FMI 3.0 FMU (default: the plant) with n_modes modes."""
    return _impl.linearize(fmu or fmu_path("FlexibleArm"), n_modes=n_modes, **kwargs)


def configured(path, n_modes, fmi_type="CoSimulation"):
    """(model description sized for n_modes, an fmpy instance with n_modes set, its unzip folder)."""
    n_modes = _impl.resolve_modes(path, n_modes)
    md = _impl.sized_description(path, n_modes)
    unzipdir = fmpy.extract(path)
    me = fmi_type == "ModelExchange"
    cls = _fmpy3.FMU3Model if me else _fmpy3.FMU3Slave
    interface = md.modelExchange if me else md.coSimulation
    fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=interface.modelIdentifier,
              instanceName=interface.modelIdentifier)
    fmu.instantiate()
    fmu.enterConfigurationMode()
    fmu.setUInt64([next(v for v in md.modelVariables if v.name == _impl.STRUCTURAL).valueReference], [n_modes])
    fmu.exitConfigurationMode()
    return md, fmu, unzipdir


def simulate(path, n_modes=2, fmi_type="CoSimulation", **kwargs):
    """fmpy.simulate_fmu of the FMI 3.0 FMU at `path` with `n_modes` modes (keyword arguments as
    simulate_fmu's; Model Exchange uses CVode unless `solver` says otherwise)."""
    md, fmu, unzipdir = configured(path, n_modes, fmi_type)
    if fmi_type == "ModelExchange":
        kwargs.setdefault("solver", "CVode")
    try:
        return fmpy.simulate_fmu(unzipdir, model_description=md, fmu_instance=fmu, fmi_type=fmi_type, **kwargs)
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
