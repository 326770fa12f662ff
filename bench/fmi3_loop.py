"""The FMI 3.0 closed loop beside the FMI 2.0 one: CPU time of one 5 s run at 1 ms (computed
torque, J_h = 1.5, two modes) through flexarm's native FMI 3.0 loop (_loop3.c), its Python
fallback and fmpy's container FMU with the FMI 2.0 FMUs, alternated over 5 rounds; prints the
medians and checks that the three give the same samples bit for bit. Alone: python -m
bench.fmi3_loop (after scripts/build-fmus.sh)."""
import resource
import statistics

import numpy as np

import flexarm
from flexarm import _fmi3, fmi3

ROUNDS = 5
GIVEN = {"law": "computed_torque", "J_h": 1.5}


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main():
    lp3 = _fmi3.loop(fmi3.fmu_path("FlexibleArm"), fmi3.fmu_path("ArmController"), 1e-3, 2)
    lp2 = flexarm.loop(step=1e-3)
    ways = {"FMI 3.0, native loop": lambda: run3("native"), "FMI 3.0, Python loop": lambda: run3("python"),
            "FMI 2.0, fmpy's container": lambda: lp2.run(GIVEN, stop=5.0, echo=False)}

    def run3(way):
        lp3.sampling = way
        try:
            return lp3.run(GIVEN, stop=5.0, echo=False)
        finally:
            lp3.sampling = "native"

    results = {name: way() for name, way in ways.items()}  # warm: libraries loaded, loops built
    first = next(iter(results.values())).to_numpy()
    assert all(np.array_equal(r.to_numpy(), first) for r in results.values()), "the loops' samples differ"
    times = {name: [] for name in ways}
    for _ in range(ROUNDS):
        for name, way in ways.items():
            start = cpu()
            way()
            times[name].append(cpu() - start)
    base = statistics.median(times["FMI 2.0, fmpy's container"])
    for name, values in times.items():
        median = statistics.median(values)
        print(f"{name:28s} {median * 1e3:8.1f} ms CPU  ({median / base:.2f}x the container)")


if __name__ == "__main__":
    main()
