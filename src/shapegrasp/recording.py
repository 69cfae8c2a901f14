"""Run logs: rosbag2 with MCAP storage, written with rosbags (no ROS needed).

Every run, simulated or real, can write a log that ROS 2 tools and Foxglove
open. Topics:

===============================  ==================================  ==============
topic                            type                                when
===============================  ==================================  ==============
``/shapegrasp/setup``            ``shapegrasp_msgs/msg/TaskSetup``   once, first
``/shapegrasp/grasp``            ``shapegrasp_msgs/msg/Grasp``       once
``/camera/image/compressed``     ``sensor_msgs/msg/CompressedImage`` every frame
``/shapegrasp/hand_state``       ``sensor_msgs/msg/JointState``      every frame
``/shapegrasp/command``          ``sensor_msgs/msg/JointState``      every frame
``/shapegrasp/error``            ``shapegrasp_msgs/msg/ShapingError`` every frame
``/shapegrasp/stop``             ``shapegrasp_msgs/msg/TaskSetup``   once, last
===============================  ==================================  ==============

The custom types are defined once, in :data:`MSG_DEFS`. Hand state holds
the proximal angles of F1, F2, F3 in ``position`` (rad) and the finger
forces in ``effort``; ``command`` holds the commanded angles. Setup and stop
carry JSON (the task's settings and contours; the stop reason).

Surviving a crash: after each frame the pending MCAP chunk is closed and
flushed to the operating system, so a run killed with ``kill -9`` leaves
every frame but possibly the one being written. Such a log has no
``metadata.yaml`` and no MCAP summary; :func:`read_log` then recovers the
messages by scanning the records (``recovered=True``), and :func:`repair`
writes a closed copy.
"""

import json
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InvalidInput, MissingDependency

__all__ = ["MSG_DEFS", "RunLog", "read_log", "repair", "LogData"]

MSG_DEFS = {
    "shapegrasp_msgs/msg/TaskSetup": "std_msgs/Header header\nstring json\n",
    "shapegrasp_msgs/msg/Grasp": (
        "std_msgs/Header header\nstring hand\nfloat64 theta_c_deg\nfloat64 phi_deg\nfloat64 total_delta_r\n"
        "string[] finger_names\nfloat64[] finger_theta_deg\nfloat64[] contact_xy\nfloat64[] target_xy\n"
        "float64[] finger_delta_r\nfloat64[] candidate_theta_deg\nfloat64[] candidate_delta_r\nuint32 valid_grasps\n"
    ),
    "shapegrasp_msgs/msg/ShapingError": (
        "std_msgs/Header header\nstring phase\nstring[] finger_names\nfloat64[] error_px\nfloat64 global_mse\n"
        "float64[] drift_px\nfloat64[] centroid_px\nfloat64[] contour_xy\n"
    ),
}
TOPICS = {
    "setup": ("/shapegrasp/setup", "shapegrasp_msgs/msg/TaskSetup"),
    "grasp": ("/shapegrasp/grasp", "shapegrasp_msgs/msg/Grasp"),
    "image": ("/camera/image/compressed", "sensor_msgs/msg/CompressedImage"),
    "state": ("/shapegrasp/hand_state", "sensor_msgs/msg/JointState"),
    "command": ("/shapegrasp/command", "sensor_msgs/msg/JointState"),
    "error": ("/shapegrasp/error", "shapegrasp_msgs/msg/ShapingError"),
    "stop": ("/shapegrasp/stop", "shapegrasp_msgs/msg/TaskSetup"),
}
FINGERS = ["F1", "F2", "F3"]
JPEG_QUALITY = 90


def _typestore():
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError:
        raise MissingDependency("run logs need rosbags: pip install 'shapegrasp[logs]'") from None
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in MSG_DEFS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _stamp(store, t):
    ns = int(round(t * 1e9))
    Time = store.types["builtin_interfaces/msg/Time"]
    return store.types["std_msgs/msg/Header"](stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="camera"), ns


