"""The interactive setup, driven headless with synthetic mouse and key events (Agg)."""

import json
import os
import shutil
import subprocess
import sys
import time

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import KeyEvent, MouseEvent  # noqa: E402
from matplotlib.testing.widgets import click_and_drag  # noqa: E402

from common import disk_image  # noqa: E402
from shapegrasp.setup_gui import SetupSession, SetupWindow  # noqa: E402
from shapegrasp.tasksetup import load_setup  # noqa: E402


def _mouse(win, kind, x, y, button=1):
    canvas = win.fig.canvas
    px, py = win.ax_img.transData.transform((x, y))
    canvas.callbacks.process(kind, MouseEvent(kind, canvas, px, py, button=button))


def _key(win, key):
    canvas = win.fig.canvas
    canvas.callbacks.process("key_press_event", KeyEvent("key_press_event", canvas, key))


@pytest.fixture
def window(tmp_path):
    session = SetupSession(disk_image(), image_ref="frame.png")
    win = SetupWindow(session, tmp_path / "setup.json")
    yield win
    plt.close(win.fig)


def test_crop_click_draw_undo_and_save(window, tmp_path):
    s = window.session
    click_and_drag(window.selector, start=(60, 30), end=(260, 210))  # crop
    assert s.roi == (60, 30, 200, 180)
    _key(window, "o")
    _mouse(window, "button_press_event", 160, 150)  # click the object
    assert s.region is not None and s.region.area == pytest.approx(np.pi * 60**2, rel=0.03)
    _key(window, "d")
    corners = [(215, 120), (160, 72), (105, 120), (160, 170)]  # a diamond inside the disk
    for x, y in corners + [(150, 150)]:
        _mouse(window, "button_press_event", x, y)
    _key(window, "u")  # undo the stray last vertex
    assert len(s.vertices) == 4
    _key(window, "enter")
    np.testing.assert_allclose(s.desired, corners)
    assert s.grasp is not None or "not graspable" in s.message
    _key(window, "s")
    saved = load_setup(tmp_path / "setup.json")
    assert saved.point == pytest.approx((160.0, 150.0)) and saved.roi == (60.0, 30.0, 200.0, 180.0)
    np.testing.assert_allclose(saved.desired, corners)
    data = json.loads((tmp_path / "setup.json").read_text())
    assert data["version"] == 1 and data["image"] == "frame.png"


def test_library_shape_pose_keys_and_live_panel(window):
    s = window.session
    _key(window, "o")
    _mouse(window, "button_press_event", 160, 150)
    _key(window, "l")  # library mode: the first shape is fitted at once
    window.radio.set_active(5)  # star
    assert s.shape == "star" and s.desired is not None
    before = s.desired.mean(axis=0)
    _key(window, "right")
    _key(window, "down")
    np.testing.assert_allclose(s.desired.mean(axis=0) - before, (5, 5), atol=0.5)
    _key(window, "]")
    _key(window, "-")
    assert s.pose["angle"] == 5.0 and s.pose["scale"] == pytest.approx(0.76)
    assert s.grasp is not None and "graspable" in s.message  # the five-pointed star pinches at five places
    assert window.ax_prof.get_title().startswith("θc")
    _key(window, "r")
    assert s.point is None and s.desired is None


def test_tolerance_slider_resegments(window):
    s = window.session
    _key(window, "o")
    _mouse(window, "button_press_event", 160, 150)
    area = s.region.area
    window.slider.set_val(2)
    assert s.tolerances["hue_tol"] == 2 and s.region is not None
    _key(window, "u")
    assert s.tolerances["hue_tol"] == 10 and s.region.area == area


def test_freehand_stroke(window):
    s = window.session
    _key(window, "o")
    _mouse(window, "button_press_event", 160, 150)
    _key(window, "f")
    t = np.linspace(0, 2 * np.pi, 40)
    pts = np.column_stack([160 + 45 * np.cos(t), 120 + 45 * np.sin(t)])
    _mouse(window, "button_press_event", *pts[0])
    for p in pts[1:]:
        _mouse(window, "motion_notify_event", *p)
    _mouse(window, "button_release_event", *pts[-1])
    assert s.desired is not None and len(s.desired) == 40


def test_save_without_a_target_says_what_is_missing(window, tmp_path):
    _key(window, "s")
    assert "no object point" in window.session.message
    assert not (tmp_path / "setup.json").exists()


SMOKE = r"""
import sys
import matplotlib
matplotlib.use("TkAgg")
import matplotlib.pyplot as plt
sys.path.insert(0, sys.argv[2])
from common import disk_image
from shapegrasp.setup_gui import SetupSession, SetupWindow
win = SetupWindow(SetupSession(disk_image()), sys.argv[1] + "/setup.json")
win.session.click_object(160, 150)
win.session.choose_shape("flower")
win.redraw()
timer = win.fig.canvas.new_timer(interval=800)
timer.add_callback(lambda: (win.fig.savefig(sys.argv[1] + "/screen.png"), plt.close(win.fig)))
timer.start()
plt.show()
print(matplotlib.get_backend())
"""


def test_smoke_under_xvfb_with_a_real_gui_backend(tmp_path):
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed (scripts/system-deps.sh installs it): no display server to test on")
    display = f":{90 + os.getpid() % 50}"
    server = subprocess.Popen([xvfb, display, "-screen", "0", "1400x900x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        env = dict(os.environ, DISPLAY=display)
        tests_dir = os.path.dirname(__file__)
        proc = subprocess.run([sys.executable, "-c", SMOKE, str(tmp_path), tests_dir], env=env, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip().lower() == "tkagg"
        assert (tmp_path / "screen.png").stat().st_size > 10_000
    finally:
        server.terminate()
        server.wait(timeout=10)
