"""The shaping benchmark on a small subset, and the fake scene's speed beside MuJoCo's.

1. Real-time factor of the same closed loop (``run_simulation``, same task,
   no video, 3 simulated seconds) on the fake scene (:mod:`shapegrasp.fakesim`)
   and, as the baseline measured in the same run, on the MuJoCo scene, with
   the time a frame split into the scene's and the loop's.
2. A small benchmark subset (9 tasks: every object x target family once,
   five methods, fake back end, 2 workers) with its methods x metrics
   table and the wall time a trial; the full set is
   ``shapegrasp bench --tasks 100 --out DIR``.

Run: .venv/bin/python benchmarks/bench_shaping.py
"""

import os
import tempfile
import time

from shapegrasp.bench import make_tasks, run_bench
from shapegrasp.bench.report import markdown_table

SUBSET_TASKS = 9
METHODS = ["paper", "reach", "random", "spaced", "oracle"]


def _speed():
    from shapegrasp.experiment import run_simulation

    print(f"{'scene (sponge-disk demo task, 3 s)':40s} {'RTF':>6s} {'scene/frame':>12s} {'loop/frame':>11s} "
          f"{'MSE0':>6s} {'MSE':>6s} stop")
    for label, backend in (("fake (numpy model)", "fake"), ("mujoco (the baseline)", "mujoco")):
        try:
            s = run_simulation(duration=3.0, video=False, backend=backend)
        except Exception as exc:  # MuJoCo or its GL back end missing: say so, keep going
            print(f"{label:40s} not measured ({type(exc).__name__}: {exc})")
            continue
        n = max(s["frames"], 1)
        t = s["timings_s"]
        scene_ms = 1e3 * (t["physics"] + t["render"]) / n
        loop_ms = 1e3 * (t["perception"] + t["control"]) / n
        print(f"{label:40s} {s['real_time_factor']:6.2f} {scene_ms:9.2f} ms {loop_ms:8.2f} ms "
              f"{s['initial_global_mse']:6.1f} {s['final_global_mse']:6.1f} {s['stop_reason']}")
    print("(scene: physics and rendering; loop: segmentation, tracking, metrics and control; a frame is 33.3 ms)")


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
