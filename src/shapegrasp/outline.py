"""A star-shaped outline along the strongest colour edges round a region (``extract_object(star=True)``).

For a round, shaded object (a fruit, a ball of dough lit from one side) the colour rule keeps the lit side
and loses the dark side, whose colour is nearer the background's than the clicked one. No per-pixel rule
tells them apart, but the object's silhouette is still an edge almost all the way round, and it is
star-shaped about the object's centre: every ray from the centre crosses it once. So:

1. The image, blurred (``BLUR_SIGMA``), is sampled in polar coordinates about a centre (``cv2.remap``):
   one row per ray, the rays ``STEP_PX`` apart at the region's farthest pixel from the centre, out to
   ``REACH`` times its distance.
2. Each sample's edge strength is the CIE Lab distance between the colours ``DERIV_PX`` px out and in along
   its ray, less ``RAMP_WEIGHT`` times the colour change beyond those, out to ``RAMP_FAR`` times as far on
   either side: a step (a silhouette) is flat beyond itself, a ramp (shading, a cast shadow's soft edge)
   is not. It is saturated as ``e / (e + SATURATION)``, so that a clutter edge, however strong, is worth
   little more than a faint silhouette.
3. The outline is the closed path of one radius per ray, moving at most ``MAX_SLOPE_PX`` px between
   neighbouring rays at a cost of ``SLOPE_COST`` per px of radius per px along the outline, that has the
   most edge strength in all: dynamic programming over two turns, the middle turn kept (the usual way to
   close such a path). It must enclose a disk round the click (``CORE_RADIUS`` times the square root of
   the region's area, within the region), so that it cannot close round the object's own texture.
4. Each ray's radius is refined to the vertex of the parabola through the edge strengths round it, and the
   outline is filled by pixel centres.
5. This is done twice: about the region's centroid, then about the first outline's centroid.

The edge is measured only where all its samples are in the image (``MARGIN_PX`` px from its border), so
no edge within ``BORDER_PX`` (8) px of the image's or crop's border is found: an object that near is cut
(rays that find no edge there follow their neighbours, so the outline can still come nearer), and
``extract_object`` warns ``RegionTouchesBorder`` when its outline comes within 8 px.

It is only for one object standing clear of others: a neighbour touching it has edges of its own that the
path can follow instead (the photos' touching candies: IoU 0.80-0.99 with it, 0.985-1.0 without). The settings were chosen on ``tests/scenes.make_cluttered_scene``
0-39 only.
"""

import math

import cv2
import numba
import numpy as np

__all__ = ["star_outline", "closed_path", "BORDER_PX"]

STEP_PX = 2.0  # (px) between neighbouring rays, at the region's farthest pixel from the centre
REACH = 1.5  # rays reach this times the region's farthest pixel from the centre
BLUR_SIGMA = 2.0  # (px) Gaussian blur before the edges are measured
DERIV_PX = 2  # (px) the edge compares the colours this far out and in along the ray
RAMP_FAR = 3  # the ramp is the change from DERIV_PX to this times DERIV_PX beyond the edge, either side
RAMP_WEIGHT = 0.5  # the ramp's weight against the edge's
SATURATION = 10.0  # (Lab units) the edge strength at which the score is half its most
MAX_SLOPE_PX = 3  # (px) the most the outline's radius changes between neighbouring rays
SLOPE_COST = 0.1  # score lost per px of radius change per px along the outline (a score is at most 1 a ray)
CORE_RADIUS = 0.1  # the outline encloses a disk this times sqrt(the region's area) round the click
MARGIN_PX = 2  # (px) the image's outer pixels are not sampled (a scanner's or a JPEG's border)
MIN_RAYS = 180
BORDER_PX = MARGIN_PX + RAMP_FAR * DERIV_PX  # (px) no edge is measured this near the image's border
PASSES = 2


@numba.njit(cache=True, nogil=True)
def _dp(score, max_slope, slope_cost, first, rows, fixed):
    """The best path over `rows` rows of `score` from row `first` on (wrapping), moving at most `max_slope`
    bins a row; with `fixed` >= 0 it starts at that bin and ends within `max_slope` of it (so it closes)."""
    n, nr = score.shape
    acc = score[first % n].copy()
    if fixed >= 0:
        for r in range(nr):
            if r != fixed:
                acc[r] = -np.inf
    nxt = np.empty(nr)
    back = np.zeros((rows, nr), np.int8)
    for t in range(1, rows):
        row = score[(first + t) % n]
        for r in range(nr):
            best, arg = -np.inf, 0
            for s in range(-max_slope, max_slope + 1):
                q = r - s
                if 0 <= q < nr and acc[q] - slope_cost * abs(s) > best:
                    best, arg = acc[q] - slope_cost * abs(s), s
            nxt[r] = best + row[r]
            back[t, r] = arg
        acc[:] = nxt
    if fixed >= 0:
        for r in range(nr):
            if abs(r - fixed) > max_slope:
                acc[r] = -np.inf
    path = np.empty(rows, np.int64)
    path[rows - 1] = np.argmax(acc)
    for t in range(rows - 1, 0, -1):
        path[t - 1] = path[t] - back[t, path[t]]
    return path


