"""Parameter sweeps of the closed loop: serial, on all local cores (processes), or on a Dask
cluster. Every run is independent (fresh FMU instances, the same inputs), so the three give the
same DataFrame bit for bit."""
import atexit
import itertools
import math
import multiprocessing
import multiprocessing.connection
import os
import pathlib
import pickle
import shutil
import signal
import sys
import tempfile
import traceback
import weakref

import pandas as pd

from . import _fmus, _loop
from .metrics import NAMES, metrics, modes, verdict

PROGRESS_MIN_RUNS = 20  # a progress bar from this many runs on (progress=None)


def _outputs(lp):
    """What a sweep samples: theta, every delta[j] of the FMUs (any number of modes), torque."""
    names = ["theta"] + modes(lp.outputs) + ["torque"]
    return [n for n in names if n in lp.outputs]


def runs(parameters=None, laws=(1, 2), steps=(1e-3,)):
    """The list of runs a sweep makes, each {"law": ..., "step": ..., **parameters}.

    parameters: a dict {name: sequence of values} (their grid: every combination), or a list of
    dicts (the given sets), or None (the defaults). Each is crossed with `laws` (None: the
    controller's own, for controllers without a `law`) and `steps`; a set that names its own
    `law` or `step` keeps it."""
    if parameters is None:
        sets = [{}]
    elif isinstance(parameters, dict):
        names = list(parameters)
        sets = [dict(zip(names, values)) for values in itertools.product(*(list(parameters[n]) for n in names))]
    else:
        sets = [dict(s) for s in parameters]
    out = []
    for s in sets:
        for law in ([s["law"]] if "law" in s else list(laws) if laws is not None else [None]):
            for step in ([s["step"]] if "step" in s else list(steps)):
                run = {"law": law} if law is not None else {}
                run["step"] = float(step)
                run.update((k, v) for k, v in s.items() if k not in ("law", "step"))
                out.append(run)
    return out


def _one(task):
    """One run of a sweep: (index, row, breached). Failures are rows too (status), never
    exceptions: a value the loop cannot take is an "error: ..." row like a failed FMI call."""
    index, plant, controller, run, stop, output_interval = task
    parameters = {k: v for k, v in run.items() if k not in ("step", "n_modes")}
    row = dict(run)
    breached = False
    try:
        lp = _loop.loop(plant, controller, run["step"], run.get("n_modes"))
        frame = lp.samples(parameters, stop=stop, output_interval=output_interval, outputs=_outputs(lp), echo=False)
        m = metrics(frame)
        row.update(m, status=verdict(frame, m))
        breached = m["breaches"] > 0
    except _loop.SimulationError as e:
        # fmi2Discard: the plant refused the step, its state ran away or left the model's validity.
        breaches = [b for b in e.messages if b["level"] >= 1 and b["phase"] in ("initialization", "step")]
        row.update({n: math.nan for n in NAMES}, stable=False, breaches=len(breaches))
        if e.status == 2:
            row["status"] = f"diverged: t = {e.time:g} s: {e.reason or e}"
            breached = True
        else:
            row["status"] = f"error: {e}"
    except ValueError as e:
        row.update({n: math.nan for n in NAMES}, stable=False, breaches=0, status=f"error: {e}")
    return index, row, breached


_BLOB_DIR = None


def _materialize(blobs):
    """On a Dask worker: write the FMUs shipped with the sweep once per process, by content."""
    global _BLOB_DIR
    if _BLOB_DIR is None:
        _fmus.remove_stale("flexarm-fmus-")
        _BLOB_DIR = pathlib.Path(tempfile.mkdtemp(prefix=f"flexarm-fmus-{os.getpid()}-"))
        atexit.register(shutil.rmtree, _BLOB_DIR, True)
    paths = {}
    for role, (digest, name, data) in blobs.items():
        path = _BLOB_DIR / digest / name
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".part")
            tmp.write_bytes(data)
            tmp.rename(path)
        paths[role] = str(path)
    return paths


def _batch(batch):
    return [_one(task) for task in batch]


def _batch_shipped(batch, blobs):
    """A batch of runs on a Dask worker (one task per batch: Dask's per-task cost is a few ms),
    its rows pickled into one bytes object: Dask walks every object of a result it moves, and
    sends bytes as they are."""
    paths = _materialize(blobs)
    return pickle.dumps(_batch([(index, paths["plant"], paths["controller"], run, stop, output_interval)
                                for index, _, _, run, stop, output_interval in batch]), pickle.HIGHEST_PROTOCOL)


