"""The Python package flexarm: closed loops by name, every parameter, sweeps (serial, local
processes, Dask, bit for bit), linearization, plots; checked against independent truth (the rigid
arm's sampled loop solved here, the SciPy model of study/arm_reference.py, direct runs)."""
import math
import multiprocessing
import pathlib
import shutil
import subprocess
import sys
import time

import fmpy
import numpy as np
import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
import flexarm
from study import arm_reference, stability

STIFF = 6e6  # EI of a beam so stiff that the arm is the rigid one to within the tolerances below


def m11(J_h=2.0, m_beam=0.2, m_payload=0.1, J_payload=0.001, L=1.2):
    return J_h + J_payload + m_beam * L**2 / 3 + m_payload * L**2


def rigid_sampled_loop(gain_ratio, h, n, theta_ref=math.pi / 2, k_p=16.0, k_v=8.0):
    """The rigid arm (a double integrator) under computed torque held over each step h, exactly:
    theta'' = ratio (k_p (theta_ref - theta) - k_v theta_dot) with the bracket sampled at k h,
    where ratio = the controller's M11 over the plant's."""
    theta, rate, out = 0.0, 0.0, [0.0]
    for _ in range(n):
        acc = gain_ratio * (k_p * (theta_ref - theta) - k_v * rate)
        theta, rate = theta + rate * h + acc * h * h / 2, rate + acc * h
        out.append(theta)
    return np.array(out)


@pytest.mark.parametrize("where, ratio", [("m_payload", 1.0), ("plant.m_payload", m11() / m11(m_payload=0.5))])
def test_shared_parameters_reach_both_fmus_and_qualified_ones_one(plant, controller, where, ratio):
    """m_payload = 0.5 given once reaches the plant and the controller (its M11 matches: the
    rigid loop is critically damped); given as plant.m_payload only, the controller still designs
    for 0.1 and the loop is the mismatched one."""
    h, stop = 1e-4, 2.0
    r = flexarm.closed_loop(plant, controller, {where: 0.5, "EI": STIFF, "law": "computed_torque"}, step=h, stop=stop,
                            output_interval=h)
    expected = rigid_sampled_loop(ratio, h, round(stop / h))
    assert np.max(np.abs(r["theta"].to_numpy() - expected)) < 2e-5
    other = rigid_sampled_loop(m11() / m11(m_payload=0.5) if ratio == 1.0 else 1.0, h, round(stop / h))
    assert np.max(np.abs(r["theta"].to_numpy() - other)) > 1e-2, "the two settings must differ visibly"
    assert r.attrs["parameters"]["plant.m_payload"] == 0.5
    assert r.attrs["parameters"]["controller.m_payload"] == (0.5 if where == "m_payload" else 0.1)


def test_every_parameter_of_both_fmus_is_settable(plant, controller):
    loop = flexarm.loop(plant, controller, 1e-3)
    for path in (plant, controller):
        md = fmpy.read_model_description(path)
        for v in md.modelVariables:
            if v.causality == "parameter":
                assert v.name in loop.parameters, v.name
    # The controller's unconnected inputs are settable too; its connected ones are not.
    assert {"theta_ref", "theta_ref_dot", "theta_ref_ddot"} <= set(loop.parameters)
    assert "theta" not in loop.parameters and "torque" not in loop.parameters
    with pytest.raises(ValueError, match="unknown parameters"):
        flexarm.closed_loop(plant, controller, {"kp": 3.0}, stop=0.01)
    with pytest.raises(ValueError, match="not one of"):
        flexarm.closed_loop(plant, controller, {"law": "pid"}, stop=0.01)
    # A parameter given a value reaches its FMU: k_p doubles the first torque of computed torque.
    first = [flexarm.closed_loop(plant, controller, {"law": 1, "k_p": k}, stop=0.01)["torque"].iloc[0] for k in (16, 32)]
    np.testing.assert_allclose(first, [m11() * k * math.pi / 2 for k in (16, 32)], rtol=1e-12)


