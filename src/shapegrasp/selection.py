"""Grasp selection (section III-B of the paper, and beyond it).

``select_grasp(initial, desired, center=...)`` has two methods.

``method="reach"`` (the default) searches the hand's own configuration
space (yaw and spread for the Barrett hand) with each finger on its real
path, and scores configurations by the predicted reduction of the global
error, discounted for unbalanced pushes; see :mod:`shapegrasp.reach`. Every
grasp it returns is one the hand can take, so its ``config`` is used
directly to turn and spread the hand. It needs the image scale
(``px_per_mm``) to know the hand's paths; without it the paper's radial
model is used and a :class:`~shapegrasp.errors.ScaleUnknown` warning says
so. The palm centre is ``palm_center`` (by default the object's centroid:
the object is put on the middle of the palm).

``method="paper"`` is the paper's algorithm, literally. It runs:

1. polar profiles ``Ci`` and ``Cd`` of both contours around `center`
   (:func:`shapegrasp.polar.polar_profile`, which documents the binning);
2. the difference ``D(theta) = Ci(theta) - Cd(theta)`` (equation (2));
3. its peaks, in two passes (equation (3), :func:`find_peaks`);
4. the grasps the hand can reach among all triplets of peaks (the hand
   model's ``find_grasps``; for the Barrett hand, Algorithm 1 as settled in
   :mod:`shapegrasp.hands.barrett`), without enumerating every triplet;
5. ranking by total delta-r, ties broken by the central angle, then the
   F1 angle, then the F2 angle (grid order).

Settled ambiguities
-------------------
* Angles: see :mod:`shapegrasp.contours` (degrees, ``atan2(dy, dx)`` in image
  coordinates, clockwise on screen).
* Binning: see :mod:`shapegrasp.polar`.
* Peaks: pass 1 keeps ``k`` with ``D[k-1] <= D[k] > D[k+1]`` (circular); pass
  2 keeps the pass-1 peaks whose value satisfies the same test against their
  neighbours among the pass-1 peaks sorted by angle (circular; a single
  pass-1 peak is kept). The positivity filter ``delta_r > 0`` runs **after**
  pass 2, in the paper's order.
* ``phi`` is the angular distance from F3 to the F1 peak; see
  :mod:`shapegrasp.hands.barrett`.
* Each finger's ``theta_deg`` is where the hand puts it (``theta_c``,
  ``theta_c +- phi``), on the grid; its ``delta_r`` is ``D`` there.
  ``total_delta_r``, the ranking score, sums the matched peaks' ``delta_r``.
"""

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from . import hands, kernels
from .contours import contains, validate_contour
from .errors import InvalidInput, NoValidGrasp, ScaleUnknown
from .polar import PolarProfile, polar_profiles
from .reach import ReachSettings, evaluate_config, search

__all__ = ["Finger", "GraspOption", "Grasp", "select_grasp", "grasp_at", "find_peaks", "METHODS", "ReachSettings"]

METHODS = ("reach", "paper")


@dataclass(frozen=True)
class Finger:
    """One finger of a grasp.

    Attributes
    ----------
    name : str
    theta_deg : float
        Finger path angle.
    contact : tuple of float
        ``(x, y)`` where the path meets the initial contour ``Ci``; for a
        hand whose fingertip ends in a rounded pad (``reach`` only), where
        the pad first touches it, ``offset_px`` beside the path.
    target : tuple of float
        ``(x, y)`` where it meets the desired contour ``Cd`` (on the line
        through the contact, parallel to the path).
    delta_r : float
        ``D(theta_deg)``: how far the finger should push, in pixels.
    path : tuple of 2 (x, y) tuples, optional
        The finger's path in the image, from its open to its closed end
        (``reach`` only).
    push_px, push_mm : float, optional
        Contact to target along the path (``push_mm`` when the scale is
        known).
    incidence_deg : float, optional
        Angle between the path and the contour's normal at the contact.
    offset_px : float, optional
        The contact's distance from the path (px, positive on its left:
        ``+90 deg`` from its closed-to-open direction in the image angle
        convention); 0 on the path (``reach`` only).
    """

    name: str
    theta_deg: float
    contact: tuple
    target: tuple
    delta_r: float
    path: tuple = None
    push_px: float = None
    push_mm: float = None
    incidence_deg: float = None
    offset_px: float = None

    def to_dict(self):
        return {
            "name": self.name,
            "theta_deg": self.theta_deg,
            "contact": list(self.contact),
            "target": list(self.target),
            "delta_r": self.delta_r,
            "path": [list(p) for p in self.path] if self.path is not None else None,
            "push_px": self.push_px,
            "push_mm": self.push_mm,
            "incidence_deg": self.incidence_deg,
            "offset_px": self.offset_px,
        }


