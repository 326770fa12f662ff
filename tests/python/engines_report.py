"""Prints the table of docs/engines.md: the paper's numbers of every case in every engine, and each
run's largest difference from the Jacobi master of engines.py on its time grid (Jacobi engines)
or from the study's fmpy container (Gauss-Seidel ones, and OMSimulator's continuous Model
Exchange loop).

    .venv/bin/python tests/python/engines_report.py [FMU_DIR]     (default: fmus)
"""
import pathlib
import sys
import tempfile
import time

import engines
import test_engines as matrix


def main(fmus):
    engines.COSIM_LOG_LEVEL = "FATAL"
    plant, controller, ssp = fmus / "FlexibleArm.fmu", fmus / "ArmController.fmu", fmus / "FlexibleArmSystem.ssp"
    work = pathlib.Path(tempfile.mkdtemp(prefix="engines-"))
    print("| case | engine | delta_1 peak [m] | delta_2 peak [m] | rise time [s] | difference | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    cases = [(J_h, law, step, matrix.STOP) for J_h, law, step in matrix.LOOPS] + [(0.0, "composite", 2e-6, 1.2)]
    for J_h, law, step, stop in cases:
        case = engines.case_name(J_h, law)
        (work / case).mkdir(parents=True, exist_ok=True)
        parameters = {engines.PLANT: {"J_h": J_h, "model": engines.PAPER_MODEL},
                      engines.CONTROLLER: {"J_h": J_h, "law": engines.LAWS[law], "model": engines.PAPER_MODEL}}
        runners = {"libcosim_ssp": lambda: engines.libcosim_ssp(ssp, case, step, stop, work / case),
                   "ecos_ssp": lambda: engines.ecos_ssp(ssp, case, step, stop)}
        if step >= 1e-4:  # the 2 us case: only the native engines (see test_the_slow_case_...)
            runners = {
                "libcosim": lambda: engines.libcosim(plant, controller, parameters, step, stop), **runners,
                "ecos": lambda: engines.ecos(plant, controller, parameters, step, stop),
                "fmpy_ssp": lambda: engines.fmpy_ssp(ssp, case, step, stop),
                "fmu_mt": lambda: engines.fmu_mt(plant, controller, parameters, step, stop, work / case, False),
                "fmu_mt_ssp": lambda: engines.fmu_mt_ssp(ssp, case, step, stop, work / case),
                "fmpy_container": lambda: engines.fmpy_container(plant, controller, J_h, law, step, stop, work),
                "fmu_mt_sequential": lambda: engines.fmu_mt(plant, controller, parameters, step, stop, work / case,
                                                            True),
            }
            if not matrix.OMSIMULATOR_MISSING:
                runners["omsimulator"] = lambda: engines.omsimulator(plant, controller, parameters, step, stop,
                                                                     work / case)
                runners["omsimulator_ssp"] = lambda: engines.omsimulator_ssp(ssp, case, stop, work / case)
                if J_h == 2.0:
                    runners["omsimulator_me"] = lambda: engines.omsimulator(plant, controller, parameters, step, stop,
                                                                            work / case, kind="me")
            if not matrix.PYFMI_MISSING:
                runners["pyfmi_master"] = lambda: engines.pyfmi_master(plant, controller, parameters, step, stop)
        references = {}
        for name, run in runners.items():
            start = time.perf_counter()
            result = run()
            wall = time.perf_counter() - start
            if name in matrix.GAUSS_SEIDEL or name == "omsimulator_me":
                reference = references.get("gs")
            else:
                grid = matrix.GRID.get(name, "sum")
                if grid not in references and step >= 1e-4:
                    references[grid] = engines.reference_jacobi(plant, controller, parameters,
                                                                engines.time_grid(stop, step, grid))
                reference = references.get(grid)
            if name == "fmpy_container":
                references["gs"] = result
            n = matrix.numbers(result)
            diff = f"{matrix.difference(result, reference):.1e}" if reference is not None else ""
            print(f"| J_h = {J_h:g}, {law}, h = {step:g} s | {name} | {n['delta1_peak']:.5g} | "
                  f"{n['delta2_peak']:.4g} | {n['rise_time']:.4f} | {diff} | {wall:.2f} |", flush=True)


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "fmus"))
