"""bench.load: the probe that tells a parallel speedup's verdict whether the machine's cores
scaled when it was measured. One core cannot do two processes' work at once: pinned to one
core, the probe must say so, and the verdict must then be withheld."""
import os

import pytest

from bench.load import SCALING, core_scaling, parallel_verdict


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs CPU affinity (Linux)")
def test_two_processes_on_one_core_do_one_cores_work():
    before = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(before)})  # the probe's processes inherit it
        scaling = core_scaling(n=300_000)
    finally:
        os.sched_setaffinity(0, before)
    assert 0.7 < scaling < 1.3


def test_a_speedup_is_judged_only_where_the_cores_scaled():
    assert parallel_verdict(1.9, 1.85, 2.0) == "met"
    assert parallel_verdict(1.8, 1.85, SCALING) == "NOT met"
    assert parallel_verdict(1.8, 1.85, None) == "NOT met"
    withheld = parallel_verdict(1.2, 1.85, 1.3)
    assert withheld.startswith("no verdict") and "1.300x" in withheld
