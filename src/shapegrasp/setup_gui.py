"""The interactive setup window: crop, click the object, draw or pick the target, pick a grasp.

:class:`SetupWindow` maps matplotlib events and widgets onto a
:class:`~shapegrasp.setup_session.SetupSession` (the display-free core) and
draws, after every action, the object, the target, the grasp shown with its
fingers and a live panel with ``Ci``, ``Cd``, ``D(theta)``, the candidate
peaks and why this grasp was picked (or why there is none).

Direct manipulation uses matplotlib's own widgets: a ``RectangleSelector``
crops (and the view zooms into the crop), a ``PolygonSelector`` draws and
edits the polygon target (drag a vertex to move it, right-click a vertex to
delete it, ``i`` inserts one at the cursor, shift-drag moves it all), a
``LassoSelector`` draws freehand. A library shape is dragged with the mouse;
the wheel over it scales it, shift+wheel rotates it, and the wheel anywhere
else zooms, in every mode. The pose is typed in text boxes. Sliders set the
colour tolerances and the selection's tolerances, radio buttons the library
shape and the selection method; ``n``/``p`` (or the buttons) browse the
ranked grasps, and the one shown is saved.

Keys (shown on screen): ``c`` crop, ``o`` object, ``d`` polygon, ``f``
freehand, ``l`` library shape, arrows move, ``[`` ``]`` rotate, ``+`` ``-``
scale, ``n`` ``p`` next/previous grasp, ``u`` undo, ``r`` reset, ``s`` save,
``q`` quit.
"""

from pathlib import Path

import numpy as np

from .contours import contains
from .errors import InvalidInput
from .selection import METHODS
from .setup_session import LIBRARY, SELECTION_RANGES, TOLERANCE_RANGES, SetupSession

__all__ = ["SetupSession", "SetupWindow", "LIBRARY", "HELP"]

HELP = ("c crop  o object  d polygon (Enter closes, drag/right-click vertices, i inserts)  f freehand  "
        "l library shape (drag; wheel scales, shift+wheel rotates)\n"
        "arrows move  [ ] rotate  + - scale  n p next/previous grasp  a auto colour  wheel zooms  u undo  "
        "r reset  s save  q quit")
MODES = {"c": "crop", "o": "object", "d": "draw", "f": "freehand", "l": "shape"}
MODE_HINTS = {
    "crop": "drag a rectangle to crop",
    "object": "click the object",
    "draw": "click vertices, Enter (or click the first vertex) closes; drag a vertex to move it, right-click "
            "deletes it, i inserts one at the cursor, Esc starts again",
    "freehand": "drag the outline",
    "shape": "pick a shape on the right; drag it, wheel scales, shift+wheel rotates, or type the pose",
}
SLIDER_LABELS = {"hue_tol": "hue ±", "sat_tol": "saturation ±", "val_tol": "value ±",
                 "tolerance_deg": "tolerance (deg, paper)", "min_spread_deg": "min spread (deg)"}
POSE_LABELS = {"scale": "scale", "angle": "angle (deg)", "dx": "dx (px)", "dy": "dy (px)"}
WARN = "#c0392b"
ZOOM_STEP = 1.25  # view zoom per wheel step


def _insert_vertex(verts, point):
    """`verts` with `point` inserted into the polygon edge nearest to it."""
    v = np.asarray(verts, float)
    a, b = v, np.roll(v, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", np.asarray(point) - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
                0, 1)
    dist = np.hypot(*(a + t[:, None] * ab - point).T)
    k = int(np.argmin(dist))
    return [tuple(p) for p in v[: k + 1]] + [(float(point[0]), float(point[1]))] + [tuple(p) for p in v[k + 1:]]


def _pose_box_class():
    from matplotlib.widgets import TextBox

    class PoseBox(TextBox):
        """A TextBox that ignores clicks elsewhere unless one is typing in it.

        matplotlib's TextBox redraws the whole figure on every click anywhere
        (to hide its cursor), which made each click in the image cost four
        full redraws.
        """

        def ignore(self, event):
            elsewhere = (getattr(event, "name", "") == "button_press_event" and not self.capturekeystrokes
                         and not self.ax.bbox.contains(event.x, event.y))
            return super().ignore(event) or elsewhere

    return PoseBox


