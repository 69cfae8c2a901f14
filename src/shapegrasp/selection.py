"""Grasp selection (section III-B of the paper).

``select_grasp(initial, desired, center=...)`` runs, for ``method="paper"``:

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

from dataclasses import dataclass, field

import numpy as np

from . import hands
from .contours import validate_contour
from .errors import InvalidInput, NoValidGrasp
from .polar import PolarProfile, polar_profile

__all__ = ["Finger", "GraspOption", "Grasp", "select_grasp", "find_peaks", "METHODS"]

METHODS = ("paper",)


@dataclass(frozen=True)
class Finger:
    """One finger of a grasp.

    Attributes
    ----------
    name : str
    theta_deg : float
        Finger path angle.
    contact : tuple of float
        ``(x, y)`` where the path meets the initial contour ``Ci``.
    target : tuple of float
        ``(x, y)`` where it meets the desired contour ``Cd``.
    delta_r : float
        ``D(theta_deg)``: how far the finger should push, in pixels.
    """

    name: str
    theta_deg: float
    contact: tuple
    target: tuple
    delta_r: float

    def to_dict(self):
        return {
            "name": self.name,
            "theta_deg": self.theta_deg,
            "contact": list(self.contact),
            "target": list(self.target),
            "delta_r": self.delta_r,
        }


@dataclass(frozen=True)
class GraspOption:
    """One valid grasp in the ranking, without its contact geometry."""

    theta_c_deg: float
    phi_deg: float
    finger_theta_deg: tuple
    total_delta_r: float

    def to_dict(self):
        return {
            "theta_c_deg": self.theta_c_deg,
            "phi_deg": self.phi_deg,
            "finger_theta_deg": list(self.finger_theta_deg),
            "total_delta_r": self.total_delta_r,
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
        ``step_deg``, ``tolerance_deg`` and ``min_spread_deg``.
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
        if not 0 <= rank < len(self.ranked):
            raise InvalidInput(f"rank must be in [0, {len(self.ranked)}), got {rank!r}")
        opt = self.ranked[rank]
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
    d = np.asarray(d, dtype=np.float64)
    first = np.flatnonzero(_local_maxima(d))
    if len(first) <= 1:
        return first
    return first[_local_maxima(d[first])]


def _local_maxima(v):
    """``v[i-1] <= v[i] > v[i+1]``, circularly."""
    prev = np.concatenate((v[-1:], v[:-1]))
    nxt = np.concatenate((v[1:], v[:1]))
    return (prev <= v) & (v > nxt)


def _check_center(center):
    try:
        c = np.asarray(center, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        c = np.zeros(0)
    if c.shape != (2,) or not np.isfinite(c).all():
        raise InvalidInput(f"center must be two finite numbers (x, y), got {center!r}")
    return float(c[0]), float(c[1])


def _fingers(hand, finger_theta_deg, initial, desired):
    ci = initial.at(finger_theta_deg)
    cd = desired.at(finger_theta_deg)
    x0, y0 = initial.center
    out = []
    for name, theta, r_i, r_d in zip(hand.finger_names, finger_theta_deg, ci, cd):
        c, s = np.cos(np.deg2rad(theta)), np.sin(np.deg2rad(theta))
        out.append(
            Finger(
                name=name,
                theta_deg=float(theta),
                contact=(float(x0 + r_i * c), float(y0 + r_i * s)),
                target=(float(x0 + r_d * c), float(y0 + r_d * s)),
                delta_r=float(r_i - r_d),
            )
        )
    return tuple(out)


def select_grasp(
    initial,
    desired,
    *,
    center,
    hand="barrett",
    step_deg=1.0,
    tolerance_deg=2.0,
    min_spread_deg=90.0,
    method="paper",
    max_grasps=100,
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
    step_deg : float
        Angular grid step; must divide 360.
    tolerance_deg : float
        Largest mismatch between the two side angles of a grasp
        (Algorithm 1's ``t``), exclusive.
    min_spread_deg : float
        Smallest allowed ``phi`` (the paper's 90 deg stability rule).
    method : {"paper"}
        Selection method; ``"paper"`` is the paper's algorithm as settled
        in this module's docstring.
    max_grasps : int
        How many of the best valid grasps to keep in ``Grasp.ranked``.

    Returns
    -------
    Grasp

    Raises
    ------
    InvalidInput
        A malformed contour, a centre outside a contour, or a bad option.
    NoValidGrasp
        Fewer than 3 positive peaks, no triplet the hand can reach, or
        every valid grasp's spread is under `min_spread_deg`; ``reason``
        says which.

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
    >>> g = select_grasp(disk, dented, center=(100, 100))
    >>> [(f.name, f.theta_deg, round(f.delta_r, 1)) for f in g.fingers]
    [('F1', 140.0, 9.7), ('F2', 260.0, 9.8), ('F3', 20.0, 10.0)]
    >>> g.commands
    {'spread_deg': 60.0, 'rotation_deg': 20.0}
    """
    if method not in METHODS:
        allowed = ", ".join(f"'{m}'" for m in METHODS)
        raise InvalidInput(f"{method!r} is not a valid method, must be one of {allowed}")
    if not isinstance(max_grasps, (int, np.integer)) or max_grasps < 1:
        raise InvalidInput(f"max_grasps must be a positive integer, got {max_grasps!r}")
    model = hands.load(hand)
    center = _check_center(center)
    initial = validate_contour(initial, center, "initial contour")
    desired = validate_contour(desired, center, "desired contour")
    prof_i = polar_profile(initial, center, step_deg)
    prof_d = polar_profile(desired, center, step_deg)
    d = prof_i.r - prof_d.r
    peaks = find_peaks(d)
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
    theta_c = found.params["theta_c_deg"]
    phi = found.params["phi_deg"]
    finger_deg = found.finger_bins * step
    ranked = tuple(
        GraspOption(float(tc), float(ph), tuple(float(x) for x in fd), float(tot))
        for tc, ph, fd, tot in zip(theta_c, phi, finger_deg, found.total_delta_r)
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
        fingers=_fingers(model, best.finger_theta_deg, prof_i, prof_d),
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
    )
