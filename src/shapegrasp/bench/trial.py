"""One benchmark trial: a task, a method, a seed -> one flat result record.

Methods
-------
``paper``, ``reach``
    The entry point's own selection with that method.
``random``
    A configuration drawn uniformly from the hand's ``config_bounds`` until
    the fingers can touch the object (at most 50 draws).
``spaced``
    F3 pointing at the largest peak of ``D = Ci - Cd`` (seen from the palm
    centre), fingers 120 deg apart (spread 60 deg).
``oracle``
    The hidden configuration of a reachable task; otherwise the best (lowest
    final global MSE) of the top ``ORACLE_TOP_K`` candidates of ``reach``'s
    ranking, each simulated in full.

Seeds: the scene of every trial of a task comes from ``Task.scene_seed``,
the same for every method (same placement, same camera noise); a method's
own randomness (``random``) from ``(task, method, seed)``. Nothing else is
random, so a trial's numbers do not depend on which process ran it; only
the measured wall times (``TIMING_FIELDS``) do.

Back ends: every trial runs through the project's entry point,
:func:`shapegrasp.experiment.run_simulation` (``backend="fake"`` or
``"mujoco"``; ``"sweep"`` is MuJoCo with the projected camera of
:mod:`shapegrasp.bench.sweep`); a forced configuration goes in as
its ``config``, with ``max_regrasps`` regrasps allowed (``MAX_REGRASPS``,
1, by default) after the stops in ``regrasp_on`` (``REGRASP_ON``:
``diverging``; :class:`shapegrasp.shaping.LoopConfig`). A task's
``scene_overrides`` change the fake scene's model
(:meth:`shapegrasp.fakesim.FakeScene.reconfigure`) when the loop starts
(fake back end only).

A trial never raises: an exception is recorded with ``stop_reason``
``"crashed"``; a simulator instability is the loop's ``"unstable"``.
"""

import time
import traceback
import warnings

import numpy as np

from ..contours import wrap_deg
from .tasks import Task, seed_of, load_object

__all__ = ["METHODS", "run_trial", "trial_key", "found_hidden", "check_loop_options", "TIMING_FIELDS",
           "SUCCESS_RATIO", "FOUND_TOLERANCE_DEG", "ORACLE_TOP_K", "MAX_REGRASPS", "REGRASP_ON", "ERROR_WINDOW_MM"]

METHODS = ("paper", "reach", "random", "spaced", "oracle")
SUCCESS_RATIO = 0.5  # success: final global MSE <= SUCCESS_RATIO * initial
FOUND_TOLERANCE_DEG = 10.0  # a method found the hidden grasp: every finger direction within this
ORACLE_TOP_K = 3
RANDOM_DRAWS = 50
DURATION_S = 10.0
MAX_REGRASPS = 1  # each trial's loop may regrasp once (shapegrasp.shaping: regrasp_above, no progress, diverging)
REGRASP_ON = "diverging"  # the stops a regrasp may follow, comma-separated (LoopConfig.regrasp_on)
ERROR_WINDOW_MM = 0.0  # each finger's error on its path (LoopConfig.error_window_mm)
SWEEP_VALIDATE_EVERY = 30  # frames between checks of the projected camera against the rendered one
TIMING_FIELDS = ("selection_ms", "wall_seconds", "real_time_factor", "loop_wall_seconds")


def trial_key(task_id, method, seed):
    """The key a trial is stored and resumed under."""
    return f"{task_id}|{method}|{seed}"


def check_loop_options(max_regrasps, regrasp_on, error_window_mm=ERROR_WINDOW_MM):
    """``(max_regrasps, regrasp_on, error_window_mm)`` checked as :class:`shapegrasp.shaping.LoopConfig` checks
    them, ``regrasp_on`` as the records keep it (comma-separated, in ``REGRASP_STOPS``' order: a set)."""
    from ..errors import InvalidInput
    from ..shaping import REGRASP_STOPS, LoopConfig, regrasp_stops

    if isinstance(max_regrasps, np.integer):
        max_regrasps = int(max_regrasps)
    try:
        names = regrasp_stops(regrasp_on) if isinstance(regrasp_on, str) else tuple(n.strip() for n in regrasp_on)
        config = LoopConfig(max_regrasps=max_regrasps, regrasp_on=names)
    except (TypeError, AttributeError):
        raise InvalidInput(f"regrasp_on must be stop reasons separated by commas, got {regrasp_on!r}") from None
    try:
        window = LoopConfig(error_window_mm=error_window_mm).error_window_mm
    except InvalidInput as exc:
        raise InvalidInput(str(exc).replace("error_window_mm", "error_window_mm (--error-window-mm)", 1)) from None
    return config.max_regrasps, ",".join(r for r in REGRASP_STOPS if r in config.regrasp_on), window


