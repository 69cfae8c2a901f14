"""Running a benchmark: every (task, method) trial, on a process pool or Dask, resumable.

Results go to ``OUT/results.jsonl``, one JSON line per trial, appended and
fsync'd by the main process as each trial ends, so a ``kill -9`` loses at
most the trials still running. ``resume=True`` reads the file back, drops
a torn last line (a line cut by the kill: it is truncated away before
anything is appended), and runs only the trials whose key
(``task|method|seed``) is not there yet. The task set is written first to
``OUT/tasks.json``; a resumed run must have the same one, and the settings
its stored trials record (:data:`SETTINGS`: ``seed``, ``backend``,
``duration``, ``max_regrasps``, ``regrasp_on``, ``error_window_mm``; trials
written before they recorded ``regrasp_on`` ran with ``diverging``, before
``error_window_mm`` with 0) and every stored method: it may add methods, whose trials
then run under the same settings. A results file whose trials do not
record their duration (written before records carried it) cannot be
resumed.

Executors: ``"process"`` (a local process pool of `workers`; one worker
runs the trials in this process; if a worker process dies the run stops
with the finished trials saved, for ``--resume``), ``"dask"`` (a Dask distributed
``LocalCluster`` of `workers` single-threaded processes) or
``"scheduler"`` (an existing Dask cluster at `scheduler`; a trial whose
worker dies, after Dask's retries, is recorded as ``crashed``). Trials seed
themselves from their task and method (:mod:`shapegrasp.bench.trial`), so
every executor gives the same numbers apart from the measured wall times.
"""

import contextlib
import json
import os
from pathlib import Path

from .._files import atomic_path, output_folder
from ..errors import InvalidInput, MissingDependency, ShapeGraspError
from .tasks import Task
from .trial import (DURATION_S, ERROR_WINDOW_MM, MAX_REGRASPS, METHODS, REGRASP_ON, check_loop_options, run_trial,
                    trial_key)

__all__ = ["run_bench", "read_results", "EXECUTORS"]

EXECUTORS = ("process", "dask", "scheduler")
BACKENDS = ("fake", "mujoco", "sweep")
RESULTS = "results.jsonl"
TASKS = "tasks.json"
# recorded by every trial; with task and method they fix its outcome
SETTINGS = ("seed", "backend", "duration", "max_regrasps", "regrasp_on", "error_window_mm")
BEFORE_RECORDED = {"regrasp_on": "diverging", "error_window_mm": 0.0}  # what trials not recording a setting ran with


def read_results(path, repair=False):
    """The records of a results file, skipping a torn last line (and blank lines).

    Parameters
    ----------
    path : str or Path
    repair : bool
        Truncate the file after its last complete line (before appending).

    Returns
    -------
    list of dict

    Raises
    ------
    InvalidInput
        A complete line is not a JSON record: not a results file of ``shapegrasp bench``.
    """
    path = Path(path)
    if not path.is_file():
        return []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if repair and end < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(end)
            fh.flush()
            os.fsync(fh.fileno())
    records = []
    for number, line in enumerate(data[:end].splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):  # one writer cannot tear a line inside the file
            record = None
        if not isinstance(record, dict):
            raise InvalidInput(f"'{path}' line {number} is not a JSON record: it is not a results file of "
                               "'shapegrasp bench' (or it was edited); choose another --out")
        records.append(record)
    return records


class _Appender:
    """Appends one JSON line per record and fsyncs it."""

    def __init__(self, path):
        self._fh = open(path, "ab")

    def write(self, record):
        self._fh.write((json.dumps(record, sort_keys=True) + "\n").encode())
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self):
        if not self._fh.closed:
            self._fh.close()


def _check(methods, executor, workers):
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InvalidInput(f"{(unknown or [''])[0]!r} is not a benchmark method, must be one of {', '.join(METHODS)}")
    twice = [m for i, m in enumerate(methods) if m in methods[:i]]
    if twice:
        raise InvalidInput(f"method {twice[0]!r} is given twice, each method must appear once")
    if executor not in EXECUTORS:
        raise InvalidInput(f"{executor!r} is not an executor, must be one of {', '.join(EXECUTORS)}")
    if not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers must be a positive integer, got {workers!r}")


def _flag(name, value):
    name = name.replace("_", "-")  # the CLI's option
    return f"--{name} {value:g}" if isinstance(value, float) else f"--{name} {value}"


