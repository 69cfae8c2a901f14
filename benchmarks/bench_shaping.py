"""The shaping benchmark on a small subset, and the fake scene's speed beside MuJoCo's.

1. Real-time factor of the same closed loop (:func:`shapegrasp.shaping.shape`,
   same task, same selection) on the fake scene (:mod:`shapegrasp.fakesim`)
   and, as the baseline measured in the same run, on the MuJoCo scene
   (``run_simulation``, no video), 3 simulated seconds each.
2. A small benchmark subset (9 tasks: every object x target family once,
   five methods, fake back end, 2 workers) with its methods x metrics
   table and the wall time a trial; the full set is
   ``shapegrasp bench --tasks 100 --out DIR``.

Run: .venv/bin/python benchmarks/bench_shaping.py
"""

import os
import tempfile
import time

from shapegrasp.bench import make_tasks, run_bench, run_trial
from shapegrasp.bench.report import markdown_table

SUBSET_TASKS = 9
METHODS = ["paper", "reach", "random", "spaced", "oracle"]


def _speed():
    task = make_tasks(1, seed=0)[0]
    fake = run_trial(task, "spaced", duration=3.0)
    print(f"fake scene:   real-time factor {fake['real_time_factor']:6.1f}  ({fake['sim_seconds']:.1f} s simulated, "
          f"{fake['wall_seconds']:.2f} s wall with setup; {task.object}, {fake['stop_reason']})")
    try:
        from shapegrasp.experiment import run_simulation

        t0 = time.perf_counter()
        s = run_simulation(duration=3.0, video=False)
        print(f"MuJoCo scene: real-time factor {s['real_time_factor']:6.2f}  ({s['sim_seconds']:.1f} s simulated, "
              f"{time.perf_counter() - t0:.2f} s wall with setup; sponge-disk demo task, the baseline)")
    except Exception as exc:  # MuJoCo or its GL back end missing: say so, keep going
        print(f"MuJoCo scene: not measured ({type(exc).__name__}: {exc})")


def main():
    _speed()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        tasks = make_tasks(SUBSET_TASKS, seed=0)
        t1 = time.perf_counter()
        records = run_bench(tasks, METHODS, out, workers=min(2, os.cpu_count() or 1), progress=False)
        wall = time.perf_counter() - t1
    print(f"\n{SUBSET_TASKS} tasks made in {t1 - t0:.1f} s; {len(records)} trials in {wall:.1f} s wall "
          f"({wall / len(records):.2f} s a trial on {min(2, os.cpu_count() or 1)} workers)\n")
    print(markdown_table(records))


if __name__ == "__main__":
    main()
