"""The shaping benchmark: unseen tasks, baselines and an oracle, on a process pool or Dask.

* :mod:`~shapegrasp.bench.tasks`: the task set (objects x targets), from a seed;
* :mod:`~shapegrasp.bench.trial`: one trial of one method, as a flat record;
* :mod:`~shapegrasp.bench.runner`: every trial, resumable, on any executor;
* :mod:`~shapegrasp.bench.report`: tables and plots.

``shapegrasp bench --tasks 100 --out DIR`` runs it from the command line.
"""

from .report import aggregate, write_report
from .runner import EXECUTORS, read_results, run_bench
from .tasks import Task, make_tasks
from .trial import METHODS, run_trial, trial_key

__all__ = ["Task", "make_tasks", "run_trial", "trial_key", "run_bench", "read_results", "aggregate", "write_report",
           "METHODS", "EXECUTORS"]
