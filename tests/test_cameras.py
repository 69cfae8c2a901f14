import sys
import time

import cv2
import numpy as np
import pytest

from common import disk_image
from shapegrasp.cameras import CameraError, EndOfStream, open_camera
from shapegrasp.errors import InvalidInput, MissingDependency


def _frames(n):
    return [disk_image(center=(150 + 5 * i, 120)) for i in range(n)]


def test_image_file_repeats_at_the_frame_rate(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), _frames(1)[0])
    with open_camera(tmp_path / "a.png", repeat=3, fps=10) as cam:
        got = list(cam)
    assert [t for t, _ in got] == [0.0, 0.1, 0.2]
    assert got[0][1].shape == (240, 320, 3)


def test_folder_in_name_order(tmp_path):
    for i, f in enumerate(_frames(3)):
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), f)
    (tmp_path / "notes.txt").write_text("not an image")
    with open_camera(f"folder:{tmp_path}") as cam:
        frames = [f for _, f in cam]
    assert len(frames) == 3
    xs = [np.nonzero((f[:, :, 2] > 200) & (f[:, :, 0] < 100))[1].mean() for f in frames]
    assert xs == sorted(xs)
    with pytest.raises(EndOfStream):
        cam.read()
    (tmp_path / "empty").mkdir()
    with pytest.raises(CameraError, match="holds no images"):
        open_camera(tmp_path / "empty")


def test_video_file(tmp_path):
    path = tmp_path / "v.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15.0, (320, 240))
    for f in _frames(5):
        writer.write(f)
    writer.release()
    with open_camera(path) as cam:
        got = list(cam)
    assert len(got) == 5 and got[1][0] == pytest.approx(1 / 15)


def test_missing_device_is_a_clear_error_not_a_hang():
    t0 = time.monotonic()
    with pytest.raises(CameraError, match="no camera at device index 9"):
        open_camera("device:9")
    assert time.monotonic() - t0 < 10
    with pytest.raises(InvalidInput, match="must be an index"):
        open_camera("device:front")


def test_kinect_fakenect_dump(tmp_path):
    # fakenect-record's layout: INDEX.txt naming r- (RGB PPM), d- (depth PGM) and a- files
    names = []
    for i, f in enumerate(_frames(3)):
        t = 1700000000.25 + i / 30
        rgb = f"r-{t:.6f}-{i}.ppm"
        cv2.imwrite(str(tmp_path / rgb), f)
        depth = f"d-{t + 0.001:.6f}-{i}.pgm"
        cv2.imwrite(str(tmp_path / depth), np.full((240, 320), 800, np.uint16))
        names += [depth, rgb, f"a-{t:.6f}-{i}.dump"]
    (tmp_path / "INDEX.txt").write_text("\n".join(names) + "\n")
    with open_camera(f"kinect:{tmp_path}") as cam:
        got = list(cam)
    assert len(got) == 3
    assert got[2][0] == pytest.approx(2 / 30, abs=1e-5)
    np.testing.assert_array_equal(got[0][1], _frames(1)[0])
    with pytest.raises(CameraError, match="not a fakenect dump"):
        open_camera(f"kinect:{tmp_path / 'nothing'}")


FAKENECT = "/usr/lib/x86_64-linux-gnu/fakenect/libfreenect.so.0.5"
REAL_FREENECT = "/lib/x86_64-linux-gnu/libfreenect.so.0.5"
KINECT_READER = """
from shapegrasp.cameras import open_camera
cam = open_camera("kinect:")
for _ in range(2):
    t, frame = cam.read()
    print("ROW", frame.shape[0], frame.shape[1], int(frame[0, 0, 0]), int(frame[0, 0, 2]), int(frame[150, 150, 1]))
"""


