"""Grasp selection in the hand's own configuration space (``method="reach"``).

The paper chooses three peaks of ``D(theta)`` on rays through the centroid
and only then asks whether the hand can put its fingers there. Here the
search runs over the hand's configurations instead (for the Barrett hand:
yaw and spread), so every grasp it returns is one the hand can take.

The model
---------
For a configuration, each finger moves on its real top-view path, a ray
from an anchor of the hand (:class:`shapegrasp.hands.base.FingerRays`):

* its **contact** is where the ray first meets the initial contour ``Ci``
  coming from outside (the farthest crossing from the anchor);
* its **target** is where the ray meets the desired contour ``Cd`` the same
  way, and its **push** ``push_px`` the distance from contact to target
  along the ray (clipped at the finger's closed end; what is left beyond it
  is the *over-travel*);
* its **incidence** is the angle between the ray and the contour's normal
  at the contact. A ray nearly tangent to the contour slides off: fingers
  beyond ``graze_deg`` are not allowed. The surface moves in by the
  *indentation* ``push * cos(incidence)``.

A hand whose fingertips end in a rounded pad (``model.pad``, a
:class:`shapegrasp.hands.base.Pad`: the Barrett's) does not touch the object
on its line when it meets the side at an angle, but on a corner of the pad,
a few millimetres to the side where the contour lies farther out. Then the
finger's contact, target, push and incidence are all taken on the
*touch line*: the line parallel to its path through the point the pad
first touches (``Evaluation.lateral_px`` from the path); that is where it
dents the object, and where the loop measures its error
(:class:`shapegrasp.shaping.FingerPath`'s ``offset_px``). The exact pass
finds that point among the contour's points (the first one the pad's end
meets as it closes); the binned passes use the touch on a circle of the
object's mean radius crossed at the same incidence
(:meth:`~shapegrasp.hands.base.Pad.touch_on_circle`).

A configuration is **reachable** when every finger meets ``Ci`` within its
travel (its open position outside the object) at an allowed incidence.

The score is the **predicted reduction of the global error** (the paper's
MSE of ``D`` over all angles around the centroid, px^2): each finger's
indentation ``delta`` is spread over the contour as a raised-cosine bump
``k`` whose half-width is half the finger's contact width plus
``spread_mm`` (converted to an angle at the object's mean radius), so the
new error is ``D - delta * k`` and the reduction is
``mean(2 delta k D - delta^2 k^2)``, summed over fingers (the bumps are
assumed not to overlap). D is thus integrated over the contact width, not
read on one ray. This is then discounted for

* **balance**: fingers push along ``-u`` with a force taken proportional
  to ``delta + preload_px``; the net force ``N`` and the net torque ``tau``
  about the centroid, relative to the total, give the imbalance
  ``(|N| + |tau| / r_mean) / sum(force)`` in [0, 2]; the score is
  multiplied by ``1 - balance_weight * min(imbalance, 1)`` (0.9 by
  default: the pads' touches beside the lines turn an unbalanced grasp's
  object; on the benchmark 0.9 halved 52 of 100 tasks where 0.3 halved
  41);
* **over-travel**: multiplied by ``1 - travel_weight * min(over / push, 1)``.

Both factors stay positive, so any reachable grasp that reduces the error
scores above zero: every target with positive ``D`` where a finger can
reach gets a grasp.

The search
----------
1. A coarse grid (``coarse_step_deg``, 4 deg) over the whole configuration
   space, with each anchor's farthest-crossing profile of ``Ci`` and ``Cd``
   computed once, by binning (as :func:`shapegrasp.polar.polar_profile`
   does; an anchor off the palm centre bins only the points ahead of it, a
   run of the points sorted by angle about the palm centre), both contours
   and every anchor in one vectorised pass.
2. The best ``candidates`` (3) distinct coarse optima are refined on the
   ``step_deg`` grid: the whole neighbourhood of each, +-2.5 deg in every
   parameter (11 x 11 configurations for the Barrett hand, covering the
   coarse cell), is scored at once. Each finger's rays in a neighbourhood
   are read off one profile, binned at ``step_deg`` in a narrow window from
   the anchor of the neighbourhood's centre: a ray from an anchor
   ``delta`` away crosses it shifted sideways by ``delta . n`` and along
   itself by ``delta . u`` (second-order error in ``delta / s``; the
   anchors are a few px apart). Short runs of empty bins, where a fine bin
   is narrower than the points are apart, are interpolated.
3. The refined optima (with the next 5 binned best of each neighbourhood:
   the binned pads' touches only approximate the exact ones), their coarse
   starts and the further distinct coarse optima are scored again with
   exact ray-polygon intersections (each ray
   tested only against the runs of edges whose bounding circle it meets),
   which give the ranking and every number of the returned grasps. If none
   of them is reachable (the binned passes can misjudge contacts at the
   edge of the fingers' reach), the coarse pass's 500 best are tried exactly
   before the object is called unreachable.

The binned passes take angles from a polynomial ``atan2`` (within 2e-5
deg): they only choose where to look; the exact pass decides. The passes'
inner loops are compiled (:mod:`shapegrasp.kernels`, numba).

Without an image scale (``px_per_mm=None``) the hand's paths are unknown:
every finger is put on a ray through the palm centre (the paper's radial
model) with no travel limit, and :func:`shapegrasp.select_grasp` warns.
"""