def test_a_controller_using_a_subset_of_the_outputs(plant, tmp_path):
    """The user guide's worked example, built here with pythonfmu: a PD law on theta and
    theta_dot only. Unconnected inputs keep their start values unless set (theta_ref)."""
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(ROOT / "docs" / "examples" / "pd_controller.py"),
                    "-d", str(tmp_path)], check=True, capture_output=True)
    pd_fmu = str(tmp_path / "PDController.fmu")
    loop = flexarm.loop(plant, pd_fmu, 1e-4)
    assert loop.connected == {"plant->controller": ["theta", "theta_dot"], "controller->plant": ["torque"]}
    for ref in (math.pi / 2, 1.0):
        params = {"EI": STIFF} if ref == math.pi / 2 else {"EI": STIFF, "theta_ref": ref}
        r = flexarm.closed_loop(plant, pd_fmu, params, step=1e-4, stop=2.0, output_interval=1e-4)
        # M11 = 2.241 in the example: the plant's with the default parameters (ratio 1).
        expected = rigid_sampled_loop(2.241 / m11(), 1e-4, 20000, theta_ref=ref)
        assert np.max(np.abs(r["theta"].to_numpy() - expected)) < 2e-5


def test_metrics_of_a_run_match_a_direct_computation(plant, controller):
    r = flexarm.closed_loop(plant, controller, {"J_h": 2.0, "law": "composite"}, step=1e-3, stop=5.0)
    m = flexarm.metrics(r)
    t, theta, d1 = r["time"].to_numpy(), r["theta"].to_numpy(), r["delta[1]"].to_numpy()
    assert m["delta1_peak"] == d1[np.argmax(np.abs(d1))] and m["delta1_peak"] < 0
    # Rise time: first samples past 10 % and 90 % of the 90 degree step bracket the crossings.
    lo, hi = t[np.argmax(theta >= 0.1 * math.pi / 2)], t[np.argmax(theta >= 0.9 * math.pi / 2)]
    assert hi - lo - 1e-3 <= m["rise_time"] <= hi - lo + 1e-3
    late = np.abs(d1[t >= m["settling_time"]])
    assert np.all(late <= 0.05 * abs(m["delta1_peak"])) and m["stable"]
    assert m["torque_peak"] == np.max(np.abs(r["torque"].to_numpy()))


def test_a_reset_instance_runs_exactly_as_a_new_one(plant, controller):
    """Runs reuse the container's instance through fmi2Reset: a run after others with other
    parameters equals, bit for bit, the same run on an instance made for it."""
    sequence = [{"J_h": 0.5, "law": 1, "k_p": 30.0, "theta_start": 0.2}, {"m_payload": 0.4, "plant.EI": 40.0}, {}]
    reused = [flexarm.closed_loop(plant, controller, p, step=1e-3, stop=2.0) for p in sequence]
    fresh = flexarm.Loop(plant, controller, 1e-3)
    fresh.reuse = False
    for p, r in zip(sequence, reused):
        pd.testing.assert_frame_equal(r, fresh.run(p, stop=2.0), check_exact=True)
    assert not reused[2].equals(reused[1])


GRID = {"J_h": [0.5, 2.0], "m_payload": [0.1, 0.3]}


@pytest.fixture(scope="module")
def serial_sweep(plant, controller):
    return flexarm.sweep(GRID, laws=("computed_torque", "composite"), steps=(1e-3,), stop=3.0, plant=plant,
                         controller=controller, processes=1)


def test_sweep_rows_are_the_runs_metrics(serial_sweep, plant, controller):
    frame = serial_sweep
    assert len(frame) == 8 and list(frame.columns[:4]) == ["law", "step", "J_h", "m_payload"]
    assert (frame["status"] == "ok").all() and frame["stable"].all()
    row = frame.iloc[5]
    direct = flexarm.metrics(flexarm.closed_loop(plant, controller, {"law": row["law"], "J_h": row["J_h"],
                                                                     "m_payload": row["m_payload"]}, step=1e-3, stop=3.0))
    for name, value in direct.items():
        assert row[name] == value or (math.isnan(value) and math.isnan(row[name])), name
    # Composite damps the first mode better than computed torque in every case of the grid.
    ct, co = (frame[frame["law"] == law].reset_index() for law in ("computed_torque", "composite"))
    assert (co["settling_time"] < ct["settling_time"]).all()