@dataclass(frozen=True)
class GraspOption:
    """One valid grasp in the ranking, without its contact geometry."""

    theta_c_deg: float
    phi_deg: float
    finger_theta_deg: tuple
    total_delta_r: float
    config: dict = None
    score: float = None

    def to_dict(self):
        return {
            "theta_c_deg": self.theta_c_deg,
            "phi_deg": self.phi_deg,
            "finger_theta_deg": list(self.finger_theta_deg),
            "total_delta_r": self.total_delta_r,
            "config": dict(self.config) if self.config is not None else None,
            "score": self.score,
        }


@dataclass(frozen=True)
class Grasp:
    """A selected grasp, with what it was selected from.

    Attributes
    ----------
    hand : str
    theta_c_deg, phi_deg : float
        Central angle (F3) and the angle from F3 to F1 and F2.
    total_delta_r : float
        Ranking score (pixels).
    fingers : tuple of Finger
        In the hand's finger order (F1, F2, F3 for the Barrett hand).
    commands : dict
        Hand commands realising the grasp (Barrett: ``spread_deg``,
        ``rotation_deg``).
    center : tuple of float
        Centre of the polar transform, ``(x, y)`` pixels.
    candidate_theta_deg, candidate_delta_r : (P,) float ndarray
        The candidate peaks ``M``.
    ranked : tuple of GraspOption
        The best valid grasps, best first (``ranked[0]`` is this one).
    valid_grasps : int
        How many valid grasps exist (``ranked`` may hold fewer).
    initial, desired : PolarProfile
        ``Ci`` and ``Cd``.
    method : str
    settings : dict
        ``step_deg``, ``tolerance_deg`` and ``min_spread_deg`` (``paper``),
        or the :class:`ReachSettings` (``reach``); ``px_per_mm`` and
        ``palm_center``.
    config : dict
        The hand configuration (Barrett: ``yaw_deg``, the image angle of
        F3's path from the palm centre, and ``spread_deg``). For ``paper``
        it is what the commands give (the radial model), which the real
        hand may not reach.
    predicted_reduction : float, optional
        Predicted reduction of the global MSE, px^2 (``reach``).
    balance : dict, optional
        ``net_force_px``, ``net_torque_px2`` and ``imbalance`` (``reach``).
    contours : tuple of two (N, 2) float ndarray, optional
        ``Ci`` and ``Cd`` as the selection took them (``reach``; in
        :func:`shapegrasp.contours.canonical` form), from which
        :meth:`option` rebuilds the other grasps of the ranking.
    """

    hand: str
    theta_c_deg: float
    phi_deg: float
    total_delta_r: float
    fingers: tuple
    commands: dict
    center: tuple
    candidate_theta_deg: np.ndarray = field(repr=False)
    candidate_delta_r: np.ndarray = field(repr=False)
    ranked: tuple = field(repr=False)
    valid_grasps: int
    initial: PolarProfile = field(repr=False)
    desired: PolarProfile = field(repr=False)
    method: str = "paper"
    settings: dict = field(default_factory=dict, repr=False)
    config: dict = field(default_factory=dict)
    predicted_reduction: float = None
    balance: dict = None
    contours: tuple = field(default=None, repr=False, compare=False)

    @property
    def difference(self):
        """``D(theta) = Ci(theta) - Cd(theta)`` on the grid, in pixels."""
        return self.initial.r - self.desired.r

    @property
    def finger(self):
        """Fingers by name: ``grasp.finger["F3"]``."""
        return {f.name: f for f in self.fingers}

    def option(self, rank):
        """The grasp ranked `rank` (0 is the best) as a full :class:`Grasp`."""
        if isinstance(rank, (bool, np.bool_)) or not isinstance(rank, (int, np.integer)) \
                or not 0 <= rank < len(self.ranked):
            raise InvalidInput(f"rank must be an integer in [0, {len(self.ranked)}), got {rank!r}")
        opt = self.ranked[rank]
        if self.method == "reach":
            st = self.settings
            initial, desired = self.contours or (self.initial.points(), self.desired.points())
            grasp = grasp_at(initial, desired, center=self.center, config=opt.config,
                             hand=self.hand, px_per_mm=st["px_per_mm"], palm_center=st["palm_center"],
                             settings=ReachSettings(**st["reach"]), _profiles=(self.initial, self.desired))
            return _replace_ranking(grasp, self.ranked[rank:] + self.ranked[:rank], self.valid_grasps)
        hand = hands.load(self.hand)
        fingers = _fingers(hand, opt.finger_theta_deg, self.initial, self.desired)
        params = {"theta_c_deg": opt.theta_c_deg, "phi_deg": opt.phi_deg}
        return Grasp(
            hand=self.hand,
            theta_c_deg=opt.theta_c_deg,
            phi_deg=opt.phi_deg,
            total_delta_r=opt.total_delta_r,
            fingers=fingers,
            commands=hand.commands(params),
            center=self.center,
            candidate_theta_deg=self.candidate_theta_deg,
            candidate_delta_r=self.candidate_delta_r,
            ranked=self.ranked[rank:] + self.ranked[:rank],
            valid_grasps=self.valid_grasps,
            initial=self.initial,
            desired=self.desired,
            method=self.method,
            settings=self.settings,
            config=_paper_config(hand, opt.theta_c_deg, opt.phi_deg),
        )

    def to_dict(self):
        """JSON-ready dict, as ``shapegrasp select --json`` prints it."""
        return {
            "center": list(self.center),
            "grasp": {
                "hand": self.hand,
                "theta_c_deg": self.theta_c_deg,
                "phi_deg": self.phi_deg,
                "total_delta_r": self.total_delta_r,
                "fingers": [f.to_dict() for f in self.fingers],
                "commands": dict(self.commands),
                "config": dict(self.config),
                "predicted_reduction": self.predicted_reduction,
                "balance": dict(self.balance) if self.balance is not None else None,
            },
            "candidates": [
                {"theta_deg": float(t), "delta_r": float(d)}
                for t, d in zip(self.candidate_theta_deg, self.candidate_delta_r)
            ],
            "valid_grasps": self.valid_grasps,
            "ranked": [opt.to_dict() for opt in self.ranked],
            "method": self.method,
            "settings": dict(self.settings),
            "diagnostics": {
                "initial_multi_crossing_fraction": self.initial.multi_crossing_fraction,
                "desired_multi_crossing_fraction": self.desired.multi_crossing_fraction,
            },
        }