def finger_directions(config):
    """Image angles of F1, F2, F3's directions from the palm for a ``yaw_deg``/``spread_deg`` config."""
    yaw, phi = float(config["yaw_deg"]), 180.0 - float(config["spread_deg"])
    return np.array([yaw + phi, yaw - phi, yaw])  # world yaw - phi is image yaw + phi


def found_hidden(config, hidden, tolerance_deg=FOUND_TOLERANCE_DEG):
    """Whether `config` puts the three fingers along the hidden grasp's directions, in any labelling."""
    if config is None or hidden is None:
        return None
    a, b = finger_directions(config), finger_directions(hidden)
    from itertools import permutations

    best = min(max(abs(wrap_deg(a[i] - b[j])) for i, j in zip(range(3), perm)) for perm in permutations(range(3)))
    return bool(best <= tolerance_deg)


# -- the scene's first view -----------------------------------------------------
class _View:
    """What the methods see before choosing: the first frame's contour and the camera geometry."""

    def __init__(self, contour, centroid, px_per_mm, palm_center):
        self.contour, self.centroid = contour, centroid
        self.px_per_mm, self.palm_center = px_per_mm, palm_center


def _scene_inputs(task, backend):
    """``(object, backend)`` of a task on a back end."""
    obj = load_object(task.object)
    if task.scene_overrides and backend != "fake":
        from ..errors import InvalidInput

        raise InvalidInput(f"task '{task.id}' has fake-scene settings; run it with the fake back end")
    return obj, "mujoco" if backend == "sweep" else backend


