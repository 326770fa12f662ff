"""The study's metrics of one run of the arm (peaks, rise time, settling) and its verdicts:
stability (the envelope of the run and the sampled loop's spectral radius), validity breaches,
and whether the arm reached its target."""
import math

import numpy as np

SETTLE_FRACTION = 0.05  # settled: |delta_1| stays below 5 % of its peak
# Stable needs every window's envelope at most this factor above the lowest envelope before it
# (see envelope_growth): a decaying run stays below 1; the undamped modes of computed torque on
# an 8-mode arm, beating, reach 1.12.
GROWTH_TOLERANCE = 1.2
WINDOWS = 10  # the envelope's windows over the run (each at least half the slowest oscillation's period)
# On target: the final |theta - theta_ref| at most this fraction of the commanded move (and 1e-3 rad).
TARGET_FRACTION = 0.02

# Columns metrics() returns, in order (the sweep's DataFrame has them all).
NAMES = ["delta1_peak", "delta1_peak_time", "delta2_peak", "delta2_peak_time", "torque_peak", "rise_time",
         "settling_time", "delta1_after_4s", "theta_final", "theta_error_final", "envelope_growth", "spectral_radius",
         "breaches", "stable"]


def crossing(t, y, level, rising=True):
    """When y first crosses level upwards (rising) or downwards, by linear interpolation between
    samples; NaN if it never does or starts beyond it."""
    above = y >= level if rising else y <= level
    if not above.any() or above[0]:
        return math.nan
    i = int(np.argmax(above))
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def modes(frame):
    """The modal columns delta[1], delta[2], ... a run has (any number of modes)."""
    out, j = [], 1
    while f"delta[{j}]" in frame:
        out.append(f"delta[{j}]")
        j += 1
    return out


def _window_length(frame, t):
    stop = float(t[-1] - t[0])
    length = stop / WINDOWS
    # Half the period of the slowest oscillation the loop can have: the first flexible mode's (the
    # free-hub arm's first mode is faster than the clamped one, so half a clamped period is at least
    # half of any flexible mode's) and the rigid loop's (omega = sqrt(k_p) under either law).
    omegas = [frame.attrs.get("calculated", {}).get("omega_clamped[1]"),
              math.sqrt(k) if isinstance(k := frame.attrs.get("parameters", {}).get("k_p"), (int, float)) and k > 0 else None]
    for omega in omegas:
        if omega and omega > 0 and math.isfinite(omega):
            length = max(length, math.pi / omega)
    return length


def _columns(frame):
    """{column: numpy array}, read once (pandas deep-copies a frame's attrs on every column access);
    a flexarm Samples (Loop.samples) has them already."""
    arrays = getattr(frame, "arrays", None)
    if arrays is not None:
        return arrays
    values = frame.to_numpy(dtype=float)
    return {name: values[:, i] for i, name in enumerate(frame.columns)}


def envelope_growth(frame, theta_ref, data=None):
    """The largest rise of the run's envelope anywhere: the samples are cut into windows (WINDOWS
    of them, each at least half the period of the first clamped mode and of the rigid loop, so a
    decaying oscillation's window maxima decrease); for theta - theta_ref and each delta[j], the envelope of a window is its
    largest magnitude. The growth is the largest ratio of a window's envelope to the lowest envelope
    of the windows before it: from the first window on for theta - theta_ref (the commanded move
    is its largest error), from the second on for the deflections (the first holds the forced
    transient of the move, whose peak may come in the second). Magnitudes below 1e-6 of the signal's peak count as that floor (numerical noise of a
    settled run). NaN for runs shorter than three windows."""
    data = data if data is not None else _columns(frame)
    t = data["time"]
    if len(t) < 4:
        return math.nan
    length = _window_length(frame, t)
    count = int(math.floor((t[-1] - t[0]) / length + 1e-9))
    if count < 3:
        return math.nan
    index = np.minimum(((t - t[0]) / length).astype(int), count - 1)
    worst = 0.0
    for name in ["theta"] + modes(frame):
        x = data[name] - (theta_ref if name == "theta" else 0.0)
        if not np.all(np.isfinite(x)):
            return math.inf
        magnitude = np.abs(x)
        envelope = np.zeros(count)
        np.maximum.at(envelope, index, magnitude)
        floor = 1e-6 * float(np.max(magnitude)) + 1e-300
        envelope = envelope + floor
        # theta's error is largest at the start (the commanded move) and, in a loop that holds,
        # never comes back to it: its first window counts. A deflection's forced peak may fall in
        # the second window: its envelope counts from there.
        first = 0 if name == "theta" else 1
        lowest = np.minimum.accumulate(envelope[first:])
        if len(lowest) > 1:
            worst = max(worst, float(np.max(envelope[first + 1:] / lowest[:-1])))
    return worst


def _radius(frame):
    attrs = frame.attrs
    if not all(k in attrs for k in ("plant", "controller", "given", "step")):
        return math.nan
    from . import stability
    if not stability.provides_derivatives(attrs["plant"], attrs["controller"]):
        return math.nan
    parameters = attrs["given"]
    try:
        return stability.spectral_radius_at(attrs["step"], parameters, attrs["plant"], attrs["controller"],
                                            n_modes=attrs.get("n_modes"))
    except (ValueError, np.linalg.LinAlgError):
        return math.nan