from dataclasses import dataclass, fields
from functools import lru_cache

import cv2
import numpy as np

from . import kernels
from .checks import COUNT, POSITIVE, Range, check_fields
from .contours import as_contour, canonical, perimeter
from .errors import InvalidInput, NoValidGrasp
from .polar import densify_all, polar_profiles

TOUCH_DEPTH_MM = 0.5  # (mm) a pad's first touch is the middle of the contour points it would indent this far

__all__ = ["ReachSettings", "Evaluation", "search", "evaluate_config", "ray_hits", "edges"]


@dataclass(frozen=True)
class ReachSettings:
    """Parameters of the reach model and search (see the module docstring).

    Attributes
    ----------
    step_deg : float
        Final resolution of the configuration grid (deg).
    coarse_step_deg : float
        Resolution of the first, exhaustive pass (deg).
    min_spread_deg : float
        Smallest angle between F3 and F1/F2 (the paper's stability rule);
        the Barrett's spread joint is at most ``180 - min_spread_deg``.
    graze_deg : float
        Largest angle between a finger's path and the contour normal.
    spread_mm : float
        How far beyond the contact patch a push moves the contour (mm);
        with no scale, ``spread_deg`` is used instead.
    spread_deg : float
        Half-width of a push's bump when the scale is unknown (deg).
    balance_weight, travel_weight : float
        Discounts in [0, 1).
    preload_px : float
        Force of a finger that touches without pushing, in indentation px.
    candidates : int
        Coarse optima refined.
    max_grasps : int
        How many distinct grasps the ranking keeps.
    """

    step_deg: float = 0.5
    coarse_step_deg: float = 4.0
    min_spread_deg: float = 90.0
    graze_deg: float = 70.0
    spread_mm: float = 1.0
    spread_deg: float = 10.0
    balance_weight: float = 0.9
    travel_weight: float = 0.5
    preload_px: float = 1.0
    candidates: int = 3
    max_grasps: int = 20

    def __post_init__(self):
        check_fields(self, REACH_SETTINGS_RANGES)

    def to_dict(self):
        return {f.name: getattr(self, f.name) for f in fields(self)}  # flat: asdict's deep copy is slow


REACH_SETTINGS_RANGES = {  # what ReachSettings's numbers allow
    "step_deg": POSITIVE,
    "coarse_step_deg": POSITIVE,
    "min_spread_deg": Range(0.0, 180.0, high_open=True, unit="deg"),
    "graze_deg": Range(0.0, 90.0, low_open=True, high_open=True, unit="deg"),
    "spread_mm": POSITIVE,
    "spread_deg": POSITIVE,
    "balance_weight": Range(0.0, 1.0, high_open=True),
    "travel_weight": Range(0.0, 1.0, high_open=True),
    "preload_px": POSITIVE,
    "candidates": COUNT,
    "max_grasps": COUNT,
}


@dataclass(frozen=True)
class Evaluation:
    """The reach model evaluated at `Q` configurations of an `F`-finger hand.

    Attributes
    ----------
    configs : (Q, C) float ndarray
    anchor : (Q, F, 2), direction : (Q, F, 2) float ndarray
        Each finger's ray: anchor (px) and outward unit direction.
    s_contact, s_target : (Q, F) float ndarray
        Distance of the contact and of the target from the anchor (px);
        NaN where the ray misses the contour.
    push_px : (Q, F) float ndarray
        Contact to target along the ray, clipped at the finger's travel.
    over_px : (Q, F) float ndarray
        Push beyond the finger's travel.
    incidence_deg : (Q, F) float ndarray
    reachable : (Q, F) bool ndarray
    lateral_px : (Q, F) float ndarray
        The touch line's distance from the finger's ray, positive on its
        left (``+90 deg`` from its direction); 0 for a hand without a pad.
    reduction : (Q,) float ndarray
        Predicted reduction of the global MSE (px^2).
    net_force : (Q, 2) float ndarray, net_torque : (Q,) float ndarray
        In indentation px (and px^2 for the torque) about the centroid.
    imbalance : (Q,) float ndarray
    score : (Q,) float ndarray
        ``-inf`` where a finger cannot reach.
    """

    configs: np.ndarray
    anchor: np.ndarray
    direction: np.ndarray
    s_contact: np.ndarray
    s_target: np.ndarray
    push_px: np.ndarray
    over_px: np.ndarray
    incidence_deg: np.ndarray
    reachable: np.ndarray
    reduction: np.ndarray
    net_force: np.ndarray
    net_torque: np.ndarray
    imbalance: np.ndarray
    score: np.ndarray
    lateral_px: np.ndarray = None

    def touch_anchor(self):
        """The touch line's point abreast of each finger's anchor: ``(Q, F, 2)``."""
        if self.lateral_px is None:
            return self.anchor
        left = np.stack([-self.direction[..., 1], self.direction[..., 0]], axis=-1)
        return self.anchor + self.lateral_px[..., None] * left

    def contact(self):
        return self.touch_anchor() + self.s_contact[..., None] * self.direction

    def target(self):
        return self.touch_anchor() + (self.s_contact - self.push_px)[..., None] * self.direction


