"""Contours: the project's conventions, loading and validation.

Conventions (the whole project keeps to them)
---------------------------------------------
* A contour is an ``(N, 2) float64`` array of image ``(x, y)`` pixel
  coordinates, in the order OpenCV uses: ``x`` grows to the right, ``y``
  grows downwards. The polygon is closed implicitly (the last point joins
  the first); its direction and start point carry no meaning.
* An angle ``theta`` is measured at a centre ``(x0, y0)`` as
  ``atan2(y - y0, x - x0)``, in degrees in ``[0, 360)``. Because image ``y``
  points down, increasing ``theta`` turns **clockwise on the screen**:
  0 deg points right, 90 deg points down, 180 deg left, 270 deg up. This is
  the paper's equation (1) applied literally to image coordinates.
* Images are ``(H, W, 3) uint8`` in BGR order (OpenCV's) unless a function
  says otherwise.
* Coordinates lie in ``[-COORD_LIMIT, COORD_LIMIT]`` = +-100,000 px (25 times
  a 4K frame's width), so the work on a contour stays bounded; a contour
  outside that range is an InvalidInput, not an out-of-memory crash.
"""

import json
import math
from pathlib import Path

import cv2
import numpy as np

from . import kernels
from ._files import existing_file
from .errors import InvalidInput

__all__ = ["read_mask", "resample", "perimeter", "as_contour", "load_contour", "validate_contour", "canonical",
           "contour_area", "contains", "wrap_deg"]

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"}
COORD_LIMIT = 1e5  # (px) largest |x| or |y| of a contour point
MAX_POINTS = 1_000_000  # most points in a contour


def as_contour(points, name="contour"):
    """Return `points` as a new ``(N, 2) float64`` contour, checked.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 1, 2)
        Polygon vertices in image pixels. OpenCV's ``(N, 1, 2)`` layout is
        accepted.
    name : str
        What to call the argument in error messages.

    Returns
    -------
    contour : (N, 2) float64 ndarray
        A copy; the input is never modified.

    Raises
    ------
    InvalidInput
        Fewer than 3 or more than ``MAX_POINTS`` points, a wrong shape,
        non-finite values, coordinates beyond ``COORD_LIMIT`` or zero area.

    Examples
    --------
    >>> as_contour([[0, 0], [4, 0], [0, 3]]).shape
    (3, 2)
    >>> as_contour([[0, 0], [1, 1], [2, 2]])
    Traceback (most recent call last):
    ...
    shapegrasp.errors.InvalidInput: contour has zero area: collinear or repeated points, or a figure eight
    >>> as_contour([[0, 0], [1e9, 0], [0, 1e9]])
    Traceback (most recent call last):
    ...
    shapegrasp.errors.InvalidInput: contour has coordinates up to 1e+09 px, must lie within +-100000 px
    """
    return _checked(points, name)[0]


def _checked(points, name, center=(math.nan, math.nan)):
    """:func:`as_contour`'s contour, and where `center` lies (1 inside, 0 on the edge, -1 outside): one
    compiled pass checks the coordinates, the area and the centre."""
    try:
        arr = np.array(points, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"{name} must be a sequence of [x, y] pairs of numbers") from None
    if arr.ndim == 3 and arr.shape[1] == 1:
        arr = np.ascontiguousarray(arr[:, 0, :])
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidInput(f"{name} must have shape (N, 2), got {arr.shape}")
    if len(arr) < 3:
        raise InvalidInput(f"{name} needs at least 3 points, got {len(arr)}")
    if len(arr) > MAX_POINTS:
        raise InvalidInput(f"{name} has {len(arr)} points, at most {MAX_POINTS} are allowed")
    top, area, where = kernels.contour_check(arr, center[0], center[1])
    if not math.isfinite(top):
        raise InvalidInput(f"{name} has non-finite (NaN or infinite) coordinates")
    if top > COORD_LIMIT:
        raise InvalidInput(f"{name} has coordinates up to {top:g} px, must lie within +-{COORD_LIMIT:g} px")
    if area <= 1e-9:
        raise InvalidInput(f"{name} has zero area: collinear or repeated points, or a figure eight")
    return arr, where


def wrap_deg(angle_deg):
    """An angle, or a difference of two, wrapped to ``[-180, 180)`` degrees (a float).

    >>> wrap_deg(350.0), wrap_deg(-190.0), wrap_deg(180.0)
    (-10.0, 170.0, -180.0)
    """
    return float((angle_deg + 180.0) % 360.0 - 180.0)


def contour_area(contour):
    """Area enclosed by `contour`, in square pixels (shoelace formula).

    Examples
    --------
    >>> contour_area(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]))
    4.0
    """
    return float(kernels.polygon_area(np.ascontiguousarray(np.reshape(contour, (-1, 2)), dtype=np.float64)))


def contains(contour, point):
    """Whether `point` ``(x, y)`` lies strictly inside `contour`."""
    pts = np.ascontiguousarray(np.asarray(contour, dtype=np.float64).reshape(-1, 2))
    return kernels.point_in_polygon(pts, float(point[0]), float(point[1])) > 0


def validate_contour(contour, center, name="contour"):
    """Check `contour` and that `center` lies inside it.

    The polar transform needs its origin inside the contour (the paper's
    section IV-B limitation).

    Returns
    -------
    contour : (N, 2) float64 ndarray
        A copy, in :func:`canonical` form (the same polygon, perhaps
        reversed and started at another vertex).
    """
    contour, where = _checked(contour, name, (float(center[0]), float(center[1])))
    if where <= 0:
        raise InvalidInput(
            f"the centre ({center[0]:.1f}, {center[1]:.1f}) is not inside the {name}: "
            "the polar transform needs its origin inside both contours"
        )
    return canonical(contour)


