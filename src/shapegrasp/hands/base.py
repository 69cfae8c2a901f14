"""The interface every hand model implements."""

from dataclasses import dataclass

import numpy as np

from ..checks import NON_NEGATIVE, check_fields


@dataclass(frozen=True)
class GraspSet:
    """The valid grasps a hand finds among candidate peaks, best first.

    All angles are grid bin indices (multiply by the step to get degrees).

    Attributes
    ----------
    finger_bins : (K, F) int ndarray
        Grid bin of each finger, in the hand's ``finger_names`` order, for
        the `K` best grasps.
    peak_index : (K, F) int ndarray
        Index into the candidate list of the peak each finger was matched
        to.
    params : dict of str to (K,) ndarray
        Hand-specific parameters of each grasp, e.g. ``theta_c_deg`` and
        ``phi_deg`` for the Barrett hand.
    total_delta_r : (K,) float ndarray
        Sum of the matched peaks' ``delta_r``: the ranking score.
    count : int
        How many valid grasps exist in all (may exceed `K`).
    """

    finger_bins: np.ndarray
    peak_index: np.ndarray
    params: dict
    total_delta_r: np.ndarray
    count: int


@dataclass(frozen=True)
class FingerRays:
    """Where each finger moves, for many hand configurations, in the image.

    Every finger of a configuration moves on a ray from an *anchor* (a
    fixed point of the hand, e.g. a spread pivot): its contact surface is
    at ``anchor + s * u(direction)``, with ``s`` falling from the open
    position ``travel_px[f, 1]`` to the closed one ``travel_px[f, 0]``.
    Configurations share anchors, which is what makes the search fast.

    Attributes
    ----------
    anchors : (A, 2) float ndarray
        Image pixels.
    anchor_id : (Q, F) int ndarray
        Each finger's anchor, for the `Q` configurations.
    direction_deg : (Q, F) float ndarray
        Outward direction of each finger's ray (image angle convention).
    travel_px : (F, 2) float ndarray
        Closed and open ``s`` of each finger (px); ``(0, inf)`` when the
        image scale is unknown.
    """

    anchors: np.ndarray
    anchor_id: np.ndarray
    direction_deg: np.ndarray
    travel_px: np.ndarray


@dataclass(frozen=True)
class Pad:
    """A fingertip's end seen from above: where it touches a side it closes on.

    The end is a *stadium* across the finger: a flat face ``flat_half`` on
    each side of the finger's line, then rounded corners of ``radius`` (the
    BH8's distal link ends in a capsule across its pad; ``flat_half = 0``
    is a disc). Met at an angle, it touches the object on a corner, to the
    side of its line, not on it. Lengths in any one unit (the hand models
    give millimetres; :meth:`scaled` turns them into pixels).

    Examples
    --------
    >>> pad = Pad(flat_half=2.0, radius=9.5)
    >>> pad.drop(np.array([0.0, 2.0, 11.5, 12.0])).tolist()
    [0.0, 0.0, 9.5, inf]
    >>> w, ds, sin_b = pad.touch_on_circle(np.sin(np.deg2rad(43.0)), 35.0)  # the demo's F1 on the 35 mm disk
    >>> round(float(w), 1), round(float(ds), 1), round(float(np.rad2deg(np.arcsin(sin_b))), 1)
    (6.7, 4.9, 29.4)
    """

    flat_half: float
    radius: float

    def __post_init__(self):
        check_fields(self, {"flat_half": NON_NEGATIVE, "radius": NON_NEGATIVE}, prefix="pad ")

    @property
    def half_width(self):
        """Half the pad's width across the finger."""
        return self.flat_half + self.radius

    def scaled(self, factor):
        """The same pad with every length multiplied by `factor` (e.g. px per mm)."""
        return Pad(self.flat_half * factor, self.radius * factor)

    def drop(self, lateral):
        """How far the pad's end lies behind its leading face at `lateral` from the finger's line.

        0 on the flat face, ``radius - sqrt(radius^2 - (|lateral| - flat_half)^2)`` on a corner, ``inf``
        beyond the pad. `lateral` is an array; the result has its shape.
        """
        e = np.maximum(np.abs(np.asarray(lateral, float)) - self.flat_half, 0.0)
        with np.errstate(invalid="ignore"):
            h = self.radius - np.sqrt(self.radius**2 - e * e)
        return np.where(e <= self.radius, h, np.inf)

    def touch_on_circle(self, sin_incidence, curvature_radius):
        """Where the pad first touches a round side, from where its line crosses it.

        The side is a circle of `curvature_radius` that the finger's line
        crosses at incidence ``i`` (``sin_incidence = sin i``, signed: > 0
        when the side lies farther out on the line's left, the ``+90 deg``
        side of its outward direction). The pad touches it where the
        circle's normal meets a corner: at ``sin b = (R sin i - flat_half) /
        (R + radius)`` (on the flat face, ``b = 0``, when ``R sin i`` is
        less than ``flat_half``).

        Returns
        -------
        lateral : ndarray
            The touch's distance from the line, signed as `sin_incidence`.
        along : ndarray
            How much farther out along the line the touch lies than the
            crossing (>= 0).
        sin_touch : ndarray
            ``sin b``, the incidence where the pad touches, signed as
            `sin_incidence`.
        """
        si = np.asarray(sin_incidence, float)
        big_r = np.asarray(curvature_radius, float)
        a = np.abs(si) * big_r
        sin_b = np.clip((a - self.flat_half) / (big_r + self.radius), 0.0, 1.0)
        lateral = np.sign(si) * (a - big_r * sin_b)
        along = big_r * (np.sqrt(1.0 - sin_b * sin_b) - np.sqrt(np.maximum(1.0 - si * si, 0.0)))
        return lateral, np.maximum(along, 0.0), np.sign(si) * sin_b


