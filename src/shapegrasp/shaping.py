"""The closed shaping loop (section III-C), for any hand and camera.

``shape(camera, hand, grasp, ...)`` runs, after the hand has been aligned
and its spread set:

1. **approach**: every finger closes at ``approach_speed`` until it touches
   the object (contact force above ``contact_force``, or a stall: the
   finger lags its command by ``stall_rad``), then holds;
2. **shaping**: each frame, segment the object, sample the current contour
   ``CT`` around the fixed initial centre, compute the errors
   ``E(theta_k) = CT(theta_k) - Cd(theta_k)`` at the three grasp angles and
   the global error ``E_g`` (equation (4)), and let one PID per finger set
   its closing speed.

It stops when every ``|E|`` stays under ``tolerance_px`` for
``settle_frames`` frames (``converged``), at ``duration`` (``time_limit``),
when a finger stalls (``finger_stall``) or exceeds ``max_force``
(``force_limit``), when the object cannot be segmented or no longer
surrounds the centre (``object_lost``), when its centroid drifts more than
``max_drift_px`` (``off_centre``), on a simulation instability
(``unstable``), on a hand fault (``hand_fault``), when the camera has no
more frames (``camera_ended``) or on Ctrl-C or SIGTERM (``interrupted``). Whatever the reason, the fingers are then held and every
frame's log is returned.

The camera needs ``read() -> (t, bgr_frame)``. The hand needs
``move_fingers(targets_rad)``, ``read() -> state`` (``finger_rad``,
``force``), ``stop()`` and ``finger_names``.
"""

import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from .contours import contains, contour_area
from .control import PID, PIDGains
from .errors import EndOfStream, HandFault, InvalidInput, SegmentationError, SimulationUnstable
from .polar import polar_profile
from .segmentation import extract_object

__all__ = ["LoopConfig", "ShapingLog", "ShapingResult", "shape", "STOP_REASONS"]

STOP_REASONS = (
    "converged", "time_limit", "finger_stall", "force_limit", "object_lost", "off_centre",
    "unstable", "hand_fault", "camera_ended", "interrupted",
)


