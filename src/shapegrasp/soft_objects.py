"""Soft objects for the simulation: outlines, materials and tetrahedral slabs.

An object is a slab: a 2-D outline (metres, in the slab's own frame)
extruded to a thickness and cut into tetrahedra, simulated as a MuJoCo 3-D
flex with Neo-Hookean elasticity. Objects register by name like hands::

    >>> from shapegrasp import soft_objects
    >>> "sponge-disk" in soft_objects.names()
    True
    >>> obj = soft_objects.load("sponge-disk")
    >>> round(obj.young / 1e3), obj.poisson
    (15, 0.2)

Any silhouette can be an object: ``soft_objects.load("shape.png")`` (or
``from_mask``) extrudes the largest region of a mask image, scaled so its
longest side is ``size`` metres.
"""

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .checks import Range, check_fields
from .errors import InvalidInput
from .registry import Registry

__all__ = ["SoftObject", "register", "load", "names", "from_mask", "tetrahedralize"]

_OBJECTS = Registry("object")


@dataclass(frozen=True)
class SoftObject:
    """A soft slab and its material.

    Attributes
    ----------
    name : str
    outline : (N, 2) float ndarray
        Closed outline in metres, centred on its area centroid.
    thickness : float
        (m)
    young : float
        Young's modulus (Pa). Polyurethane sponge is about 1e4-3e4 Pa; firm
        foam 1e5 Pa and more.
    poisson : float
        Poisson ratio, in [0, 0.5).
    damping : float
        Elastic (Rayleigh-like) damping of the flex (s).
    friction : float
        Sliding friction against fingers and support.
    density : float
        (kg/m^3)
    mesh_size : float
        Target edge length of the tetrahedral mesh (m).
    layers : int
        Tetrahedron layers through the thickness.
    rgba : tuple of float
        Colour, chosen to contrast with the dark hand and background.
    solver_iterations : int
        CG iterations a step that keep this material stable: a soft sponge
        is stable and 30% faster with 25; stiff foam jitters under 100.
    """

    name: str
    outline: np.ndarray = field(repr=False)
    thickness: float = 0.02
    young: float = 1.5e4
    poisson: float = 0.2
    damping: float = 0.002
    friction: float = 1.0
    density: float = 60.0
    mesh_size: float = 0.0075
    layers: int = 2
    rgba: tuple = (0.95, 0.78, 0.10, 1.0)
    solver_iterations: int = 25

    def __post_init__(self):
        check_fields(self, SOFT_OBJECT_RANGES, prefix="object ")

    @property
    def radius(self):
        """Largest distance from the centre to the outline (m)."""
        return float(np.hypot(self.outline[:, 0], self.outline[:, 1]).max())

    def with_material(self, **changes):
        """A copy with other material parameters (``young=..., friction=...``)."""
        return replace(self, **changes)


SOFT_OBJECT_RANGES = {  # what SoftObject's numbers allow (SI units)
    "thickness": Range(1e-3, 0.2, unit="m"),
    "young": Range(1e2, 1e8, unit="Pa"),
    "poisson": Range(0.0, 0.49),
    "damping": Range(0.0, 1.0),
    "friction": Range(0.0, 5.0),
    "density": Range(1.0, 5000.0, unit="kg/m^3"),
    "mesh_size": Range(1e-3, 0.05, unit="m"),
    "layers": Range(1, 6, integer=True),
    "solver_iterations": Range(1, 100_000, integer=True),
}


register = _OBJECTS.register
names = _OBJECTS.names


def load(name, **material):
    """The object registered as `name`, or a mask image path, with material overrides."""
    if isinstance(name, SoftObject):
        obj = name
    elif name in _OBJECTS:
        obj = _OBJECTS.get(name)()
    elif isinstance(name, (str, Path)) and Path(name).suffix.lower() in {".png", ".jpg", ".jpeg", ".bmp", ".pgm"}:
        obj = from_mask(name)
    elif isinstance(name, (str, Path)) and Path(name).is_dir():
        raise InvalidInput(f"object '{name}' is a folder, not a mask image")
    else:
        _OBJECTS.get(str(name), hint=" or a mask image path")
    return obj.with_material(**material) if material else obj