def _batches(tasks, workers, share=2, smallest=4):
    """Batches of decreasing size (guided self-scheduling): each takes 1 / (share x workers) of the
    runs not yet batched, and at least `smallest`. The first batches are large, so that there are
    few tasks; the last are small, so that no worker is left with a long batch while the others
    have run out of work."""
    out, start = [], 0
    while start < len(tasks):
        size = max(smallest, math.ceil((len(tasks) - start) / (share * workers)))
        out.append(tasks[start:start + size])
        start += size
    return out


def _serve(connection, batches):
    """A local worker process: runs the batches whose numbers it is sent until it is sent None,
    and sends back each one's (results, None), or (None, (exception, traceback)) for the
    exception that stopped that batch."""
    try:
        while (k := connection.recv()) is not None:
            try:
                reply = (_batch(batches[k]), None)
            except Exception as e:
                trace = traceback.format_exc()
                if not _round_trips(e):
                    e = RuntimeError(f"{type(e).__name__}: {e} (raised in a worker process of the sweep; the "
                                     "exception itself cannot be pickled)")
                reply = (None, (e, trace))
            connection.send(reply)
    except (EOFError, OSError, KeyboardInterrupt):
        pass  # the sweep stopped: its process closed the pipe, or Ctrl-C reached every process


def _round_trips(e):
    try:
        pickle.loads(pickle.dumps(e))
        return True
    except Exception:
        return False


class _WorkerTraceback(Exception):
    """Where, in a worker process, the exception that stopped a local sweep was raised."""

    def __str__(self):
        return "\n" + self.args[0]


def _exit_reason(code):
    try:
        return f"killed by {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
    except ValueError:
        return f"killed by signal {-code}"


class _Pool:
    """The local worker processes of one sweep, each sent the number of the next batch when it is
    free (forked where the platform can: they inherit the batches and the loaded FMUs). Only the
    calling thread waits on them: multiprocessing.Pool's worker-handler thread spins for every
    result in its queue until another thread reads it, and a Pool whose worker dies (an FMU that
    crashes its process) waits for that worker's results forever."""

    def __init__(self, batches, processes):
        context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else None)
        self.batches, self.sent = batches, 0
        self.workers = {}  # connection -> its process
        self.running = {}  # connection -> the number of the batch it runs
        try:
            for _ in range(processes):
                mine, theirs = context.Pipe()
                process = context.Process(target=_serve, args=(theirs, batches), daemon=True)
                process.start()
                self.workers[mine] = process
                theirs.close()
                self._next(mine)
        except BaseException:
            self.close()
            raise

    def _next(self, connection):
        if self.sent < len(self.batches):
            try:
                connection.send(self.sent)
            except OSError:
                raise self._lost(connection) from None
            self.running[connection] = self.sent
            self.sent += 1

    def results(self):
        """Each batch's results as it comes back (in the order the batches finish)."""
        while self.running:
            for connection in multiprocessing.connection.wait(list(self.running)):
                try:
                    rows, failure = connection.recv()
                except (EOFError, OSError):
                    raise self._lost(connection) from None
                del self.running[connection]
                if failure is not None:
                    error, trace = failure
                    raise error from _WorkerTraceback(trace)
                self._next(connection)
                yield rows

    def _lost(self, connection):
        process = self.workers[connection]
        process.join(5.0)
        k = self.running.get(connection)
        if k is None:
            had, hint = "between two batches", ""
        else:
            batch = self.batches[k]
            runs = f"run {batch[0][0]}" if len(batch) == 1 else f"runs {batch[0][0]} to {batch[-1][0]}"
            had = f"while it had {runs} (their indices in runs())"
            hint = " (run those runs with processes=1 under python -X faulthandler to see where)"
        return RuntimeError(f"a worker process of the sweep (pid {process.pid}) ended ({_exit_reason(process.exitcode)}) "
                            f"{had}, and the sweep stopped: a crash in an FMU ends the process it runs in{hint}")

    def close(self):
        """Ends the processes: those still running a batch are terminated, the others sent None."""
        for connection, process in self.workers.items():
            if connection in self.running:
                process.terminate()
            else:
                try:
                    connection.send(None)
                except OSError:
                    pass
            connection.close()
        for process in self.workers.values():
            process.join(5.0)
            if process.exitcode is None:  # an FMU's own SIGTERM handler kept it
                process.kill()
                process.join()
        self.workers, self.running = {}, {}


_SHIPPED = weakref.WeakKeyDictionary()  # client -> (file versions, the future of their bytes)


