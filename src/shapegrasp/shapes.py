"""A library of desired shapes, fitted onto the object.

A target spec is ``name[:key=value,...]``::

    circle:scale=0.8                      # a disk of 80% of the object's area
    ellipse:aspect=0.6,scale=0.9          # minor/major axis ratio
    rounded-rectangle:aspect=0.7,radius=0.3
    superellipse:power=4,aspect=0.8
    flower:lobes=5,depth=0.2              # smooth petals, depth as a fraction of the radius
    star:lobes=5,depth=0.4                # sharp points
    dent:at=0/120/240,depth=10,width=10   # the object's own contour pushed in (px, deg)
    mask:path=shape.png,scale=0.7         # any silhouette from a mask image

Pose fitting puts a library shape on the object: its centre on the
object's centroid, its first axis along the object's principal axis (from
image moments), and its size from ``scale`` (a fraction of the object's
area, 0.85 by default) or ``length`` (its extent along that axis, px).
``angle`` (deg, clockwise on the image), ``dx`` and ``dy`` (px) adjust the
pose. A shape that does not contain the centre of the polar transform is an
error. ``dent`` is not fitted: it is the object's contour itself, pushed in
at image angles, and so always reachable by pushing.
"""


import cv2
import numpy as np

from dataclasses import dataclass
from pathlib import Path

from .contours import as_contour, contains, contour_area, load_contour, mask_contour, read_mask, resample
from .errors import InvalidInput
from .registry import Registry

__all__ = ["make_target", "parse_target", "dent_target", "names", "parse_spec", "principal_pose", "SHAPES"]

N_POINTS = 720


@dataclass(frozen=True)
class _LibraryShape:
    """A unit shape (``build(**params) -> (N, 2)``) fitted onto the object by its pose keys."""

    defaults: dict
    build: object
    fitted = True


@dataclass(frozen=True)
class _DentShape:
    """The object's own contour pushed in (``dent``): not fitted, always reachable by pushing."""

    defaults = {"at": None, "depth": None, "width": 10.0}
    fitted = False


SHAPES = Registry("target shape")
SHAPES.register("dent")(_DentShape())


def _shape(name, **defaults):
    def decorator(fn):
        SHAPES.register(name)(_LibraryShape(defaults, fn))
        return fn

    return decorator


def names():
    """Shape names a spec can start with."""
    return SHAPES.names()


_t = np.linspace(0.0, 2.0 * np.pi, N_POINTS, endpoint=False)


@_shape("circle")
def _circle():
    return np.column_stack([np.cos(_t), np.sin(_t)])


@_shape("ellipse", aspect=0.6)
def _ellipse(aspect):
    _range("aspect", aspect, 0.05, 1.0)
    return np.column_stack([np.cos(_t), aspect * np.sin(_t)])


@_shape("superellipse", power=4.0, aspect=1.0)
def _superellipse(power, aspect):
    _range("power", power, 0.5, 20.0)
    _range("aspect", aspect, 0.05, 1.0)
    c, s = np.cos(_t), np.sin(_t)
    return np.column_stack([np.sign(c) * np.abs(c) ** (2 / power), aspect * np.sign(s) * np.abs(s) ** (2 / power)])


@_shape("rounded-rectangle", aspect=0.7, radius=0.25)
def _rounded_rectangle(aspect, radius):
    _range("aspect", aspect, 0.05, 1.0)
    _range("radius", radius, 0.0, 1.0)
    hw, hh = 1.0, aspect
    r = radius * hh
    # walk the four straight sides and four quarter circles, sampled evenly by length
    corners = [(hw - r, hh - r, 0.0), (-(hw - r), hh - r, 0.5 * np.pi), (-(hw - r), -(hh - r), np.pi),
               (hw - r, -(hh - r), 1.5 * np.pi)]
    pts = []
    for cx, cy, a0 in corners:
        arc = np.linspace(a0, a0 + 0.5 * np.pi, 60)
        pts.append(np.column_stack([cx + r * np.cos(arc), cy + r * np.sin(arc)]))
    return resample(np.vstack(pts), N_POINTS)


@_shape("flower", lobes=5, depth=0.2)
def _flower(lobes, depth):
    lobes = _int_range("lobes", lobes, 2, 24)
    _range("depth", depth, 0.0, 0.9)
    r = 1.0 - depth * (1.0 - np.cos(lobes * _t)) / 2.0
    return np.column_stack([r * np.cos(_t), r * np.sin(_t)])


@_shape("star", lobes=5, depth=0.4)
def _star(lobes, depth):
    lobes = _int_range("lobes", lobes, 2, 24)
    _range("depth", depth, 0.0, 0.9)
    a = np.arange(2 * lobes) * np.pi / lobes
    r = np.where(np.arange(2 * lobes) % 2 == 0, 1.0, 1.0 - depth)
    return resample(np.column_stack([r * np.cos(a), r * np.sin(a)]), N_POINTS)


@_shape("mask", path="")
def _mask(path):
    if not path:
        raise InvalidInput("shape 'mask' needs path=IMAGE")
    contour = mask_contour(read_mask(path, "shape 'mask': image"), f"mask '{path}'")
    center, angle = principal_pose(contour)
    local = _rotate(contour - center, -angle)  # its own principal axis along x
    return local


