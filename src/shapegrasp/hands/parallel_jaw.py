"""A parallel-jaw gripper: two opposed pads, the second hand of the configuration-space search.

Seen from above, pad A closes on the ray from the palm centre at ``yaw_deg``
(image angle) and pad B on the opposite ray; each pad's contact surface
travels from ``TRAVEL_MM[1]`` (open: an 80 mm opening) to ``TRAVEL_MM[0]``
from the palm centre. A configuration is the yaw alone; the opening is what
the loop closes. It implements the ``reach`` method only (the paper's
Algorithm 1 is about the Barrett's three fingers).
"""

import numpy as np

from ..errors import InvalidInput
from . import register
from .base import FingerRays, HandModel

__all__ = ["ParallelJaw"]


@register("parallel-jaw")
class ParallelJaw(HandModel):
    """Two opposed pads on one line through the palm centre."""

    finger_names = ("A", "B")
    config_names = ("yaw_deg",)
    periodic = ("yaw_deg",)
    same_after = {"yaw_deg": 180.0}  # turned half a turn, pads A and B swap: the same grasp
    contact_width_mm = 20.0  # (mm) pad width
    TRAVEL_MM = (2.0, 40.0)  # (mm) pad surface from the palm centre: closed .. open

    def find_grasps(self, peak_bins, peak_delta_r, n_bins, *, tolerance_deg, min_spread_deg, max_grasps):
        raise InvalidInput("the paper's method is defined for the Barrett hand; with the parallel-jaw hand use "
                           "method='reach' (--method reach)")

    def config_bounds(self, min_spread_deg=0.0):
        return {"yaw_deg": (-180.0, 180.0)}

    def config_grid(self, step_deg, min_spread_deg=0.0):
        return np.arange(0.0, 360.0, step_deg)[:, None]

    def rays(self, configs, palm_px, px_per_mm):
        configs = np.atleast_2d(np.asarray(configs, float))
        yaw = configs[:, 0]
        travel = (np.tile([0.0, np.inf], (2, 1)) if px_per_mm is None
                  else np.tile(np.multiply(self.TRAVEL_MM, px_per_mm), (2, 1)))
        return FingerRays(anchors=np.asarray(palm_px, float)[None, :], anchor_id=np.zeros((len(yaw), 2), np.intp),
                          direction_deg=np.column_stack([yaw, yaw + 180.0]) % 360.0, travel_px=travel)

    def commands(self, params):
        yaw = float(params.get("theta_c_deg", params.get("yaw_deg", 0.0)))
        return {"rotation_deg": 180.0 - (180.0 - yaw) % 360.0}

    def config_commands(self, config):
        return self.commands({"yaw_deg": config["yaw_deg"]})