@numba.njit(cache=True, nogil=True)
def closed_path(score, max_slope, slope_cost):
    """The radius per ray (row) of the closed path with the most `score`, moving at most `max_slope` bins a row.

    Parameters
    ----------
    score : (n_rays, n_radii) float64 ndarray
        What each radius of each ray is worth (``-inf``: not allowed).
    max_slope : int
        The most the path's radius changes between neighbouring rays, the last and the first included.
    slope_cost : float
        Score lost per bin of radius change between neighbouring rays.

    Returns
    -------
    (n_rays,) int64 ndarray

    Dynamic programming over two turns of the rows; the middle turn is kept (a path's start matters only for
    its first few rows). If that turn does not close (its ends more than `max_slope` apart), the turn is
    found again from its first row's radius, ending within `max_slope` of it.
    """
    n = score.shape[0]
    half = n // 2
    path = _dp(score, max_slope, slope_cost, 0, 2 * n, -1)[half : half + n]
    if abs(path[n - 1] - path[0]) > max_slope:
        path = _dp(score, max_slope, slope_cost, half, n, path[0])
    out = np.empty(n, np.int64)
    for t in range(n):
        out[(half + t) % n] = path[t]
    return out


@numba.njit(cache=True, nogil=True)
def _edges(colours, valid, d, o, ramp_weight):
    """Per ray and radius r: the Lab distance between the samples at r + d and r - d, less `ramp_weight`
    times the distances from r + d to r + o and from r - d to r - o, at least 0; 0 where any of those samples
    is off the ray or not `valid` (outside the image)."""
    n_rays, n_radii = valid.shape
    out = np.zeros((n_rays, n_radii))
    for i in range(n_rays):
        for r in range(o, n_radii - o):
            if not (valid[i, r - o] and valid[i, r - d] and valid[i, r + d] and valid[i, r + o]):
                continue
            step = out_in = in_in = 0.0
            for c in range(colours.shape[2]):
                a, b = colours[i, r + d, c], colours[i, r - d, c]
                step += (a - b) ** 2
                out_in += (colours[i, r + o, c] - a) ** 2
                in_in += (b - colours[i, r - o, c]) ** 2
            out[i, r] = max(math.sqrt(step) - ramp_weight * (math.sqrt(out_in) + math.sqrt(in_in)), 0.0)
    return out


@numba.njit(cache=True, nogil=True)
def _fill_star(out, x0, y0, cx, cy, radius):
    """Set the pixels of `out` (whose corner is pixel ``(x0, y0)``) whose centres are nearer ``(cx, cy)``
    than the outline's radius at their angle, interpolated linearly between the rays."""
    n = radius.shape[0]
    h, w = out.shape
    for y in range(h):
        dy = y + y0 - cy
        for x in range(w):
            dx = x + x0 - cx
            ray = (math.atan2(dy, dx) % (2.0 * math.pi)) * (n / (2.0 * math.pi))
            k = int(math.floor(ray))
            f = ray - k
            k %= n
            edge = radius[k] * (1.0 - f) + radius[(k + 1) % n] * f
            out[y, x] = math.hypot(dx, dy) < edge


