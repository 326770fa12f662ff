"""How busy the machine's cores are with other work, sampled just before a timed part starts:
wall-clock figures taken beside other work are what the machine gave, not a verdict on a target.
The 1-minute load average lags (a build that just ended still counts), so the cores' busy time
over a short window is read from /proc/stat instead. A machine whose cores the host shares
with other guests looks idle from inside and still runs two processes at less than twice the work
of one: core_scaling measures that on a tight loop, and withheld() takes such a scaling."""
import os
import statistics
import time


def _cpu_times():
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return sum(fields[:8]), idle


def busy_cores(seconds=1.0):
    """Cores' worth of CPU time used over the next `seconds` (by everything, this process idle
    meanwhile); None where /proc/stat is not there."""
    try:
        total0, idle0 = _cpu_times()
        time.sleep(seconds)
        total1, idle1 = _cpu_times()
    except (OSError, ValueError, IndexError):
        return None
    span = total1 - total0
    return (span - (idle1 - idle0)) / span * (os.cpu_count() or 1) if span > 0 else None


def _spin(n):
    x = 0
    for i in range(n):
        x += i * i
    return x


def _timed_spin(n, start, out, k):
    start.wait()
    t0 = time.perf_counter()
    _spin(n)
    out[k] = time.perf_counter() - t0


def _forked_spins(ctx, n, count):
    """The times of `count` forked processes spinning together (each timed inside itself)."""
    start, out = ctx.Event(), ctx.Array("d", count)
    processes = [ctx.Process(target=_timed_spin, args=(n, start, out, k)) for k in range(count)]
    for p in processes:
        p.start()
    time.sleep(0.05)  # all waiting before any starts
    start.set()
    for p in processes:
        p.join()
    return list(out)


def core_scaling(n=1_000_000, rounds=3):
    """The work two processes do at once, in units of one process alone: 2 x (one alone's time) /
    (the slower of two started together), each a forked process (a fresh child's first touches of
    its memory cost the same in both), the median of `rounds`; 2.0 where two cores are there for
    the taking, less where the host gives the machine's cores to other work too. None where
    processes cannot be forked."""
    import multiprocessing
    if "fork" not in multiprocessing.get_all_start_methods():
        return None
    ctx = multiprocessing.get_context("fork")
    ratios = []
    for _ in range(rounds):
        alone = _forked_spins(ctx, n, 1)[0]
        ratios.append(2 * alone / max(_forked_spins(ctx, n, 2)))
    return statistics.median(ratios)


SCALING = 1.9  # below this scaling (two processes at once against one), the machine did not give two cores' work


def withheld(scaling):
    """Why a parallel speedup gets no verdict (the cores themselves did not scale), or None."""
    if scaling is not None and scaling < SCALING:
        return (f"no verdict: two processes at once did {scaling:.3f}x the work of one alone beside it (the host "
                f"shares the cores; a verdict needs >= {SCALING:g}x)")
    return None


def parallel_verdict(speedup, goal, scaling):
    """met / NOT met, or no verdict where the cores themselves did not scale."""
    return withheld(scaling) or ("met" if speedup >= goal else "NOT met")
