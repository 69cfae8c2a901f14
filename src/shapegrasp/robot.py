"""The whole task at a real robot: camera, BH8-262, setup, selection, loop, logs.

``run_at_robot()`` is what ``shapegrasp run`` runs:

1. read the initial frame from the camera source;
2. take the setup (a setup file, or a point and a target);
3. segment the object and select the grasp;
4. tell the user how far to turn the hand ("rotate the hand by X deg") and
   wait for a confirmation, unless ``assume_yes`` or the hand has a wrist;
5. set the spread, then close the loop (:func:`shapegrasp.shaping.shape`);
6. write the outputs of ``simulate`` but the video (figures,
   ``summary.json``, ``log.csv``, the rosbag2 log with the frames).

Ctrl-C or SIGTERM at any point stops the hand (``T``) and keeps the log.
``dry_run`` runs the same path against the BH8-262 emulator on a
pseudo-terminal.
"""

import time
import warnings
from pathlib import Path

import numpy as np

from ._files import check_output_folder, output_folder
from .cameras import open_camera
from .drivers import open_hand, stop_on_signals
from .errors import HandFault, InvalidInput
from .runrecord import RunRecord
from .segmentation import extract_object
from .selection import select_grasp
from .shaping import LoopConfig, ShapingLog, ShapingResult, StopReason, shape

__all__ = ["run_at_robot"]


def _alignment(grasp, px_per_mm):
    """The hand configuration for a grasp: rotation and spread (deg, image convention), how, and misses (mm).

    A ``reach`` grasp carries its configuration. A ``paper`` grasp is aligned:
    without a scale on the paper's lines through the centre (its commands),
    with `px_per_mm` on the real finger lines (:func:`shapegrasp.kinematics.bh8.align`),
    the palm centre taken under the object's centroid.
    """
    from .errors import NoValidGrasp
    from .kinematics import bh8

    if grasp.method == "reach":
        return grasp.config["yaw_deg"], grasp.config["spread_deg"], "reach", None
    if px_per_mm is None:
        return grasp.commands["rotation_deg"], grasp.commands["spread_deg"], "paper", None
    x0, y0 = grasp.center
    # image (x right, y down) to the hand's top view (x right, y up), in metres
    contacts = {f.name: np.array([f.contact[0] - x0, -(f.contact[1] - y0)]) / px_per_mm / 1e3 for f in grasp.fingers}
    try:
        pose = bh8.align(contacts, method="lines")
    except InvalidInput as exc:
        raise NoValidGrasp(f"no valid grasp: the paper's grasp cannot be aligned on the real hand: {exc}",
                           "unreachable") from None
    rotation = -np.rad2deg(pose["yaw"])
    rotation = 180.0 - (180.0 - rotation) % 360.0
    return float(rotation), float(np.rad2deg(pose["spread"])), "lines", {k: 1e3 * v for k, v in pose["miss"].items()}


def _emulated_contacts(grasp, px_per_mm):
    """Where the emulated fingers meet an obstacle at the object's contour (counts), or None.

    A finger's contact is the proximal angle (Barrett's zero, as the
    driver's counts) at which its fingertip reaches the contact on its path
    (:func:`shapegrasp.kinematics.bh8.proximal_for_reach`). Needs the
    grasp's real paths and the scale; without them the emulator has no
    obstacle and the fingers close to their travel limit.
    """
    from .drivers.bh262 import FINGER_RAD_PER_COUNT
    from .kinematics import bh8
    from .shaping import FingerPath

    if px_per_mm is None or any(f.path is None for f in grasp.fingers):
        return None
    counts = []
    for f in grasp.fingers:
        path = FingerPath.from_finger(f)  # anchored at the path's closed end, TRAVEL[0] from the finger's anchor
        s_mm = np.dot(np.subtract(f.contact, path.anchor), path.direction) / px_per_mm + 1e3 * bh8.TRAVEL[0]
        try:
            q = bh8.proximal_for_reach(s_mm / 1e3)
        except InvalidInput:
            return None
        counts.append(int(round(q / FINGER_RAD_PER_COUNT)))
    return tuple(counts)


