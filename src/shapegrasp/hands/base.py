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


class HandModel:
    """Base class of hand models.

    Subclasses set ``finger_names`` and implement :meth:`find_grasps` and
    :meth:`commands`; :func:`shapegrasp.hands.register` sets ``name``.
    """

    name = None
    finger_names = ()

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