def canonical(contour):
    """`contour` as one canonical polygon: running the way OpenCV's outer contours do (counter-clockwise on
    the screen) from its top-most, then left-most vertex (where ``cv2.findContours``' raster scan starts).
    Itself when it is already so, else a new array.

    A contour's direction and start carry no meaning, but the selection's coarse pass keeps every other
    densified point in their order, so the two directions, or two starts, of one polygon gave different
    grasps (on a drawn ellipse: spread 38.5 or 44 deg, predicted reductions 14.5 or 13.7 px^2). The
    selection takes every contour this way first, so that one polygon gives one grasp.

    >>> square = np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]])
    >>> canonical(square) is square
    True
    >>> canonical(np.roll(square[::-1], 1, axis=0)).tolist() == square.tolist()
    True
    """
    x, y = contour[:, 0], contour[:, 1]
    twice_area = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))  # > 0: clockwise on the screen
    out = contour[::-1] if twice_area > 0 else contour
    first = int(np.lexsort((out[:, 0], out[:, 1]))[0])  # the least y, then the least x (the first such point)
    if out is contour and first == 0:
        return contour
    return np.ascontiguousarray(np.roll(out, -first, axis=0))


BINARY_FRACTION = 0.9  # a mask image: at least this share of its pixels black (0) or its brightest value


def read_mask(path, name="mask image"):
    """A binary mask from an image file: nonzero inside.

    Raises
    ------
    InvalidInput
        The file is missing or unreadable, or it is not a mask: fewer than
        90% of its pixels are black or at its brightest value (a photo, say).
    """
    path = existing_file(path, name)  # checked first: OpenCV would print its own warning on stderr
    mask = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if mask is None or mask.size == 0:
        raise InvalidInput(f"{name} '{path}' cannot be read")
    top = int(mask.max())
    two_level = np.count_nonzero((mask == 0) | (mask == top)) / mask.size
    if top == 0 or two_level < BINARY_FRACTION:
        raise InvalidInput(f"{name} '{path}' is not a binary mask (black outside, white inside): only "
                           f"{100 * two_level:.0f}% of its pixels are black or white" if top else
                           f"{name} '{path}' has no nonzero pixels")
    return mask


def mask_contour(mask, name="mask"):
    """Outer contour of the largest nonzero region of a binary mask.

    Parameters
    ----------
    mask : (H, W) array_like
        Nonzero inside.

    Returns
    -------
    contour : (N, 2) float64 ndarray
    """
    mask = np.asarray(mask)
    if mask.ndim == 3:
        mask = mask.max(axis=2)
    if mask.ndim != 2 or mask.size == 0:
        raise InvalidInput(f"{name} must be a non-empty 2-D image, got shape {mask.shape}")
    binary = (mask != 0).astype(np.uint8)
    found, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not found:
        raise InvalidInput(f"{name} has no nonzero pixels")
    largest = max(found, key=cv2.contourArea)
    return as_contour(largest, name)


def load_contour(source):
    """Load a contour from a file or an array.

    Parameters
    ----------
    source : str, Path or array_like
        * a JSON file holding ``[[x, y], ...]`` or ``{"points": [[x, y], ...]}``;
        * a binary mask image (nonzero inside; the largest region is used);
        * an ``(N, 2)`` array of image pixels.

    Returns
    -------
    contour : (N, 2) float64 ndarray

    Raises
    ------
    InvalidInput
        An unreadable file, an unknown format, or an invalid contour.
    """
    if not isinstance(source, (str, Path)):
        return as_contour(source)
    path = existing_file(source, "contour file")
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InvalidInput(f"contour file '{path}' is not valid JSON: {exc}") from None
        except (ValueError, RecursionError):  # a number of over 4300 digits, or nesting too deep to parse
            raise InvalidInput(f"contour file '{path}' is not a contour: numbers too long or nesting too deep "
                               "(give [[x, y], ...] pairs)") from None
        if isinstance(data, dict):
            if "points" not in data:
                raise InvalidInput(f"contour file '{path}' is an object without a 'points' field")
            data = data["points"]
        return as_contour(data, f"contour in '{path}'")
    if suffix in IMAGE_SUFFIXES:
        return mask_contour(read_mask(path), f"mask '{path}'")
    raise InvalidInput(
        f"contour file '{path}' has an unknown type '{suffix}', must be .json or an image "
        f"({', '.join(sorted(IMAGE_SUFFIXES))})"
    )


def resample(contour, n):
    """`n` points evenly spaced along the closed polygon `contour` (from its first point).

    Examples
    --------
    >>> resample(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]), 8)[:3].tolist()
    [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]
    """
    p = np.asarray(contour, float)
    closed = np.vstack([p, p[:1]])
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    s = np.linspace(0.0, d[-1], int(n), endpoint=False)
    return np.column_stack([np.interp(s, d, closed[:, 0]), np.interp(s, d, closed[:, 1])])


def perimeter(contour):
    """Length of the closed polygon (px)."""
    p = np.asarray(contour, float)
    step = np.concatenate((p[1:], p[:1])) - p
    return float(np.sqrt(np.einsum("ij,ij->i", step, step)).sum())