@dataclass(frozen=True)
class LoopConfig:
    """Settings of the shaping loop.

    Attributes
    ----------
    gains : PIDGains
        The same gains for every finger.
    duration : float
        Time limit of approach and shaping together (s).
    tolerance_px : float
        Convergence bound on every ``|E|`` (px).
    settle_frames : int
        Frames the bound must hold.
    max_drift_px : float
        Largest centroid drift from the initial centre (px).
    max_force : float
        Largest contact force on any finger (N).
    stall_rad : float
        A finger lagging its command by more than this is stalled (rad).
    stall_frames : int
        Frames a stall must last to stop the loop.
    approach_speed : float
        Closing speed before contact (rad/s).
    contact_force : float
        Force that counts as contact (N).
    segmentation : dict
        Keyword arguments for :func:`shapegrasp.extract_object`.
    """

    gains: PIDGains = PIDGains()
    duration: float = 15.0
    tolerance_px: float = 1.5
    settle_frames: int = 15
    max_drift_px: float = 30.0
    max_force: float = 25.0
    stall_rad: float = 0.08
    stall_frames: int = 20
    approach_speed: float = 0.15
    contact_force: float = 0.02
    segmentation: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("duration", "tolerance_px", "max_drift_px", "max_force", "stall_rad", "approach_speed",
                     "contact_force"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise InvalidInput(f"{name} must be a positive number, got {value!r}")
        for name in ("settle_frames", "stall_frames"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise InvalidInput(f"{name} must be a positive integer, got {value!r}")

    def to_dict(self):
        d = asdict(self)
        d["gains"] = self.gains.to_dict()
        return d


@dataclass
class ShapingLog:
    """Per-frame records, appended as the loop runs (lists; see ``arrays``)."""

    t: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    error_px: list = field(default_factory=list)
    global_mse: list = field(default_factory=list)
    finger_rad: list = field(default_factory=list)
    command_rad: list = field(default_factory=list)
    force: list = field(default_factory=list)
    drift_px: list = field(default_factory=list)
    centroid_px: list = field(default_factory=list)

    def append(self, **row):
        for key, value in row.items():
            getattr(self, key).append(value)

    def __len__(self):
        return len(self.t)

    def arrays(self):
        """The log as numpy arrays (``phase`` as strings)."""
        return {k: np.array(v) for k, v in asdict(self).items()}


@dataclass
class ShapingResult:
    stop_reason: str
    message: str
    log: ShapingLog
    final_contour: np.ndarray = None
    timings: dict = field(default_factory=dict)


AREA_RANGE = (0.5, 2.0)  # plausible object area, as a fraction of its initial area


def _errors(frame, click, center, grasp, seg, area0):
    """Segment, then E at the grasp angles and E_g, around the fixed centre."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        region = extract_object(frame, click, **seg)
    if not AREA_RANGE[0] * area0 <= region.area <= AREA_RANGE[1] * area0:
        raise SegmentationError(
            f"the object is lost: the region at the click has {region.area:.0f} px, "
            f"the object had {area0:.0f} px"
        )
    if not contains(region.contour, center):
        raise SegmentationError("the object no longer surrounds the initial centre")
    current = polar_profile(region.contour, center, grasp.initial.step_deg)
    e_all = current.r - grasp.desired.r
    step = grasp.initial.step_deg
    bins = np.array([int(round(f.theta_deg / step)) % len(e_all) for f in grasp.fingers])
    return region, e_all[bins], float(np.mean(e_all**2))


def shape(camera, hand, grasp, config=LoopConfig(), *, on_frame=None, health_check=None, clock=time.perf_counter):
    """Approach, then shape the object; see the module docstring.

    Parameters
    ----------
    camera, hand
        See the module docstring.
    grasp : Grasp
        The selected grasp; its ``initial.center`` is the fixed centre and
        its ``desired`` profile the target.
    config : LoopConfig
    on_frame : callable, optional
        ``on_frame(t, frame, contour, row)`` after each frame (for video).
    health_check : callable, optional
        Called each frame; raises SimulationUnstable (or HandFault) to stop.

    Returns
    -------
    ShapingResult
    """
    center = grasp.center
    area0 = contour_area(grasp.initial.points())
    seg = dict(config.segmentation)
    pids = [PID(config.gains) for _ in grasp.fingers]
    log = ShapingLog()
    n = len(grasp.fingers)
    command = np.asarray(hand.read().finger_rad, float).copy()
    touching = np.zeros(n, bool)
    settled = stalled = 0
    click = center
    last_t = None
    t0 = None
    timings = {"perception": 0.0, "camera": 0.0, "control": 0.0}
    reason, message, contour = "time_limit", "", None
    try:
        while True:
            c0 = clock()
            t, frame = camera.read()
            c1 = clock()
            timings["camera"] += c1 - c0
            t0 = t if t0 is None else t0
            dt = (t - last_t) if last_t is not None else 0.0
            last_t = t
            try:
                region, e, eg = _errors(frame, click, center, grasp, seg, area0)
            except SegmentationError as exc:
                reason, message = "object_lost", str(exc)
                break
            c2 = clock()
            timings["perception"] += c2 - c1
            contour = region.contour
            click = region.centroid
            drift = np.subtract(region.centroid, center)
            state = hand.read()
            q = np.asarray(state.finger_rad, float)
            force = np.asarray(state.force, float)
            phase = "shape" if touching.all() else "approach"
            if dt > 0:
                if phase == "approach":
                    lag = command - q
                    touching |= (force > config.contact_force) | (lag > config.stall_rad)
                    command = np.where(touching, command, command + config.approach_speed * dt)
                else:
                    speed = np.array([pid.update(err, dt) for pid, err in zip(pids, e)])
                    command = command + speed * dt
                command = hand.move_fingers(command)
            timings["control"] += clock() - c2
            row = {"t": t - t0, "phase": phase, "error_px": e.tolist(), "global_mse": eg,
                   "finger_rad": q.tolist(), "command_rad": np.asarray(command).tolist(), "force": force.tolist(),
                   "drift_px": drift.tolist(), "centroid_px": list(region.centroid)}
            log.append(**row)
            if on_frame is not None:
                on_frame(t - t0, frame, contour, row)
            if health_check is not None:
                health_check()
            # stop conditions
            if np.hypot(*drift) > config.max_drift_px:
                reason = "off_centre"
                message = f"the object's centroid drifted {np.hypot(*drift):.1f} px (limit {config.max_drift_px:g})"
                break
            if force.max() > config.max_force:
                reason = "force_limit"
                message = f"{grasp.fingers[int(force.argmax())].name} pushed with {force.max():.1f} N " \
                          f"(limit {config.max_force:g})"
                break
            if phase == "shape":
                settled = settled + 1 if np.all(np.abs(e) < config.tolerance_px) else 0
                if settled >= config.settle_frames:
                    reason = "converged"
                    message = f"every |E| stayed under {config.tolerance_px:g} px for {settled} frames"
                    break
                lagging = (command - q) > config.stall_rad
                stalled = stalled + 1 if lagging.any() else 0
                if stalled >= config.stall_frames:
                    names = ", ".join(f.name for f, lag in zip(grasp.fingers, lagging) if lag)
                    reason, message = "finger_stall", f"{names} stalled: lagging the command by over " \
                                                      f"{config.stall_rad:g} rad for {stalled} frames"
                    break
            if t - t0 >= config.duration:
                reason, message = "time_limit", f"reached the {config.duration:g} s time limit"
                break
    except SimulationUnstable as exc:
        reason, message = "unstable", str(exc)
    except HandFault as exc:
        reason, message = "hand_fault", str(exc)
    except EndOfStream as exc:
        reason, message = "camera_ended", str(exc)
    except KeyboardInterrupt:
        reason, message = "interrupted", "interrupted by the user"
    finally:
        hand.stop()
    return ShapingResult(reason, message, log, contour, timings)
