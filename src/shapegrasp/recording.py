"""Run logs: rosbag2 with MCAP storage, written with rosbags (no ROS needed).

Every run, simulated or real, can write a log that ROS 2 tools and Foxglove
open. Topics:

===============================  ====================================  ==============  =====================
topic                            type                                  when            QoS offered
===============================  ====================================  ==============  =====================
``/shapegrasp/setup``            ``shapegrasp_msgs/msg/TaskSetup``     once, first     transient local, 1
``/shapegrasp/grasp``            ``shapegrasp_msgs/msg/Grasp``         each grasp      transient local, 1
``/camera/image/compressed``     ``sensor_msgs/msg/CompressedImage``   every frame     reliable, volatile
``/shapegrasp/hand_state``       ``sensor_msgs/msg/JointState``        every frame     reliable, volatile
``/shapegrasp/command``          ``sensor_msgs/msg/JointState``        every frame     reliable, volatile
``/shapegrasp/error``            ``shapegrasp_msgs/msg/ShapingError``  every frame     reliable, volatile
``/shapegrasp/stop``             ``shapegrasp_msgs/msg/Stop``          once, last      transient local, 1
===============================  ====================================  ==============  =====================

The one-off topics are offered transient-local with depth 1 (latched), so
a subscriber that starts after ``ros2 bag play`` has sent them still gets
them.

Fields and units:

- Every header's ``stamp`` is the wall clock: the run's start
  (``TaskSetup.start``, taken when the log is opened) plus the frame time
  ``t``. :func:`read_log` subtracts the start again, so its times run from
  0 as the loop's do.
- ``frame_id``: ``"camera"`` (image pixels) on the image, error, grasp and
  setup topics, ``"hand"`` on hand state, command and stop.
- MCAP sequence numbers count each topic's messages from 1;
  ``ShapingError.seq`` is the frame number from 0.
- Hand state: ``name`` the finger names (from the grasp), ``position`` the
  proximal angles (rad); ``effort`` the fingers' force in the hand's own
  unit, named in ``ShapingError.force_unit`` (``"N"`` for the simulated
  hand, ``"strain count"`` for the BH8-262: ``|SG - baseline|``), which is
  also where the force has a field of its own (``ShapingError.force``).
  Command: the commanded angles (rad).
- Setup: JSON of the task's settings and contours. Grasp: the first grasp
  at t = 0, then each regrasp when it is made (the frames' ``grasp_index``
  counts them), with its hand configuration (``config_names``,
  ``config_values``) and finger paths (``path_xy``: open end, closed end,
  per finger). Stop: the stop reason and message, and in ``details`` (JSON)
  what the run's summary holds beyond the frames (the stop thresholds,
  every grasp, timings).

The custom types are defined once, in :data:`MSG_DEFS`; the per-frame
fields of ``ShapingError`` come from :data:`ERROR_FIELDS` (row key = field
name). Adding a per-frame value is one entry there: :meth:`RunLog.frame`
writes it from the loop's row dict and :func:`read_log` gives it back.
:func:`write_msg_package` writes the ament package ``shapegrasp_msgs``
(``ros/shapegrasp_msgs`` in the repository) that ``ros2 bag play`` needs
to publish these types.

Surviving a crash: after each frame the pending MCAP chunk is closed and
flushed to the operating system, so a run killed with ``kill -9`` leaves
every frame but possibly the one being written. Such a log has no
``metadata.yaml`` and no MCAP summary, so indexed readers (``ros2 bag``,
Foxglove) reject it; :func:`read_log` recovers the messages by scanning the
records (``recovered=True``), and :func:`repair` (``shapegrasp replay
--repair``) writes a closed copy that every reader opens.
"""

import json
import dataclasses
import shutil
import struct
import time
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import numpy as np

from .errors import InvalidInput, optional_import

__all__ = ["MSG_DEFS", "ERROR_FIELDS", "TOPICS", "RunLog", "read_log", "repair", "LogData", "typestore",
           "write_msg_package", "msg_package_files", "shaping_error_def"]

