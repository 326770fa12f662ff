"""The closed loop of FlexibleArm and ArmController, run fast: both FMUs inside one fmpy container
FMU whose native code exchanges all values at every fixed step, so short communication steps do
not cost a Python round trip each (fmpy's simulate_fmu then only samples the outputs)."""
import pathlib
import shutil
import tempfile

import attrs
import fmpy
import numpy as np
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

# What the plant sends the controller, and back: the interface both FMUs share by name.
MEASURED = ["theta", "theta_dot", "delta[1]", "delta[2]", "delta_dot[1]", "delta_dot[2]"]
OUTPUTS = {  # container output: (component, variable)
    "theta": ("plant", "theta"), "theta_dot": ("plant", "theta_dot"),
    "delta[1]": ("plant", "delta[1]"), "delta[2]": ("plant", "delta[2]"),
    "tip_x": ("plant", "tip_x"), "tip_y": ("plant", "tip_y"),
    "torque": ("controller", "torque"), "torque_fast": ("controller", "torque_fast"),
}


def _variables(path):
    return {v.name: v for v in fmpy.read_model_description(path).modelVariables}


def _as_float64(variable):
    # fmpy 0.3.32 writes connection types with FMI 2 names ("Real"); its container reads FMI 3 names.
    return attrs.evolve(variable, type="Float64")


def build_container(plant_fmu, controller_fmu, step, filename, controller_variables=None):
    """A container FMU running plant and controller at the fixed communication step `step`.

    Parameters J_h (both FMUs) and law (the controller's, if it has one) are exposed; so are the
    OUTPUTS. The connections are listed plant -> controller first, so each fixed step ends with
    the controller's torque computed from the plant's newest outputs (direct feedthrough)."""
    plant_md = fmpy.read_model_description(plant_fmu)
    controller_md = fmpy.read_model_description(controller_fmu)
    pv, cv = _variables(plant_fmu), _variables(controller_fmu)
    plant = Component(name="plant", filename=pathlib.Path(plant_fmu), modelDescription=plant_md)
    controller = Component(name="controller", filename=pathlib.Path(controller_fmu), modelDescription=controller_md)
    components = {"plant": (plant, pv), "controller": (controller, cv)}

    container_vars = [ModelVariable(type="Real", variability="continuous", causality="independent", name="time")]
    mappings = {}

    def expose(variable, targets):
        container_vars.append(variable)
        mappings[variable] = targets

    expose(ModelVariable(type="Real", variability="fixed", causality="parameter", initial="exact", name="J_h", start="2"),
           [(plant, pv["J_h"])] + ([(controller, cv["J_h"])] if "J_h" in cv else []))
    if "law" in cv:
        expose(ModelVariable(type="Integer", variability="fixed", causality="parameter", initial="exact", name="law", start="2"),
               [(controller, cv["law"])])
    for name, (component, variable) in OUTPUTS.items():
        c, variables = components[component]
        if variable in variables:
            expose(ModelVariable(type="Real", variability="continuous", causality="output", initial="calculated", name=name),
                   [(c, variables[variable])])

    connections = [Connection(plant, [_as_float64(pv[n]) for n in MEASURED], controller, [_as_float64(cv[n]) for n in MEASURED]),
                   Connection(controller, [_as_float64(cv["torque"])], plant, [_as_float64(pv["torque"])])]
    md = ModelDescription(fmiVersion="2.0", modelName="ArmLoop", instantiationToken="",
                          defaultExperiment=DefaultExperiment(stopTime="5", stepSize=repr(float(step))),
                          coSimulation=CoSimulation(fixedInternalStepSize=float(step)), modelVariables=container_vars)
    config = Configuration(parallelDoStep=False, modelDescription=md, components=[plant, controller],
                           connections=connections, variableMappings=mappings)
    work = pathlib.Path(tempfile.mkdtemp(prefix="armloop-"))
    try:
        create_container_fmu(config, work, pathlib.Path(filename))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return filename


def simulate(container, J_h, law, stop_time=5.0, output_interval=1e-3, **kwargs):
    """Runs the loop; returns fmpy's structured result array."""
    start = {"J_h": J_h}
    if law is not None:
        start["law"] = law
    return fmpy.simulate_fmu(container, start_values=start, stop_time=stop_time, output_interval=output_interval,
                             output=[n for n in OUTPUTS if n != "torque_fast"] + ["torque_fast"] * (law is not None), **kwargs)