class SetupWindow:
    """The matplotlib window over a :class:`SetupSession`.

    Parameters
    ----------
    session : SetupSession
    out_path : str or Path
        Where ``s`` saves the setup.
    figsize : (2,) float
        Window size in inches.
    """

    def __init__(self, session, out_path, figsize=(13.0, 7.4)):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import Button, LassoSelector, PolygonSelector, RadioButtons, RectangleSelector, Slider

        from .plotting import CONTOUR_COLOURS

        self.session, self.out_path = session, Path(out_path)
        self.mode = "crop"
        self.saved = None
        self._armed = None  # the key ("s" or "q") whose second press confirms
        self._drag = None
        self._shown_roi = "unset"
        self._poly_done = False  # whether the polygon selector holds a closed polygon
        self.fig = plt.figure(figsize=figsize)
        name = session.image_ref or session.camera or "image"
        self.title = f"shapegrasp setup: {Path(str(name)).name if session.image_ref else name}"
        manager = getattr(self.fig.canvas, "manager", None)
        if manager is not None:
            manager.set_window_title(self.title)
        fig = self.fig
        self.ax_img = fig.add_axes([0.01, 0.25, 0.44, 0.62])
        self.ax_prof = fig.add_axes([0.50, 0.47, 0.29, 0.37])
        self.ax_img.imshow(session.image[:, :, ::-1])
        self.ax_img.set_autoscale_on(False)  # a target past the edge must not shrink the image
        self.ax_img.set_xticks([])
        self.ax_img.set_yticks([])
        self.help = fig.text(0.01, 0.99, HELP, fontsize=7.5, va="top", family="monospace", wrap=True)
        self.mode_text = fig.text(0.01, 0.885, "", fontsize=9, fontweight="bold", va="bottom")
        self.status = fig.text(0.01, 0.012, "", fontsize=8.5, color="#1f5fd6", va="bottom", wrap=True)
        self.why = fig.text(0.50, 0.232, "", fontsize=7.5, va="top", wrap=True)
        # selectors: crop, polygon, freehand; one active at a time
        self.selector = RectangleSelector(self.ax_img, self._on_rect, useblit=False, button=[1], minspanx=5,
                                          minspany=5, spancoords="data", interactive=False)
        self.poly = PolygonSelector(self.ax_img, self._on_polygon, useblit=False,
                                    props={"color": CONTOUR_COLOURS["Cd"], "lw": 1.5},
                                    handle_props={"markersize": 6, "mfc": CONTOUR_COLOURS["Cd"], "mec": "k"})
        self.lasso = LassoSelector(self.ax_img, self._on_lasso, useblit=False, button=[1])
        # segmentation sliders
        self.sliders = {}
        for i, key in enumerate(("hue_tol", "sat_tol", "val_tol")):
            ax = fig.add_axes([0.11, 0.185 - 0.045 * i, 0.27, 0.03])
            lo, hi = TOLERANCE_RANGES[key]
            self.sliders[key] = Slider(ax, SLIDER_LABELS[key], lo, hi, valinit=session.tolerances[key], valstep=1)
            self.sliders[key].on_changed(lambda v, k=key: self._act(self.session.set_tolerance, group=f"slider:{k}",
                                                                    **{k: int(v)}))
        for i, key in enumerate(("tolerance_deg", "min_spread_deg")):
            ax = fig.add_axes([0.60, 0.33 - 0.045 * i, 0.15, 0.03])
            lo, hi = SELECTION_RANGES[key]
            self.sliders[key] = Slider(ax, SLIDER_LABELS[key], lo, hi, valinit=session.selection[key],
                                       valstep=0.5 if key == "tolerance_deg" else 5.0)
            self.sliders[key].on_changed(lambda v, k=key: self._act(self.session.set_selection, group=f"slider:{k}",
                                                                    **{k: float(v)}))
        for slider in self.sliders.values():
            slider.label.set_fontsize(8)
            slider.valtext.set_fontsize(8)
        self.colour_text = fig.text(0.01, 0.228, "", fontsize=8, va="center")
        # grasp browsing
        self.buttons = {}
        ax = fig.add_axes([0.33, 0.213, 0.09, 0.03])
        self.buttons["auto"] = Button(ax, "auto colour (a)")
        self.buttons["auto"].label.set_fontsize(8)
        self.buttons["auto"].on_clicked(lambda _e: self._act(self.session.set_colour_auto))
        for i, (key, label, step) in enumerate((("prev", "< prev (p)", -1), ("next", "next (n) >", 1))):
            ax = fig.add_axes([0.50 + 0.075 * i, 0.375, 0.07, 0.04])
            self.buttons[key] = Button(ax, label)
            self.buttons[key].label.set_fontsize(8)
            self.buttons[key].on_clicked(lambda _e, st=step: self._act(self.session.browse, st))
        # library shapes, method
        ax = fig.add_axes([0.82, 0.625, 0.17, 0.225])
        ax.set_title("library shape (l)", fontsize=8.5)
        self.radio = RadioButtons(ax, LIBRARY, active=0)
        ax = fig.add_axes([0.82, 0.50, 0.17, 0.04 + 0.025 * len(METHODS)])
        ax.set_title("selection method", fontsize=8.5)
        self.method_radio = RadioButtons(ax, METHODS, active=METHODS.index(session.selection["method"]))
        for r in (self.radio, self.method_radio):
            for label in r.labels:
                label.set_fontsize(8)
        self.radio.on_clicked(self._on_library)
        self.method_radio.on_clicked(lambda m: self._act(self.session.set_selection, method=m))
        # typed pose
        self.boxes = {}
        for i, key in enumerate(("scale", "angle", "dx", "dy")):
            ax = fig.add_axes([0.90, 0.40 - 0.05 * i, 0.09, 0.04])
            self.boxes[key] = _pose_box_class()(ax, POSE_LABELS[key] + " ", initial=f"{session.pose[key]:g}",
                                      label_pad=0.03)
            self.boxes[key].label.set_fontsize(8)
            self.boxes[key].text_disp.set_fontsize(8)
            self.boxes[key].on_submit(lambda text, k=key: self._on_pose_text(k, text))
        fig.text(0.82, 0.45, "pose", fontsize=8.5)
        ax = fig.add_axes([0.60, 0.243, 0.07, 0.033])
        self.scale_box = _pose_box_class()(ax, "px per mm ", initial="", label_pad=0.03)
        self.scale_box.label.set_fontsize(8)
        self.scale_box.text_disp.set_fontsize(8)
        self.scale_box.on_submit(self._on_scale_text)
        self.boxes["px_per_mm"] = self.scale_box
        self._overlay = []
        canvas = fig.canvas
        # matplotlib's own keys (s save, l log scale, o zoom, arrows back/forward, ...) would fight ours
        if manager is not None and getattr(manager, "key_press_handler_id", None) is not None:
            canvas.mpl_disconnect(manager.key_press_handler_id)
        canvas.mpl_connect("button_press_event", self._on_press)
        canvas.mpl_connect("motion_notify_event", self._on_motion)
        canvas.mpl_connect("button_release_event", self._on_release)
        canvas.mpl_connect("scroll_event", self._on_scroll)
        canvas.mpl_connect("key_press_event", self._on_key)
        self._keep_keys_on_canvas()
        self._set_mode("crop")
        self.redraw()

    # -- toolkit ------------------------------------------------------------
    def _keep_keys_on_canvas(self):
        """Tk: Tab would move the focus to a toolbar button, and every shortcut would go there."""
        get = getattr(self.fig.canvas, "get_tk_widget", None)
        if get is None:
            return
        from tkinter import TclError

        widget = get()
        for seq in ("<Tab>", "<Shift-Tab>", "<ISO_Left_Tab>"):
            try:
                widget.bind(seq, lambda _e: "break")
            except TclError:  # a keysym this Tk does not know
                pass
        toolbar = getattr(self.fig.canvas, "toolbar", None)
        for child in (toolbar.winfo_children() if toolbar is not None and hasattr(toolbar, "winfo_children") else []):
            try:
                child.configure(takefocus=0)
            except TclError:  # a label or frame without that option
                pass
        widget.focus_set()

    def screen_position(self, x, y, ax=None):
        """Where data point ``(x, y)`` of `ax` (default the image) is on the screen (Tk only), for GUI tests."""
        widget = self.fig.canvas.get_tk_widget()
        widget.update_idletasks()
        scale = widget.winfo_width() / self.fig.bbox.width
        dx, dy = (ax or self.ax_img).transData.transform((x, y))
        return (int(round(widget.winfo_rootx() + dx * scale)),
                int(round(widget.winfo_rooty() + (self.fig.bbox.height - dy) * scale)))

    def _navigating(self):
        """Whether the toolbar's zoom or pan holds the canvas (our clicks must then do nothing)."""
        return self.fig.canvas.widgetlock.locked()

    # -- events -------------------------------------------------------------
    def _act(self, fn, *args, **kwargs):
        self._armed = None
        try:
            fn(*args, **kwargs)
        except InvalidInput as exc:
            self.session.message = str(exc)
        self.redraw()

    def _set_mode(self, mode):
        self.mode = mode
        self.selector.set_active(mode == "crop")
        self.poly.set_active(mode == "draw")
        self.lasso.set_active(mode == "freehand")

    def _on_rect(self, press, release):
        if self.mode == "crop":
            self._act(self.session.set_roi, press.xdata, press.ydata, release.xdata, release.ydata)

    def _on_polygon(self, verts):
        self._poly_done = True
        if self.mode == "draw":
            self._act(self.session.set_polygon, verts)

    def _on_lasso(self, verts):
        if self.mode == "freehand":
            self._act(self.session.freehand, verts)

    def _on_library(self, name):
        self._set_mode("shape")
        self._act(self.session.choose_shape, name)

    def _on_pose_text(self, key, text):
        try:
            value = float(text)
        except ValueError:
            self.session.message = f"{key} must be a number, got {text!r}"
            self.redraw()
            return
        self._act(self.session.set_pose, **{key: value})

    def _on_scale_text(self, text):
        text = text.strip()
        try:
            value = float(text) if text else None
        except ValueError:
            self.session.message = f"px per mm must be a number (or empty: unknown), got {text!r}"
            self.redraw()
            return
        self._act(self.session.set_selection, px_per_mm=value)

    def _on_press(self, event):
        if event.inaxes is not self.ax_img or event.xdata is None or self._navigating():
            return
        if self.mode == "object" and event.button == 1:
            self._act(self.session.click_object, event.xdata, event.ydata)
        elif self.mode == "shape" and event.button == 1 and self.session.desired is not None:
            self._drag = (event.xdata, event.ydata)

    def _on_motion(self, event):
        if self._drag is None or event.inaxes is not self.ax_img or event.xdata is None:
            return
        d = self.session.desired + (event.xdata - self._drag[0], event.ydata - self._drag[1])
        d = np.vstack([d, d[:1]])
        self._target_line.set_data(d[:, 0], d[:, 1])
        self.fig.canvas.draw_idle()

    def _on_release(self, event):
        for key in self.sliders:  # one slider drag is one undo step
            if event.inaxes is self.sliders[key].ax:
                self.session.end_group()
        if self._drag is not None:
            (x0, y0), self._drag = self._drag, None
            if event.xdata is not None and event.inaxes is self.ax_img:
                dx, dy = event.xdata - x0, event.ydata - y0
                if abs(dx) + abs(dy) > 0.5:
                    self._act(self.session.move, round(dx, 1), round(dy, 1))
                    return
            self.redraw()

    def _on_scroll(self, event):
        if event.inaxes is not self.ax_img or event.xdata is None:
            return
        s = self.session
        up = event.button == "up"
        over_shape = (self.mode == "shape" and s.shape is not None and s.desired is not None
                      and contains(s.desired, (event.xdata, event.ydata)))
        shift = event.key == "shift" or "shift" in getattr(event, "modifiers", ())  # Tk gives modifiers, not key
        if over_shape and shift:
            self._act(s.rotate, 5.0 if up else -5.0, group="wheel-rotate")
        elif over_shape:
            self._act(s.scale_by, 1.05 if up else 1 / 1.05, group="wheel-scale")
        else:
            self.zoom(1 / ZOOM_STEP if up else ZOOM_STEP, (event.xdata, event.ydata))

    def zoom(self, factor, center):
        """Zoom the image view by `factor` (< 1 zooms in) around `center`, never past the whole image."""
        h, w = self.session.image.shape[:2]
        ax = self.ax_img
        (x0, x1), (y1, y0) = ax.get_xlim(), ax.get_ylim()  # y grows downwards
        cx, cy = center
        nx0, nx1 = cx + (x0 - cx) * factor, cx + (x1 - cx) * factor
        ny0, ny1 = cy + (y0 - cy) * factor, cy + (y1 - cy) * factor
        fx0, fx1, fy0, fy1 = -0.5, w - 0.5, -0.5, h - 0.5
        if nx1 - nx0 >= fx1 - fx0 or ny1 - ny0 >= fy1 - fy0:
            nx0, nx1, ny0, ny1 = fx0, fx1, fy0, fy1
        else:
            shift_x = max(fx0 - nx0, 0) - max(nx1 - fx1, 0)
            shift_y = max(fy0 - ny0, 0) - max(ny1 - fy1, 0)
            nx0, nx1, ny0, ny1 = nx0 + shift_x, nx1 + shift_x, ny0 + shift_y, ny1 + shift_y
        ax.set_xlim(nx0, nx1)
        ax.set_ylim(ny1, ny0)
        self.fig.canvas.draw_idle()

    def _on_key(self, event):
        if any(box.capturekeystrokes for box in self.boxes.values()):
            return  # typing a pose value
        key = event.key
        s = self.session
        moves = {"left": (-5, 0), "right": (5, 0), "up": (0, -5), "down": (0, 5)}
        armed, self._armed = self._armed, None
        if key in MODES:
            self._set_mode(MODES[key])
            s.message = f"mode {MODES[key]}: {MODE_HINTS[MODES[key]]}"
            if key == "l" and s.shape is None:
                self.radio.set_active(0)  # fits the first shape
                return
            self.redraw()
        elif key == "enter" and self.mode == "draw":
            verts = list(self.poly.verts)
            if len(verts) >= 3:
                self.poly.verts = verts  # closes it
                self._poly_done = True
            self._act(s.set_polygon, verts)
        elif key == "i" and self.mode == "draw" and s.polygon and event.xdata is not None:
            self._act(s.set_polygon, _insert_vertex(s.polygon, (event.xdata, event.ydata)))
        elif key in moves:
            self._act(s.move, *moves[key])
        elif key in ("[", "]"):
            self._act(s.rotate, -5.0 if key == "[" else 5.0)
        elif key in ("+", "=", "-"):
            self._act(s.scale_by, 1 / 1.05 if key == "-" else 1.05)
        elif key in ("n", "p"):
            self._act(s.browse, 1 if key == "n" else -1)
        elif key == "a":
            self._act(s.set_colour_auto)
        elif key == "u":
            self._act(s.undo)
        elif key == "r":
            self._act(s.reset)
            self._set_mode("crop")
            self.redraw()
        elif key == "s":
            self._save(confirmed=armed == "s")
        elif key == "q":
            self._quit(confirmed=armed == "q")

    def _save(self, confirmed=False):
        s = self.session
        problem = s.save_problem()
        if problem and not confirmed:
            s.message = f"not saved: {problem}. Press s again to save anyway"
            self._armed = "s"
            self.redraw()
            return
        try:
            self.saved = s.save(self.out_path)
        except InvalidInput as exc:
            s.message = f"not saved: {exc}"
        self.redraw()

    def _quit(self, confirmed=False):
        import matplotlib.pyplot as plt

        if self.session.unsaved and not confirmed:
            self.session.message = ("there are unsaved changes" + (f" since {self.saved}" if self.saved else "")
                                    + ": press s to save, or q again to quit without saving")
            self._armed = "q"
            self.redraw()
            return
        plt.close(self.fig)

    @property
    def unsaved(self):
        """Whether the window holds choices not in a saved file (quitting then is an exit code 1)."""
        return self.session.unsaved

    # -- drawing ------------------------------------------------------------
    def _sync_widgets(self):
        """Put every widget in the session's state (after undo, reset, a refused step)."""
        s = self.session
        values = {**s.tolerances, **{k: s.selection[k] for k in SELECTION_RANGES}}
        for key, slider in self.sliders.items():
            if slider.val != values[key]:
                slider.eventson = False
                slider.set_val(values[key])
                slider.eventson = True
        for key, box in self.boxes.items():
            if not box.capturekeystrokes:  # pose boxes are blank while the target is not a library shape
                if key == "px_per_mm":
                    text = f"{s.selection['px_per_mm']:g}" if "px_per_mm" in s.selection else ""
                else:
                    text = f"{s.pose[key]:g}" if s.shape is not None else ""
                # the shown text is the box's value; TextBox.set_val would also redraw the whole figure at once
                box.text_disp.set_text(text)
                box.cursor.set_visible(False)
        for radio, value in ((self.radio, s.shape), (self.method_radio, s.selection["method"])):
            labels = [t.get_text() for t in radio.labels]
            if value in labels and radio.value_selected != value:
                radio.eventson = False
                radio.set_active(labels.index(value))
                radio.eventson = True
        auto = s.colour_mode == "auto"
        for key in TOLERANCE_RANGES:  # greyed while the segmentation uses its own colour rule
            self.sliders[key].label.set_color("0.55" if auto else "black")
            self.sliders[key].valtext.set_color("0.55" if auto else "black")
        self.colour_text.set_text("colour: automatic (a slider fixes HSV)" if auto else "colour: fixed HSV")
        shown = "#1f5fd6" if s.shape is not None else "0.85"  # greyed while the target is drawn, not picked
        if self.radio.activecolor != shown:
            self.radio.activecolor = shown
        if s.polygon is not None:
            if list(self.poly.verts) != s.polygon:
                self.poly.verts = s.polygon
                self._poly_done = True
        elif self._poly_done:
            self.poly.clear()
            self._poly_done = False
        self.poly.set_visible(self.mode == "draw")

    def _sync_view(self):
        """Show the crop (or the whole image) when it changes; keep the user's zoom otherwise."""
        s = self.session
        if s.roi == self._shown_roi:
            return
        self._shown_roi = s.roi
        h, w = s.image.shape[:2]
        if s.roi is None:
            x0, x1, y0, y1 = -0.5, w - 0.5, -0.5, h - 0.5
        else:
            x, y, rw, rh = s.roi
            m = 0.04 * max(rw, rh)
            x0, x1 = max(x - m, -0.5), min(x + rw + m, w - 0.5)
            y0, y1 = max(y - m, -0.5), min(y + rh + m, h - 0.5)
        self.ax_img.set_xlim(x0, x1)
        self.ax_img.set_ylim(y1, y0)
        toolbar = getattr(self.fig.canvas, "toolbar", None)
        if toolbar is not None and hasattr(toolbar, "push_current"):
            toolbar.update()  # Home goes back to this view, also after a wheel zoom
            toolbar.push_current()

    def redraw(self):
        import matplotlib.patches as patches

        from .plotting import CONTOUR_COLOURS, draw_grasp

        s = self.session
        self._sync_widgets()
        self._sync_view()
        for artist in self._overlay:
            artist.remove()
        self._overlay = []
        ax = self.ax_img
        add = self._overlay.extend
        if s.roi is not None:
            x, y, w, h = s.roi
            rect = patches.Rectangle((x, y), w, h, fill=False, ec="white", ls="--", lw=1.2)
            ax.add_patch(rect)
            self._overlay.append(rect)
        if s.region is not None:
            c = np.vstack([s.region.contour, s.region.contour[:1]])
            add(ax.plot(c[:, 0], c[:, 1], color=WARN if s.leak else CONTOUR_COLOURS["Ci"], lw=1.5))
            add(ax.plot(*s.region.centroid, "+", color="magenta", ms=12, mew=2))
        if s.point is not None:
            add(ax.plot(*s.point, "x", color="yellow", ms=8, mew=2))
        d = np.zeros((0, 2)) if s.desired is None else np.vstack([s.desired, s.desired[:1]])
        self._target_line = ax.plot(d[:, 0], d[:, 1], color=CONTOUR_COLOURS["Cd"], lw=1.5)[0]
        self._overlay.append(self._target_line)
        g = s.grasp
        if g is not None:  # the fingers as plotting draws them (reach: their real paths)
            before = set(ax.get_children())
            draw_grasp(ax, g, lw=2.5)
            drawn = [a for a in ax.get_children() if a not in before]
            for a in drawn:
                a.set_clip_on(True)  # a finger label past the image edge must not cover the panel
            add(drawn)
        self.mode_text.set_text(f"mode: {self.mode}  ({MODE_HINTS[self.mode].split(';')[0]})")
        area = f"object {s.region.area:,.0f} px" if s.region is not None else "no object yet"
        self.mode_text.set_text(self.mode_text.get_text() + f"   {area}")
        self._draw_profiles()
        self.why.set_text("\n".join(s.explanation()))
        self.why.set_color("black" if g is not None else WARN)
        self.status.set_text(s.message)
        self.status.set_color(WARN if (s.leak or s.problem or s.message.startswith("not ")) else "#1f5fd6")
        self.fig.canvas.draw_idle()

    def _draw_profiles(self):
        from .plotting import CONTOUR_COLOURS, FINGER_COLOURS
        from .polar import polar_profile

        ax = self.ax_prof
        ax.clear()
        s = self.session
        g = s.grasp
        if g is not None:
            theta = g.initial.theta_deg
            ax.plot(theta, g.initial.r, color=CONTOUR_COLOURS["Ci"], label="$C_i$")
            ax.plot(theta, g.desired.r, color=CONTOUR_COLOURS["Cd"], label="$C_d$")
            ax.plot(theta, g.difference, color="black", lw=1, label="D")
            ax.plot(g.candidate_theta_deg, g.candidate_delta_r, "o", mfc="none", mec="0.3", ms=4, label="peaks")
            for f in g.fingers:  # clip_on False: a finger at 0 deg must not hide on the axis edge
                colour = FINGER_COLOURS.get(f.name, "#ff7f0e")
                theta = f.theta_deg % 360.0
                ax.axvline(theta, color=colour, lw=1.8, clip_on=False)
                ax.annotate(f.name, (theta, 1.0), xycoords=("data", "axes fraction"), ha="center",
                            va="bottom", fontsize=7, color=colour, annotation_clip=False)
            ax.set_title(f"grasp {s.rank + 1}/{s.n_ranked}: θc = {g.theta_c_deg:.1f}°, φ = {g.phi_deg:.1f}°, "
                         f"score {s.score():.1f}", fontsize=9, pad=12)
            ax.legend(fontsize=7, loc="lower right", ncol=4)
        elif s.region is not None and s.desired is not None:
            try:
                step = s.selection.get("step_deg", 1.0)
                pi = polar_profile(s.region.contour, s.region.centroid, step)
                pd = polar_profile(s.desired, s.region.centroid, step)
                ax.plot(pi.theta_deg, pi.r, color=CONTOUR_COLOURS["Ci"])
                ax.plot(pd.theta_deg, pd.r, color=CONTOUR_COLOURS["Cd"])
                ax.plot(pi.theta_deg, pi.r - pd.r, color="black", lw=1)
            except InvalidInput:
                pass
            if s.candidates is not None:  # the peaks the selection kept, so the plot and the count agree
                ax.plot(*s.candidates, "o", mfc="none", mec="0.3", ms=4)
            ax.set_title("no valid grasp", fontsize=9, color=WARN, pad=12)
        else:
            ax.set_title("profiles appear here", fontsize=9, color="0.5", pad=12)
        ax.set_xlim(-6, 366)
        ax.set_xticks(range(0, 361, 60))
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("θ (deg)", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7)
