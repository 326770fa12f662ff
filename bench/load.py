"""How busy the machine's cores are with other work, sampled just before a timed part starts:
wall-clock figures taken beside other work are what the machine gave, not a verdict on a target.
The 1-minute load average lags (a build that just ended still counts), so the cores' busy time
over a short window is read from /proc/stat instead."""
import os


def _cpu_times():
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return sum(fields[:8]), idle


def busy_cores(seconds=1.0):
    """Cores' worth of CPU time used over the next `seconds` (by everything, this process idle
    meanwhile); None where /proc/stat is not there."""
    import time
    try:
        total0, idle0 = _cpu_times()
        time.sleep(seconds)
        total1, idle1 = _cpu_times()
    except (OSError, ValueError, IndexError):
        return None
    span = total1 - total0
    return (span - (idle1 - idle0)) / span * (os.cpu_count() or 1) if span > 0 else None