def find_peaks(d):
    """Grid indices of the peaks of a circular signal, in two passes.

    Parameters
    ----------
    d : (n,) float ndarray
        ``D(theta)`` on the grid.

    Returns
    -------
    peaks : (P,) int ndarray
        Increasing indices of the pass-2 peaks (not yet filtered for sign).

    Examples
    --------
    >>> d = np.array([0, 3, 0, 1, 0, 5, 0, 2, 0], dtype=float)
    >>> find_peaks(d).tolist()   # pass 1: 1, 3, 5, 7; pass 2 keeps 3 and 5
    [1, 5]
    """
    try:
        d = np.ascontiguousarray(d, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInput("d must be a 1-D sequence of numbers") from None
    if d.ndim != 1:
        raise InvalidInput(f"d must be 1-D, got shape {d.shape}")
    return kernels.find_peaks(d)


def _check_center(center, name="center"):
    try:
        c = center.reshape(-1) if isinstance(center, np.ndarray) else center
        if isinstance(c, (str, bytes, dict, set, frozenset)):
            raise TypeError
        x, y = (float(v) for v in c)
    except (TypeError, ValueError, OverflowError, AttributeError):
        x = y = math.nan
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidInput(f"{name} must be two finite numbers (x, y), got {center!r}")
    return x, y


def _fingers(hand, finger_theta_deg, initial, desired, bins=None):
    """The fingers at the given angles (`bins`: the same as grid indices, read directly)."""
    if bins is None:
        ci, cd = initial.at(finger_theta_deg), desired.at(finger_theta_deg)
    else:
        ci, cd = initial.r[bins].tolist(), desired.r[bins].tolist()
    x0, y0 = initial.center
    out = []
    for name, theta, r_i, r_d in zip(hand.finger_names, finger_theta_deg, ci, cd):
        theta, r_i, r_d = float(theta), float(r_i), float(r_d)
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        out.append(Finger(name, theta, (x0 + r_i * c, y0 + r_i * s), (x0 + r_d * c, y0 + r_d * s), r_i - r_d))
    return tuple(out)


def select_grasp(
    initial,
    desired,
    *,
    center,
    hand="barrett",
    method="reach",
    step_deg=None,
    tolerance_deg=2.0,
    min_spread_deg=90.0,
    max_grasps=None,
    px_per_mm=None,
    palm_center=None,
    settings=None,
):
    """Choose where the fingers should touch the object.

    Parameters
    ----------
    initial : (N, 2) float array_like
        The object's contour ``Ci`` in image pixels.
    desired : (M, 2) float array_like
        The desired contour ``Cd`` in image pixels.
    center : (2,) array_like
        Centre of the polar transform, normally the object's centroid; it
        must lie inside both contours.
    hand : str or HandModel
        A name from :func:`shapegrasp.hands.names`.
    method : {"reach", "paper"}
        ``"reach"``: the hand's configuration space, real finger paths
        (:mod:`shapegrasp.reach`). ``"paper"``: the paper's algorithm as
        settled in this module's docstring.
    step_deg : float, optional
        Angular grid step, dividing 360, at most ``MAX_STEP_DEG`` (5) deg
        (default 1 for ``paper``, 0.5 for ``reach``).
    tolerance_deg : float
        ``paper``: largest mismatch between the two side angles of a grasp
        (Algorithm 1's ``t``), exclusive.
    min_spread_deg : float
        Smallest allowed ``phi`` (the paper's 90 deg stability rule).
    max_grasps : int, optional
        How many of the best valid grasps to keep in ``Grasp.ranked``
        (default 100 for ``paper``, 20 for ``reach``).
    px_per_mm : float, optional
        Image scale at the object (``reach``); without it, the radial model
        and a :class:`~shapegrasp.errors.ScaleUnknown` warning.
    palm_center : (2,) array_like, optional
        The palm centre in the image (``reach``; default `center`).
    settings : ReachSettings, optional
        The reach model's parameters; `step_deg`, `min_spread_deg` and
        `max_grasps` override its fields when given.

    Returns
    -------
    Grasp

    Raises
    ------
    InvalidInput
        A malformed contour, a centre outside a contour, or a bad option.
    NoValidGrasp
        ``reason`` says why: see :class:`shapegrasp.errors.NoValidGrasp`.

    Examples
    --------
    A pixel disk to be dented by 10 px at 20, 140 and 260 deg is grasped at
    the dents:

    >>> import cv2
    >>> from shapegrasp.contours import mask_contour
    >>> disk = mask_contour(cv2.circle(np.zeros((200, 200), np.uint8), (100, 100), 50, 255, -1))
    >>> u = np.deg2rad(np.arange(360.0))
    >>> r = 50 - sum(10 * ((1 + np.cos(u - np.deg2rad(a))) / 2) ** 200 for a in (20, 140, 260))
    >>> dented = np.column_stack([100 + r * np.cos(u), 100 + r * np.sin(u)])
    >>> g = select_grasp(disk, dented, center=(100, 100), method="paper")
    >>> [(f.name, f.theta_deg, round(f.delta_r, 1)) for f in g.fingers]
    [('F1', 260.0, 9.8), ('F2', 140.0, 9.7), ('F3', 20.0, 10.0)]
    >>> g.commands
    {'spread_deg': 60.0, 'rotation_deg': 20.0}

    With the image scale (here 1.5 px/mm: a disk of 33 mm radius) the reach
    method puts the fingers on the dents along their real paths:

    >>> g = select_grasp(disk, dented, center=(100, 100), px_per_mm=1.5)
    >>> sorted(round(f.theta_deg / 10) * 10 for f in g.fingers)  # three equal dents: any finger at any one
    [20, 140, 260]
    """
    if method not in METHODS:
        allowed = ", ".join(f"'{m}'" for m in METHODS)
        raise InvalidInput(f"{method!r} is not a valid method, must be one of {allowed}")
    _check_step(step_deg)
    if method == "paper":
        return _select_paper(initial, desired, center=center, hand=hand, step_deg=1.0 if step_deg is None else step_deg,
                             tolerance_deg=tolerance_deg, min_spread_deg=min_spread_deg,
                             max_grasps=100 if max_grasps is None else max_grasps)
    st = _reach_settings(settings, step_deg, min_spread_deg, max_grasps)
    model, center, initial, desired, palm, px_per_mm = _reach_inputs(hand, initial, desired, center, palm_center,
                                                                    px_per_mm)
    configs, ev, problem = search(model, initial, desired, center, palm, px_per_mm, st)
    grasp = _reach_grasp(model, ev, 0, problem)
    return _replace_ranking(grasp, _options(model, ev, problem), len(configs))


MAX_STEP_DEG = 5.0  # coarsest selection grid: a finger's contact is placed to the grid step


def _check_step(step_deg):
    if step_deg is None:
        return
    try:
        step = float(step_deg)
    except (TypeError, ValueError):
        raise InvalidInput(f"step_deg must be a number, got {step_deg!r}") from None
    if not (np.isfinite(step) and 0.0 < step <= MAX_STEP_DEG):
        raise InvalidInput(f"step_deg must be in (0, {MAX_STEP_DEG:g}] degrees for selection (a finger's contact "
                           f"is placed to the grid step), got {step_deg!r}")


def grasp_at(initial, desired, *, center, config, hand="barrett", px_per_mm=None, palm_center=None, settings=None,
             _profiles=None):
    """The grasp a given hand configuration makes (the reach model at one point).

    Parameters
    ----------
    config : dict
        The hand's configuration, e.g. ``{"yaw_deg": 30, "spread_deg": 60}``
        for the Barrett hand (:attr:`HandModel.config_names`).
    Others
        As :func:`select_grasp` with ``method="reach"``.

    Raises
    ------
    NoValidGrasp
        ``unreachable``: a finger cannot touch the object in this
        configuration.
    """
    if settings is not None and not isinstance(settings, ReachSettings):
        raise InvalidInput(f"settings must be a ReachSettings, got {type(settings).__name__}")
    st = settings or ReachSettings()
    model, center, initial, desired, palm, px_per_mm = _reach_inputs(hand, initial, desired, center, palm_center,
                                                                    px_per_mm)
    if not isinstance(config, dict) or set(config) != set(model.config_names):
        raise InvalidInput(f"config must be a dict with keys {', '.join(model.config_names)}, got {config!r}")
    values = []
    bounds = model.config_bounds(0.0)
    for name in model.config_names:
        try:
            v = float(config[name])
        except (TypeError, ValueError):
            v = float("nan")
        lo, hi = bounds[name]
        if not np.isfinite(v) or (name not in model.periodic and not lo - 1e-9 <= v <= hi + 1e-9):
            raise InvalidInput(f"config {name} must be a number in [{lo:g}, {hi:g}], got {config[name]!r}")
        values.append(v)
    ev, problem = evaluate_config(model, initial, desired, center, palm, px_per_mm, values, st)
    if not np.isfinite(ev.score[0]):
        missing = [n for n, ok in zip(model.finger_names, ev.reachable[0]) if not ok]
        raise NoValidGrasp(f"no valid grasp: in this configuration {', '.join(missing)} cannot reach the object "
                           "(no contact within the finger's travel, or a grazing path)", "unreachable")
    grasp = _reach_grasp(model, ev, 0, problem)
    return _replace_ranking(grasp, _options(model, ev, problem), 1)


def _reach_settings(settings, step_deg, min_spread_deg, max_grasps):
    st = settings or ReachSettings()
    if not isinstance(st, ReachSettings):
        raise InvalidInput(f"settings must be a ReachSettings, got {type(st).__name__}")
    changes = {}
    if step_deg is not None:
        try:
            changes["step_deg"] = float(step_deg)
        except (TypeError, ValueError):
            raise InvalidInput(f"step_deg must be a number, got {step_deg!r}") from None
    if settings is None or min_spread_deg != 90.0:
        changes["min_spread_deg"] = float(min_spread_deg)
    if max_grasps is not None:
        changes["max_grasps"] = max_grasps
    if changes:
        st = replace(st, **changes)
    if st.coarse_step_deg < st.step_deg:
        st = replace(st, coarse_step_deg=st.step_deg)
    return st


def _reach_inputs(hand, initial, desired, center, palm_center, px_per_mm):
    model = hands.load(hand)
    if not model.config_names:
        raise InvalidInput(f"the {model.name} hand has no configuration space: use method='paper'")
    center = _check_center(center)
    initial = validate_contour(initial, center, "initial contour")
    desired = validate_contour(desired, center, "desired contour")
    palm = center if palm_center is None else _check_center(palm_center, "palm_center")
    if not contains(initial, palm):
        raise InvalidInput(f"palm_center ({palm[0]:.1f}, {palm[1]:.1f}) is not inside the object's contour: "
                           "the object lies on the palm, so its centre must be under the object")
    if px_per_mm is not None:
        given = px_per_mm
        try:
            px_per_mm = float("nan") if isinstance(given, (bool, np.bool_)) else float(given)
        except (TypeError, ValueError):
            px_per_mm = float("nan")
        if not (np.isfinite(px_per_mm) and px_per_mm > 0):
            raise InvalidInput(f"px_per_mm must be a positive number, got {given!r}")
    else:
        warnings.warn("the image scale (px_per_mm) is unknown: the fingers are modelled on rays through the palm "
                      "centre (the paper's radial model), not on the hand's real paths", ScaleUnknown, stacklevel=3)
    return model, center, initial, desired, palm, px_per_mm


def _reach_grasp(model, ev, i, problem):
    """The Grasp record of configuration `i` of an evaluation."""
    config = _config_dict(model, ev.configs[i])
    contact, target = ev.contact()[i], ev.target()[i]
    travel = problem.travel_px
    theta, delta_r = _contact_angles(contact, problem)
    d = problem.prof_i.r - problem.prof_d.r
    k = problem.px_per_mm
    fingers = []
    for f, name in enumerate(model.finger_names):
        a, u = ev.anchor[i, f], ev.direction[i, f]
        lo, hi = travel[f]
        if not np.isfinite(hi):  # radial model: draw the path from outside the object to the anchor
            hi = ev.s_contact[i, f] * 1.3 + 10.0
        path = (tuple(map(float, a + hi * u)), tuple(map(float, a + lo * u)))
        push = float(ev.push_px[i, f])
        fingers.append(Finger(
            name=name, theta_deg=float(theta[f]), contact=tuple(map(float, contact[f])),
            target=tuple(map(float, target[f])), delta_r=float(delta_r[f]), path=path, push_px=push,
            push_mm=push / k if k else None, incidence_deg=float(ev.incidence_deg[i, f]),
            offset_px=float(ev.lateral_px[i, f]),
        ))
    commands = model.config_commands(config)
    yaw = config.get("yaw_deg", 0.0)
    phi = 180.0 - config["spread_deg"] if "spread_deg" in config else 0.0
    peaks = find_peaks(d)
    peaks = peaks[d[peaks] > 0.0]
    cand_t = peaks * problem.prof_i.step_deg
    cand_d = d[peaks]
    cand_t.flags.writeable = False
    cand_d.flags.writeable = False
    st = problem.settings
    return Grasp(
        hand=model.name, theta_c_deg=float(yaw % 360.0), phi_deg=float(phi), total_delta_r=float(delta_r.sum()),
        fingers=tuple(fingers), commands=commands, center=tuple(map(float, problem.center)),
        candidate_theta_deg=cand_t, candidate_delta_r=cand_d, ranked=(), valid_grasps=0,
        initial=problem.prof_i, desired=problem.prof_d, method="reach",
        settings={"step_deg": st.step_deg, "min_spread_deg": st.min_spread_deg, "px_per_mm": k,
                  "palm_center": list(map(float, problem.palm)), "reach": st.to_dict(),
                  "bump_half_width_deg": problem.bump_half_deg},
        config=config, predicted_reduction=float(ev.reduction[i]),
        balance={"net_force_px": [float(v) for v in ev.net_force[i]], "net_torque_px2": float(ev.net_torque[i]),
                 "imbalance": float(ev.imbalance[i])},
        contours=tuple(_read_only(c) for c in (problem.initial, problem.desired)),
    )


def _read_only(array):
    view = array.view()
    view.flags.writeable = False
    return view


def _contact_angles(contact, problem):
    """Each contact's angle around the centre (deg) and ``D`` there (px), for contacts ``(..., 2)``."""
    cx, cy = problem.center
    theta = np.rad2deg(np.arctan2(contact[..., 1] - cy, contact[..., 0] - cx)) % 360.0
    d = problem.prof_i.r - problem.prof_d.r
    x = theta / problem.prof_i.step_deg  # linear between the grid's angles, circularly
    i = np.floor(x).astype(np.intp)
    w = x - i
    return theta, d.take(i % len(d)) * (1.0 - w) + d.take((i + 1) % len(d)) * w


def _options(model, ev, problem):
    """The ranking of an evaluation, without building each grasp."""
    theta, delta_r = _contact_angles(ev.contact(), problem)
    out = []
    for values, t, total, score in zip(ev.configs.tolist(), theta.tolist(), delta_r.sum(axis=1).tolist(),
                                       ev.score.tolist()):
        config = _config_dict(model, values)
        yaw = config.get("yaw_deg", 0.0) % 360.0
        phi = 180.0 - config["spread_deg"] if "spread_deg" in config else 0.0
        out.append(GraspOption(yaw, phi, tuple(t), total, config=config, score=score))
    return tuple(out)


def _config_dict(model, values):
    config = {name: float(v) for name, v in zip(model.config_names, values)}
    if "yaw_deg" in config:
        config["yaw_deg"] = 180.0 - (180.0 - config["yaw_deg"]) % 360.0  # in (-180, 180]
    return config


def _replace_ranking(grasp, ranked, count):
    return replace(grasp, ranked=tuple(ranked), valid_grasps=int(count))


def _paper_config(model, theta_c_deg, phi_deg):
    """The configuration the paper's radial model implies (its commands)."""
    if model.config_names != ("yaw_deg", "spread_deg"):
        return {}
    cmd = model.commands({"theta_c_deg": theta_c_deg, "phi_deg": phi_deg})
    return {"yaw_deg": cmd["rotation_deg"], "spread_deg": cmd["spread_deg"]}


def _select_paper(initial, desired, *, center, hand, step_deg, tolerance_deg, min_spread_deg, max_grasps):
    """``method="paper"``: see the module docstring."""
    method = "paper"
    if not isinstance(max_grasps, (int, np.integer)) or max_grasps < 1:
        raise InvalidInput(f"max_grasps must be a positive integer, got {max_grasps!r}")
    model = hands.load(hand)
    center = _check_center(center)
    initial = validate_contour(initial, center, "initial contour")
    desired = validate_contour(desired, center, "desired contour")
    prof_i, prof_d = polar_profiles([initial, desired], center, step_deg)
    d = prof_i.r - prof_d.r
    peaks = kernels.find_peaks(d)  # (d is 1-D float64: find_peaks's checks are not needed)
    peaks = peaks[d[peaks] > 0.0]
    step = prof_i.step_deg
    settings = {"step_deg": step, "tolerance_deg": float(tolerance_deg), "min_spread_deg": float(min_spread_deg)}
    n = len(d)
    found = model.find_grasps(
        peaks, d[peaks], n, tolerance_deg=tolerance_deg, min_spread_deg=min_spread_deg, max_grasps=max_grasps
    )
    if len(peaks) < 3:
        raise NoValidGrasp(
            f"no valid grasp: D(theta) has {len(peaks)} positive peak(s), a grasp needs 3 "
            "(the desired contour must lie inside the initial one at 3 or more places)",
            "too_few_peaks",
        )
    if found.count == 0:
        relaxed = model.find_grasps(peaks, d[peaks], n, tolerance_deg=tolerance_deg, min_spread_deg=0.0, max_grasps=1)
        if relaxed.count:
            best_phi = float(relaxed.params["phi_deg"].max()) if len(relaxed.params["phi_deg"]) else 0.0
            raise NoValidGrasp(
                f"no valid grasp: every grasp the hand can reach among the {len(peaks)} peaks has a spread "
                f"phi under min_spread_deg={min_spread_deg:g} (best found {best_phi:g})",
                "spread_too_small",
            )
        raise NoValidGrasp(
            f"no valid grasp: no triplet of the {len(peaks)} peaks meets the {model.name} hand's "
            f"constraint within tolerance_deg={tolerance_deg:g}",
            "no_triplet",
        )
    ranked = tuple(  # (Python floats from tolist: the records hold no numpy scalars)
        GraspOption(tc, ph, tuple(fd), tot)
        for tc, ph, fd, tot in zip(found.params["theta_c_deg"].tolist(), found.params["phi_deg"].tolist(),
                                   (found.finger_bins * step).tolist(), found.total_delta_r.tolist())
    )
    best = ranked[0]
    peak_deg = peaks * step
    peak_deg.flags.writeable = False
    peak_dr = d[peaks]
    peak_dr.flags.writeable = False
    return Grasp(
        hand=model.name,
        theta_c_deg=best.theta_c_deg,
        phi_deg=best.phi_deg,
        total_delta_r=best.total_delta_r,
        fingers=_fingers(model, best.finger_theta_deg, prof_i, prof_d, found.finger_bins[0]),
        commands=model.commands({"theta_c_deg": best.theta_c_deg, "phi_deg": best.phi_deg}),
        center=center,
        candidate_theta_deg=peak_deg,
        candidate_delta_r=peak_dr,
        ranked=ranked,
        valid_grasps=found.count,
        initial=prof_i,
        desired=prof_d,
        method=method,
        settings=settings,
        config=_paper_config(model, best.theta_c_deg, best.phi_deg),
    )
