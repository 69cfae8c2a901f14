"""One benchmark trial: a task, a method, a seed -> one flat result record.

Methods
-------
``paper``, ``reach``
    :func:`shapegrasp.select_grasp` with that method, aligned on the real
    finger lines.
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

Back ends: with the project's simulation entry point
(:func:`shapegrasp.experiment.run_simulation` taking ``backend`` and
``config``), trials run through it; until then (or for tasks with
``scene_overrides``) the fake back end runs here, on the same loop
(:func:`shapegrasp.shaping.shape`) and the same selection.

A trial never raises: an exception is recorded with ``stop_reason``
``"crashed"``; a simulator instability is the loop's ``"unstable"``.
"""

import inspect
import time
import traceback
import warnings

import numpy as np

from .tasks import ALIGN_S, SETTLE_S, Task, _seed_of, load_object

__all__ = ["METHODS", "run_trial", "trial_key", "found_hidden", "TIMING_FIELDS", "SUCCESS_RATIO",
           "FOUND_TOLERANCE_DEG", "ORACLE_TOP_K"]

METHODS = ("paper", "reach", "random", "spaced", "oracle")
SUCCESS_RATIO = 0.5  # success: final global MSE <= SUCCESS_RATIO * initial
FOUND_TOLERANCE_DEG = 10.0  # a method found the hidden grasp: every finger direction within this
ORACLE_TOP_K = 3
RANDOM_DRAWS = 50
DURATION_S = 10.0
SWEEP_VALIDATE_EVERY = 30  # frames between checks of the projected camera against the rendered one
TIMING_FIELDS = ("selection_ms", "wall_seconds", "real_time_factor", "loop_wall_seconds")


def trial_key(task_id, method, seed):
    """The key a trial is stored and resumed under."""
    return f"{task_id}|{method}|{seed}"


def _wrap(angle_deg):
    return float((angle_deg + 180.0) % 360.0 - 180.0)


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

    best = min(max(abs(_wrap(a[i] - b[j])) for i, j in zip(range(3), perm)) for perm in permutations(range(3)))
    return bool(best <= tolerance_deg)


def _api():
    """The project's entry points, if they take what the benchmark needs: ``(run_simulation, grasp_at)``."""
    from .. import experiment, selection

    run = experiment.run_simulation
    params = inspect.signature(run).parameters
    run = run if {"backend", "config", "method"} <= set(params) else None
    return run, getattr(selection, "grasp_at", None)


# -- the scene's first view -----------------------------------------------------
class _View:
    """What the methods see before choosing: the first frame's contour and the camera geometry."""

    def __init__(self, contour, centroid, px_per_mm, palm_center):
        self.contour, self.centroid = contour, centroid
        self.px_per_mm, self.palm_center = px_per_mm, palm_center


def _fake_scene(task):
    from ..fakesim import FakeConfig, FakeScene

    scene = FakeScene(load_object(task.object), FakeConfig(**task.scene_overrides), rng=task.scene_seed)
    scene.settle(SETTLE_S)
    return scene


def _segment(frame, click):
    from ..segmentation import extract_object

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return extract_object(frame, click)


def _first_view(task, backend):
    if backend == "fake" or task.scene_overrides:
        scene = _fake_scene(task)
        region = _segment(scene.camera.peek()[1], scene.object_click_px())
        return _View(region.contour, region.centroid, scene.px_per_mm, scene.palm_center_px)
    from ..simulation import SimConfig, Simulation

    cfg = SimConfig()
    obj = load_object(task.object)
    if backend == "sweep":
        from .sweep import SWEEP_MATERIAL

        obj = obj.with_material(**SWEEP_MATERIAL)
    sim = Simulation(obj, cfg, rng=task.scene_seed)
    sim.step(int(SETTLE_S / cfg.timestep))
    click = sim.world_to_pixel(sim.object_centroid()[None, :2])[0]
    region = _segment(sim.render(), click)
    palm = tuple(float(v) for v in sim.world_to_pixel(np.zeros((1, 2)))[0])
    return _View(region.contour, region.centroid, sim.px_per_m / 1e3, palm)


