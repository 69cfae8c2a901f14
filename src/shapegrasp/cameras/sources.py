"""The built-in camera sources."""

import re
import time
from pathlib import Path

import cv2
import numpy as np

from ..errors import InvalidInput, MissingDependency, optional_import
from . import CameraError, EndOfStream, register

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm"}


class Source:
    """Base: a context manager with ``read()`` and ``close()``."""

    def read(self):
        raise NotImplementedError

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __iter__(self):
        while True:
            try:
                yield self.read()
            except EndOfStream:
                return


def _read_image(path):
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise CameraError(f"image '{path}' cannot be read")
    return image


@register("file")
class ImageFile(Source):
    """One image, yielded `repeat` times (forever by default) at `fps`."""

    def __init__(self, path, fps=30.0, repeat=None):
        self.path = Path(path)
        if not self.path.is_file():
            raise CameraError(f"image '{self.path}' does not exist")
        self.frame = _read_image(self.path)
        self.fps, self.repeat, self.n = float(fps), repeat, 0

    def read(self):
        if self.repeat is not None and self.n >= self.repeat:
            raise EndOfStream(f"'{self.path}' was yielded {self.repeat} times")
        t = self.n / self.fps
        self.n += 1
        return t, self.frame.copy()


@register("folder")
class ImageFolder(Source):
    """The images of a folder in name order, timestamped at `fps`."""

    def __init__(self, path, fps=30.0):
        self.path = Path(path)
        if not self.path.is_dir():
            raise CameraError(f"image folder '{self.path}' does not exist")
        self.files = sorted(p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise CameraError(f"image folder '{self.path}' holds no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
        self.fps, self.n = float(fps), 0

    def read(self):
        if self.n >= len(self.files):
            raise EndOfStream(f"all {len(self.files)} images of '{self.path}' were read")
        frame = _read_image(self.files[self.n])
        t = self.n / self.fps
        self.n += 1
        return t, frame


class _Capture(Source):
    def __init__(self, capture, name):
        self.cap, self.name = capture, name

    def read(self):
        ok, frame = self.cap.read()
        if not ok or frame is None:
            raise EndOfStream(f"{self.name} has no more frames")
        return self._timestamp(), frame

    def close(self):
        self.cap.release()


@register("video")
class VideoFile(_Capture):
    """A video file; timestamps from the container."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.is_file():
            raise CameraError(f"video '{self.path}' does not exist")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise CameraError(f"video '{self.path}' cannot be opened by OpenCV")
        super().__init__(cap, f"video '{self.path}'")
        self.fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
        self.n = 0

    def _timestamp(self):
        t = self.n / self.fps
        self.n += 1
        return t


@register("device")
class Device(_Capture):
    """An OpenCV capture device (a webcam), by index; wall-clock timestamps."""

    def __init__(self, index, width=None, height=None):
        try:
            index = int(index)
        except ValueError:
            raise InvalidInput(f"camera device must be an index (device:0), got '{index}'") from None
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # a missing device is our error to tell
        try:
            cap = cv2.VideoCapture(index)
        finally:
            cv2.utils.logging.setLogLevel(level)
        if not cap.isOpened():
            cap.release()
            raise CameraError(f"no camera at device index {index}")
        if width:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, int(width))
        if height:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, int(height))
        super().__init__(cap, f"camera device {index}")
        self._t0 = time.monotonic()

    def _timestamp(self):
        return time.monotonic() - self._t0


_FAKENECT_NAME = re.compile(r"^(?P<kind>[rda])-(?P<t>[0-9.]+)-(?P<n>\d+)\.(?P<ext>\w+)$")


@register("kinect")
class Kinect(Source):
    """Kinect v1 colour frames: live through libfreenect, or a fakenect dump.

    ``kinect:`` reads the device through libfreenect's sync API (the
    ``freenect`` binding). libfreenect's own ``fakenect`` library replays a
    recorded dump through that same path (``fakenect DUMP app``, or
    ``FAKENECT_PATH=DUMP`` with the fakenect library preloaded), which is how
    the tests run it. ``kinect:DUMP`` reads a dump directly, without
    libfreenect.

    A dump (``fakenect-record``'s format, documented with libfreenect) is a
    folder with ``INDEX.txt`` listing files named ``KIND-TIME-N.EXT``:
    ``r`` RGB frames as binary PPM (``P6 640 480 255``), ``d`` depth as
    16-bit PGM, ``a`` accelerometer dumps; TIME is seconds. Only ``r``
    frames are read.
    """

    def __init__(self, target="", index=0):
        self.dump = Path(target) if target else None
        if self.dump is not None:
            index_file = self.dump / "INDEX.txt"
            if not index_file.is_file():
                raise CameraError(f"'{self.dump}' is not a fakenect dump: no INDEX.txt")
            self.entries = []
            for line in index_file.read_text().split():
                m = _FAKENECT_NAME.match(line.strip())
                if m and m.group("kind") == "r":
                    self.entries.append((float(m.group("t")), self.dump / line.strip()))
            if not self.entries:
                raise CameraError(f"fakenect dump '{self.dump}' has no RGB frames")
            self._t0 = self.entries[0][0]
            self.n = 0
        else:
            try:
                import freenect
            except ImportError as exc:
                raise MissingDependency(
                    "a live Kinect needs libfreenect's Python binding: apt-get install libfreenect-dev, then "
                    f"pip install 'shapegrasp[kinect]' ({exc})"
                ) from None
            self._freenect, self.index, self._start = freenect, int(index), time.monotonic()

    def read(self):
        if self.dump is not None:
            if self.n >= len(self.entries):
                raise EndOfStream(f"all {len(self.entries)} frames of '{self.dump}' were read")
            t, path = self.entries[self.n]
            self.n += 1
            return t - self._t0, _read_image(path)
        result = self._freenect.sync_get_video(self.index)
        if result is None:
            raise CameraError(f"no Kinect at index {self.index}")
        rgb, _ = result
        return time.monotonic() - self._start, np.ascontiguousarray(rgb[:, :, ::-1])

    def close(self):
        if self.dump is None:
            self._freenect.sync_stop()


@register("realsense")
class RealSense(Source):
    """Intel RealSense colour frames through pyrealsense2: live, or a recording.

    A recording is what librealsense's recorder writes: a rosbag2 ``.db3``
    file for librealsense 2.56 and later, a ROS 1 ``.bag`` before. For a
    recording the stream is taken as recorded (bgr8 or rgb8); live, at
    `width` x `height` and `fps`.
    """

    def __init__(self, target="", width=640, height=480, fps=30, timeout_ms=2000):
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            raise MissingDependency(
                f"a RealSense camera needs pyrealsense2 (and libusb-1.0): pip install 'shapegrasp[realsense]' ({exc})"
            ) from None
        self.rs, self.timeout_ms = rs, int(timeout_ms)
        config = rs.config()
        if target:
            if not Path(target).is_file():
                raise CameraError(f"RealSense recording '{target}' does not exist")
            rs.config.enable_device_from_file(config, str(target), repeat_playback=False)
            config.enable_stream(rs.stream.color)
        else:
            config.enable_stream(rs.stream.color, int(width), int(height), rs.format.bgr8, int(fps))
        self.pipeline = rs.pipeline()
        try:
            self.pipeline.start(config)
        except RuntimeError as exc:
            raise CameraError(f"RealSense camera cannot be started: {exc}") from None

    def read(self):
        try:
            frames = self.pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError:
            raise EndOfStream("the RealSense stream ended or timed out") from None
        color = frames.get_color_frame()
        data = np.asanyarray(color.get_data()).copy()
        fmt = color.get_profile().format()
        if fmt == self.rs.format.rgb8:
            data = np.ascontiguousarray(data[:, :, ::-1])
        elif fmt != self.rs.format.bgr8:
            raise CameraError(f"RealSense colour format {fmt} is not supported (bgr8, rgb8)")
        return color.get_timestamp() / 1e3, data

    def close(self):
        self.pipeline.stop()


@register("rosbag")
class RosbagImages(Source):
    """The image topic of a rosbag2 log (``CompressedImage`` or ``Image``, bgr8/rgb8/mono8)."""

    def __init__(self, target, topic=None):
        path, _, hash_topic = str(target).partition("#")
        self.path, self.topic = Path(path), topic or hash_topic or None
        optional_import("rosbags", "reading rosbags", "logs")
        from rosbags.highlevel import AnyReader
        from ..recording import typestore

        if not (self.path / "metadata.yaml").is_file():
            raise CameraError(f"'{self.path}' is not a closed rosbag2 log (no metadata.yaml); "
                              "a crashed log can be closed with 'shapegrasp replay --repair'")
        self.reader = AnyReader([self.path], default_typestore=typestore())
        self.reader.open()
        kinds = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image")
        conns = [c for c in self.reader.connections if c.msgtype in kinds and (self.topic in (None, c.topic))]
        if not conns:
            self.reader.close()
            raise CameraError(f"rosbag '{self.path}' has no image topic{f' {self.topic}' if self.topic else ''}")
        self._messages = self.reader.messages(connections=conns[:1])
        self._t0 = None

    def read(self):
        try:
            conn, ns, raw = next(self._messages)
        except StopIteration:
            raise EndOfStream(f"rosbag '{self.path}' has no more images") from None
        msg = self.reader.deserialize(raw, conn.msgtype)
        self._t0 = ns if self._t0 is None else self._t0
        if conn.msgtype.endswith("CompressedImage"):
            frame = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        else:
            channels = {"bgr8": 3, "rgb8": 3, "mono8": 1}.get(msg.encoding)
            if channels is None:
                raise CameraError(f"image encoding '{msg.encoding}' is not supported (bgr8, rgb8, mono8)")
            frame = np.asarray(msg.data, np.uint8).reshape(msg.height, msg.width, channels)
            frame = {"rgb8": lambda f: f[:, :, ::-1], "mono8": lambda f: np.repeat(f, 3, axis=2)}.get(
                msg.encoding, lambda f: f)(frame)
        return (ns - self._t0) / 1e9, np.ascontiguousarray(frame)

    def close(self):
        self.reader.close()