class RunLog:
    """Writes one run's rosbag2 (MCAP) log into the folder `path`.

    An existing log at `path` is replaced.
    """

    def __init__(self, path):
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.store = _typestore()
        self.path = Path(path)
        if self.path.exists():
            shutil.rmtree(self.path)
        self.writer = Writer(self.path, version=8, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conn = {key: self.writer.add_connection(topic, msgtype, typestore=self.store)
                     for key, (topic, msgtype) in TOPICS.items()}
        self.frames = 0
        self._closed = False

    def _write(self, key, msg, ns):
        self.writer.write(self.conn[key], ns, self.store.serialize_cdr(msg, TOPICS[key][1]))

    def _flush(self):
        storage = self.writer.storage
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def setup(self, data, t=0.0):
        header, ns = _stamp(self.store, t)
        self._write("setup", self.store.types[TOPICS["setup"][1]](header=header, json=json.dumps(data)), ns)
        self._flush()

    def grasp(self, grasp, t=0.0):
        header, ns = _stamp(self.store, t)
        f = grasp.fingers
        msg = self.store.types[TOPICS["grasp"][1]](
            header=header, hand=grasp.hand, theta_c_deg=grasp.theta_c_deg, phi_deg=grasp.phi_deg,
            total_delta_r=grasp.total_delta_r, finger_names=[x.name for x in f],
            finger_theta_deg=np.array([x.theta_deg for x in f]),
            contact_xy=np.array([c for x in f for c in x.contact]), target_xy=np.array([c for x in f for c in x.target]),
            finger_delta_r=np.array([x.delta_r for x in f]),
            candidate_theta_deg=np.asarray(grasp.candidate_theta_deg, float),
            candidate_delta_r=np.asarray(grasp.candidate_delta_r, float), valid_grasps=int(grasp.valid_grasps),
        )
        self._write("grasp", msg, ns)
        self._flush()

    def frame(self, t, frame, contour, row):
        """One loop frame: image, hand state, command and errors; flushed."""
        import cv2

        header, ns = _stamp(self.store, t)
        ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        T = self.store.types
        self._write("image", T[TOPICS["image"][1]](header=header, format="jpeg", data=jpeg.reshape(-1)), ns)
        empty = np.zeros(0)
        self._write("state", T[TOPICS["state"][1]](
            header=header, name=FINGERS, position=np.asarray(row["finger_rad"], float), velocity=empty,
            effort=np.asarray(row["force"], float)), ns)
        self._write("command", T[TOPICS["command"][1]](
            header=header, name=FINGERS, position=np.asarray(row["command_rad"], float), velocity=empty,
            effort=empty), ns)
        self._write("error", T[TOPICS["error"][1]](
            header=header, phase=row["phase"], finger_names=FINGERS, error_px=np.asarray(row["error_px"], float),
            global_mse=float(row["global_mse"]), drift_px=np.asarray(row["drift_px"], float),
            centroid_px=np.asarray(row["centroid_px"], float),
            contour_xy=np.asarray(contour, float).reshape(-1) if contour is not None else empty), ns)
        self.frames += 1
        self._flush()

    def stop(self, reason, message, t):
        header, ns = _stamp(self.store, t)
        data = {"stop_reason": reason, "stop_message": message}
        self._write("stop", self.store.types[TOPICS["stop"][1]](header=header, json=json.dumps(data)), ns)

    def close(self):
        if not self._closed:
            self._closed = True
            self.writer.close()


@dataclass
class LogData:
    """What a log holds, decoded."""

    setup: dict = None
    grasp: dict = None
    frames: list = field(default_factory=list)  # (t, jpeg bytes)
    rows: list = field(default_factory=list)  # per-frame dicts, as the loop logs them
    contours: list = field(default_factory=list)
    stop: dict = None
    recovered: bool = False


def _iter_raw(path):
    """(topic, msgtype, ns, raw) from a log, recovering an unclosed one."""
    path = Path(path)
    if (path / "metadata.yaml").is_file():
        from rosbags.rosbag2 import Reader

        with Reader(path) as reader:
            for conn, ns, raw in reader.messages():
                yield conn.topic, conn.msgtype, ns, raw
        return
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise InvalidInput(f"'{path}' is not a run log: no metadata.yaml and no .mcap file")
    try:
        from mcap.exceptions import McapError
        from mcap.reader import NonSeekingReader
    except ImportError:
        raise MissingDependency("recovering an unclosed log needs mcap: pip install 'shapegrasp[logs]'") from None
    with open(files[0], "rb") as fh:
        reader = NonSeekingReader(fh, validate_crcs=False)
        try:
            # in file order: log-time order would need the (missing) summary
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                yield channel.topic, schema.name, message.log_time, message.data
        except (McapError, EOFError, ValueError, struct.error):  # the tail the crash cut
            return


def read_log(path):
    """Decode a run log (closed, or left by a crash).

    Returns
    -------
    LogData
    """
    path = Path(path)
    if not path.exists():
        raise InvalidInput(f"run log '{path}' does not exist")
    store = _typestore()
    data = LogData(recovered=not (path / "metadata.yaml").is_file())
    pending = {}
    for topic, msgtype, ns, raw in _iter_raw(path):
        try:
            msg = store.deserialize_cdr(raw, msgtype)
        except Exception:  # a message cut by the crash
            continue
        t = ns / 1e9
        if topic == TOPICS["setup"][0]:
            data.setup = json.loads(msg.json)
        elif topic == TOPICS["stop"][0]:
            data.stop = json.loads(msg.json)
        elif topic == TOPICS["grasp"][0]:
            data.grasp = {"theta_c_deg": msg.theta_c_deg, "phi_deg": msg.phi_deg, "valid_grasps": msg.valid_grasps}
        else:
            pending.setdefault(ns, {})[topic] = msg
            if len(pending[ns]) == 4:  # a whole frame: image, state, command, error
                _frame(data, t, pending.pop(ns))
    if data.setup is None:
        raise InvalidInput(f"run log '{path}' has no task setup: it is not a shapegrasp log or was cut at once")
    return data


def _frame(data, t, msgs):
    img, state = msgs[TOPICS["image"][0]], msgs[TOPICS["state"][0]]
    cmd, err = msgs[TOPICS["command"][0]], msgs[TOPICS["error"][0]]
    data.frames.append((t, bytes(img.data)))
    data.rows.append({
        "t": t, "phase": err.phase, "error_px": err.error_px.tolist(), "global_mse": float(err.global_mse),
        "finger_rad": state.position.tolist(), "command_rad": cmd.position.tolist(), "force": state.effort.tolist(),
        "drift_px": err.drift_px.tolist(), "centroid_px": err.centroid_px.tolist(),
    })
    data.contours.append(err.contour_xy.reshape(-1, 2) if len(err.contour_xy) else None)


def repair(path, dest=None):
    """Write a closed copy of a log left by a crash; returns its path."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    dest = Path(dest) if dest is not None else path.with_name(path.name + "-repaired")
    if dest.exists():
        shutil.rmtree(dest)
    store = _typestore()
    writer = Writer(dest, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {}
    try:
        for topic, msgtype, ns, raw in _iter_raw(path):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], ns, raw)
    finally:
        writer.close()
    return dest
