"""Polar profiles of contours (the paper's equation (1)).

A profile samples a contour as ``r(theta)`` around a centre ``(x0, y0)`` on
a regular grid of ``n = 360 / step_deg`` angles. Angles follow the project
convention in :mod:`shapegrasp.contours` (degrees, clockwise on screen).

Binning
-------
Bin ``k`` is centred on ``theta_k = k * step_deg`` and holds the angles in
``[theta_k - step_deg / 2, theta_k + step_deg / 2)``. Before binning, contour
edges longer than ``densify_px`` are subdivided, so a contour given by a few
vertices (a drawn polygon) is sampled like the list of boundary pixels the
paper uses. Each bin keeps the point of largest ``r`` (the paper's rule for
noisy, overlapping contours). Bins that no point falls in are filled by
linear interpolation in ``theta``, circularly.

Rays that cross the contour more than once (a contour that is not
star-shaped around the centre) make ``r(theta)`` jump; the fraction of grid
angles where that happens is reported as ``multi_crossing_fraction``.
"""

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput

__all__ = ["PolarProfile", "polar_profile", "angle_grid", "wrap_deg", "densify"]


@dataclass(frozen=True)
class PolarProfile:
    """A contour sampled as ``r(theta)`` around a centre.

    Attributes
    ----------
    theta_deg : (n,) float ndarray
        Grid angles ``k * step_deg``.
    r : (n,) float ndarray
        Radius in pixels at each grid angle.
    center : tuple of float
        ``(x0, y0)`` in image pixels.
    step_deg : float
    multi_crossing_fraction : float
        Fraction of grid angles whose ray crosses the contour more than once.
    """

    theta_deg: np.ndarray
    r: np.ndarray
    center: tuple
    step_deg: float
    multi_crossing_fraction: float

    def points(self):
        """The profile as an ``(n, 2)`` contour in image pixels."""
        t = np.deg2rad(self.theta_deg)
        x0, y0 = self.center
        return np.column_stack([x0 + self.r * np.cos(t), y0 + self.r * np.sin(t)])

    def at(self, theta_deg):
        """Radius at arbitrary angles, by circular linear interpolation."""
        return np.interp(np.asarray(theta_deg, dtype=float) % 360.0, self.theta_deg, self.r, period=360.0)


def wrap_deg(angle):
    """Wrap angles in degrees to ``[0, 360)``.

    Examples
    --------
    >>> float(wrap_deg(-90.0)), float(wrap_deg(360.0))
    (270.0, 0.0)
    """
    return np.mod(angle, 360.0)


def n_bins(step_deg):
    """Number of grid angles for `step_deg`, which must divide 360."""
    try:
        step = float(step_deg)
    except (TypeError, ValueError):
        raise InvalidInput(f"step_deg must be a number, got {step_deg!r}") from None
    if not np.isfinite(step) or not 0.0 < step <= 120.0:
        raise InvalidInput(f"step_deg must be in (0, 120] degrees, got {step_deg!r}")
    n = int(round(360.0 / step))
    if abs(n * step - 360.0) > 1e-6:
        raise InvalidInput(f"step_deg must divide 360 exactly, got {step_deg!r}")
    return n


def angle_grid(step_deg):
    """Grid angles ``k * step_deg`` for ``k = 0 .. n-1``."""
    n = n_bins(step_deg)
    return np.arange(n) * (360.0 / n)


def _next(a):
    """``a`` shifted by one along axis 0, circularly (``np.roll(a, -1, 0)``, faster)."""
    return np.concatenate((a[1:], a[:1]))


def densify(contour, densify_px):
    """Subdivide the closed polygon's edges to at most `densify_px` long."""
    nxt = _next(contour)
    step = nxt - contour
    sq = np.einsum("ij,ij->i", step, step)
    if sq.max() <= densify_px * densify_px:
        return contour
    counts = np.maximum(np.ceil(np.sqrt(sq) / densify_px).astype(np.intp), 1)
    start = np.repeat(contour, counts, axis=0)
    delta = np.repeat(nxt - contour, counts, axis=0)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    frac = offsets / np.repeat(counts, counts)
    return start + delta * frac[:, None]


def _crossings(ang, n):
    """How many contour edges each grid ray crosses.

    `ang` holds the contour's vertex angles in bins. Each edge spans an
    angular interval (the short way round, as the centre is not on it); a
    ray at ``theta_k`` crosses the edges whose half-open interval
    ``[lo, hi)`` contains it. Counted with a difference array.
    """
    span = _next(ang) - ang
    span = (span + n / 2.0) % n - n / 2.0
    lo = np.minimum(ang, ang + span)
    hi = np.maximum(ang, ang + span)
    k_lo = np.ceil(lo).astype(np.intp) + n  # lo > -1.5 n, so these are >= 0
    k_hi = np.ceil(hi).astype(np.intp) + n
    diff = np.bincount(k_lo, minlength=3 * n + 1) - np.bincount(k_hi, minlength=3 * n + 1)
    counts = np.cumsum(diff)[: 3 * n].reshape(3, n).sum(axis=0)
    return counts


def polar_profile(contour, center, step_deg=1.0, *, densify_px=1.0):
    """Sample `contour` as ``r(theta)`` around `center`.

    Parameters
    ----------
    contour : (N, 2) float ndarray
        Image pixels; see :mod:`shapegrasp.contours`. Not modified.
    center : (2,) array_like
        ``(x0, y0)``, inside the contour.
    step_deg : float
        Grid step; must divide 360.
    densify_px : float
        Longest edge kept before binning, in pixels.

    Returns
    -------
    PolarProfile

    Examples
    --------
    >>> t = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    >>> circle = np.column_stack([50.0 + 20.0 * np.cos(t), 40.0 + 20.0 * np.sin(t)])
    >>> p = polar_profile(circle, (50.0, 40.0), step_deg=90.0)
    >>> np.round(p.r, 6).tolist()
    [20.0, 20.0, 20.0, 20.0]
    """
    n = n_bins(step_deg)
    x0, y0 = float(center[0]), float(center[1])
    pts = np.asarray(contour, dtype=np.float64)
    dense = densify(pts, densify_px) if densify_px else pts
    dx = dense[:, 0] - x0
    dy = dense[:, 1] - y0
    r = np.hypot(dx, dy)
    ang = np.arctan2(dy, dx) * (n / (2.0 * np.pi))  # in bins
    k = np.floor(ang + 0.5).astype(np.intp) % n
    binned = np.full(n, -1.0)
    np.maximum.at(binned, k, r)
    filled = binned >= 0.0
    if not filled.all():
        idx = np.flatnonzero(filled)
        binned = np.interp(np.arange(n), idx, binned[idx], period=n)
    if dense is not pts:
        ang = np.arctan2(pts[:, 1] - y0, pts[:, 0] - x0) * (n / (2.0 * np.pi))
    crossings = _crossings(ang, n)
    theta = np.arange(n) * (360.0 / n)
    binned.flags.writeable = False
    theta.flags.writeable = False
    return PolarProfile(
        theta_deg=theta,
        r=binned,
        center=(x0, y0),
        step_deg=360.0 / n,
        multi_crossing_fraction=float(np.mean(crossings > 1)),
    )