def test_sweep_is_identical_on_local_processes_and_on_a_dask_cluster(serial_sweep, plant, controller, tmp_path, capsys):
    kwargs = dict(laws=("computed_torque", "composite"), steps=(1e-3,), stop=3.0, controller=controller)
    local = flexarm.sweep(GRID, processes=2, plant=plant, **kwargs)
    pd.testing.assert_frame_equal(serial_sweep, local, check_exact=True)
    from dask.distributed import Client, LocalCluster
    sweep_module = sys.modules["flexarm.sweep"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        scattered = []
        scatter = client.scatter
        client.scatter = lambda data, **kw: scattered.append(data) or scatter(data, **kw)
        on_dask = flexarm.sweep(GRID, client=client, plant=plant, **kwargs)
        workers = client.run(lambda: __import__("os").getpid())
        # The FMUs reach the workers once per client: a second sweep of the same files sends nothing,
        # one whose data the cluster lost sends them anew, and so does one of a changed file.
        again = flexarm.sweep(GRID, client=client, plant=plant, progress=True, **kwargs)
        assert len(scattered) == 1
        err = capsys.readouterr().err  # the bar counts runs, not batches
        assert "flexarm sweep" in err and "8/8" in err
        client.cancel(sweep_module._SHIPPED[client][1])
        lost = flexarm.sweep(GRID, client=client, plant=plant, **kwargs)
        assert len(scattered) == 2
        copy = shutil.copy(plant, tmp_path / "FlexibleArm.fmu")
        flexarm.sweep({"J_h": [0.5]}, laws=(1,), stop=0.2, client=client, plant=copy, controller=controller)
        assert len(scattered) == 3
        # A batch that raises stops the sweep at once, bar or not: here the other batch would take 4 s.
        client.run(_fail_first_run_slow_others)
        for progress in (False, True):
            start = time.perf_counter()
            with pytest.raises(KeyError, match="no such variable: phi"):
                flexarm.sweep(GRID, client=client, plant=plant, progress=progress, **kwargs)
            assert time.perf_counter() - start < 2.0, progress
    assert len(set(workers.values())) == 2
    for frame in (on_dask, again, lost):
        pd.testing.assert_frame_equal(serial_sweep, frame, check_exact=True)


def _fail_first_run_slow_others():
    """On a Dask worker: run 0 raises, every other run takes 1 s more."""
    sweep = sys.modules["flexarm.sweep"]
    one = sweep._one

    def patched(task):
        if task[0] == 0:
            raise KeyError("no such variable: phi")
        time.sleep(1.0)
        return one(task)
    sweep._one = patched


_DYING_WORKER = """
import multiprocessing, os, resource, signal, sys
import flexarm
resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
sweep = sys.modules["flexarm.sweep"]
one = sweep._one
def crash(task):
    if task[0] == 5:
        os.kill(os.getpid(), signal.SIGSEGV)
    return one(task)
sweep._one = crash
try:
    flexarm.sweep({"J_h": [0.5, 1.0, 1.5, 2.0, 2.5]}, laws=(1, 2), stop=0.2, plant=sys.argv[1], controller=sys.argv[2],
                  processes=2, progress=False)
except RuntimeError as e:
    print(e)
print("left:", len(multiprocessing.active_children()))
"""


FORKS = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                           reason="the worker processes inherit the patched run only when forked")


