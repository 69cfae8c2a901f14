"""shapegrasp: choose where robot fingers should squeeze a soft object.

The selection pipeline of Cretu et al. (polar profiles, peaks of
``D = Ci - Cd``, Barrett-hand triplets) as a library::

    region = shapegrasp.extract_object(image, point)
    grasp = shapegrasp.select_grasp(region.contour, desired, center=region.centroid)

Conventions (contours, angles, images) are in :mod:`shapegrasp.contours`.
"""

from . import hands
from .contours import load_contour
from .errors import (InvalidInput, NoValidGrasp, RegionTouchesBorder, SegmentationError, ShapeGraspError,
                     TrackingClipped)
from .polar import PolarProfile, polar_profile
from .segmentation import ObjectRegion, extract_object, read_image, track_object
from .selection import Finger, Grasp, GraspOption, find_peaks, select_grasp

__version__ = "0.1.0"

__all__ = [
    "hands",
    "load_contour",
    "extract_object",
    "track_object",
    "read_image",
    "select_grasp",
    "find_peaks",
    "polar_profile",
    "ObjectRegion",
    "PolarProfile",
    "Grasp",
    "GraspOption",
    "Finger",
    "ShapeGraspError",
    "InvalidInput",
    "SegmentationError",
    "NoValidGrasp",
    "RegionTouchesBorder",
    "TrackingClipped",
]