def test_kinect_through_libfreenect_on_a_fakenect_dump(tmp_path):
    import os
    import subprocess
    import sys

    if not (os.path.exists(FAKENECT) and os.path.exists(REAL_FREENECT)):
        pytest.skip("libfreenect and its fakenect library are not installed (scripts/system-deps.sh installs them)")
    pytest.importorskip("freenect", reason="libfreenect's Python binding is not installed: pip install freenect")
    names = []
    for i in range(3):  # written as fakenect-record writes it: one-line headers, raw RGB
        t = 1000.0 + i / 30
        rgb = np.zeros((480, 640, 3), np.uint8)
        rgb[:, :, 0] = 50 * (i + 1)
        rgb[100:200, 100:300, 1] = 200
        (tmp_path / f"r-{t:f}-{1000 + i}.ppm").write_bytes(b"P6 640 480 255\n" + rgb.tobytes())
        depth = np.full((480, 640), 800, np.uint16)
        (tmp_path / f"d-{t + 0.001:f}-{2000 + i}.pgm").write_bytes(b"P5 640 480 65535\n" + depth.tobytes())
        names += [f"d-{t + 0.001:f}-{2000 + i}.pgm", f"r-{t:f}-{1000 + i}.ppm"]
    (tmp_path / "INDEX.txt").write_text("\n".join(names) + "\n")
    # fakenect lacks a few symbols libfreenect_sync needs: the real library, preloaded second, supplies them
    env = dict(os.environ, FAKENECT_PATH=str(tmp_path), LD_PRELOAD=f"{FAKENECT} {REAL_FREENECT}")
    proc = subprocess.run([sys.executable, "-c", KINECT_READER], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    # fakenect prints its own notes ("Warning: ...") on stdout at times: keep our rows only
    rows = [list(map(int, line.split()[1:])) for line in proc.stdout.split("\n") if line.startswith("ROW ")]
    # BGR out of libfreenect's RGB: red 50, 100 lands in the third channel
    assert rows == [[480, 640, 0, 50, 200], [480, 640, 0, 100, 200]]


def test_optional_sources_say_what_to_install(monkeypatch):
    # as if the packages were not installed (a None entry makes their import fail), whatever this machine has
    monkeypatch.setitem(sys.modules, "freenect", None)
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(MissingDependency, match="freenect"):
        open_camera("kinect:")
    with pytest.raises(MissingDependency, match="pyrealsense2"):
        open_camera("realsense:")


def _record_realsense(path, frames):
    """Write a RealSense recording with librealsense's own recorder, from a software device."""
    rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 is not installable on this platform")
    h, w = frames[0].shape[:2]
    dev = rs.software_device()
    sensor = dev.add_sensor("Color")
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = w, h, 300.0, 300.0, w / 2, h / 2
    intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid, vs.width, vs.height, vs.fps, vs.bpp = rs.stream.color, 0, 0, w, h, 30, 3
    vs.fmt, vs.intrinsics = rs.format.bgr8, intr
    profile = sensor.add_video_stream(vs)
    recorder = rs.recorder(str(path), dev)
    sensor.open(profile)
    queue = rs.frame_queue(10)
    sensor.start(queue)
    for i, img in enumerate(frames):
        f = rs.software_video_frame()
        f.pixels, f.bpp, f.stride, f.timestamp = np.ascontiguousarray(img), 3, w * 3, i * 1000 / 30
        f.domain, f.frame_number, f.profile = rs.timestamp_domain.hardware_clock, i, profile.as_video_stream_profile()
        sensor.on_video_frame(f)
        time.sleep(0.03)
    sensor.stop()
    sensor.close()
    del recorder  # closes the file


def test_realsense_recording(tmp_path):
    frames = _frames(4)
    _record_realsense(tmp_path / "rec.db3", frames)
    with open_camera(f"realsense:{tmp_path / 'rec.db3'}", timeout_ms=1000) as cam:
        got = list(cam)
    assert len(got) == 4
    assert got[1][0] == pytest.approx(1 / 30, abs=1e-3)
    np.testing.assert_array_equal(got[2][1], frames[2])
    with pytest.raises(CameraError, match="does not exist"):
        open_camera(f"realsense:{tmp_path / 'none.db3'}")


def test_rosbag_image_topic(tmp_path):
    from shapegrasp.recording import RunLog

    log = RunLog(tmp_path / "bag")
    log.setup({"version": 1})
    row = {"finger_rad": [0, 0, 0], "command_rad": [0, 0, 0], "force": [0, 0, 0], "phase": "approach",
           "error_px": [1, 2, 3], "global_mse": 4.0, "drift_px": [0, 0], "centroid_px": [160, 120],
           "grasp_index": 0, "global_mse_fixed": 4.0, "iou": 0.9, "chamfer_px": 1.0, "rotation_deg": 0.0}
    for i, f in enumerate(_frames(4)):
        log.frame(i / 30, f, None, row)
    log.close()
    with open_camera(f"rosbag:{tmp_path / 'bag'}") as cam:
        got = list(cam)
    assert len(got) == 4 and got[3][0] == pytest.approx(0.1)
    assert np.abs(got[0][1].astype(int) - _frames(1)[0]).mean() < 3  # JPEG
    with pytest.raises(CameraError, match="not a closed rosbag2 log"):
        open_camera(f"rosbag:{tmp_path}")


def test_unknown_spec():
    with pytest.raises(InvalidInput, match="not a camera source"):
        open_camera("webcam")
