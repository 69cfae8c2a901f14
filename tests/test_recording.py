"""Run logs: round trip, replay equal to the live run, survival after kill -9."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from shapegrasp.errors import InvalidInput
from shapegrasp.experiment import replay, run_simulation
from shapegrasp.recording import MSG_DEFS, RunLog, msg_package_files, read_log, repair, typestore, write_msg_package

pytestmark = pytest.mark.slow  # a MuJoCo run and a killed subprocess; make test runs them

COARSE = {"mesh_size": 0.01}


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    out = tmp_path_factory.mktemp("live")
    summary = run_simulation(duration=1.0, out=out, material=COARSE, video=False, seed=2)
    return out, summary


def test_log_is_a_rosbag2_with_the_expected_topics(live):
    from rosbags.rosbag2 import Reader

    out, summary = live
    with Reader(out / "rosbag") as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert topics["/camera/image/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert topics["/shapegrasp/hand_state"] == "sensor_msgs/msg/JointState"
    assert topics["/shapegrasp/error"] == "shapegrasp_msgs/msg/ShapingError"
    for topic in ("/camera/image/compressed", "/shapegrasp/hand_state", "/shapegrasp/command", "/shapegrasp/error"):
        assert counts[topic] == summary["frames"]
    assert counts["/shapegrasp/setup"] == counts["/shapegrasp/grasp"] == counts["/shapegrasp/stop"] == 1
    assert set(MSG_DEFS) == {t for t in topics.values() if t.startswith("shapegrasp_msgs/")}


def test_round_trip_and_replay_match_the_live_run(live, tmp_path):
    out, summary = live
    data = read_log(out / "rosbag")
    assert not data.recovered and len(data.frames) == summary["frames"]
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    cols = [header.index(c) for c in ("error_px_F1", "error_px_F2", "error_px_F3", "global_mse")]
    live_rows = np.loadtxt(out / "log.csv", delimiter=",", skiprows=1, usecols=cols)
    np.testing.assert_allclose([r["error_px"] + [r["global_mse"]] for r in data.rows], live_rows, atol=1e-3)
    replayed = replay(out / "rosbag", tmp_path)
    for key, value in summary.items():
        assert replayed[key] == value, key  # every key, timings and thresholds too (logged with the stop)
    assert (tmp_path / "fig6_errors.png").is_file() and (tmp_path / "fig5_sequence.png").is_file()


def test_log_survives_kill_9(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "shapegrasp.cli", "simulate", "--duration", "30", "--no-video", "--no-progress",
           "--out", str(out)]
    with subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as proc:
        mcap = out / "rosbag" / "rosbag.mcap"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not mcap.exists() or mcap.stat().st_size < 1_500_000):
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "rosbag" / "metadata.yaml").exists()  # killed: never closed
    data = read_log(out / "rosbag")
    assert data.recovered and data.stop is None
    n = len(data.frames)
    assert n >= 10
    # every frame is whole and in order: frames are 1/30 s apart (one 5 ms step of jitter), none missing
    t = np.array([r["t"] for r in data.rows])
    np.testing.assert_allclose(np.diff(t), 1 / 30, atol=0.0051)
    assert t[-1] == pytest.approx((n - 1) / 30, abs=0.0051)  # frame times sit on the 5 ms step grid
    summary = replay(out / "rosbag", tmp_path / "replay")
    assert summary["stop_reason"] == "crashed" and summary["frames"] == n
    fixed = repair(out / "rosbag")
    assert (fixed / "metadata.yaml").is_file() and len(read_log(fixed).frames) == n


def test_replay_cli(live, capsys):
    from shapegrasp.cli import main

    out, summary = live
    assert main(["replay", str(out / "rosbag"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == summary["frames"]
    assert main(["replay", str(out / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err


# -- the log's format: clock, QoS, frame ids, sequences, types, fields ---------

REPO = Path(__file__).resolve().parents[1]


def _grasp(names=("A", "B", "C")):
    fingers = [SimpleNamespace(name=n, theta_deg=120.0 * i, contact=(1.0 + i, 2.0), target=(3.0, 4.0 + i),
                               delta_r=0.5 * i) for i, n in enumerate(names)]
    return SimpleNamespace(hand="barrett", theta_c_deg=10.0, phi_deg=40.0, total_delta_r=1.5, fingers=fingers,
                           candidate_theta_deg=[1.0, 2.0], candidate_delta_r=[0.1, 0.2], valid_grasps=7)


def _row(i):
    return {"t": i / 30, "phase": "approach" if i < 2 else "shape", "error_px": [1.0 * i, 2.0, 3.0],
            "global_mse": 4.0 + i, "finger_rad": [0.1 * i, 0.2, 0.3], "command_rad": [0.2 * i, 0.3, 0.4],
            "force": [0.0, 5.0 * i, 9.0], "drift_px": [0.5, -0.5], "centroid_px": [160.0, 120.0],
            "grasp_index": 0, "global_mse_fixed": 5.0 + i, "iou": 0.9, "chamfer_px": 1.5, "rotation_deg": 0.1 * i}


def _write_log(path, n=4, grasp=True, rows=_row, force_unit="strain count"):
    log = RunLog(path, force_unit=force_unit)
    log.setup({"version": 1})
    if grasp:
        log.grasp(_grasp())
    frame = np.full((48, 64, 3), 128, np.uint8)
    for i in range(n):
        log.frame(i / 30, frame, np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]) if i else None, rows(i))
    log.stop("converged", "done", (n - 1) / 30)
    log.close()
    return log


def test_stamps_are_wall_clock_and_read_back_from_zero(tmp_path):
    t0 = time.time()
    log = _write_log(tmp_path / "bag")
    assert abs(log.start_ns / 1e9 - t0) < 5.0
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        stamps = {}
        for conn, ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec / 1e9
            assert abs(stamp - ns / 1e9) < 1e-6 and abs(stamp - t0) < 5.0  # 2026, not 1970
            stamps.setdefault(conn.topic, []).append(stamp)
    np.testing.assert_allclose(np.diff(stamps["/shapegrasp/error"]), 1 / 30, atol=1e-6)
    data = read_log(tmp_path / "bag")
    assert data.start_ns == log.start_ns
    np.testing.assert_allclose([r["t"] for r in data.rows], np.arange(4) / 30, atol=1e-6)
    assert [t for t, _ in data.frames] == [r["t"] for r in data.rows]


def test_qos_frame_ids_sequences_and_the_stop_type(tmp_path):
    from mcap.reader import make_reader
    from ruamel.yaml import YAML

    _write_log(tmp_path / "bag")
    meta = YAML(typ="safe").load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8
    qos = {t["topic_metadata"]["name"]: YAML(typ="safe").load(t["topic_metadata"]["offered_qos_profiles"])
           for t in meta["topics_with_message_count"]}
    for topic in ("/shapegrasp/setup", "/shapegrasp/grasp", "/shapegrasp/stop"):
        assert qos[topic][0]["durability"] == 1 and qos[topic][0]["depth"] == 1  # transient local, depth 1
        assert qos[topic][0]["reliability"] == 1 and qos[topic][0]["history"] == 1
    assert qos["/shapegrasp/error"][0]["durability"] == 2  # volatile
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in meta["topics_with_message_count"]}
    assert types["/shapegrasp/stop"] == "shapegrasp_msgs/msg/Stop"
    store = typestore()
    seqs, frame_ids = {}, {}
    with open(tmp_path / "bag" / "bag.mcap", "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            seqs.setdefault(channel.topic, []).append(message.sequence)
            frame_ids.setdefault(channel.topic, set()).add(
                store.deserialize_cdr(message.data, schema.name).header.frame_id)
    assert seqs["/shapegrasp/error"] == [1, 2, 3, 4] and seqs["/camera/image/compressed"] == [1, 2, 3, 4]
    assert seqs["/shapegrasp/setup"] == seqs["/shapegrasp/stop"] == [1]
    assert all(ids and "" not in ids for ids in frame_ids.values())
    assert frame_ids["/shapegrasp/hand_state"] == {"hand"} and frame_ids["/shapegrasp/error"] == {"camera"}
    data = read_log(tmp_path / "bag")
    assert data.stop == {"stop_reason": "converged", "stop_message": "done", "frames": 4, "details": {}}
    assert [r["seq"] for r in data.rows] == [0, 1, 2, 3]


def test_every_field_comes_back_with_the_grasps_finger_names(tmp_path):
    _write_log(tmp_path / "bag")
    data = read_log(tmp_path / "bag")
    assert data.finger_names == ["A", "B", "C"] and data.force_unit == "strain count"
    for i, row in enumerate(data.rows):
        want = _row(i)
        assert set(want) | {"seq"} == set(row)
        for key, value in want.items():
            assert row[key] == pytest.approx(value), key
    assert data.contours[0] is None and data.contours[1].shape == (3, 2)
    assert data.grasp["finger_names"] == ["A", "B", "C"] and data.grasp["valid_grasps"] == 7
    # no grasp logged: names by count, never a fixed list
    _write_log(tmp_path / "bag2", grasp=False, rows=lambda i: _row(i) | {"finger_rad": [0.1, 0.2],
                                                                        "command_rad": [0.1, 0.2]})
    assert read_log(tmp_path / "bag2").finger_names == ["F1", "F2"]


def test_a_new_frame_field_is_one_entry_and_old_readers_still_decode_it(tmp_path, monkeypatch):
    import shapegrasp.recording as recording

    fields = recording.ERROR_FIELDS + (("contact_area", "float64"), ("object_pose", "float64[]"))
    defs = dict(recording.MSG_DEFS, **{"shapegrasp_msgs/msg/ShapingError": recording.shaping_error_def(fields)})
    with monkeypatch.context() as m:
        m.setattr(recording, "ERROR_FIELDS", fields)
        m.setattr(recording, "MSG_DEFS", defs)
        _write_log(tmp_path / "bag", rows=lambda i: _row(i) | {"contact_area": 0.9 + 0.01 * i,
                                                                  "object_pose": [1.0, 2.0, 0.5]})
    # read with the unchanged module: the log's own definition decodes the new fields
    data = read_log(tmp_path / "bag")
    assert [r["contact_area"] for r in data.rows] == pytest.approx([0.9, 0.91, 0.92, 0.93])
    assert data.rows[2]["object_pose"] == [1.0, 2.0, 0.5]


def test_unknown_or_missing_frame_fields_are_errors(tmp_path):
    log = RunLog(tmp_path / "bag")
    frame = np.zeros((8, 8, 3), np.uint8)
    try:
        with pytest.raises(InvalidInput, match="'contact_area' have no place in the log; add them to "
                                               "recording.ERROR_FIELDS"):
            log.frame(0.0, frame, None, _row(0) | {"contact_area": 1.0})
        with pytest.raises(InvalidInput, match="lacks field.*'force'"):
            log.frame(0.0, frame, None, {k: v for k, v in _row(0).items() if k != "force"})
        with pytest.raises(InvalidInput, match="'global_mse' = 'x' is not a float64"):
            log.frame(0.0, frame, None, _row(0) | {"global_mse": "x"})
        assert log.frames == 0
    finally:
        log.close()


def test_msg_package_equals_the_definitions_and_the_log(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_types_from_msg

    shipped = REPO / "ros" / "shapegrasp_msgs"
    files = msg_package_files()
    for rel, text in files.items():
        assert (shipped / rel).read_text() == text, f"{rel} is stale: run write_msg_package('ros/shapegrasp_msgs')"
    assert sorted(p.name for p in (shipped / "msg").glob("*.msg")) == sorted(
        f"{n.rsplit('/', 1)[1]}.msg" for n in MSG_DEFS)
    for name, text in MSG_DEFS.items():
        assert files[f"msg/{name.rsplit('/', 1)[1]}.msg"] == text
        assert f'"msg/{name.rsplit("/", 1)[1]}.msg"' in files["CMakeLists.txt"]
    assert "<member_of_group>rosidl_interface_packages</member_of_group>" in files["package.xml"]
    # the definitions a log carries are the package's, field for field
    _write_log(tmp_path / "bag")
    with Reader(tmp_path / "bag") as reader:
        logged = {c.msgtype: c.msgdef.data for c in reader.connections if c.msgtype.startswith("shapegrasp_msgs/")}
    assert set(logged) == set(MSG_DEFS)
    for name, text in logged.items():
        msg_file = (shipped / "msg" / f"{name.rsplit('/', 1)[1]}.msg").read_text()
        assert get_types_from_msg(text, name)[name] == get_types_from_msg(msg_file, name)[name]
    out = write_msg_package(tmp_path / "shapegrasp_msgs")
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == sorted(files)
    with pytest.raises(InvalidInput, match="must be named 'shapegrasp_msgs'"):
        write_msg_package(tmp_path / "msgs")