def _unit(deg):
    t = np.deg2rad(deg)
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def edges(contour, smooth_px=4.0):
    """A polygon's edges for :func:`ray_hits` (start points, edge vectors, tangents smoothed over about
    `smooth_px`, and bounding circles of runs of edges), to cast many rays on one polygon."""
    return _stacked_edges([contour], smooth_px=smooth_px)


def ray_hits(contour, origins, directions):
    """Where rays leave a polygon for the last time: the farthest crossing.

    A finger coming from far out along a ray first meets the contour there.

    Parameters
    ----------
    contour : (N, 2) float array or the result of :func:`edges`
    origins, directions : (R, 2) float arrays
        Ray starts and unit directions (image px).

    Returns
    -------
    distance : (R,) float ndarray
        Along each ray (px); NaN where the ray misses the polygon.
    normal : (R, 2) float ndarray
        Unit normal of the contour there (sign arbitrary), smoothed over a
        few pixels.

    Examples
    --------
    >>> square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    >>> d, _ = ray_hits(square, np.array([[5.0, 5.0], [20.0, 5.0]]), np.array([[1.0, 0.0], [1.0, 0.0]]))
    >>> d.round(3).tolist()
    [5.0, nan]
    """
    e = contour if isinstance(contour, tuple) else edges(contour)
    try:
        o, d = np.broadcast_arrays(np.atleast_2d(np.asarray(origins, float)), np.atleast_2d(np.asarray(directions, float)))
    except ValueError:
        o = d = np.zeros((0, 3))
    if o.ndim != 2 or o.shape[1] != 2:
        raise InvalidInput(f"origins and directions must be (R, 2) arrays (or one (2,) pair), got "
                           f"{np.shape(origins)} and {np.shape(directions)}")
    dist, normal = _cast(e, o, d)
    return dist[0], normal[0]


def _cast(stacked, origins, directions):
    """The farthest crossing of each ray with each polygon of `stacked` (:func:`_stacked_edges`): distances
    ``(K, R)``, NaN where a ray misses, and unit normals ``(K, R, 2)``. Each ray is tested exactly against
    the edges of the runs whose bounding circle its line meets; ties go to the lowest edge index."""
    o = np.ascontiguousarray(np.atleast_2d(np.asarray(origins, float)))
    d = np.ascontiguousarray(np.atleast_2d(np.asarray(directions, float)))
    return kernels.cast(*stacked, o, d)


def _stacked_edges(contours, size=16, smooth_px=4.0):
    """The edges of several polygons for one :func:`_cast`: each polygon's start points, edge vectors and
    smoothed tangents, padded to whole runs of `size` edges (NaN edges, never crossed), the runs' bounding
    circles (centres, radii) and polygons, `size` and the number of polygons
    (:func:`shapegrasp.kernels.stacked_edges`)."""
    arrays = [np.asarray(c, float) for c in contours]
    if any(a.ndim != 2 or a.shape[1] != 2 or len(a) < 2 for a in arrays):
        raise InvalidInput(f"a polygon must be an (N, 2) array with N >= 2, got {[a.shape for a in arrays]}")
    xy = np.ascontiguousarray(np.vstack(arrays))
    starts = np.concatenate([[0], np.cumsum([len(a) for a in arrays])])
    return (*kernels.stacked_edges(xy, starts, size, float(smooth_px)), size, len(arrays))


def _points(contours, origin):
    """The points of ``Ci`` and ``Cd`` for binning: ``x``, ``y`` (relative to `origin`) and which contour each
    is (0 or 1, int32)."""
    p = np.vstack(contours) - np.asarray(origin, float)
    which = np.repeat(np.arange(len(contours), dtype=np.int32), [len(c) for c in contours])
    return np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]), which