def _check_settings(results, records, settings):
    """Refuse to resume stored trials under other settings (a dict of :data:`SETTINGS`)."""
    for name in SETTINGS:  # (a worker that died left a record without the later settings: it ran with the others')
        values = {r.get(name, BEFORE_RECORDED.get(name)) for r in records
                  if name in r or name in BEFORE_RECORDED or r.get("stop_reason") != "crashed"}
        if None in values:
            raise InvalidInput(f"'{results}' holds trials that do not record their {name} (an older shapegrasp "
                               f"wrote them), so they cannot be resumed: choose another --out")
        stored = sorted(values)
        if len(stored) > 1:
            raise InvalidInput(f"'{results}' holds trials run with different settings "
                               f"({', '.join(_flag(name, v) for v in stored)}), so it cannot be resumed: "
                               f"choose another --out")
        if stored and stored[0] != settings[name]:
            raise InvalidInput(f"'{results}' holds trials run with {_flag(name, stored[0])}, not "
                               f"{_flag(name, settings[name])}: resume with {_flag(name, stored[0])}, or choose "
                               f"another --out")


def _check_methods(results, records, methods):
    """Refuse a resume that leaves out a stored method (it may add methods)."""
    stored = list(dict.fromkeys(r.get("method") for r in records))
    missing = [m for m in stored if m not in methods]
    if missing:
        raise InvalidInput(f"'{results}' holds trials of --methods {','.join(map(str, stored))}: a resume must "
                           f"name every one of them (it may add others), {missing[0]!r} is missing")


def _prepare(out, tasks, resume, methods, settings):
    out = output_folder(out)
    results = out / RESULTS
    task_dicts = [t.to_dict() for t in tasks]
    if results.exists() and not resume:
        raise InvalidInput(f"'{results}' already exists: pass --resume to continue it, or choose another --out")
    if resume and (out / TASKS).is_file():
        stored = json.loads((out / TASKS).read_text())
        if stored != json.loads(json.dumps(task_dicts)):
            raise InvalidInput(f"'{out / TASKS}' holds another task set ({len(stored)} task(s)) than this run's "
                               f"--tasks {len(task_dicts)} --seed {settings['seed']}: resume with the --tasks and "
                               "--seed it was made with, or choose another --out")
    stored = read_results(results)
    _check_settings(results, stored, settings)
    _check_methods(results, stored, methods)
    with atomic_path(out / TASKS) as tmp:
        tmp.write_text(json.dumps(task_dicts))
    done = {r["key"] for r in read_results(results, repair=True) if "key" in r}
    return results, done


def _progress(total, initial, enabled):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="trial", disable=None, dynamic_ncols=True)