# -- grasps for a given configuration -----------------------------------------------
def _line_hit(contour, p, d):
    """Outermost crossing of the line ``p + t d`` with a closed contour, or None."""
    n = np.array([-d[1], d[0]])
    h = (contour - p) @ n
    h2 = np.roll(h, -1)
    idx = np.flatnonzero(h * h2 < 0)
    if len(idx) == 0:
        return None
    lam = h[idx] / (h[idx] - h2[idx])
    pts = contour[idx] + lam[:, None] * (np.roll(contour, -1, axis=0)[idx] - contour[idx])
    return pts[np.argmax((pts - p) @ d)]


def _config_lines_px(config, view):
    """Each finger's line in image pixels: ``(point, outward direction)``."""
    from ..hands.barrett import BarrettHand

    lines = BarrettHand().finger_lines(-np.deg2rad(config["yaw_deg"]), np.deg2rad(180.0 - config["spread_deg"]))
    cx, cy = view.palm_center
    out = {}
    for name, (p, d) in lines.items():
        out[name] = (np.array([cx + view.px_per_mm * 1e3 * p[0], cy - view.px_per_mm * 1e3 * p[1]]),
                     np.array([d[0], -d[1]]))
    return out


def _grasp_for_config(view, desired, config):
    """The grasp a configuration makes (the bench's own, until ``selection.grasp_at`` exists)."""
    from .. import hands
    from ..errors import NoValidGrasp
    from ..polar import polar_profile
    from ..selection import Finger, Grasp, GraspOption

    step = 1.0
    prof_i = polar_profile(view.contour, view.centroid, step)
    prof_d = polar_profile(desired, view.centroid, step)
    x0, y0 = view.centroid
    theta = {}
    for name, (p, d) in _config_lines_px(config, view).items():
        hit = _line_hit(view.contour, p, d)
        if hit is None:
            raise NoValidGrasp(f"{name}'s line misses the object at yaw {config['yaw_deg']:.1f} deg, "
                               f"spread {config['spread_deg']:.1f} deg", "no_contact")
        theta[name] = float(np.round(np.rad2deg(np.arctan2(hit[1] - y0, hit[0] - x0)) % 360.0 / step) * step % 360.0)
    names = ("F1", "F2", "F3")
    ci, cd = prof_i.at([theta[n] for n in names]), prof_d.at([theta[n] for n in names])
    fingers = []
    for name, ri, rd in zip(names, ci, cd):
        c, s = np.cos(np.deg2rad(theta[name])), np.sin(np.deg2rad(theta[name]))
        fingers.append(Finger(name, theta[name], (x0 + ri * c, y0 + ri * s), (x0 + rd * c, y0 + rd * s),
                              float(ri - rd)))
    phi = 180.0 - float(config["spread_deg"])
    total = float(sum(f.delta_r for f in fingers))
    option = GraspOption(theta["F3"], phi, tuple(theta[n] for n in names), total)
    model = hands.load("barrett")
    return Grasp(hand="barrett", theta_c_deg=theta["F3"], phi_deg=phi, total_delta_r=total, fingers=tuple(fingers),
                 commands=model.commands({"theta_c_deg": theta["F3"], "phi_deg": phi}), center=tuple(view.centroid),
                 candidate_theta_deg=np.zeros(0), candidate_delta_r=np.zeros(0), ranked=(option,), valid_grasps=1,
                 initial=prof_i, desired=prof_d, method="config", settings={"step_deg": step})


def _grasp_at(view, desired, config):
    _, grasp_at = _api()
    if grasp_at is None:
        return _grasp_for_config(view, desired, config)
    return grasp_at(view.contour, desired, center=view.centroid, config=config, px_per_mm=view.px_per_mm,
                    palm_center=view.palm_center)