def _phase_deg(x, y):
    """``atan2(y, x)`` in degrees in [0, 360) (OpenCV's, within 0.01 deg: for binning only), shaped as `x`."""
    return cv2.phase(x, y, angleInDegrees=True).reshape(x.shape)


def _sorted_run(x, y):
    """Points sorted by their angle about the palm centre, stored twice over (a run of them needs no wrapping):
    ``x``, ``y`` (2N,), the angles (deg) twice over, +360 the second time, with a sentinel (2N + 1,), and the
    order (N,)."""
    ang = _phase_deg(x, y).astype(float)
    order = np.argsort(ang, kind="stable")
    twice = np.concatenate([order, order])
    return x[twice], y[twice], np.concatenate([ang[order], ang[order] + 360.0, [1e9]]), order


def _runs(ang, start_deg, span_deg):
    """The runs of points (sorted as by :func:`_sorted_run`) whose angle lies in ``[start, start + span]``:
    ``(first index, count)``, start in [0, 360), span at most 360."""
    lo = np.searchsorted(ang, start_deg)
    hi = np.searchsorted(ang, start_deg + span_deg)
    return lo, np.minimum(hi, lo + (len(ang) - 1) // 2) - lo


class _Problem:
    """What every evaluation of one selection shares: contours, D, the bump."""

    def __init__(self, model, initial, desired, center, palm, px_per_mm, settings):
        self.model, self.settings = model, settings
        self.initial, self.desired = initial, desired
        self.center = np.asarray(center, float)
        self.palm = np.asarray(palm, float)
        self.px_per_mm = px_per_mm
        prof_i, prof_d = polar_profiles([initial, desired], center, settings.step_deg)
        self.prof_i, self.prof_d = prof_i, prof_d
        d = prof_i.r - prof_d.r
        self.n = len(d)
        self.r_mean = float(prof_i.r.mean())
        if px_per_mm is None:
            half_deg = settings.spread_deg
        else:
            half_mm = model.contact_width_mm / 2 + settings.spread_mm
            half_deg = min(np.rad2deg(half_mm * px_per_mm / self.r_mean), 180.0)  # at most the whole outline
        w = max(half_deg / prof_i.step_deg, 1.0)  # half-width in bins
        j = np.arange(-int(np.floor(w)), int(np.floor(w)) + 1)
        k = 0.5 * (1 + np.cos(np.pi * j / w))
        # KD[i] = sum_j k[j] D[i + j], circularly
        padded = np.concatenate([d[-len(j) // 2 + 1:], d, d[: len(j) // 2]]) if len(j) > 1 else d
        self.kd = np.convolve(padded, k[::-1], mode="valid")[: self.n]
        self._kd_ext = np.concatenate([self.kd, self.kd[:2]])  # the kernels read bins i and i + 1 <= n
        self._d_ext = np.concatenate([d, d[:2]])
        self.k2 = float(np.sum(k * k))
        self.bump_half_deg = float(half_deg)
        self.graze_cos = np.cos(np.deg2rad(settings.graze_deg))
        self.pad = model.pad.scaled(px_per_mm) if model.pad is not None and px_per_mm is not None else None
        self.touch_depth = TOUCH_DEPTH_MM * px_per_mm if px_per_mm is not None else 0.0
        self._edges = _stacked_edges([initial, desired])
        flat, radius = (float(self.pad.flat_half), float(self.pad.radius)) if self.pad is not None else (0.0, 0.0)
        self._params = (float(self.center[0]), float(self.center[1]), self.r_mean, float(self.graze_cos), self.n,
                        self.k2, float(settings.preload_px), float(settings.balance_weight),
                        float(settings.travel_weight), self.pad is not None, flat, radius, self._kd_ext, self._d_ext)
        # points for the binned profiles: every px for the fine bins, every other one (<= 2 px apart) for the
        # coarse pass's (a 4 deg bin is 2.8 px wide 40 px from its anchor, nearer than most contacts)
        dense = densify_all([initial, desired], 1.0)
        self._dense = _points(dense, self.palm)
        self._touch_points = None  # every px of Ci, sorted by angle about the palm centre, for the pads' touches
        if self.pad is not None:
            touch = dense[0] - self.palm
            self._touch_points = (*_sorted_run(touch[:, 0], touch[:, 1]), float(np.hypot(*touch.T).max()))
        sx, sy, snth = _points([v[::max(1, int(2.0 * len(v) / perimeter(c)))] for v, c in zip(dense, (initial, desired))],
                               self.palm)
        x2, y2, ang, order = _sorted_run(sx, sy)
        self._sparse = (x2, y2, snth[np.concatenate([order, order])], ang,
                        float(np.hypot(sx, sy).max()))

    # -- where rays meet the contours ---------------------------------------
    def cast(self, origins, directions):
        """Exact farthest crossing of rays with ``Ci`` and with ``Cd``: distances (2, R), unit normals (2, R, 2)."""
        return _cast(self._edges, origins, directions)

    def coarse_profiles(self, anchors, n_bins):
        """Each anchor's farthest crossing of ``Ci`` and ``Cd`` in every bin: two ``(A, n_bins)``, NaN if none."""
        px, py, nth, pang, rmax = self._sparse
        rel = np.asarray(anchors, float) - self.palm
        # Only the points ahead of an anchor count: those in the half-plane it faces, away from the palm centre
        # (F1/F2 point at most 90 deg from their pivot's side; an anchor at the palm centre sees every point).
        # For an anchor rho from the palm centre, at angle beta about it, those lie within acos(rho / r_max) of
        # beta: a run of the points sorted by angle.
        rho = np.hypot(rel[:, 0], rel[:, 1])
        beta = np.rad2deg(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
        half = np.where(rho > 0, np.rad2deg(np.arccos(np.minimum(rho / max(rmax, 1e-9), 1.0))) + 1.0, 180.0)
        half = np.minimum(half, 180.0)
        lo, count = _runs(pang, (beta - half) % 360.0, 2.0 * half)
        prof = kernels.anchor_profiles(px, py, nth, lo, count, rel, n_bins)  # one-bin gaps filled
        return prof[0], prof[1]

    def group_profiles(self, rays, group, centre, n_bins, h):
        """Profiles in narrow windows for groups of nearby rays, each group's seen from one reference anchor.

        Rays ``(Q, F)`` are split by `group` (an id per ray; `centre` gives each group's reference ray, an
        index into the flattened rays). A ray from another anchor of its group, ``delta`` from the reference
        anchor, is read off the reference profile (:meth:`shifted_scores`): seen from the reference anchor,
        ``delta`` moves the ray sideways by ``delta . n`` (an angle of ``delta . n / s`` at the crossing's
        distance ``s``) and along itself by ``delta . u``. The anchors of one refinement are a few px apart
        (within 2.5 deg of yaw), so the error is of second order in ``delta / s``.

        Returns
        -------
        prof_i, prof_d : (G, W) float ndarray
            Farthest crossings of ``Ci`` and ``Cd`` from each group's reference anchor in its window of `W`
            bins (NaN where none).
        rays_at : tuple of (Q, F) ndarrays
            Each ray's group, its direction's fractional column in the window, and ``delta . u``,
            ``delta . n`` (px).
        """
        n, step = n_bins, 360.0 / n_bins
        g = group.ravel()
        n_groups = len(centre)
        dirs = rays.direction_deg.ravel()
        rel = (dirs - dirs[centre][g] + 180.0) % 360.0 - 180.0  # each ray's direction from its reference's
        anchor = rays.anchors[rays.anchor_id.ravel()]
        delta = anchor - anchor[centre][g]
        u = _unit(dirs)
        d_par = np.einsum("ij,ij->i", delta, u)
        d_perp = _cross(u, delta)
        # the window: the group's directions, their sideways shifts seen 30 px away, and h + 1 bins to spare
        shift = np.zeros(n_groups)
        np.maximum.at(shift, g, np.abs(d_perp))
        shift = np.rad2deg(shift / 30.0)
        lo, hi = np.full(n_groups, 360.0), np.full(n_groups, -360.0)
        np.minimum.at(lo, g, rel)
        np.maximum.at(hi, g, rel)
        first = np.floor((dirs[centre] + lo - shift) / step + 0.5).astype(np.intp) - (h + 1)  # window's first bin
        width = int(np.max(np.ceil((hi - lo + 2 * shift) / step) + 2 * (h + 1) + 2))
        col = (dirs - first[g] * step) % 360.0 / step  # fractional: bin k is centred on k * step
        # every dense point from every reference anchor (relative to the palm centre)
        px, py, nth = self._dense
        # Near an anchor a fine bin is narrower than the points are apart (a 0.5 deg bin is 0.4 px wide 45 px
        # away), so a ray that meets the contour can find its bin empty: runs of empty bins up to 2 deg (1 px
        # seen 29 px away) between two hit bins are interpolated; a ray that misses leaves a long run at a
        # window's edge (NaN)
        prof = kernels.window_profiles(px, py, nth, anchor[centre] - self.palm, first, n, width,
                                       max(1, int(round(2.0 / step))))
        prof = prof.reshape(2 * n_groups, width)
        shape = rays.anchor_id.shape
        at = (g.reshape(shape), col.reshape(shape), d_par.reshape(shape), d_perp.reshape(shape))
        return prof[:n_groups], prof[n_groups:], at

    def shifted_scores(self, rays, prof_i, prof_d, at, step_deg):
        """Scores of configurations from :meth:`group_profiles`: each ray's crossings read off its group's
        reference profile where the ray, shifted, crosses it (linear between bins)."""
        h = max(1, int(round(2.0 / step_deg)))  # slope over +-2 deg, as binned_scores
        g, col, d_par, d_perp = at
        return kernels.shifted_scores(prof_i, prof_d, g, col, d_par, d_perp, h, step_deg, *self._rays_args(rays))

    def _rays_args(self, rays):
        """What the score kernels take of `rays` and of the problem."""
        return (rays.direction_deg, rays.anchor_id, rays.anchors, np.ascontiguousarray(rays.travel_px, float),
                self._params)

    def evaluate(self, configs):
        """The exact model at `configs`, every number of it (ray-polygon crossings)."""
        model = self.model
        configs = np.atleast_2d(np.asarray(configs, float))
        rays = model.rays(configs, self.palm, self.px_per_mm)
        self.travel_px = rays.travel_px  # (F, 2): the same for every configuration
        q, f = rays.anchor_id.shape
        anchor = rays.anchors[rays.anchor_id]
        direction = _unit(rays.direction_deg)
        o, d = anchor.reshape(-1, 2), direction.reshape(-1, 2)
        (s_c, s_t), (normal, _) = self.cast(o, d)
        lateral = self.touch_lateral(o, d, s_c)
        if self.pad is not None:  # cast again on the touch lines
            o = o + lateral[:, None] * np.column_stack([-d[:, 1], d[:, 0]])
            (s_c, s_t), (normal, _) = self.cast(o, d)
        push, over, cos_inc, reachable, reduction, net_force, net_torque, imbalance, score = kernels.exact_model(
            o, d, s_c, s_t, normal, lateral, f, np.ascontiguousarray(rays.travel_px, float), self._params)
        push, over, cos_inc, reachable = (a.reshape(q, f) for a in (push, over, cos_inc, reachable))
        s_c, s_t, lateral = s_c.reshape(q, f), s_t.reshape(q, f), lateral.reshape(q, f)
        return Evaluation(
            configs=configs, anchor=anchor, direction=direction, s_contact=s_c, s_target=s_t,
            push_px=push, over_px=over, incidence_deg=np.rad2deg(np.arccos(np.clip(cos_inc, 0, 1))),
            reachable=reachable, reduction=reduction, net_force=net_force, net_torque=net_torque,
            imbalance=imbalance, score=score, lateral_px=lateral,
        )

    def touch_lateral(self, origins, directions, s_ray):
        """Where each finger's pad first touches ``Ci``: its distance from the ray (px, + on the left), ``(R,)``.

        The point of ``Ci`` (every px of it) ahead of the anchor and within the pad's width that the pad's end
        meets first as it closes along the ray: the greatest ``s - drop(w)``, ``s`` along the ray and ``w``
        across it; the middle of the points within ``TOUCH_DEPTH_MM`` of it (the patch of its first
        indentation: on a side met square-on, the flat face's middle, not a pixel's jaggy). 0 without a pad,
        or where no point lies under the pad.

        `s_ray`, where each ray itself last crosses ``Ci`` (NaN if it misses), bounds the search: the touch
        and its patch lie in the strip under the pad from there (from the anchor if it misses) out to the
        object's far side, whose points are a run of the contour's points sorted by angle about the palm
        centre (all of them if the strip holds the palm centre).
        """
        if self.pad is None:
            return np.zeros(len(origins))
        x2, y2, ang, order, r_max = self._touch_points
        return kernels.touch_lateral(x2, y2, ang, len(order), r_max, np.ascontiguousarray(origins - self.palm),
                                     np.ascontiguousarray(directions, float), np.ascontiguousarray(s_ray, float),
                                     self.pad.flat_half, self.pad.radius, self.touch_depth)

    def binned_scores(self, rays, prof_i, prof_d, row, col, step_deg):
        """Scores of configurations from binned profiles: each ray's crossings are ``prof[row, col]``.

        A profile is ``(R, W)``; a full circle (``W * step_deg == 360``) wraps, a window does not (the
        columns read lie inside it). The incidence comes from the slope over +-2 deg (pixel jaggies make
        neighbouring bins noisy).

        The score is the model of :meth:`evaluate`, computed for the reachable configurations only, from
        each finger's crossings and incidence; the signed sine of the incidence (> 0 where the contour lies
        farther out on the ray's left) places a pad's touch (:meth:`~shapegrasp.hands.base.Pad.touch_on_circle`
        on the object's mean radius).
        """
        h = max(1, int(round(2.0 / step_deg)))
        wrap = prof_i.shape[1] * step_deg >= 360.0 - 1e-9
        return kernels.binned_scores(prof_i, prof_d, np.ascontiguousarray(row), np.ascontiguousarray(col), h,
                                     step_deg, wrap, *self._rays_args(rays))


def _wrap(configs, bounds, names, periodic):
    out = np.array(configs, float)
    for i, name in enumerate(names):
        lo, hi = bounds[name]
        if name in periodic:
            out[:, i] = (out[:, i] - lo) % 360.0 + lo
        else:
            out[:, i] = np.clip(out[:, i], lo, hi)
    return out


def _distinct(configs, order, min_sep_deg, names, periodic, limit):
    """Indices (from `order`) of configurations at least `min_sep_deg` apart in some parameter, best first.

    Greedy: the best is kept, those near it dropped, and so on (periodic parameters compared round the
    circle); at most `limit`.
    """
    wrap = np.array([name in periodic for name in names], np.bool_)
    order = np.asarray(order, np.int64)
    chosen = kernels.distinct(np.ascontiguousarray(configs, float), order, float(min_sep_deg), wrap,
                              int(min(limit, len(order))))
    return chosen.tolist()


REFINED_KEPT = 6  # configurations of each refined neighbourhood scored exactly: its binned best and next 5


@lru_cache(maxsize=8)
def _offsets(radius, n_params):
    """Every offset of a ``(2 radius + 1)^n_params`` neighbourhood, in grid steps (read-only)."""
    offsets = np.stack(np.meshgrid(*[np.arange(-radius, radius + 1)] * n_params, indexing="ij"), -1)
    offsets = offsets.reshape(-1, n_params)
    offsets.flags.writeable = False
    return offsets


def _refine(problem, starts, bounds, radius=5, rounds=1, keep=1):
    """The best configuration on the fine grid near each of `starts`: ``(configs, scores)``; with ``keep > 1``
    also the next best of each neighbourhood (first round; ``(K * keep, C)``, best first within each start).

    The whole ``(2 radius + 1)^C`` neighbourhood of every start is scored in one call (+-2.5 deg by default:
    the coarse cell with 1 deg to spare). With ``rounds > 1``, a start whose best neighbour lies on the
    neighbourhood's border moves there and looks again.
    """
    st, model = problem.settings, problem.model
    names, periodic = model.config_names, model.periodic
    step = st.step_deg
    n_bins = int(round(360.0 / step))
    h = max(1, int(round(2.0 / step)))
    offsets = _offsets(radius, len(names))
    m = len(offsets)
    middle = m // 2  # the zero offset
    border = np.abs(offsets).max(axis=1) == radius
    best = np.array(starts, float)
    best_score = np.full(len(best), -np.inf)
    active = np.arange(len(best))
    for round_ in range(rounds):
        k = len(active)
        trial = (best[active][:, None, :] + offsets[None] * step).reshape(-1, len(names))
        trial = _wrap(trial, bounds, names, periodic)
        rays = model.rays(trial, problem.palm, problem.px_per_mm)
        f = rays.anchor_id.shape[1]
        group = np.repeat(np.arange(k), m)[:, None] * f + np.arange(f)
        centre = ((np.arange(k) * m + middle)[:, None] * f + np.arange(f)).ravel()
        prof_i, prof_d, at = problem.group_profiles(rays, group, centre, n_bins, h)
        scores = problem.shifted_scores(rays, prof_i, prof_d, at, step).reshape(k, m)
        if round_ == 0:
            best_score = scores[:, middle].copy()
            if keep > 1:  # the binned scores only approximate the exact model: its next best, for the exact pass
                top = np.argsort(-scores, axis=1, kind="stable")[:, 1:keep]
                runners = trial.reshape(k, m, -1)[np.arange(k)[:, None], top].reshape(-1, len(names))
                runners = runners[np.isfinite(scores[np.arange(k)[:, None], top].ravel())]
        i = np.argmax(scores, axis=1)
        top = scores[np.arange(k), i]
        better = top > best_score[active] + 1e-12
        moved = active[better]
        best[moved] = trial.reshape(k, m, -1)[better, i[better]]
        best_score[moved] = top[better]
        active = active[better & border[i]]
        if not len(active):
            break
    if keep > 1:
        return np.vstack([best, runners]), np.concatenate([best_score, np.zeros(len(runners))])
    return best, best_score


def search(model, initial, desired, center, palm, px_per_mm, settings=ReachSettings()):
    """The best reachable configurations, best first.

    Returns
    -------
    configs : (K, C) float ndarray
    evaluation : Evaluation
        The exact model at those configurations.
    problem : _Problem
        Shared data (profiles, bump) for building the grasp record.

    Raises
    ------
    NoValidGrasp
        ``unreachable`` when no configuration touches the object with every
        finger, ``no_reduction`` when none reduces the error.
    """
    initial, desired, center, palm, px_per_mm = _checked(initial, desired, center, palm, px_per_mm)
    problem = _Problem(model, initial, desired, center, palm, px_per_mm, settings)
    bounds = model.config_bounds(settings.min_spread_deg)
    grid = model.config_grid(settings.coarse_step_deg, settings.min_spread_deg)
    rays = model.rays(grid, palm, px_per_mm)
    n_coarse = int(round(360.0 / settings.coarse_step_deg))
    prof_i, prof_d = problem.coarse_profiles(rays.anchors, n_coarse)
    bins = np.round(rays.direction_deg * (n_coarse / 360.0)).astype(np.intp) % n_coarse
    score = problem.binned_scores(rays, prof_i, prof_d, rays.anchor_id, bins, 360.0 / n_coarse)
    finite = np.isfinite(score)
    names, periodic = model.config_names, model.periodic
    if not finite.any():
        raise NoValidGrasp(
            f"no valid grasp: no configuration of the {model.name} hand reaches the object with every finger "
            "(the object is too large or too small for the fingers' travel, or every path grazes it)",
            "unreachable",
        )
    order = np.argsort(-score, kind="stable")
    order = order[finite[order]][: 50 * settings.max_grasps]  # enough to find max_grasps distinct optima
    sep = 3 * settings.coarse_step_deg
    starts = _distinct(grid, order, sep, names, periodic, max(settings.candidates, settings.max_grasps))
    refined, _ = _refine(problem, grid[starts[: settings.candidates]], bounds, keep=REFINED_KEPT)
    # the ranking: refined optima, then the coarse optima (those refined too: the exact model may prefer a start
    # to its refinement on the binned profiles), duplicates dropped
    configs = np.vstack([refined, grid[starts]])
    final = problem.evaluate(configs)
    if not np.isfinite(final.score).any():
        # On the edge of the fingers' reach the binned passes can see contacts the exact model rejects: before
        # calling the object unreachable, every configuration the coarse pass found is tried exactly.
        configs = grid[order[: 25 * settings.max_grasps]]
        final = problem.evaluate(configs)
    keep = np.argsort(-final.score, kind="stable")
    keep = keep[np.isfinite(final.score[keep])]
    keep = np.array(_distinct(configs, keep, settings.step_deg * 1.5, names, periodic, settings.max_grasps), np.intp)
    if len(keep) == 0:
        raise NoValidGrasp(
            f"no valid grasp: no configuration of the {model.name} hand reaches the object with every finger",
            "unreachable",
        )
    if final.score[keep[0]] <= 0.0:
        raise NoValidGrasp(
            "no valid grasp: no reachable grasp reduces the global error (the desired contour lies nowhere "
            "inside the initial one where a finger can push)",
            "no_reduction",
        )
    keep = keep[final.score[keep] > 0.0]
    return configs[keep], _take(final, keep), problem


def _take(ev, index):
    """The evaluation at the configurations `index` only."""
    return Evaluation(**{f.name: getattr(ev, f.name)[index] for f in fields(Evaluation)})


def evaluate_config(model, initial, desired, center, palm, px_per_mm, config, settings=ReachSettings()):
    """The exact reach model at one configuration: ``(Evaluation, problem)``."""
    initial, desired, center, palm, px_per_mm = _checked(initial, desired, center, palm, px_per_mm)
    try:
        values = np.asarray(config, float).reshape(-1)
    except (TypeError, ValueError):
        values = np.zeros(0)
    if len(values) != len(model.config_names):
        raise InvalidInput(f"config must hold {len(model.config_names)} numbers ({', '.join(model.config_names)}), "
                           f"got {config!r}")
    problem = _Problem(model, initial, desired, center, palm, px_per_mm, settings)
    return problem.evaluate(values[None]), problem


def _checked(initial, desired, center, palm, px_per_mm):
    """The public entry points' inputs checked (the compiled loops do not check): contours, points, scale."""
    initial = canonical(as_contour(initial, "initial contour"))
    desired = canonical(as_contour(desired, "desired contour"))
    points = []
    for name, value in (("center", center), ("palm", palm)):
        try:
            p = np.asarray(value, float).reshape(2)
        except (TypeError, ValueError):
            p = np.full(2, np.nan)
        if not np.all(np.isfinite(p)):
            raise InvalidInput(f"{name} must be a finite (x, y) pair, got {value!r}")
        points.append(p)
    if px_per_mm is not None:
        try:
            k = float(px_per_mm)
        except (TypeError, ValueError):
            k = float("nan")
        if not (np.isfinite(k) and k > 0):
            raise InvalidInput(f"px_per_mm must be a positive number or None, got {px_per_mm!r}")
        px_per_mm = k
    return initial, desired, points[0], points[1], px_per_mm
