"""How close a contour is to the desired one.

* ``iou``: area of intersection over area of union of the two polygons;
* ``chamfer``: the symmetric mean distance from each contour's points to
  the other contour's nearest point, px (divide by the scale for mm).
"""

import cv2
import numpy as np

from .contours import perimeter, resample

__all__ = ["iou", "chamfer", "squared_distances"]


def iou(a, b, scale=2.0):
    """Intersection over union of two polygons (``(N, 2)`` image px), rasterised at ``1/scale`` px.

    Examples
    --------
    >>> square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    >>> round(iou(square, square + (5, 0), scale=4.0), 1)  # exactly 1/3; the raster edges add a little
    0.3
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    lo = np.floor(np.minimum(a.min(axis=0), b.min(axis=0))) - 1
    hi = np.ceil(np.maximum(a.max(axis=0), b.max(axis=0))) + 1
    size = np.ceil((hi - lo) * scale).astype(int) + 1
    if size.prod() > 4e7:  # keep the raster bounded for huge contours
        scale = float(np.sqrt(4e7 / np.prod(hi - lo)))
        size = np.ceil((hi - lo) * scale).astype(int) + 1
    masks = []
    for poly in (a, b):
        m = np.zeros((size[1], size[0]), np.uint8)
        pts = np.round((poly - lo) * scale * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.fillPoly(m, [pts], 1, lineType=cv2.LINE_8, shift=4)
        masks.append(m.astype(bool))
    union = np.logical_or(*masks).sum()
    return float(np.logical_and(*masks).sum() / union) if union else 0.0


def chamfer(a, b, spacing_px=2.0):
    """Symmetric mean nearest-point distance between two contours (px).

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> c = np.column_stack([np.cos(t), np.sin(t)])
    >>> round(chamfer(10 * c, 12 * c, spacing_px=0.5), 1)
    2.0
    """
    pa, pb = _spaced(a, spacing_px), _spaced(b, spacing_px)
    d2 = squared_distances(pa, pb)
    return float(0.5 * (np.sqrt(d2.min(axis=1)).mean() + np.sqrt(d2.min(axis=0)).mean()))


def _spaced(contour, spacing_px, max_points=1000):
    """Points every `spacing_px` along the closed polygon (at least 3, at most `max_points`)."""
    return resample(contour, int(np.clip(np.ceil(perimeter(contour) / spacing_px), 3, max_points)))


def squared_distances(a, b):
    """All squared distances between the rows of ``(N, 2)`` `a` and ``(M, 2)`` `b`: ``(N, M)``.

    Expanded as ``|a|^2 + |b|^2 - 2 a.b`` (one matrix product), clipped at 0.
    """
    ca = a - b.mean(axis=0)  # centred: keeps the expansion accurate
    cb = b - b.mean(axis=0)
    d2 = (ca * ca).sum(axis=1)[:, None] + (cb * cb).sum(axis=1)[None, :] - 2.0 * ca @ cb.T
    return np.maximum(d2, 0.0)