def _aligned_config(grasp, view):
    """The yaw/spread config that puts the real finger lines on a grasp's contacts."""
    from ..errors import InvalidInput, NoValidGrasp
    from ..hands.barrett import BarrettHand

    config = getattr(grasp, "config", None)
    if config:
        return {"yaw_deg": float(config["yaw_deg"]), "spread_deg": float(config["spread_deg"])}
    cx, cy = view.palm_center
    contacts = {f.name: np.array([(f.contact[0] - cx), -(f.contact[1] - cy)]) / (view.px_per_mm * 1e3)
                for f in grasp.fingers}
    try:
        pose = BarrettHand().align(contacts, method="lines")
    except InvalidInput as exc:  # the contacts need a spread the hand does not have
        raise NoValidGrasp(f"the selected grasp cannot be aligned: {exc}", "unreachable") from None
    return {"yaw_deg": _wrap(-np.rad2deg(pose["yaw"])), "spread_deg": float(np.rad2deg(pose["spread"]))}


# -- choosing a configuration --------------------------------------------------------
def _desired(task, view):
    from ..experiment import parse_target

    return parse_target(task.target_array(), view.contour, view.centroid)


def _random_config(task, view, desired, seed):
    from .. import hands
    from ..errors import NoValidGrasp

    model = hands.load("barrett")
    bounds = model.config_bounds() if hasattr(model, "config_bounds") else {"yaw_deg": (-180.0, 180.0),
                                                                              "spread_deg": (0.0, 90.0)}
    rng = np.random.default_rng(_seed_of(task.id, "random", seed))
    for _ in range(RANDOM_DRAWS):
        config = {k: float(np.round(rng.uniform(lo, hi), 2)) for k, (lo, hi) in sorted(bounds.items())}
        try:
            _grasp_at(view, desired, config)
        except NoValidGrasp:
            continue
        return config
    raise NoValidGrasp(f"no random configuration of {RANDOM_DRAWS} touches the object", "no_contact")


def _spaced_config(view, desired):
    from ..polar import polar_profile

    prof_i = polar_profile(view.contour, view.centroid, 1.0)
    prof_d = polar_profile(desired, view.centroid, 1.0)
    d = prof_i.r - prof_d.r
    k = int(np.argmax(d))
    peak = prof_i.points()[k]
    yaw = np.rad2deg(np.arctan2(peak[1] - view.palm_center[1], peak[0] - view.palm_center[0]))
    return {"yaw_deg": _wrap(yaw), "spread_deg": 60.0}


def _ranked_configs(view, desired, k):
    """Configs of the top-`k` grasps of ``reach``'s ranking (``paper``'s when ``reach`` is not there)."""
    from ..selection import METHODS as SELECTION_METHODS
    from ..selection import select_grasp

    method = "reach" if "reach" in SELECTION_METHODS else "paper"
    grasp = select_grasp(view.contour, desired, center=view.centroid, method=method)
    configs = []
    for rank in range(min(k, len(grasp.ranked))):
        opt = grasp.ranked[rank]
        config = getattr(opt, "config", None)
        configs.append(dict(config) if config else _aligned_config(grasp.option(rank), view))
    return configs


# -- running ------------------------------------------------------------------------
def _no_grasp(view, desired, exc, config, selection_ms=None):
    """The record of a method that found no grasp the hand can make: the object is left as it is."""
    from ..polar import polar_profile

    d = polar_profile(view.contour, view.centroid).r - polar_profile(desired, view.centroid).r
    mse = float(np.mean(d**2))
    return {"initial_global_mse": mse, "final_global_mse": mse, "stop_reason": "no_grasp", "stop_message": str(exc),
            "config": config, "selection_ms": selection_ms}


