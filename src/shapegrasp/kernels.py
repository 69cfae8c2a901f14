"""Compiled loops of the selection (numba): binning, ray casting and scoring.

Each kernel does in one pass what a chain of numpy calls did with an array
for every step: the selection's inner loops are many short passes over a few
thousand rays or points, where numpy's per-call overhead, not arithmetic, is
the cost. The kernels are plain loops over arrays (no Python objects), each
the literal form of the numpy it replaces; their callers
(:mod:`shapegrasp.polar`, :mod:`shapegrasp.reach`) keep the documentation
of the model. Compiled once per machine (``cache=True`` keeps the machine
code beside this file, or in numba's cache folder if that is read-only).

Angles come from a polynomial ``atan2`` (:func:`phase_deg`, within 2e-5
deg, 4x faster than libm's). The reach search's binned passes use it as it
is (they only choose where to look); the polar profiles (:func:`polar_bins`)
ask libm's ``atan2`` for the points within twice that error of a bin's edge,
so their bins are exactly :func:`numpy.arctan2`'s.

The first call after an install compiles every kernel (15-20 s on a 2-core
machine); later processes load the cached code (about 0.5 s).
"""

import math

import numba
import numpy as np

__all__ = [
    "phase_deg", "polar_bins", "densify", "anchor_profiles", "window_profiles", "binned_scores", "shifted_scores",
    "cast", "touch_lateral", "exact_model", "stacked_edges", "distinct", "few_grasps", "find_peaks",
    "contour_check", "polygon_area", "point_in_polygon", "peaks_check", "cached",
]

def cached():
    """Whether numba has cached these kernels (its index files, beside this module or in ``NUMBA_CACHE_DIR``):
    False after a fresh install, when the first call will compile them. A hint only: a stale cache is
    recompiled all the same, and where the package folder cannot be written (numba then caches in the user's
    cache folder) it says True."""
    import os
    from pathlib import Path

    here = Path(__file__).parent
    if os.environ.get("NUMBA_CACHE_DIR"):
        return any(Path(os.environ["NUMBA_CACHE_DIR"]).rglob("kernels.*.nbi"))
    if not os.access(here, os.W_OK):
        return True
    return any((here / "__pycache__").glob("kernels.*.nbi"))


_jit = numba.njit(cache=True, nogil=True, error_model="numpy")  # numpy's division: x / 0 is inf or NaN
# helpers called per point or ray: inlined into their callers (a call passing arrays costs their reference counts)
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")

_DEG = 180.0 / math.pi
_MAX_EDGE_POINTS = 2.0**40  # an edge's points are capped here, so a sum over < 2^23 edges cannot overflow int64


# atan(a) on [0, 1] as a * P(a^2), least squares on 20,001 Chebyshev nodes: within 1.6e-5 deg (2.7e-7 rad)
_ATAN = (0.9999966346192142, -0.33318302605675815, 0.19813210704816367, -0.13247511695098874,
         0.07981099678077024, -0.03372575308308169, 0.006842562354743495)


@_jit
def phase_deg(x, y):
    """``atan2(y, x)`` in degrees in [0, 360), within 2e-5 deg (a polynomial: 4x faster than libm's)."""
    ax, ay = abs(x), abs(y)
    big, small = (ax, ay) if ax >= ay else (ay, ax)
    if big == 0.0:
        return 0.0
    a = small / big
    s = a * a
    c = _ATAN
    t = a * (c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * (c[5] + s * c[6]))))))
    if ay > ax:
        t = 0.5 * math.pi - t
    if x < 0.0:
        t = math.pi - t
    if y < 0.0:
        t = 2.0 * math.pi - t
    return t * _DEG


@_jit
def _drop(lateral, flat_half, radius):
    """A pad's drop behind its face at `lateral` (:meth:`shapegrasp.hands.base.Pad.drop`)."""
    e = abs(lateral) - flat_half
    if e < 0.0:
        e = 0.0
    if e > radius:
        return math.inf
    return radius - math.sqrt(radius * radius - e * e)


@_jit
def _roots(out):
    """Square roots of the binned squared radii, in place; -1 (no point) stays -1. The farthest point is
    found on ``r^2`` (one root a bin, not a point: the same maximum, as the root is monotonic)."""
    flat = out.reshape(-1)
    for i in range(len(flat)):
        if flat[i] >= 0.0:
            flat[i] = math.sqrt(flat[i])
    return out


# -- polar profiles (shapegrasp.polar) ---------------------------------------
@_jit
def _edge_count(dx, dy, rx, ry, n, densify_px):
    """Points an edge is cut into: at most `densify_px` apart or a bin's width at its nearer end."""
    ex, ey = rx - dx, ry - dy
    sq = ex * ex + ey * ey
    if not sq > densify_px * densify_px:  # short (most edges of a pixel contour): no roots needed
        return 1
    limit = math.sqrt(min(dx * dx + dy * dy, rx * rx + ry * ry)) * (2.0 * math.pi / n)
    if limit < densify_px:
        limit = densify_px
    if not (sq > limit * limit and math.isfinite(sq)):  # (a non-finite edge is the caller's to reject)
        return 1
    return max(1, int(min(math.ceil(math.sqrt(sq) / limit), _MAX_EDGE_POINTS)))


