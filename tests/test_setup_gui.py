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

def ready():
    x, y = win.screen_position(160, 150)
    print("click", x, y, flush=True)

timer = win.fig.canvas.new_timer(interval=700)
timer.single_shot = True
timer.add_callback(ready)
timer.start()
plt.show()  # until the test presses q
print("closed", win.saved, matplotlib.get_backend(), flush=True)
"""


def test_real_tk_window_under_xvfb_with_real_key_and_mouse_events(tmp_path):
    # A real display server, the real Tk backend, and X events from xdotool: the keys reach our
    # handlers and not matplotlib's own (s would open a save dialog, l would set a log scale).
    xvfb, xdotool = shutil.which("Xvfb"), shutil.which("xdotool")
    if xvfb is None or xdotool is None:
        pytest.skip("Xvfb or xdotool is not installed (scripts/system-deps.sh installs both): no display to test on")
    display = f":{90 + os.getpid() % 50}"
    server = subprocess.Popen([xvfb, display, "-screen", "0", "1400x900x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = dict(os.environ, DISPLAY=display)

    def x(*args):
        subprocess.run([xdotool, *args], env=env, check=True, timeout=20)
        time.sleep(0.4)

    try:
        time.sleep(1.0)
        tests_dir = os.path.dirname(__file__)
        gui = subprocess.Popen([sys.executable, "-c", SMOKE, str(tmp_path), tests_dir], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = gui.stdout.readline().split()
            assert line[:1] == ["click"], gui.stderr.read()
            cx, cy = line[1], line[2]
            x("mousemove", cx, cy)
            x("key", "o")
            x("click", "1")
            x("key", "l")
            x("key", "s")
            x("key", "q")
            out, err = gui.communicate(timeout=20)  # q must have closed the window
        finally:
            if gui.poll() is None:
                gui.kill()
                gui.communicate()
        assert gui.returncode == 0, err
        assert out.split()[-1].lower() == "tkagg"
        saved = load_setup(tmp_path / "setup.json")
        assert saved.point == pytest.approx((160, 150), abs=2.0)
        assert len(saved.desired) > 100  # the library circle, fitted to the disk
    finally:
        server.terminate()
        server.wait(timeout=10)
