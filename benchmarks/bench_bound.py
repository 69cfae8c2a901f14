"""How far three finger dents could go at best on the shaping benchmark's tasks: an upper bound, not a method.

Issue 10 asks that 90% of the benchmark's runs halve the global error. This
script computes, for each task of a benchmark task set, the smallest global
error that three elastic dents could leave, under a model kinder than any
real run:

- each dent has the fake scene's shape (a Gaussian of ``SIGMA_MM`` arc
  sigma at the object's mean radius) and acts radially on the profile
  error ``D`` (initial minus desired polar profile, about the object's
  centre);
- the dents' depths are the least-squares best for ``D`` (non-negative:
  a finger only pushes; at the BH-262's touches, at most the finger's
  remaining travel), found exactly;
- the object is held still (no drift, no turn), and forces are unlimited.

Two bounds are printed, per target family:

- ``anywhere``: three dents centred anywhere on the outline (every triple
  of a 4 deg grid of angles);
- ``BH-262``: the dents where the BH-262's three fingers touch the object,
  each on its real path (a 4 deg grid of yaw and spread), only where every
  finger meets the outline within its travel; a dent's depth is scaled by
  the cosine between the finger's path and the radial direction.

A task is "halvable" when its bound is at most half its initial error. With
a benchmark's ``results.jsonl`` (``shapegrasp bench --out DIR``) the script
also counts how many of the halvable tasks that run halved, and how many it
halved in all: a run can halve a task the bound calls unhalvable, because
the model's Gaussian dents are not the scene's own (on task seed 0, 3 of
the 56 that ``reach`` halves; README).

Run: .venv/bin/python benchmarks/bench_bound.py [N_TASKS] [TASK_SEED] [RESULTS_JSONL] [--method M]
(defaults 100 tasks, task seed 0, as ``shapegrasp bench``; about 1 min).
"""

import argparse
import collections
import itertools
import json
import sys
import warnings

import numpy as np
from scipy.optimize import lsq_linear

from shapegrasp import hands
from shapegrasp.bench.tasks import load_object, make_tasks
from shapegrasp.errors import InvalidInput
from shapegrasp.experiment import SETTLE_SECONDS, make_scene, parse_target
from shapegrasp.fakesim import FakeConfig
from shapegrasp.polar import polar_profile
from shapegrasp.reach import edges, ray_hits

SIGMA_MM = 12.0  # the fake scene's dent width (arc sigma)
GRID_DEG = 4.0  # dent centres (anywhere) and the hand's yaw and spread (BH-262)
STEP_DEG = 1.0  # profile bins


def _kernels(angles_deg, sigma_deg):
    """``(len(angles), 360 / STEP_DEG)`` Gaussian dents of unit depth centred at `angles_deg`."""
    theta = np.arange(0.0, 360.0, STEP_DEG)
    diff = (theta[None, :] - np.asarray(angles_deg, float)[:, None] + 180.0) % 360.0 - 180.0
    return np.exp(-0.5 * (diff / sigma_deg) ** 2)


def _residual(D, K, upper):
    """The least mean square of ``D - x @ K`` over depths ``0 <= x <= upper``, for the rows of `K` (exact:
    the unconstrained solution when it is within the bounds, else SciPy's bounded least squares)."""
    x = np.linalg.solve(K @ K.T + 1e-9 * np.eye(len(K)), K @ D)
    if not ((x >= 0).all() and (x <= upper).all()):
        x = lsq_linear(K.T, D, bounds=(np.zeros(len(K)), np.maximum(upper, 1e-12))).x
    return float(np.mean((D - x @ K) ** 2))


def bound_anywhere(D, sigma_deg):
    """The best three dents centred anywhere on a ``GRID_DEG`` grid (exact non-negative least squares)."""
    K = _kernels(np.arange(0.0, 360.0, GRID_DEG), sigma_deg)
    G, b = K @ K.T, K @ D
    best = float(np.mean(D**2))
    for i in range(len(K)):  # one dent
        best = min(best, float(np.mean((D - max(b[i] / G[i, i], 0.0) * K[i]) ** 2)))
    for pair in itertools.combinations(range(len(K)), 2):  # two (the third at depth 0)
        p = list(pair)
        x = np.linalg.solve(G[np.ix_(p, p)], b[p])
        if (x >= 0).all():
            best = min(best, float(np.mean((D - x @ K[p]) ** 2)))
    tri = np.array(list(itertools.combinations(range(len(K)), 3)))
    A = G[tri[:, :, None], tri[:, None, :]]
    y = b[tri]
    x = np.linalg.solve(A, y[..., None])[..., 0]
    ok = (x >= 0).all(axis=1)
    reduction = (2 * np.sum(x * y, axis=1) - np.einsum("ti,tij,tj->t", x, A, x)) / len(D)
    if ok.any():
        best = min(best, float(np.mean(D**2)) - float(reduction[ok].max()))
    return best