def run_bench(tasks, methods, out, *, seed=0, backend="fake", executor="process", workers=1, scheduler=None,
              resume=False, duration=DURATION_S, max_regrasps=MAX_REGRASPS, regrasp_on=REGRASP_ON,
              error_window_mm=ERROR_WINDOW_MM, progress=True, trial_fn=run_trial):
    """Run every (task, method) trial not yet in ``OUT/results.jsonl``.

    Parameters
    ----------
    tasks : list of Task
    methods : sequence of str
        From ``METHODS``.
    out : str or Path
    seed : int
    backend : {"fake", "mujoco", "sweep"}
    executor : {"process", "dask", "scheduler"}
    workers : int
        Processes of the pool or LocalCluster.
    scheduler : str, optional
        Address of an existing Dask scheduler (``executor="scheduler"``).
    resume : bool
    duration : float
        Loop time limit of each trial (simulated s).
    max_regrasps : int
        Regrasps each trial's loop may make (0-10).
    regrasp_on : str or sequence of str
        The stops a regrasp may follow (comma-separated;
        :attr:`shapegrasp.shaping.LoopConfig.regrasp_on`).
    error_window_mm : float
        :attr:`shapegrasp.shaping.LoopConfig.error_window_mm` of each
        trial's loop (0: each finger's error on its path).
    progress : bool
        A progress bar on stderr (tqdm).
    trial_fn : callable
        ``trial_fn(task_dict, method, seed, backend, duration, max_regrasps=, regrasp_on=, error_window_mm=)
        -> record``
        (importable by the workers); the record has ``key``, ``method``
        and the :data:`SETTINGS` it ran with.

    Returns
    -------
    list of dict
        Every record in the results file, this run's and earlier ones.
    """
    methods = list(methods)
    _check(methods, executor, workers)
    if backend not in BACKENDS:
        raise InvalidInput(f"{backend!r} is not a back end, must be one of {', '.join(BACKENDS)}")
    tasks = [t if isinstance(t, Task) else Task.from_dict(t) for t in tasks]
    max_regrasps, regrasp_on, window = check_loop_options(max_regrasps, regrasp_on, error_window_mm)
    loop = {"max_regrasps": max_regrasps, "regrasp_on": regrasp_on, "error_window_mm": window}
    settings = {"seed": seed, "backend": backend, "duration": float(duration), **loop}
    existed = {path: path.exists() for path in (Path(out), Path(out) / TASKS)}
    results, done = _prepare(out, tasks, resume, methods, settings)
    todo = [(t.to_dict(), m) for t in tasks for m in methods if trial_key(t.id, m, seed) not in done]
    total = len(tasks) * len(methods)
    bar = _progress(total, total - len(todo), progress)
    created = not results.exists()
    sink = _Appender(results)
    try:
        if executor == "process":
            _run_pool(todo, seed, backend, duration, loop, workers, trial_fn, sink, bar)
        else:
            _run_dask(todo, seed, backend, duration, loop, workers, scheduler if executor == "scheduler" else None,
                      trial_fn, sink, bar)
    except BaseException:
        sink.close()
        if created and results.stat().st_size == 0:  # nothing ran: leave nothing that would need --resume
            results.unlink()
            for path, was in reversed(existed.items()):  # the task list and the folder, if this run made them
                with contextlib.suppress(OSError):
                    if not was:
                        path.rmdir() if path.is_dir() else path.unlink()
        raise
    finally:
        sink.close()
        if bar is not None:
            bar.close()
    return read_results(results)


def _lost(task, method, seed, backend, duration, loop, exc):
    """The record of a trial whose worker died."""
    return {"key": trial_key(task["id"], method, seed), "task": task["id"], "method": method, "seed": seed,
            "backend": backend, "duration": float(duration), **loop, "object": task["object"],
            "object_family": task["object_family"], "target_family": task["target_family"],
            "scene_seed": task["scene_seed"], "stop_reason": "crashed",
            "stop_message": f"its worker died: {type(exc).__name__}: {exc}", "error": repr(exc), "success": False,
            "initial_global_mse": None, "final_global_mse": None, "mse_ratio": None, "found_hidden": None}


def _emit(record, sink, bar):
    sink.write(record)
    if bar is not None:
        bar.update(1)
        bar.set_postfix_str(f"{record['task']} {record['method']}: {record['stop_reason']}", refresh=False)


def _run_pool(todo, seed, backend, duration, loop, workers, trial_fn, sink, bar):
    if workers == 1:
        for task, method in todo:
            _emit(trial_fn(task, method, seed, backend, duration, **loop), sink, bar)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from concurrent.futures.process import BrokenProcessPool

    # spawn, not fork: the parent may hold threads (tqdm's monitor, BLAS), and forking them is unsafe.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(trial_fn, task, method, seed, backend, duration, **loop) for task, method in todo]
        try:
            for future in as_completed(futures):
                _emit(future.result(), sink, bar)
        except BrokenProcessPool:
            raise ShapeGraspError("a worker process died (killed, or a crash in native code); the finished trials "
                                  "are saved: run again with --resume") from None
        except BaseException:  # Ctrl-C, SIGTERM: start no more trials (the running ones end; --resume redoes them)
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _run_dask(todo, seed, backend, duration, loop, workers, address, trial_fn, sink, bar):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise MissingDependency("--dask and --scheduler need Dask: pip install 'shapegrasp[bench]'") from None
    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise InvalidInput(f"cannot reach the Dask scheduler at '{address}': {exc}") from None
    try:
        futures = {client.submit(trial_fn, task, method, seed, backend, duration, **loop, pure=False): (task, method)
                   for task, method in todo}
        for future in as_completed(futures):
            try:
                record = future.result()
            except Exception as exc:  # the trial never raises: its worker died (Dask's KilledWorker), record it
                task, method = futures[future]
                record = _lost(task, method, seed, backend, duration, loop, exc)
            _emit(record, sink, bar)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
