"""Run logs: round trip, replay equal to the live run, survival after kill -9."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from shapegrasp.experiment import replay, run_simulation
from shapegrasp.recording import MSG_DEFS, read_log, repair

COARSE = {"mesh_size": 0.01}
LIVE_ONLY = {"wall_seconds", "loop_wall_seconds", "real_time_factor", "timings_s", "mujoco_warnings"}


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
    assert set(MSG_DEFS) <= set(topics.values()) | {"shapegrasp_msgs/msg/TaskSetup"}


def test_round_trip_and_replay_match_the_live_run(live, tmp_path):
    out, summary = live
    data = read_log(out / "rosbag")
    assert not data.recovered and len(data.frames) == summary["frames"]
    live_rows = np.loadtxt(out / "log.csv", delimiter=",", skiprows=1, usecols=[2, 3, 4, 5])
    np.testing.assert_allclose([r["error_px"] + [r["global_mse"]] for r in data.rows], live_rows, atol=1e-3)
    replayed = replay(out / "rosbag", tmp_path)
    for key, value in summary.items():
        if key not in LIVE_ONLY:
            assert replayed[key] == value, key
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