@_jit
def polar_bins(xy, starts, x0, y0, n, densify_px, max_points):
    """Farthest point of each polygon in each of `n` angle bins about ``(x0, y0)``: ``(K, n)``, empty bins
    interpolated; and how many points were binned (the count stops, and the bins are not all filled, once
    it is over `max_points`: the caller refuses such a contour).

    `xy` holds the polygons' vertices one after another (polygon ``c`` is ``starts[c]:starts[c + 1]``). Each
    edge is cut into equal parts (:func:`_edge_count`, none with ``densify_px = 0``); bin ``k`` holds the
    angles ``[k - 1/2, k + 1/2) * 360 / n``.
    """
    k_out = len(starts) - 1
    out = np.full((k_out, n), -1.0)
    total = 0
    scale = n / (2.0 * math.pi)
    margin = 5e-5 * n / 360.0  # (bins) twice the polynomial's error: nearer a bin's edge, libm decides
    for c in range(k_out):
        a, b = starts[c], starts[c + 1]
        for i in range(a, b):
            j = i + 1 if i + 1 < b else a
            px0, py0 = xy[i, 0] - x0, xy[i, 1] - y0
            qx, qy = xy[j, 0] - x0, xy[j, 1] - y0
            ex, ey = qx - px0, qy - py0
            m = _edge_count(px0, py0, qx, qy, n, densify_px) if densify_px > 0 else 1
            total += m
            if total > max_points:  # (the caller refuses the contour: the bins are not needed)
                return out, total
            for t in range(m):
                if m == 1:  # (most edges: no division)
                    px, py = px0, py0
                else:
                    f = t / m
                    px, py = px0 + ex * f, py0 + ey * f
                pos = phase_deg(px, py) * (n / 360.0) + 0.5
                k = int(pos)
                if not abs(pos - k - 0.5) <= 0.5 - margin:  # (NaN too: the modulo keeps k a bin)
                    k = int(math.floor(math.atan2(py, px) * scale + 0.5)) % n
                elif k >= n:  # (phase_deg < 360, so pos < n + 1/2: no division needed)
                    k -= n
                r2 = px * px + py * py
                if r2 > out[c, k]:
                    out[c, k] = r2
    _roots(out)
    for c in range(k_out):  # empty bins: linear in the bin index between the filled ones, circularly
        row = out[c]
        first = -1
        for k in range(n):
            if row[k] >= 0.0:
                first = k
                break
        if first < 0:
            continue
        prev = first
        for step in range(1, n + 1):
            k = first + step
            if k >= n:  # (circularly, without a division)
                k -= n
            if row[k] < 0.0:
                continue
            gap = k - prev if k > prev else k - prev + n
            for t in range(1, gap):
                at = prev + t
                row[at if at < n else at - n] = row[prev] + (row[k] - row[prev]) * t / gap
            prev = k
    return out, total


@_jit
def densify(xy, starts, densify_px, max_points):
    """Polygons (stored one after another) with every edge longer than `densify_px` cut into
    ``ceil(length / densify_px)`` equal parts: the points ``(M, 2)``, polygon after polygon, and where each
    polygon's points start ``(K + 1,)``; no points (only the starts) if there would be more than `max_points`."""
    k_n = len(starts) - 1
    counts = np.empty(len(xy), np.int64)
    out_starts = np.zeros(k_n + 1, np.int64)
    for c in range(k_n):
        a, b = starts[c], starts[c + 1]
        total = 0
        for i in range(a, b):
            j = i + 1 if i + 1 < b else a
            sq = (xy[j, 0] - xy[i, 0]) ** 2 + (xy[j, 1] - xy[i, 1]) ** 2
            long = sq > densify_px * densify_px and math.isfinite(sq)
            counts[i] = max(1, int(min(math.ceil(math.sqrt(sq) / densify_px), _MAX_EDGE_POINTS))) if long else 1
            total += counts[i]
        out_starts[c + 1] = out_starts[c] + total
    if out_starts[k_n] > max_points:
        return np.empty((0, 2)), out_starts
    out = np.empty((out_starts[k_n], 2))
    at = 0
    for c in range(k_n):
        a, b = starts[c], starts[c + 1]
        for i in range(a, b):
            j = i + 1 if i + 1 < b else a
            ex, ey = xy[j, 0] - xy[i, 0], xy[j, 1] - xy[i, 1]
            m = counts[i]
            for t in range(m):
                out[at, 0] = xy[i, 0] + ex * (t / m)
                out[at, 1] = xy[i, 1] + ey * (t / m)
                at += 1
    return out, out_starts


