"""The study's metrics of one run of the arm: peaks, rise time, settling, stability."""
import math

import numpy as np

SETTLE_FRACTION = 0.05  # settled: |delta_1| stays below 5 % of its peak

# Columns metrics() returns, in order (the sweep's DataFrame has them all).
NAMES = ["delta1_peak", "delta1_peak_time", "delta2_peak", "delta2_peak_time", "torque_peak", "rise_time",
         "settling_time", "delta1_after_4s", "theta_final", "growth", "stable"]


def crossing(t, y, level, rising=True):
    """When y first crosses level upwards (rising) or downwards, by linear interpolation between
    samples; NaN if it never does or starts beyond it."""
    above = y >= level if rising else y <= level
    if not above.any() or above[0]:
        return math.nan
    i = int(np.argmax(above))
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def metrics(frame, theta_ref=None, settle_fraction=SETTLE_FRACTION):
    """The metrics of a closed_loop() result (a DataFrame with time, theta, delta[1], delta[2]):

    - delta1_peak, delta2_peak: the signed extreme of each modal deflection, and when it occurs;
    - torque_peak: largest |torque| (NaN without a torque column);
    - rise_time: 10 % to 90 % of the step from theta(0) to theta_ref (linear interpolation
      between samples; NaN if theta never gets there);
    - settling_time: first time after which |delta_1| stays below settle_fraction of its peak;
    - delta1_after_4s: largest |delta_1| after 4 s over the peak (NaN for runs up to 4 s);
    - theta_final; growth: largest |delta_1| over the last quarter of the run over that of the
      first quarter; stable: every sample finite and growth below 1.

    theta_ref defaults to the value the run used (its attrs), else pi/2."""
    t = frame["time"].to_numpy()
    theta, d1, d2 = (frame[c].to_numpy() for c in ("theta", "delta[1]", "delta[2]"))
    if theta_ref is None:
        theta_ref = float(frame.attrs.get("parameters", {}).get("theta_ref", math.pi / 2))
    finite = bool(np.all(np.isfinite(theta)) and np.all(np.isfinite(d1)) and np.all(np.isfinite(d2)))
    i1, i2 = int(np.nanargmax(np.abs(d1))), int(np.nanargmax(np.abs(d2)))
    theta0 = float(theta[0])
    span = theta_ref - theta0
    rising = span >= 0
    rise = (crossing(t, theta, theta0 + 0.9 * span, rising) - crossing(t, theta, theta0 + 0.1 * span, rising)
            if span != 0 else math.nan)
    peak = abs(d1[i1])
    above = np.nonzero(np.abs(d1) > settle_fraction * peak)[0]
    settling = float(t[above[-1] + 1]) if len(above) and above[-1] + 1 < len(t) else float(t[-1])
    late = t >= 4.0
    after4 = float(np.max(np.abs(d1[late])) / peak) if t[-1] > 4.0 and peak > 0 else math.nan
    quarter = max(1, len(d1) // 4)
    first = np.max(np.abs(d1[:quarter]))
    growth = float(np.max(np.abs(d1[-quarter:])) / first) if first > 0 else math.nan
    torque = frame["torque"].to_numpy() if "torque" in frame else None
    return {
        "delta1_peak": float(d1[i1]), "delta1_peak_time": float(t[i1]),
        "delta2_peak": float(d2[i2]), "delta2_peak_time": float(t[i2]),
        "torque_peak": float(np.max(np.abs(torque))) if torque is not None else math.nan,
        "rise_time": float(rise),
        "settling_time": settling,
        "delta1_after_4s": after4,
        "theta_final": float(theta[-1]),
        "growth": growth,
        "stable": bool(finite and growth < 1.0),
    }
