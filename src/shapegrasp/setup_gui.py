"""Interactive task setup: crop, click the object, draw or pick the desired shape.

:class:`SetupSession` is the core and needs no display: every user action
is a method (``set_roi``, ``click_object``, ``set_tolerance``,
``add_vertex``/``close_polygon``, ``freehand``, ``choose_shape``, ``move``,
``rotate``, ``scale_by``, ``undo``, ``reset``, ``save``), and after each one
the session holds the segmentation, the desired contour and the grasp
selected for them (or why there is none). :class:`SetupWindow` maps
matplotlib widget events onto it and draws a live panel with ``Ci``, ``Cd``,
``D(theta)``, the candidate peaks and the selected grasp, so the user sees
at once whether the shape can be grasped.

Keys (shown on screen): ``c`` crop, ``o`` click the object, ``d`` draw a
polygon (click vertices, Enter or right-click closes), ``f`` freehand
(drag), ``l`` library shape (pick one on the right; arrows move it, ``[``
``]`` rotate, ``+`` ``-`` scale), ``u`` undo, ``r`` reset, ``s`` save,
``q`` quit.
"""

import copy
import warnings

import numpy as np

from .errors import InvalidInput, NoValidGrasp, SegmentationError
from .segmentation import extract_object
from .selection import select_grasp
from .shapes import make_target
from .tasksetup import TaskSetup, save_setup

__all__ = ["SetupSession", "SetupWindow", "LIBRARY"]

LIBRARY = ("circle", "ellipse", "rounded-rectangle", "superellipse", "flower", "star")
HELP = ("c crop   o object   d polygon (Enter closes)   f freehand   l library shape\n"
        "arrows move   [ ] rotate   + - scale   u undo   r reset   s save   q quit")


