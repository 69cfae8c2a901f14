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
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import soft_objects
from ._files import atomic_path
from .errors import InvalidInput
from .segmentation import extract_object
from .selection import select_grasp
from .shaping import LoopConfig, shape
from .simulation import SimCamera, SimConfig, SimHand, Simulation

__all__ = ["run_simulation", "replay", "summarize", "parse_target", "DEFAULT_TARGET"]

DEFAULT_TARGET = "dent:at=30/150/270,depth=12,width=20"
SETTLE_SECONDS = 0.4  # (s) let the object rest before the first frame
ALIGN_SECONDS = 1.2  # (s) for the yaw and spread to reach their targets
SNAPSHOT_EVERY = 0.5  # (s) of simulated time between Fig. 5 candidates


def parse_target(spec, contour, center):
    """A desired contour from a contour file, a mask image or a shape spec (:mod:`shapegrasp.shapes`)."""
    from .contours import load_contour
    from .shapes import SHAPES, make_target

    if not isinstance(spec, (str, Path)):
        return load_contour(spec)
    text = str(spec)
    if Path(text).is_file() or text.partition(":")[0] not in set(SHAPES) | {"dent"}:
        return load_contour(spec)
    return make_target(text, contour, center)


def _write_json(path, data):
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2))


def _write_csv(path, arrays, finger_names):
    cols = ["t", "phase"]
    cols += [f"E_{f}_px" for f in finger_names] + ["global_mse_px2"]
    cols += [f"q_{f}_rad" for f in finger_names] + [f"cmd_{f}_rad" for f in finger_names]
    cols += [f"force_{f}_N" for f in finger_names] + ["drift_x_px", "drift_y_px"]
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for i in range(len(arrays["t"])):
            row = [f"{arrays['t'][i]:.4f}", str(arrays["phase"][i])]
            row += [f"{v:.4f}" for v in arrays["error_px"][i]] + [f"{arrays['global_mse'][i]:.4f}"]
            row += [f"{v:.5f}" for v in arrays["finger_rad"][i]] + [f"{v:.5f}" for v in arrays["command_rad"][i]]
            row += [f"{v:.4f}" for v in arrays["force"][i]] + [f"{v:.3f}" for v in arrays["drift_px"][i]]
            fh.write(",".join(row) + "\n")