@FORKS
def test_a_local_sweep_whose_worker_crashes_stops_with_an_error(plant, controller):
    """A crash in an FMU ends the worker process it runs in (here a SIGSEGV in run 5, in the
    second batch of 10 runs on 2 processes: runs 4 to 7): the sweep stops, names the runs, and
    leaves no process behind."""
    out = subprocess.run([sys.executable, "-c", _DYING_WORKER, plant, controller], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "ended (killed by SIGSEGV) while it had runs 4 to 7" in lines[0], out.stdout
    assert lines[-1] == "left: 0"


@FORKS
def test_an_exception_in_a_local_worker_is_raised_with_where_it_was_raised(plant, controller, monkeypatch):
    """An exception a run raises (not a failed run: those are rows) reaches the caller as the
    serial sweep raises it, its cause the worker's traceback; the other worker is stopped."""
    sweep = sys.modules["flexarm.sweep"]
    one = sweep._one

    def failing(task):
        if task[0] == 2:
            raise KeyError("no such variable: phi")
        return one(task)
    monkeypatch.setattr(sweep, "_one", failing)
    grid = {"J_h": [0.5, 1.0, 1.5, 2.0, 2.5]}
    before = {p.pid for p in multiprocessing.active_children()}
    for processes in (1, 2):
        with pytest.raises(KeyError, match="no such variable: phi") as raised:
            flexarm.sweep(grid, laws=(1, 2), stop=0.2, plant=plant, controller=controller, processes=processes)
    assert "in failing" in str(raised.value.__cause__)
    assert {p.pid for p in multiprocessing.active_children()} == before


def test_sweep_batches_cover_the_runs_in_order_and_shrink():
    """Guided self-scheduling: the batches are the runs in order, each no larger than the one
    before, each half a worker's share of what is left or 4 runs, so the last
    batches are small and there are few of them."""
    batch = sys.modules["flexarm.sweep"]._batches
    for n, workers in ((1, 2), (7, 2), (8, 2), (400, 2), (400, 8), (1000, 3)):
        tasks = list(range(n))
        batches = batch(tasks, workers)
        assert [t for b in batches for t in b] == tasks
        sizes = [len(b) for b in batches]
        assert all(a >= b for a, b in zip(sizes, sizes[1:])), sizes
        left = n
        for size in sizes[:-1]:
            assert size == max(4, math.ceil(left / (2 * workers))), (n, workers, sizes)
            left -= size
        assert sizes[-1] == min(left, max(4, math.ceil(left / (2 * workers))))
    assert [len(b) for b in batch(list(range(400)), 2)][:3] == [100, 75, 57]
    assert len(batch(list(range(400)), 2)) == 15


def test_sweep_reports_a_diverging_loop_and_lists(plant, controller):
    """Past its largest stable step (10.2 ms, study/stability.py: the paper's equations, so
    model = 1) the J_h = 2 composite loop diverges: the plant stops with fmi2Discard, the row says
    so; a list of sets is swept as given."""
    frame = flexarm.sweep([{"J_h": 2.0, "law": 2, "model": 1, "step": 1e-3},
                           {"J_h": 2.0, "law": 2, "model": 1, "step": 0.0125}],
                          stop=2.5, plant=plant, controller=controller, processes=1)
    assert frame["status"][0] == "ok"
    # The diverged row names when and why: the plant's logged reason for its fmi2Discard.
    assert frame["status"][1].startswith("diverged: t = 0.2375 s: ") and "tip_deflection_limit" in frame["status"][1]
    assert list(frame["stable"]) == [True, False]
    assert list(frame["step"]) == [1e-3, 0.0125]
    with pytest.raises(flexarm.SimulationError) as failure:
        flexarm.closed_loop(plant, controller, {"J_h": 2.0, "law": 2, "model": 1}, step=0.0125, stop=2.5)
    assert failure.value.status == 2 and "fmi2Discard" in str(failure.value)
    assert failure.value.call == "fmi2DoStep" and "tip deflection" in failure.value.reason
    assert 0 < failure.value.time < 2.5 and len(failure.value.result) > 1


def test_a_sweep_shows_its_progress(plant, controller, capsys):
    flexarm.sweep({"J_h": [1.0, 2.0]}, laws=(1,), stop=0.5, plant=plant, controller=controller, processes=1,
                  progress=True)
    err = capsys.readouterr().err
    assert "flexarm sweep" in err and "2/2" in err


def test_runs_crosses_grid_laws_and_steps():
    todo = flexarm.runs({"J_h": [0, 1], "q": [10, 30, 50]}, laws=(1, 2), steps=(1e-3, 2e-4))
    assert len(todo) == 2 * 3 * 2 * 2
    assert {(r["J_h"], r["q"], r["law"], r["step"]) for r in todo} == {
        (j, q, law, s) for j in (0, 1) for q in (10, 30, 50) for law in (1, 2) for s in (1e-3, 2e-4)}
    assert flexarm.runs([{"J_h": 0, "law": 1}], laws=(1, 2)) == [{"law": 1, "step": 1e-3, "J_h": 0}]
    assert flexarm.runs(None, laws=None) == [{"step": 1e-3}]


def test_plots_draw_the_data(serial_sweep, plant, controller):
    import matplotlib
    matplotlib.use("Agg")
    r = flexarm.closed_loop(plant, controller, {"law": 2}, stop=1.0)
    fig = flexarm.plot_run(r, quantities=("theta", "delta[1]"))
    theta_line = fig.axes[0].lines[0]
    np.testing.assert_array_equal(theta_line.get_ydata(), np.degrees(r["theta"].to_numpy()))
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), r["delta[1]"].to_numpy())
    fig = flexarm.plot_sweep(serial_sweep[serial_sweep["m_payload"] == 0.1], "J_h", ["rise_time"])
    lines = [ln for ln in fig.axes[0].lines if ln.get_label().startswith("law")]
    assert sorted(ln.get_label() for ln in lines) == ["law = composite", "law = computed_torque"]
    for ln in lines:
        law = ln.get_label().split(" = ")[1]
        sub = serial_sweep[(serial_sweep["law"] == law) & (serial_sweep["m_payload"] == 0.1)].sort_values("J_h")
        np.testing.assert_array_equal(ln.get_ydata(), sub["rise_time"].to_numpy())


