"""The closed shaping loop (section III-C of the paper, and what it lacked).

``shape(camera, hand, grasp, paths, ...)`` runs, after the hand has been
turned and spread with its fingers open:

1. **approach**: every finger closes at ``approach_speed`` until it touches
   the object (contact force above the hand's contact threshold, or a
   stall: the finger lags its command by ``stall_rad``), then holds;
2. **shaping**: each frame, segment the object, find its **pose** (the
   rigid motion from its initial contour, :mod:`shapegrasp.tracking`),
   carry the desired contour ``Cd`` with it, and measure

   * each finger's error ``E`` *along its real path, in the object's
     frame*: the path as planned on the initial object is carried with the
     object's pose, and ``E`` is how far the current contour, where that
     path first meets it, lies outside the carried ``Cd`` on the same path
     (px; positive: close further);
   * the global error ``E_g``: the paper's MSE over all angles, in the
     object's frame (the current contour brought back by the pose, around
     the initial centroid), and the same in the fixed image frame;
   * IoU and the symmetric Chamfer distance to the carried ``Cd``;

   then the controller sets each finger's closing speed: one PID per finger
   on ``E`` (the paper's, ``controller="pid"``), or the model-based
   :class:`~shapegrasp.control.JacobianController` (``"jacobian"``).
   ``hold_gain`` adds the object's drift and rotation to each finger's
   error, so the fingers push the object back where it came from, and
   ``torque_gain`` the fingers' measured net torque, so the finger that
   turns the object eases off.

Stop reasons (:class:`StopReason`) tell the truth:

* ``converged``: every ``|E|`` under ``tolerance_px`` for ``settle_frames``
  frames **and** ``E_g`` below its start and within ``converge_margin`` of
  its best (plus ``margin_px2`` for pixel noise, at most ``converge_margin``
  of the start);
* ``shape_not_reached``: the fingers are on their targets but the global
  error did not improve enough (and no regrasp is left);
* ``no_progress``: ``E_g`` has not fallen ``progress_fraction`` below its
  best for ``progress_s`` (fingers that cannot settle, and no regrasp is
  left);
* ``diverging``: ``E_g`` stayed more than ``diverge_fraction`` above its
  best for ``diverge_frames`` frames (``hold_fraction`` for
  ``hold_frames`` once the best is below ``hold_below`` of the start); the
  fingers go back to the commands of the best frame first (``restore``);
* ``rotated``: the object turned more than ``max_rotation_deg``;
* ``off_centre``, ``object_lost``, ``finger_stall``, ``force_limit``,
  ``limit`` (a finger at the end of its travel, or one that got there in
  the approach without touching the object), ``time_limit``,
  ``unstable``, ``hand_fault``, ``camera_ended``, ``camera_fault`` (a
  frame that cannot be read, or of another size), ``interrupted``.

**Regrasp** (``max_regrasps > 0``): when the fingers have settled but
``E_g`` is still above ``regrasp_above`` of its start, when it makes no
progress, or when a grasp stops for a reason listed in ``regrasp_on``
(``diverging`` by default, after its fingers went back to its best state;
``limit``, ``force_limit``, ``rotated`` and ``finger_stall`` when listed, if
that grasp's best ``E_g`` is still above ``regrasp_above`` of the start),
the fingers open and the loop watches the object spring back (at least
``OPEN_SECONDS``, then until the fingers are open, at most
``OPEN_MAX_SECONDS``; logged as phase ``open``); then ``regrasp(contour,
desired)`` (given by the caller) selects a new grasp on that relaxed
contour, and the loop closes again; each grasp diverges from its own best.
Every grasp is logged. (The simulation's regrasp picks a configuration it
has not tried yet.) No regrasp starts with less than ``OPEN_SECONDS`` of
the time limit left: the stop stands, and its message says so. A regrasp
that finds no grasp (the caller raises NoValidGrasp before the hand
turns) sends the fingers back to the grasp's best state and stops
(``shape_not_reached``).

Whatever the reason, the fingers are then held and every frame's log is
returned.

The camera needs ``read() -> (t, bgr_frame)``; the hand the
:class:`shapegrasp.drivers.base.Hand` interface.
"""

import time
import warnings
from dataclasses import asdict, dataclass, field, fields
from enum import Enum

import numpy as np

from .checks import COUNT, NON_NEGATIVE, POSITIVE, Range, check_fields, number
from .contours import contains, contour_area
from .control import PID, JacobianController, JacobianGains, PIDGains
from .errors import (CameraError, EndOfStream, HandFault, InvalidInput, SegmentationError, SimulationUnstable,
                     TrackingClipped)
from .metrics import chamfer, iou
from .polar import polar_profile
from .reach import edges, ray_hits
from .segmentation import extract_object, track_object
from .tracking import Tracker

__all__ = ["LoopConfig", "LogRow", "ShapingLog", "ShapingResult", "FingerPath", "StopReason", "shape",
           "CONTROLLERS", "REGRASP_STOPS", "MAX_REGRASPS", "regrasp_stops"]

CONTROLLERS = ("pid", "jacobian")
RESTORES = ("best", "hold")
TRAVEL_ENDS = ("hold", "stop")
ERROR_WINDOW_RANGE_MM = (1.0, 30.0)  # below: narrower than a pad's touch; above: the whole of a hand-sized outline
REGRASP_STOPS = ("diverging", "limit", "force_limit", "rotated", "finger_stall")  # stops a regrasp may follow
MAX_REGRASPS = 10  # regrasps a loop may be allowed


def regrasp_stops(text):
    """The stop names of a comma-separated ``regrasp_on`` (``"diverging, limit"``), for :class:`LoopConfig`
    to check."""
    return tuple(name.strip() for name in text.split(","))


class StopReason(str, Enum):
    """Why the loop stopped (the value is what summaries and logs hold)."""

    CONVERGED = "converged"
    SHAPE_NOT_REACHED = "shape_not_reached"
    NO_PROGRESS = "no_progress"
    DIVERGING = "diverging"
    ROTATED = "rotated"
    OFF_CENTRE = "off_centre"
    OBJECT_LOST = "object_lost"
    FINGER_STALL = "finger_stall"
    FORCE_LIMIT = "force_limit"
    LIMIT = "limit"
    TIME_LIMIT = "time_limit"
    UNSTABLE = "unstable"
    HAND_FAULT = "hand_fault"
    CAMERA_ENDED = "camera_ended"
    CAMERA_FAULT = "camera_fault"
    INTERRUPTED = "interrupted"

    def __str__(self):
        return self.value


