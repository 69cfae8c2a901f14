"""The Barrett BH-262 hand (section III-B of the paper).

Finger F3 is fixed; F1 and F2 turn about the palm together, symmetrically
about F3. Seen from above along the palm normal, a grasp is three finger
angles ``theta_c`` (F3), ``theta_c - phi`` (F1) and ``theta_c + phi`` (F2),
in the project's angle convention (:mod:`shapegrasp.contours`: image
angles, clockwise on the screen). So on the screen, which looks at the hand
from the finger side, F1 is counter-clockwise of F3 and F2 clockwise:
Barrett's labels (:mod:`shapegrasp.kinematics.bh8`), the same as the BH8-262's
motors 1 and 2. The hand's spread joint sets ``phi = 180 - spread``: spread
0 puts F1 and F2 side by side opposite F3, spread 180 folds them next to F3.

Validity (Algorithm 1, settled)
-------------------------------
A triplet of candidate angles is a valid grasp with centre ``theta_c`` when
the other two angles lie on *opposite* sides of ``theta_c`` and their
circular distances ``phi_a`` (to the angle on the ``+`` side, F2) and
``phi_b`` (F1) satisfy ``|phi_a - phi_b| < tolerance_deg``. The paper's
Algorithm 1 compares the distances only; it also accepts two angles on the
same side of the centre, which the hand cannot reach, so those are
discarded ("also discard what the hand cannot reach"). A triplet close to
equilateral may be valid with more than one centre; each is a separate
grasp (a different finger becomes F3). ``phi`` is the distance to the F2
angle (the ``+`` side), so F2 lands exactly on its peak and F1 takes the
tolerance. Grasps
with ``phi < min_spread_deg`` are discarded (the paper's stability rule,
90 deg by default). :func:`algorithm1` keeps the paper's literal test for
reference.

Search
------
Enumerating all 3-combinations costs ``O(P^3)``. Instead, for each centre
and each F2 peak on its ``+`` side (``O(P^2)`` pairs, generated only within
the allowed ``phi`` range), the F1 peaks in the mirrored tolerance window
are counted with a prefix sum over the angle grid, and the best one is
found with a sparse-table range maximum. Only the pairs that can contain
the best ``max_grasps`` grasps are expanded in full.

Configuration space (``method="reach"``)
----------------------------------------
A configuration is ``(yaw_deg, spread_deg)``: F3's direction from the palm
centre (image angle) and the spread joint. :meth:`BarrettHand.rays` gives
each finger's real top-view path from :mod:`shapegrasp.kinematics.bh8`,
which holds the hand's geometry.
"""

import math

import numpy as np

from .. import kernels
from ..errors import InvalidInput
from ..kinematics import bh8
from . import register
from .base import FingerRays, GraspSet, HandModel, Pad

__all__ = ["BarrettHand", "algorithm1"]


def _circular_distance(a, b):
    d = abs(a - b) % 360.0
    return 360.0 - d if d > 180.0 else d


def algorithm1(theta1, theta2, theta3, tolerance_deg):
    """The paper's Algorithm 1, literally (typos fixed).

    Returns ``(theta_c, phi)`` for the first centre whose two internal
    angles agree within `tolerance_deg`, else ``None``. Kept for reference:
    it depends on the argument order and accepts grasps the hand cannot
    reach (see the module docstring); selection uses
    :meth:`BarrettHand.check` and :meth:`BarrettHand.find_grasps`.

    Examples
    --------
    >>> algorithm1(0.0, 120.0, 240.0, 2.0)
    (0.0, 120.0)
    >>> algorithm1(0.0, 100.0, 101.0, 2.0)  # both others on one side: not reachable
    (0.0, 100.0)
    """
    t = (theta1, theta2, theta3)
    phi = {(i, j): _circular_distance(t[i], t[j]) for i in range(3) for j in range(i + 1, 3)}
    if abs(phi[0, 1] - phi[0, 2]) < tolerance_deg:
        return theta1, phi[0, 1]
    if abs(phi[0, 1] - phi[1, 2]) < tolerance_deg:
        return theta2, phi[0, 1]
    if abs(phi[1, 2] - phi[0, 2]) < tolerance_deg:
        return theta3, phi[1, 2]
    return None


def _number(value):
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return float("nan")