@pytest.mark.parametrize("J_h", [2.0, 0.0])
def test_linearize_the_plant_at_rest_is_the_analytic_model(plant, J_h):
    assert flexarm.provides_model_exchange(plant)
    lin = flexarm.linearize(plant, parameters={"J_h": J_h, "model": 1})  # the paper's equations
    order = ["theta", "delta[1]", "delta[2]", "theta_dot", "delta_dot[1]", "delta_dot[2]"]
    idx = [lin.states.index(n) for n in order]
    A, B = stability.plant_matrices(J_h)  # SciPy quadrature, the paper's model
    np.testing.assert_allclose(lin.A[np.ix_(idx, idx)], A, rtol=1e-6, atol=1e-6 * np.max(np.abs(A)))
    np.testing.assert_allclose(lin.B[idx, lin.inputs.index("torque")], B, rtol=1e-6, atol=1e-9)
    phi1 = [arm_reference.phi(a, 1.0) for a in arm_reference.PAPER["a"]]
    C = {n: lin.C[lin.outputs.index(n)][idx] for n in lin.outputs}
    for j, name in enumerate(order):
        np.testing.assert_allclose(C[name], np.eye(6)[j], atol=1e-12)
    np.testing.assert_allclose(C["tip_y"], [1.2, *phi1, 0, 0, 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(C["tip_deflection"], [0, *phi1, 0, 0, 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(C["tip_x"], np.zeros(6), atol=1e-12)
    # tip_velocity = L theta_dot + phi(1) . delta_dot; tip_acceleration = L theta_ddot + phi(1) .
    # delta_ddot at rest, so its row is that combination of A's and its D the same of B: the only
    # output the torque reaches directly.
    np.testing.assert_allclose(C["tip_velocity"], [0, 0, 0, 1.2, *phi1], rtol=1e-9, atol=1e-12)
    mix = np.array([1.2, *phi1])
    np.testing.assert_allclose(C["tip_acceleration"], mix @ A[3:, :], rtol=1e-6, atol=1e-6 * np.max(np.abs(A)))
    D = {n: lin.D[lin.outputs.index(n)][lin.inputs.index("torque")] for n in lin.outputs}
    assert D.pop("tip_acceleration") == pytest.approx(mix @ B[3:], rel=1e-6)
    assert all(d == 0 for d in D.values()), D


def test_linearize_away_from_rest_takes_the_operating_point(plant):
    """tip = rotation by theta of (L, w(L)): at theta = 0.3 with delta = 0, d tip_x / d theta =
    -L sin(theta), d tip_x / d delta_j = -phi_j(1) sin(theta), d tip_y / d delta_j = phi_j(1) cos(theta)."""
    lin = flexarm.linearize(plant, operating_point={"theta": 0.3, "theta_dot": 1.0})
    phi1 = np.array([arm_reference.phi(a, 1.0) for a in arm_reference.PAPER["a"]])
    tip_x, tip_y = (lin.C[lin.outputs.index(n)] for n in ("tip_x", "tip_y"))
    s = [lin.states.index(n) for n in ("theta", "delta[1]", "delta[2]")]
    np.testing.assert_allclose(tip_x[s], [-1.2 * math.sin(0.3), *(-phi1 * math.sin(0.3))], rtol=1e-9)
    np.testing.assert_allclose(tip_y[s], [1.2 * math.cos(0.3), *(phi1 * math.cos(0.3))], rtol=1e-9)


@pytest.mark.parametrize("law", ["computed_torque", "composite"])
def test_linearize_the_controller_is_the_feedback_of_its_law(controller, law):
    J_h = 2.0
    # model = 1: the paper's diagonal K, the law study/stability.py writes out.
    lin = flexarm.linearize(controller, parameters={"J_h": J_h, "law": flexarm.LAWS[law], "model": 1})
    assert lin.states == []
    c = flexarm.closed_loop(parameters={"J_h": J_h, "model": 1}, stop=1e-3).attrs["calculated"]
    gains = {"k_pf": [c["k_pf[1]"], c["k_pf[2]"]], "k_vf": [c["k_vf[1]"], c["k_vf[2]"]], "epsilon": c["epsilon"]}
    F = stability.feedback(law, J_h, gains)  # T = -F x + reference terms, written out from the paper
    row = lin.D[lin.outputs.index("torque")]
    order = ["theta", "delta[1]", "delta[2]", "theta_dot", "delta_dot[1]", "delta_dot[2]"]
    np.testing.assert_allclose([row[lin.inputs.index(n)] for n in order], -F, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(row[lin.inputs.index("theta_ref")], F[0], rtol=1e-9)


def test_pip_installs_the_package_with_its_fmus(tmp_path):
    """The documented install (pip install .), here into a folder without dependencies (they are
    this venv's): the FMUs are built into the package, and import works from any directory."""
    target = tmp_path / "site"
    out = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                          "--target", str(target), str(ROOT)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    shutil.rmtree(ROOT / "build", ignore_errors=True)
    probe = ("import flexarm, fmpy; print(flexarm.fmu_dir()); print(flexarm.__version__); "
             "print(fmpy.read_model_description(flexarm.plant_fmu()).guid); "
             "print(flexarm.metrics(flexarm.closed_loop(parameters={'law': 2}, stop=5.0))['rise_time'])")
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    folder, version, guid, rise = run.stdout.split()
    assert pathlib.Path(folder) == target / "flexarm" / "fmus"
    assert version == next(line.split('"')[1] for line in (ROOT / "Cargo.toml").read_text().splitlines()
                           if line.startswith("version"))
    assert guid == fmpy.read_model_description(str(ROOT / "fmus" / "FlexibleArm.fmu")).guid
    assert abs(float(rise) - 0.812) < 0.002  # the study's J_h = 2 composite rise time


def test_boolean_parameters_reach_the_plant():
    """geometric_stiffening (the plant's one Boolean) is settable like any other parameter: on,
    the spinning beam is stiffer, so the first mode's peak deflection is smaller."""
    peak = {}
    for on in (False, True):
        r = flexarm.closed_loop(parameters={"geometric_stiffening": on, "law": "computed_torque"}, step=1e-3, stop=1.0)
        assert r.attrs["parameters"]["geometric_stiffening"] is on
        peak[on] = r["delta[1]"].abs().max()
    assert peak[True] < peak[False] * (1 - 1e-4)
    with pytest.raises(ValueError, match="Boolean"):
        flexarm.closed_loop(parameters={"geometric_stiffening": 2}, step=1e-3, stop=0.01)
