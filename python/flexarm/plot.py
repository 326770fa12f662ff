"""Plots of runs and sweeps, in the style of the study's figures (thin lines, light grid,
time in s, theta in degrees)."""
import numpy as np

LABELS = {
    "theta": "Joint angle $\\theta$ [deg]",
    "theta_dot": "Joint rate $\\dot\\theta$ [rad/s]",
    "delta[1]": "First modal variable $\\delta_1$ [m]",
    "delta[2]": "Second modal variable $\\delta_2$ [m]",
    "tip_x": "Tip position along $X_0$ [m]",
    "tip_y": "Tip position along $Y_0$ [m]",
    "tip_deflection": "Tip deflection $w(L)$ [m]",
    "torque": "Control torque $T$ [N m]",
    "torque_fast": "Fast torque $T_f$ [N m]",
    "delta1_peak": "$\\delta_1$ peak [m]",
    "delta2_peak": "$\\delta_2$ peak [m]",
    "rise_time": "rise time 10-90 % [s]",
    "settling_time": "settling time of $\\delta_1$ (5 %) [s]",
    "torque_peak": "torque peak [N m]",
    "envelope_growth": "largest rise of the envelope",
    "spectral_radius": "spectral radius of the sampled loop",
}
LINE = dict(lw=0.8)
DPI = 110


def _pyplot():
    import matplotlib
    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            import matplotlib.pyplot  # noqa: F401
        except ImportError:
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _values(frame, name):
    y = frame[name].to_numpy()
    return np.degrees(y) if name == "theta" else y


def plot_run(runs, quantities=None, title=None):
    """One panel per quantity against time (default: theta, delta[1], delta[2] where the arm has
    a second mode, torque). `runs`: a closed_loop() DataFrame, or {label: DataFrame} to overlay
    several. Returns the matplotlib Figure."""
    plt = _pyplot()
    runs = runs if isinstance(runs, dict) else {None: runs}
    if quantities is None:
        first = next(iter(runs.values()))
        quantities = [q for q in ("theta", "delta[1]", "delta[2]", "torque") if q in first]
    fig, axes = plt.subplots(1, len(quantities), figsize=(5.5 * len(quantities), 4), squeeze=False)
    for ax, q in zip(axes[0], quantities):
        for label, frame in runs.items():
            ax.plot(frame["time"], _values(frame, q), label=label, **LINE)
        if q == "theta":
            ref = next(iter(runs.values())).attrs.get("parameters", {}).get("theta_ref")
            if ref is not None:
                ax.axhline(np.degrees(float(ref)), color="k", ls=":", lw=0.6)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(LABELS.get(q, _modal_label(q)))
        ax.grid(alpha=0.3)
        if any(label is not None for label in runs):
            ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _modal_label(name):
    if name.startswith("delta[") and name.endswith("]"):
        return f"Modal variable $\\delta_{{{name[6:-1]}}}$ [m]"
    return name


def plot_sweep(frame, x, y=("delta1_peak", "rise_time", "settling_time"), hue="law", title=None):
    """Metrics of a sweep() DataFrame against parameter `x`, one line per value of `hue` (and of
    any other swept column, averaged over none: every distinct combination is its own line).
    Unstable runs are drawn as crosses. Returns the matplotlib Figure."""
    plt = _pyplot()
    y = [y] if isinstance(y, str) else list(y)
    fig, axes = plt.subplots(1, len(y), figsize=(5.5 * len(y), 4), squeeze=False)
    groups = frame.groupby(hue, sort=True) if hue in frame else [(None, frame)]
    for ax, metric in zip(axes[0], y):
        for key, group in groups:
            group = group.sort_values(x)
            label = f"{hue} = {key}" if key is not None else None
            line, = ax.plot(group[x], group[metric], "o-", ms=3, label=label, **LINE)
            bad = group[~group["stable"].astype(bool)]
            if len(bad):
                ax.plot(bad[x], np.zeros(len(bad)) if bad[metric].isna().all() else bad[metric], "x",
                        color=line.get_color(), label=f"{label}: unstable" if label else "unstable")
        ax.set_xlabel(x)
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