def _check_options(tolerance_deg, min_spread_deg):
    tol = _number(tolerance_deg)
    if not math.isfinite(tol) or not 0.0 < tol <= 180.0:
        raise InvalidInput(f"tolerance_deg must be a number of degrees in (0, 180], got {tolerance_deg!r}")
    spread = _number(min_spread_deg)
    if not math.isfinite(spread) or not 0.0 <= spread < 180.0:
        raise InvalidInput(f"min_spread_deg must be in [0, 180) degrees, got {min_spread_deg!r}")
    return tol, spread


def _check_peaks(peak_bins, peak_delta_r, n_bins):
    """The peaks as arrays, checked: increasing distinct bins in ``[0, n_bins)``, one finite value each."""
    if isinstance(n_bins, (bool, np.bool_)) or not isinstance(n_bins, (int, np.integer)) or n_bins < 3:
        raise InvalidInput(f"n_bins must be an integer of at least 3, got {n_bins!r}")
    try:
        p = np.asarray(peak_bins, dtype=np.intp)
        v = np.asarray(peak_delta_r, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput("peak_bins must be integers and peak_delta_r numbers") from None
    if p.ndim != 1 or v.shape != p.shape:
        raise InvalidInput(f"peak_bins and peak_delta_r must be 1-D and of one length, got {p.shape} and {v.shape}")
    bad = kernels.peaks_check(p.astype(np.int64, copy=False), v, int(n_bins))
    if bad == 1:
        raise InvalidInput(f"peak_bins must be increasing distinct bins in [0, {int(n_bins)})")
    if bad == 2:
        raise InvalidInput("peak_delta_r must be finite numbers")
    return p, v, int(n_bins)


def _ranges(starts, counts):
    """Concatenated ``arange(s, s + c)`` for each start and count."""
    total = int(counts.sum())
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.repeat(starts, counts) + offsets


def _no_grasps():
    return GraspSet(
        finger_bins=np.zeros((0, 3), np.intp),
        peak_index=np.zeros((0, 3), np.intp),
        params={"theta_c_deg": np.zeros(0), "phi_deg": np.zeros(0)},
        total_delta_r=np.zeros(0),
        count=0,
    )


SMALL_PEAKS = 24  # up to this many peaks, every ordered triplet is checked at once (faster than the search's set-up)


def _find_few(p, v, n, dmax, o_min, o_max, max_grasps):
    """:meth:`BarrettHand.find_grasps` for a few peaks: the same grasps, in the same order, by brute force
    (a compiled loop over every ordered triplet, sorted as the search sorts)."""
    bins, index, o, total, count = kernels.few_grasps(p.astype(np.int64, copy=False), v, n, dmax, o_min, o_max,
                                                      max_grasps)
    if not count:
        return _no_grasps()
    step = 360.0 / n
    return GraspSet(  # columns in finger_names order: F1 (- side), F2 (+ side), F3
        finger_bins=bins,
        peak_index=index,
        params={"theta_c_deg": bins[:, 2] * step, "phi_deg": o * step},
        total_delta_r=total,
        count=count,
    )


def _unique(keys):
    """``np.unique(keys, return_inverse=True)`` for int keys, without its overhead (a stable sort and a scan)."""
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]
    new = np.empty(len(keys), bool)
    new[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=new[1:])
    inverse = np.empty(len(keys), np.intp)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