def _polar(image, cx, cy, n_rays, n_radii, interpolation):
    theta = np.arange(n_rays) * (2.0 * np.pi / n_rays)
    radii = np.arange(n_radii, dtype=np.float64)
    map_x = (cx + np.cos(theta)[:, None] * radii[None, :]).astype(np.float32)
    map_y = (cy + np.sin(theta)[:, None] * radii[None, :]).astype(np.float32)
    return cv2.remap(image, map_x, map_y, interpolation, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def _one_pass(lab, inside, region, core, centre):
    """The filled outline about `centre` (a ``uint8`` mask) that contains `core` along each ray from the
    centre, or None if the region is empty."""
    cx, cy = centre
    ys, xs = np.nonzero(region)
    if len(xs) == 0:
        return None
    far = float(np.hypot(xs - cx, ys - cy).max()) + 1.0
    n_radii = int(np.ceil(REACH * far)) + RAMP_FAR * DERIV_PX + 1  # an edge at REACH * far is measured
    n_rays = max(MIN_RAYS, int(round(2.0 * np.pi * far / STEP_PX)))
    colours = _polar(lab, cx, cy, n_rays, n_radii, cv2.INTER_LINEAR)
    valid = _polar(inside, cx, cy, n_rays, n_radii, cv2.INTER_NEAREST) > 0
    edge = _edges(colours, valid, DERIV_PX, RAMP_FAR * DERIV_PX, RAMP_WEIGHT)
    score = edge / (edge + SATURATION)
    held = _polar(core, cx, cy, n_rays, n_radii, cv2.INTER_NEAREST) > 0
    below = np.where(held.any(axis=1), n_radii - np.argmax(held[:, ::-1], axis=1), 0)  # past the core's end
    score[np.arange(n_radii)[None, :] < below[:, None]] = -np.inf
    radius = closed_path(score, MAX_SLOPE_PX, SLOPE_COST * n_rays / (2.0 * np.pi * far))
    rays = np.arange(n_rays)
    at = np.clip(radius, 1, n_radii - 2)
    before, peak, after = edge[rays, at - 1], edge[rays, at], edge[rays, at + 1]
    curve = before - 2.0 * peak + after
    with np.errstate(divide="ignore", invalid="ignore"):  # the parabola's vertex through the three samples
        offset = np.where(curve < 0, 0.5 * (before - after) / curve, 0.0)
    radius = at + np.clip(np.nan_to_num(offset), -0.5, 0.5)
    return _inside(region.shape, cx, cy, radius)


def _inside(shape, cx, cy, radius):
    """The pixels whose centres lie inside the star-shaped outline (``uint8``): nearer the centre than the
    outline's radius at their angle, interpolated between the rays (``cv2.fillPoly`` also takes the pixels
    its edges cross, which puts the edge 0.6 px out)."""
    h, w = shape
    reach = float(radius.max()) + 1.0
    x0, x1 = max(int(np.floor(cx - reach)), 0), min(int(np.ceil(cx + reach)) + 1, w)
    y0, y1 = max(int(np.floor(cy - reach)), 0), min(int(np.ceil(cy + reach)) + 1, h)
    out = np.zeros(shape, np.uint8)
    if x1 <= x0 or y1 <= y0:
        return out
    _fill_star(out[y0:y1, x0:x1], x0, y0, float(cx), float(cy), radius.astype(np.float64))
    return out


def _centroid(mask):
    m = cv2.moments(mask, binaryImage=True)
    return (m["m10"] / m["m00"], m["m01"] / m["m00"]) if m["m00"] > 0 else None


def star_outline(image, region, point, *, to_lab=cv2.COLOR_BGR2Lab):
    """The filled star-shaped outline of strongest edges around `region` (see the module's notes).

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
    region : (H, W) uint8 or bool ndarray
        The colour region (nonzero is object); its centroid is the first centre.
    point : (2,) int
        ``(x, y)``, the click, inside `region`: the outline contains a disk round it (``CORE_RADIUS`` times
        the square root of the region's area, or less if the region's edge is nearer), so that it cannot
        shrink onto the object's own texture. A point outside the image is moved to its nearest pixel.
    to_lab : int
        The OpenCV conversion code from `image`'s channel order to Lab.

    Returns
    -------
    (H, W) uint8 ndarray or None
        1 inside the outline (filled); None when `region` is empty.
    """
    h, w = region.shape
    mask = region.astype(np.uint8)
    centre = _centroid(mask)
    if centre is None:
        return None
    ys, xs = np.nonzero(mask)
    far = float(np.hypot(xs - centre[0], ys - centre[1]).max()) + 1.0
    # the window the rays of both passes can reach (the second pass's centre and reach come from the first)
    half = int(np.ceil(REACH * REACH * far)) + RAMP_FAR * DERIV_PX + int(np.ceil(3 * BLUR_SIGMA)) + 2
    x0, y0 = max(int(centre[0]) - half, 0), max(int(centre[1]) - half, 0)
    x1, y1 = min(int(centre[0]) + half + 1, w), min(int(centre[1]) + half + 1, h)
    lab = cv2.cvtColor(cv2.GaussianBlur(image[y0:y1, x0:x1], (0, 0), BLUR_SIGMA), to_lab).astype(np.float32)
    inside = np.zeros((y1 - y0, x1 - x0), np.uint8)  # the image's border pixels are not sampled
    inside[max(MARGIN_PX - y0, 0) : (y1 - y0) - max(MARGIN_PX - (h - y1), 0),
           max(MARGIN_PX - x0, 0) : (x1 - x0) - max(MARGIN_PX - (w - x1), 0)] = 255
    mask = np.ascontiguousarray(mask[y0:y1, x0:x1])
    px, py = min(max(int(point[0]) - x0, 0), x1 - x0 - 1), min(max(int(point[1]) - y0, 0), y1 - y0 - 1)
    room = cv2.distanceTransform(mask, cv2.DIST_L2, 5)[py, px]  # to the colour region's edge
    core = np.zeros_like(mask)
    cv2.circle(core, (px, py), int(min(CORE_RADIUS * np.sqrt(cv2.countNonZero(mask)), room)), 1, -1)
    for _ in range(PASSES):
        centre = _centroid(mask)
        if centre is None:
            return None
        found = _one_pass(lab, inside, mask, core, centre)
        if found is None or not found.any():
            return None
        mask = found
    out = np.zeros((h, w), np.uint8)
    out[y0:y1, x0:x1] = mask
    return out