def _centred(outline):
    """Translate a polygon so its area centroid is the origin."""
    x, y = outline[:, 0], outline[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        raise InvalidInput("object outline has zero area")
    cx = ((x + xn) * cross).sum() / (6 * area)
    cy = ((y + yn) * cross).sum() / (6 * area)
    out = outline - (cx, cy)
    return out if area > 0 else out[::-1].copy()


def disk(radius, n=96):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def rounded_rectangle(half_w, half_h, power=5.0, n=128):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    return np.column_stack([half_w * np.sign(c) * np.abs(c) ** (2 / power), half_h * np.sign(s) * np.abs(s) ** (2 / power)])


@register("sponge-disk")
def _sponge_disk():
    return SoftObject("sponge-disk", _centred(disk(0.035)))


@register("sponge-rect")
def _sponge_rect():
    return SoftObject("sponge-rect", _centred(rounded_rectangle(0.038, 0.028)))


@register("foam-ball")
def _foam_ball():
    # A stiffer foam "ball", simulated as a thick disk (the view from above
    # is what the method sees), orange so it reads apart from the sponge.
    return SoftObject(
        "foam-ball", _centred(disk(0.032)), thickness=0.026, young=2e5, poisson=0.3, damping=0.002,
        friction=0.3, density=90.0, mesh_size=0.008, layers=2, rgba=(0.95, 0.45, 0.08, 1.0), solver_iterations=100,
    )


def from_mask(path_or_mask, size=0.07, name=None):
    """An object whose outline is the largest region of a mask image (a warning names any other regions),
    scaled so that its longest side is `size`.

    Parameters
    ----------
    path_or_mask : str, Path or (H, W) array
    size : float
        Longest side of the object (m).
    """
    from .contours import mask_contour, read_mask

    if isinstance(path_or_mask, (str, Path)):
        mask = read_mask(path_or_mask, "object mask")
        name = name or Path(path_or_mask).stem
    else:
        mask = np.asarray(path_or_mask)
    if not (np.isfinite(size) and 0.02 <= size <= 0.09):
        raise InvalidInput(f"object size must be in [0.02, 0.09] m (the hand's reach), got {size!r}")
    import cv2

    count, _ = cv2.connectedComponents((np.asarray(mask) > 0).astype(np.uint8))
    if count > 2:
        warnings.warn(f"the object mask has {count - 1} separate regions: only the largest is the object",
                      stacklevel=2)
    contour = mask_contour(mask)
    contour = _simplify(contour, 1.0)
    scale = size / np.ptp(contour, axis=0).max()
    outline = np.column_stack([contour[:, 0], -contour[:, 1]]) * scale  # image y down -> world y up
    return SoftObject(name or "mask", _centred(outline))


def _simplify(contour, tolerance_px):
    import cv2

    approx = cv2.approxPolyDP(contour.astype(np.float32).reshape(-1, 1, 2), tolerance_px, True)[:, 0, :]
    return approx.astype(np.float64) if len(approx) >= 3 else contour


def _resample(outline, spacing):
    closed = np.vstack([outline, outline[:1]])
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    n = max(int(round(d[-1] / spacing)), 12)
    s = np.linspace(0.0, d[-1], n, endpoint=False)
    return np.column_stack([np.interp(s, d, closed[:, 0]), np.interp(s, d, closed[:, 1])])


def tetrahedralize(outline, thickness, mesh_size, layers=2):
    """Cut an extruded outline into tetrahedra.

    The outline is resampled at `mesh_size`, the inside filled with a
    triangular lattice and triangulated (Delaunay, triangles outside the
    outline dropped); each triangle is extruded through `layers` layers and
    each prism split into three tetrahedra, the split chosen from the sorted
    vertex indices so that neighbouring prisms agree on shared faces.

    Returns
    -------
    vertices : (V, 3) float ndarray
        Metres, the slab's mid-plane at z = 0.
    tetrahedra : (T, 4) int ndarray
        Positively oriented.
    """
    from matplotlib.path import Path as MplPath
    from scipy.spatial import Delaunay

    boundary = _resample(np.asarray(outline, float), mesh_size)
    lo, hi = boundary.min(axis=0), boundary.max(axis=0)
    rows = np.arange(lo[1], hi[1] + mesh_size, mesh_size * np.sqrt(3) / 2)
    cols = np.arange(lo[0], hi[0] + mesh_size, mesh_size)
    lattice = np.array([(x + (mesh_size / 2 if j % 2 else 0.0), y) for j, y in enumerate(rows) for x in cols])
    poly = MplPath(boundary)
    inside = poly.contains_points(lattice)
    gap = np.hypot(lattice[:, None, 0] - boundary[None, :, 0], lattice[:, None, 1] - boundary[None, :, 1]).min(axis=1)
    points = np.vstack([boundary, lattice[inside & (gap > 0.6 * mesh_size)]])
    tri = Delaunay(points).simplices
    tri = tri[poly.contains_points(points[tri].mean(axis=1))]
    nv = len(points)
    zs = np.linspace(-thickness / 2, thickness / 2, layers + 1)
    vertices = np.vstack([np.column_stack([points, np.full(nv, z)]) for z in zs])
    tets = []
    tri_sorted = np.sort(tri, axis=1)
    for layer in range(layers):
        a0, b0, c0 = (tri_sorted + layer * nv).T
        a1, b1, c1 = a0 + nv, b0 + nv, c0 + nv
        tets += [np.column_stack(t) for t in ((a0, b0, c0, a1), (b0, c0, a1, b1), (c0, a1, b1, c1))]
    tets = np.vstack(tets)
    v = vertices[tets]
    volume = np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), v[:, 3] - v[:, 0])
    flip = volume < 0
    tets[flip, 0], tets[flip, 1] = tets[flip, 1], tets[flip, 0].copy()
    return vertices, tets