def run_simulation(
    obj="sponge-disk",
    target=DEFAULT_TARGET,
    *,
    duration=15.0,
    seed=0,
    out=None,
    misalign_deg=(0.0, 0.0, 0.0),
    alignment="lines",
    loop=None,
    sim_config=None,
    step_deg=1.0,
    tolerance_deg=2.0,
    min_spread_deg=90.0,
    progress=False,
    video=True,
    material=None,
    wrap_camera=None,
    setup=None,
):
    """Run a shaping task in simulation and write its outputs.

    Parameters
    ----------
    obj : str or SoftObject
        A name from :func:`shapegrasp.soft_objects.names` or a mask image.
    target : str
        A target spec (see the module docstring).
    duration : float
        Loop time limit (simulated seconds).
    seed : int
        Seeds placement jitter and camera noise: same seed, same result.
    out : str or Path, optional
        Output folder for figures, video, ``summary.json`` and ``log.csv``.
    misalign_deg : tuple of 3 float
        Deliberate misalignment of F1, F2, F3 (deg).
    alignment : {"lines", "paper"}
        How to turn and spread the hand; see :meth:`BarrettHand.align`.
    loop : LoopConfig, optional
    sim_config : SimConfig, optional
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
        ``wrap_camera(camera, sim) -> camera`` wraps the simulated camera
        used by the loop: for fault injection and custom sensors.

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).
    """
    from .hands.barrett import BarrettHand

    wall0 = time.perf_counter()
    loop = loop or LoopConfig(duration=duration)
    if loop.duration != duration:
        loop = replace(loop, duration=duration)
    sim_config = replace(sim_config or SimConfig(), misalign_deg=tuple(float(a) for a in misalign_deg))
    soft = soft_objects.load(obj, **(material or {}))
    out = Path(out) if out is not None else None
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInput(f"cannot create output folder '{out}': {exc.strerror}") from None

    from .simulation import MUJOCO_WARNINGS

    warnings_before = len(MUJOCO_WARNINGS)
    sim = Simulation(soft, sim_config, rng=seed)
    hand, camera = SimHand(sim), SimCamera(sim)
    hand.initialize()
    sim.step(int(SETTLE_SECONDS / sim_config.timestep))

    # Setup, as a user would: click the object in the first frame.
    _, first = camera.peek()
    click = sim.world_to_pixel(sim.object_centroid()[None, :2])[0]
    seg = dict(loop.segmentation)
    if setup is not None:
        seg |= setup.segmentation
        sel = setup.selection
        step_deg = sel.get("step_deg", step_deg)
        tolerance_deg = sel.get("tolerance_deg", tolerance_deg)
        min_spread_deg = sel.get("min_spread_deg", min_spread_deg)
        target = np.asarray(setup.desired)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        region = extract_object(first, click, **seg)
    desired = parse_target(target, region.contour, region.centroid)
    grasp = select_grasp(region.contour, desired, center=region.centroid, step_deg=step_deg,
                         tolerance_deg=tolerance_deg, min_spread_deg=min_spread_deg)

    # Align: contacts in the hand frame (world metres, palm centre at the origin).
    contacts = {f.name: sim.pixel_to_world([f.contact])[0] for f in grasp.fingers}
    pose = BarrettHand().align(contacts, method=alignment)
    hand.set_yaw(pose["yaw"])
    hand.set_spread(pose["spread"])
    sim.step(int(ALIGN_SECONDS / sim_config.timestep))

    setup = {
        "version": SETUP_VERSION,
        "object": {"name": soft.name, "young_pa": soft.young, "poisson": soft.poisson, "damping": soft.damping,
                   "friction": soft.friction, "thickness_m": soft.thickness, "n_vertices": sim.layout["n_vertices"],
                   "n_tetrahedra": sim.layout["n_tetrahedra"]},
        "target": str(target) if isinstance(target, (str, Path)) else "setup file",
        "seed": seed,
        "alignment": {"method": alignment, "yaw_deg": float(np.rad2deg(pose["yaw"])),
                      "phi_deg": float(np.rad2deg(pose["phi"])),
                      "miss_mm": {k: 1e3 * v for k, v in pose["miss"].items()},
                      "misalign_deg": list(sim_config.misalign_deg)},
        "px_per_mm": sim.px_per_m / 1e3,
        "settings": {"loop": loop.to_dict(), "timestep": sim_config.timestep, "frame_rate": sim_config.frame_rate,
                     "frame_size": [sim_config.width, sim_config.height]},
        "selection": {"step_deg": step_deg, "tolerance_deg": tolerance_deg, "min_spread_deg": min_spread_deg,
                      "hand": grasp.hand, "method": grasp.method},
        "center": list(grasp.center),
        "initial_contour": region.contour.tolist(),
        "desired_contour": np.asarray(desired).tolist(),
    }
    recorder = (_Recorder(out, grasp, region.contour, desired, (sim_config.width, sim_config.height),
                          sim_config.frame_rate, video, setup) if out is not None else None)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(duration, 1), unit="sim s", leave=False, disable=None,
                   bar_format="{l_bar}{bar}| {n:.1f}/{total} s")

    def on_frame(t, frame, contour, row):
        if recorder is not None:
            recorder.frame(t, frame, contour, row)
        if bar is not None:
            bar.update(round(t, 1) - bar.n)

    if wrap_camera is not None:
        camera = wrap_camera(camera, sim)
    sim.reset_timers()
    try:
        result = shape(camera, hand, grasp, loop, on_frame=on_frame, health_check=sim.check)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0
    loop_wall = sum(result.timings.values())
    log = result.log.arrays()
    summary = summarize(setup, grasp, log, result.stop_reason, result.message)
    summary.update({
        "wall_seconds": wall,
        "loop_wall_seconds": loop_wall,
        "real_time_factor": summary["sim_seconds"] / loop_wall if loop_wall > 0 else None,
        "timings_s": {"physics": sim.timers["physics"], "render": sim.timers["render"],
                      "perception": result.timings["perception"], "control": result.timings["control"]},
        "mujoco_warnings": MUJOCO_WARNINGS[warnings_before:],
    })
    if recorder is not None:
        recorder.finish(summary, log, first, [f.name for f in grasp.fingers])
    return summary


SETUP_VERSION = 1