class HandModel:
    """Base class of hand models.

    Subclasses set ``finger_names`` and implement :meth:`find_grasps` and
    :meth:`commands` (the paper's peak-based selection), and for the
    configuration-space search (``method="reach"``,
    :mod:`shapegrasp.reach`) ``config_names``, :meth:`config_bounds`,
    :meth:`config_grid`, :meth:`rays` and :meth:`config_commands`;
    :func:`shapegrasp.hands.register` sets ``name``.
    """

    name = None
    finger_names = ()
    config_names = ()  # the configuration's parameters, degrees unless the name says otherwise
    contact_width_mm = 10.0  # (mm) width of a finger's contact patch
    pad = None  # the fingertip's end in the top view (a Pad, mm); None: a point contact on the finger's line
    periodic = ()  # configuration parameters that wrap at 360 deg
    same_after = {}  # periodic parameters whose grasp repeats sooner: name -> period (deg; a jaw turned 180 deg)

    def config_distance(self, a, b):
        """The largest difference (deg) between two configurations' parameters (dicts), a periodic one taken
        round its period (360 deg, or ``same_after``'s)."""
        out = 0.0
        for name in self.config_names:
            d = float(a[name]) - float(b[name])
            if name in self.periodic:
                period = float(self.same_after.get(name, 360.0))
                d = (d + period / 2) % period - period / 2
            out = max(out, abs(d))
        return out

    def config_bounds(self, min_spread_deg=0.0):
        """Each configuration parameter's range: dict of name to (lo, hi)."""
        raise NotImplementedError

    def config_grid(self, step_deg, min_spread_deg=0.0):
        """A grid over the configuration space: ``(Q, C)`` float ndarray."""
        raise NotImplementedError

    def rays(self, configs, palm_px, px_per_mm):
        """The fingers' rays for ``(Q, C)`` `configs`; see :class:`FingerRays`.

        Parameters
        ----------
        configs : (Q, C) float ndarray
        palm_px : (2,) float
            Palm centre in the image.
        px_per_mm : float or None
            Image scale; ``None`` gives the paper's radial model (every
            finger on a ray through the palm centre, no travel limit).
        """
        raise NotImplementedError

    def config_commands(self, config):
        """Hand commands (a dict) for one configuration (a dict of ``config_names``)."""
        raise NotImplementedError

    def find_grasps(self, peak_bins, peak_delta_r, n_bins, *, tolerance_deg, min_spread_deg, max_grasps):
        """Valid grasps among candidate peaks, ranked by total delta-r.

        Parameters
        ----------
        peak_bins : (P,) int ndarray
            Grid bins of the candidate peaks, strictly increasing.
        peak_delta_r : (P,) float ndarray
            Their ``delta_r`` values.
        n_bins : int
            Grid size (``360 / step_deg``).
        tolerance_deg, min_spread_deg : float
        max_grasps : int
            How many of the best grasps to return in full.

        Returns
        -------
        GraspSet
        """
        raise NotImplementedError

    def commands(self, params):
        """Hand commands (a dict) realising one grasp's `params`."""
        raise NotImplementedError

    def to_dict(self):
        return {"name": self.name, "finger_names": list(self.finger_names)}