def bound_hand(D, sigma_deg, contour, center, palm, px_per_mm, model):
    """The best dents where the hand's fingers touch, over its ``GRID_DEG`` configurations within travel."""
    configs = model.config_grid(GRID_DEG, 90.0)
    rays = model.rays(configs, palm, px_per_mm)
    q, f = rays.direction_deg.shape
    origins = rays.anchors[rays.anchor_id].reshape(-1, 2)
    a = np.deg2rad(rays.direction_deg.reshape(-1))
    u = np.column_stack([np.cos(a), np.sin(a)])
    s, _ = ray_hits(edges(contour), origins, u)
    s = s.reshape(q, f)
    lo, hi = rays.travel_px[:, 0], rays.travel_px[:, 1]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(s).all(axis=1) & (s >= lo).all(axis=1) & (s <= hi).all(axis=1)
    best = float(np.mean(D**2))
    for k in np.flatnonzero(ok):
        touch = origins.reshape(q, f, 2)[k] + s[k][:, None] * u.reshape(q, f, 2)[k]
        rel = touch - center
        angle = np.rad2deg(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
        radial = rel / np.linalg.norm(rel, axis=1, keepdims=True)
        incidence = np.abs(np.sum(radial * u.reshape(q, f, 2)[k], axis=1))
        K = _kernels(angle, sigma_deg) * incidence[:, None]
        best = min(best, _residual(D, K, upper=s[k] - lo))
    return best


def read_results(path, tasks, task_seed, method=None):
    """``{task id: success}`` of one method's trials in a bench run's ``results.jsonl`` (`method`'s, or the
    only method's), checked against the task set (the same seed, every task); raises ValueError naming what
    does not match."""
    records = []
    with open(path) as fh:
        lines = fh.read().splitlines()
    for number, line in enumerate(lines, 1):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if number == len(lines):  # a torn last line (a killed run), as `shapegrasp bench --resume` drops it
                continue
            raise ValueError(f"{path}: line {number} is not a JSON record") from None
    if not records or not all(isinstance(r, dict) and {"task", "seed", "method", "success"} <= set(r)
                              for r in records):
        raise ValueError(f"{path} is not a `shapegrasp bench` results.jsonl (no trial records)")
    seeds, methods = {r["seed"] for r in records}, {r["method"] for r in records}
    if seeds != {task_seed}:
        raise ValueError(f"{path} holds trials of task seed {sorted(seeds)}, not {task_seed}")
    if method is not None:
        if method not in methods:
            raise ValueError(f"{path} holds no trial of --method {method}, only of {', '.join(sorted(methods))}")
        records = [r for r in records if r["method"] == method]
    elif len(methods) != 1:
        raise ValueError(f"{path} holds the methods {', '.join(sorted(methods))}: choose one with --method")
    done = {r["task"]: bool(r["success"]) for r in records}
    missing = [t.id for t in tasks if t.id not in done]
    if missing:
        raise ValueError(f"{path} has no trial of {len(missing)} of the {len(tasks)} tasks (first: {missing[0]}); "
                         f"pass the N_TASKS the run was made with")
    return done


def main(n_tasks=100, task_seed=0, results=None, method=None):
    model = hands.load("barrett")
    tasks = [t for t in make_tasks(n_tasks, task_seed) if not t.scene_overrides]
    done = read_results(results, tasks, task_seed, method) if results else {}
    rows = []
    for task in tasks:
        scene = make_scene("fake", load_object(task.object), FakeConfig(), task.scene_seed)
        scene.settle(SETTLE_SECONDS)
        contour = np.asarray(scene.contour_px(), float)
        center = np.asarray(scene.object_click_px(), float)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            desired = np.asarray(parse_target(task.target_array(), contour, center), float)
        initial = polar_profile(contour, center, STEP_DEG)
        D = initial.r - polar_profile(desired, center, STEP_DEG).r
        e0 = float(np.mean(D**2))
        sigma_deg = np.rad2deg(SIGMA_MM * scene.px_per_mm / float(initial.r.mean()))
        anywhere = bound_anywhere(D, sigma_deg) / e0
        hand = bound_hand(D, sigma_deg, contour, center, scene.palm_center_px, scene.px_per_mm, model) / e0
        rows.append((task.id, task.target_family, anywhere, hand, done.get(task.id)))
        print(f"{task.id:40s} {task.target_family:9s} anywhere {anywhere:.3f}  BH-262 {hand:.3f}", flush=True)
    print(f"\n{len(rows)} tasks (task seed {task_seed}); halvable = bound <= 0.5 of the initial global error")
    families = collections.defaultdict(list)
    for row in rows:
        families[row[1]].append(row)
    print("| family | tasks | halvable anywhere | halvable at the BH-262's touches |" +
          (" of those, halved by the run | halved by the run, all |" if done else ""))
    print("| --- | --- | --- | --- |" + (" --- | --- |" if done else ""))
    for name in sorted(families) + ["all"]:
        group = rows if name == "all" else families[name]
        hand_ok = [r for r in group if r[3] <= 0.5]
        line = f"| {name} | {len(group)} | {sum(r[2] <= 0.5 for r in group)} | {len(hand_ok)} |"
        if done:
            line += f" {sum(bool(r[4]) for r in hand_ok)} | {sum(bool(r[4]) for r in group)} |"
        print(line)


def _count(text):
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got '{text}'")
    return int(text)


def _seed(text):
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got '{text}'")
    return int(text)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n_tasks", nargs="?", type=_count, default=100, help="tasks (as `shapegrasp bench --tasks`)")
    parser.add_argument("task_seed", nargs="?", type=_seed, default=0, help="task seed (as `--seed`)")
    parser.add_argument("results", nargs="?", help="a bench run's results.jsonl on those tasks")
    parser.add_argument("--method", help="the method whose trials to count, when the results hold several")
    args = parser.parse_args()
    try:
        main(args.n_tasks, args.task_seed, args.results, args.method)
    except (OSError, ValueError, InvalidInput) as exc:
        sys.exit(f"bench_bound.py: error: {exc}")