# -- binned profiles of the reach search (shapegrasp.reach) -----------------
@_jit
def anchor_profiles(px, py, nth, first, count, anchors, n_bins):
    """Each anchor's farthest point of each contour per angle bin, among the points ahead of it.

    `px`, `py` (points relative to the palm centre, stored twice over), `nth` (each point's contour, 0 or
    1); anchor ``a`` (relative to the palm centre) looks at points ``first[a]:first[a] + count[a]`` and
    keeps those with ``(p - a) . a >= 0``. Returns ``(2, A, n_bins)``: a bin no point fell in between two
    that have points is their mean, other empty bins are NaN.
    """
    n_a = len(first)
    out = np.full((2, n_a, n_bins), -1.0)
    for a in range(n_a):
        ax, ay = anchors[a, 0], anchors[a, 1]
        limit = -1e-9 * math.sqrt(ax * ax + ay * ay)
        for j in range(first[a], first[a] + count[a]):
            dx, dy = px[j] - ax, py[j] - ay
            if dx * ax + dy * ay < limit:
                continue
            k = int(phase_deg(dx, dy) * (n_bins / 360.0) + 0.5) % n_bins  # (a bin whatever the point)
            r2 = dx * dx + dy * dy
            c = nth[j]
            if r2 > out[c, a, k]:
                out[c, a, k] = r2
    _roots(out)
    for c in range(2):  # a bin between two hit bins that no point fell in: their mean (circularly); else NaN
        for a in range(n_a):
            row = out[c, a]
            for k in range(n_bins):
                if row[k] < 0.0:
                    before, after = row[k - 1], row[(k + 1) % n_bins]
                    row[k] = 0.5 * (before + after) if before >= 0.0 and after >= 0.0 else -2.0
            for k in range(n_bins):
                if row[k] < 0.0:
                    row[k] = math.nan
    return out


@_jit
def window_profiles(px, py, nth, refs, first, n_bins, width, max_gap):
    """Farthest point of each contour per bin in windows of `width` bins from reference anchors.

    Window ``g`` starts at bin ``first[g]`` (of `n_bins` round the circle) and sees every point ahead of
    ``refs[g]`` (relative to the palm centre, as `px`, `py`). Returns ``(2, G, width)``: runs of at most
    `max_gap` empty bins between two filled ones are interpolated, other empty bins are NaN.
    """
    n_g = len(refs)
    out = np.full((2, n_g, width), -1.0)
    for g in range(n_g):
        ax, ay = refs[g, 0], refs[g, 1]
        limit = -1e-9 * math.sqrt(ax * ax + ay * ay)
        f0 = first[g] % n_bins
        for j in range(len(px)):
            dx, dy = px[j] - ax, py[j] - ay
            if dx * ax + dy * ay < limit:
                continue
            k = int(phase_deg(dx, dy) * (n_bins / 360.0) + 0.5) - f0
            k %= n_bins
            if k >= width:
                continue
            r2 = dx * dx + dy * dy
            c = nth[j]
            if r2 > out[c, g, k]:
                out[c, g, k] = r2
    _roots(out)
    for c in range(2):  # runs of at most max_gap empty bins between two hit bins: linear; the rest NaN
        for g in range(n_g):
            row = out[c, g]
            prev = -1
            for k in range(width):
                if row[k] < 0.0:
                    continue
                if prev >= 0 and 1 < k - prev <= max_gap + 1:
                    for t in range(prev + 1, k):
                        row[t] = row[prev] + (row[k] - row[prev]) * (t - prev) / (k - prev)
                prev = k
            for k in range(width):
                if row[k] < 0.0:
                    row[k] = math.nan
    return out


# -- scores ------------------------------------------------------------------
@_inline
def _kd_at(table, n, theta):
    """`table` (``n + 2`` long) at `theta` in [0, 360] deg, linear between its bins; NaN for a NaN angle."""
    if not 0.0 <= theta <= 360.0:  # (numba does not check bounds: a bad angle must not index)
        return math.nan
    x = theta * (n / 360.0)
    i = int(math.floor(x))
    w = x - i
    return table[i] * (1.0 - w) + table[i + 1] * w


