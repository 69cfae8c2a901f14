"""Object segmentation by colour (section III-A of the paper).

The user gives a point on the object (and optionally a crop). The pixels
whose HSV colour is close to the colour around that point are selected, the
connected region containing the point is kept, its holes are filled, and
its outer contour and centroid are returned.

Images are ``(H, W, 3) uint8`` in BGR order by default (OpenCV's); pass
``color_order="rgb"`` for RGB. Points and ROIs are full-image pixels
``(x, y)`` and ``(x, y, w, h)``; every returned coordinate is in full-image
pixels too, whatever the crop.
"""

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .errors import InvalidInput, RegionTouchesBorder, SegmentationError

__all__ = ["ObjectRegion", "extract_object", "read_image"]

LOW_SATURATION = 40  # below this saturation, hue is noise and is not compared
CONVERSIONS = {"bgr": cv2.COLOR_BGR2HSV, "rgb": cv2.COLOR_RGB2HSV}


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
        The colour matched (OpenCV HSV: hue 0-179, saturation and value 0-255).
    touches_border : bool
        Whether the region touches the image or ROI border.
    """

    contour: np.ndarray = field(repr=False)
    centroid: tuple
    mask: np.ndarray = field(repr=False)
    area: float
    reference_hsv: tuple
    touches_border: bool


def read_image(path):
    """Read an image file as ``(H, W, 3) uint8`` BGR, or raise InvalidInput."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"image '{path}' does not exist")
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
        x, y, rw, rh = (int(round(float(v))) for v in roi)
    except (TypeError, ValueError):
        raise InvalidInput(f"roi must be four numbers (x, y, w, h), got {roi!r}") from None
    if rw <= 0 or rh <= 0 or x < 0 or y < 0 or x + rw > w or y + rh > h:
        raise InvalidInput(f"roi {(x, y, rw, rh)} must have positive size and lie inside the {w}x{h} image")
    return x, y, rw, rh


def _reference_hsv(hsv, px, py, half):
    """Median colour of the neighbourhood, hue taken circularly."""
    patch = hsv[max(py - half, 0) : py + half + 1, max(px - half, 0) : px + half + 1].reshape(-1, 3).astype(int)
    h_ref = int(hsv[py, px, 0])
    shifted = (patch[:, 0] - h_ref + 90) % 180  # put the clicked hue mid-range
    hue = int(round(np.median(shifted))) + h_ref - 90
    return hue % 180, int(np.median(patch[:, 1])), int(np.median(patch[:, 2]))


def _colour_mask(hsv, ref, hue_tol, sat_tol, val_tol):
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


def extract_object(
    image,
    point,
    *,
    roi=None,
    color_order="bgr",
    hue_tol=10,
    sat_tol=80,
    val_tol=80,
    neighbourhood=5,
    close_px=2,
    min_area=50.0,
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
    hue_tol : int
        Largest hue difference kept, in OpenCV hue units (0-179; 2 deg each),
        measured circularly. Hue is ignored when the reference colour's
        saturation is under ``LOW_SATURATION`` (greys, whites).
    sat_tol, val_tol : int
        Largest saturation and value differences kept (0-255).
    neighbourhood : int
        Side of the square around `point` whose median colour is the
        reference (odd; 1 means the pixel alone).
    close_px : int
        Radius of a morphological closing applied to the colour mask, which
        mends one- or two-pixel notches left by highlights on the rim. 0
        turns it off.
    min_area : float
        Smallest plausible object, in pixels.

    Returns
    -------
    ObjectRegion

    Raises
    ------
    InvalidInput
        A malformed image, point, ROI or option.
    SegmentationError
        No region matches at the point, or it is smaller than `min_area`.

    Warns
    -----
    RegionTouchesBorder
        The region touches the image or ROI border, so it may be cut.
    """
    _check_image(image)
    if color_order not in CONVERSIONS:
        raise InvalidInput(f"{color_order!r} is not a valid color_order, must be one of 'bgr', 'rgb'")
    for name, value, top in (("hue_tol", hue_tol, 90), ("sat_tol", sat_tol, 255), ("val_tol", val_tol, 255)):
        if not isinstance(value, (int, np.integer)) or not 0 <= value <= top:
            raise InvalidInput(f"{name} must be an integer in [0, {top}], got {value!r}")
    if not isinstance(neighbourhood, (int, np.integer)) or neighbourhood < 1 or neighbourhood % 2 == 0:
        raise InvalidInput(f"neighbourhood must be a positive odd integer, got {neighbourhood!r}")
    x0, y0, rw, rh = _check_roi(roi, image.shape)
    try:
        px, py = (float(v) for v in point)
    except (TypeError, ValueError):
        raise InvalidInput(f"point must be two numbers (x, y), got {point!r}") from None
    if not (np.isfinite(px) and np.isfinite(py)):
        raise InvalidInput(f"point must be finite, got {point!r}")
    where = "the image" if roi is None else f"the roi {(x0, y0, rw, rh)}"
    if not (x0 <= px < x0 + rw and y0 <= py < y0 + rh):
        raise InvalidInput(f"point ({px:g}, {py:g}) lies outside {where}")
    cx, cy = int(px) - x0, int(py) - y0

    crop = image[y0 : y0 + rh, x0 : x0 + rw]
    hsv = cv2.cvtColor(crop, CONVERSIONS[color_order])
    ref = _reference_hsv(hsv, cx, cy, neighbourhood // 2)
    mask = _colour_mask(hsv, ref, int(hue_tol), int(sat_tol), int(val_tol))
    if close_px:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * close_px + 1, 2 * close_px + 1))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)

    seed = _seed(mask, cx, cy, neighbourhood // 2)
    if seed is None:
        raise SegmentationError(f"no region of the colour HSV {ref} is found at point ({px:g}, {py:g})")
    flood = np.zeros((rh + 2, rw + 2), np.uint8)
    cv2.floodFill(mask, flood, seed, 255, 0, 0, 4 | cv2.FLOODFILL_MASK_ONLY | (255 << 8))
    region = flood[1:-1, 1:-1]
    found, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outer = max(found, key=len)
    bx, by, bw, bh = cv2.boundingRect(outer)
    filled = np.zeros((bh, bw), np.uint8)  # holes filled, within the bounding box
    cv2.drawContours(filled, [outer], -1, 255, thickness=cv2.FILLED, offset=(-bx, -by))
    m = cv2.moments(filled, binaryImage=True)
    area = float(m["m00"])
    if area < min_area or len(outer) < 3:
        raise SegmentationError(
            f"the region at point ({px:g}, {py:g}) has {area:g} pixels, under min_area={min_area:g}: "
            "click on the object or widen the colour tolerances"
        )
    touches = bx == 0 or by == 0 or bx + bw == rw or by + bh == rh
    if touches:
        warnings.warn(
            f"the object's region touches the border of {where}: its contour may be cut",
            RegionTouchesBorder,
            stacklevel=2,
        )
    full = np.zeros(image.shape[:2], bool)
    full[y0 + by : y0 + by + bh, x0 + bx : x0 + bx + bw] = filled > 0
    contour = outer[:, 0, :].astype(np.float64) + (x0, y0)
    centroid = (m["m10"] / area + bx + x0, m["m01"] / area + by + y0)
    return ObjectRegion(
        contour=contour,
        centroid=(float(centroid[0]), float(centroid[1])),
        mask=full,
        area=area,
        reference_hsv=ref,
        touches_border=bool(touches),
    )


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
