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


def optional_import(module, purpose, extra, package=None):
    """Import an optional dependency, or raise MissingDependency naming the extra to install.

    `package` is what the message calls it when it is not the module's top
    name (``pyserial`` for ``serial``).

    >>> optional_import("json", "parsing", "all").__name__
    'json'
    >>> optional_import("no_such_module", "flying", "wings")
    Traceback (most recent call last):
    ...
    shapegrasp.errors.MissingDependency: flying needs no_such_module: pip install 'shapegrasp[wings]'
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        top = package or module.split(".")[0]
        raise MissingDependency(f"{purpose} needs {top}: pip install 'shapegrasp[{extra}]'") from None


class RegionTouchesBorder(UserWarning):
    """The segmented region touches the image or ROI border.

    The object may extend beyond the crop, so its contour is cut.
    """


class TrackingClipped(UserWarning):
    """A tracked region runs along the edge of the motion limit (``track_object``'s `max_step_px`).

    The object moved further since the last frame than the tracker allows, so its contour is cut where it
    went on (or a neighbour of its colour touches it there).
    """


class SimulationUnstable(ShapeGraspError):
    """The simulation diverged: NaN state, inverted elements or an ejected object."""


class HandFault(ShapeGraspError):
    """A hand reported a fault or stopped answering; its fingers were told to stop.

    Whether the hand confirmed the stop is the hand's ``stop()`` answer: a lost serial port
    cannot carry it, and the loop's stop message then says so.
    """


class HandError(HandFault):
    """The hand answered ``ERR n`` to a command.

    Attributes
    ----------
    code : int
    command : str
    meaning : str
        What the code means (for the BH8-262, Barrett's bitmask decoded by
        :func:`shapegrasp.drivers.base.err_meaning`).
    """

    def __init__(self, code, command, meaning="meaning unknown"):
        self.code, self.command, self.meaning = code, command, meaning
        super().__init__(f"the hand answered ERR {code} ({meaning}) to '{command}'")


class EndOfStream(ShapeGraspError):
    """A camera source has no more frames."""


class CameraError(ShapeGraspError):
    """A camera that cannot be opened or stopped delivering frames."""


class ScaleUnknown(UserWarning):
    """The image scale is unknown, so the hand's real finger paths are too.

    Selection then falls back to the paper's radial model (every finger on
    a ray through the palm centre); give ``px_per_mm`` to use the real paths.
    """