@_inline
def _score_one(s_c, s_t, cos_inc, sin_inc, ux, uy, anc, travel, p, face):
    """One configuration's score from its fingers' crossings ``s_c``, ``s_t`` along their rays and incidence
    (``cos_inc``, signed ``sin_inc``), their directions ``(ux, uy)`` and anchors (``anc``: x, y of each);
    -inf if a finger cannot reach (see ``reach._Problem._score``). Overwrites the inputs; `face` is scratch."""
    (cx, cy, r_mean, graze_cos, n, k2, preload, balance_w, travel_w, has_pad, flat_half, radius,
     kd_ext, d_ext) = p
    f_n = len(s_c)
    for f in range(f_n):  # each finger's touch, and whether it can reach: -inf as soon as one cannot
        s, ci, lateral = s_c[f], cos_inc[f], 0.0
        face[f] = s
        if has_pad:  # the pad's touch on a circle of the mean radius (Pad.touch_on_circle)
            si = sin_inc[f]
            a = abs(si) * r_mean
            sin_b = min(max((a - flat_half) / (r_mean + radius), 0.0), 1.0)
            sign = 1.0 if si > 0 else (-1.0 if si < 0 else 0.0)
            lateral = sign * (a - r_mean * sin_b)
            along = max(r_mean * (math.sqrt(1.0 - sin_b * sin_b) - math.sqrt(max(1.0 - si * si, 0.0))), 0.0)
            ci = math.sqrt(1.0 - sin_b * sin_b)
            face[f] = s + along - _drop(lateral, flat_half, radius)
            s += along
        if not (face[f] >= travel[f, 0] and face[f] <= travel[f, 1] and ci >= graze_cos):
            return -math.inf
        s_c[f], cos_inc[f], sin_inc[f] = s, ci, lateral  # sin_inc holds the touch's lateral offset from here
    reduction = nfx = nfy = torque = total = pushed = over = 0.0
    for f in range(f_n):
        s, ci, lateral, x, y = s_c[f], cos_inc[f], sin_inc[f], ux[f], uy[f]
        lo = travel[f, 0]
        wanted = s - (s_t[f] if math.isfinite(s_t[f]) else lo)
        ax = anc[2 * f] + s * x - cx - lateral * y  # the touch's arm about the centre
        ay = anc[2 * f + 1] + s * y - cy + lateral * x
        theta = phase_deg(ax, ay)
        if has_pad:  # the push is D where the pad touches, along the finger
            wanted = _kd_at(d_ext, n, theta) / max(ci, 0.5)
        push = min(wanted, face[f] - lo)
        if wanted - push > 0.0:
            over += wanted - push
        push = max(push, 0.0)
        pushed += push
        delta = push * ci
        kd = _kd_at(kd_ext, n, theta)
        reduction += (2.0 * delta * kd - delta * delta * k2) / n
        m = delta + preload
        fx, fy = -m * x, -m * y
        nfx += fx
        nfy += fy
        torque += ax * fy - ay * fx
        total += m
    imbalance = (math.sqrt(nfx * nfx + nfy * nfy) + abs(torque) / r_mean) / total
    if pushed > 0:
        over_frac = over / max(pushed, 1e-9)
    else:
        over_frac = 1.0 if over > 0 else 0.0
    return reduction * (1.0 - balance_w * min(imbalance, 1.0)) * (1.0 - travel_w * min(over_frac, 1.0))


@_inline
def _finger_buffers(f_n):
    """Scratch for :func:`_score_one`: crossings, incidence, directions, anchors and faces of one configuration."""
    return (np.empty(f_n), np.empty(f_n), np.empty(f_n), np.empty(f_n), np.empty(f_n), np.empty(f_n),
            np.empty(2 * f_n), np.empty(f_n))


@_inline
def _finger_ray(dir_deg, anchor_id, anchors, q, f, ux, uy, anc):
    """Finger `f` of configuration `q`: its direction's unit vector into ``ux``, ``uy`` and its anchor into
    ``anc``."""
    t = dir_deg[q, f] / _DEG
    ux[f], uy[f] = math.cos(t), math.sin(t)
    a = anchor_id[q, f]
    anc[2 * f], anc[2 * f + 1] = anchors[a, 0], anchors[a, 1]


@_jit
def binned_scores(prof_i, prof_d, row, col, h, step_deg, wrap, dir_deg, anchor_id, anchors, travel, p):
    """Scores of `Q` configurations whose finger ``f`` crosses the contours at ``prof[row[q, f], col[q, f]]``
    (rows of ``(R, W)`` profiles, NaN where none; `wrap`: the columns go round the circle), with the
    incidence from the slope over ``col +- h``."""
    q_n, f_n = row.shape
    width = prof_i.shape[1]
    inv = 1.0 / (2 * h * step_deg / _DEG)
    out = np.empty(q_n)
    s_c, s_t, ci, si, ux, uy, anc, face = _finger_buffers(f_n)
    for q in range(q_n):
        for f in range(f_n):
            r, c = row[q, f], col[q, f]
            c_hi, c_lo = c + h, c - h
            if wrap:
                c_hi %= width
                c_lo %= width
            s = prof_i[r, c]
            slope = (prof_i[r, c_hi] - prof_i[r, c_lo]) * inv
            norm = 1.0 / math.sqrt(s * s + slope * slope)
            s_c[f], s_t[f], ci[f], si[f] = s, prof_d[r, c], s * norm, slope * norm
            _finger_ray(dir_deg, anchor_id, anchors, q, f, ux, uy, anc)
        out[q] = _score_one(s_c, s_t, ci, si, ux, uy, anc, travel, p, face)
    return out


@_inline
def _read(prof, g, x, width):
    i = min(max(int(math.floor(x)), 0), width - 2)
    w = min(max(x - i, 0.0), 1.0)
    return prof[g, i] * (1.0 - w) + prof[g, i + 1] * w, i + (1 if w > 0.5 else 0)


@_inline
def _read_shifted(prof, g, c0, d_perp, to_bins, width):
    """Where a ray at column `c0`, shifted `d_perp` sideways, crosses profile `g`: its column moves by the
    angle ``d_perp / s`` at the crossing's distance ``s`` there (a ray that misses reads its own bin)."""
    s0, _ = _read(prof, g, c0, width)
    x = c0 + d_perp / s0 * to_bins
    if not math.isfinite(x):
        x = c0
    return _read(prof, g, x, width)