def run_at_robot(camera, hand, *, setup=None, point=None, target=None, roi=None, out=None, duration=30.0,
                 dry_run=False, assume_yes=False, emulator_time_scale=1.0, loop=None, confirm=input,
                 say=print, px_per_mm=None, method=None):
    """Run a shaping task at the robot; returns the summary dict.

    Parameters
    ----------
    camera : str
        A camera source spec (:func:`shapegrasp.cameras.open_camera`).
    hand : str
        A hand spec (:func:`shapegrasp.drivers.open_hand`); ignored when
        `dry_run`.
    setup : TaskSetup, optional
        Takes the place of `point`, `target` and `roi`.
    point, target, roi
        The click on the object, the desired contour (file, mask or ``dent:``
        spec) and the crop, in image pixels.
    duration : float
        Loop time limit (s).
    px_per_mm : float, optional
        The camera's scale at the object: with it the hand is aligned on its
        real finger lines (F1 and F2 turn about pivots off the palm centre);
        without it, on the paper's lines through the centre.
    method : {"reach", "paper"}, optional
        Grasp selection (default: the setup file's, else ``reach``).
    dry_run : bool
        Drive the BH8-262 emulator instead of `hand`.
    assume_yes : bool
        Do not wait for the user to confirm the hand's rotation.
    confirm, say : callable
        How to ask and tell the user (``input`` and ``print`` by default).
    """
    from .experiment import Recorder, finger_paths, ready_angles, summarize
    from .shapes import parse_target
    from .hands import load as load_hand

    wall0 = time.perf_counter()
    loop = loop or LoopConfig(duration=duration)
    out = Path(out) if out is not None else None
    if out is not None:
        check_output_folder(out)  # before the camera and the hand: a real hand homes when it is opened
    seg = dict(setup.segmentation) if setup is not None else {}
    selection = {"step_deg": None, "tolerance_deg": 2.0, "min_spread_deg": 90.0, "method": "reach",
                 "hand": "barrett"} | (dict(setup.selection) if setup is not None else {})
    if px_per_mm is None and setup is not None:
        px_per_mm = setup.selection.get("px_per_mm")
    selection.pop("px_per_mm", None)
    if method is not None:
        selection["method"] = method
    if setup is not None:  # the caller's point and ROI win over the setup file's, as on the command line
        point = setup.point if point is None else point
        roi = setup.roi if roi is None else roi
    if point is None:
        raise InvalidInput("a point on the object is needed: --point X,Y or a --setup file")
    if setup is None and target is None:
        raise InvalidInput("a desired contour is needed: --target or a --setup file")

    emulator = None
    with open_camera(camera) as cam:
        t0, first = cam.read()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            region = extract_object(first, point, roi=roi, **seg)
        for w in caught:
            say(f"warning: {w.message}")
        desired = setup.desired if setup is not None else parse_target(target, region.contour, region.centroid)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if selection["method"] == "reach":
                grasp = select_grasp(region.contour, desired, center=region.centroid, px_per_mm=px_per_mm,
                                     **selection)
            else:
                grasp = select_grasp(region.contour, desired, center=region.centroid,
                                     **(selection | {"step_deg": selection["step_deg"] or 1.0}))
            if setup is not None:  # the grasp the user picked in the setup window, if not the best
                from .tasksetup import chosen_grasp

                grasp = chosen_grasp(setup, grasp)
        for w in caught:  # said before the hand moves
            say(f"warning: {w.message}")
        if dry_run:
            from .drivers.bh262 import BH262
            from .drivers.emulator import HandEmulator

            emulator = HandEmulator(time_scale=emulator_time_scale, contact_counts=_emulated_contacts(grasp, px_per_mm))
            emulator.start()
            driver = BH262(emulator.device)
        else:
            driver = open_hand(hand)
        try:
            with stop_on_signals(driver):
                rotation, spread_deg, method, miss = _alignment(grasp, px_per_mm)
                record = RunRecord(
                    object={"name": "real object"},
                    target=str(target) if setup is None else "setup file",
                    seed=None, backend="emulator" if dry_run else "robot", hand=grasp.hand, method=grasp.method,
                    controller=loop.controller, config={"yaw_deg": rotation, "spread_deg": spread_deg},
                    alignment={"method": method, "rotation_deg": rotation, "spread_deg": spread_deg,
                               "miss_mm": miss, "manual": not driver.has_wrist},
                    px_per_mm=px_per_mm, palm_center_px=list(grasp.center),
                    settings={"loop": loop.to_dict(), "camera": str(camera), "hand": "emulator" if dry_run else hand,
                              "frame_size": [first.shape[1], first.shape[0]]},
                    selection=selection | {"hand": grasp.hand, "method": grasp.method, "px_per_mm": px_per_mm,
                                           "palm_center": list(grasp.center)},
                    center=list(grasp.center), initial_contour=region.contour.tolist(),
                    desired_contour=np.asarray(desired).tolist(),
                )
                recorder = None
                if out is not None:  # the log holds the setup from here on, whatever happens next
                    output_folder(out)
                    recorder = Recorder(out, grasp, region.contour, desired, (first.shape[1], first.shape[0]),
                                         30.0, False, record)
                try:
                    driver.initialize()
                    if driver.has_wrist:
                        driver.set_yaw(-np.deg2rad(rotation))
                    else:
                        say(f"Rotate the hand by {rotation:+.1f} deg (clockwise on the camera image) so that F3 "
                            f"points along theta_c = {grasp.theta_c_deg:g} deg; the spread will be set to "
                            f"{spread_deg:.1f} deg.")
                        if not assume_yes:
                            confirm("Press Enter when the hand is turned (Ctrl-C stops) ")
                    driver.set_spread(np.deg2rad(spread_deg))
                    paths = None
                    if px_per_mm is not None:
                        paths = finger_paths(load_hand(grasp.hand), {"yaw_deg": rotation, "spread_deg": spread_deg},
                                             grasp.center, px_per_mm, grasp)
                        # from Barrett's zero (open, in the palm plane) close to just outside the object first
                        driver.move_fingers(ready_angles(grasp, paths, px_per_mm))
                except KeyboardInterrupt:  # (the fingers are stopped on the way out, by stop_on_signals)
                    result = ShapingResult(StopReason.INTERRUPTED, "interrupted by the user before the loop",
                                           ShapingLog(), grasps=[grasp])
                except EOFError:  # the confirmation's input ended (no terminal): nothing moved yet
                    result = ShapingResult(StopReason.INTERRUPTED, "the input ended before the hand was confirmed "
                                           "turned: no confirmation, so the loop did not start (pass --yes, or "
                                           "assume_yes=True, to run without one)", ShapingLog(), grasps=[grasp])
                except HandFault as exc:  # at the start, the spread or the move to just outside the object
                    result = ShapingResult(StopReason.HAND_FAULT, f"{exc} (before the loop)", ShapingLog(),
                                           grasps=[grasp])
                else:
                    result = shape(cam, driver, grasp, loop, paths=paths, initial_contour=region.contour,
                                   desired_contour=desired,
                                   on_frame=recorder.frame if recorder is not None else None)
        finally:
            driver.close()
            if emulator is not None:
                emulator.close()
    log = result.log.arrays()
    summary = summarize(record, grasp, log, str(result.stop_reason), result.message, result)
    summary["wall_seconds"] = time.perf_counter() - wall0
    if recorder is not None:
        recorder.finish(summary, log, first, [f.name for f in grasp.fingers])
    return summary