def _iou_chamfer(final, desired, size, px_per_mm):
    import cv2
    from scipy.spatial import cKDTree

    w, h = size
    masks = []
    for c in (final, desired):
        m = np.zeros((h, w), np.uint8)
        cv2.fillPoly(m, [np.round(np.asarray(c) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
        masks.append(m.astype(bool))
    union = (masks[0] | masks[1]).sum()
    iou = float((masks[0] & masks[1]).sum() / union) if union else None
    a, b = np.asarray(final, float), np.asarray(desired, float)
    chamfer_px = 0.5 * (cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())
    return iou, float(chamfer_px / px_per_mm)


def _run_fake(task, method, config, duration):
    """The fake back end run here: segmentation, selection (or a forced config), alignment, the loop."""
    from ..errors import NoValidGrasp
    from ..selection import select_grasp
    from ..shaping import LoopConfig, shape

    scene = _fake_scene(task)
    region = _segment(scene.camera.peek()[1], scene.object_click_px())
    view = _View(region.contour, region.centroid, scene.px_per_mm, scene.palm_center_px)
    desired = _desired(task, view)
    t0 = time.perf_counter()
    try:
        if config is None:
            grasp = select_grasp(view.contour, desired, center=view.centroid, method=method)
            config = _aligned_config(grasp, view)
        else:
            grasp = _grasp_at(view, desired, config)
    except NoValidGrasp as exc:
        return _no_grasp(view, desired, exc, config, 1e3 * (time.perf_counter() - t0))
    selection_ms = 1e3 * (time.perf_counter() - t0)
    scene.hand.set_yaw(-np.deg2rad(config["yaw_deg"]))
    scene.hand.set_spread(np.deg2rad(config["spread_deg"]))
    scene.settle(ALIGN_S)
    wall0 = time.perf_counter()
    result = shape(scene.camera, scene.hand, grasp, LoopConfig(duration=duration), health_check=scene.check)
    loop_wall = time.perf_counter() - wall0
    log = result.log.arrays()
    n = len(log["t"])
    sim_s = float(log["t"][-1]) if n else 0.0
    out = {"initial_global_mse": float(np.mean(grasp.difference**2)),
           "final_global_mse": float(log["global_mse"][-1]) if n else None,
           "stop_reason": result.stop_reason, "stop_message": result.message, "config": config,
           "selection_ms": selection_ms, "sim_seconds": sim_s, "loop_wall_seconds": loop_wall,
           "real_time_factor": sim_s / loop_wall if loop_wall > 0 else None,
           "converge_time_s": sim_s if result.stop_reason == "converged" else None,
           "final_drift_px": float(np.hypot(*log["drift_px"][-1])) if n else None,
           "final_rotation_deg": scene.object_pose()["rotation_deg"]}
    if result.final_contour is not None:
        out["final_iou"], out["final_chamfer_mm"] = _iou_chamfer(result.final_contour, desired, scene.frame_size,
                                                                 scene.px_per_mm)
    return out


def _run_api(run, task, method, config, backend, duration):
    """A trial through the project's simulation entry point (``sweep``: MuJoCo, projected camera, coarse flex)."""
    from ..errors import NoValidGrasp

    extra, cams = {}, []
    if backend == "sweep":
        from .sweep import SWEEP_MATERIAL, ProjectedCamera

        def wrap(camera, sim):
            cams.append(ProjectedCamera(sim, SWEEP_VALIDATE_EVERY))
            return cams[-1]

        extra = {"wrap_camera": wrap, "material": dict(SWEEP_MATERIAL)}
    try:
        summary = run(load_object(task.object), task.target_array(), method=method, config=config,
                      backend="mujoco" if backend == "sweep" else backend, seed=task.scene_seed, duration=duration,
                      out=None, video=False, progress=False, **extra)
    except NoValidGrasp as exc:
        view = _first_view(task, backend)
        return _no_grasp(view, _desired(task, view), exc, config)
    grasp = summary.get("grasp") or {}
    used = grasp.get("config") or config
    if used is None and "alignment" in summary:
        al = summary["alignment"]
        used = {"yaw_deg": _wrap(-al["yaw_deg"]), "spread_deg": 180.0 - al["phi_deg"]}
    out = {k: summary.get(k) for k in ("initial_global_mse", "final_global_mse", "stop_reason", "stop_message",
                                       "selection_ms", "sim_seconds", "real_time_factor", "converge_time_s",
                                       "final_drift_px", "final_rotation_deg", "final_iou", "final_chamfer_mm",
                                       "loop_wall_seconds")}
    out["config"] = {k: float(v) for k, v in used.items()} if used else None
    if cams and cams[-1].validation:
        v = np.array([row[1:] for row in cams[-1].validation])
        out.update({"sweep_chamfer_px": float(v[:, 0].mean()), "sweep_iou_min": float(v[:, 1].min())})
    return out


def _once(task, method, config, backend, duration):
    run, _ = _api()
    if run is not None and not task.scene_overrides:
        return _run_api(run, task, method if method in ("paper", "reach") else "reach", config, backend, duration)
    if backend != "fake":
        from ..errors import InvalidInput

        raise InvalidInput(f"the {backend} back end needs shapegrasp.experiment.run_simulation(backend=..., "
                           "config=...), which this shapegrasp does not have yet")
    return _run_fake(task, method if config is None else None, config, duration)


def _choose(task, method, seed, backend):
    """The config a baseline forces, or None to let the entry point select with `method`."""
    if method in ("paper", "reach"):
        return None
    view = _first_view(task, backend)
    desired = _desired(task, view)
    if method == "random":
        return _random_config(task, view, desired, seed)
    if method == "spaced":
        return _spaced_config(view, desired)
    raise AssertionError(method)


def _oracle(task, seed, backend, duration):
    if task.hidden_config is not None:
        out = _once(task, "oracle", dict(task.hidden_config), backend, duration)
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
        out = _once(task, "oracle", config, backend, duration)
        out["oracle_rank"] = rank
        ok = out.get("final_global_mse") is not None
        if best is None or (ok and (best.get("final_global_mse") is None
                                    or out["final_global_mse"] < best["final_global_mse"])):
            best = out
    best["oracle_candidates"] = len(configs)
    best["selection_ms"] = ranking_ms
    return best


def run_trial(task, method, seed=0, backend="fake", duration=DURATION_S):
    """Run one trial; never raises (see the module docstring).

    Parameters
    ----------
    task : Task or dict
    method : str
        One of ``METHODS``.
    seed : int
        The benchmark seed (the method's own randomness).
    backend : {"fake", "mujoco", "sweep"}
        ``sweep``: MuJoCo with the projected camera and a coarse flex
        (:mod:`shapegrasp.bench.sweep`).
    duration : float
        Loop time limit (simulated s).

    Returns
    -------
    dict
        A flat, JSON-ready record: ``key``, ``task``, ``method``, ``seed``,
        ``initial_global_mse``, ``final_global_mse``, ``mse_ratio``,
        ``success``, ``stop_reason``, ... (see the README's benchmark
        section).
    """
    task = task if isinstance(task, Task) else Task.from_dict(task)
    wall0 = time.perf_counter()
    record = {"key": trial_key(task.id, method, seed), "task": task.id, "method": method, "seed": seed,
              "backend": backend, "object": task.object, "object_family": task.object_family,
              "target_family": task.target_family, "scene_seed": task.scene_seed}
    fields = ("initial_global_mse", "final_global_mse", "stop_reason", "stop_message", "config", "selection_ms",
              "sim_seconds", "real_time_factor", "loop_wall_seconds", "converge_time_s", "final_drift_px",
              "final_rotation_deg", "final_iou", "final_chamfer_mm")
    try:
        if method not in METHODS:
            from ..errors import InvalidInput

            raise InvalidInput(f"{method!r} is not a benchmark method, must be one of {', '.join(METHODS)}")
        if method == "oracle":
            out = _oracle(task, seed, backend, duration)
        else:
            from ..errors import NoValidGrasp

            try:
                config = _choose(task, method, seed, backend)
            except NoValidGrasp as exc:
                view = _first_view(task, backend)
                out = _no_grasp(view, _desired(task, view), exc, None)
            else:
                out = _once(task, method, config, backend, duration)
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
