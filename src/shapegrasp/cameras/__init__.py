"""Camera sources: anything that yields timestamped BGR frames.

Each source has ``read() -> (t, frame)`` (seconds, ``(H, W, 3) uint8``
BGR), raises :class:`EndOfStream` when it has no more frames, and
``close()``. Sources register by scheme and open from a spec::

    open_camera("frame.png")             # one image, repeated at 30 Hz
    open_camera("folder:shots/")         # the images of a folder, in name order
    open_camera("video:run.mp4")         # a video file (any format OpenCV reads)
    open_camera("device:0")              # an OpenCV device index (a webcam)
    open_camera("kinect:")               # Kinect v1 through libfreenect
    open_camera("kinect:dump/")          # a recorded fakenect dump
    open_camera("realsense:")            # Intel RealSense through pyrealsense2
    open_camera("realsense:rec.bag")     # a recorded RealSense file
    open_camera("rosbag:out/rosbag")     # the image topic of a rosbag2 log

A plain path picks a scheme from what it is (a folder, a video or an image).
"""

from pathlib import Path

from ..errors import CameraError, EndOfStream, InvalidInput
from ..registry import Registry

__all__ = ["EndOfStream", "CameraError", "register", "open_camera", "names"]

_SOURCES = Registry("camera source", attribute="scheme")
register = _SOURCES.register
names = _SOURCES.names
VIDEO_SUFFIXES = {".mp4", ".avi", ".mkv", ".mov", ".webm"}


def open_camera(spec, **options):
    """Open the camera source a spec names (see the module docstring)."""
    text = str(spec)
    scheme, sep, target = text.partition(":")
    if not sep or scheme not in _SOURCES or len(scheme) == 1:  # "C:\\..." is a path, not a scheme
        path = Path(text)
        if path.is_dir():
            scheme, target = "folder", text
        elif path.suffix.lower() in VIDEO_SUFFIXES:
            scheme, target = "video", text
        elif path.suffix:
            scheme, target = "file", text
        else:
            allowed = ", ".join(f"'{n}:'" for n in names())
            raise InvalidInput(f"'{text}' is not a camera source, must be an image, folder or video path, or one "
                               f"of {allowed}")
    return _SOURCES.get(scheme)(target, **options)


from . import sources  # noqa: E402,F401  (registers the built-in sources)