# Per-frame values of ShapingError: (key in the loop's row dict = field name, ROS type).
ERROR_FIELDS = (
    ("phase", "string"),
    ("error_px", "float64[]"),
    ("global_mse", "float64"),
    ("drift_px", "float64[]"),
    ("centroid_px", "float64[]"),
    ("force", "float64[]"),
    ("grasp_index", "int32"),
    ("global_mse_fixed", "float64"),
    ("iou", "float64"),
    ("chamfer_px", "float64"),
    ("rotation_deg", "float64"),
)
# Row keys that go to the JointState topics: key -> (topic key, JointState field).
JOINT_FIELDS = {"finger_rad": ("state", "position"), "command_rad": ("command", "position")}
NOT_LOGGED = {"t"}  # the frame time is the stamp


def shaping_error_def(fields):
    """The ShapingError message definition with the per-frame `fields` ((name, ROS type) pairs)."""
    return ("std_msgs/Header header\nuint32 seq\nstring[] finger_names\nstring force_unit\n"
            + "".join(f"{kind} {name}\n" for name, kind in fields) + "float64[] contour_xy\n")


MSG_DEFS = {
    "shapegrasp_msgs/msg/TaskSetup": "std_msgs/Header header\nbuiltin_interfaces/Time start\nstring json\n",
    "shapegrasp_msgs/msg/Grasp": (
        "std_msgs/Header header\nstring hand\nfloat64 theta_c_deg\nfloat64 phi_deg\nfloat64 total_delta_r\n"
        "string[] finger_names\nfloat64[] finger_theta_deg\nfloat64[] contact_xy\nfloat64[] target_xy\n"
        "float64[] finger_delta_r\nfloat64[] candidate_theta_deg\nfloat64[] candidate_delta_r\nuint32 valid_grasps\n"
        "string method\nstring[] config_names\nfloat64[] config_values\nfloat64[] path_xy\n"
    ),
    "shapegrasp_msgs/msg/ShapingError": shaping_error_def(ERROR_FIELDS),
    "shapegrasp_msgs/msg/Stop": "std_msgs/Header header\nstring reason\nstring message\nuint32 frames\nstring details\n",
}
TOPICS = {
    "setup": ("/shapegrasp/setup", "shapegrasp_msgs/msg/TaskSetup"),
    "grasp": ("/shapegrasp/grasp", "shapegrasp_msgs/msg/Grasp"),
    "image": ("/camera/image/compressed", "sensor_msgs/msg/CompressedImage"),
    "state": ("/shapegrasp/hand_state", "sensor_msgs/msg/JointState"),
    "command": ("/shapegrasp/command", "sensor_msgs/msg/JointState"),
    "error": ("/shapegrasp/error", "shapegrasp_msgs/msg/ShapingError"),
    "stop": ("/shapegrasp/stop", "shapegrasp_msgs/msg/Stop"),
}
FRAME_IDS = {"setup": "camera", "grasp": "camera", "image": "camera", "error": "camera", "state": "hand",
             "command": "hand", "stop": "hand"}
LATCHED = ("setup", "grasp", "stop")
JPEG_QUALITY = 90
PACKAGE_VERSION = "0.1.0"
_INFINITE = (9223372036, 854775807)  # how rosbag2 (Humble) writes an infinite QoS duration
_TOPIC_KEY = {topic: key for key, (topic, _) in TOPICS.items()}


def _rosbags():
    optional_import("rosbags", "run logs", "logs")


def typestore(extra=None):
    """A ROS 2 Humble typestore with the ``shapegrasp_msgs`` types registered.

    Parameters
    ----------
    extra : dict, optional
        Type name -> message definition, registered over :data:`MSG_DEFS`
        (a log's own definitions, when reading it).
    """
    _rosbags()
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in (MSG_DEFS | (extra or {})).items():
        parsed = get_types_from_msg(text, name)
        types.update({k: v for k, v in parsed.items() if k.startswith("shapegrasp_msgs/")})
    store.register(types)
    return store


def _qos(latched):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(*_INFINITE)
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE, inf, inf,
               QosLiveliness.AUTOMATIC, inf, False)


def _encode(kind, value, what):
    try:
        if kind.endswith("[]"):
            base = kind[:-2]
            if base == "string":
                return [str(v) for v in value]
            return np.asarray(value, float if base.startswith("float") else np.int64).reshape(-1)
        if kind == "string":
            return str(value)
        if kind == "bool":
            return bool(value)
        return float(value) if kind.startswith("float") else int(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"run log: frame field '{what}' = {value!r} is not a {kind}: {exc}") from None