def _shipped(client, plant, controller):
    """The FMUs' bytes on every worker of `client`, scattered once for as long as the files and
    the client's future of them last (a restarted cluster loses the data: it is then sent anew)."""
    roles = (("plant", plant), ("controller", controller))
    versions = tuple(_fmus._file_key(path) for _, path in roles)
    kept = _SHIPPED.get(client)
    if kept is not None and kept[0] == versions and kept[1].status == "finished":
        return kept[1]
    blobs = {role: (_fmus.digest(path), pathlib.Path(path).name, pathlib.Path(path).read_bytes()) for role, path in roles}
    future = client.scatter([blobs], broadcast=True, hash=False)[0]
    _SHIPPED[client] = (versions, future)
    return future


def _bar(total, progress):
    if progress is None:
        interactive = sys.stderr.isatty() or "ipykernel" in sys.modules  # a terminal or a notebook
        progress = total >= PROGRESS_MIN_RUNS and interactive
    if not progress:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, desc="flexarm sweep", unit="run")


def sweep(parameters=None, laws=(1, 2), steps=(1e-3,), stop=5.0, plant=None, controller=None, client=None,
          processes=None, progress=None, output_interval=None, strict=False, n_modes=None):
    """Runs the closed loop over a grid or list of parameter sets (see runs()) and returns a
    pandas DataFrame: one row per run, in the order of runs(), with the run's law, step and
    parameters, then the study's metrics (flexarm.METRICS) and `status`: "ok" (stable, no
    validity breach, theta at its target at the end), else what is wrong (flexarm.verdict):
    "breach: t = ... s (Warning): <the FMU's message>", "unstable: ...", "off target: theta ends
    at ... rad, target ... rad"; "diverged: t = ... s: <the FMU's message>" (the plant refused a
    step with fmi2Discard) or "error: ..." (a failed call or a value the loop cannot take).
    strict: raise flexarm.ValidityError for the first run (in the order of runs()) with a
    validity breach, once all have run.

    Where it runs: `client` (a dask.distributed.Client) sends the runs to that cluster, with the
    FMUs shipped to the workers (they need flexarm installed, not the FMUs); else `processes`
    local processes (default: every core this process may use; 1 runs in this process).
    progress: a tqdm bar (None: on a terminal or in a notebook, from PROGRESS_MIN_RUNS runs on).
    n_modes: the FMI 3.0 FMUs' number of modes for every run (a column of the table); a
    parameter set or grid may name its own `n_modes` instead, so one sweep covers several N."""
    plant = str(plant or _fmus.plant_fmu())
    controller = str(controller or _fmus.controller_fmu())
    todo = runs(parameters, laws, steps)
    if n_modes is not None:
        todo = [{**run, "n_modes": run.get("n_modes", n_modes)} for run in todo]
    tasks = [(i, plant, controller, run, float(stop), output_interval) for i, run in enumerate(todo)]
    rows = [None] * len(tasks)
    pool, bar = None, None
    try:
        if client is not None:
            from dask.distributed import as_completed
            shipped = _shipped(client, plant, controller)
            bar = _bar(len(tasks), progress)
            workers = max(1, sum(client.nthreads().values()))
            batches = _batches(tasks, workers)
            futures = client.map(_batch_shipped, batches, blobs=shipped, pure=False)
            if bar is not None:
                size = {future.key: len(batch) for future, batch in zip(futures, batches)}
                for future in as_completed(futures):
                    if future.status != "finished":
                        break  # the gather below raises its error now, not once every batch has run
                    bar.update(size[future.key])
            # One gather for all: a gather per result costs messages to the scheduler and a worker each.
            for result in client.gather(futures):
                for i, row, breached in pickle.loads(result):
                    rows[i] = (row, breached)
        else:
            if not processes:
                processes = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
            processes = max(1, min(processes, len(tasks)))
            if processes == 1:
                results = map(_one, tasks)
            else:
                batches = _batches(tasks, processes)
                # Forked before the progress bar starts its monitor thread.
                pool = _Pool(batches, min(processes, len(batches)))
                results = (result for batch in pool.results() for result in batch)
            bar = _bar(len(tasks), progress)
            for i, row, breached in results:
                rows[i] = (row, breached)
                if bar is not None:
                    bar.update()
    finally:
        if pool is not None:
            pool.close()
        if bar is not None:
            bar.close()
    frame = pd.DataFrame([row for row, _ in rows])
    frame.attrs.update(stop=float(stop), plant=plant, controller=controller)
    if strict:
        first = next((i for i, (_, breached) in enumerate(rows) if breached), None)
        if first is not None:
            row = rows[first][0]
            count = sum(1 for _, b in rows if b)
            raise _loop.ValidityError(f"run {first} of the sweep ({ {k: row[k] for k in todo[first]} }) left the model's "
                                      f"validity: {row['status']}" + (f"; {count - 1} more runs did" if count > 1 else ""),
                                      2 if row["status"].startswith("diverged") else 1, None, frame, [])
    return frame
