"""A whole shaping task in simulation: setup, selection, alignment, loop, outputs.

``run_simulation()`` is what ``shapegrasp simulate`` and ``shapegrasp demo``
run. The camera frame goes through the same perception a real camera's
would: the object is segmented by a click at its projected centre, the
desired contour comes from a file or a built-in spec, the grasp is selected
with :func:`shapegrasp.select_grasp`, the hand is turned and spread, and
:func:`shapegrasp.shaping.shape` closes the loop.

Target specs
------------
* a JSON contour or a mask image, in the camera's image pixels;
* ``dent:at=A/B/C,depth=D[,width=W]``: the object's own contour pushed in by
  ``D`` px (Gaussian, ``W`` deg wide, 10 by default) at image angles ``A``,
  ``B``, ``C``; always reachable by pushing.
"""

import json
import os
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import hands, soft_objects
from ._files import atomic_path, check_output_folder, output_folder
from .contours import contains
from .errors import InvalidInput, NoValidGrasp
from .reach import ReachSettings
from .segmentation import extract_object
from .selection import grasp_at, select_grasp
from .runrecord import RunRecord
from .shaping import LoopConfig, shape
from .shapes import parse_target, principal_pose  # parse_target re-exported: experiment.parse_target is public

__all__ = ["run_simulation", "replay", "summarize", "parse_target", "finger_paths", "make_scene", "Recorder",
           "DEFAULT_TARGET", "ready_angles", "clear_angles"]

DEFAULT_TARGET = "dent:at=30/150/270,depth=12,width=20"
SETTLE_SECONDS = 0.4  # (s) let the object rest before the first frame
ALIGN_SECONDS = 1.2  # (s) for the yaw and spread to reach their targets
SNAPSHOT_EVERY = 0.5  # (s) of simulated time between Fig. 5 candidates


def _write_json(path, data):
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str))


