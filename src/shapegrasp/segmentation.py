"""Object segmentation by colour (section III-A of the paper), and tracking.

The user gives a point on the object (and optionally a crop). By default
each pixel's distance to the clicked colour is measured in CIE Lab (all
three channels, lightness weighted by ``l_weight``), and the threshold on
that distance adapts to the image: Otsu's threshold on the distance
histogram. The connected region containing the point is kept, its holes are
filled, its rim is redrawn at half coverage (a pixel at the edge is object
when its colour is at least halfway from the local background colour to the
local object colour), and its outer contour and centroid are returned. Fixed HSV
tolerances (``hue_tol``, ``sat_tol``, ``val_tol``) override the adaptive
rule when given; an optional GrabCut pass refines the edge, and an optional
star-shaped outline (:mod:`shapegrasp.outline`) follows the strongest edges
round a shaded object whose dark side the colour rule misses.

A region that fills most of the frame (or ROI), or touches all four of its
borders, is not an object: it is a :class:`SegmentationError` naming the
fixes. A region that touches some borders warns :class:`RegionTouchesBorder`.

In a loop, :func:`track_object` follows the object from frame to frame,
using the previous region as a prior and processing only a window around
it, so its cost does not grow with the frame.

Images are ``(H, W, 3) uint8`` in BGR order by default (OpenCV's); pass
``color_order="rgb"`` for RGB. Points and ROIs are full-image pixels
``(x, y)`` and ``(x, y, w, h)``; every returned coordinate is in full-image
pixels too, whatever the crop.
"""

import warnings
from dataclasses import dataclass, field

import cv2
import numpy as np

from ._files import existing_file
from .errors import InvalidInput, RegionTouchesBorder, SegmentationError, TrackingClipped
from .outline import BORDER_PX as STAR_BORDER_PX, star_outline

__all__ = ["ObjectRegion", "extract_object", "track_object", "read_image"]

LOW_SATURATION = 40  # below this saturation, hue is noise and is not compared
HSV_DEFAULTS = {"hue_tol": 10, "sat_tol": 80, "val_tol": 80}  # when only some tolerances are given
TO_HSV = {"bgr": cv2.COLOR_BGR2HSV, "rgb": cv2.COLOR_RGB2HSV}
TO_LAB = {"bgr": cv2.COLOR_BGR2Lab, "rgb": cv2.COLOR_RGB2Lab}
DIST_SCALE = 4.0  # most distance-image levels per Lab unit (fewer when the crop's colours span more than 64)
L_UNIT = 100.0 / 255.0  # OpenCV's 8-bit Lab stores L* * 255 / 100
MIN_CORE_MATCH = 0.4  # tracking: the object is lost when less of its core than this still matches its colour
THRESHOLD_DRIFT = 1.5  # tracking: the threshold may change by this factor per frame, at most
CLIPPED_SHARE = 0.1  # tracking: TrackingClipped when more of the outline lies on the motion limit (3% there, 6% a finger)
OTSU_RETRIES = 3  # times the near class is split again when the region is too large
COARSE_PX = 40_000  # crops larger than this are first segmented at a lower resolution (fast path)
LOW_CHROMA = 6.0  # (CIE a*b* units) below this chroma a pixel has no reliable hue (shading=True)
GREY = 1000.0  # the hue distance given to such pixels: they never match
SMOOTH_SIGMA = 0.6  # (px per smooth_px) light enough to keep one-pixel tips of the outline
RIM_PX = 1  # (px, in x and y) pixels this near the region's edge, either side, are redrawn at half coverage
RIM_SAMPLE_PX = (3, 6)  # (px, in x and y) the local object and background colours: pixels this far in, out
GRABCUT_BAND = 0.15  # (refine=True) the probable-object band around the colour region, times sqrt(its area)
GRABCUT_ITERATIONS = 5
RIM_WINDOW_PX = 8  # (px) half side of the square those colours are averaged over, around each rim pixel


@dataclass(frozen=True)
class ObjectRegion:
    """A segmented object.

    Attributes
    ----------
    contour : (N, 2) float64 ndarray
        Outer contour, full-image pixels.
    centroid : tuple of float
        ``(x, y)`` from the filled region's image moments.
    mask : (H, W) bool ndarray
        The filled region, full image size.
    area : float
        Pixels in the filled region.
    reference_hsv : tuple of int
        The clicked colour (OpenCV HSV: hue 0-179, saturation and value 0-255).
    touches_border : bool
        Whether the region touches the image or ROI border.
    reference_lab : tuple of float
        The clicked colour in CIE Lab (``L*`` 0-100, ``a*``, ``b*``).
    threshold : float or None
        The Lab distance (Delta-E, with lightness weighted by ``l_weight``)
        below which pixels were kept; None when HSV tolerances were used.
    bbox : tuple of int
        ``(x, y, w, h)`` of the region, full-image pixels.
    """

    contour: np.ndarray = field(repr=False)
    centroid: tuple
    mask: np.ndarray = field(repr=False)
    area: float
    reference_hsv: tuple
    touches_border: bool
    reference_lab: tuple = (0.0, 0.0, 0.0)
    threshold: float = None
    bbox: tuple = (0, 0, 0, 0)


def read_image(path):
    """Read an image file as ``(H, W, 3) uint8`` BGR, or raise InvalidInput."""
    path = existing_file(path, "image")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InvalidInput(f"image '{path}' cannot be read as an image")
    return image