def dent_target(contour, center, at_deg, depth_px, width_deg=10.0, step_deg=0.5):
    """The contour pushed in by `depth_px` at each angle (Gaussian dents).

    Returns
    -------
    (M, 2) float ndarray
        Image pixels, sampled every `step_deg` around `center`.
    """
    from .polar import polar_profile

    profile = polar_profile(contour, center, step_deg)
    theta = np.deg2rad(profile.theta_deg)
    r = profile.r.copy()
    for a in at_deg:
        d = np.angle(np.exp(1j * (theta - np.deg2rad(a))))
        r -= depth_px * np.exp(-0.5 * (d / np.deg2rad(width_deg)) ** 2)
    if (r <= 1.0).any():
        raise InvalidInput(f"dent depth {depth_px:g} px is deeper than the object at some angle")
    return np.column_stack([center[0] + r * np.cos(theta), center[1] + r * np.sin(theta)])


def _range(name, value, lo, hi):
    if not (np.isfinite(value) and lo <= value <= hi):
        raise InvalidInput(f"shape parameter {name}={value:g} must be in [{lo:g}, {hi:g}]")


def _int_range(name, value, lo, hi):
    if value != int(value) or not lo <= value <= hi:
        raise InvalidInput(f"shape parameter {name}={value:g} must be an integer in [{lo}, {hi}]")
    return int(value)


def _rotate(points, angle_rad):
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.column_stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1]])


def principal_pose(contour):
    """Centroid and principal-axis angle (rad, image convention) of a contour, from its moments."""
    m = cv2.moments(np.asarray(contour, np.float32).reshape(-1, 1, 2))
    if m["m00"] == 0:
        raise InvalidInput("the object's contour has zero area")
    center = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    angle = 0.5 * np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"])
    return center, float(angle)


def parse_spec(spec):
    """``"name:key=value,..."`` -> ``(name, {key: value})``; numbers as float, ``at`` as a list."""
    text = str(spec).strip()
    name, _, rest = text.partition(":")
    name = name.strip()
    SHAPES.get(name, hint=" (or a contour file)")
    params = {}
    for part in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = part.partition("=")
        if not eq:
            raise InvalidInput(f"target spec '{text}': '{part}' is not key=value")
        key = key.strip()
        if key in params:
            raise InvalidInput(f"target spec '{text}': {key} is given twice")
        if key == "path":
            params[key] = value.strip()
            continue
        try:
            params[key] = [float(v) for v in value.split("/")] if key == "at" else float(value)
        except ValueError:
            raise InvalidInput(f"target spec '{text}': {key}={value!r} is not a number") from None
    return name, params


POSE_KEYS = {"scale", "length", "angle", "dx", "dy"}


def make_target(spec, object_contour, center=None):
    """The desired contour a spec gives for this object.

    Parameters
    ----------
    spec : str
        See the module docstring.
    object_contour : (N, 2) float ndarray
        The object's contour (image pixels).
    center : (2,) array_like, optional
        Centre of the polar transform (default: the object's centroid); the
        shape must contain it.

    Returns
    -------
    (M, 2) float ndarray
    """
    obj = as_contour(object_contour, "object contour")
    obj_center, axis = principal_pose(obj)
    center = obj_center if center is None else np.asarray(center, float)
    name, params = parse_spec(spec)
    kind = SHAPES.get(name)
    allowed = set(kind.defaults) | (POSE_KEYS if kind.fitted else set())
    unknown = set(params) - allowed
    if unknown:
        raise InvalidInput(f"'{sorted(unknown)[0]}' is not a parameter of shape '{name}', must be one of "
                           + ", ".join(sorted(allowed)))
    if not kind.fitted:
        if "at" not in params or "depth" not in params:
            raise InvalidInput(f"target spec '{spec}' must be dent:at=A/B/C,depth=D[,width=W]")
        if not (params["depth"] > 0 and params.get("width", 10.0) > 0) \
                or not np.isfinite([params["depth"], params.get("width", 10.0)]).all():
            raise InvalidInput(f"target spec '{spec}': depth and width must be positive finite numbers")
        out = dent_target(obj, center, params["at"], params["depth"], params.get("width", 10.0))
    else:
        unit = kind.build(**{k: params.get(k, v) for k, v in kind.defaults.items()})
        if "scale" in params and "length" in params:
            raise InvalidInput(f"target spec '{spec}': give scale or length, not both")
        if "length" in params:
            _range("length", params["length"], 1.0, 1e5)
            k = params["length"] / np.ptp(unit[:, 0])
        else:
            scale = params.get("scale", 0.85)
            _range("scale", scale, 0.01, 4.0)
            k = np.sqrt(scale * contour_area(obj) / contour_area(unit))
        placed = _rotate(unit * k, axis + np.deg2rad(params.get("angle", 0.0)))
        out = placed + obj_center + (params.get("dx", 0.0), params.get("dy", 0.0))
    if not contains(out, center):
        raise InvalidInput(f"target shape '{spec}' does not contain the centre ({center[0]:.1f}, {center[1]:.1f}): "
                           "the polar transform needs it inside both contours")
    return out


def parse_target(spec, contour, center):
    """A desired contour from a contour file, a mask image, an array or a shape spec.

    Parameters
    ----------
    spec : str, Path or (N, 2) array_like
        A file (:func:`shapegrasp.contours.load_contour`), a contour, or a
        spec whose name is a registered shape (this module's docstring).
    contour, center
        The object's contour and the centre of the polar transform, for
        specs.
    """
    if not isinstance(spec, (str, Path)):
        return load_contour(spec)
    text = str(spec)
    name, colon, _ = text.partition(":")
    pathlike = "/" in name or "\\" in name or Path(name).suffix != ""
    if Path(text).is_file() or (name.strip() not in SHAPES and (pathlike or (text.strip() and Path(text).is_dir()))):
        return load_contour(spec)  # (a folder: its error says so)
    return make_target(text, contour, center)  # a spec: an unknown name is an error listing the shapes
