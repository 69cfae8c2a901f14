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
  multiplied by ``1 - balance_weight * min(imbalance, 1)``;
* **over-travel**: multiplied by ``1 - travel_weight * min(over / push, 1)``.

Both factors stay positive, so any reachable grasp that reduces the error
scores above zero: every target with positive ``D`` where a finger can
reach gets a grasp.

The search
----------
1. A coarse grid (``coarse_step_deg``) over the whole configuration space,
   with each anchor's farthest-crossing profile of ``Ci`` and ``Cd``
   computed once (binning, like :func:`shapegrasp.polar.polar_profile`).
2. The best ``candidates`` distinct coarse optima are refined by
   coordinate descent on the ``step_deg`` grid (profiles binned at
   ``step_deg`` around the anchors involved), until no neighbour improves.
3. The refined optima and the further distinct coarse optima are scored
   again with exact ray-polygon intersections, which give the ranking and
   every number of the returned grasps.

Without an image scale (``px_per_mm=None``) the hand's paths are unknown:
every finger is put on a ray through the palm centre (the paper's radial
model) with no travel limit, and :func:`shapegrasp.select_grasp` warns.
"""

from dataclasses import asdict, dataclass, fields

import numpy as np

from .errors import InvalidInput, NoValidGrasp
from .contours import perimeter, resample
from .polar import densify, polar_profile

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
    coarse_step_deg: float = 3.0
    min_spread_deg: float = 90.0
    graze_deg: float = 70.0
    spread_mm: float = 1.0
    spread_deg: float = 10.0
    balance_weight: float = 0.3
    travel_weight: float = 0.5
    preload_px: float = 1.0
    candidates: int = 4
    max_grasps: int = 20

    def __post_init__(self):
        for name in ("step_deg", "coarse_step_deg", "spread_mm", "spread_deg", "preload_px"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise InvalidInput(f"{name} must be a positive number, got {value!r}")
        if not 0.0 < self.graze_deg < 90.0:
            raise InvalidInput(f"graze_deg must be in (0, 90) degrees, got {self.graze_deg!r}")
        for name in ("balance_weight", "travel_weight"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise InvalidInput(f"{name} must be in [0, 1), got {getattr(self, name)!r}")
        if not 0.0 <= self.min_spread_deg < 180.0:
            raise InvalidInput(f"min_spread_deg must be in [0, 180) degrees, got {self.min_spread_deg!r}")
        for name in ("candidates", "max_grasps"):
            if not isinstance(getattr(self, name), (int, np.integer)) or getattr(self, name) < 1:
                raise InvalidInput(f"{name} must be a positive integer, got {getattr(self, name)!r}")

    def to_dict(self):
        return asdict(self)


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

    def contact(self):
        return self.anchor + self.s_contact[..., None] * self.direction

    def target(self):
        return self.anchor + (self.s_contact - self.push_px)[..., None] * self.direction


def _unit(deg):
    t = np.deg2rad(deg)
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def edges(contour, smooth_px=4.0):
    """A polygon's edges for :func:`ray_hits`: start points, edge vectors, smoothed tangents."""
    p = np.asarray(contour, float)
    q = np.roll(p, -1, axis=0)
    length = np.hypot(*(q - p).T)
    span = max(1, int(round(smooth_px / max(np.median(length), 1e-9))))
    tangent = np.roll(p, -span - 1, axis=0) - np.roll(p, span, axis=0)
    return p, q - p, tangent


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
    return _cast(*e, np.atleast_2d(np.asarray(origins, float)), np.atleast_2d(np.asarray(directions, float)))