def _csv_cell(value):
    if isinstance(value, (list, tuple, np.ndarray)):
        return ";".join(f"{float(v):.5g}" for v in np.ravel(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    return str(value)


def _write_csv(path, arrays, finger_names):
    """``log.csv``: one row a frame, one column per :class:`LogRow` field; per-finger lists as
    ``name_F1, name_F2, ...`` and the drift as ``drift_px_x, drift_px_y``."""
    from .shaping import LOG_FIELDS

    n = len(arrays["t"])
    cols, getters = [], []
    for name in LOG_FIELDS:
        col = np.asarray(arrays[name])
        if col.ndim == 2 and col.shape[1] == len(finger_names) and name != "drift_px" and name != "centroid_px":
            for i, f in enumerate(finger_names):
                cols.append(f"{name}_{f}")
                getters.append((name, i))
        elif col.ndim == 2:
            for i, axis in enumerate("xy"[: col.shape[1]]):
                cols.append(f"{name}_{axis}")
                getters.append((name, i))
        else:
            cols.append(name)
            getters.append((name, None))
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for r in range(n):
            fh.write(",".join(_csv_cell(arrays[k][r] if i is None else arrays[k][r][i]) for k, i in getters) + "\n")


BACKENDS = ("mujoco", "fake")


def make_scene(backend, soft, sim_config, seed, hand_pose=None, hand="barrett"):
    """A simulated task scene: ``"mujoco"`` (:class:`shapegrasp.simulation.MujocoScene`, with the BH-262 or
    the parallel-jaw gripper) or ``"fake"`` (:mod:`shapegrasp.fakesim`, a fast numpy model of the BH-262)."""
    if backend == "mujoco":
        from .simulation import MujocoScene

        return MujocoScene(soft, sim_config, rng=seed, hand_pose=hand_pose, hand=hand)
    if backend == "fake":
        if hand != "barrett":
            raise InvalidInput(f"the fake back end models the Barrett hand only: the {hand} hand needs the MuJoCo "
                               f"one (backend='mujoco', --backend mujoco)")
        from .fakesim import FakeScene

        return FakeScene(soft, sim_config, rng=seed, hand_pose=hand_pose)
    raise InvalidInput(f"{backend!r} is not a valid backend, must be one of " + ", ".join(f"'{b}'" for b in BACKENDS))


def finger_paths(model, config, palm_px, px_per_mm, grasp=None):
    """The real paths (:class:`shapegrasp.shaping.FingerPath`) of a hand configuration, in the image.

    With the `grasp` chosen for it, each path's ``offset_px`` is its finger's (``Finger.offset_px``: where a
    rounded pad touches, beside the path), so the loop measures each error where that finger dents.
    """
    from .shaping import FingerPath

    values = np.array([[config[name] for name in model.config_names]], float)
    rays = model.rays(values, palm_px, px_per_mm)
    offsets = [0.0] * len(model.finger_names) if grasp is None else [f.offset_px or 0.0 for f in grasp.fingers]
    out = []
    for f, name in enumerate(model.finger_names):
        anchor = rays.anchors[rays.anchor_id[0, f]]
        t = np.deg2rad(rays.direction_deg[0, f])
        out.append(FingerPath(name, (float(anchor[0]), float(anchor[1])), (float(np.cos(t)), float(np.sin(t))),
                              float(offsets[f])))
    return out


READY_CLEARANCE_MM = 6.0  # (mm) the BH8 fingertips start the loop's approach this far outside their contacts
PRESHAPE_SECONDS = 0.8  # (s) for the fingers to close to that pose, before the loop


def ready_angles(grasp, paths, px_per_mm, clearance_mm=READY_CLEARANCE_MM):
    """Proximal angles that put each BH8 fingertip `clearance_mm` outside its contact.

    With Barrett's zero (the fingers open in the palm plane) the bent
    fingertips reach the side of a 35 mm object only at about 68 deg; the
    loop's approach (0.15 rad/s) would take 8 s from there. So the hand
    first closes to this pose, each fingertip on its path
    (:func:`shapegrasp.kinematics.bh8.proximal_for_reach`) `clearance_mm`
    before the grasp's contact, and the loop approaches from it.

    Parameters
    ----------
    grasp : Grasp
    paths : list of FingerPath
        The fingers' real paths in the image (:func:`finger_paths`).
    px_per_mm : float
        Image scale at the object.
    clearance_mm : float

    Returns
    -------
    (3,) float ndarray
        Radians (Barrett's zero and sign, the hand interface's), in the
        grasp's finger order; 0 (open) for a contact the fingertip cannot
        be placed outside of.
    """
    from .kinematics import bh8

    out = []
    for finger, path in zip(grasp.fingers, paths):
        s_mm = np.dot(np.subtract(finger.contact, path.anchor), path.direction) / px_per_mm
        try:
            out.append(bh8.proximal_for_reach((s_mm + clearance_mm) / 1e3))
        except InvalidInput:
            out.append(0.0)
    return np.array(out)


def _choose(method, config, alignment, region, desired, scene, hand, selection):
    """The grasp and the hand configuration it needs, as the method chooses them."""
    from .kinematics import bh8

    common = {"center": region.centroid, "hand": hand, "px_per_mm": scene.px_per_mm,
              "palm_center": scene.palm_center_px}
    if config is not None:
        grasp = grasp_at(region.contour, desired, config=config, **common)
        return grasp, dict(grasp.config), {"method": "given"}
    if method == "reach":
        grasp = select_grasp(region.contour, desired, method="reach", **common, step_deg=selection["step_deg"],
                             min_spread_deg=selection["min_spread_deg"])
        return grasp, dict(grasp.config), {"method": "reach"}
    grasp = select_grasp(region.contour, desired, center=region.centroid, hand=hand, method="paper",
                         step_deg=selection["step_deg"], tolerance_deg=selection["tolerance_deg"],
                         min_spread_deg=selection["min_spread_deg"])
    # the paper's grasp, aligned onto the real hand (image px -> the hand's top view, mm)
    k, (px, py) = scene.px_per_mm, scene.palm_center_px
    contacts = {f.name: np.array([f.contact[0] - px, -(f.contact[1] - py)]) / k / 1e3 for f in grasp.fingers}
    try:
        pose = bh8.align(contacts, method=alignment)
    except InvalidInput as exc:
        raise NoValidGrasp(f"no valid grasp: the paper's grasp cannot be aligned on the real hand: {exc}",
                           "unreachable") from None
    cfg = {"yaw_deg": float(-np.rad2deg(pose["yaw"])), "spread_deg": float(np.rad2deg(pose["spread"]))}
    return grasp, cfg, {"method": alignment, "miss_mm": {n: 1e3 * v for n, v in pose["miss"].items()}}


def _world_pose(config):
    """(yaw, spread) in the simulated hand's world frame (rad) from an image-frame configuration;
    spread ``None`` for a hand without one (the parallel jaw)."""
    spread = config.get("spread_deg")
    return -np.deg2rad(config["yaw_deg"]), None if spread is None else np.deg2rad(spread)


def run_simulation(
    obj="sponge-disk",
    target=DEFAULT_TARGET,
    *,
    method="reach",
    hand="barrett",
    config=None,
    backend="mujoco",
    controller="pid",
    duration=15.0,
    seed=0,
    out=None,
    misalign_deg=(0.0, 0.0, 0.0),
    alignment="lines",
    loop=None,
    sim_config=None,
    step_deg=None,
    tolerance_deg=2.0,
    min_spread_deg=90.0,
    max_regrasps=0,
    progress=False,
    video=True,
    material=None,
    wrap_camera=None,
    setup=None,
):
    """Run a shaping task in simulation and write its outputs.

    The hand is turned and spread before the object is put in (fingers
    open), so no finger sweeps through it; a finger already touching the
    object when the approach starts is reported (``early_contact``).

    Parameters
    ----------
    obj : str or SoftObject
        A name from :func:`shapegrasp.soft_objects.names` or a mask image.
    target : str or (N, 2) array
        A target spec (see the module docstring), a contour file, or a contour.
    method : {"reach", "paper"}
        How to select the grasp (:func:`shapegrasp.select_grasp`).
    hand : {"barrett", "parallel-jaw"}
        The simulated hand (:mod:`shapegrasp.hands`); the parallel jaw
        takes ``method="reach"`` only, on the MuJoCo backend.
    config : dict, optional
        Force a hand configuration (``{"yaw_deg": ..., "spread_deg": ...}``;
        ``{"yaw_deg": ...}`` for the parallel jaw).
    backend : {"mujoco", "fake"}
        The MuJoCo scene, or the fast numpy model (:mod:`shapegrasp.fakesim`).
    controller : {"pid", "jacobian"}
        The loop's controller (overrides `loop`'s).
    duration : float
        Loop time limit (simulated seconds; overrides `loop`'s).
    seed : int
        Seeds placement jitter and camera noise: same seed, same result.
    out : str or Path, optional
        Output folder for figures, video, ``summary.json`` and ``log.csv``.
    misalign_deg : tuple of 3 float
        Deliberate misalignment of F1, F2, F3 (deg; overrides `sim_config`'s).
    alignment : {"lines", "paper"}
        ``method="paper"`` only: how to turn and spread the hand onto the
        paper's contacts (:func:`shapegrasp.kinematics.bh8.align`).
    loop : LoopConfig, optional
    sim_config : SimConfig, optional
        The MuJoCo scene's settings. The fake back end takes only the
        camera's, the noise's, the placement's and the misalignment's from
        it (it has no heights: ``tip_above_midplane`` does not apply).
    step_deg, tolerance_deg, min_spread_deg : float
        Selection settings.
    max_regrasps : int
        Regrasps allowed (overrides `loop`'s when > 0).
    progress : bool
        Show a progress bar on stderr.
    video : bool
        Write ``run.mp4`` (needs ``out``).
    material : dict, optional
        Material overrides for the object (``young``, ``poisson``, ...).
    setup : TaskSetup, optional
        A setup made on this scene's first frame (``OUT/first_frame.png``):
        its desired contour replaces `target`, and its segmentation and
        selection settings are used.
    wrap_camera : callable, optional
        ``wrap_camera(camera, scene) -> camera`` wraps the camera used by the
        loop: for fault injection and custom sensors.

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).
    """
    from .simulation import SimConfig, collect_warnings

    with collect_warnings() as mujoco_texts:  # MuJoCo's own warnings during this run, for the summary
        wall0 = time.perf_counter()
        loop = replace(loop or LoopConfig(), duration=duration, controller=controller,
                       max_regrasps=max_regrasps or (loop.max_regrasps if loop else 0))
        sim_config = replace(sim_config or SimConfig(), misalign_deg=tuple(float(a) for a in misalign_deg))
        model = _check_method(method, hand)
        soft = soft_objects.load(obj, **(material or {}))
        if out is not None:
            check_output_folder(out)  # said before the scene is built; made once there is a run to write
        selection = {"step_deg": step_deg, "tolerance_deg": tolerance_deg, "min_spread_deg": min_spread_deg}
        seg = dict(loop.segmentation)
        if setup is not None:
            seg |= setup.segmentation
            selection |= {k: v for k, v in setup.selection.items() if k in selection}
            target = np.asarray(setup.desired)
        if selection["step_deg"] is None and method == "paper":
            selection["step_deg"] = 1.0

        # Setup, as a user would: click the object in the first frame, then select.
        scene = make_scene(backend, soft, sim_config, seed, hand=model.name)
        first, region = _first_view(scene, seg)
        desired = parse_target(target, region.contour, region.centroid)
        t_sel = time.perf_counter()
        grasp, hand_config, alignment_info = _choose(method, config, alignment, region, desired, scene, model.name,
                                                     selection)
        selection_ms = 1e3 * (time.perf_counter() - t_sel)
        out = output_folder(out) if out is not None else None  # made once there is a run to write (no grasp: none)

        # The hand turned and spread, fingers open, then the object put in (same seed: same placement).
        scene = make_scene(backend, soft, sim_config, seed, hand_pose=_world_pose(hand_config), hand=model.name)
        scene.settle(SETTLE_SECONDS)
        paths = finger_paths(model, hand_config, scene.palm_center_px, scene.px_per_mm, grasp)
        preshape = backend == "mujoco" and model.name == "barrett"  # the fake scene's fingers start at their contacts
        if preshape:
            scene.hand.move_fingers(ready_angles(grasp, paths, scene.px_per_mm))
            scene.settle(PRESHAPE_SECONDS)
        early = _touching(scene.hand)
        if scene.px_per_mm and loop.px_per_rad == 0:
            loop = replace(loop, px_per_rad=PX_PER_RAD_MM * scene.px_per_mm)
        if scene.px_per_mm and loop.px_per_mm == 0:  # the error window's scale, whichever method chose
            loop = replace(loop, px_per_mm=scene.px_per_mm)
        record = RunRecord(
            object={"name": soft.name, "young_pa": soft.young, "poisson": soft.poisson, "damping": soft.damping,
                    "friction": soft.friction, "thickness_m": soft.thickness,
                    "n_vertices": getattr(scene, "layout", {}).get("n_vertices"),
                    "n_tetrahedra": getattr(scene, "layout", {}).get("n_tetrahedra")},
            target=("setup file" if setup is not None
                    else str(target) if isinstance(target, (str, Path)) else "contour"),
            seed=seed, backend=backend, hand=model.name, method=method, controller=controller, config=hand_config,
            alignment=alignment_info | {"misalign_deg": list(sim_config.misalign_deg)},
            px_per_mm=scene.px_per_mm, palm_center_px=list(scene.palm_center_px),
            settings={"loop": loop.to_dict(), "timestep": sim_config.timestep, "frame_rate": sim_config.frame_rate,
                      "frame_size": list(scene.frame_size),
                      **({"tip_above_midplane": sim_config.tip_above_midplane} if backend == "mujoco" else {})},
            selection={"step_deg": grasp.settings.get("step_deg"), "tolerance_deg": tolerance_deg,
                       "min_spread_deg": min_spread_deg, "hand": grasp.hand, "method": grasp.method,
                       "px_per_mm": scene.px_per_mm, "palm_center": list(scene.palm_center_px),
                       "config": None if config is None else dict(config)},
            center=list(grasp.center), initial_contour=region.contour.tolist(),
            desired_contour=np.asarray(desired).tolist(),
        )
        recorder = (Recorder(out, grasp, region.contour, desired, scene.frame_size, scene.frame_rate, video, record)
                    if out is not None else None)

        tried = [dict(hand_config)]

        def regrasp(contour, carried):
            grasp, paths = _regrasp_in_scene(scene, model, contour, carried, selection, tried, preshape)
            tried.append(dict(grasp.config))
            return grasp, paths

        camera = scene.camera if wrap_camera is None else wrap_camera(scene.camera, scene)
        scene.reset_timers()
        result = _shape_recorded(camera, scene, grasp, loop, paths, region.contour, desired, regrasp, recorder,
                                 progress)
        log = result.log.arrays()
        summary = summarize(record, grasp, log, str(result.stop_reason), result.message, result)
        loop_wall = sum(result.timings.values())
        summary.update({
            "selection_ms": selection_ms,
            "early_contact": early,
            "wall_seconds": time.perf_counter() - wall0,
            "loop_wall_seconds": loop_wall,
            "real_time_factor": summary["sim_seconds"] / loop_wall if loop_wall > 0 else None,
            "timings_s": {"physics": scene.timers.get("physics", 0.0), "render": scene.timers.get("render", 0.0),
                          "perception": result.timings["perception"], "control": result.timings["control"]},
            "mujoco_warnings": mujoco_texts,
        })
        if recorder is not None:
            recorder.finish(summary, log, first, [f.name for f in grasp.fingers])
        return summary


def _check_method(method, hand):
    """The hand model, after checking that `method` applies to it."""
    if method not in ("reach", "paper"):
        raise InvalidInput(f"{method!r} is not a valid method, must be one of 'reach', 'paper'")
    model = hands.load(hand)
    if method == "paper" and model.name != "barrett":
        raise InvalidInput(f"method 'paper' (the paper's Algorithm 1) is defined for the Barrett hand only; "
                           f"use method 'reach' with hand '{model.name}'")
    return model


def _first_view(scene, seg):
    """The settled scene's first frame and the object segmented at its projected centre."""
    scene.settle(SETTLE_SECONDS)
    _, first = scene.camera.peek()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        region = extract_object(first, scene.object_click_px(), **seg)
    return first, region


def _touching(hand):
    """Fingers already touching the object before their approach (they should not be)."""
    touch = getattr(hand, "contact_threshold", 0.02)
    return [n for n, f in zip(hand.finger_names, hand.read().force) if f > touch]


def _shape_recorded(camera, scene, grasp, loop, paths, initial, desired, regrasp, recorder, progress):
    """The loop, with each frame recorded and a progress bar; the log is closed if it raises."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(loop.duration, 1), unit="sim s", leave=False, disable=None,
                   bar_format="{l_bar}{bar}| {n:.1f}/{total} s")

    def on_frame(t, frame, contour, row):
        if recorder is not None:
            recorder.frame(t, frame, contour, row)
        if bar is not None:
            bar.update(round(t, 1) - bar.n)

    def regrasp_recorded(contour, carried):
        out = regrasp(contour, carried)
        if recorder is not None:
            recorder.regrasp(out[0])
        return out

    try:
        return shape(camera, scene.hand, grasp, loop, paths=paths, initial_contour=initial, desired_contour=desired,
                     regrasp=None if regrasp is None else regrasp_recorded, on_frame=on_frame,
                     health_check=scene.check)
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    finally:
        if bar is not None:
            bar.close()


PX_PER_RAD_MM = 140.0  # (mm/rad) fingertip travel along its path per radian near contact (BH8 links, small angles)
REGRASP_OPEN_SECONDS = 0.8  # (s) for the fingers to open before the hand turns


def clear_angles(reach_mm, clearance_mm=READY_CLEARANCE_MM):
    """Proximal angles that keep every BH8 fingertip clear of an object while the hand turns and spreads.

    Turning sweeps each fingertip on a circle about the palm centre, and the
    spread moves F1's and F2's pivots' lines: F3's fingertip stays clear
    `clearance_mm` beyond `reach_mm` from the palm centre, F1's and F2's
    ``Aw`` (25 mm) further out along their paths, whatever the spread.

    Parameters
    ----------
    reach_mm : float
        The object's farthest point from the palm centre (mm).
    clearance_mm : float

    Returns
    -------
    (3,) float ndarray
        Radians (Barrett's zero and sign), F1, F2, F3.

    Raises
    ------
    NoValidGrasp
        The object reaches past the fingertips' open reach.
    """
    from .kinematics import bh8

    s_mm = reach_mm + clearance_mm + 1e3 * np.array([bh8.AW, bh8.AW, 0.0])
    try:
        return np.array([bh8.proximal_for_reach(s / 1e3) for s in s_mm])
    except InvalidInput:
        raise NoValidGrasp(f"the object reaches {reach_mm:.0f} mm from the palm centre, past the fingertips' reach: "
                           "turning the hand would sweep them through it", "unreachable") from None


REGRASP_NEW_DEG = 30.0  # a regrasp's configuration differs from every tried one by this much in some parameter
REGRASP_RANKED = 200  # grasps a regrasp's ranking keeps: far enough down to hold configurations that far apart


def _untried(grasp, tried, model):
    """The best-ranked configuration of `grasp`'s ranking that is not one already tried, or None."""
    def new(config):
        return all(model.config_distance(config, t) >= REGRASP_NEW_DEG for t in tried)

    if new(grasp.config):
        return grasp.config
    return next((o.config for o in grasp.ranked if new(o.config)), None)


def _regrasp_in_scene(scene, model, contour, carried, selection, tried=(), preshape=False):
    """Select on the contour the object relaxed to (a configuration not in `tried`), turn and spread the hand.

    The loop has opened the fingers (0) and watched the object spring back
    (:func:`shapegrasp.shaping.shape`); the hand still waits
    ``REGRASP_OPEN_SECONDS`` before it turns. With `preshape` (the
    MuJoCo BH-262, whose fingers open flat from Barrett's zero) they open
    only to :func:`clear_angles` instead, and after the turn close to the
    new grasp's :func:`ready_angles`, as before the first approach: the
    loop's approach then starts 6 mm outside the contacts, not from flat.
    """
    if not contains(contour, scene.palm_center_px):  # the hand's grasps all assume the object on its palm centre
        raise NoValidGrasp("the object has slid off the palm centre: no grasp of the hand's reaches it from here",
                           "unreachable")
    center, _ = principal_pose(contour)  # the area centroid (a mean of the vertices is biased by their spacing)
    if not contains(np.asarray(carried, float), center):  # the polar profiles need their origin inside both
        raise NoValidGrasp("the desired contour, carried with the object, no longer surrounds the object's centre: "
                           "no grasp can be chosen from here", "unreachable")
    reach_px = np.hypot(*(np.asarray(contour) - scene.palm_center_px).T).max()
    if preshape:
        scene.hand.move_fingers(clear_angles(reach_px / scene.px_per_mm))
    else:
        open_config = np.zeros((1, len(model.config_names)))
        clear_px = model.rays(open_config, scene.palm_center_px, scene.px_per_mm).travel_px[:, 1].min()
        if reach_px >= clear_px:
            raise NoValidGrasp("the object reaches past the open fingers: turning the hand would sweep them through "
                               "it", "unreachable")
    try:  # the contours are the scene's, not a user's: one the selection refuses leaves no grasp to take
        grasp = select_grasp(contour, carried, center=center, hand=model, method="reach", px_per_mm=scene.px_per_mm,
                             palm_center=scene.palm_center_px, step_deg=selection["step_deg"],
                             min_spread_deg=selection["min_spread_deg"], max_grasps=REGRASP_RANKED)
        config = _untried(grasp, tried, model)
        if config is None:
            raise NoValidGrasp("every reachable configuration near the ranking's best has been tried", "unreachable")
        if config is not grasp.config:
            grasp = grasp_at(contour, carried, center=center, config=config, hand=model, px_per_mm=scene.px_per_mm,
                             palm_center=scene.palm_center_px)
    except InvalidInput as exc:
        raise NoValidGrasp(f"no grasp can be chosen on the object's current contour: {exc}", "unreachable") from None
    scene.settle(REGRASP_OPEN_SECONDS)
    yaw, spread = _world_pose(grasp.config)
    scene.hand.set_yaw(yaw)
    if spread is not None:
        scene.hand.set_spread(spread)
    scene.settle(ALIGN_SECONDS)
    paths = finger_paths(model, grasp.config, scene.palm_center_px, scene.px_per_mm, grasp)
    if preshape:
        scene.hand.move_fingers(ready_angles(grasp, paths, scene.px_per_mm))
        scene.settle(PRESHAPE_SECONDS)
    return grasp, paths


def summarize(record, grasp, log, stop_reason, stop_message, result=None):
    """The summary of a run from its record and per-frame log (live or replayed)."""
    names = [f.name for f in grasp.fingers]
    n = len(log["t"])
    k = record.px_per_mm
    last = {key: (log[key][-1] if n else None) for key in ("error_px", "global_mse", "drift_px", "rotation_deg",
                                                           "iou", "chamfer_px", "global_mse_fixed")}
    initial = float(np.mean(grasp.difference**2))
    final = float(last["global_mse"]) if n else None
    phase = np.asarray(log["phase"]) if n else np.zeros(0)
    shaped = (phase != "approach") & (phase != "open")  # the frames of a grasp at work (not its approach, nor the
    # fingers opening before a regrasp)
    converge_time = float(log["t"][-1]) if stop_reason == "converged" and n else None
    return {
        "grasp": grasp.to_dict(),
        **{key: getattr(record, key) for key in ("object", "target", "seed", "alignment", "px_per_mm", "backend",
                                                 "hand", "method", "controller", "config")},
        "initial_global_mse": initial,
        "final_global_mse": final,
        "best_global_mse": float(np.min(log["global_mse"][shaped])) if shaped.any() else final,
        "final_global_mse_fixed": float(last["global_mse_fixed"]) if n else None,
        "success": bool(final is not None and final <= SUCCESS_FRACTION * initial),
        "final_iou": float(last["iou"]) if n else None,
        "final_chamfer_px": float(last["chamfer_px"]) if n else None,
        "final_chamfer_mm": float(last["chamfer_px"]) / k if n and k else None,
        "final_finger_errors": {f: float(e) for f, e in zip(names, last["error_px"])} if n else {},
        "final_finger_errors_mm": ({f: float(e) / k for f, e in zip(names, last["error_px"])} if n and k else {}),
        "final_drift_px": float(np.hypot(*last["drift_px"])) if n else None,
        "final_rotation_deg": float(last["rotation_deg"]) if n else None,
        "max_drift_px": float(np.hypot(*np.asarray(log["drift_px"], float).T).max()) if n else None,
        "max_rotation_deg": float(np.abs(log["rotation_deg"]).max()) if n else None,
        "converge_time_s": converge_time,
        "grasps": [g.to_dict()["grasp"] for g in result.grasps] if result is not None else None,
        "thresholds": result.thresholds if result is not None else None,
        "tracking_clipped_frames": result.tracking_clipped_frames if result is not None else None,
        "stop_reason": stop_reason,
        "stop_message": stop_message,
        "frames": n,
        "sim_seconds": round(float(log["t"][-1]), 6) if n else 0.0,  # logs keep ns
        "settings": record.settings,
    }


SUCCESS_FRACTION = 0.5  # a run succeeds when its final global error is at most half its start


def replay(log_path, out=None):
    """Rebuild a run's figures and summary from its log alone.

    Each grasp (the first and every regrasp) is rebuilt from the hand
    configuration the log gives for it (older logs without one: the first
    grasp is selected again from the logged contours and settings); every
    other number comes from the logged frames, and what the frames cannot
    give (the stop thresholds, every grasp's record, timings) from the stop
    message's details, as the live run logged them. A log left by a crash
    is recovered; its stop reason is ``"crashed"``.

    Returns
    -------
    dict
        The summary, with ``replayed_from`` and ``recovered``.
    """
    from .recording import read_log

    data = read_log(log_path)
    record = RunRecord.from_dict(data.setup, f"run log '{log_path}'")
    grasps = _logged_grasps(record, data.grasps)
    from .shaping import LOG_FIELDS

    log = {k: np.array([row.get(k, np.nan) for row in data.rows]) for k in LOG_FIELDS}
    if not data.rows:
        log = {k: np.zeros(0) for k in log}
    stop = data.stop or {"stop_reason": "crashed", "stop_message": "the log ends without a stop: the run was killed"}
    summary = summarize(record, grasps[0], log, stop["stop_reason"], stop["stop_message"])
    summary.update({key: value for key, value in stop.get("details", {}).items() if key in LOGGED_DETAILS})
    summary.update({"replayed_from": str(log_path), "recovered": data.recovered})
    if out is not None:
        import cv2

        out = output_folder(out)
        initial = np.asarray(record.initial_contour)
        desired = np.asarray(record.desired_contour)
        rec = Recorder(out, grasps[0], initial, desired, None, None, False, None)
        first = None
        for (t, jpeg), contour, row in zip(data.frames, data.contours, data.rows):
            frame = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
            first = frame if first is None else first
            index = int(row.get("grasp_index", 0) or 0)
            rec.grasp = grasps[min(max(index, 0), len(grasps) - 1)]  # the grasp this frame was shaped with
            rec.frame(t, frame, contour, row)
        if first is not None:
            rec.finish(summary, log, first, [f.name for f in grasps[0].fingers])
    return summary


def _logged_grasps(record, logged):
    """The run's grasps again: each from its logged hand configuration (the reach model there), the first of a
    ``paper`` run or of an older log (no configuration logged) selected again from the record."""
    sel = record.selection
    step = sel.get("step_deg")
    settings = ReachSettings(min_spread_deg=float(sel.get("min_spread_deg", 90.0)),
                             **({"step_deg": float(step)} if step else {}))
    out = []
    for i, fields in enumerate(logged):
        names, values = fields.get("config_names"), fields.get("config_values")
        config = ({str(n): float(v) for n, v in zip(names, values)}
                  if names and values is not None and len(names) == len(values) else None)
        if i == 0:  # selected again (the same record); at its logged configuration if the selection has changed since
            first = _logged_grasp(record)
            if config is None or first.method != "reach" or all(
                    abs(first.config.get(k, np.inf) - v) < 1e-6 for k, v in config.items()):
                out.append(first)
                continue
        if config is None:
            break
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append(grasp_at(record.initial_contour, record.desired_contour, center=record.center,
                                config=config, hand=sel["hand"], px_per_mm=sel.get("px_per_mm"),
                                palm_center=sel.get("palm_center"), settings=settings))
    return out if out else [_logged_grasp(record)]


def _logged_grasp(record):
    """The run's first grasp again, from its record (selection is deterministic)."""
    sel = record.selection
    if sel["method"] == "reach" and sel.get("config") is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return select_grasp(record.initial_contour, record.desired_contour, center=record.center,
                                hand=sel["hand"], method="reach", px_per_mm=sel.get("px_per_mm"),
                                palm_center=sel.get("palm_center"), step_deg=sel["step_deg"],
                                min_spread_deg=sel["min_spread_deg"])
    if sel["method"] == "reach":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return grasp_at(record.initial_contour, record.desired_contour, center=record.center,
                            config=record.config, hand=sel["hand"], px_per_mm=sel.get("px_per_mm"),
                            palm_center=sel.get("palm_center"))
    return select_grasp(record.initial_contour, record.desired_contour, center=record.center,
                        hand=sel["hand"], step_deg=sel["step_deg"], tolerance_deg=sel["tolerance_deg"],
                        min_spread_deg=sel["min_spread_deg"], method="paper")


# what a run's summary holds beyond its frames: logged with the stop, given back by replay
LOGGED_DETAILS = ("grasps", "thresholds", "selection_ms", "early_contact", "wall_seconds", "loop_wall_seconds",
                  "real_time_factor", "timings_s", "mujoco_warnings", "tracking_clipped_frames")


class Recorder:
    """Writes the video as frames arrive, keeps snapshots, then the figures."""

    def __init__(self, out, grasp, initial, desired, frame_size, fps, video, setup):
        self.out, self.grasp, self.initial, self.desired = out, grasp, initial, desired
        self.first = grasp  # the figures' grasp; `grasp` is the one drawn on the frames (each regrasp's)
        self.snapshots = []
        self._next_snapshot = 0.0
        self._writer = self._video_tmp = None
        self.runlog = None
        if setup is not None:
            from .recording import RunLog

            self.runlog = RunLog(out / "rosbag")
            self.runlog.setup(setup.to_dict())
            self.runlog.grasp(grasp)
        self._last_t = 0.0
        if video:
            try:
                import imageio_ffmpeg
            except ImportError:
                from .errors import MissingDependency

                raise MissingDependency("the video needs imageio-ffmpeg: pip install 'shapegrasp[sim]'") from None
            self._video_tmp = out / ".tmp-run.mp4"  # renamed to run.mp4 when the run ends
            self._writer = imageio_ffmpeg.write_frames(
                str(self._video_tmp), tuple(frame_size), fps=fps, codec="libx264",
                pix_fmt_in="bgr24", quality=7, macro_block_size=16, ffmpeg_log_level="error",
            )
            self._writer.send(None)

    def frame(self, t, frame, contour, row):
        from .plotting import annotate_frame

        self._last_t = t
        if self.runlog is not None:
            self.runlog.frame(t, frame, contour, row)
        if self._writer is not None or t >= self._next_snapshot:
            annotated = annotate_frame(frame, self.grasp, self.initial, self.desired, contour, t, row)
            if self._writer is not None:
                self._writer.send(np.ascontiguousarray(annotated))
            if t >= self._next_snapshot:
                self.snapshots.append((t, annotated))
                self._next_snapshot += SNAPSHOT_EVERY

    def regrasp(self, grasp):
        """A new grasp from now on: drawn on the frames that follow, and logged."""
        self.grasp = grasp
        if self.runlog is not None:
            self.runlog.grasp(grasp, self._last_t)

    def abort(self):
        """Close the log and the video after an error (the log keeps its frames; no figures)."""
        if self.runlog is not None:
            self.runlog.close()
        if self._writer is not None:
            self._writer.close()
            self._video_tmp.unlink(missing_ok=True)

    def finish(self, summary, log, first, names):
        from .plotting import save_figure, plot_errors, plot_profiles, plot_sequence

        if self.runlog is not None:
            details = {key: summary[key] for key in LOGGED_DETAILS if key in summary}
            self.runlog.stop(summary["stop_reason"], summary["stop_message"], self._last_t, details)
            self.runlog.close()
        if self._writer is not None:
            self._writer.close()
            os.replace(self._video_tmp, self.out / "run.mp4")
        import cv2

        with atomic_path(self.out / "first_frame.png") as tmp:  # what `shapegrasp setup` can be run on
            cv2.imwrite(str(tmp), first)
        save_figure(plot_profiles(self.first), self.out / "fig4_profiles.png")
        save_figure(plot_sequence(self.first, first, self.initial, self.desired, self.snapshots),
                    self.out / "fig5_sequence.png")
        save_figure(plot_errors(log, names, summary), self.out / "fig6_errors.png")
        _write_csv(self.out / "log.csv", log, names)
        _write_json(self.out / "summary.json", summary)
