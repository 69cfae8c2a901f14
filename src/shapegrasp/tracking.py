"""The object's pose in the hand, frame by frame.

Objects translate and rotate under the fingers. The shaping loop measures
everything in the object's frame: the pose that maps the object's initial
contour onto the current one is found by registering the two, and the
desired contour is carried with it.

The registration is a trimmed point-to-point ICP with a rigid (rotation and
translation, no scale) model: the initial contour, resampled evenly along
its length, is matched to the current contour's nearest points; the worst
``trim`` fraction of matches (where the fingers dent the object) is left out;
the rigid fit of the rest is solved in closed form (Kabsch). Each frame starts
from the previous pose, so a few iterations suffice.
"""

from dataclasses import dataclass

import numpy as np

from .contours import perimeter, resample
from .metrics import squared_distances

__all__ = ["Pose", "Tracker"]


@dataclass(frozen=True)
class Pose:
    """A rigid motion of the image plane: rotate by `angle_deg` about `origin`, then translate.

    Attributes
    ----------
    dx, dy : float
        Translation of `origin` (px).
    angle_deg : float
        Rotation (image angle convention: positive turns clockwise on the
        screen).
    origin : tuple of float
        The rotation centre (the object's initial centroid), image px.
    """

    dx: float = 0.0
    dy: float = 0.0
    angle_deg: float = 0.0
    origin: tuple = (0.0, 0.0)

    def _matrix(self):
        t = np.deg2rad(self.angle_deg)
        return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])

    def apply(self, points):
        """Map ``(N, 2)`` points from the initial frame to the current one."""
        o = np.asarray(self.origin, float)
        p = np.asarray(points, float)
        return (p - o) @ self._matrix().T + o + (self.dx, self.dy)

    def invert(self, points):
        """Map ``(N, 2)`` points from the current frame back to the initial one."""
        o = np.asarray(self.origin, float)
        p = np.asarray(points, float)
        return (p - o - (self.dx, self.dy)) @ self._matrix() + o

    @property
    def drift_px(self):
        return float(np.hypot(self.dx, self.dy))

    def to_dict(self):
        return {"dx_px": self.dx, "dy_px": self.dy, "angle_deg": self.angle_deg}


def _kabsch(src, dst):
    """Rotation angle (rad) and translation mapping `src` onto `dst` best in least squares."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    h = a.T @ b
    angle = np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    return angle, ms, md


class Tracker:
    """Registers each new contour to the initial one.

    Parameters
    ----------
    initial : (N, 2) float array
        The object's contour at the start (image px).
    origin : (2,) float
        The rotation centre (the initial centroid).
    n_points : int
        Resampled points of the initial contour.
    trim : float
        Fraction of the worst matches left out each iteration.
    iterations : int
    """

    def __init__(self, initial, origin, n_points=120, trim=0.25, iterations=20):
        self.reference = resample(initial, n_points)
        self.origin = (float(origin[0]), float(origin[1]))
        self.trim = float(trim)
        self.iterations = int(iterations)
        self.pose = Pose(origin=self.origin)

    def update(self, contour):
        """The pose of `contour` relative to the initial contour (and remember it)."""
        target = resample(contour, int(np.clip(perimeter(contour) / 2.0, 3, 400)))  # every 2 px
        pose = self.pose
        keep = int(round(len(self.reference) * (1.0 - self.trim)))
        o = np.asarray(self.origin)
        for _ in range(self.iterations):
            moved = pose.apply(self.reference)
            d2 = squared_distances(moved, target)
            nearest = np.argmin(d2, axis=1)
            err = d2[np.arange(len(moved)), nearest]
            best = np.argsort(err)[:keep]
            src, dst = self.reference[best], target[nearest[best]]
            angle, ms, md = _kabsch(src - o, dst - o)
            c, s = np.cos(angle), np.sin(angle)
            # dst ~ R (src - o) + o + t  =>  t = md - R ms (with ms, md relative to o)
            t = (md) - np.array([c * ms[0] - s * ms[1], s * ms[0] + c * ms[1]])
            new = Pose(float(t[0]), float(t[1]), float(np.rad2deg(angle)), self.origin)
            step = abs(new.dx - pose.dx) + abs(new.dy - pose.dy) + abs(new.angle_deg - pose.angle_deg)
            pose = new
            if step < 1e-2:
                break
        self.pose = pose
        return pose
