"""The setup window, driven headless with synthetic mouse and key events (Agg).

The real Tk window under Xvfb is tested in test_setup_x11.py.
"""

import json

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import KeyEvent, MouseEvent, NavigationToolbar2  # noqa: E402
from matplotlib.testing.widgets import click_and_drag  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from common import disk_image, heptagon  # noqa: E402
from shapegrasp.contours import contains  # noqa: E402
from shapegrasp.selection import METHODS  # noqa: E402
from shapegrasp.setup_gui import SetupSession, SetupWindow  # noqa: E402
from shapegrasp.tasksetup import load_setup  # noqa: E402


def _mouse(win, kind, x, y, button=1, ax=None, key=None, step=0):
    canvas = win.fig.canvas
    px, py = (ax or win.ax_img).transData.transform((x, y))
    canvas.callbacks.process(kind, MouseEvent(kind, canvas, px, py, button=button, key=key, step=step))


def _click(win, x, y, button=1, ax=None):
    _mouse(win, "motion_notify_event", x, y, None, ax)  # the pointer gets there first, as with a real mouse
    _mouse(win, "button_press_event", x, y, button, ax)
    _mouse(win, "button_release_event", x, y, button, ax)


def _drag(win, start, end, button=1, steps=5):
    _mouse(win, "motion_notify_event", *start, None)
    _mouse(win, "button_press_event", *start, button)
    for t in np.linspace(0, 1, steps)[1:]:
        _mouse(win, "motion_notify_event", *(np.add(start, t * np.subtract(end, start))), button)
    _mouse(win, "button_release_event", *end, button)


def _scroll(win, x, y, up=True, key=None):
    _mouse(win, "scroll_event", x, y, button="up" if up else "down", key=key, step=1 if up else -1)


def _key(win, key, x=None, y=None):
    canvas = win.fig.canvas
    px, py = win.ax_img.transData.transform((x, y)) if x is not None else (0, 0)
    canvas.callbacks.process("key_press_event", KeyEvent("key_press_event", canvas, key, px, py))


def _draw_polygon(win, verts):
    _key(win, "d")
    for v in verts:
        _click(win, *v)
    _click(win, *verts[0])  # clicking the first vertex closes it


def _no_rendering(win):
    """Agg's draw_idle renders at once (0.1-0.3 s); these tests check the state, the layout test renders."""
    win.fig.canvas.draw()  # once, so widgets that need a renderer (TextBox's cursor) have one
    win.fig.canvas.draw_idle = lambda *args, **kwargs: None
    return win


@pytest.fixture
def window(tmp_path):
    session = SetupSession(disk_image(), image_ref="frames/frame.png")
    win = _no_rendering(SetupWindow(session, tmp_path / "setup.json"))
    yield win
    plt.close(win.fig)


def _object(win):
    _key(win, "o")
    _click(win, 160, 150)
    assert win.session.region is not None


def test_crop_zooms_in_click_draw_polygon_and_save(window, tmp_path):
    s = window.session
    click_and_drag(window.selector, start=(60, 30), end=(260, 210))  # crop
    assert s.roi == (60, 30, 200, 180)
    x0, x1 = window.ax_img.get_xlim()
    assert 50 <= x0 < 60 and 260 < x1 <= 270  # the view is the crop, with a small margin
    _object(window)
    assert s.region.area == pytest.approx(np.pi * 60**2, rel=0.03)
    verts = heptagon(s.region.centroid)
    _draw_polygon(window, verts)
    np.testing.assert_allclose(s.desired, verts)
    assert s.grasp is not None
    np.testing.assert_allclose(s.polygon, verts)
    _key(window, "s")
    saved = load_setup(tmp_path / "setup.json")
    assert saved.point == pytest.approx((160.0, 150.0)) and saved.roi == (60.0, 30.0, 200.0, 180.0)
    np.testing.assert_allclose(saved.desired, verts)
    data = json.loads((tmp_path / "setup.json").read_text())
    assert data["version"] == 2 and data["image"] == "frames/frame.png" and data["grasp"]["rank"] == 0