@_jit
def shifted_scores(prof_i, prof_d, group, col, d_par, d_perp, h, step_deg, dir_deg, anchor_id, anchors, travel, p):
    """Scores of configurations whose rays are read off their group's reference profile (``(G, W)``
    windows), shifted by ``d_perp`` across and ``d_par`` along (see ``reach._Problem.group_profiles``)."""
    q_n, f_n = group.shape
    width = prof_i.shape[1]
    to_bins = _DEG / step_deg
    inv = 1.0 / (2 * h * step_deg / _DEG)
    out = np.empty(q_n)
    s_c, s_t, ci, si, ux, uy, anc, face = _finger_buffers(f_n)
    for q in range(q_n):
        for f in range(f_n):
            g, c0, dp, dn = group[q, f], col[q, f], d_par[q, f], d_perp[q, f]
            s_ref, nearest = _read_shifted(prof_i, g, c0, dn, to_bins, width)
            s_tgt, _ = _read_shifted(prof_d, g, c0, dn, to_bins, width)
            lo = min(max(nearest - h, 0), width - 1)
            hi = min(max(nearest + h, 0), width - 1)
            slope = (prof_i[g, hi] - prof_i[g, lo]) * inv
            norm = 1.0 / math.sqrt(s_ref * s_ref + slope * slope)
            s_c[f], s_t[f], ci[f], si[f] = s_ref - dp, s_tgt - dp, s_ref * norm, slope * norm
            _finger_ray(dir_deg, anchor_id, anchors, q, f, ux, uy, anc)
        out[q] = _score_one(s_c, s_t, ci, si, ux, uy, anc, travel, p, face)
    return out


# -- exact rays ----------------------------------------------------------------
@_jit
def cast(p, e, tangent, centre, radius, owner, size, n_contours, origins, directions):
    """Farthest crossing of each ray with each polygon (see ``reach._cast``): distances ``(K, R)`` (NaN if
    none) and unit normals ``(K, R, 2)``, each ray tested against the runs of `size` edges whose bounding
    circle its line meets."""
    n_r = len(origins)
    dist = np.full((n_contours, n_r), -math.inf)
    best = np.zeros((n_contours, n_r), np.int64)
    for r in range(n_r):
        ox, oy = origins[r, 0], origins[r, 1]
        dx, dy = directions[r, 0], directions[r, 1]
        mx, my = -dy, dx
        c0 = mx * ox + my * oy
        for b in range(len(owner)):
            if abs(mx * centre[b, 0] + my * centre[b, 1] - c0) > radius[b]:
                continue
            k = owner[b]
            for i in range(b * size, (b + 1) * size):
                ex, ey = e[i, 0], e[i, 1]
                relx, rely = p[i, 0] - ox, p[i, 1] - oy
                denom = dx * ey - dy * ex
                s = (relx * ey - rely * ex) / denom
                t = (relx * dy - rely * dx) / denom
                if t >= 0 and t < 1 and s > 0 and math.isfinite(s):
                    if s > dist[k, r]:  # ties keep the lowest edge index
                        dist[k, r] = s
                        best[k, r] = i
    normal = np.empty((n_contours, n_r, 2))
    for k in range(n_contours):
        for r in range(n_r):
            tx, ty = tangent[best[k, r], 0], tangent[best[k, r], 1]
            norm = max(math.sqrt(tx * tx + ty * ty), 1e-12)
            normal[k, r, 0], normal[k, r, 1] = ty / norm, -tx / norm
            if not math.isfinite(dist[k, r]):
                dist[k, r] = math.nan
    return dist, normal


