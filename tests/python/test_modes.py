"""The FMUs with N assumed modes, as `cargo run --release --bin package -- DIR --modes N` writes
them: valid for fmpy, both interfaces, and the package's closed loop connects them by name."""
import math
import pathlib
import subprocess

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    out = tmp_path_factory.mktemp("modes")
    for n in (1, 3, 8):
        subprocess.run(["cargo", "run", "--quiet", "--release", "--bin", "package", "--", str(out), "--modes", str(n)],
                       cwd=ROOT, check=True)
    return out


def test_the_command_refuses_a_count_out_of_range(tmp_path):
    run = subprocess.run(["cargo", "run", "--quiet", "--release", "--bin", "package", "--", str(tmp_path), "--modes", "9"],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 2
    assert "1 to 8 modes" in run.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("n", [1, 3, 8])
def test_variants_validate_and_carry_n_modes(variants, n):
    for model in ("FlexibleArm", "ArmController"):
        path = variants / f"{model}_{n}modes.fmu"
        assert validate_fmu(str(path)) == []
        md = fmpy.read_model_description(str(path))
        assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == f"{model}_{n}modes"
        names = {v.name for v in md.modelVariables}
        assert {f"delta[{j}]" for j in range(1, n + 1)} <= names
        assert f"delta[{n + 1}]" not in names
    plant = fmpy.read_model_description(str(variants / f"FlexibleArm_{n}modes.fmu"))
    assert len(plant.derivatives) == 2 * (n + 1)


@pytest.mark.parametrize("n", [1, 3])
def test_model_exchange_and_co_simulation_agree(variants, n):
    """A release from the first mode's deflection with the hub held: CVode over Model Exchange and
    the FMU's own stepper give the same vibration."""
    path = str(variants / f"FlexibleArm_{n}modes.fmu")
    start = {"J_h": 1e6, "delta_start[1]": 1e-3}
    results = [fmpy.simulate_fmu(path, fmi_type=t, start_values=start, stop_time=0.5, output_interval=1e-3,
                                 relative_tolerance=1e-9, output=["delta[1]"])
               for t in ("ModelExchange", "CoSimulation")]
    me, cs = (r["delta[1]"] for r in results)
    assert np.max(np.abs(me - cs)) < 1e-6 * 1e-3


@pytest.mark.parametrize("n", [1, 3])
def test_the_closed_loop_connects_any_number_of_modes(variants, n):
    """The paper's 90 degree step with J_h = 2 under the composite law, plant and controller of
    N modes: connected by name, it settles at the reference."""
    plant, controller = (str(variants / f"{m}_{n}modes.fmu") for m in ("FlexibleArm", "ArmController"))
    result = flexarm.closed_loop(plant, controller, parameters={"model": "paper"}, step=2.5e-4, stop=5.0)
    assert abs(result["theta"].iloc[-1] - math.pi / 2) < 2e-3
    assert {f"delta[{j}]" for j in range(1, n + 1)} <= set(result.columns)