def test_polygon_vertices_move_insert_and_delete(window):
    s = window.session
    _object(window)
    verts = heptagon(s.region.centroid)
    _draw_polygon(window, verts)
    _drag(window, verts[2], (verts[2][0] - 6, verts[2][1] + 4))  # move a vertex
    assert s.polygon[2] == pytest.approx((verts[2][0] - 6, verts[2][1] + 4), abs=1e-6)
    assert len(s.polygon) == 7
    mid = np.mean([verts[3], verts[4]], axis=0)
    _key(window, "i", *mid)  # insert one on the edge under the cursor
    assert len(s.polygon) == 8 and s.polygon[4] == pytest.approx(tuple(mid))
    _click(window, *verts[5], button=3)  # right-click deletes a vertex
    assert len(s.polygon) == 7 and not any(np.allclose(v, verts[5]) for v in s.polygon)
    _key(window, "u")
    assert len(s.polygon) == 8  # each edit is one undo step
    assert list(window.poly.verts) == s.polygon  # and the selector shows the undone polygon


def test_drag_a_library_shape_and_wheel_scales_and_rotates_it(window):
    s = window.session
    _object(window)
    _key(window, "l")
    window.radio.set_active(1)  # ellipse
    c = np.mean(s.desired, axis=0)
    _drag(window, tuple(c), (c[0] + 7, c[1] - 4))
    assert (s.pose["dx"], s.pose["dy"]) == pytest.approx((7, -4), abs=0.11)
    np.testing.assert_allclose(s.desired.mean(axis=0) - c, (7, -4), atol=0.2)
    _scroll(window, c[0] + 7, c[1] - 4, up=True)
    assert s.pose["scale"] == pytest.approx(0.84)
    _scroll(window, c[0] + 7, c[1] - 4, up=True, key="shift")
    assert s.pose["angle"] == 5.0
    assert [window.boxes[k].text for k in ("scale", "angle", "dx", "dy")] == ["0.84", "5", "7", "-4"]
    window.boxes["angle"].set_val("30")  # a typed pose
    assert s.pose["angle"] == 30.0
    window.boxes["scale"].set_val("big")
    assert "scale must be a number" in s.message and s.pose["scale"] == pytest.approx(0.84)


def test_wheel_zooms_in_every_mode_without_adding_a_vertex(window):
    s = window.session
    _object(window)
    _key(window, "d")
    _scroll(window, 160, 120, up=True)
    x0, x1 = window.ax_img.get_xlim()
    assert x1 - x0 == pytest.approx(320 / 1.25)
    assert window.mode == "draw" and s.polygon is None and len(window.poly.verts) == 0
    for _ in range(5):
        _scroll(window, 160, 120, up=False)
    assert window.ax_img.get_xlim() == pytest.approx((-0.5, 319.5))  # never past the whole image