@_jit
def _left(a, x):
    """``np.searchsorted(a, x)`` (the first index where ``a[i] >= x``; NaN goes to the end)."""
    lo, hi = 0, len(a)
    if not x == x:
        return hi
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def touch_lateral(x2, y2, ang, n_pts, r_max, rel, directions, s_ray, flat_half, radius, touch_depth):
    """Where each pad first touches (see ``reach._Problem.touch_lateral``): the mean lateral offset of the points
    within `touch_depth` of the greatest ``s - drop(w)``, 0 where no point lies under the pad.

    The points (relative to the palm centre, sorted by angle ``ang`` about it, stored twice over with a
    sentinel angle) are searched in the strip under the pad from where the ray crosses (`s_ray`, NaN if it
    misses) to the object's far side: a run of them, all of them if the strip holds the palm centre.
    """
    n_r = len(rel)
    out = np.zeros(n_r)
    hw = flat_half + radius
    ca = np.empty(4)
    for r in range(n_r):
        ux, uy = directions[r, 0], directions[r, 1]
        ox, oy = rel[r, 0], rel[r, 1]
        lx, ly = -uy, ux
        near = max(s_ray[r] - touch_depth, 0.0) if math.isfinite(s_ray[r]) else 0.0
        far = math.sqrt(ox * ox + oy * oy) + r_max + 1.0
        for i in range(4):  # the strip's corners: near and far end, each side
            s = near if i < 2 else far
            w = hw if i % 2 else -hw
            ca[i] = phase_deg(ox + s * ux + w * lx, oy + s * uy + w * ly)
        for i in range(1, 4):  # sorted (insertion: 4 values)
            v, j = ca[i], i - 1
            while j >= 0 and ca[j] > v:
                ca[j + 1] = ca[j]
                j -= 1
            ca[j + 1] = v
        g, widest = 0, -1.0
        for i in range(4):  # the strip's angular extent: the circle but its largest gap between corners
            gap = (ca[(i + 1) % 4] + (360.0 if i == 3 else 0.0)) - ca[i]
            if gap > widest:
                g, widest = i, gap
        start, span = ca[(g + 1) % 4], 360.0 - widest
        s0 = -(ox * ux + oy * uy)
        w0 = -(ox * lx + oy * ly)
        if (abs(w0) <= hw and near <= s0 <= far) or span > 180.0:  # the palm centre in the strip: every point
            span = 360.0
        else:
            span += 1.0
        lo_deg = (start - 0.5) % 360.0
        first = _left(ang, lo_deg)
        hi = _left(ang, lo_deg + span)
        count = min(min(hi, first + (len(ang) - 1) // 2) - first, n_pts)
        top = -math.inf
        for j in range(first, first + count):
            rx, ry = x2[j] - ox, y2[j] - oy
            s = rx * ux + ry * uy
            if s > 0:
                key = s - _drop(ry * ux - rx * uy, flat_half, radius)
                if key > top:
                    top = key
        if not math.isfinite(top):
            continue
        total, k = 0.0, 0
        for j in range(first, first + count):
            rx, ry = x2[j] - ox, y2[j] - oy
            s = rx * ux + ry * uy
            if s > 0:
                w = ry * ux - rx * uy
                key = s - _drop(w, flat_half, radius)
                if key >= top - touch_depth and math.isfinite(key):
                    total += w
                    k += 1
        out[r] = total / max(k, 1)
    return out


@_jit
def exact_model(origins, directions, s_c, s_t, normal, lateral, f_n, travel, p):
    """The exact model's numbers (see ``reach._Problem.evaluate``) from each ray's crossings on its touch line
    (rays ``(Q * F,)``, configuration after configuration): push, over-travel, incidence cosine and
    reachability per ray; reduction, net force, net torque, imbalance and score per configuration."""
    (cx, cy, r_mean, graze_cos, n, k2, preload, balance_w, travel_w, has_pad, flat_half, radius, kd_ext, _) = p
    n_r = len(origins)
    q_n = n_r // f_n
    push = np.empty(n_r)
    over = np.empty(n_r)
    cos_inc = np.empty(n_r)
    reachable = np.empty(n_r, np.bool_)
    reduction = np.zeros(q_n)
    net = np.zeros((q_n, 2))
    torque = np.zeros(q_n)
    imbalance = np.empty(q_n)
    score = np.empty(q_n)
    for q in range(q_n):
        total = pushed = over_sum = 0.0
        ok = True
        for f in range(f_n):
            r = q * f_n + f
            ux, uy = directions[r, 0], directions[r, 1]
            lo, hi = travel[f, 0], travel[f, 1]
            s = s_c[r]
            c = abs(normal[r, 0] * ux + normal[r, 1] * uy)
            face = s - _drop(lateral[r], flat_half, radius) if has_pad else s
            reachable[r] = math.isfinite(face) and lo <= face <= hi and c >= graze_cos
            ok = ok and reachable[r]
            wanted = s - (s_t[r] if math.isfinite(s_t[r]) else lo)
            room = face - lo
            u = wanted if wanted < room else room
            if math.isnan(wanted) or math.isnan(room):  # a ray that misses: NaN, as numpy's minimum gives
                u = math.nan
            push[r] = u
            over[r] = wanted - u if wanted - u > 0.0 or math.isnan(wanted - u) else 0.0
            c = c if math.isfinite(c) else 0.0
            cos_inc[r] = c
            u = u if u > 0.0 else 0.0  # NaN too
            delta = u * c
            s = s if math.isfinite(s) else 0.0
            ax = origins[r, 0] + s * ux - cx
            ay = origins[r, 1] + s * uy - cy
            theta = math.atan2(ay, ax) * _DEG
            if theta < 0.0:
                theta += 360.0
            kd = _kd_at(kd_ext, n, theta)
            reduction[q] += (2.0 * delta * kd - delta * delta * k2) / n
            m = delta + preload
            fx, fy = -m * ux, -m * uy
            net[q, 0] += fx
            net[q, 1] += fy
            torque[q] += ax * fy - ay * fx
            total += m
            pushed += u
            over_sum += over[r]
        imbalance[q] = (math.sqrt(net[q, 0] ** 2 + net[q, 1] ** 2) + abs(torque[q]) / r_mean) / total
        if pushed > 0:
            over_frac = over_sum / max(pushed, 1e-9)
        else:
            over_frac = 1.0 if over_sum > 0 else 0.0
        sc = reduction[q] * (1.0 - balance_w * min(imbalance[q], 1.0)) * (1.0 - travel_w * min(over_frac, 1.0))
        score[q] = sc if ok else -math.inf
    return push, over, cos_inc, reachable, reduction, net, torque, imbalance, score


@_jit
def stacked_edges(xy, starts, size, smooth_px):
    """The edges of polygons stored one after another (polygon ``c`` is ``xy[starts[c]:starts[c + 1]]``) for
    :func:`cast`: start points, edge vectors and tangents smoothed over about `smooth_px` (the chord from
    ``span`` vertices before to ``span + 1`` after, ``span`` from the polygon's median edge length), each
    polygon padded with NaN edges to whole runs of `size`; and the runs' bounding circles (centre, radius
    grown by a micro-pixel for rounding) and polygon."""
    k_n = len(starts) - 1
    total = 0
    for c in range(k_n):
        n = starts[c + 1] - starts[c]
        total += n + (-n) % size
    p = np.full((total, 2), np.nan)
    e = np.full((total, 2), np.nan)
    tangent = np.full((total, 2), np.nan)
    n_blocks = total // size
    centre = np.empty((n_blocks, 2))
    radius = np.empty(n_blocks)
    owner = np.empty(n_blocks, np.int64)
    at, b = 0, 0
    for c in range(k_n):
        a0, n = starts[c], starts[c + 1] - starts[c]
        length = np.empty(n)
        for i in range(n):
            j = (i + 1) % n
            ex, ey = xy[a0 + j, 0] - xy[a0 + i, 0], xy[a0 + j, 1] - xy[a0 + i, 1]
            p[at + i, 0], p[at + i, 1] = xy[a0 + i, 0], xy[a0 + i, 1]
            e[at + i, 0], e[at + i, 1] = ex, ey
            length[i] = math.sqrt(ex * ex + ey * ey)
        span = max(1, int(round(smooth_px / max(np.median(length), 1e-9))))
        for i in range(n):
            j, k = (i + span + 1) % n, (i - span) % n
            tangent[at + i, 0] = xy[a0 + j, 0] - xy[a0 + k, 0]
            tangent[at + i, 1] = xy[a0 + j, 1] - xy[a0 + k, 1]
        for first in range(0, n, size):
            lo_x = lo_y = math.inf
            hi_x = hi_y = -math.inf
            for t in range(first, min(first + size, n - 1) + 1):  # the run's vertices, its last edge's end too
                v = a0 + (t % n)
                lo_x, hi_x = min(lo_x, xy[v, 0]), max(hi_x, xy[v, 0])
                lo_y, hi_y = min(lo_y, xy[v, 1]), max(hi_y, xy[v, 1])
            if first + size >= n:  # the last run closes the polygon
                lo_x, hi_x = min(lo_x, xy[a0, 0]), max(hi_x, xy[a0, 0])
                lo_y, hi_y = min(lo_y, xy[a0, 1]), max(hi_y, xy[a0, 1])
            centre[b, 0], centre[b, 1] = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
            big = max(abs(hi_x), abs(hi_y)) + max(abs(lo_x), abs(lo_y))
            radius[b] = 0.5 * math.sqrt((hi_x - lo_x) ** 2 + (hi_y - lo_y) ** 2) + 1e-6 * (1.0 + big)
            owner[b] = c
            b += 1
        at += n + (-n) % size
    return p, e, tangent, centre, radius, owner


@_jit
def distinct(configs, order, min_sep, periodic, limit):
    """Greedy: the configurations of `order` (best first) kept unless within `min_sep` in every parameter of
    one already kept (``periodic`` parameters round the circle, in degrees); at most `limit`."""
    chosen = np.empty(min(limit, len(order)), np.int64)
    n = 0
    for i in order:
        if n == len(chosen):
            break
        keep = True
        for j in range(n):
            near = True
            for k in range(configs.shape[1]):
                d = abs(configs[i, k] - configs[chosen[j], k])
                if periodic[k]:
                    d -= 360.0 * math.floor(d / 360.0)
                    d = min(d, 360.0 - d)
                if not d < min_sep:
                    near = False
                    break
            if near:
                keep = False
                break
        if keep:
            chosen[n] = i
            n += 1
    return chosen[:n]


@_jit
def few_grasps(p, v, n, dmax, o_min, o_max, max_grasps):
    """The Barrett's valid grasps among a few peaks (bins `p`, values `v` on a grid of `n`), by brute force
    over every ordered triplet ``(c, plus, minus)`` of peak indices (see ``hands.barrett._find_few``), best
    first: by total value (largest first), then the centre's, the + side's and the - side's bins, as
    ``np.lexsort`` orders them; the first `max_grasps`.

    Returns ``(finger_bins, peak_index, offsets, total, count)``: each grasp's F1, F2, F3 bins and peak
    indices, the + side's offset from the centre (bins), the total value, and how many grasps there are
    in all."""
    cs, ps, ms, os, tot = _triplets(p, v, n, dmax, o_min, o_max)
    count = len(cs)
    order = np.arange(count)
    for key in (p[ms].astype(np.float64), p[ps].astype(np.float64), p[cs].astype(np.float64), -tot):
        order = order[np.argsort(key[order], kind="mergesort")]  # stable: least significant key first
    k = min(count, max_grasps)
    bins = np.empty((k, 3), np.int64)
    index = np.empty((k, 3), np.int64)
    offsets = np.empty(k, np.int64)
    total = np.empty(k)
    for j in range(k):
        i = order[j]
        t = p[cs[i]]
        bins[j, 0], bins[j, 1], bins[j, 2] = (t - os[i]) % n, (t + os[i]) % n, t  # F1 (- side), F2 (+), F3
        index[j, 0], index[j, 1], index[j, 2] = ms[i], ps[i], cs[i]
        offsets[j], total[j] = os[i], tot[i]
    return bins, index, offsets, total, count


@_jit
def _triplets(p, v, n, dmax, o_min, o_max):
    """Every valid ordered triplet ``(c, plus, minus)`` of peak indices: the centre, the + side's and the -
    side's peak, the + side's offset and the total value."""
    npk = len(p)
    cap = npk * npk * npk
    cs, ps, ms, os = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64)
    tot = np.empty(cap)
    k = 0
    for c in range(npk):
        for plus in range(npk):
            o = (p[plus] - p[c]) % n  # the + side finger's (F2) offset from the centre
            if o < o_min or o > o_max:
                continue
            for minus in range(npk):
                o2 = (p[c] - p[minus]) % n  # the - side's (F1)
                if o2 >= max(o - dmax, 1) and o2 <= min(o + dmax, o_max):
                    cs[k], ps[k], ms[k], os[k], tot[k] = c, plus, minus, o, v[c] + v[plus] + v[minus]
                    k += 1
    return cs[:k], ps[:k], ms[:k], os[:k], tot[:k]


@_jit
def find_peaks(d):
    """The two-pass peaks of a circular signal (``selection.find_peaks``): the local maxima
    (``d[i-1] <= d[i] > d[i+1]``, circularly), then those of them that are local maxima of the sequence of
    their values."""
    n = len(d)
    first = np.empty(n, np.int64)
    k = 0
    for i in range(n):
        if d[i - 1] <= d[i] and d[i] > d[(i + 1) % n]:
            first[k] = i
            k += 1
    if k <= 1:
        return first[:k]
    out = np.empty(k, np.int64)
    m = 0
    for j in range(k):
        v = d[first[j]]
        if d[first[(j - 1) % k]] <= v and v > d[first[(j + 1) % k]]:  # (first[-1] would read past the k found)
            out[m] = first[j]
            m += 1
    return out[:m]


# -- input checks (shapegrasp.contours, shapegrasp.hands.barrett) ------------------------------------
@_jit
def contour_check(xy, x0, y0):
    """One pass over a polygon ``(N, 2)``, N >= 1: its largest ``|x|`` or ``|y|`` (NaN if any coordinate is
    not finite), its area (shoelace) and where ``(x0, y0)`` lies (:func:`point_in_polygon`)."""
    top = 0.0
    finite = True
    for i in range(len(xy)):
        for j in range(2):
            a = abs(xy[i, j])
            if not math.isfinite(a):
                finite = False
            elif a > top:
                top = a
    if not finite:
        return math.nan, math.nan, -1
    return top, polygon_area(xy), point_in_polygon(xy, x0, y0)


@_jit
def polygon_area(xy):
    """Area enclosed by the closed polygon ``(N, 2)`` (shoelace formula)."""
    n = len(xy)
    s = 0.0
    for i in range(n):
        k = i + 1 if i + 1 < n else 0
        s += xy[i, 0] * xy[k, 1] - xy[i, 1] * xy[k, 0]
    return abs(s) / 2.0


@_jit
def point_in_polygon(xy, x0, y0):
    """1 if ``(x0, y0)`` is strictly inside the closed polygon ``(N, 2)``, 0 on an edge or vertex, -1 outside
    (``cv2.pointPolygonTest(..., False)``'s answer, in float64; crossing number, even-odd rule)."""
    n = len(xy)
    inside = False
    for i in range(n):
        ax, ay = xy[i, 0], xy[i, 1]
        k = i + 1 if i + 1 < n else 0
        bx, by = xy[k, 0], xy[k, 1]
        cross = (bx - ax) * (y0 - ay) - (by - ay) * (x0 - ax)
        if cross == 0.0 and min(ax, bx) <= x0 <= max(ax, bx) and min(ay, by) <= y0 <= max(ay, by):
            return 0
        if (ay > y0) != (by > y0):
            # the edge crosses the horizontal line through the point: right of it?
            if (cross > 0.0) == (by > ay):
                inside = not inside
    return 1 if inside else -1


@_jit
def peaks_check(bins, values, n):
    """0 if `bins` are increasing distinct bins in ``[0, n)`` and `values` finite, 1 if the bins are not,
    2 if a value is not finite (same lengths assumed)."""
    for i in range(len(bins)):
        if bins[i] < 0 or bins[i] >= n or (i > 0 and bins[i] <= bins[i - 1]):
            return 1
    for i in range(len(values)):
        if not math.isfinite(values[i]):
            return 2
    return 0