def _cast(p, e, tangent, origins, directions):
    rel = p[None, :, :] - origins[:, None, :]
    denom = _cross(directions[:, None, :], e[None, :, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = _cross(rel, e[None, :, :]) / denom
        t = _cross(rel, directions[:, None, :]) / denom
    hit = (t >= 0) & (t < 1) & (s > 0) & np.isfinite(s)
    s = np.where(hit, s, -np.inf)
    best = np.argmax(s, axis=1)
    dist = s[np.arange(len(s)), best]
    tan = tangent[best]
    normal = np.column_stack([tan[:, 1], -tan[:, 0]])
    normal /= np.maximum(np.hypot(*normal.T), 1e-12)[:, None]
    return np.where(np.isfinite(dist), dist, np.nan), normal


class _Problem:
    """What every evaluation of one selection shares: contours, D, the bump."""

    def __init__(self, model, initial, desired, center, palm, px_per_mm, settings):
        self.model, self.settings = model, settings
        self.initial, self.desired = initial, desired
        self.center = np.asarray(center, float)
        self.palm = np.asarray(palm, float)
        self.px_per_mm = px_per_mm
        prof_i = polar_profile(initial, center, settings.step_deg)
        prof_d = polar_profile(desired, center, settings.step_deg)
        self.prof_i, self.prof_d = prof_i, prof_d
        d = prof_i.r - prof_d.r
        self.n = len(d)
        self.r_mean = float(prof_i.r.mean())
        if px_per_mm is None:
            half_deg = settings.spread_deg
        else:
            half_mm = model.contact_width_mm / 2 + settings.spread_mm
            half_deg = np.rad2deg(half_mm * px_per_mm / self.r_mean)
        w = max(half_deg / prof_i.step_deg, 1.0)  # half-width in bins
        j = np.arange(-int(np.floor(w)), int(np.floor(w)) + 1)
        k = 0.5 * (1 + np.cos(np.pi * j / w))
        # KD[i] = sum_j k[j] D[i + j], circularly
        padded = np.concatenate([d[-len(j) // 2 + 1:], d, d[: len(j) // 2]]) if len(j) > 1 else d
        self.kd = np.convolve(padded, k[::-1], mode="valid")[: self.n]
        self.k2 = float(np.sum(k * k))
        self.bump_half_deg = float(half_deg)
        self.graze_cos = np.cos(np.deg2rad(settings.graze_deg))
        self._edges = {"initial": edges(initial), "desired": edges(desired)}
        # points for the binned profiles: every px for the fine bins, every 2 px for the coarse pass's
        # (a 3 deg bin is 2 px wide 40 px from its anchor, nearer than any contact in the fingers' travel)
        self._dense = {"initial": densify(initial, 1.0), "desired": densify(desired, 1.0)}
        self._sparse = {k: resample(v, max(3, int(perimeter(v) / 2.0))) for k, v in
                        (("initial", initial), ("desired", desired))}
        self._profile_cache = {}

    # -- where rays meet the contours ---------------------------------------
    def profiles(self, anchors, n_bins, which):
        """Farthest crossing of each anchor's rays with a contour, binned: (A, n_bins), NaN if none.

        Rows are cached by anchor: the refinement asks for the same pivots again and again.
        """
        cache = self._profile_cache.setdefault((n_bins, which), {})
        keys = [(round(float(x), 6), round(float(y), 6)) for x, y in anchors]
        missing = [i for i, k in enumerate(keys) if k not in cache]
        if missing:
            rows = self._profiles(anchors[missing], n_bins, which)
            for i, row in zip(missing, rows):
                cache[keys[i]] = row
        return np.array([cache[k] for k in keys])

    def _profiles(self, anchors, n_bins, which):
        coarse = 360.0 / n_bins >= 2.0
        pts = self._sparse[which] if coarse else self._dense[which]
        dx = pts[None, :, 0] - anchors[:, None, 0]
        dy = pts[None, :, 1] - anchors[:, None, 1]
        # rays from an anchor off the palm centre (a pivot) only matter in the half-plane facing away from
        # the palm: the others are never any finger's path (F1/F2 point at most 90 deg from their pivot's side)
        out_dir = anchors - self.palm
        norm = np.hypot(out_dir[:, 0], out_dir[:, 1])
        ahead = (dx * out_dir[:, :1] + dy * out_dir[:, 1:]) >= -1e-9 * norm[:, None]
        ahead |= (norm < 1e-9)[:, None]
        rows, cols = np.nonzero(ahead)
        dxs, dys = dx[rows, cols], dy[rows, cols]
        r = np.hypot(dxs, dys)
        k = np.floor(np.arctan2(dys, dxs) * (n_bins / (2 * np.pi)) + 0.5).astype(np.intp) % n_bins
        out = np.full(len(anchors) * n_bins, -1.0)
        np.maximum.at(out, rows * n_bins + k, r)
        out = out.reshape(len(anchors), n_bins)
        # a bin between two hit bins that no point fell in: interpolate (one-bin gaps only)
        prev, nxt = np.roll(out, 1, axis=1), np.roll(out, -1, axis=1)
        gap = (out < 0) & (prev >= 0) & (nxt >= 0)
        out[gap] = 0.5 * (prev[gap] + nxt[gap])
        out[out < 0] = np.nan
        return out

    def cast(self, origins, directions, which):
        """Exact farthest crossing of rays with a contour: distance (R,) and unit normal (R, 2)."""
        return _cast(*self._edges[which], origins, directions)


    # -- the model ----------------------------------------------------------
    def evaluate(self, configs, exact, step_deg=None):
        """The model at `configs`: with exact ray-polygon crossings, or from binned profiles at `step_deg`."""
        model, st = self.model, self.settings
        configs = np.atleast_2d(np.asarray(configs, float))
        rays = model.rays(configs, self.palm, self.px_per_mm)
        q, f = rays.anchor_id.shape
        anchor = rays.anchors[rays.anchor_id]
        direction = _unit(rays.direction_deg)
        if exact:
            o, d = anchor.reshape(-1, 2), direction.reshape(-1, 2)
            s_c, normal = self.cast(o, d, "initial")
            s_t, _ = self.cast(o, d, "desired")
            s_c, s_t = s_c.reshape(q, f), s_t.reshape(q, f)
            cos_inc = np.abs(np.einsum("ij,ij->i", normal, d)).reshape(q, f)
        else:
            step = st.coarse_step_deg if step_deg is None else step_deg
            n_bins = int(round(360.0 / step))
            used, inverse = np.unique(rays.anchor_id, return_inverse=True)
            prof_i = self.profiles(rays.anchors[used], n_bins, "initial")
            prof_d = self.profiles(rays.anchors[used], n_bins, "desired")
            a = inverse.reshape(q, f)
            b = np.round(rays.direction_deg / step).astype(np.intp) % n_bins
            s_c, s_t = prof_i[a, b], prof_d[a, b]
            h = max(1, int(round(2.0 / step)))  # slope over +-2 deg: pixel jaggies make neighbouring bins noisy
            slope = (prof_i[a, (b + h) % n_bins] - prof_i[a, (b - h) % n_bins]) / np.deg2rad(2 * h * step)
            cos_inc = s_c / np.sqrt(s_c**2 + slope**2)
        lo, hi = rays.travel_px[:, 0], rays.travel_px[:, 1]
        with np.errstate(invalid="ignore"):
            reachable = np.isfinite(s_c) & (s_c >= lo) & (s_c <= hi) & (np.nan_to_num(cos_inc) >= self.graze_cos)
        target_s = np.where(np.isfinite(s_t), s_t, lo)
        wanted = s_c - target_s
        push = np.minimum(wanted, s_c - lo)
        over = np.maximum(wanted - push, 0.0)
        cos_inc = np.nan_to_num(cos_inc)
        delta = np.maximum(np.nan_to_num(push), 0.0) * cos_inc
        contact = anchor + np.nan_to_num(s_c)[..., None] * direction
        arm = contact - self.center
        theta = np.rad2deg(np.arctan2(arm[..., 1], arm[..., 0])) % 360.0
        kd = np.interp(theta, self.prof_i.theta_deg, self.kd, period=360.0)
        reduction = ((2 * delta * kd - delta**2 * self.k2) / self.n).sum(axis=1)
        m = delta + st.preload_px
        force = -m[..., None] * direction
        net_force = force.sum(axis=1)
        net_torque = _cross(arm, force).sum(axis=1)
        imbalance = (np.hypot(*net_force.T) + np.abs(net_torque) / self.r_mean) / m.sum(axis=1)
        pushed = np.maximum(np.nan_to_num(push), 0.0).sum(axis=1)
        over_frac = np.where(pushed > 0, over.sum(axis=1) / np.maximum(pushed, 1e-9), over.sum(axis=1) > 0)
        score = reduction * (1 - st.balance_weight * np.minimum(imbalance, 1.0))
        score = score * (1 - st.travel_weight * np.minimum(over_frac, 1.0))
        ok = reachable.all(axis=1)
        score = np.where(ok, score, -np.inf)
        return Evaluation(
            configs=configs, anchor=anchor, direction=direction, s_contact=s_c, s_target=s_t,
            push_px=push, over_px=over, incidence_deg=np.rad2deg(np.arccos(np.clip(cos_inc, 0, 1))),
            reachable=reachable, reduction=reduction, net_force=net_force, net_torque=net_torque,
            imbalance=imbalance, score=score,
        )


def _wrap(configs, bounds, names, periodic):
    out = np.array(configs, float)
    for i, name in enumerate(names):
        lo, hi = bounds[name]
        if name in periodic:
            out[:, i] = (out[:, i] - lo) % 360.0 + lo
        else:
            out[:, i] = np.clip(out[:, i], lo, hi)
    return out


def _circular_diff(a, b, names, periodic):
    diff = np.abs(a - b)
    for k, name in enumerate(names):
        if name in periodic:
            diff[..., k] = np.minimum(diff[..., k] % 360.0, 360.0 - diff[..., k] % 360.0)
    return diff


def _distinct(configs, order, min_sep_deg, names, periodic, limit):
    """Indices (from `order`) of configurations at least `min_sep_deg` apart in some parameter, best first."""
    chosen = []
    remaining = np.asarray(order)
    while len(remaining) and len(chosen) < limit:
        i = remaining[0]
        chosen.append(int(i))
        near = np.all(_circular_diff(configs[remaining], configs[i], names, periodic) < min_sep_deg, axis=1)
        remaining = remaining[~near]
    return chosen


def _refine(problem, starts, bounds):
    """Coordinate descent on the fine grid from each of `starts` at once: (configs, scores)."""
    st, model = problem.settings, problem.model
    names, periodic = model.config_names, model.periodic
    best = np.array(starts, float)
    best_score = problem.evaluate(best, exact=False, step_deg=st.step_deg).score
    offsets = np.arange(-4, 5) * st.step_deg
    m = len(offsets)
    for _ in range(4):
        improved = False
        for k in range(len(names)):
            trial = np.repeat(best, m, axis=0)
            trial[:, k] += np.tile(offsets, len(best))
            trial = _wrap(trial, bounds, names, periodic)
            scores = problem.evaluate(trial, exact=False, step_deg=st.step_deg).score.reshape(len(best), m)
            i = np.argmax(scores, axis=1)
            top = scores[np.arange(len(best)), i]
            better = top > best_score + 1e-12
            if better.any():
                improved = True
                best[better] = trial.reshape(len(best), m, -1)[better, i[better]]
                best_score[better] = top[better]
        if not improved:
            break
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
    problem = _Problem(model, initial, desired, center, palm, px_per_mm, settings)
    bounds = model.config_bounds(settings.min_spread_deg)
    grid = model.config_grid(settings.coarse_step_deg, settings.min_spread_deg)
    coarse = problem.evaluate(grid, exact=False)
    finite = np.isfinite(coarse.score)
    names, periodic = model.config_names, model.periodic
    if not finite.any():
        raise NoValidGrasp(
            f"no valid grasp: no configuration of the {model.name} hand reaches the object with every finger "
            "(the object is too large or too small for the fingers' travel, or every path grazes it)",
            "unreachable",
        )
    order = np.argsort(-coarse.score, kind="stable")
    order = order[finite[order]][: 50 * settings.max_grasps]  # enough to find max_grasps distinct optima
    sep = 3 * settings.coarse_step_deg
    starts = _distinct(grid, order, sep, names, periodic, max(settings.candidates, settings.max_grasps))
    refined, _ = _refine(problem, grid[starts[: settings.candidates]], bounds)
    # the ranking: refined optima, then further distinct coarse optima, duplicates dropped
    configs = np.vstack([refined, grid[starts[settings.candidates:]]])
    final = problem.evaluate(configs, exact=True)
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
    problem = _Problem(model, initial, desired, center, palm, px_per_mm, settings)
    return problem.evaluate(np.asarray(config, float)[None], exact=True), problem