def _check_image(image):
    if not isinstance(image, np.ndarray):
        raise InvalidInput(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise InvalidInput(f"image must have dtype uint8, got {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise InvalidInput(f"image must have shape (H, W, 3), got {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise InvalidInput("image is empty")


def _check_roi(roi, shape):
    h, w = shape[:2]
    if roi is None:
        return 0, 0, w, h
    try:
        vals = [float(v) for v in roi]
    except (TypeError, ValueError):
        raise InvalidInput(f"roi must be four numbers (x, y, w, h), got {roi!r}") from None
    if len(vals) != 4 or not np.isfinite(vals).all():
        raise InvalidInput(f"roi must be four finite numbers (x, y, w, h), got {roi!r}")
    x, y, rw, rh = (int(round(v)) for v in vals)
    if rw <= 0 or rh <= 0 or x < 0 or y < 0 or x + rw > w or y + rh > h:
        raise InvalidInput(f"roi {(x, y, rw, rh)} must have positive size and lie inside the {w}x{h} image")
    return x, y, rw, rh


def _check_int(name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise InvalidInput(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def _check_number(name, value, lo, hi):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number in [{lo:g}, {hi:g}], got {value!r}") from None
    if not lo <= v <= hi:  # also refuses NaN
        raise InvalidInput(f"{name} must be a number in [{lo:g}, {hi:g}], got {value!r}")
    return v


@dataclass(frozen=True)
class _Options:
    color_order: str
    tolerances: tuple  # (hue, sat, val) or None for the adaptive Lab rule
    neighbourhood: int
    close_px: int
    smooth_px: int
    l_weight: float
    min_area: float
    max_fill: float
    refine: bool
    shading: bool
    star: bool


def _options(color_order, hue_tol, sat_tol, val_tol, neighbourhood, close_px, smooth_px, l_weight, min_area,
             max_fill, refine, shading=False, star=False):
    if color_order not in TO_HSV:
        raise InvalidInput(f"{color_order!r} is not a valid color_order, must be one of 'bgr', 'rgb'")
    given = {"hue_tol": hue_tol, "sat_tol": sat_tol, "val_tol": val_tol}
    tolerances = None
    if any(v is not None for v in given.values()):
        tops = {"hue_tol": 90, "sat_tol": 255, "val_tol": 255}
        tolerances = tuple(
            _check_int(k, HSV_DEFAULTS[k] if v is None else v, 0, tops[k]) for k, v in given.items()
        )
    if isinstance(neighbourhood, bool) or not isinstance(neighbourhood, (int, np.integer)) \
            or not 1 <= neighbourhood <= 101 or neighbourhood % 2 == 0:
        raise InvalidInput(f"neighbourhood must be a positive odd integer up to 101, got {neighbourhood!r}")
    for name, value in (("refine", refine), ("shading", shading), ("star", star)):
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidInput(f"{name} must be True or False, got {value!r}")
    return _Options(
        color_order=color_order,
        tolerances=tolerances,
        neighbourhood=int(neighbourhood),
        close_px=_check_int("close_px", close_px, 0, 20),
        smooth_px=_check_int("smooth_px", smooth_px, 0, 10),
        l_weight=_check_number("l_weight", l_weight, 0.0, 4.0),
        min_area=_check_number("min_area", min_area, 0.0, 1e12),
        max_fill=_check_number("max_fill", max_fill, 0.01, 1.0),
        refine=bool(refine),
        shading=bool(shading),
        star=bool(star),
    )


def _check_point(point, x0, y0, rw, rh, where):
    try:
        vals = [float(v) for v in point]
    except (TypeError, ValueError):
        raise InvalidInput(f"point must be two numbers (x, y), got {point!r}") from None
    if len(vals) != 2:
        raise InvalidInput(f"point must be two numbers (x, y), got {point!r}")
    px, py = vals
    if not (np.isfinite(px) and np.isfinite(py)):
        raise InvalidInput(f"point must be finite, got {point!r}")
    if not (x0 <= px < x0 + rw and y0 <= py < y0 + rh):
        raise InvalidInput(f"point ({px:g}, {py:g}) lies outside {where}")
    return px, py


def _patch(img, cx, cy, half):
    return img[max(cy - half, 0) : cy + half + 1, max(cx - half, 0) : cx + half + 1].reshape(-1, img.shape[2])


def _reference_hsv(hsv, px, py, half):
    """Median colour of the neighbourhood, hue taken circularly."""
    patch = _patch(hsv, px, py, half).astype(int)
    h_ref = int(hsv[py, px, 0])
    shifted = (patch[:, 0] - h_ref + 90) % 180  # put the clicked hue mid-range
    hue = int(round(np.median(shifted))) + h_ref - 90
    return hue % 180, int(np.median(patch[:, 1])), int(np.median(patch[:, 2]))


def _hsv_mask(hsv, ref, hue_tol, sat_tol, val_tol):
    h, s, v = ref
    lo_sv = (max(s - sat_tol, 0), max(v - val_tol, 0))
    hi_sv = (min(s + sat_tol, 255), min(v + val_tol, 255))
    if s < LOW_SATURATION or hue_tol >= 90:
        return cv2.inRange(hsv, (0, *lo_sv), (179, *hi_sv))
    lo, hi = h - hue_tol, h + hue_tol
    mask = cv2.inRange(hsv, (max(lo, 0), *lo_sv), (min(hi, 179), *hi_sv))
    if lo < 0:  # red wraps around 0/180
        mask |= cv2.inRange(hsv, (lo + 180, *lo_sv), (179, *hi_sv))
    if hi > 179:
        mask |= cv2.inRange(hsv, (0, *lo_sv), (hi - 180, *hi_sv))
    return mask


def _distance_units(lab, ref, opts):
    """``(H, W) float32``: each 8-bit Lab pixel's distance to `ref`, by the options' rule.

    The weighted Lab distance (CIE units), or with ``shading=True`` the hue difference in
    degrees (the angle in the a*b* plane), greys (chroma under ``LOW_CHROMA``) at ``GREY``.
    """
    if not opts.shading:
        return _lab_distance_units(lab, ref, opts.l_weight)
    a = lab[:, :, 1].astype(np.float32)
    b = lab[:, :, 2].astype(np.float32)
    a -= 128.0
    b -= 128.0
    hue = cv2.phase(a, b, angleInDegrees=True)
    ref_hue = float(np.degrees(np.arctan2(ref[2] - 128.0, ref[1] - 128.0)) % 360.0)
    d = cv2.absdiff(hue, ref_hue)
    np.minimum(d, 360.0 - d, out=d)
    d[cv2.magnitude(a, b) < LOW_CHROMA] = GREY  # beyond any hue difference
    return d


def _lab_distance_units(lab, ref, l_weight):
    """``(H, W) float32``: the weighted Lab distance of 8-bit Lab pixels to `ref`, in CIE units."""
    diff = cv2.absdiff(lab, (float(ref[0]), float(ref[1]), float(ref[2]), 0.0)).astype(np.float32)
    cv2.multiply(diff, diff, dst=diff)  # in place: fresh large arrays cost more in page faults than the arithmetic
    weights = np.array([[l_weight * l_weight * L_UNIT * L_UNIT, 1.0, 1.0]], np.float32)
    d = cv2.transform(diff, weights)
    cv2.sqrt(d, dst=d)
    return d


def _lab_distance(lab, ref, opts):
    """The weighted Lab distance to `ref` as ``(H, W) uint8`` levels, and the levels per Lab unit.

    The scale is ``DIST_SCALE``, or less so that the farthest colour is level 254:
    a clipped histogram would pull Otsu's threshold towards the clicked colour.
    """
    d = _distance_units(lab, ref, opts)
    far = 180.0 if opts.shading else cv2.minMaxLoc(d)[1]  # greys (GREY) saturate at level 255
    scale = min(DIST_SCALE, 254.0 / far) if far > 0 else DIST_SCALE
    return cv2.convertScaleAbs(d, alpha=scale), scale


def _lab_reference(lab, cx, cy, half):
    return tuple(float(v) for v in np.median(_patch(lab, cx, cy, half), axis=0))


def _lab_units(ref):
    """8-bit OpenCV Lab to CIE units."""
    return (ref[0] * L_UNIT, ref[1] - 128.0, ref[2] - 128.0)


def _otsu(dist, below=256, ignore=None):
    """Otsu's threshold on the distance levels under `below` (the near class split again).

    Pixels at levels ``<= t`` are one class, the others the second; pixels where the
    ``uint8`` mask `ignore` is set are left out of the histogram.
    """
    if below >= 256 and ignore is None:
        t, _ = cv2.threshold(dist, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        return int(t)
    counted = None if ignore is None else cv2.bitwise_not(ignore)
    hist = cv2.calcHist([dist], [0], counted, [256], [0, 256]).ravel()[:below].astype(np.float64)
    total = hist.sum()
    if total == 0 or below < 2:
        return 0
    levels = np.arange(below, dtype=np.float64)
    w0 = np.cumsum(hist)
    m0 = np.cumsum(hist * levels)
    w1 = total - w0
    mean_all = m0[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mean_all * w0 / total - m0) ** 2 / (w0 * w1)
    between[~np.isfinite(between)] = -1.0
    return int(np.argmax(between))


_NUMPY_COMPARE = {cv2.CMP_EQ: np.equal, cv2.CMP_LE: np.less_equal, cv2.CMP_GT: np.greater}


def _compare(image, value, op):
    """``cv2.compare`` of an image with a number (255 where true). OpenCV's Python binding (5.1) reads a
    one-element array as a scalar and answers a 4x1 array, so a 1x1 image is compared by numpy."""
    if image.size > 1:
        return cv2.compare(image, value, op)
    return np.where(_NUMPY_COMPARE[op](image, value), 255, 0).astype(np.uint8)


def _disk(radius):
    """A disk of `radius` px as OpenCV's structuring element (``2 radius + 1`` square)."""
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def _close(mask, close_px):
    if close_px:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _disk(close_px))
    return mask


def _seed(mask, cx, cy, half):
    """The clicked pixel, or the nearest selected pixel around it."""
    if mask[cy, cx]:
        return cx, cy
    ys, xs = np.nonzero(mask[max(cy - half, 0) : cy + half + 1, max(cx - half, 0) : cx + half + 1])
    if len(xs) == 0:
        return None
    xs = xs + max(cx - half, 0)
    ys = ys + max(cy - half, 0)
    k = np.argmin((xs - cx) ** 2 + (ys - cy) ** 2)
    return int(xs[k]), int(ys[k])


@dataclass(frozen=True)
class _Filled:
    outer: np.ndarray  # (N, 2) float64 contour, crop pixels
    bbox: tuple  # (x, y, w, h), crop pixels
    filled: np.ndarray  # (h, w) uint8, holes filled, within bbox
    moments: dict


def _shifted(f, dx, dy):
    """`f` in the coordinates of a crop whose corner is at ``(-dx, -dy)`` in its own (moments are relative to
    the bounding box, so they do not change)."""
    bx, by, bw, bh = f.bbox
    return _Filled(f.outer + (dx, dy), (bx + dx, by + dy, bw, bh), f.filled, f.moments)


def _fill(region):
    """Outer contour of a binary region and its hole-filled mask within its bounding box."""
    found, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outer = max(found, key=len)
    bx, by, bw, bh = cv2.boundingRect(outer)
    filled = np.zeros((bh, bw), np.uint8)
    cv2.drawContours(filled, [outer], -1, 255, thickness=cv2.FILLED, offset=(-bx, -by))
    return _Filled(outer[:, 0, :].astype(np.float64), (bx, by, bw, bh), filled, cv2.moments(filled, binaryImage=True))


def _flood(mask, seed):
    h, w = mask.shape
    flood = np.zeros((h + 2, w + 2), np.uint8)
    cv2.floodFill(mask, flood, seed, 255, 0, 0, 4 | cv2.FLOODFILL_MASK_ONLY | (255 << 8))
    return flood[1:-1, 1:-1]


def _full_bbox(f, offset, scale=1.0):
    """A crop result's bounding box in full-image pixels (the crop possibly resized by `scale`)."""
    bx, by, bw, bh = f.bbox
    if scale != 1.0:
        bx, by, bw, bh = (int(round(v / scale)) for v in (bx, by, bw, bh))
    return offset[0] + bx, offset[1] + by, bw, bh


def _too_large(f, offset, rect, max_fill, scale=1.0, size=None):
    """Why a filled region is not an object (fills `rect` or touches all four of its borders), or None.

    `offset` is the crop's corner and `rect` the frame or ROI ``(x, y, w, h)``, full-image pixels;
    `scale` the crop's resize factor and `size` its full-resolution ``(w, h)``.
    """
    fx, fy, fw, fh = rect
    area = f.moments["m00"] / (scale * scale)
    if area > max_fill * fw * fh:
        return f"fills {100.0 * area / (fw * fh):.0f}% of {{where}} (max_fill={max_fill:g})"
    if all(_touched(f, offset, rect, scale, size)):
        return "touches all four borders of {where}"
    return None


def _touched(f, offset, rect, scale=1.0, size=None, near_px=0):
    """Which of the left, top, right, bottom borders of `rect` the region reaches (or comes within `near_px`
    of, at full resolution)."""
    bx, by, bw, bh = f.bbox
    if scale != 1.0:  # edges of the resized crop are edges of the crop
        cw, ch = size
        sw, sh = int(round(cw * scale)), int(round(ch * scale))
        left, top, right, bottom = bx == 0, by == 0, bx + bw >= sw, by + bh >= sh
        x0, y0 = offset
        fx, fy, fw, fh = rect
        return (left and x0 == fx, top and y0 == fy, right and x0 + cw == fx + fw, bottom and y0 + ch == fy + fh)
    x, y, w, h = _full_bbox(f, offset)
    fx, fy, fw, fh = rect
    n = near_px
    return x <= fx + n, y <= fy + n, x + w >= fx + fw - n, y + h >= fy + fh - n


def _touches(f, offset, rect, near_px=0):
    return any(_touched(f, offset, rect, near_px=near_px))


def _upscale(f, scale, size):
    """A result found on a crop resized by `scale`, at the crop's full resolution ``size = (w, h)``."""
    outer = (f.outer + 0.5) / scale - 0.5
    outer[:, 0] = np.clip(outer[:, 0], 0, size[0] - 1)
    outer[:, 1] = np.clip(outer[:, 1], 0, size[1] - 1)
    pts = np.round(outer).astype(np.int32)
    bx, by, bw, bh = cv2.boundingRect(pts)
    filled = np.zeros((bh, bw), np.uint8)
    cv2.drawContours(filled, [pts[:, None, :]], -1, 255, thickness=cv2.FILLED, offset=(-bx, -by))
    k = 1.0 / scale  # area and centroid from the resized crop's moments (a full-resolution pass costs more)
    m00 = f.moments["m00"]
    sx, sy = f.moments["m10"] / m00 + f.bbox[0], f.moments["m01"] / m00 + f.bbox[1]  # resized-crop pixels
    cx, cy = (sx + 0.5) * k - 0.5 - bx, (sy + 0.5) * k - 0.5 - by  # relative to the new bounding box
    moments = {"m00": m00 * k * k, "m10": m00 * k * k * cx, "m01": m00 * k * k * cy}
    return _Filled(outer, (bx, by, bw, bh), filled, moments)


def _grabcut(crop, filled_crop, rng_seed=0):
    """GrabCut refinement seeded from a mask; returns the refined ``uint8`` mask (same size).

    The trimap: the mask shrunk by a third of the band is sure object; the mask grown by the band
    (``GRABCUT_BAND`` times the square root of its area) is probable object, so a shaded part of the
    object that the colour rule missed can join it where no strong edge separates them; a ring as wide
    again beyond it is probable background, and the rest of the crop sure background.
    """
    size = max(3, int(round(GRABCUT_BAND * np.sqrt(max(cv2.countNonZero(filled_crop), 1)))))
    bx, by, bw, bh = cv2.boundingRect(filled_crop)  # GrabCut in a window around the region: the local background
    margin = 2 * size + 4
    x0, y0 = max(bx - margin, 0), max(by - margin, 0)
    x1, y1 = min(bx + bw + margin, crop.shape[1]), min(by + bh + margin, crop.shape[0])
    out = np.zeros_like(filled_crop)
    crop, filled_crop = crop[y0:y1, x0:x1], filled_crop[y0:y1, x0:x1]
    gc = np.full(filled_crop.shape, cv2.GC_BGD, np.uint8)
    gc[cv2.dilate(filled_crop, _disk(2 * size)) > 0] = cv2.GC_PR_BGD
    gc[cv2.dilate(filled_crop, _disk(size)) > 0] = cv2.GC_PR_FGD
    gc[cv2.erode(filled_crop, _disk(max(2, size // 3))) > 0] = cv2.GC_FGD
    if (gc == cv2.GC_BGD).any() and (gc == cv2.GC_FGD).any():
        cv2.setRNGSeed(rng_seed)  # GrabCut's GMM initialisation draws from OpenCV's RNG
        bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
        cv2.grabCut(crop, gc, None, bgd, fgd, GRABCUT_ITERATIONS, cv2.GC_INIT_WITH_MASK)
        filled_crop = np.where((gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD), 255, 0).astype(np.uint8)
    out[y0:y1, x0:x1] = filled_crop
    return out


def _blurred(img, opts):
    """`img` after the light blur against sensor noise."""
    if opts.smooth_px:
        img = cv2.GaussianBlur(img, (2 * opts.smooth_px + 1,) * 2, SMOOTH_SIGMA * opts.smooth_px)
    return img


def _blurred_lab(img, opts):
    """8-bit Lab of `img` after the light blur against sensor noise."""
    return cv2.cvtColor(_blurred(img, opts), TO_LAB[opts.color_order])


def _local_sums(img, selected, half):
    """``float32`` sums of the colours of the `selected` pixels (``uint8`` 0/1) in the square of half side
    `half` around each pixel, and their counts."""
    size = (2 * half + 1,) * 2
    masked = np.zeros_like(img)
    cv2.copyTo(img, selected, masked)
    total = cv2.boxFilter(masked, cv2.CV_32F, size, normalize=False, borderType=cv2.BORDER_CONSTANT)
    return total, cv2.boxFilter(selected, cv2.CV_32F, size, normalize=False, borderType=cv2.BORDER_CONSTANT)


def _square(op, mask, radius):
    """`mask` eroded or dilated (`op`) by a square of half side `radius` (separable, so cheap)."""
    return op(mask, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * radius + 1,) * 2))


def _half_cover_step(img, mask):
    """`mask` (``uint8``) with its rim redrawn: a pixel within ``RIM_PX`` of the edge is object when
    its colour is at least halfway from the local background colour to the local object colour.

    `img` is the (blurred) colour image; the local colours are the means of the pixels ``RIM_SAMPLE_PX``
    inside and outside the edge within ``RIM_WINDOW_PX``. A mixed pixel's colour is the mix of the two
    in proportion to its coverage, so the rule keeps the pixels the object covers at least half of.
    """
    shrunk = [_square(cv2.erode, mask, r) for r in (RIM_PX, RIM_SAMPLE_PX[0], RIM_SAMPLE_PX[1])]
    grown = [_square(cv2.dilate, mask, r) for r in (RIM_PX, RIM_SAMPLE_PX[0], RIM_SAMPLE_PX[1])]
    obj, n_obj = _local_sums(img, cv2.subtract(shrunk[1], shrunk[2]) // 255, RIM_WINDOW_PX)
    bg, n_bg = _local_sums(img, cv2.subtract(grown[2], grown[1]) // 255, RIM_WINDOW_PX)
    rim = cv2.subtract(grown[0], shrunk[0])
    found = cv2.findNonZero(rim)
    if found is None:
        return mask
    xs, ys = found.reshape(-1, 2).T
    keep = (n_obj[ys, xs] > 0) & (n_bg[ys, xs] > 0)
    ys, xs = ys[keep], xs[keep]
    obj = obj[ys, xs] / n_obj[ys, xs, None]
    bg = bg[ys, xs] / n_bg[ys, xs, None]
    span = obj - bg
    along = np.einsum("ij,ij->i", img[ys, xs] - bg, span)
    out = mask.copy()
    out[ys, xs] = np.where(along >= 0.5 * np.maximum(np.einsum("ij,ij->i", span, span), 1e-6), 255, 0)
    return out


def _half_cover(crop, found, cx, cy, opts):
    """The region `found` (crop pixels) with its rim at half coverage (``_half_cover_step``): the component
    at crop pixel ``(cx, cy)``, holes filled; `found` itself if the point is lost."""
    bx, by, bw, bh = found.bbox
    margin = int(RIM_SAMPLE_PX[1] + RIM_WINDOW_PX) + 2
    x0, y0 = max(bx - margin, 0), max(by - margin, 0)
    x1, y1 = min(bx + bw + margin, crop.shape[1]), min(by + bh + margin, crop.shape[0])
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    mask[by - y0 : by - y0 + bh, bx - x0 : bx - x0 + bw] = found.filled
    redrawn = _half_cover_step(_blurred(crop[y0:y1, x0:x1], opts), mask)
    region = _pick(redrawn, cx - x0, cy - y0, opts.neighbourhood // 2, None)
    if region is None:
        return found
    return _shifted(_fill(region), x0, y0)


def _segment(crop, cx, cy, opts, too_large, prior=None, lab_ref=None, hsv_ref=None, block=1):
    """Segment the crop at crop pixel ``(cx, cy)`` (a crop pixel is `block` x `block` image pixels).

    Returns ``(filled, hsv_ref, lab_ref, threshold, why_too_large)``; ``filled``
    is None when no region is found at the point.
    """
    half = opts.neighbourhood // 2
    patch = crop[max(cy - half, 0) : cy + half + 1, max(cx - half, 0) : cx + half + 1]
    if hsv_ref is None:
        hsv_ref = _reference_hsv(cv2.cvtColor(patch, TO_HSV[opts.color_order]), min(cx, half), min(cy, half), half)
    if opts.tolerances is not None:
        candidates = [(_hsv_mask(cv2.cvtColor(crop, TO_HSV[opts.color_order]), hsv_ref, *opts.tolerances), None)]
        if lab_ref is None:
            lab_ref = _lab_reference(cv2.cvtColor(patch, TO_LAB[opts.color_order]), min(cx, half), min(cy, half), half)
    else:
        lab = _blurred_lab(crop, opts)
        if lab_ref is None:
            lab_ref = _lab_reference(lab, cx, cy, half)
        chroma = float(np.hypot(lab_ref[1] - 128.0, lab_ref[2] - 128.0))
        if opts.shading and chroma < LOW_CHROMA:
            raise SegmentationError(
                f"the clicked colour is grey (chroma {chroma:.0f} < {LOW_CHROMA:g}), so it has no hue to compare: "
                "use shading=False"
            )
        dist, scale = _lab_distance(lab, lab_ref, opts)
        ignore = _compare(dist, 255, cv2.CMP_EQ) if opts.shading else None
        if prior is not None and prior.limits is not None:  # tracking: near the previous threshold
            t = int(np.clip(_otsu(dist, 256, ignore), prior.limits[0] * scale, min(prior.limits[1] * scale, 254)))
            candidates = [(_compare(dist, t, cv2.CMP_LE), t)]
        else:
            candidates = _adaptive_masks(dist, ignore)
    found = why = level = None
    first_too_large = None
    for mask, t in candidates:
        region = _pick(_close(mask if prior is None else cv2.bitwise_and(mask, prior.allowed), opts.close_px),
                       cx, cy, half, prior)
        if region is None:
            break  # a lower threshold will not find more: keep what was found
        found, level = _fill(region), t
        why = too_large(found)
        if why is None:
            break
        first_too_large = first_too_large or (found, level, why)
    if why is None and first_too_large is not None and found.moments["m00"] * block * block < opts.min_area:
        # the near class split again only found a speck (a crop all of the object: its texture): the crop is full
        found, level, why = first_too_large
    if found is not None and why is None and opts.refine:
        bx, by, bw, bh = found.bbox
        full = np.zeros(crop.shape[:2], np.uint8)
        full[by : by + bh, bx : bx + bw] = found.filled
        region = _pick(_grabcut(crop, full), cx, cy, half, prior)
        if region is not None:
            found = _fill(region)
            why = too_large(found)
    threshold = None if found is None or level is None else level / scale
    return found, hsv_ref, lab_ref, threshold, why


def _pick(mask, cx, cy, half, prior):
    """The object's part of a colour mask: the component at the point, or the ones the prior says; None if empty."""
    if prior is not None:
        return _prior_region(mask, prior)
    seed = _seed(mask, cx, cy, half)
    return None if seed is None else _flood(mask, seed)


def _adaptive_masks(dist, ignore=None):
    """Pixels nearer than Otsu's threshold, then nearer than the near class's own Otsu threshold, ...

    Yields ``(mask, level)``; the next mask is computed only if asked for. Pixels set in
    `ignore` (at level 255) are left out of the thresholds.
    """
    below = 256
    for _ in range(OTSU_RETRIES + 1):
        t = min(_otsu(dist, below, ignore), 254)
        if below < 256 and (t < 1 or t >= below - 1):
            return  # the near class does not split
        yield _compare(dist, t, cv2.CMP_LE), t
        below = t + 1  # the near class: levels 0..t


def _region(image, offset, rect, found, refs, threshold, point, where, why, opts, stacklevel=3, near_px=0):
    """The ObjectRegion of a crop's result, or the SegmentationError that says why not; a region within
    `near_px` of the border (the nearest a star outline finds an edge) touches it."""
    hsv_ref, lab_ref = refs
    px, py = point
    x0, y0 = offset
    if found is None:
        raise SegmentationError(f"no region of the clicked colour (HSV {hsv_ref}) is found at point ({px:g}, {py:g})")
    if why is not None:
        raise SegmentationError(
            f"the region at point ({px:g}, {py:g}) {why.format(where=where)}, so it is not one object: "
            "give a roi around the object, click another point on it, or set the colour tolerances "
            "(hue_tol, sat_tol, val_tol)"
        )
    bx, by, bw, bh = found.bbox
    area = float(found.moments["m00"])
    if area < opts.min_area or len(found.outer) < 3:
        raise SegmentationError(
            f"the region at point ({px:g}, {py:g}) has {area:g} pixels, under min_area={opts.min_area:g}: "
            "click on the object or widen the colour tolerances"
        )
    touches = _touches(found, offset, rect, near_px)
    if touches:
        reach = f"comes within {near_px} px of (as near as the star outline can)" if near_px else "touches"
        warnings.warn(
            f"the object's region {reach} the border of {where}: its contour may be cut",
            RegionTouchesBorder,
            stacklevel=stacklevel,
        )
    full = np.zeros(image.shape[:2], bool)
    full[y0 + by : y0 + by + bh, x0 + bx : x0 + bx + bw] = found.filled > 0
    contour = found.outer + (x0, y0)
    m = found.moments
    centroid = (m["m10"] / area + bx + x0, m["m01"] / area + by + y0)
    return ObjectRegion(
        contour=contour,
        centroid=(float(centroid[0]), float(centroid[1])),
        mask=full,
        area=area,
        reference_hsv=hsv_ref,
        touches_border=bool(touches),
        reference_lab=tuple(float(v) for v in _lab_units(lab_ref)),
        threshold=threshold,
        bbox=(int(x0 + bx), int(y0 + by), int(bw), int(bh)),
    )


def extract_object(
    image,
    point,
    *,
    roi=None,
    color_order="bgr",
    hue_tol=None,
    sat_tol=None,
    val_tol=None,
    neighbourhood=5,
    close_px=1,
    smooth_px=1,
    l_weight=0.5,
    min_area=50.0,
    max_fill=0.85,
    refine=False,
    shading=False,
    star=False,
):
    """Segment the object under `point` by colour.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        The camera frame, BGR unless `color_order` says otherwise.
    point : (2,) array_like
        ``(x, y)`` on the object, full-image pixels.
    roi : (4,) array_like, optional
        ``(x, y, w, h)`` crop in full-image pixels; `point` must lie in it.
    color_order : {"bgr", "rgb"}
    hue_tol, sat_tol, val_tol : int, optional
        Fixed HSV tolerances that override the adaptive Lab rule when any is
        given (the others then default to 10, 80, 80). Hue in OpenCV units
        (0-90; 2 deg each), measured circularly and ignored when the clicked
        colour's saturation is under ``LOW_SATURATION``; saturation and value
        0-255.
    neighbourhood : int
        Side of the square around `point` whose median colour is the
        reference (odd; 1 means the pixel alone).
    close_px : int
        Radius of a morphological closing of the colour mask (0-20), which
        mends one-pixel notches left by sensor noise on the rim. Larger
        values can join parts that are apart (a cup's handle to its body).
    smooth_px : int
        Radius of a Gaussian blur (sigma ``SMOOTH_SIGMA * smooth_px``) applied before the Lab distance (0-10),
        against sensor noise. Not used with HSV tolerances.
    l_weight : float
        Weight of lightness against colour in the Lab distance (0-4); under
        1 it forgives shading.
    min_area : float
        Smallest plausible object, in pixels.
    max_fill : float
        Largest fraction of the image (or ROI) an object may fill (0.01-1).
    refine : bool
        Refine the edge with OpenCV's GrabCut, seeded from the colour mask
        (slower: tens of milliseconds).
    shading : bool
        Compare hue only (the angle in Lab's a*b* plane; greys never match),
        so the shaded side of a round, coloured object matches its lit side.
        Then a background of the same hue, however dull or dark, matches
        too: use it for shaded objects on differently coloured backgrounds.
    star : bool
        Replace the colour region by the star-shaped outline of strongest
        colour edges around it (:mod:`shapegrasp.outline`): for one round,
        shaded object (a fruit lit from one side) whose dark side the colour
        rule misses. Costs 13-16 ms for an object of 16,000 px in a 640x480
        frame, 60-80 ms for 80,000 px (``benchmarks/bench_segmentation.py``),
        11-15 ms a frame tracked. Not for objects touching others (the
        outline can follow their edges), nor for shapes that are not
        star-shaped about their centre (a C is closed), nor for ones longer
        than about 4:1 (IoU 0.96-0.99 at 4:1; 0.46-0.76 at 6:1, cut short
        where rays from the centre graze the long sides: no warning says
        so). No edge is found within 8 px of the image's or ROI's border,
        so an outline that near warns :class:`RegionTouchesBorder`. It
        must contain `point`. The first call compiles numba kernels (about
        6 s, once per machine).

    Returns
    -------
    ObjectRegion

    Raises
    ------
    InvalidInput
        A malformed image, point, ROI or option.
    SegmentationError
        No region matches at the point, it is smaller than `min_area`, or it
        fills more than `max_fill` of the image (ROI) or touches all four of
        its borders (the background, not an object); with `star`, the outline
        does not contain `point`.

    Warns
    -----
    RegionTouchesBorder
        The region touches the image or ROI border, so it may be cut.

    Notes
    -----
    The adaptive rule: the clicked colour is the median of the
    neighbourhood in CIE Lab; each pixel's distance to it is
    ``sqrt((l_weight dL*)^2 + da*^2 + db*^2)``; pixels nearer than Otsu's
    threshold of the distance histogram are kept. If the region at the
    point is then too large (see Raises), the near class is split again by
    its own Otsu threshold, up to ``OTSU_RETRIES`` times, before giving up.
    The rim (pixels within ``RIM_PX`` of the region's edge, either side) is
    then redrawn at half coverage: a mixed pixel's colour is the mix of the
    object's and the background's in proportion to its coverage, so a rim
    pixel is object when its colour, projected on the line from the local
    background colour to the local object colour (means of the pixels
    ``RIM_SAMPLE_PX`` outside and inside the edge), is at least halfway.
    """
    _check_image(image)
    opts = _options(color_order, hue_tol, sat_tol, val_tol, neighbourhood, close_px, smooth_px, l_weight,
                    min_area, max_fill, refine, shading, star)
    x0, y0, rw, rh = _check_roi(roi, image.shape)
    where = "the image" if roi is None else f"the roi {(x0, y0, rw, rh)}"
    px, py = _check_point(point, x0, y0, rw, rh, where)
    cx, cy = int(px) - x0, int(py) - y0
    crop = image[y0 : y0 + rh, x0 : x0 + rw]
    rect = (x0, y0, rw, rh)
    fast = _coarse_to_fine(crop, cx, cy, opts, rect)
    if fast is not None:
        found, hsv_ref, lab_ref, threshold, why, (wx, wy) = fast
        if why is None and opts.star:  # the outline round the fast region, in the crop
            found = _star(crop, _shifted(found, wx, wy), cx, cy, opts, (px, py))
            wx = wy = 0
            why = _too_large(found, (x0, y0), rect, opts.max_fill)
        return _region(image, (x0 + wx, y0 + wy), rect, found, (hsv_ref, lab_ref), threshold, (px, py), where, why,
                       opts, near_px=STAR_BORDER_PX if opts.star else 0)
    def too_large(f):
        return _too_large(f, (x0, y0), rect, opts.max_fill)

    found, hsv_ref, lab_ref, threshold, why = _segment(crop, cx, cy, opts, too_large)
    if found is not None and why is None and opts.tolerances is None:
        found = _half_cover(crop, found, cx, cy, opts)
        why = too_large(found)
    if found is not None and why is None and opts.star:
        found = _star(crop, found, cx, cy, opts, (px, py))
        why = too_large(found)
    return _region(image, (x0, y0), rect, found, (hsv_ref, lab_ref), threshold, (px, py), where, why, opts,
                   near_px=STAR_BORDER_PX if opts.star else 0)


def _star(crop, found, cx, cy, opts, point, allowed=None):
    """The region replaced by its star-shaped edge outline (within `allowed`, a uint8 crop mask, if given)."""
    bx, by, bw, bh = found.bbox
    region = np.zeros(crop.shape[:2], np.uint8)
    region[by : by + bh, bx : bx + bw] = found.filled
    outline = star_outline(crop, region, (cx, cy), to_lab=TO_LAB[opts.color_order])
    if outline is not None and allowed is not None:
        outline = cv2.bitwise_and(outline, allowed)
    if outline is None or not outline[cy, cx]:
        raise SegmentationError(
            f"the star outline round the region at point ({point[0]:g}, {point[1]:g}) does not contain the "
            "point: use star=False, or give a roi around the object"
        )
    _, labels = cv2.connectedComponents(outline, connectivity=4)
    return _fill((labels == labels[cy, cx]).astype(np.uint8))


def _coarse_to_fine(crop, cx, cy, opts, rect):
    """The adaptive rule on a large crop, fast: threshold and region found at a lower resolution,
    then the region redone at full resolution in a window around it.

    Returns ``_segment``'s results and the window's corner in the crop, or None when the crop is
    small, the options need the whole crop (HSV tolerances, GrabCut), or the coarse pass is not
    conclusive (no region, a region too large, or one that reaches the window's edge): the
    caller then segments the whole crop.
    """
    rh, rw = crop.shape[:2]
    need = np.sqrt(rw * rh / COARSE_PX)
    factor = 1 << int(np.ceil(np.log2(need))) if need > 1.0 else 1  # a power of 2: halvings are fast
    sw, sh = rw // factor, rh // factor
    if factor < 2 or opts.tolerances is not None or opts.refine or min(sw, sh) < 32:
        return None
    half, pad = opts.neighbourhood // 2, opts.neighbourhood // 2 + opts.smooth_px
    px0, py0 = max(cx - pad, 0), max(cy - pad, 0)
    patch = crop[py0 : cy + pad + 1, px0 : cx + pad + 1]
    lab_ref = _lab_reference(_blurred_lab(patch, opts), cx - px0, cy - py0, half)
    hsv_ref = _reference_hsv(cv2.cvtColor(patch, TO_HSV[opts.color_order]), cx - px0, cy - py0, half)
    small = crop[: sh * factor, : sw * factor]
    for _ in range(factor.bit_length() - 1):  # halve, averaging 2x2 blocks (OpenCV's fast INTER_AREA case)
        small = cv2.resize(small, (small.shape[1] // 2, small.shape[0] // 2), interpolation=cv2.INTER_AREA)
    scx, scy = min(cx // factor, sw - 1), min(cy // factor, sh - 1)
    coarse, _, _, threshold, why = _segment(
        small, scx, scy, opts, lambda f: _too_large(f, (0, 0), (0, 0, sw, sh), opts.max_fill), lab_ref=lab_ref,
        block=factor,
    )
    if coarse is None or why is not None or threshold is None:
        return None
    bx, by, bw, bh = coarse.bbox
    margin = 2 * factor + opts.close_px + opts.smooth_px + 2
    wx0, wy0 = max(bx * factor - margin, 0), max(by * factor - margin, 0)
    wx1, wy1 = min((bx + bw) * factor + margin, rw), min((by + bh) * factor + margin, rh)
    window = crop[wy0:wy1, wx0:wx1]
    near = _compare(_distance_units(_blurred_lab(window, opts), lab_ref, opts), threshold,
                       cv2.CMP_LE)
    region = _pick(_close(near, opts.close_px), cx - wx0, cy - wy0, half, None)
    if region is None:
        return None
    found = _half_cover(window, _fill(region), cx - wx0, cy - wy0, opts)
    fx, fy, fw, fh = found.bbox
    if (fx == 0 and wx0 > 0) or (fy == 0 and wy0 > 0) or (fx + fw == wx1 - wx0 and wx1 < rw) \
            or (fy + fh == wy1 - wy0 and wy1 < rh):
        return None  # the region goes on beyond the window
    why = _too_large(found, (rect[0] + wx0, rect[1] + wy0), rect, opts.max_fill)
    return found, hsv_ref, lab_ref, threshold, why, (wx0, wy0)


@dataclass(frozen=True)
class _Prior:
    allowed: np.ndarray  # uint8: where the object may be now (previous mask grown)
    core: np.ndarray  # uint8: where it surely still is (previous mask shrunk)
    previous: np.ndarray  # uint8: the previous mask
    limits: tuple  # (lo, hi) Lab-distance threshold range around the previous one, or None


def _prior_region(mask, prior):
    """The object from a colour mask and the prior: the core, and the parts of `mask` connected to it.

    The core (the previous object shrunk by the largest step) is object whatever its colour
    now: a finger over the object or a shadow on it hide or darken it, they do not remove it.
    An occluder over the object (a finger or shadow reaching into the core) hides the previous
    object's pixels it covers, out to the previous edge: they stay object while it stays, so
    the edge under it is not eaten a step a frame. An occluder that only reaches into the band
    (a fingertip pushing the edge in) does not: there the edge follows the colour.
    One flood fill in the common case (a connected core); connected components otherwise.
    """
    core_px = cv2.countNonZero(prior.core)
    matched = cv2.countNonZero(cv2.bitwise_and(mask, prior.core))
    if core_px == 0 or matched < MIN_CORE_MATCH * core_px:
        return None  # the object is gone (or hidden) rather than covered in part
    if matched < core_px:  # something covers part of the core
        hidden = cv2.bitwise_and(prior.previous, cv2.bitwise_not(mask))
        _, labels = cv2.connectedComponents(hidden, connectivity=4)
        over = np.unique(labels[cv2.bitwise_and(hidden, prior.core) > 0])
        mask = cv2.bitwise_or(mask, np.isin(labels, over[over > 0]).astype(np.uint8) * 255)
    mask = cv2.bitwise_or(mask, prior.core)
    first = int(np.argmax(prior.core))  # a core pixel
    h, w = mask.shape
    region = _flood(mask, (first % w, first // w))
    if not cv2.countNonZero(cv2.bitwise_and(prior.core, cv2.bitwise_not(region))):
        return region
    _, labels = cv2.connectedComponents(mask, connectivity=4)
    keep = np.unique(labels[prior.core > 0])
    return np.isin(labels, keep[keep > 0]).astype(np.uint8) * 255


def _window(bbox, margin, rect, max_window_px):
    """The tracking window ``(x0, y0, x1, y1)`` round `bbox` grown by `margin`, within `rect`, and the power of 2
    it is shrunk by to hold at most `max_window_px` pixels."""
    bx, by, bw, bh = bbox
    fx, fy, fw, fh = rect
    x0, y0 = max(bx - margin, fx), max(by - margin, fy)
    x1, y1 = min(bx + bw + margin, fx + fw), min(by + bh + margin, fy + fh)
    if x1 <= x0 or y1 <= y0:
        raise SegmentationError(f"the previous region {bbox} lies outside the frame or roi")
    need = np.sqrt((x1 - x0) * (y1 - y0) / max_window_px)
    factor = 1 << int(np.ceil(np.log2(need))) if need > 1.0 else 1  # a power of 2: halvings are fast
    return x0, y0, x1, y1, factor


def track_object(frame, previous, *, margin_px=None, max_step_px=None, max_window_px=100_000, roi=None, **seg):
    """Segment the object in a new frame, with the previous region as a prior.

    The loop's call: ``region = track_object(frame, region, **seg)`` each
    frame, starting from the :func:`extract_object` of the click; after a
    :class:`SegmentationError` the caller decides (stop, or click again).

    Contract:

    * Only a window around ``previous.bbox`` grown by `margin_px` is
      processed, so the cost depends on the object's size, not the frame's
      (a 4K frame costs what a small one does: ~2 ms, see
      ``benchmarks/bench_segmentation.py``).
    * The clicked colour is ``previous``'s (no new click is needed); the
      adaptive threshold is recomputed in the window (lighting may change).
    * The object's edge can move by at most `max_step_px` pixels per frame
      (in x and in y): pixels farther from the previous mask are never
      taken, so a same-coloured neighbour or background cannot swallow it
      in one frame (one touching it for many frames still can, a step at a
      time).
    * The previous mask shrunk by `max_step_px` (the core) is object whatever
      its colour now, and so is every part of the colour mask connected to
      it: a finger over the object or a shadow on it hide or darken it but
      neither splits nor shrinks it; the edge is found by colour in the band
      between the shrunk and the grown previous mask. An occluder that
      reaches into the core (a finger across the object, a deep shadow on
      it) also keeps the previous object's pixels it covers, out to the
      previous edge, for as long as it stays: the edge under it is not eaten
      a step a frame. So the object must not
      move or shrink faster than `max_step_px` a frame. When less than
      ``MIN_CORE_MATCH`` of the core still matches the colour, the object is
      lost (a SegmentationError), not kept by the prior alone. When more
      than ``CLIPPED_SHARE`` (10%) of the region's outline runs along that
      limit, :class:`~shapegrasp.errors.TrackingClipped` warns: the object
      jumped further (an ellipse moved 30 px with a 16 px limit: IoU 0.82,
      16% of its outline there), or a neighbour of its colour touches it.
    * The colour threshold is Otsu's in the window, kept within a factor
      ``THRESHOLD_DRIFT`` of the previous frame's (a finger or shadow
      entering the window changes the histogram, not the object).
    * With ``star=True`` the window is widened if need be, so that the
      outline's edges are measured beyond the farthest the object may reach
      (the outline finds no edge within 8 px of the window's edge).
    * The result is a full :class:`ObjectRegion` in full-frame pixels, with
      the checks of :func:`extract_object` (too small, too large for the
      frame or `roi`); :class:`RegionTouchesBorder` warns only when the
      region reaches the frame's (or `roi`'s) border, not the window's.
    * `frame` and `previous` are not modified.

    Parameters
    ----------
    frame : (H, W, 3) uint8 ndarray
    previous : ObjectRegion
        The region in the previous frame (from :func:`extract_object` or
        this function), in the same frame size.
    margin_px : int, optional
        Window margin around the previous bounding box; default
        ``max_step_px + 8`` (the farthest the object may reach, and a ring of background).
    max_step_px : int, optional
        Largest motion of the edge between frames; default
        ``max(4, 0.1 * sqrt(previous.area))``.
    max_window_px : int
        Largest window processed at full resolution, in pixels; a larger
        window (a large object in a large frame) is first halved, as many
        times as needed to fit, which bounds the cost (the contour is then
        accurate to the block size, as on a smaller camera).
    roi : (4,) array_like, optional
        Limits the window to this ``(x, y, w, h)``.
    **seg
        The options of :func:`extract_object` (tolerances, ``close_px``, ...).

    Returns
    -------
    ObjectRegion

    Raises
    ------
    InvalidInput
        A malformed frame or option, or a `previous` of another frame size.
    SegmentationError
        The object is not found near its previous place.
    """
    _check_image(frame)
    if not isinstance(previous, ObjectRegion):
        raise InvalidInput(f"previous must be an ObjectRegion, got {type(previous).__name__}")
    if previous.mask.shape != frame.shape[:2]:
        raise InvalidInput(f"previous is a region of a {previous.mask.shape[::-1]} frame, this frame is "
                           f"{frame.shape[1::-1]}")
    unknown = set(seg) - _SEG_KEYS
    if unknown:
        raise InvalidInput(f"'{sorted(unknown)[0]}' is not a segmentation option, must be one of "
                           f"{', '.join(sorted(_SEG_KEYS))}")
    opts = _options(**{**_SEG_DEFAULTS, **seg})
    step = max(4, int(round(0.1 * np.sqrt(max(previous.area, 1.0))))) if max_step_px is None \
        else _check_int("max_step_px", max_step_px, 1, 10_000)
    margin = step + 8 if margin_px is None else _check_int("margin_px", margin_px, 1, 100_000)
    max_window_px = _check_int("max_window_px", max_window_px, 10_000, 10**9)
    fx, fy, fw, fh = _check_roi(roi, frame.shape)
    x0, y0, x1, y1, factor = _window(previous.bbox, margin, (fx, fy, fw, fh), max_window_px)
    while opts.star and margin < step + (STAR_BORDER_PX + 2) * factor:
        # the star outline finds no edge within STAR_BORDER_PX (window) px of the window's edge: leave room
        margin = step + (STAR_BORDER_PX + 2) * factor
        x0, y0, x1, y1, factor = _window(previous.bbox, margin, (fx, fy, fw, fh), max_window_px)
    if factor > 1:  # a large object: work at 1/factor resolution, as on a smaller camera
        x1 = x0 + max((x1 - x0) // factor, 1) * factor  # whole blocks: OpenCV's fast INTER_AREA path
        y1 = y0 + max((y1 - y0) // factor, 1) * factor
    crop = frame[y0:y1, x0:x1]
    size = (x1 - x0, y1 - y0)
    scale = 1.0 / factor
    c = factor // 2  # the previous mask sampled at block centres (a resize of the full window costs more)
    prev = np.ascontiguousarray(previous.mask[y0 + c : y1 : factor, x0 + c : x1 : factor]).view(np.uint8)
    prev = _compare(prev, 0, cv2.CMP_GT)
    for _ in range(factor.bit_length() - 1):  # halve, averaging 2x2 blocks (OpenCV's fast INTER_AREA case)
        crop = cv2.resize(crop, (crop.shape[1] // 2, crop.shape[0] // 2), interpolation=cv2.INTER_AREA)
    step_s = max(1.0, step * scale)
    # grown and shrunk by `step` px in x and y (a square kernel: separable, so cheap at any size)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * int(round(step_s)) + 1,) * 2)
    allowed = cv2.dilate(prev, kernel)
    core = cv2.erode(prev, kernel)
    if not cv2.countNonZero(core):
        core = prev
        if not cv2.countNonZero(core):
            raise SegmentationError(f"the previous region {previous.bbox} lies outside the frame or roi")
    limits = None if previous.threshold is None else (previous.threshold / THRESHOLD_DRIFT,
                                                      previous.threshold * THRESHOLD_DRIFT)
    prior = _Prior(allowed=allowed, core=core, previous=prev, limits=limits)
    cx = int(round((previous.centroid[0] - x0 + 0.5) * scale - 0.5))
    cy = int(round((previous.centroid[1] - y0 + 0.5) * scale - 0.5))
    if not (0 <= cx < core.shape[1] and 0 <= cy < core.shape[0] and core[cy, cx]):
        cy, cx = np.unravel_index(int(np.argmax(core)), core.shape)  # any core pixel: only the HSV reference uses it
    lab_ref = _lab_8bit(previous.reference_lab)
    rect = (fx, fy, fw, fh)
    def too_large(f):
        return _too_large(f, (x0, y0), rect, opts.max_fill, scale, size)

    found, _, lab_ref, threshold, why = _segment(crop, int(cx), int(cy), opts, too_large, prior=prior,
                                                 lab_ref=lab_ref, hsv_ref=previous.reference_hsv, block=factor)
    if found is not None and why is None and opts.star:
        found = _star(crop, found, int(cx), int(cy), opts, previous.centroid, allowed=allowed)
        why = too_large(found)
    if found is not None and why is None:
        share = _on_limit(found, allowed)
        if share > CLIPPED_SHARE:
            warnings.warn(TrackingClipped(
                f"{100 * share:.0f}% of the tracked region's outline lies on its motion limit ({step} px from the "
                "previous region): the object moved further than max_step_px a frame and is cut, or a neighbour of "
                "its colour touches it; give a larger max_step_px, or find it again with extract_object"),
                stacklevel=2)
    if found is not None and scale < 1.0:
        found = _upscale(found, scale, size)
    where = "the frame" if roi is None else f"the roi {rect}"
    point = (previous.centroid[0], previous.centroid[1])
    return _region(frame, (x0, y0), rect, found, (previous.reference_hsv, lab_ref), threshold, point, where, why,
                   opts, near_px=STAR_BORDER_PX * factor if opts.star else 0)


def _on_limit(found, allowed):
    """The share of `found`'s outline pixels that lie on the edge of `allowed` (tracking's motion limit; the
    crop's border is no edge of it)."""
    bx, by, bw, bh = found.bbox
    region = np.zeros(allowed.shape, np.uint8)
    region[by : by + bh, bx : bx + bw] = found.filled
    ring = np.ones((3, 3), np.uint8)
    outline = cv2.subtract(region, cv2.erode(region, ring))
    edge = cv2.subtract(allowed, cv2.erode(allowed, ring))
    total = cv2.countNonZero(outline)
    return cv2.countNonZero(cv2.bitwise_and(outline, edge)) / total if total else 0.0


def _lab_8bit(ref):
    return (ref[0] / L_UNIT, ref[1] + 128.0, ref[2] + 128.0)


_SEG_DEFAULTS = {
    "color_order": "bgr", "hue_tol": None, "sat_tol": None, "val_tol": None, "neighbourhood": 5, "close_px": 1,
    "smooth_px": 1, "l_weight": 0.5, "min_area": 50.0, "max_fill": 0.85, "refine": False,
    "shading": False, "star": False,
}
_SEG_KEYS = set(_SEG_DEFAULTS)