def summarize(setup, grasp, log, stop_reason, stop_message):
    """The summary of a run from its setup and per-frame log (live or replayed)."""
    names = [f.name for f in grasp.fingers]
    n = len(log["t"])
    px_per_mm = setup["px_per_mm"]
    last = {k: (log[k][-1] if n else None) for k in ("error_px", "global_mse", "drift_px")}
    return {
        "grasp": grasp.to_dict(),
        **{k: setup[k] for k in ("object", "target", "seed", "alignment", "px_per_mm")},
        "initial_global_mse": float(np.mean(grasp.difference**2)),
        "final_global_mse": float(last["global_mse"]) if n else None,
        "final_finger_errors": {k: float(e) for k, e in zip(names, last["error_px"])} if n else {},
        "final_finger_errors_mm": ({k: float(e) / px_per_mm for k, e in zip(names, last["error_px"])}
                                   if n and px_per_mm else {}),
        "final_drift_px": float(np.hypot(*last["drift_px"])) if n else None,
        "stop_reason": stop_reason,
        "stop_message": stop_message,
        "frames": n,
        "sim_seconds": round(float(log["t"][-1]), 6) if n else 0.0,  # logs keep ns
        "settings": setup["settings"],
    }


def replay(log_path, out=None):
    """Rebuild a run's figures and summary from its log alone.

    The grasp is selected again from the logged contours and settings (the
    selection is deterministic); every other number comes from the logged
    frames. A log left by a crash is recovered; its stop reason is
    ``"crashed"``.

    Returns
    -------
    dict
        The summary, with ``replayed_from`` and ``recovered``.
    """
    from .recording import read_log

    data = read_log(log_path)
    setup = data.setup
    if setup.get("version") != SETUP_VERSION:
        raise InvalidInput(f"run log '{log_path}' has setup version {setup.get('version')!r}, "
                           f"this shapegrasp reads version {SETUP_VERSION}")
    sel = setup["selection"]
    grasp = select_grasp(setup["initial_contour"], setup["desired_contour"], center=setup["center"],
                         hand=sel["hand"], step_deg=sel["step_deg"], tolerance_deg=sel["tolerance_deg"],
                         min_spread_deg=sel["min_spread_deg"], method=sel["method"])
    log = {k: np.array([row[k] for row in data.rows]) for k in
           ("t", "phase", "error_px", "global_mse", "finger_rad", "command_rad", "force", "drift_px", "centroid_px")}
    if not data.rows:
        log = {k: np.zeros(0) for k in log}
    stop = data.stop or {"stop_reason": "crashed", "stop_message": "the log ends without a stop: the run was killed"}
    summary = summarize(setup, grasp, log, stop["stop_reason"], stop["stop_message"])
    summary.update({"replayed_from": str(log_path), "recovered": data.recovered})
    if out is not None:
        import cv2

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        initial = np.asarray(setup["initial_contour"])
        desired = np.asarray(setup["desired_contour"])
        rec = _Recorder(out, grasp, initial, desired, None, None, False, None)
        first = None
        for (t, jpeg), contour, row in zip(data.frames, data.contours, data.rows):
            frame = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
            first = frame if first is None else first
            rec.frame(t, frame, contour, row)
        if first is not None:
            rec.finish(summary, log, first, [f.name for f in grasp.fingers])
    return summary


class _Recorder:
    """Writes the video as frames arrive, keeps snapshots, then the figures."""

    def __init__(self, out, grasp, initial, desired, frame_size, fps, video, setup):
        self.out, self.grasp, self.initial, self.desired = out, grasp, initial, desired
        self.snapshots = []
        self._next_snapshot = 0.0
        self._writer = self._video_tmp = None
        self.runlog = None
        if setup is not None:
            from .recording import RunLog

            self.runlog = RunLog(out / "rosbag")
            self.runlog.setup(setup)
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

    def finish(self, summary, log, first, names):
        from .plotting import save_figure, plot_errors, plot_profiles, plot_sequence

        if self.runlog is not None:
            self.runlog.stop(summary["stop_reason"], summary["stop_message"], self._last_t)
            self.runlog.close()
        if self._writer is not None:
            self._writer.close()
            os.replace(self._video_tmp, self.out / "run.mp4")
        import cv2

        with atomic_path(self.out / "first_frame.png") as tmp:  # what `shapegrasp setup` can be run on
            cv2.imwrite(str(tmp), first)
        save_figure(plot_profiles(self.grasp), self.out / "fig4_profiles.png")
        save_figure(plot_sequence(self.grasp, first, self.initial, self.desired, self.snapshots),
                    self.out / "fig5_sequence.png")
        save_figure(plot_errors(log, names, summary), self.out / "fig6_errors.png")
        _write_csv(self.out / "log.csv", log, names)
        _write_json(self.out / "summary.json", summary)