class SetupSession:
    """The state of one interactive setup; no display needed.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        The initial frame, BGR.
    image_ref, camera : str, optional
        Where the frame came from, kept in the setup file.
    selection : dict, optional
        Selection parameters (``step_deg``, ``tolerance_deg``, ...).
    """

    def __init__(self, image, *, image_ref=None, camera=None, selection=None):
        self.image = image
        self.image_ref, self.camera = image_ref, camera
        self.selection = dict(selection or {})
        self._history = []
        self._clear()

    def _clear(self):
        self.roi = None
        self.point = None
        self.tolerances = {"hue_tol": 10, "sat_tol": 80, "val_tol": 80}
        self.region = None
        self.vertices = []
        self.desired = None
        self.shape = None
        self.pose = {"scale": 0.8, "angle": 0.0, "dx": 0.0, "dy": 0.0}
        self.grasp = None
        self.message = "drag a rectangle to crop, or press o and click the object"

    # -- history ------------------------------------------------------------
    _STATE = ("roi", "point", "tolerances", "region", "vertices", "desired", "shape", "pose", "grasp", "message")

    def _push(self):
        self._history.append({k: copy.copy(getattr(self, k)) for k in self._STATE})
        self._history[-1]["tolerances"] = dict(self.tolerances)
        self._history[-1]["pose"] = dict(self.pose)
        self._history[-1]["vertices"] = list(self.vertices)

    def undo(self):
        """Go back one action; returns False when there is nothing to undo."""
        if not self._history:
            self.message = "nothing to undo"
            return False
        for k, v in self._history.pop().items():
            setattr(self, k, v)
        return True

    def reset(self):
        self._push()
        self._clear()

    # -- actions ------------------------------------------------------------
    def set_roi(self, x0, y0, x1, y1):
        h, w = self.image.shape[:2]
        xa, xb = sorted((int(round(np.clip(x0, 0, w))), int(round(np.clip(x1, 0, w)))))
        ya, yb = sorted((int(round(np.clip(y0, 0, h))), int(round(np.clip(y1, 0, h)))))
        if xb - xa < 8 or yb - ya < 8:
            self.message = "the crop is too small: drag a larger rectangle"
            return
        self._push()
        self.roi = (xa, ya, xb - xa, yb - ya)
        self.message = f"cropped to {self.roi}; press o and click the object"
        if self.point is not None and not self._in_roi(self.point):
            self.point, self.region = None, None
        self._segment()

    def _in_roi(self, p):
        if self.roi is None:
            return True
        x, y, w, h = self.roi
        return x <= p[0] < x + w and y <= p[1] < y + h

    def click_object(self, x, y):
        if not self._in_roi((x, y)):
            self.message = "that point is outside the crop"
            return
        self._push()
        self.point = (float(x), float(y))
        self._segment()

    def set_tolerance(self, **tolerances):
        unknown = set(tolerances) - set(self.tolerances)
        if unknown:
            raise InvalidInput(f"'{sorted(unknown)[0]}' is not a tolerance, must be one of hue_tol, sat_tol, val_tol")
        self._push()
        self.tolerances.update({k: int(v) for k, v in tolerances.items()})
        self._segment()

    def _segment(self):
        if self.point is None:
            self._select()
            return
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                self.region = extract_object(self.image, self.point, roi=self.roi, **self.tolerances)
            self.message = f"object: {self.region.area:.0f} px" + (
                f" ({caught[0].message})" if caught else "; now draw (d, f) or pick (l) the desired shape")
        except (SegmentationError, InvalidInput) as exc:
            self.region = None
            self.message = str(exc)
        if self.shape is not None:
            self._fit()
        self._select()

    def add_vertex(self, x, y):
        self._push()
        self.vertices.append((float(x), float(y)))
        self.shape = None
        if len(self.vertices) >= 3:  # live: select as if the polygon were closed now
            self._select(np.array(self.vertices))
        self.message = f"{len(self.vertices)} vertices; Enter or right-click closes the polygon" + (
            f" ({self.message})" if len(self.vertices) >= 3 else "")

    def close_polygon(self):
        if len(self.vertices) < 3:
            self.message = "a polygon needs at least 3 vertices"
            return
        self._push()
        self.desired = np.array(self.vertices)
        self.vertices = []
        self._select()

    def freehand(self, points):
        pts = np.asarray(points, float)
        if len(pts) < 3:
            self.message = "draw a longer stroke"
            return
        self._push()
        self.desired, self.shape, self.vertices = pts, None, []
        self._select()

    def choose_shape(self, name):
        """Fit the library shape `name` (or ``"mask:path=..."``) onto the object."""
        if name not in LIBRARY and not str(name).startswith("mask:"):
            raise InvalidInput(f"'{name}' is not a library shape, must be one of {', '.join(LIBRARY)}")
        self._push()
        self.shape = name
        self.pose = {"scale": 0.8, "angle": 0.0, "dx": 0.0, "dy": 0.0}
        self._fit()
        self._select()

    def move(self, dx, dy):
        self._adjust(dx=self.pose["dx"] + dx, dy=self.pose["dy"] + dy)

    def rotate(self, degrees):
        self._adjust(angle=self.pose["angle"] + degrees)

    def scale_by(self, factor):
        self._adjust(scale=float(np.clip(self.pose["scale"] * factor, 0.05, 3.0)))

    def _adjust(self, **changes):
        if self.shape is None:
            self.message = "pick a library shape first (l)"
            return
        self._push()
        self.pose.update(changes)
        self._fit()
        self._select()

    def shape_spec(self):
        if self.shape is None:
            return None
        pose = ",".join(f"{k}={v:g}" for k, v in self.pose.items())
        sep = "," if ":" in self.shape else ":"
        return f"{self.shape}{sep}{pose}"

    def _fit(self):
        if self.region is None:
            self.message = "click the object first (o): a library shape is fitted to it"
            return
        try:
            self.desired = make_target(self.shape_spec(), self.region.contour, self.region.centroid)
        except InvalidInput as exc:
            self.message = str(exc)

    def _select(self, desired=None):
        self.grasp = None
        desired = self.desired if desired is None else desired
        if self.region is None or desired is None:
            return
        try:
            self.grasp = select_grasp(self.region.contour, desired, center=self.region.centroid, **self.selection)
            self.message = (f"graspable: theta_c {self.grasp.theta_c_deg:g} deg, phi {self.grasp.phi_deg:g} deg, "
                            f"{self.grasp.valid_grasps} valid grasps")
        except NoValidGrasp as exc:
            self.message = f"not graspable ({exc.reason}): {exc}"
        except InvalidInput as exc:
            self.message = f"not graspable: {exc}"

    # -- result -------------------------------------------------------------
    def to_setup(self):
        if self.point is None:
            raise InvalidInput("the setup has no object point yet: click the object (o)")
        if self.desired is None:
            raise InvalidInput("the setup has no desired contour yet: draw (d, f) or pick (l) one")
        return TaskSetup(point=self.point, desired=np.asarray(self.desired), roi=self.roi,
                         segmentation=dict(self.tolerances), selection=dict(self.selection),
                         image=self.image_ref, camera=self.camera)

    def save(self, path):
        path = save_setup(self.to_setup(), path)
        self.message = f"saved {path}"
        return path