def metrics(frame, theta_ref=None, settle_fraction=SETTLE_FRACTION, spectral=True):
    """The metrics of a closed_loop() result (a DataFrame with time, theta, delta[1], ..., or the Samples
    of Loop.samples(); any
    number of modes):

    - delta1_peak, delta2_peak: the signed extreme of the first two modal deflections, and when
      it occurs (NaN for delta2 with one mode);
    - torque_peak: largest |torque| (NaN without a torque column);
    - rise_time: 10 % to 90 % of the step from theta(0) to theta_ref (linear interpolation
      between samples; NaN if theta never gets there);
    - settling_time: first time after which |delta_1| stays below settle_fraction of its peak;
    - delta1_after_4s: largest |delta_1| after 4 s over the peak (NaN for runs up to 4 s);
    - theta_final, theta_error_final = |theta_final - theta_ref|;
    - envelope_growth: the largest rise of the run's envelope anywhere (see envelope_growth());
    - spectral_radius: of the sampled loop linearized about the arm held at theta_ref, at the
      run's step (flexarm.stability; NaN where an FMU gives no directional derivatives or with
      spectral=False);
    - breaches: the number of validity breaches the FMUs logged (the run's attrs list them);
    - stable: every sample finite, envelope_growth at most GROWTH_TOLERANCE and the spectral
      radius below 1 (where known).

    theta_ref defaults to the value the run used (its attrs), else pi/2."""
    data = _columns(frame)
    t = data["time"]
    columns = modes(frame)
    theta = data["theta"]
    d1 = data[columns[0]]
    d2 = data[columns[1]] if len(columns) > 1 else None
    if theta_ref is None:
        theta_ref = float(frame.attrs.get("parameters", {}).get("theta_ref", math.pi / 2))
    finite = bool(all(np.all(np.isfinite(data[c])) for c in ["theta"] + columns))
    i1 = int(np.nanargmax(np.abs(d1))) if np.any(np.isfinite(d1)) else 0
    i2 = int(np.nanargmax(np.abs(d2))) if d2 is not None and np.any(np.isfinite(d2)) else 0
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
    growth = envelope_growth(frame, theta_ref, data)
    radius = _radius(frame) if spectral else math.nan
    torque = data.get("torque")
    stable = finite and not growth > GROWTH_TOLERANCE and not radius >= 1.0 and not math.isinf(growth)
    return {
        "delta1_peak": float(d1[i1]), "delta1_peak_time": float(t[i1]),
        "delta2_peak": float(d2[i2]) if d2 is not None else math.nan,
        "delta2_peak_time": float(t[i2]) if d2 is not None else math.nan,
        "torque_peak": float(np.max(np.abs(torque))) if torque is not None else math.nan,
        "rise_time": float(rise),
        "settling_time": settling,
        "delta1_after_4s": after4,
        "theta_final": float(theta[-1]),
        "theta_error_final": float(abs(theta[-1] - theta_ref)),
        "envelope_growth": growth,
        "spectral_radius": radius,
        "breaches": len(frame.attrs.get("breaches", [])),
        "stable": bool(stable),
    }


def on_target(m, theta_ref, theta_start=0.0):
    """Whether the run ended at its target: theta_error_final at most TARGET_FRACTION of the move
    (and at least 1e-3 rad of slack)."""
    return m["theta_error_final"] <= max(TARGET_FRACTION * abs(theta_ref - theta_start), 1e-3)


def verdict(frame, m=None):
    """One status for a finished run: "ok", or what is wrong, worst first: "breach: t = ... s
    (Warning): <the FMU's message>" (and how many more), "unstable: ..." (the envelope grew or the
    spectral radius is not below 1), "off target: ...". Runs that failed are SimulationErrors."""
    from ._loop import describe_breach
    m = m if m is not None else metrics(frame)
    parameters = frame.attrs.get("parameters", {})
    theta_ref = float(parameters.get("theta_ref", math.pi / 2))
    problems = []
    breaches = frame.attrs.get("breaches", [])
    if breaches:
        more = f" (and {len(breaches) - 1} more)" if len(breaches) > 1 else ""
        problems.append(f"breach: {describe_breach(breaches[0])}{more}")
    if not m["stable"]:
        why = []
        if not m["envelope_growth"] <= GROWTH_TOLERANCE:
            why.append(f"envelope grew {m['envelope_growth']:.3g}x")
        if m["spectral_radius"] >= 1.0:
            why.append(f"spectral radius {m['spectral_radius']:.6g} at step {frame.attrs.get('step', math.nan):g} s")
        problems.append("unstable: " + (", ".join(why) if why else "non-finite samples"))
    theta0 = float(_columns(frame)["theta"][0]) if hasattr(frame, "arrays") else float(frame["theta"].to_numpy()[0])
    if not on_target(m, theta_ref, theta0):
        problems.append(f"off target: theta ends at {m['theta_final']:.4g} rad, target {theta_ref:.4g} rad")
    return "; ".join(problems) if problems else "ok"