@dataclass(frozen=True)
class FingerPath:
    """A finger's path in the image: ``anchor + s * direction``; it closes along ``-direction``.

    ``offset_px`` moves the line the loop measures the finger's error on
    sideways, parallel to the path (px, positive on its left: ``+90 deg``
    from `direction` in the image angle convention): a rounded fingertip
    pad that meets the side at an angle touches, and dents, beside its path
    (:class:`shapegrasp.hands.base.Pad`), and the grasp's ``offset_px`` says
    where.
    """

    name: str
    anchor: tuple
    direction: tuple
    offset_px: float = 0.0

    @classmethod
    def from_finger(cls, finger):
        """The path of a :class:`shapegrasp.selection.Finger` that has one (and its contact's offset)."""
        (x1, y1), (x0, y0) = finger.path
        u = np.array([x1 - x0, y1 - y0], float)
        u /= np.hypot(*u)
        return cls(finger.name, (float(x0), float(y0)), (float(u[0]), float(u[1])), float(finger.offset_px or 0.0))

    def measured_anchor(self):
        """The point of the measured line abreast of `anchor`: ``(2,)`` px."""
        u = np.asarray(self.direction, float)
        return np.asarray(self.anchor, float) + self.offset_px * np.array([-u[1], u[0]])


@dataclass(frozen=True)
class LoopConfig:
    """Settings of the shaping loop.

    Attributes
    ----------
    controller : {"pid", "jacobian"}
    gains : PIDGains
        The same gains for every finger (``pid``).
    jacobian : JacobianGains
        (``jacobian``).
    px_per_rad : float
        How far a fingertip moves along its path per radian of its joint
        near contact (px/rad); the Jacobian's starting model. 0: from the
        hand's kinematics if the caller knows them, else 300.
    duration : float
        Time limit of approach and shaping together (s).
    tolerance_px : float
        Convergence bound on every ``|E|`` (px).
    settle_frames : int
        Frames the bound must hold.
    converge_margin : float
        ``converged`` needs ``E_g <= best * (1 + margin) + min(margin_px2, margin * E_g0)``
        (``E_g0`` the start).
    margin_px2 : float
    diverge_fraction : float
        ``diverging`` when ``E_g > best * (1 + fraction) + margin_px2``...
    diverge_frames : int
        ...for this many frames.
    progress_s : float
        ``no_progress`` (or a regrasp) when ``E_g`` has not fallen below
        ``(1 - progress_fraction)`` times its best for this long (s)...
    progress_fraction : float
    max_rotation_deg : float
    max_drift_px : float
        Largest translation of the object (px).
    hold_gain : float
        Weight of the object's drift and rotation in each finger's error.
    support_px : float
        A finger the object has moved into by more than this (its drift
        along the finger's path, px) may not open: backing off would let
        the object slide further. 0 turns the rule off.
    max_force, contact_force : float or None
        Overload and contact thresholds in the hand's own force unit; None
        takes the hand's (``overload_threshold``, ``contact_threshold``).
    stall_rad : float
        A finger lagging its command by more than this is stalled (rad).
    stall_frames : int
    approach_speed : float
        Closing speed before contact (rad/s).
    max_regrasps : int
    regrasp_above : float
        Regrasp when the settled ``E_g`` is above this fraction of its start
        (a grasp that stops making progress, or whose best state holds
        after it diverged, is kept when ``E_g`` is at or below it).
    hold_below : float
        Once a grasp's best ``E_g`` is at or below this fraction of its
        start, ``diverging`` is quicker: ``E_g`` more than
        ``hold_fraction`` above its best (plus ``margin_px2``, at most
        ``hold_fraction`` of the start) for ``hold_frames`` frames. The
        object turning under the pads then raises the error; stopping
        early keeps the run near its best. 0 turns it off.
    hold_fraction : float
    hold_frames : int
    restore : {"best", "hold"}
        What the fingers do when the loop stops ``diverging``: go back to
        the best frame's commands, or hold where they are.
    torque_gain : float
        Weight (px) of the fingers' net torque about the grasp centre in
        each finger's error: the measured forces times each finger's
        torque per push give the net torque as a share (-1 to 1) of the
        total; a finger whose push adds to it closes less, one that
        opposes it more. 0 turns it off.
    travel_end : {"stop", "hold"}
        What a finger that reaches the closed end of its travel while
        shaping does: stop the loop (``limit``), or hold there while the
        others go on (the loop then ends on the shape's own stops;
        ``limit`` only when every finger is at its end). A finger that
        closes through its whole travel before it touches is always
        ``limit``. On the fake benchmark (``reach``) "hold" halved 57 of
        seed 0's 100 tasks (56 with "stop") but 34 of seed 23's 60 (37).
    regrasp_on : tuple of str
        The stops a regrasp may follow (while ``max_regrasps`` lasts),
        from ``REGRASP_STOPS``: ``diverging`` (the default), ``limit``,
        ``force_limit``, ``rotated``, ``finger_stall``. Any other stop ends
        the run. On the fake benchmark (``reach``, seed 0's 100 tasks) adding
        ``limit`` and ``force_limit`` with three regrasps and 25 s halved
        61, against 56 with the defaults at 10 s or 25 s (README).
    error_window_mm : float
        0 (the default) reads each finger's error ``E`` on its path, as the
        paper does. Above 0, ``E`` is read from the whole profile error
        around the finger's touch instead: the least-squares depth of a
        Gaussian dent of this arc width (sigma, mm, at the object's mean
        radius) centred where the finger touched the object, fitted to the
        global profile error ``D`` there (``sum(k D) / sum(k^2)``). A
        finger then settles where the residual around it balances: past its
        own line's target where the contour on both sides is still outside
        the desired one (the depth that minimises the global error it can
        reach), at the same place where pushes made the target. On the fake
        benchmark (``reach``, 260 unseen tasks) 10 mm halved 157 against
        148 on the path; on MuJoCo it is mixed (one sponge of ten was pushed
        out of the hand, 0.56 -> 2.24 of its start), so it is not the
        default (README). Allowed: 0 or ``ERROR_WINDOW_RANGE_MM`` (1-30 mm);
        the dent is cut at 3 sigma and is never narrower than one profile
        bin. It needs the image scale (`px_per_mm`); without one the errors
        are read on the paths, with a warning.
    px_per_mm : float
        The image scale for `error_window_mm`; 0 takes the grasp's own
        (``Grasp.settings["px_per_mm"]``, set by the ``reach`` method).
    segmentation : dict
        Keyword arguments for :func:`shapegrasp.extract_object`.
    """

    controller: str = "pid"
    gains: PIDGains = PIDGains()
    jacobian: JacobianGains = JacobianGains()
    px_per_rad: float = 0.0
    duration: float = 15.0
    tolerance_px: float = 1.5
    settle_frames: int = 15
    converge_margin: float = 0.10
    margin_px2: float = 2.0
    diverge_fraction: float = 0.15
    diverge_frames: int = 8
    progress_s: float = 3.0
    progress_fraction: float = 0.05
    max_rotation_deg: float = 20.0
    max_drift_px: float = 30.0
    hold_gain: float = 1.5
    support_px: float = 1.0
    max_force: float = None
    contact_force: float = None
    stall_rad: float = 0.08
    stall_frames: int = 20
    approach_speed: float = 0.15
    max_regrasps: int = 0
    regrasp_above: float = 0.5
    hold_below: float = 0.5
    hold_fraction: float = 0.05
    hold_frames: int = 4
    restore: str = "best"
    torque_gain: float = 1.0
    travel_end: str = "stop"
    regrasp_on: tuple = ("diverging",)
    error_window_mm: float = 0.0
    px_per_mm: float = 0.0
    segmentation: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise InvalidInput(f"{self.controller!r} is not a valid controller, must be one of "
                               + ", ".join(f"'{c}'" for c in CONTROLLERS))
        for name, kind in (("gains", PIDGains), ("jacobian", JacobianGains)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidInput(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if not isinstance(self.segmentation, dict):
            raise InvalidInput(f"segmentation must be a dict of extract_object's keyword arguments, got "
                               f"{self.segmentation!r}")
        check_fields(self, LOOP_CONFIG_RANGES)
        object.__setattr__(self, "max_regrasps", number("max_regrasps (--max-regrasps)", self.max_regrasps,
                                                        Range(0, MAX_REGRASPS, integer=True)))
        lo, hi = ERROR_WINDOW_RANGE_MM
        if self.error_window_mm and not lo <= self.error_window_mm <= hi:
            raise InvalidInput(f"error_window_mm must be 0 (errors on the fingers' paths) or an arc sigma in "
                               f"[{lo:g}, {hi:g}] mm, got {self.error_window_mm:g}")
        if self.travel_end not in TRAVEL_ENDS:
            raise InvalidInput(f"{self.travel_end!r} is not a valid travel_end, must be one of "
                               + ", ".join(f"'{c}'" for c in TRAVEL_ENDS))
        on = self.regrasp_on
        if isinstance(on, str) or not isinstance(on, (tuple, list)) or any(r not in REGRASP_STOPS for r in on):
            shown = ",".join(map(str, on)) if isinstance(on, (tuple, list)) else on
            raise InvalidInput(f"regrasp_on (--regrasp-on) must list stop reasons a regrasp may follow, from "
                               f"{', '.join(REGRASP_STOPS)}; got {shown!r}")
        object.__setattr__(self, "regrasp_on", tuple(dict.fromkeys(on)))  # each once, in the order given
        if self.restore not in RESTORES:
            raise InvalidInput(f"{self.restore!r} is not a valid restore, must be one of "
                               + ", ".join(f"'{c}'" for c in RESTORES))

    def to_dict(self):
        d = asdict(self)
        d["gains"] = self.gains.to_dict()
        d["jacobian"] = self.jacobian.to_dict()
        d["regrasp_on"] = list(self.regrasp_on)  # as JSON gives it back
        return d


LOOP_CONFIG_RANGES = {  # what LoopConfig's numbers allow (max_regrasps: up to MAX_REGRASPS)
    **{name: POSITIVE for name in ("duration", "tolerance_px", "max_drift_px", "stall_rad", "approach_speed",
                                   "max_rotation_deg", "diverge_fraction", "progress_s", "progress_fraction")},
    **{name: NON_NEGATIVE for name in ("converge_margin", "margin_px2", "hold_gain", "regrasp_above", "px_per_rad",
                                       "support_px", "hold_below", "hold_fraction", "torque_gain",
                                       "error_window_mm", "px_per_mm")},
    **{name: Range(0.0, low_open=True, optional=True) for name in ("max_force", "contact_force")},
    **{name: COUNT for name in ("settle_frames", "stall_frames", "diverge_frames", "hold_frames")},
}


@dataclass(frozen=True)
class LogRow:
    """One frame of the loop: the record the log, ``log.csv``, the run log and replay share.

    Units: px, px^2, rad, degrees where the name says so; ``force`` is in
    the hand's own unit (``force_unit`` in the summary).
    """

    t: float
    phase: str
    grasp_index: int
    error_px: list
    global_mse: float
    global_mse_fixed: float
    iou: float
    chamfer_px: float
    finger_rad: list
    command_rad: list
    force: list
    drift_px: list
    rotation_deg: float
    centroid_px: list

    def to_dict(self):
        return asdict(self)


LOG_FIELDS = tuple(f.name for f in fields(LogRow))


@dataclass
class ShapingLog:
    """Per-frame :class:`LogRow` records, appended as the loop runs."""

    rows: list = field(default_factory=list)

    def append(self, row):
        self.rows.append(row)

    def __len__(self):
        return len(self.rows)

    def arrays(self):
        """The log as a dict of numpy arrays, one per :class:`LogRow` field."""
        if not self.rows:
            return {name: np.zeros(0) for name in LOG_FIELDS}
        return {name: np.array([getattr(r, name) for r in self.rows]) for name in LOG_FIELDS}


@dataclass
class ShapingResult:
    """What :func:`shape` returns.

    Attributes
    ----------
    stop_reason : StopReason
    message : str
    log : ShapingLog
    final_contour : (N, 2) ndarray or None
    grasps : list
        Every grasp used, the first one included (regrasps append).
    initial_global_mse, best_global_mse : float
    thresholds : dict
        The stop settings in force (for the summary).
    timings : dict
        Wall seconds spent on the camera, perception and control.
    tracking_clipped_frames : int
        Frames whose tracked region ran along the tracker's motion limit
        (:class:`~shapegrasp.errors.TrackingClipped`: the object jumped
        further than it allows, or a neighbour of its colour touched it).
    """

    stop_reason: StopReason
    message: str
    log: ShapingLog
    final_contour: np.ndarray = None
    grasps: list = field(default_factory=list)
    initial_global_mse: float = None
    best_global_mse: float = None
    thresholds: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    tracking_clipped_frames: int = 0


ENDING_ERRORS = {  # the errors that end the loop, with their stop reasons
    SegmentationError: StopReason.OBJECT_LOST,
    SimulationUnstable: StopReason.UNSTABLE,
    HandFault: StopReason.HAND_FAULT,
    EndOfStream: StopReason.CAMERA_ENDED,
    CameraError: StopReason.CAMERA_FAULT,
}
AREA_RANGE = (0.5, 2.0)  # plausible object area, as a fraction of its initial area
PROFILE_SAMPLES = 36  # global-error samples in the Jacobian controller's error vector


class _Stop(Exception):
    """A stop of the loop. ``may_regrasp``: a stop a regrasp may replace whatever ``regrasp_on`` says (the
    fingers settled, or stopped making progress, above ``regrasp_above``); ``restored``: the fingers have
    gone back to the best state already."""

    def __init__(self, reason, message, may_regrasp=False):
        super().__init__(message)
        self.reason, self.message, self.may_regrasp = reason, message, may_regrasp
        self.restored = False


@dataclass
class _Measurement:
    region: object
    pose: object
    error: np.ndarray
    global_mse: float
    global_mse_fixed: float
    iou: float
    chamfer_px: float
    profile_error: np.ndarray
    clipped: bool = False  # the tracked region ran along its motion limit (TrackingClipped)


class _Task:
    """What the loop measures against: the grasp's paths and the desired contour, carried with the object."""

    def __init__(self, grasp, paths, initial_contour, desired_contour, seg, window_px=0.0):
        self.grasp = grasp
        self.window_px = window_px
        self.paths = list(paths)
        self.anchor = np.array([p.measured_anchor() for p in self.paths], float)  # on the line each error is read
        self.direction = np.array([p.direction for p in self.paths], float)
        self.center = np.asarray(grasp.center, float)
        # each finger's torque about the centre per unit push (any point of its path gives the same moment)
        arm = self.anchor - self.center
        self.torque = arm[:, 1] * self.direction[:, 0] - arm[:, 0] * self.direction[:, 1]
        self.desired = np.asarray(desired_contour, float)
        self.area0 = contour_area(np.asarray(initial_contour, float))
        self.tracker = Tracker(initial_contour, self.center)
        self.prof_d = grasp.desired
        self.prof_d_fixed = polar_profile(self.desired, self.center, grasp.desired.step_deg)
        self.seg = seg
        self.region = None  # the last frame's region, the tracking prior (None: find the object at the click)
        step = grasp.desired.step_deg
        n = len(grasp.desired.r)
        self.sample_bins = np.round(np.linspace(0, n, PROFILE_SAMPLES, endpoint=False)).astype(int) % n
        self.step = step
        self.window = _window_weights(grasp, self.center, window_px) if window_px > 0 else None

    def measure(self, frame, click):
        if self.region is not None and frame.shape[:2] != self.region.mask.shape:
            raise CameraError(f"the camera's frames changed size, from {self.region.mask.shape[1]}x"
                              f"{self.region.mask.shape[0]} to {frame.shape[1]}x{frame.shape[0]}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("ignore")
            warnings.simplefilter("always", TrackingClipped)  # counted (the summary's tracking_clipped_frames)
            if self.region is None:
                region = extract_object(frame, click, **self.seg)
            else:  # the previous region as a prior, in a window: a finger or shadow neither splits nor swallows it
                region = track_object(frame, self.region, **self.seg)
        if not AREA_RANGE[0] * self.area0 <= region.area <= AREA_RANGE[1] * self.area0:
            raise _Stop(StopReason.OBJECT_LOST, f"the object is lost: the region at the click has {region.area:.0f} "
                                                f"px, the object had {self.area0:.0f} px")
        self.region = region
        contour = region.contour
        pose = self.tracker.update(contour)
        back = pose.invert(contour)
        if not contains(back, self.center):
            raise _Stop(StopReason.OBJECT_LOST, "the object's contour no longer surrounds its centre")
        current = polar_profile(back, self.center, self.step)
        d = current.r - self.prof_d.r
        eg = float(np.mean(d**2))
        if contains(contour, self.center):
            fixed = polar_profile(contour, self.center, self.step)
            eg_fixed = float(np.mean((fixed.r - self.prof_d_fixed.r) ** 2))
        else:
            eg_fixed = float("nan")
        carried = pose.apply(self.desired)
        # each finger's planned path, carried with the object: the error is the shape where the dent is wanted,
        # even when the object has slid along the finger
        t = np.deg2rad(pose.angle_deg)
        rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        anchor, direction = pose.apply(self.anchor), self.direction @ rot.T
        s_now, _ = ray_hits(edges(contour), anchor, direction)
        s_goal, _ = ray_hits(edges(carried), anchor, direction)
        missed = [p.name for p, s in zip(self.paths, s_now) if not np.isfinite(s)]
        if missed:
            raise _Stop(StopReason.OBJECT_LOST, f"{', '.join(missed)}'s path no longer meets the object")
        s_goal = np.where(np.isfinite(s_goal), s_goal, s_now)  # a path that misses Cd: nothing to push
        error = s_now - s_goal if self.window is None else self.window @ d
        return _Measurement(region, pose, error, eg, eg_fixed, iou(contour, carried), chamfer(contour, carried),
                            d[self.sample_bins], clipped=any(w.category is TrackingClipped for w in caught))


def _window_px(config, grasp):
    """`error_window_mm` in image px (0: errors on the paths)."""
    scale = config.px_per_mm or grasp.settings.get("px_per_mm") or 0.0
    if config.error_window_mm and not scale:
        warnings.warn(f"error_window_mm={config.error_window_mm:g} needs the image scale (LoopConfig.px_per_mm, or "
                      "a grasp chosen with px_per_mm): the fingers' errors are read on their paths")
    return float(config.error_window_mm) * float(scale)


def _window_weights(grasp, center, window_px):
    """``(F, n)`` weights over the profile's bins: row ``f`` times ``D`` is finger ``f``'s least-squares dent
    depth, for a Gaussian dent of sigma `window_px` (arc length at the mean radius, cut at 3 sigma) centred on
    the angle of its touch about `center`."""
    n = len(grasp.desired.r)
    sigma_deg = max(np.rad2deg(window_px / max(float(np.mean(grasp.initial.r)), 1e-9)), grasp.desired.step_deg)
    touch = np.array([f.contact for f in grasp.fingers], float) - center
    theta_f = np.rad2deg(np.arctan2(touch[:, 1], touch[:, 0]))
    diff = (np.arange(n)[None, :] * grasp.desired.step_deg - theta_f[:, None] + 180.0) % 360.0 - 180.0
    k = np.where(np.abs(diff) <= 3.0 * sigma_deg, np.exp(-0.5 * (diff / sigma_deg) ** 2), 0.0)
    return k / np.maximum(np.sum(k**2, axis=1, keepdims=True), 1e-12)


def _hold_terms(task, pose, gain):
    """Each finger's share of pushing the object back to its initial pose (px)."""
    if gain == 0:
        return np.zeros(len(task.paths))
    drift = np.array([pose.dx, pose.dy])
    along = task.direction @ drift  # > 0: the object moved towards that finger
    return gain * (along - np.deg2rad(pose.angle_deg) * task.torque)


def _torque_terms(task, force, gain):
    """Each finger's share of cancelling the fingers' net torque about the grasp centre (px): a finger whose push
    adds to it eases off, one that opposes it pushes on, in proportion to the torque's share of the total."""
    f = np.maximum(np.asarray(force, float), 0.0)
    total = float(np.sum(f * np.abs(task.torque)))
    scale = float(np.max(np.abs(task.torque)))
    if total <= 0 or scale <= 0:
        return np.zeros(len(task.paths))
    imbalance = float(np.sum(f * task.torque)) / total  # -1..1
    return -gain * imbalance * task.torque / scale


class _Controller:
    """The per-finger PIDs or the Jacobian controller behind one call."""

    def __init__(self, config, task, n):
        self.kind = config.controller
        self.n = n
        if self.kind == "pid":
            self.pids = [PID(config.gains) for _ in range(n)]
        else:
            k = config.px_per_rad or 300.0
            self.jc = JacobianController(self._initial_jacobian(task, k), config.jacobian)

    @staticmethod
    def _initial_jacobian(task, px_per_rad):
        n = len(task.paths)
        theta_f = np.rad2deg(np.arctan2(task.anchor[:, 1] - task.center[1], task.anchor[:, 0] - task.center[0]))
        sample_deg = task.sample_bins * task.step
        diff = (sample_deg[:, None] - theta_f[None, :] + 180.0) % 360.0 - 180.0
        bump = np.where(np.abs(diff) < 20.0, 0.5 * (1 + np.cos(np.pi * diff / 20.0)), 0.0)
        return -px_per_rad * np.vstack([np.eye(n), bump / np.sqrt(PROFILE_SAMPLES)])

    def speeds(self, m, hold, command, dt):
        e = m.error + hold
        if self.kind == "pid":
            return np.array([pid.update(err, dt) for pid, err in zip(self.pids, e)])
        y = np.concatenate([e, m.profile_error / np.sqrt(PROFILE_SAMPLES)])
        return self.jc.speeds(y, command, dt)


def _thresholds(config, hand):
    contact = config.contact_force if config.contact_force is not None else getattr(hand, "contact_threshold", 0.02)
    overload = config.max_force if config.max_force is not None else getattr(hand, "overload_threshold", 25.0)
    return float(contact), float(overload)


@dataclass
class _Run:
    """What one call of :func:`shape` works with besides the loop's state: the camera, the hand, the settings,
    the log and its callback, and the camera time of the first frame (``t0``, None before it)."""

    camera: object
    hand: object
    config: LoopConfig
    log: ShapingLog
    on_frame: object = None
    t0: float = None

    @property
    def t_end(self):
        """The loop's time limit on the camera clock (None before the first frame)."""
        return None if self.t0 is None else self.t0 + self.config.duration

    def record(self, t, frame, phase, state, m, q, force):
        """Log one frame (camera time `t`) and pass it to ``on_frame``."""
        row = LogRow(t=t - self.t0, phase=phase, grasp_index=len(state.grasps) - 1, error_px=m.error.tolist(),
                     global_mse=m.global_mse, global_mse_fixed=m.global_mse_fixed, iou=m.iou,
                     chamfer_px=m.chamfer_px, finger_rad=q.tolist(),
                     command_rad=np.asarray(state.command, float).tolist(), force=force.tolist(),
                     drift_px=[m.pose.dx, m.pose.dy], rotation_deg=m.pose.angle_deg,
                     centroid_px=list(m.region.centroid))
        self.log.append(row)
        if self.on_frame is not None:
            self.on_frame(row.t, frame, m.region.contour, row.to_dict())


def shape(camera, hand, grasp, config=LoopConfig(), *, paths=None, initial_contour=None, desired_contour=None,
          regrasp=None, on_frame=None, health_check=None, clock=time.perf_counter):
    """Approach, then shape the object; see the module docstring.

    Parameters
    ----------
    camera, hand
        See the module docstring.
    grasp : Grasp
        The selected grasp: its centre, its desired profile, its fingers.
    config : LoopConfig
    paths : sequence of FingerPath, optional
        Each finger's real path in the image; by default the grasp's own
        (``Grasp.fingers[i].path``, from the ``reach`` method), else rays
        from the centre through each contact (the paper's model).
    initial_contour, desired_contour : (N, 2) arrays, optional
        Default: the grasp's profiles as contours.
    regrasp : callable, optional
        ``regrasp(contour, desired) -> (grasp, paths)``: a new grasp on the
        current contour (the hand turned and spread, its fingers open), or
        raises :class:`~shapegrasp.errors.NoValidGrasp`.
    on_frame : callable, optional
        ``on_frame(t, frame, contour, row)`` after each frame, ``row`` a
        :class:`LogRow` dict.
    health_check : callable, optional
        Called each frame; raises SimulationUnstable (or HandFault) to stop.

    Returns
    -------
    ShapingResult
    """
    initial_contour = grasp.initial.points() if initial_contour is None else np.asarray(initial_contour, float)
    desired_contour = grasp.desired.points() if desired_contour is None else np.asarray(desired_contour, float)
    if paths is None:
        paths = _default_paths(grasp)
    task = _Task(grasp, paths, initial_contour, desired_contour, dict(config.segmentation),
                 _window_px(config, grasp))
    n = len(grasp.fingers)
    contact_force, max_force = _thresholds(config, hand)
    lo, hi = getattr(hand, "FINGER_RANGE", (0.0, np.inf))
    state = _LoopState(task=task, controller=_Controller(config, task, n), grasps=[grasp],
                       command=np.asarray(hand.read().finger_rad, float).copy(), n=n,
                       force_unit=getattr(hand, "force_unit", "N"))
    run = _Run(camera, hand, config, ShapingLog(), on_frame)
    log = run.log
    timings = {"perception": 0.0, "camera": 0.0, "control": 0.0}
    eg0 = float(np.mean(grasp.difference**2))
    best = {"mse": eg0, "command": state.command.copy()}  # this grasp's best state
    best_mse = eg0  # the best of every grasp
    click = tuple(task.center)
    last_t = None
    reason, message, contour = StopReason.TIME_LIMIT, "", None
    thresholds = {k: getattr(config, k) for k in ("tolerance_px", "settle_frames", "converge_margin", "margin_px2",
                                                  "diverge_fraction", "diverge_frames", "progress_s",
                                                  "progress_fraction", "max_rotation_deg",
                                                  "max_drift_px", "stall_rad", "stall_frames", "max_regrasps",
                                                  "regrasp_above", "hold_below", "hold_fraction", "hold_frames",
                                                  "travel_end")}
    thresholds |= {"contact_force": contact_force, "max_force": max_force,
                   "force_unit": getattr(hand, "force_unit", "N"), "regrasp_on": list(config.regrasp_on)}
    try:
        while True:
            c0 = clock()
            t, frame = camera.read()
            c1 = clock()
            timings["camera"] += c1 - c0
            run.t0 = t if run.t0 is None else run.t0
            state.t = t
            dt = (t - last_t) if last_t is not None else 0.0
            last_t = t
            m = state.task.measure(frame, click)
            state.clipped_frames += m.clipped
            c2 = clock()
            timings["perception"] += c2 - c1
            contour = m.region.contour
            click = m.region.centroid
            hs = hand.read()
            q = np.asarray(hs.finger_rad, float)
            force = np.asarray(hs.force, float)
            phase = state.phase
            if dt > 0:  # never beyond the hand's range: the end of travel is a stop (limit), not a refused command
                command = np.clip(_next_command(state, config, m, q, force, contact_force, dt), lo, hi)
                state.command = hand.move_fingers(command)
            timings["control"] += clock() - c2
            run.record(t, frame, phase, state, m, q, force)
            if health_check is not None:
                health_check()
            if phase == "shape" and (state.progress_t is None
                                     or m.global_mse < best["mse"] * (1 - config.progress_fraction)):
                state.progress_t = t
            if phase == "shape" and m.global_mse < best["mse"]:
                best = {"mse": m.global_mse, "command": np.asarray(state.command, float).copy()}
                best_mse = min(best_mse, m.global_mse)
            try:
                for check in (_check_pose, _check_force, _check_limit):
                    check(config, state, m, force, max_force, (lo, hi))
                if phase == "shape":
                    _check_shape(config, state, m, q, eg0, best, t)
            except _Stop as stop:
                m, end = _regrasp_or_end(run, state, stop, m, best, eg0, regrasp)
                contour, click = m.region.contour, m.region.centroid
                if end is not None:
                    raise end from None
                best = {"mse": np.inf, "command": np.zeros(n)}  # each grasp diverges from its own best
                last_t = None  # the regrasp's time is no approach step (it would jump the fingers in)
                continue
            if t - run.t0 >= config.duration:
                raise _Stop(StopReason.TIME_LIMIT, f"reached the {config.duration:g} s time limit")
    except _Stop as stop:
        reason, message = stop.reason, stop.message
        if reason is StopReason.DIVERGING and not stop.restored:  # back to the best state
            # seen (or held), and watch it settle
            try:
                restored = _restore(run, state, _restore_target(config, state, best), click)
            except (*ENDING_ERRORS, KeyboardInterrupt) as exc:  # (here the handlers below are not reached)
                reason, message = _ending(exc)
                restored, message = None, f"{message} (going back to the best state)"
            if restored is not None:
                contour = restored.region.contour
                message += f" (there, the global error is {restored.global_mse:.1f} px^2)"
    except (*ENDING_ERRORS, KeyboardInterrupt) as exc:
        reason, message = _ending(exc)
    finally:
        try:
            confirmed = hand.stop()
        except KeyboardInterrupt:  # a Ctrl-C during the stop, held until T was sent: the run was interrupted
            confirmed, reason, message = None, StopReason.INTERRUPTED, "interrupted by the user while stopping"
    if confirmed is False:  # (None: a hand that cannot tell)
        message += " (the hand did not confirm the stop: it may still be moving)"
    if state.at_end.any() and reason is not StopReason.LIMIT:
        names = ", ".join(p.name for p, e in zip(state.task.paths, state.at_end) if e)
        message += f" ({names} held at the end of travel)"
    return ShapingResult(reason, message, log, contour, state.grasps, eg0, best_mse, thresholds, timings,
                         state.clipped_frames)


def _ending(exc):
    """The stop reason and message of an exception that ends the loop (one of ``ENDING_ERRORS``, or Ctrl-C)."""
    if isinstance(exc, KeyboardInterrupt):
        return StopReason.INTERRUPTED, "interrupted by the user"
    return next(reason for kind, reason in ENDING_ERRORS.items() if isinstance(exc, kind)), str(exc)


def _regrasp_or_end(run, state, stop, m, best, eg0, regrasp):
    """What follows `stop`: a regrasp, or the end of the run.

    A regrasp follows when one is given and allowed (``max_regrasps``), and
    the stop may be replaced by one (``may_regrasp``, or its reason is in
    ``regrasp_on``). A ``diverging`` stop first goes back to this grasp's
    best state, and a shape there at or below ``regrasp_above`` of the start
    is kept; so is any other shape that was, at its best. The fingers then
    open, and a new grasp is chosen on the contour the object relaxed to.

    Returns ``(measurement, end)``: the last frame measured, and None when
    the new grasp's approach begins, or the stop that ends the run (`stop`
    itself, or the regrasp's own when it found no grasp).
    """
    config = run.config
    if regrasp is None or state.regrasps >= config.max_regrasps or not (
            stop.may_regrasp or stop.reason.value in config.regrasp_on):
        return m, stop
    if stop.reason is StopReason.DIVERGING:
        # back to this grasp's best state; a good shape there is kept
        m = _restore(run, state, _restore_target(config, state, best), m.region.centroid) or m
        stop.restored = True
        if m.global_mse <= config.regrasp_above * eg0:
            stop.message += f" (there, the global error is {m.global_mse:.1f} px^2: kept, no regrasp)"
            return m, stop
        stop.message += f" (there, the global error is {m.global_mse:.1f} px^2)"
    elif not stop.may_regrasp and best["mse"] <= config.regrasp_above * eg0:
        return m, stop  # this grasp has shaped well: no regrasp
    if state.t - run.t0 > config.duration - OPEN_SECONDS:  # no time left to open, choose and close again
        stop.message += " (no time left for a regrasp)"
        return m, stop
    m = _open(run, state, m.region.centroid) or m
    try:
        _regrasp(state, run.hand, config, regrasp, m.region.contour, m)
    except _Stop as none:  # no grasp to take (the hand has not turned): back to this one's best state
        none.message = f"{stop.message}; then {none.message}"
        if np.isfinite(best["mse"]):
            restored = _restore(run, state, best["command"], m.region.centroid)
            if restored is not None:
                m = restored
                none.message += (f" (the fingers went back to this grasp's best state: global error "
                                 f"{restored.global_mse:.1f} px^2)")
        else:
            none.message += " (this grasp never shaped the object: the fingers stay open)"
        return m, none
    return m, None


RESTORE_SECONDS = 1.0  # (s) watched after going back to the best state
OPEN_SECONDS = 0.5  # (s) watched at least as the fingers open before a regrasp (the fake sponge relaxes in 0.08 s)
OPEN_MAX_SECONDS = 2.0  # (s) at most, waiting for them to reach open
OPEN_TOLERANCE_RAD = 0.05


def _restore_target(config, state, best):
    """The commands a ``diverging`` stop goes back to: the best frame's, or where the fingers are (``restore``)."""
    return best["command"] if config.restore == "best" else np.asarray(state.command, float).copy()


def _restore(run, state, command, click):
    """Command the best state's fingers and log the frames while they get there (at most ``RESTORE_SECONDS``,
    never past the loop's time limit); the last measurement, or None."""
    state.command = run.hand.move_fingers(command)
    return _watch(run, state, click, "restore", RESTORE_SECONDS, RESTORE_SECONDS)


def _open(run, state, click):
    """Open the fingers before a regrasp and log the object springing back: at least ``OPEN_SECONDS``, then
    until every finger is within ``OPEN_TOLERANCE_RAD`` of open (at most ``OPEN_MAX_SECONDS``, never past
    the loop's time limit). The next grasp is chosen on the contour the object relaxes to. The last measurement,
    or None."""
    state.command = run.hand.move_fingers(np.zeros(state.n))
    return _watch(run, state, click, "open", OPEN_SECONDS, OPEN_MAX_SECONDS,
                  lambda q: bool(np.all(np.abs(q - state.command) <= OPEN_TOLERANCE_RAD)))


def _watch(run, state, click, phase, min_s, max_s, done=lambda q: True):
    """Log frames with the fingers on their command: `min_s` at least, then until ``done(finger_rad)``, at
    most `max_s` and never past the loop's time limit; the last measurement, or None."""
    t_end = run.t_end
    last, start = None, None
    try:
        while True:
            t, frame = run.camera.read()
            start = t if start is None else start
            state.t = t
            m = state.task.measure(frame, click)
            if getattr(run.hand, "holds_speed", False):  # a speed lasts until the next command: steer it each frame
                run.hand.move_fingers(state.command)
            hs = run.hand.read()
            q = np.asarray(hs.finger_rad, float)
            run.record(t, frame, phase, state, m, q, np.asarray(hs.force, float))
            last, click = m, m.region.centroid
            if (t - start >= min_s and done(q)) or t - start >= max_s or (t_end is not None and t >= t_end):
                return last
    except (_Stop, SegmentationError, EndOfStream):
        return last


def _default_paths(grasp):
    if all(f.path is not None for f in grasp.fingers):
        return [FingerPath.from_finger(f) for f in grasp.fingers]
    c = np.asarray(grasp.center, float)
    out = []
    for f in grasp.fingers:
        u = np.array([np.cos(np.deg2rad(f.theta_deg)), np.sin(np.deg2rad(f.theta_deg))])
        out.append(FingerPath(f.name, tuple(c), tuple(u)))
    return out


@dataclass
class _LoopState:
    task: object
    controller: object
    grasps: list
    command: np.ndarray
    n: int
    phase: str = "approach"
    touching: np.ndarray = None
    settled: int = 0
    stalled: int = 0
    diverging: int = 0
    regrasps: int = 0
    progress_t: float = None  # when E_g last fell clearly below its best
    force_unit: str = "N"
    at_end: np.ndarray = None  # fingers that have held at the end of their travel while shaping
    t: float = 0.0  # the last frame's time (camera clock, s)
    clipped_frames: int = 0  # frames whose tracked region ran along its motion limit

    def __post_init__(self):
        self.touching = np.zeros(self.n, bool)
        self.at_end = np.zeros(self.n, bool)


def _next_command(state, config, m, q, force, contact_force, dt):
    if state.phase == "approach":
        lag = state.command - q
        state.touching |= (force > contact_force) | (lag > config.stall_rad)
        command = np.where(state.touching, state.command, state.command + config.approach_speed * dt)
        if state.touching.all():
            state.phase = "shape"
        return command
    hold = _hold_terms(state.task, m.pose, config.hold_gain)
    if config.torque_gain > 0:
        hold = hold + _torque_terms(state.task, force, config.torque_gain)
    speed = state.controller.speeds(m, hold, state.command, dt)
    if config.support_px > 0:
        into = state.task.direction @ np.array([m.pose.dx, m.pose.dy]) > config.support_px
        speed = np.where(into, np.maximum(speed, 0.0), speed)
    return state.command + speed * dt


def _check_pose(config, state, m, force, max_force, limits):
    if m.pose.drift_px > config.max_drift_px:
        raise _Stop(StopReason.OFF_CENTRE, f"the object moved {m.pose.drift_px:.1f} px (limit {config.max_drift_px:g})")
    if abs(m.pose.angle_deg) > config.max_rotation_deg:
        raise _Stop(StopReason.ROTATED, f"the object turned {m.pose.angle_deg:+.1f} deg "
                                        f"(limit {config.max_rotation_deg:g})")


def _check_force(config, state, m, force, max_force, limits):
    if force.max() > max_force:
        name = state.task.paths[int(force.argmax())].name
        raise _Stop(StopReason.FORCE_LIMIT, f"{name} pushed with {force.max():.3g} {state.force_unit} "
                                            f"(limit {max_force:g})")


def _check_limit(config, state, m, force, max_force, limits):
    at_end = np.asarray(state.command) >= limits[1] - 1e-6
    if at_end.any():
        names = ", ".join(p.name for p, e in zip(state.task.paths, at_end) if e)
        travel = "its travel" if at_end.sum() == 1 else "their travel"
        if state.phase == "approach":  # closed all the way through where the object should be
            raise _Stop(StopReason.LIMIT, f"{names} reached the end of {travel} without touching the object")
        if config.travel_end == "stop" or at_end.all():
            raise _Stop(StopReason.LIMIT, f"{names} reached the end of {travel}")
        state.at_end |= at_end  # held there (the command is clipped to the travel): the others go on


def _check_shape(config, state, m, q, eg0, best, t):
    """Convergence, divergence, progress and stalls: raises their _Stop (``may_regrasp`` where a regrasp may
    take its place: the fingers settled, or stopped making progress, with the shape still short), or None."""
    lagging = (state.command - q) > config.stall_rad
    state.stalled = state.stalled + 1 if lagging.any() else 0
    if state.stalled >= config.stall_frames:
        names = ", ".join(p.name for p, lag in zip(state.task.paths, lagging) if lag)
        raise _Stop(StopReason.FINGER_STALL, f"{names} stalled: lagging the command by over {config.stall_rad:g} rad "
                                             f"for {state.stalled} frames")
    early = config.hold_below > 0 and best["mse"] <= config.hold_below * eg0
    fraction, frames = ((config.hold_fraction, config.hold_frames) if early
                        else (config.diverge_fraction, config.diverge_frames))
    margin = min(config.margin_px2, fraction * eg0) if early else config.margin_px2
    worse = m.global_mse > best["mse"] * (1 + fraction) + margin
    state.diverging = state.diverging + 1 if worse else 0
    if state.diverging >= frames:
        how = "went back to the best state" if config.restore == "best" else "hold where they are"
        raise _Stop(StopReason.DIVERGING, f"the global error stayed over {100 * fraction:g}% above "
                                          f"its best ({best['mse']:.1f} px^2) for {state.diverging} frames: "
                                          f"now {m.global_mse:.1f}; the fingers {how}")
    state.settled = state.settled + 1 if np.all(np.abs(m.error) < config.tolerance_px) else 0
    if state.settled < config.settle_frames:
        if t - state.progress_t < config.progress_s:
            return None
        raise _Stop(StopReason.NO_PROGRESS, f"the global error has not fallen {100 * config.progress_fraction:g}% "
                                            f"below its best ({best['mse']:.1f} px^2, start {eg0:.1f}) for "
                                            f"{config.progress_s:g} s",
                    may_regrasp=m.global_mse > config.regrasp_above * eg0)  # (a shape below it is kept)
    # the absolute allowance (for pixel noise) is at most the margin's share of the start: on a small error it
    # would otherwise let the shape double from its best and still converge
    near_best = m.global_mse <= best["mse"] * (1 + config.converge_margin) + min(config.margin_px2,
                                                                                  config.converge_margin * eg0)
    short = m.global_mse > config.regrasp_above * eg0  # a regrasp may try for more
    if m.global_mse < eg0 and near_best:
        raise _Stop(StopReason.CONVERGED, f"every |E| stayed under {config.tolerance_px:g} px for {state.settled} "
                                          f"frames; global error {eg0:.1f} -> {m.global_mse:.1f} px^2",
                    may_regrasp=short)
    raise _Stop(StopReason.SHAPE_NOT_REACHED, f"every finger reached its target, but the global error is "
                                              f"{m.global_mse:.1f} px^2 (start {eg0:.1f}, best {best['mse']:.1f})",
                may_regrasp=True)


def _regrasp(state, hand, config, regrasp, contour, m):
    """Select again on the contour the object has relaxed to (the fingers open), then close again: the new
    grasp's task, controller and approach go into `state`."""
    from .errors import NoValidGrasp

    state.regrasps += 1
    task = state.task
    carried = m.pose.apply(task.desired)
    try:
        grasp, paths = regrasp(contour, carried)
    except NoValidGrasp as exc:
        raise _Stop(StopReason.SHAPE_NOT_REACHED, f"regrasp {state.regrasps} found no grasp: {exc}") from None
    state.grasps.append(grasp)
    state.command = np.asarray(hand.read().finger_rad, float).copy()  # approach from where regrasp() left them
    new = _Task(grasp, paths, contour, carried, task.seg, task.window_px)
    state.task = new
    state.controller = _Controller(config, new, state.n)
    state.phase = "approach"
    state.progress_t = None
    state.touching = np.zeros(state.n, bool)
    state.at_end = np.zeros(state.n, bool)
    state.settled = state.stalled = state.diverging = 0
