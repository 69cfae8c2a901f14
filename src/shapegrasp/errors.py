"""The project's exceptions and warnings.

Every error that shapegrasp raises on bad input derives from
:class:`ShapeGraspError`, so a caller (and the CLI) can catch one type.
Errors about a malformed argument also derive from :class:`ValueError`.
"""


class ShapeGraspError(Exception):
    """Base class of every shapegrasp error."""


class InvalidInput(ShapeGraspError, ValueError):
    """An argument, file or image that is malformed or out of range."""


class SegmentationError(ShapeGraspError):
    """The object could not be segmented at the given point."""


class NoValidGrasp(ShapeGraspError):
    """No grasp satisfies the hand's constraints.

    Attributes
    ----------
    reason : str
        ``method="paper"``: ``"too_few_peaks"``, ``"no_triplet"`` or
        ``"spread_too_small"``; ``method="reach"``: ``"unreachable"`` (no
        configuration touches the object with every finger) or
        ``"no_reduction"`` (none reduces the error).
    """

    def __init__(self, message, reason):
        super().__init__(message)
        self.reason = reason


class MissingDependency(ShapeGraspError, ImportError):
    """An optional dependency (an extra) is not installed."""


class RegionTouchesBorder(UserWarning):
    """The segmented region touches the image or ROI border.

    The object may extend beyond the crop, so its contour is cut.
    """


class SimulationUnstable(ShapeGraspError):
    """The simulation diverged: NaN state, inverted elements or an ejected object."""


class HandFault(ShapeGraspError):
    """A hand reported a fault or stopped answering; its fingers were stopped."""


class EndOfStream(ShapeGraspError):
    """A camera source has no more frames."""


class CameraError(ShapeGraspError):
    """A camera that cannot be opened or stopped delivering frames."""


class ScaleUnknown(UserWarning):
    """The image scale is unknown, so the hand's real finger paths are too.

    Selection then falls back to the paper's radial model (every finger on
    a ray through the palm centre); give ``px_per_mm`` to use the real paths.
    """