def _first_view(task, backend):
    """The first frame of the task's scene, segmented as the entry point does."""
    from ..experiment import SETTLE_SECONDS, make_scene
    from ..segmentation import extract_object
    from ..simulation import SimConfig

    obj, scene_backend = _scene_inputs(task, backend)
    scene = make_scene(scene_backend, obj, SimConfig(), task.scene_seed)
    scene.settle(SETTLE_SECONDS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        region = extract_object(scene.camera.peek()[1], scene.object_click_px())
    return _View(region.contour, region.centroid, scene.px_per_mm, scene.palm_center_px)


def _desired(task, view):
    from ..experiment import parse_target

    return parse_target(task.target_array(), view.contour, view.centroid)


def _no_grasp(view, desired, exc, config, selection_ms=None):
    """The record of a method that found no grasp the hand can make: the object is left as it is."""
    from ..polar import polar_profile

    d = polar_profile(view.contour, view.centroid).r - polar_profile(desired, view.centroid).r
    mse = float(np.mean(d**2))
    return {"initial_global_mse": mse, "final_global_mse": mse, "stop_reason": "no_grasp", "stop_message": str(exc),
            "config": config, "selection_ms": selection_ms}


# -- choosing a configuration --------------------------------------------------------
def _touches(view, desired, config):
    from ..errors import NoValidGrasp
    from ..selection import grasp_at

    try:
        grasp_at(view.contour, desired, center=view.centroid, config=config, px_per_mm=view.px_per_mm,
                 palm_center=view.palm_center)
    except NoValidGrasp:
        return False
    return True


def _random_config(task, view, desired, seed):
    from .. import hands
    from ..errors import NoValidGrasp

    bounds = hands.load("barrett").config_bounds(90.0)  # the default min_spread_deg
    rng = np.random.default_rng(seed_of(task.id, "random", seed))
    for _ in range(RANDOM_DRAWS):
        config = {k: float(np.round(rng.uniform(lo, hi), 2)) for k, (lo, hi) in sorted(bounds.items())}
        if _touches(view, desired, config):
            return config
    raise NoValidGrasp(f"no random configuration of {RANDOM_DRAWS} touches the object", "unreachable")


def _spaced_config(view, desired):
    from ..polar import polar_profile

    prof_i = polar_profile(view.contour, view.centroid, 1.0)
    prof_d = polar_profile(desired, view.centroid, 1.0)
    k = int(np.argmax(prof_i.r - prof_d.r))
    peak = prof_i.points()[k]
    yaw = np.rad2deg(np.arctan2(peak[1] - view.palm_center[1], peak[0] - view.palm_center[0]))
    return {"yaw_deg": wrap_deg(yaw), "spread_deg": 60.0}


def _ranked_configs(view, desired, k):
    """Configs of the top-`k` grasps of ``reach``'s ranking."""
    from ..selection import select_grasp

    grasp = select_grasp(view.contour, desired, center=view.centroid, method="reach", px_per_mm=view.px_per_mm,
                         palm_center=view.palm_center)
    return [dict(opt.config) for opt in grasp.ranked[:k] if opt.config]


# -- running ------------------------------------------------------------------------
SUMMARY_FIELDS = ("initial_global_mse", "final_global_mse", "best_global_mse", "stop_reason", "stop_message",
                  "selection_ms", "sim_seconds", "real_time_factor", "converge_time_s", "final_drift_px",
                  "final_rotation_deg", "final_iou", "final_chamfer_mm", "loop_wall_seconds", "config", "grasp")


def _once(task, method, config, backend, duration, loop):
    """One run of the project's simulation entry point (``sweep``: MuJoCo with the projected camera)."""
    from ..errors import NoValidGrasp
    from ..experiment import run_simulation
    from ..shaping import LoopConfig, regrasp_stops

    obj, scene_backend = _scene_inputs(task, backend)
    max_regrasps, regrasp_on, window = loop
    extra, cams = {}, []
    if backend == "sweep":
        from .sweep import ProjectedCamera

        def wrap(camera, scene):
            cams.append(ProjectedCamera(scene.sim, SWEEP_VALIDATE_EVERY))
            return cams[-1]

        extra["wrap_camera"] = wrap
    elif task.scene_overrides:

        def wrap(camera, scene):  # the fake scene's settings, from the start of the loop
            scene.reconfigure(**task.scene_overrides)
            return camera

        extra["wrap_camera"] = wrap
    try:
        summary = run_simulation(obj, task.target_array(), method=method, config=config, backend=scene_backend,
                                 seed=task.scene_seed, duration=duration, out=None, video=False, progress=False,
                                 max_regrasps=max_regrasps,
                                 loop=LoopConfig(regrasp_on=regrasp_stops(regrasp_on), error_window_mm=window),
                                 **extra)
    except NoValidGrasp as exc:
        view = _first_view(task, backend)
        return _no_grasp(view, _desired(task, view), exc, config)
    out = {k: summary.get(k) for k in SUMMARY_FIELDS}
    grasp = (summary.get("grasp") or {}).get("grasp")  # the chosen grasp, without the ranking and candidates
    out["grasp"] = grasp
    if cams and cams[-1].validation:
        v = np.array([row[1:] for row in cams[-1].validation])
        out.update({"sweep_chamfer_px": float(v[:, 0].mean()), "sweep_iou_min": float(v[:, 1].min())})
    return out


def _oracle(task, seed, backend, duration, loop):
    if task.hidden_config is not None:
        out = _once(task, "reach", dict(task.hidden_config), backend, duration, loop)
        out["oracle_candidates"] = 1
        return out
    from ..errors import NoValidGrasp

    view = _first_view(task, backend)
    desired = _desired(task, view)
    t0 = time.perf_counter()
    try:
        configs = _ranked_configs(view, desired, ORACLE_TOP_K)
    except NoValidGrasp as exc:
        return _no_grasp(view, desired, exc, None)
    ranking_ms = 1e3 * (time.perf_counter() - t0)
    best = None
    for rank, config in enumerate(configs):
        out = _once(task, "reach", config, backend, duration, loop)
        out["oracle_rank"] = rank
        if out.get("final_global_mse") is not None and (best is None or out["final_global_mse"] <
                                                        best["final_global_mse"]):
            best = out
    if best is None:
        return _no_grasp(view, desired, NoValidGrasp("no candidate of reach's ranking could run", "unreachable"),
                         None)
    best["oracle_candidates"] = len(configs)
    best["selection_ms"] = ranking_ms
    return best


def _trial(task, method, seed, backend, duration, loop):
    from ..errors import InvalidInput, NoValidGrasp

    if method not in METHODS:
        raise InvalidInput(f"{method!r} is not a benchmark method, must be one of {', '.join(METHODS)}")
    if method == "oracle":
        return _oracle(task, seed, backend, duration, loop)
    if method in ("paper", "reach"):
        return _once(task, method, None, backend, duration, loop)
    view = _first_view(task, backend)
    desired = _desired(task, view)
    t0 = time.perf_counter()
    try:
        config = _random_config(task, view, desired, seed) if method == "random" else _spaced_config(view, desired)
    except NoValidGrasp as exc:
        return _no_grasp(view, desired, exc, None)
    choose_ms = 1e3 * (time.perf_counter() - t0)
    out = _once(task, "reach", config, backend, duration, loop)
    out["selection_ms"] = choose_ms
    return out


def run_trial(task, method, seed=0, backend="fake", duration=DURATION_S, max_regrasps=MAX_REGRASPS,
              regrasp_on=REGRASP_ON, error_window_mm=ERROR_WINDOW_MM):
    """Run one trial; never raises (see the module docstring).

    Parameters
    ----------
    task : Task or dict
    method : str
        One of ``METHODS``.
    seed : int
        The benchmark seed (the method's own randomness).
    backend : {"fake", "mujoco", "sweep"}
        ``sweep``: MuJoCo with the projected camera
        (:mod:`shapegrasp.bench.sweep`).
    duration : float
        Loop time limit (simulated s).
    max_regrasps : int
        Regrasps the loop may make (0-10).
    regrasp_on : str or sequence of str
        The stops a regrasp may follow (comma-separated, or a sequence;
        :attr:`shapegrasp.shaping.LoopConfig.regrasp_on`).
    error_window_mm : float
        :attr:`shapegrasp.shaping.LoopConfig.error_window_mm` (0: each
        finger's error on its path).

    Returns
    -------
    dict
        A flat, JSON-ready record: ``key``, ``task``, ``method``, ``seed``,
        ``backend``, ``duration``, ``initial_global_mse``,
        ``final_global_mse``, ``mse_ratio``, ``success``, ``stop_reason``,
        ... (see the README's benchmark section).
    """
    task = task if isinstance(task, Task) else Task.from_dict(task)
    wall0 = time.perf_counter()
    record = {"key": trial_key(task.id, method, seed), "task": task.id, "method": method, "seed": seed,
              "backend": backend, "duration": float(duration), "object": task.object,
              "object_family": task.object_family, "target_family": task.target_family, "scene_seed": task.scene_seed,
              "max_regrasps": max_regrasps, "regrasp_on": regrasp_on, "error_window_mm": error_window_mm}
    fields = SUMMARY_FIELDS
    try:
        loop = check_loop_options(max_regrasps, regrasp_on, error_window_mm)
        record["max_regrasps"], record["regrasp_on"], record["error_window_mm"] = loop
        out = _trial(task, method, seed, backend, duration, loop)
        record.update({k: out.get(k) for k in fields})
        record.update({k: v for k, v in out.items() if k.startswith(("oracle_", "sweep_"))})
        record["error"] = None
    except Exception as exc:  # recorded, and the benchmark goes on
        record.update({k: None for k in fields})
        record["stop_reason"] = "crashed"
        record["stop_message"] = f"{type(exc).__name__}: {exc}"
        record["error"] = traceback.format_exc(limit=4)
    ini, fin = record["initial_global_mse"], record["final_global_mse"]
    record["mse_ratio"] = fin / ini if ini and fin is not None else None
    record["success"] = bool(ini is not None and fin is not None and fin <= SUCCESS_RATIO * ini)
    record["found_hidden"] = found_hidden(record["config"], task.hidden_config) if task.hidden_config else None
    record["wall_seconds"] = time.perf_counter() - wall0
    return _jsonable(record)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
