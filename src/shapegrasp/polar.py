"""Polar profiles of contours (the paper's equation (1)).

A profile samples a contour as ``r(theta)`` around a centre ``(x0, y0)`` on
a regular grid of ``n = 360 / step_deg`` angles. Angles follow the project
convention in :mod:`shapegrasp.contours` (degrees, clockwise on screen).

Binning
-------
Bin ``k`` is centred on ``theta_k = k * step_deg`` and holds the angles in
``[theta_k - step_deg / 2, theta_k + step_deg / 2)``. Before binning, contour
edges longer than ``densify_px`` and than a bin is wide at their nearer end
are subdivided, so a contour given by a few vertices (a drawn polygon) is
sampled like the list of boundary pixels the paper uses, and every bin an
edge crosses gets a point. Each bin keeps the point of largest ``r`` (the paper's rule for
noisy, overlapping contours). Bins that no point falls in are filled by
linear interpolation in ``theta``, circularly.

Rays that cross the contour more than once (a contour that is not
star-shaped around the centre) make ``r(theta)`` jump; the fraction of grid
angles where that happens is reported as ``multi_crossing_fraction``.
"""

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import kernels
from .errors import InvalidInput

__all__ = ["PolarProfile", "polar_profile", "polar_profiles", "angle_grid", "wrap_deg", "densify", "densify_all"]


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
        Fraction of grid angles whose ray crosses the contour more than once
        (computed when first read: selection does not need it).
    """

    theta_deg: np.ndarray
    r: np.ndarray
    center: tuple
    step_deg: float
    vertices: np.ndarray = field(repr=False, compare=False)  # the contour's vertices (N, 2), image px
    _fraction: list = field(default_factory=list, init=False, repr=False, compare=False)  # cache

    @property
    def multi_crossing_fraction(self):
        if not self._fraction:
            x, y = self.vertices[:, 0] - self.center[0], self.vertices[:, 1] - self.center[1]
            vertex_bins = np.arctan2(y, x) * (len(self.r) / (2.0 * np.pi))
            self._fraction.append(float(np.mean(_crossings(vertex_bins, len(self.r)) > 1)))
        return self._fraction[0]

    def points(self):
        """The profile as an ``(n, 2)`` contour in image pixels."""
        t = np.deg2rad(self.theta_deg)
        x0, y0 = self.center
        return np.column_stack([x0 + self.r * np.cos(t), y0 + self.r * np.sin(t)])

    def at(self, theta_deg):
        """Radius at arbitrary angles, by circular linear interpolation."""
        theta = np.asarray(theta_deg, dtype=float)
        k = np.round(theta * (1.0 / self.step_deg)).astype(np.intp)
        if np.all((k >= 0) & (k < len(self.r))) and np.array_equal(self.theta_deg[k % len(self.r)], theta):
            return self.r[k]  # grid angles (the fingers'): what the interpolation gives there, without its set-up
        return np.interp(theta % 360.0, self.theta_deg, self.r, period=360.0)


def wrap_deg(angle):
    """Wrap angles in degrees to ``[0, 360)``.

    Examples
    --------
    >>> float(wrap_deg(-90.0)), float(wrap_deg(360.0))
    (270.0, 0.0)
    """
    return np.mod(angle, 360.0)


MIN_STEP_DEG = 0.01  # finest grid: 36,000 angles


def n_bins(step_deg):
    """Number of grid angles for `step_deg`, which must divide 360."""
    try:
        step = float(step_deg)
    except (TypeError, ValueError):
        raise InvalidInput(f"step_deg must be a number, got {step_deg!r}") from None
    if not math.isfinite(step) or not MIN_STEP_DEG <= step <= 120.0:
        raise InvalidInput(f"step_deg must be in [{MIN_STEP_DEG:g}, 120] degrees, got {step_deg!r}")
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


MAX_DENSE_POINTS = 2_000_000  # most points after densification (a perimeter of 2e6 px at 1 px)
MIN_DENSIFY_PX = 1e-3  # finest densification spacing (px)


def _polygons(contours):
    """Polygons as ``(N, 2)`` float64 arrays (OpenCV's ``(N, 1, 2)`` accepted), at least one, each non-empty:
    the compiled loops read ``[:, 0]`` and ``[:, 1]`` without checking."""
    if isinstance(contours, np.ndarray) or not len(contours):
        raise InvalidInput("contours must be a non-empty list of (N, 2) arrays")
    out = []
    for c in contours:
        try:
            a = np.asarray(c, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise InvalidInput("a contour must be a sequence of [x, y] pairs of numbers") from None
        if a.ndim == 3 and a.shape[1] == 1:
            a = a[:, 0, :]
        if a.ndim != 2 or a.shape[1] != 2 or not len(a):
            raise InvalidInput(f"a contour must have shape (N, 2) with N >= 1, got {a.shape}")
        out.append(a)
    return out


def _point(value, name):
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"{name} must be an (x, y) pair of numbers, got {value!r}") from None
    return x, y


def _starts(sizes):
    """Where each of the stacked polygons of `sizes` points starts, and the total: ``(len(sizes) + 1,)`` int64."""
    out = [0]
    for size in sizes:
        out.append(out[-1] + size)
    return np.array(out, np.int64)


def _spacing(densify_px, allow_zero=False):
    """`densify_px` checked: finite and at least ``MIN_DENSIFY_PX`` (or 0 / None for none, where allowed)."""
    try:
        px = float(densify_px or 0.0)
    except (TypeError, ValueError, OverflowError):
        px = float("nan")
    if (allow_zero and px == 0.0) or (math.isfinite(px) and px >= MIN_DENSIFY_PX):
        return px
    allowed = f"0 (none) or at least {MIN_DENSIFY_PX:g}" if allow_zero else f"at least {MIN_DENSIFY_PX:g}"
    raise InvalidInput(f"densify_px must be {allowed} px, got {densify_px!r}")


def densify(contour, densify_px):
    """The closed polygon with its edges subdivided to at most `densify_px` long: ``(M, 2)``."""
    return densify_all([contour], densify_px)[0]


def densify_all(contours, densify_px):
    """:func:`densify` of several polygons at once: a list of ``(M_k, 2)`` arrays."""
    arrays = _polygons(contours)
    densify_px = _spacing(densify_px)
    xy = np.ascontiguousarray(np.vstack(arrays))
    starts = _starts([len(c) for c in arrays])
    out, ends = kernels.densify(xy, starts, densify_px, MAX_DENSE_POINTS)
    if ends[-1] > MAX_DENSE_POINTS:
        raise InvalidInput(
            f"the contour is over {ends[-1] * densify_px:.3g} px long, longer than the "
            f"{MAX_DENSE_POINTS * densify_px:.3g} px allowed at densify_px={densify_px:g}: give a smaller contour "
            "or a larger densify_px"
        )
    return [out[ends[k]:ends[k + 1]] for k in range(len(contours))]


def _crossings(ang, n):
    """How many contour edges each grid ray crosses.

    `ang` holds the contour's vertex angles in bins. Each edge spans an
    angular interval (the short way round, as the centre is not on it); a
    ray at ``theta_k`` crosses the edges whose half-open interval
    ``[lo, hi)`` contains it. Counted with a difference array.
    """
    span = _next(ang) - ang
    span += n / 2.0
    np.mod(span, n, out=span)
    span -= n / 2.0
    ends = np.empty((2, len(ang)))
    np.add(ang, span, out=ends[1])
    np.minimum(ang, ends[1], out=ends[0])
    np.maximum(ang, ends[1], out=ends[1])
    np.ceil(ends, out=ends)
    ends += n  # lo > -1.5 n, so these are >= 0
    k = ends.astype(np.intp)
    diff = np.bincount(k[0], minlength=3 * n + 1) - np.bincount(k[1], minlength=3 * n + 1)
    return np.cumsum(diff)[: 3 * n].reshape(3, n).sum(axis=0)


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
    return polar_profiles([contour], center, step_deg, densify_px=densify_px)[0]


def polar_profiles(contours, center, step_deg=1.0, *, densify_px=1.0):
    """The profiles of several contours around one centre (each as :func:`polar_profile` gives it), at once.

    Returns
    -------
    tuple of PolarProfile
    """
    n = n_bins(step_deg)
    x0, y0 = _point(center, "center")
    arrays = _polygons(contours)
    sizes = [len(c) for c in arrays]
    xy = np.ascontiguousarray(np.concatenate(arrays) if len(arrays) > 1 else arrays[0])
    starts = _starts(sizes)
    densify_px = _spacing(densify_px, allow_zero=True)
    # an edge no longer than a bin is wide at its nearer end already puts a point in every bin it crosses
    binned, total = kernels.polar_bins(xy, starts, x0, y0, n, densify_px, MAX_DENSE_POINTS)  # empty bins filled
    if total > MAX_DENSE_POINTS:
        raise InvalidInput(
            f"the contour is over {total * densify_px:.3g} px long, longer than the "
            f"{MAX_DENSE_POINTS * densify_px:.3g} px allowed at densify_px={densify_px:g}: give a smaller contour "
            "or a larger densify_px"
        )
    binned.flags.writeable = False
    theta = _theta(n)
    step = 360.0 / n
    return tuple(PolarProfile(theta_deg=theta, r=binned[i], center=(x0, y0), step_deg=step, vertices=a)
                 for i, a in enumerate(arrays))


@lru_cache(maxsize=64)
def _theta(n):
    """The read-only grid angles of `n` bins (shared between profiles)."""
    theta = np.arange(n) * (360.0 / n)
    theta.flags.writeable = False
    return theta