def test_grasps_are_browsed_and_the_one_shown_is_saved(window, tmp_path):
    s = window.session
    _object(window)
    s.set_polygon(heptagon(s.region.centroid))
    window.redraw()
    n = s.n_ranked
    assert n >= 3
    scores = []
    for _ in range(n):
        scores.append(s.score())
        assert window.ax_prof.get_title().startswith(f"grasp {s.rank + 1}/{n}")
        _key(window, "n")
    assert s.rank == 0 and scores == sorted(scores, reverse=True)  # wrapped round, best first
    _mouse(window, "button_press_event", 0.5, 0.5, ax=window.buttons["prev"].ax)
    _mouse(window, "button_release_event", 0.5, 0.5, ax=window.buttons["prev"].ax)
    assert s.rank == n - 1
    assert "chosen by you" in window.why.get_text()
    contacts = [ln.get_xydata()[0] for ln in window.ax_img.lines if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    np.testing.assert_allclose(contacts, [f.contact for f in s.grasp.fingers])  # each finger drawn at its contact
    _key(window, "s")
    g = json.loads((tmp_path / "setup.json").read_text())["grasp"]
    assert g["rank"] == n - 1 and g["theta_c_deg"] == s.grasp.theta_c_deg


def test_method_and_selection_tolerances_from_the_window(window, tmp_path):
    s = window.session
    _object(window)
    s.set_polygon(heptagon(s.region.centroid))
    window.redraw()
    assert window.method_radio.value_selected == "reach" and s.grasp.method == "reach"  # the default
    window.method_radio.set_active(list(METHODS).index("paper"))
    assert s.selection["method"] == "paper" and s.grasp.method == "paper"
    before = s.best.valid_grasps
    window.sliders["tolerance_deg"].set_val(6.0)
    assert s.selection["tolerance_deg"] == 6.0 and s.best.valid_grasps > before
    window.sliders["min_spread_deg"].set_val(170.0)
    assert s.grasp is None and "spread" in s.problem
    window.scale_box.set_val("1.5")
    assert s.selection["px_per_mm"] == 1.5
    _key(window, "s")
    _key(window, "s")  # confirmed: saved though not graspable
    saved = json.loads((tmp_path / "setup.json").read_text())["selection"]
    assert saved["min_spread_deg"] == 170.0 and saved["method"] == "paper" and saved["px_per_mm"] == 1.5


def test_saving_an_ungraspable_target_warns_first(window, tmp_path):
    s = window.session
    _object(window)
    cx, cy = s.region.centroid
    _draw_polygon(window, [(cx + 5, cy + 5), (cx + 40, cy + 5), (cx + 40, cy + 40), (cx + 5, cy + 40)])
    assert "leaves out the object's centre" in s.problem
    _key(window, "s")
    assert not (tmp_path / "setup.json").exists()
    assert "not saved" in window.status.get_text() and "press s again" in window.status.get_text().lower()
    _key(window, "s")
    assert (tmp_path / "setup.json").exists()


def test_saturation_value_sliders_area_and_leak_warning(tmp_path):
    import cv2

    image = np.full((240, 320, 3), 235, np.uint8)
    cv2.rectangle(image, (0, 0), (249, 199), (200, 60, 30), -1)  # 65% of the frame, on its top-left corner
    cv2.circle(image, (160, 120), 30, (30, 30, 220), -1)
    image[120:150][np.all(image[120:150] == (30, 30, 220), axis=-1)] = (20, 20, 150)  # the disk's lower half darker
    win = _no_rendering(SetupWindow(SetupSession(image), tmp_path / "s.json"))
    try:
        s = win.session
        _key(win, "o")
        _click(win, 20, 20)  # the big object
        assert s.leak is not None and "65% of the frame" in s.leak and "border" in s.leak
        assert "warning" in win.status.get_text() and win.status.get_color() == "#c0392b"
        assert f"{s.region.area:,.0f} px" in win.mode_text.get_text()
        _click(win, 160, 130)  # the disk's darker half
        assert s.leak is None
        win.sliders["hue_tol"].set_val(10)  # fixed HSV tolerances from here on
        assert s.colour_mode == "hsv" and s.region.area == pytest.approx(np.pi * 30**2, rel=0.05)  # both halves
        win.sliders["val_tol"].set_val(30)
        assert s.tolerances == {"hue_tol": 10, "sat_tol": 80, "val_tol": 30}
        assert s.region.area == pytest.approx(np.pi * 30**2 / 2, rel=0.08)  # the clicked, darker half
        win.sliders["sat_tol"].set_val(0)
        assert s.tolerances["sat_tol"] == 0 and win.sliders["sat_tol"].val == 0
    finally:
        plt.close(win.fig)


def test_window_title_names_the_image(window):
    assert window.fig.canvas.manager.get_window_title() == "shapegrasp setup: frame.png"


# -- the bugs of issue 14, each as its steps ---------------------------------------------------------


def test_bug1_a_refused_shape_step_is_said_and_not_counted(window):
    s = window.session
    _object(window)
    _key(window, "l")
    window.radio.set_active(5)  # star
    moved = 0
    while moved < 200:
        before = s.pose["dy"]
        _key(window, "up")
        if s.pose["dy"] == before:
            break
        moved += 1
    assert 0 < moved < 200
    assert "not moved" in window.status.get_text() and "centre" in window.status.get_text()
    stuck = s.desired.copy()
    for _ in range(3):
        _key(window, "up")  # refused presses are not counted...
    _key(window, "down")  # ...so one press the other way moves it
    assert s.desired.mean(axis=0)[1] == pytest.approx(stuck.mean(axis=0)[1] + 5, abs=0.3)


def test_bug2_a_missing_folder_is_said_in_the_window(tmp_path):
    win = _no_rendering(SetupWindow(SetupSession(disk_image()), tmp_path / "nonexistent" / "dir" / "s.json"))
    try:
        _object(win)
        _key(win, "l")
        _key(win, "s")  # used to raise FileNotFoundError
        assert "does not exist" in win.status.get_text() and "nonexistent" in win.status.get_text()
        assert win.saved is None
    finally:
        plt.close(win.fig)


def test_bug3_reset_puts_the_window_in_crop_mode(window):
    s = window.session
    _object(window)
    _key(window, "l")
    assert window.mode == "shape"
    _key(window, "r")
    assert window.mode == "crop" and window.mode_text.get_text().startswith("mode: crop")
    assert "crop" in window.status.get_text()
    click_and_drag(window.selector, start=(60, 30), end=(260, 210))
    assert s.roi == (60, 30, 200, 180)


def test_bug4_sliders_follow_undo_and_reset_and_a_drag_is_one_step(window, tmp_path):
    s = window.session
    _object(window)
    slider = window.sliders["hue_tol"]
    for v in range(11, 31):  # one drag: many changed events, one release
        slider.set_val(v)
    _mouse(window, "button_release_event", 0.5, 0.5, ax=slider.ax)
    assert s.tolerances["hue_tol"] == 30
    _key(window, "u")  # one press undoes the drag
    assert s.tolerances["hue_tol"] == 10 and slider.val == 10
    slider.set_val(60)
    _key(window, "r")
    assert s.tolerances["hue_tol"] == 10 and slider.val == 10
    _object(window)
    slider.set_val(30)
    _mouse(window, "button_release_event", 0.5, 0.5, ax=slider.ax)
    _key(window, "u")  # back to the segmentation's own colour rule, the slider at its default and greyed
    assert s.colour_mode == "auto" and slider.val == 10 and slider.label.get_color() == "0.55"
    _key(window, "l")
    _key(window, "s")
    assert json.loads((tmp_path / "setup.json").read_text())["segmentation"] == {}
    slider.set_val(30)
    _key(window, "s")
    assert json.loads((tmp_path / "setup.json").read_text())["segmentation"]["hue_tol"] == slider.val == 30
    _key(window, "a")  # the automatic rule again
    assert s.colour_mode == "auto" and s.segmentation() == {}


def test_bug5_toolbar_zoom_adds_no_vertex_and_clicks_no_object(window):
    s = window.session
    toolbar = NavigationToolbar2(window.fig.canvas)
    _key(window, "d")
    toolbar.zoom()  # the zoom tool holds the canvas, as in the real window
    _drag(window, (100, 80), (200, 160))
    assert len(window.poly.verts) == 0 and s.polygon is None
    _key(window, "o")
    _click(window, 160, 150)
    assert s.point is None
    toolbar.zoom()  # off again
    _click(window, 160, 150)
    assert s.point == pytest.approx((160.0, 150.0))


def test_bug6_the_peak_count_matches_the_peaks_plotted(tmp_path):
    import cv2

    # As after a click on the background of the sponge photo: a rectangle, and a circle on it. D then has a
    # maximum at each corner, of nearly equal heights, which the paper's second peak pass drops.
    image = np.full((240, 320, 3), 235, np.uint8)
    cv2.rectangle(image, (60, 40), (259, 199), (200, 60, 30), -1)
    win = _no_rendering(SetupWindow(SetupSession(image, selection={"method": "paper"}), tmp_path / "s.json"))
    try:
        s = win.session
        _key(win, "o")
        _click(win, 100, 100)
        _key(win, "l")
        assert s.grasp is None
        import re

        seen, kept = map(int, re.search(r"D has (\d+) positive local maxima, of which the paper's second pass "
                                        r"keeps (\d+)", s.problem).groups())
        assert seen >= 4 > kept and f"{seen} positive local maxima" in win.why.get_text()
        d = win.ax_prof.lines[2].get_ydata()  # the D curve as plotted
        assert seen == np.count_nonzero((np.roll(d, 1) <= d) & (d > np.roll(d, -1)) & (d > 0))
        markers = [ln for ln in win.ax_prof.lines if ln.get_marker() == "o"]
        assert sum(len(ln.get_xdata()) for ln in markers) == kept == len(s.candidates[0])  # what the count says
    finally:
        plt.close(win.fig)


def test_bug7_a_target_past_the_edge_does_not_shrink_the_view(window):
    s = window.session
    _object(window)
    _key(window, "l")
    s.set_pose(scale=3.0, dx=80.0)
    window.redraw()
    assert s.desired[:, 0].max() > 320  # runs past the image
    window.fig.canvas.draw()
    full = ((-0.5, 319.5), (239.5, -0.5))
    assert (window.ax_img.get_xlim(), window.ax_img.get_ylim()) == (pytest.approx(full[0]), pytest.approx(full[1]))
    _key(window, "u")
    _key(window, "r")
    window.fig.canvas.draw()
    assert window.ax_img.get_xlim() == pytest.approx(full[0])


def test_bug8_panel_and_status_describe_the_same_target(window):
    s = window.session
    _object(window)
    _key(window, "l")  # the circle
    title = window.ax_prof.get_title()
    _key(window, "d")
    hint = window.status.get_text()
    for v in heptagon(s.region.centroid)[:3]:  # 3 vertices, not closed
        _click(window, *v)
    assert s.shape == "circle" and window.ax_prof.get_title() == title  # the panel still shows the circle's grasp
    assert window.status.get_text() == hint  # and the status says nothing about an unfinished polygon's grasp
    _key(window, "right")  # the circle is still the target, so the arrows move it
    assert s.pose["dx"] == 5.0 and "pick a library shape" not in window.status.get_text()
    assert window.ax_prof.get_title().startswith("grasp") == (s.grasp is not None)


def test_bug10_quit_with_unsaved_changes_asks_first(window, tmp_path):
    _object(window)
    _key(window, "l")
    _key(window, "s")
    assert not window.unsaved
    _key(window, "right")
    assert window.unsaved
    _key(window, "q")
    assert plt.fignum_exists(window.fig.number) and "unsaved changes" in window.status.get_text()
    _key(window, "q")
    assert not plt.fignum_exists(window.fig.number)


@pytest.mark.parametrize("size_px,image_hw", [((900, 560), (240, 320)), ((900, 560), (480, 512)),
                                              ((1300, 740), (480, 512)), ((1300, 740), (480, 640))])
def test_bug11_nothing_is_clipped_or_overlaps(tmp_path, size_px, image_hw):
    h, w = image_hw
    session = SetupSession(disk_image(size=(h, w), center=(w // 2, h // 2), radius=min(h, w) // 4))
    win = SetupWindow(session, tmp_path / "s.json", figsize=(size_px[0] / 100, size_px[1] / 100))
    try:
        win.fig.set_dpi(100)
        _key(win, "o")
        _click(win, w // 2, h // 2 + 10)
        session.set_polygon(heptagon(session.region.centroid, radius=min(h, w) // 4 - 8))
        session.message = "a long status line " * 12
        win.redraw()
        win.fig.canvas.draw()
        renderer = win.fig.canvas.get_renderer()
        fig_box = win.fig.bbox
        texts = [t for t in win.fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
        boxes = {}
        for t in texts:
            if t.axes is win.ax_img:
                continue  # finger labels sit on the image, clipped to it
            b = t.get_window_extent(renderer)
            inside = fig_box.x0 - 1 <= b.x0 and b.x1 <= fig_box.x1 + 1 and fig_box.y0 - 1 <= b.y0 and b.y1 <= fig_box.y1 + 1
            assert inside, f"{t.get_text()[:40]!r} is clipped: {b} in {fig_box}"
            boxes[t] = b
        named = [win.help, win.mode_text, win.status, win.why, win.colour_text, win.buttons["auto"].label,
                 *[s.label for s in win.sliders.values()], *win.radio.labels, win.ax_prof.title]
        for i, a in enumerate(named):
            for b in named[i + 1:]:
                assert not boxes[a].overlaps(boxes[b]), f"{a.get_text()[:30]!r} overlaps {b.get_text()[:30]!r}"
        img_box = win.ax_img.get_window_extent(renderer)
        for t in (win.help, win.mode_text, win.status):
            assert not boxes[t].overlaps(img_box), f"{t.get_text()[:30]!r} overlaps the image"
        f_lines = [ln for ln in win.ax_prof.lines if ln.get_linewidth() == 1.8]
        lo, hi = win.ax_prof.get_xlim()
        assert all(lo < ln.get_xdata()[0] < hi for ln in f_lines) and lo < 0  # a finger at 0 deg is visible
    finally:
        plt.close(win.fig)


def test_polygon_selector_never_sees_a_click_outside_draw_mode(window):
    s = window.session
    _object(window)
    _key(window, "l")
    c = np.mean(s.desired, axis=0)
    _click(window, c[0] + 3, c[1])
    assert len(window.poly.verts) == 0 and s.polygon is None and contains(s.desired, c)


def test_freehand_stroke_with_the_lasso(window):
    s = window.session
    _object(window)
    _key(window, "f")
    t = np.linspace(0, 2 * np.pi, 40)
    pts = np.column_stack([160 + 45 * np.cos(t), 120 + 45 * np.sin(t)])
    _mouse(window, "button_press_event", *pts[0])
    for p in pts[1:]:
        _mouse(window, "motion_notify_event", *p)
    _mouse(window, "button_release_event", *pts[-1])
    assert s.stroke is not None and len(s.desired) >= 39 and s.polygon is None
    _key(window, "right")
    assert "freehand stroke" in s.message


def test_undo_puts_the_radio_buttons_back(window):
    s = window.session
    _object(window)
    window.radio.set_active(2)
    window.radio.set_active(5)
    assert s.shape == "star"
    _key(window, "u")
    assert s.shape == "rounded-rectangle" and window.radio.value_selected == "rounded-rectangle"


def test_the_window_says_how_far_each_finger_is_from_a_dent(window):
    # The three-dent target (dents at 1, 154 and 206 deg): the window must say which grasp and why.
    from shapegrasp.shapes import dent_target

    s = window.session
    _object(window)
    s.set_selection(method="paper")
    s.set_polygon(dent_target(s.region.contour, s.region.centroid, [1, 154, 206], 10.0))
    window.redraw()
    text = window.why.get_text()
    assert s.grasp is not None and text.startswith("paper: the best of") and "within 2°" in text
    for f in s.grasp.fingers:
        assert f"{f.name} {f.theta_deg:.1f}° (" in text
    window.sliders["tolerance_deg"].set_val(0.5)  # stricter: some finger may now sit off its dent, and it says so
    text = window.why.get_text()
    assert "within 0.5°" in text or "no valid grasp" in text
