"""The interface every hand model implements."""

from dataclasses import dataclass

import numpy as np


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
    periodic = ()  # configuration parameters that wrap at 360 deg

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