class SetupWindow:
    """The matplotlib window over a :class:`SetupSession`.

    Parameters
    ----------
    session : SetupSession
    out_path : str or Path
        Where ``s`` saves the setup.
    """

    def __init__(self, session, out_path):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import RadioButtons, RectangleSelector, Slider

        self.session, self.out_path = session, out_path
        self.mode = "crop"
        self.saved = None
        self._stroke = None
        self.fig = plt.figure(figsize=(13, 6.8))
        gs = self.fig.add_gridspec(2, 3, width_ratios=[1.3, 1.0, 0.42], height_ratios=[1, 0.06],
                                   left=0.09, right=0.99, top=0.9, bottom=0.08, wspace=0.18, hspace=0.25)
        self.ax_img = self.fig.add_subplot(gs[0, 0])
        self.ax_prof = self.fig.add_subplot(gs[0, 1])
        self.ax_radio = self.fig.add_subplot(gs[0, 2])
        self.ax_slider = self.fig.add_subplot(gs[1, 0])
        self.ax_img.imshow(session.image[:, :, ::-1])
        self.ax_img.set_xticks([])
        self.ax_img.set_yticks([])
        self.help = self.fig.text(0.03, 0.965, HELP, fontsize=9, va="top", family="monospace")
        self.status = self.fig.text(0.03, 0.015, "", fontsize=9, color="#1f5fd6")
        self.selector = RectangleSelector(self.ax_img, self._on_rect, useblit=False, button=[1],
                                          minspanx=5, minspany=5, spancoords="data", interactive=False)
        self.slider = Slider(self.ax_slider, "hue tolerance", 0, 90, valinit=session.tolerances["hue_tol"],
                             valstep=1)
        self.slider.on_changed(lambda v: self._act(self.session.set_tolerance, hue_tol=int(v)))
        self.radio = RadioButtons(self.ax_radio, LIBRARY, active=0)
        for label in self.radio.labels:
            label.set_fontsize(9)
        self.ax_radio.set_title("library shape (l)", fontsize=9)
        self.radio.on_clicked(lambda name: (self._set_mode("shape"), self._act(self.session.choose_shape, name)))
        self._overlay = []
        canvas = self.fig.canvas
        # matplotlib's own keys (s save, l log scale, o zoom, arrows back/forward, ...) would fight ours
        manager = getattr(canvas, "manager", None)
        if manager is not None and getattr(manager, "key_press_handler_id", None) is not None:
            canvas.mpl_disconnect(manager.key_press_handler_id)
        canvas.mpl_connect("button_press_event", self._on_press)
        canvas.mpl_connect("motion_notify_event", self._on_motion)
        canvas.mpl_connect("button_release_event", self._on_release)
        canvas.mpl_connect("key_press_event", self._on_key)
        self.redraw()

    # -- events -------------------------------------------------------------
    def _act(self, fn, *args, **kwargs):
        try:
            fn(*args, **kwargs)
        except InvalidInput as exc:
            self.session.message = str(exc)
        self.redraw()

    def _set_mode(self, mode):
        self.mode = mode
        self.selector.set_active(mode == "crop")

    def _on_rect(self, press, release):
        if self.mode == "crop":
            self._act(self.session.set_roi, press.xdata, press.ydata, release.xdata, release.ydata)

    def screen_position(self, x, y):
        """Where image pixel ``(x, y)`` is on the screen (Tk backends only), for GUI tests."""
        widget = self.fig.canvas.get_tk_widget()
        widget.update_idletasks()
        scale = widget.winfo_width() / self.fig.bbox.width
        dx, dy = self.ax_img.transData.transform((x, y))
        return (int(round(widget.winfo_rootx() + dx * scale)),
                int(round(widget.winfo_rooty() + (self.fig.bbox.height - dy) * scale)))

    def _on_press(self, event):
        if event.inaxes is not self.ax_img or event.xdata is None:
            return
        if self.mode == "object" and event.button == 1:
            self._act(self.session.click_object, event.xdata, event.ydata)
        elif self.mode == "draw":
            if event.button == 1:
                self._act(self.session.add_vertex, event.xdata, event.ydata)
            elif event.button == 3:
                self._act(self.session.close_polygon)
        elif self.mode == "freehand" and event.button == 1:
            self._stroke = [(event.xdata, event.ydata)]

    def _on_motion(self, event):
        if self._stroke is not None and event.inaxes is self.ax_img and event.xdata is not None:
            self._stroke.append((event.xdata, event.ydata))

    def _on_release(self, event):
        if self._stroke is not None:
            stroke, self._stroke = self._stroke, None
            self._act(self.session.freehand, stroke)

    def _on_key(self, event):
        key = event.key
        modes = {"c": "crop", "o": "object", "d": "draw", "f": "freehand", "l": "shape"}
        moves = {"left": (-5, 0), "right": (5, 0), "up": (0, -5), "down": (0, 5)}
        if key in modes:
            self._set_mode(modes[key])
            self.session.message = f"mode: {modes[key]}"
            if key == "l" and self.session.shape is None:
                self._act(self.session.choose_shape, LIBRARY[0])
            self.redraw()
        elif key == "enter":
            self._act(self.session.close_polygon)
        elif key in moves:
            self._act(self.session.move, *moves[key])
        elif key in ("[", "]"):
            self._act(self.session.rotate, -5.0 if key == "[" else 5.0)
        elif key in ("+", "=", "-"):
            self._act(self.session.scale_by, 0.95 if key == "-" else 1.05)
        elif key == "u":
            self.session.undo()
            self.redraw()
        elif key == "r":
            self.session.reset()
            self.redraw()
        elif key == "s":
            try:
                self.saved = self.session.save(self.out_path)
            except InvalidInput as exc:
                self.session.message = str(exc)
            self.redraw()
        elif key == "q":
            import matplotlib.pyplot as plt

            plt.close(self.fig)

    # -- drawing ------------------------------------------------------------
    def redraw(self):
        from .plotting import CONTOUR_COLOURS, FINGER_COLOURS

        s = self.session
        for artist in self._overlay:
            artist.remove()
        self._overlay = []
        ax = self.ax_img
        add = self._overlay.extend
        if s.roi is not None:
            import matplotlib.patches as patches

            x, y, w, h = s.roi
            rect = patches.Rectangle((x, y), w, h, fill=False, ec="white", ls="--", lw=1.2)
            ax.add_patch(rect)
            self._overlay.append(rect)
        if s.region is not None:
            c = np.vstack([s.region.contour, s.region.contour[:1]])
            add(ax.plot(c[:, 0], c[:, 1], color=CONTOUR_COLOURS["Ci"], lw=1.5))
            add(ax.plot(*s.region.centroid, "+", color="magenta", ms=12, mew=2))
        if s.point is not None:
            add(ax.plot(*s.point, "x", color="yellow", ms=8, mew=2))
        if s.vertices:
            v = np.array(s.vertices)
            add(ax.plot(v[:, 0], v[:, 1], "o-", color=CONTOUR_COLOURS["Cd"], ms=4, lw=1.2))
        if s.desired is not None:
            d = np.vstack([s.desired, s.desired[:1]])
            add(ax.plot(d[:, 0], d[:, 1], color=CONTOUR_COLOURS["Cd"], lw=1.5))
        if s.grasp is not None:
            x0, y0 = s.grasp.center
            for f in s.grasp.fingers:
                add(ax.plot([x0, f.contact[0]], [y0, f.contact[1]], color=FINGER_COLOURS[f.name], lw=2.5))
                add([ax.text(*f.contact, f.name, color="white", fontsize=9, fontweight="bold",
                             bbox={"fc": FINGER_COLOURS[f.name], "ec": "none", "pad": 1})])
        ax.set_title(f"mode: {self.mode}", fontsize=10)
        self._draw_profiles()
        self.status.set_text(s.message)
        self.fig.canvas.draw_idle()

    def _draw_profiles(self):
        from .plotting import CONTOUR_COLOURS, FINGER_COLOURS

        ax = self.ax_prof
        ax.clear()
        g = self.session.grasp
        s = self.session
        if g is not None:
            theta = g.initial.theta_deg
            ax.plot(theta, g.initial.r, color=CONTOUR_COLOURS["Ci"], label="$C_i$")
            ax.plot(theta, g.desired.r, color=CONTOUR_COLOURS["Cd"], label="$C_d$")
            ax.plot(theta, g.difference, color="black", lw=1, label="D")
            ax.plot(g.candidate_theta_deg, g.candidate_delta_r, "o", mfc="none", mec="0.3", ms=4, label="peaks")
            for f in g.fingers:
                ax.axvline(f.theta_deg, color=FINGER_COLOURS[f.name], lw=1.8)
            ax.set_title(f"θc = {g.theta_c_deg:g}°, φ = {g.phi_deg:g}°", fontsize=10)
            ax.legend(fontsize=7, loc="upper right")
        elif s.region is not None and s.desired is not None:
            from .polar import polar_profile

            try:
                pi = polar_profile(s.region.contour, s.region.centroid)
                pd = polar_profile(s.desired, s.region.centroid)
                ax.plot(pi.theta_deg, pi.r, color=CONTOUR_COLOURS["Ci"])
                ax.plot(pd.theta_deg, pd.r, color=CONTOUR_COLOURS["Cd"])
                ax.plot(pi.theta_deg, pi.r - pd.r, color="black", lw=1)
            except InvalidInput:
                pass
            ax.set_title("no valid grasp", fontsize=10, color="#d62728")
        else:
            ax.set_title("profiles appear here", fontsize=10, color="0.5")
        ax.set_xlim(0, 360)
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("θ (deg)", fontsize=9)
        ax.tick_params(labelsize=8)
