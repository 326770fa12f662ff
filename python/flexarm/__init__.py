"""flexarm: the one-link flexible arm FMUs (FlexibleArm, ArmController) from Python.

    import flexarm
    run = flexarm.closed_loop(parameters={"J_h": 0.5, "law": "composite"}, step=1e-3, stop=5.0)
    table = flexarm.sweep({"J_h": [0, 0.5, 1, 2]}, laws=(1, 2), steps=(2e-4,))
    lin = flexarm.linearize(flexarm.plant_fmu())          # needs the FMU's Model Exchange interface
    h = flexarm.max_stable_step({"J_h": 0.5}, law="composite")  # the largest stable step [s]
    flexarm.plot_run(run); flexarm.plot_sweep(table, "J_h")
"""
from ._fmus import controller_fmu, fmu_dir, plant_fmu
from . import stability
from ._loop import AUTO_FRACTION, AUTO_STEP_MAX, LAWS, MODELS, Loop, SimulationError, ValidityError, closed_loop, loop
from .linearize import Linearization, linearize, provides_model_exchange
from .metrics import NAMES as METRICS
from .metrics import GROWTH_TOLERANCE, metrics, verdict
from .stability import max_stable_step
from .plot import plot_run, plot_sweep
from .report import Page, sweep_report
from .sweep import runs, sweep

try:
    from importlib.metadata import version as _version
    __version__ = _version("flexarm")
except Exception:  # not installed: used from the source tree, whose Cargo.toml has it
    import pathlib as _pathlib
    import re as _re
    try:
        _cargo = (_pathlib.Path(__file__).resolve().parents[2] / "Cargo.toml").read_text()
        __version__ = _re.search(r'^version\s*=\s*"([^"]+)"', _cargo, _re.M).group(1)
    except (OSError, AttributeError):
        __version__ = "unknown"
__all__ = ["closed_loop", "sweep", "runs", "metrics", "linearize", "Linearization", "provides_model_exchange",
           "plot_run", "plot_sweep", "sweep_report", "Page", "plant_fmu", "controller_fmu", "fmu_dir", "loop",
           "Loop", "SimulationError", "ValidityError", "LAWS", "MODELS", "METRICS", "max_stable_step", "verdict",
           "stability", "AUTO_FRACTION", "AUTO_STEP_MAX", "GROWTH_TOLERANCE"]