@register("barrett")
class BarrettHand(HandModel):
    """Barrett BH-262: F3 fixed, F1 at ``theta_c - phi`` and F2 at ``theta_c + phi`` (image angles)."""

    finger_names = ("F1", "F2", "F3")

    def check(self, angles_deg, tolerance_deg, min_spread_deg=0.0):
        """Every way a triplet of angles is a valid grasp.

        Symmetric in the order of `angles_deg`.

        Parameters
        ----------
        angles_deg : sequence of 3 float
        tolerance_deg, min_spread_deg : float

        Returns
        -------
        list of (theta_c_deg, phi_deg)
            Sorted; empty when the triplet is not valid.

        Examples
        --------
        >>> BarrettHand().check([10.0, 130.0, 249.0], 2.0)
        [(10.0, 120.0), (130.0, 119.0)]
        """
        tol, min_spread = _check_options(tolerance_deg, min_spread_deg)
        found = []
        a = [float(x) % 360.0 for x in angles_deg]
        for i in range(3):
            others = [a[j] for j in range(3) if j != i]
            signed = [(o - a[i] + 180.0) % 360.0 - 180.0 for o in others]
            if signed[0] * signed[1] >= 0 or 180.0 in [abs(s) for s in signed]:
                continue  # same side, or one of them opposite: F1 and F2 would coincide
            plus = max(signed)
            minus = -min(signed)
            if abs(plus - minus) < tol and plus >= min_spread:
                found.append((a[i], plus))
        return sorted(found)

    def find_grasps(self, peak_bins, peak_delta_r, n_bins, *, tolerance_deg, min_spread_deg, max_grasps=100):
        tol, min_spread = _check_options(tolerance_deg, min_spread_deg)
        p, v, n = _check_peaks(peak_bins, peak_delta_r, n_bins)
        if isinstance(max_grasps, (bool, np.bool_)) or not isinstance(max_grasps, (int, np.integer)) or max_grasps < 1:
            raise InvalidInput(f"max_grasps must be a positive integer, got {max_grasps!r}")
        max_grasps = int(min(max_grasps, 2**62))
        step = 360.0 / n
        npk = len(p)
        dmax = math.ceil(tol / step - 1e-9) - 1  # largest |phi_a - phi_b| in bins
        o_max = (n - 1) // 2  # phi < 180
        o_min = max(math.ceil(min_spread / step - 1e-9), 1)
        if npk < 3 or o_min > o_max:
            return _no_grasps()
        if npk <= SMALL_PEAKS:
            return _find_few(p, v, n, dmax, o_min, o_max, max_grasps)

        # (centre, plus) pairs: the + side finger (F2) at offset o in [o_min, o_max].
        p2 = np.concatenate([p, p + n])
        lo = np.searchsorted(p2, p + o_min, "left")
        hi = np.searchsorted(p2, p + o_max, "right")
        centre = np.repeat(np.arange(npk), hi - lo)
        f1 = _ranges(lo, hi - lo)
        o = p2[f1] - p[centre]
        f1 %= npk

        # The - side finger's (F1) window: offsets -o' with o' in [o - dmax, o + dmax] and 0 < o' <= o_max,
        # i.e. bins s..e of the doubled grid.
        o_lo = np.maximum(o - dmax, 1)
        o_hi = np.minimum(o + dmax, o_max)
        s = p[centre] + n - o_hi
        e = p[centre] + n - o_lo
        occ = np.zeros(2 * n, np.intp)
        occ[p] = 1
        occ[p + n] = 1
        cum = np.concatenate([[0], np.cumsum(occ)])
        n_f2 = np.where(e >= s, cum[np.maximum(e + 1, s)] - cum[s], 0)
        count = int(n_f2.sum())
        if count == 0:
            return _no_grasps()
        keep = n_f2 > 0
        centre, f1, o, s, e = centre[keep], f1[keep], o[keep], s[keep], e[keep]

        # Best - side (F1) peak in each window: sparse-table range maximum over the grid.
        val = np.full(2 * n, -np.inf)
        val[p] = v
        val[p + n] = v
        table = [val]
        width = 1
        while 2 * width <= 2 * dmax + 1:
            prev = table[-1]
            table.append(np.maximum(prev[:-width], prev[width:]))
            width *= 2
        length = e - s + 1
        level = np.floor(np.log2(length)).astype(np.intp)
        best_f2 = np.empty(len(s))
        for lev in range(len(table)):
            sel = level == lev
            tab = table[lev]
            best_f2[sel] = np.maximum(tab[s[sel]], tab[e[sel] - (1 << lev) + 1])
        pair_best = v[centre] + v[f1] + best_f2

        # Expand only the pairs that can hold the best max_grasps grasps.
        if len(pair_best) > max_grasps:
            threshold = np.partition(pair_best, len(pair_best) - max_grasps)[len(pair_best) - max_grasps]
            top = pair_best >= threshold
            centre, f1, o, s, e = centre[top], f1[top], o[top], s[top], e[top]
        length = e - s + 1
        bins = _ranges(s, length)
        owner = np.repeat(np.arange(len(s)), length)
        hit = occ[bins] > 0
        bins, owner = bins[hit], owner[hit]
        c_idx, f1_idx, off = centre[owner], f1[owner], o[owner]
        pid = np.full(2 * n, -1, np.intp)
        pid[p] = np.arange(npk)
        pid[p + n] = np.arange(npk)
        f2_idx = pid[bins]
        total = v[c_idx] + v[f1_idx] + v[f2_idx]
        order = np.lexsort((p[f2_idx], p[f1_idx], p[c_idx], -total))[:max_grasps]
        c_idx, f1_idx, f2_idx, off, total = c_idx[order], f1_idx[order], f2_idx[order], off[order], total[order]
        theta_c = p[c_idx]
        # f1_idx is the + side's peak (F2), f2_idx the - side's (F1); columns in finger_names order.
        finger_bins = np.column_stack([(theta_c - off) % n, (theta_c + off) % n, theta_c])
        return GraspSet(
            finger_bins=finger_bins,
            peak_index=np.column_stack([f2_idx, f1_idx, c_idx]),
            params={"theta_c_deg": theta_c * step, "phi_deg": off * step},
            total_delta_r=total,
            count=count,
        )

    # -- configuration space (method="reach") -------------------------------
    config_names = ("yaw_deg", "spread_deg")
    periodic = ("yaw_deg",)
    contact_width_mm = 1e3 * bh8.TIP_RADIUS  # (mm) the dent model's patch (docs/bh262_kinematics.md: the selection model)
    # the distal link's rounded end, at the height where it meets a vertical side: a capsule of radius D3 across the
    # 23 mm pad (bh262.xml), 2 mm of flat middle each side of the line
    pad = Pad(flat_half=1e3 * bh8.PAD_FLAT_HALF, radius=1e3 * bh8.D3)

    def config_bounds(self, min_spread_deg=0.0):
        """``yaw_deg`` in [-180, 180), ``spread_deg`` in [0, 180 - min_spread_deg]."""
        _check_options(1.0, min_spread_deg)
        return {"yaw_deg": (-180.0, 180.0), "spread_deg": (0.0, 180.0 - float(min_spread_deg))}

    def config_grid(self, step_deg, min_spread_deg=0.0):
        yaw = np.arange(0.0, 360.0, step_deg)
        hi = 180.0 - float(min_spread_deg)
        spread = np.arange(0.0, hi + 1e-9, step_deg)
        if hi - spread[-1] > 1e-9:
            spread = np.append(spread, hi)
        y, s = np.meshgrid(yaw, spread, indexing="ij")
        return np.column_stack([y.ravel(), s.ravel()])

    def rays(self, configs, palm_px, px_per_mm):
        """F3 on the ray through the palm centre at ``yaw``; F1 on the ray from
        its spread pivot at ``yaw - phi`` and F2 at ``yaw + phi`` (image
        angles), the pivots ``PIVOT_OFFSET`` from the palm centre at
        ``yaw - 90`` (F1) and ``yaw + 90`` deg (F2).

        In the image F1 is at ``yaw - phi``, counter-clockwise of F3 on the
        screen (Barrett's F1: counter-clockwise seen from the finger side).
        """
        configs = np.atleast_2d(np.asarray(configs, float))
        yaw = configs[:, 0]
        phi = 180.0 - configs[:, 1]
        palm = np.asarray(palm_px, float)
        if px_per_mm is None:
            rho, travel = 0.0, np.tile([0.0, np.inf], (3, 1))
        else:
            rho = 1e3 * bh8.PIVOT_OFFSET * px_per_mm
            travel = np.tile(np.multiply(bh8.TRAVEL, 1e3 * px_per_mm), (3, 1))
        pivot_deg = np.concatenate([yaw - 90.0, yaw + 90.0]) % 360.0  # F1's, F2's
        if rho > 0:
            keys, inverse = _unique(np.rint(pivot_deg * 1e6).astype(np.int64))  # pivots equal to 1e-6 deg
            t = np.deg2rad(keys * 1e-6)
            anchors = np.vstack([palm, palm + rho * np.column_stack([np.cos(t), np.sin(t)])])
            ids = inverse.reshape(2, -1) + 1
        else:
            anchors = palm[None, :]
            ids = np.zeros((2, len(yaw)), np.intp)
        anchor_id = np.column_stack([ids[0], ids[1], np.zeros(len(yaw), np.intp)])
        direction = np.column_stack([yaw - phi, yaw + phi, yaw]) % 360.0
        return FingerRays(anchors=anchors, anchor_id=anchor_id, direction_deg=direction, travel_px=travel)

    def config_commands(self, config):
        return self.commands({"theta_c_deg": config["yaw_deg"], "phi_deg": 180.0 - config["spread_deg"]})

    def commands(self, params):
        """Spread and alignment for one grasp.

        Returns
        -------
        dict
            ``spread_deg``: the spread joint, ``180 - phi``.
            ``rotation_deg``: how far to turn the hand about the palm normal,
            from the pose where F3 points along image ``+x``, in the
            project's angle convention (positive is clockwise on screen),
            wrapped to ``(-180, 180]``.
        """
        theta_c = float(params["theta_c_deg"])
        phi = float(params["phi_deg"])
        rotation = 180.0 - (180.0 - theta_c) % 360.0  # in (-180, 180]
        return {"spread_deg": 180.0 - phi, "rotation_deg": rotation + 0.0}