def _decode(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


class RunLog:
    """Writes one run's rosbag2 (MCAP) log into the folder `path`.

    An existing log at `path` is replaced.

    Parameters
    ----------
    path : str or Path
    force_unit : str
        The unit of the hand's force (``Hand.force_unit``).
    finger_names : sequence of str, optional
        Otherwise taken from the grasp (:meth:`grasp`), or ``F1..Fn`` when
        frames come with no grasp logged.
    start_ns : int, optional
        Wall-clock start of the run (ns since the epoch); now by default.
    """

    def __init__(self, path, force_unit="N", finger_names=None, start_ns=None):
        _rosbags()
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.store = typestore()
        self.path = Path(path)
        self.force_unit = str(force_unit)
        self.finger_names = None if finger_names is None else [str(n) for n in finger_names]
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        if self.path.exists():
            shutil.rmtree(self.path)
        self.writer = Writer(self.path, version=8, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conn = {key: self.writer.add_connection(topic, msgtype, typestore=self.store,
                                                     offered_qos_profiles=[_qos(key in LATCHED)])
                     for key, (topic, msgtype) in TOPICS.items()}
        self.sequence = {key: 0 for key in TOPICS}
        self.frames = 0
        self._closed = False

    def _header(self, key, t):
        ns = self.start_ns + int(round(t * 1e9))
        T = self.store.types
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=FRAME_IDS[key]), ns

    def _write(self, key, msg, ns):
        """Write one message with its topic's next MCAP sequence number."""
        from rosbags.rosbag2.storage_mcap import write_record, write_uint16, write_uint32, write_uint64

        conn = self.conn[key]
        data = self.store.serialize_cdr(msg, TOPICS[key][1])
        self.sequence[key] += 1
        # rosbags' MCAP writer (pinned: 0.11.9) always writes sequence 0; this is its write() with the sequence
        storage = self.writer.storage
        storage.message_start_time = min(ns, storage.message_start_time)
        storage.message_end_time = max(ns, storage.message_end_time)
        storage.channel_stats[conn.id] += 1
        chunk = storage.chunk
        chunk.message_start_time = min(ns, chunk.message_start_time)
        chunk.message_end_time = max(ns, chunk.message_end_time)
        chunk.msgs[conn.id].append((ns, chunk.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, conn.id)
        write_uint32(rec, self.sequence[key])
        write_uint64(rec, ns)
        write_uint64(rec, ns)
        rec.write(data)
        write_record(chunk.bio, 0x05, rec)
        self.writer.counts[conn.id] += 1
        if chunk.bio.tell() > 2**20:
            storage.close_chunk()

    def _flush(self):
        storage = self.writer.storage
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def setup(self, data, t=0.0):
        header, ns = self._header("setup", t)
        T = self.store.types
        start = T["builtin_interfaces/msg/Time"](sec=self.start_ns // 10**9, nanosec=self.start_ns % 10**9)
        self._write("setup", T[TOPICS["setup"][1]](header=header, start=start, json=json.dumps(data)), ns)
        self._flush()

    def grasp(self, grasp, t=0.0):
        """Log a grasp: the first one, and each regrasp at the time it is made."""
        header, ns = self._header("grasp", t)
        f = grasp.fingers
        config = dict(getattr(grasp, "config", None) or {})
        if self.finger_names is None:
            self.finger_names = [x.name for x in f]
        msg = self.store.types[TOPICS["grasp"][1]](
            header=header, hand=grasp.hand, theta_c_deg=grasp.theta_c_deg, phi_deg=grasp.phi_deg,
            total_delta_r=grasp.total_delta_r, finger_names=[x.name for x in f],
            finger_theta_deg=np.array([x.theta_deg for x in f]),
            contact_xy=np.array([c for x in f for c in x.contact]), target_xy=np.array([c for x in f for c in x.target]),
            finger_delta_r=np.array([x.delta_r for x in f]),
            candidate_theta_deg=np.asarray(grasp.candidate_theta_deg, float),
            candidate_delta_r=np.asarray(grasp.candidate_delta_r, float), valid_grasps=int(grasp.valid_grasps),
            method=str(getattr(grasp, "method", "") or ""), config_names=list(config),
            config_values=np.array([float(v) for v in config.values()]),
            path_xy=np.array([c for x in f if getattr(x, "path", None) is not None for end in x.path for c in end],
                             float),
        )
        self._write("grasp", msg, ns)
        self._flush()

    def frame(self, t, frame, contour, row):
        """One loop frame: image, hand state, command and errors; flushed.

        Parameters
        ----------
        t : float
            Frame time from the run's start (s).
        frame : (H, W, 3) uint8 ndarray
            BGR image.
        contour : (N, 2) float ndarray or None
        row : dict
            The loop's values: every key of :data:`ERROR_FIELDS` and
            :data:`JOINT_FIELDS` (``t`` may be there too); any other key is
            an error, so that no value is dropped unnoticed.
        """
        import cv2

        unknown = set(row) - {k for k, _ in ERROR_FIELDS} - set(JOINT_FIELDS) - NOT_LOGGED
        if unknown:
            raise InvalidInput(f"run log: frame field(s) {', '.join(sorted(map(repr, unknown)))} have no place in "
                               "the log; add them to recording.ERROR_FIELDS")
        missing = ({k for k, _ in ERROR_FIELDS} | set(JOINT_FIELDS)) - set(row)
        if missing:
            raise InvalidInput(f"run log: the frame lacks field(s) {', '.join(sorted(map(repr, missing)))}")
        n = len(np.asarray(row["finger_rad"]).reshape(-1))
        names = self.finger_names if self.finger_names is not None else [f"F{i + 1}" for i in range(n)]
        if len(names) != n:
            raise InvalidInput(f"run log: the frame has {n} finger values but the log names {len(names)} fingers")
        values = {name: _encode(kind, row[name], name) for name, kind in ERROR_FIELDS}  # all checked before writing
        positions = {key: _encode("float64[]", row[what], what) for what, (key, _) in JOINT_FIELDS.items()}
        ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise InvalidInput(f"run log: frame at t={t:g} s could not be JPEG-encoded (shape {np.shape(frame)})")
        T = self.store.types
        header, ns = self._header("image", t)
        self._write("image", T[TOPICS["image"][1]](header=header, format="jpeg", data=jpeg.reshape(-1)), ns)
        empty = np.zeros(0)
        for key in ("state", "command"):
            header, ns = self._header(key, t)
            self._write(key, T[TOPICS[key][1]](
                header=header, name=list(names), position=positions[key], velocity=empty,
                effort=values["force"] if key == "state" else empty), ns)
        header, ns = self._header("error", t)
        self._write("error", T[TOPICS["error"][1]](
            header=header, seq=self.frames, finger_names=list(names), force_unit=self.force_unit, **values,
            contour_xy=np.asarray(contour, float).reshape(-1) if contour is not None else empty), ns)
        self.frames += 1
        self._flush()

    def stop(self, reason, message, t, details=None):
        """Log the stop; `details` (JSON-ready dict): what the run's summary holds that the frames do not."""
        header, ns = self._header("stop", t)
        self._write("stop", self.store.types[TOPICS["stop"][1]](
            header=header, reason=str(reason), message=str(message), frames=self.frames,
            details=json.dumps(details or {}, default=str)), ns)

    def close(self):
        if not self._closed:
            self._closed = True
            self.writer.close()


@dataclass
class LogData:
    """What a log holds, decoded.

    Attributes
    ----------
    setup : dict
    grasp : dict
        Every field of the first Grasp message but the header.
    grasps : list of dict
        Every Grasp message's fields: the first grasp and each regrasp.
    frames : list of (float, bytes)
        Frame time (s from the start) and JPEG.
    rows : list of dict
        Per frame: ``t``, every :data:`ERROR_FIELDS` value, ``finger_rad``,
        ``command_rad``, ``seq`` and any further field the log's
        ShapingError holds.
    contours : list of (N, 2) ndarray or None
    stop : dict
        ``stop_reason``, ``stop_message``, ``frames`` and ``details`` (what
        the live summary held beyond the frames: thresholds, grasps,
        timings; empty in older logs).
    finger_names : list of str
    force_unit : str
    start_ns : int
        The run's wall-clock start (ns since the epoch; 0 for logs that do
        not record it).
    recovered : bool
        The log was left unclosed (by a crash) and read by scanning.
    skipped : int
        Messages that could not be decoded (the one a crash cut).
    """

    setup: dict = None
    grasp: dict = None
    grasps: list = field(default_factory=list)
    frames: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    contours: list = field(default_factory=list)
    stop: dict = None
    finger_names: list = None
    force_unit: str = None
    start_ns: int = 0
    recovered: bool = False
    skipped: int = 0


def _iter_raw(path, schemas=None):
    """(topic, msgtype, ns, raw) from a log, recovering an unclosed one.

    `schemas`, a dict, receives each type's message definition as the log
    stores it.
    """
    path = Path(path)
    schemas = {} if schemas is None else schemas
    if (path / "metadata.yaml").is_file():
        from rosbags.rosbag2 import Reader
        from rosbags.rosbag2.errors import ReaderError

        try:
            with Reader(path) as reader:
                for conn in reader.connections:
                    schemas[conn.msgtype] = conn.msgdef.data
                for conn, ns, raw in reader.messages():
                    yield conn.topic, conn.msgtype, ns, raw
        except ReaderError as exc:
            raise InvalidInput(f"run log '{path}' cannot be read: {exc}") from None
        return
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise InvalidInput(f"'{path}' is not a run log: no metadata.yaml and no .mcap file")
    optional_import("mcap", "recovering an unclosed log", "logs")
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    with open(files[0], "rb") as fh:
        reader = NonSeekingReader(fh, validate_crcs=False)
        try:
            # in file order: log-time order would need the (missing) summary
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                schemas.setdefault(schema.name, schema.data.decode("utf-8", "replace"))
                yield channel.topic, schema.name, message.log_time, message.data
        except (McapError, EOFError, ValueError, struct.error):  # the tail the crash cut: the end of the log
            return


def _load(path):
    """Every message of a log, decoded with the log's own type definitions."""
    schemas = {}
    raw = list(_iter_raw(path, schemas))
    ours = {name: text for name, text in schemas.items() if name.startswith("shapegrasp_msgs/")}
    try:
        store = typestore(ours)
    except Exception as exc:  # noqa: BLE001  rosbags raises several types for a bad definition
        raise InvalidInput(f"run log '{path}' holds message definitions this shapegrasp cannot read: {exc}") from None
    closed = (Path(path) / "metadata.yaml").is_file()
    out, skipped = [], 0
    for topic, msgtype, ns, data in raw:
        try:
            out.append((topic, ns, store.deserialize_cdr(data, msgtype)))
        except Exception as exc:  # noqa: BLE001  rosbags raises several types for bad CDR
            if closed:  # a closed log has no cut message: this one is broken
                raise InvalidInput(f"run log '{path}': a {msgtype} message on {topic} cannot be decoded: {exc}") \
                    from None
            skipped += 1  # the message a crash cut; counted in LogData.skipped
    return out, skipped


def _fields(msg, skip=("header",)):
    return {f.name: _decode(getattr(msg, f.name)) for f in dataclasses.fields(msg)
            if f.name not in skip and not f.name.startswith("__")}


def read_log(path):
    """Decode a run log (closed, or left by a crash).

    Returns
    -------
    LogData
    """
    _rosbags()
    path = Path(path)
    if not path.exists():
        raise InvalidInput(f"run log '{path}' does not exist")
    if path.is_file() and path.suffix == ".mcap" and (path.parent / "metadata.yaml").is_file():
        path = path.parent  # a closed log's .mcap: read the whole log (its folder)
    if path.is_dir() and not (path / "metadata.yaml").is_file() and not any(path.glob("*.mcap")) \
            and (path / "rosbag").is_dir():
        raise InvalidInput(f"'{path}' is a run's output folder, not its log: give '{path / 'rosbag'}'")
    messages, skipped = _load(path)
    data = LogData(recovered=not (path / "metadata.yaml").is_file(), skipped=skipped)
    for topic, ns, msg in messages:
        if _TOPIC_KEY.get(topic) == "setup":
            data.setup = json.loads(msg.json)
            start = getattr(msg, "start", None)
            data.start_ns = 0 if start is None else start.sec * 10**9 + start.nanosec
            break
    if data.setup is None:
        raise InvalidInput(f"run log '{path}' has no task setup: it is not a shapegrasp log or was cut at once")
    pending = {}
    for topic, ns, msg in messages:
        key = _TOPIC_KEY.get(topic)
        if key == "stop":
            if hasattr(msg, "reason"):
                data.stop = {"stop_reason": msg.reason, "stop_message": msg.message, "frames": int(msg.frames)}
                details = getattr(msg, "details", "")  # logs before it carried none
                data.stop["details"] = json.loads(details) if details else {}
            else:  # logs before the Stop type carried JSON
                data.stop = json.loads(msg.json)
        elif key == "grasp":
            data.grasps.append(_fields(msg))
            data.grasp = data.grasps[0]
        elif key in ("image", "state", "command", "error"):
            pending.setdefault(ns, {})[key] = msg
            if len(pending[ns]) == 4:  # a whole frame: image, state, command, error
                _frame(data, (ns - data.start_ns) / 1e9, pending.pop(ns))
    return data


def _frame(data, t, msgs):
    img, state, cmd, err = msgs["image"], msgs["state"], msgs["command"], msgs["error"]
    data.frames.append((t, bytes(img.data)))
    row = {"t": t}
    row.update(_fields(err, skip=("header", "finger_names", "force_unit", "contour_xy")))
    row["finger_rad"] = state.position.tolist()
    row["command_rad"] = cmd.position.tolist()
    row.setdefault("force", state.effort.tolist())
    data.rows.append(row)
    data.finger_names = list(getattr(err, "finger_names", state.name))
    data.force_unit = getattr(err, "force_unit", None)
    data.contours.append(err.contour_xy.reshape(-1, 2) if len(err.contour_xy) else None)


def repair(path, dest=None):
    """Write a closed copy of a log left by a crash; returns its path."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    dest = Path(dest) if dest is not None else path.with_name(path.name + "-repaired")
    if dest.exists():
        shutil.rmtree(dest)
    schemas = {}
    raw = list(_iter_raw(path, schemas))
    store = typestore({k: v for k, v in schemas.items() if k.startswith("shapegrasp_msgs/")})
    writer = Writer(dest, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {}
    try:
        for topic, msgtype, ns, data in raw:
            if topic not in conns:
                key = _TOPIC_KEY.get(topic)
                qos = [_qos(key in LATCHED)] if key is not None else []
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=qos)
            writer.write(conns[topic], ns, data)
    finally:
        writer.close()
    return dest


# -- the ament package ------------------------------------------------------------

_CMAKE = """cmake_minimum_required(VERSION 3.8)
project(shapegrasp_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${{PROJECT_NAME}}
{files}
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
"""

_PACKAGE_XML = """<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>shapegrasp_msgs</name>
  <version>{version}</version>
  <description>Message types of shapegrasp's run logs (generated from shapegrasp.recording.MSG_DEFS).</description>
  <maintainer email="shapegrasp@example.org">shapegrasp</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
"""

_README = """# shapegrasp_msgs

Generated by `shapegrasp.recording.write_msg_package` from `MSG_DEFS`; do
not edit by hand. Build it in a ROS 2 workspace so that `ros2 bag play`
publishes shapegrasp's own topics:

    cp -r ros/shapegrasp_msgs ~/ws/src/ && cd ~/ws && colcon build --packages-select shapegrasp_msgs
    source install/setup.bash && ros2 bag play out/rosbag
"""


def msg_package_files():
    """The files of the ``shapegrasp_msgs`` package: relative path -> text."""
    names = sorted(name.rsplit("/", 1)[1] for name in MSG_DEFS)
    files = {f"msg/{n}.msg": MSG_DEFS[f"shapegrasp_msgs/msg/{n}"] for n in names}
    files["CMakeLists.txt"] = _CMAKE.format(files="\n".join(f'  "msg/{n}.msg"' for n in names))
    files["package.xml"] = _PACKAGE_XML.format(version=PACKAGE_VERSION)
    files["README.md"] = _README
    return files


def write_msg_package(folder):
    """Write the ament package ``shapegrasp_msgs`` into `folder`; returns its path.

    ``python -c "from shapegrasp.recording import write_msg_package; write_msg_package('ros/shapegrasp_msgs')"``
    regenerates the copy in the repository.
    """
    folder = Path(folder)
    if folder.name != "shapegrasp_msgs":
        raise InvalidInput(f"the package folder must be named 'shapegrasp_msgs', got '{folder.name}'")
    for rel, text in msg_package_files().items():
        out = folder / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    for old in (folder / "msg").glob("*.msg"):  # a type dropped from MSG_DEFS
        if f"msg/{old.name}" not in msg_package_files():
            old.unlink()
    return folder
