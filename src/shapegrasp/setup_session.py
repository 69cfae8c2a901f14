"""The state of one interactive task setup, with no display.

:class:`SetupSession` holds what the user chose (crop, click, colour
tolerances, target, selection method and tolerances, the grasp picked among
the ranked ones) and derives from it, after every action, the segmentation,
the desired contour, the ranked grasps and a status line. Every user action
is a method, so the tests (and :class:`shapegrasp.setup_gui.SetupWindow`)
drive it without a window. Undo restores the user's choices and derives the
rest again, so what is shown never disagrees with what is saved.
"""

import copy
import warnings
from pathlib import Path

import numpy as np

from .checks import Range, number
from .contours import contains
from .errors import InvalidInput, NoValidGrasp, RegionTouchesBorder, SegmentationError
from .segmentation import extract_object
from .selection import METHODS, find_peaks, select_grasp
from .shapes import make_target
from .tasksetup import TaskSetup, save_setup

__all__ = ["SetupSession", "LIBRARY", "TOLERANCE_RANGES", "SELECTION_RANGES", "LEAK_FRACTION"]

LIBRARY = ("circle", "ellipse", "rounded-rectangle", "superellipse", "flower", "star")
TOLERANCE_RANGES = {"hue_tol": (0, 90), "sat_tol": (0, 255), "val_tol": (0, 255)}
SELECTION_RANGES = {"tolerance_deg": (0.5, 10.0), "min_spread_deg": (0.0, 179.0)}  # (deg; reach needs < 180)
POSE_RANGES = {"scale": (0.05, 3.0), "angle": (-3600.0, 3600.0), "dx": (-1e4, 1e4), "dy": (-1e4, 1e4)}
LEAK_FRACTION = 0.5  # a region over this fraction of the frame (or crop) has probably leaked
DEFAULT_POSE = {"scale": 0.8, "angle": 0.0, "dx": 0.0, "dy": 0.0}
DEFAULT_TOLERANCES = {"hue_tol": 10, "sat_tol": 80, "val_tol": 80}
DEFAULT_SELECTION = {"method": METHODS[0], "tolerance_deg": 2.0, "min_spread_deg": 90.0}

# What the user chose; everything else is derived from these by _update().
_STATE = ("roi", "point", "colour_mode", "tolerances", "polygon", "stroke", "shape", "pose", "selection", "rank")
COLOUR_MODES = ("auto", "hsv")  # extract_object's own rule, or the fixed HSV tolerances of the sliders


def _local_maxima_count(d):
    """How many ``d[k-1] <= d[k] > d[k+1]`` (circular) positive maxima `d` has: what a reader sees as peaks."""
    return int(np.count_nonzero((np.roll(d, 1) <= d) & (d > np.roll(d, -1)) & (d > 0)))


class SetupSession:
    """The state of one interactive setup; no display needed.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        The initial frame, BGR.
    image_ref, camera : str, optional
        Where the frame came from, kept in the setup file.
    selection : dict, optional
        Selection parameters (``method``, ``tolerance_deg``, ``min_spread_deg``,
        ``step_deg``, ``hand``), passed to :func:`shapegrasp.selection.select_grasp`.

    Attributes
    ----------
    region : ObjectRegion or None
        The segmented object.
    desired : (M, 2) float ndarray or None
        The desired contour.
    best : Grasp or None
        The best grasp for them; ``grasp`` is the one picked (``best.option(rank)``).
    problem : str or None
        Why there is no grasp (or why the target cannot be used).
    leak : str or None
        Why the segmented region looks leaked (too large, or touching the border).
    message : str
        The status line.
    """

    def __init__(self, image, *, image_ref=None, camera=None, selection=None):
        if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3
                and image.shape[2] == 3 and image.size):
            raise InvalidInput(f"image must be an (H, W, 3) uint8 array, got {getattr(image, 'shape', type(image))}")
        self.image = image
        self.image_ref, self.camera = image_ref, camera
        self._initial_selection = {**DEFAULT_SELECTION, **dict(selection or {})}
        if self._initial_selection["method"] not in METHODS:
            raise InvalidInput(f"{self._initial_selection['method']!r} is not a valid method, must be one of "
                               + ", ".join(f"'{m}'" for m in METHODS))
        self._history = []
        self._group = None
        self._seg_key, self._seg, self._seg_warnings = None, (None, None), []
        self._set_defaults()
        self._saved_state = None
        self._update("drag a rectangle to crop, or press o and click the object")

    def _set_defaults(self):
        self.roi = None
        self.point = None
        self.colour_mode = "auto"
        self.tolerances = dict(DEFAULT_TOLERANCES)
        self.polygon = None
        self.stroke = None
        self.shape = None
        self.pose = dict(DEFAULT_POSE)
        self.selection = dict(self._initial_selection)
        self.rank = 0

    # -- history ------------------------------------------------------------
    def snapshot(self):
        """The user's choices (what undo restores and saving records), as a dict of copies."""
        return {k: copy.deepcopy(getattr(self, k)) for k in _STATE}

    def _push(self, group=None):
        """Remember the state before an action; consecutive actions of one `group` are one undo step."""
        if group is None or group != self._group or not self._history:
            self._history.append(self.snapshot())
        self._group = group

    def end_group(self):
        """Close the current group of actions (a slider drag ends), so the next one is its own undo step."""
        self._group = None

    @property
    def can_undo(self):
        return bool(self._history)

    @property
    def unsaved(self):
        """Whether there are choices that are not in the last saved file."""
        if self._saved_state is None:
            return self.point is not None or self.desired is not None
        return self.snapshot() != self._saved_state

    def undo(self):
        """Go back one action; returns False when there is nothing to undo."""
        self._group = None
        if not self._history:
            self.message = "nothing to undo"
            return False
        for k, v in self._history.pop().items():
            setattr(self, k, v)
        self._update("undone")
        return True

    def reset(self):
        """Start again (undoable)."""
        self._push()
        self._group = None
        self._set_defaults()
        self._update("reset: drag a rectangle to crop, or press o and click the object")

    # -- object -------------------------------------------------------------
    def set_roi(self, x0, y0, x1, y1):
        h, w = self.image.shape[:2]
        xa, xb = sorted((int(round(np.clip(x0, 0, w))), int(round(np.clip(x1, 0, w)))))
        ya, yb = sorted((int(round(np.clip(y0, 0, h))), int(round(np.clip(y1, 0, h)))))
        if xb - xa < 8 or yb - ya < 8:
            self.message = "the crop is too small: drag a larger rectangle"
            return False
        self._push()
        self.roi = (xa, ya, xb - xa, yb - ya)
        if self.point is not None and not self._in_roi(self.point):
            self.point = None
        self._update(f"cropped to {self.roi}" + ("; press o and click the object" if self.point is None else ""))
        return True

    def _in_roi(self, p):
        if self.roi is None:
            h, w = self.image.shape[:2]
            return 0 <= p[0] < w and 0 <= p[1] < h
        x, y, w, h = self.roi
        return x <= p[0] < x + w and y <= p[1] < y + h

    def click_object(self, x, y):
        if not self._in_roi((x, y)):
            self.message = "that point is outside the crop" if self.roi else "that point is outside the image"
            return False
        self._push()
        self.point = (float(x), float(y))
        self._update()
        return True

    def set_colour_auto(self):
        """Segment with extract_object's own colour rule again (no fixed HSV tolerances)."""
        if self.colour_mode == "auto":
            return False
        self._push()
        self.colour_mode = "auto"
        self._update("colour: the segmentation's own rule")
        return True

    def set_tolerance(self, group=None, **tolerances):
        """Set ``hue_tol``, ``sat_tol`` or ``val_tol`` (integers in TOLERANCE_RANGES); the colour is then fixed HSV."""
        for name, value in tolerances.items():
            if name not in TOLERANCE_RANGES:
                raise InvalidInput(f"'{name}' is not a tolerance, must be one of {', '.join(TOLERANCE_RANGES)}")
            number(name, value, Range(*TOLERANCE_RANGES[name]))
        new = {**self.tolerances, **{k: int(round(v)) for k, v in tolerances.items()}}
        if new == self.tolerances and self.colour_mode == "hsv":
            return False
        self._push(group)
        self.tolerances, self.colour_mode = new, "hsv"
        self._update()
        return True

    # -- target -------------------------------------------------------------
    def set_polygon(self, vertices):
        """Make the polygon `vertices` ``[(x, y), ...]`` (3 or more) the target; an unchanged one is ignored."""
        verts = [(float(x), float(y)) for x, y in vertices]
        if len(verts) < 3:
            self.message = "a polygon needs at least 3 vertices"
            return False
        if self.shape is None and self.stroke is None and verts == self.polygon:
            return False
        self._push()
        self.polygon, self.stroke, self.shape, self.rank = verts, None, None, 0
        self._update()
        return True

    def freehand(self, points):
        pts = [(float(x), float(y)) for x, y in np.asarray(points, float)]
        if len(pts) < 3:
            self.message = "draw a longer stroke"
            return False
        self._push()
        self.polygon, self.stroke, self.shape, self.rank = None, pts, None, 0
        self._update()
        return True

    def choose_shape(self, name):
        """Fit the library shape `name` (or ``"mask:path=..."``) onto the object."""
        if name not in LIBRARY and not str(name).startswith("mask:"):
            raise InvalidInput(f"'{name}' is not a library shape, must be one of {', '.join(LIBRARY)}")
        if name == self.shape:
            return False
        self._push()
        self.polygon, self.stroke, self.shape, self.rank = None, None, name, 0
        self.pose = dict(DEFAULT_POSE)
        self._update()
        return True

    def move(self, dx, dy, group=None):
        return self.set_pose(group=group, dx=self.pose["dx"] + dx, dy=self.pose["dy"] + dy)

    def rotate(self, degrees, group=None):
        return self.set_pose(group=group, angle=self.pose["angle"] + degrees)

    def scale_by(self, factor, group=None):
        lo, hi = POSE_RANGES["scale"]
        return self.set_pose(group=group, scale=float(np.clip(self.pose["scale"] * factor, lo, hi)))

    def set_pose(self, group=None, **changes):
        """Set the library shape's ``scale``, ``angle`` (deg), ``dx`` or ``dy`` (px).

        A pose that would leave out the object's centre is refused (the
        shape stays where it was, and the message says why), so a refused
        step is never counted.
        """
        if self.shape is None:
            what = "a drawn polygon" if self.polygon else "a freehand stroke" if self.stroke else "not chosen yet"
            self.message = f"pick a library shape first (l): the target is {what}"
            return False
        for key, value in changes.items():
            if key not in POSE_RANGES:
                raise InvalidInput(f"'{key}' is not a pose value, must be one of {', '.join(POSE_RANGES)}")
            lo, hi = POSE_RANGES[key]
            if not (isinstance(value, (int, float, np.floating, np.integer)) and np.isfinite(value)
                    and lo <= value <= hi):
                raise InvalidInput(f"{key} must be a number in [{lo:g}, {hi:g}], got {value!r}")
        new = {**self.pose, **{k: round(float(v), 4) for k, v in changes.items()}}
        if new == self.pose:
            return False
        if self.region is not None:
            try:
                make_target(self._spec(self.shape, new), self.region.contour, self.region.centroid)
            except InvalidInput:
                cx, cy = self.region.centroid
                self.message = (f"not moved: the {self.shape} would leave out the object's centre "
                                f"({cx:.0f}, {cy:.0f}), which the polar transform needs inside the target")
                return False
        self._push(group)
        self.pose = new
        self._update()
        return True

    @staticmethod
    def _spec(shape, pose):
        sep = "," if ":" in shape else ":"
        return shape + sep + ",".join(f"{k}={v:g}" for k, v in pose.items())

    def shape_spec(self):
        """The target spec of the library shape and its pose (``"star:scale=0.8,angle=5,dx=0,dy=0"``), or None."""
        return None if self.shape is None else self._spec(self.shape, self.pose)

    # -- selection ----------------------------------------------------------
    def set_selection(self, group=None, **settings):
        """Set ``method`` (one of METHODS), a tolerance (``tolerance_deg``, ``min_spread_deg``) or ``px_per_mm``.

        The settings go to :func:`shapegrasp.selection.select_grasp` as
        keywords; ``px_per_mm=None`` removes the image scale.
        """
        for key, value in settings.items():
            if key == "px_per_mm":
                if value is not None and not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                    raise InvalidInput(f"px_per_mm must be a positive number (or empty: unknown), got {value!r}")
            elif key == "method":
                if value not in METHODS:
                    raise InvalidInput(f"{value!r} is not a valid method, must be one of "
                                       + ", ".join(f"'{m}'" for m in METHODS))
            elif key in SELECTION_RANGES:
                number(key, value, Range(*SELECTION_RANGES[key], unit="deg"))
            else:
                raise InvalidInput(f"'{key}' is not a selection setting, must be one of method, px_per_mm, "
                                   + ", ".join(SELECTION_RANGES))
        new = {**self.selection, **{k: (v if k == "method" or v is None else float(v)) for k, v in settings.items()}}
        if new.get("px_per_mm", 0) is None:
            del new["px_per_mm"]
        if new == self.selection:
            return False
        self._push(group)
        self.selection, self.rank = new, 0
        self._update()
        return True

    @property
    def n_ranked(self):
        return 0 if self.best is None else len(self.best.ranked)

    def browse(self, step):
        """Show the next (`step` > 0) or previous ranked grasp, wrapping around."""
        if self.best is None:
            self.message = f"no grasps to browse: {self.problem or 'set up the object and the target first'}"
            return False
        if self.n_ranked == 1:
            self.message = "this is the only valid grasp"
            return False
        self._push()
        self.rank = (self.rank + int(step)) % self.n_ranked
        self._update()
        return True

    # -- derived state ------------------------------------------------------
    def _segment(self):
        key = (self.roi, self.point, self.colour_mode, tuple(sorted(self.tolerances.items())))
        if key == self._seg_key:
            return self._seg
        region, note, said = None, None, []
        if self.point is not None:
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    region = extract_object(self.image, self.point, roi=self.roi, **self.segmentation())
                # the border warning is part of our leak check; any other the segmentation gives is shown
                said = [str(w.message) for w in caught if not issubclass(w.category, RegionTouchesBorder)]
            except (SegmentationError, InvalidInput) as exc:
                note = str(exc)
        self._seg_key, self._seg = key, (region, note)
        self._seg_warnings = said
        return self._seg

    def segmentation(self):
        """The keywords given to :func:`shapegrasp.segmentation.extract_object` (and saved in the setup)."""
        return dict(self.tolerances) if self.colour_mode == "hsv" else {}

    def _leak(self):
        r = self.region
        if r is None:
            return None
        frame = "crop" if self.roi else "frame"
        total = self.roi[2] * self.roi[3] if self.roi else self.image.shape[0] * self.image.shape[1]
        big = r.area > LEAK_FRACTION * total
        if big and r.touches_border:
            why = f"it covers {100 * r.area / total:.0f}% of the {frame} and touches its border"
        elif big:
            why = f"it covers {100 * r.area / total:.0f}% of the {frame}"
        elif r.touches_border:
            return (f"it touches the {frame}'s border: its outline may be cut, or it leaked into the background; "
                    "crop around the object or lower the tolerances")
        else:
            return None
        return why + (": unless the object is that large, it has leaked into the background; "
                      "lower the tolerances or crop closer")

    def _update(self, note=None):
        """Derive region, desired contour, grasps and the status line from the user's choices."""
        self.region, seg_note = self._segment()
        self.leak = self._leak()
        self.desired, self.problem, self.best, self.grasp = None, None, None, None
        self.peaks_seen, self.candidates, self.selection_notes = 0, None, []
        if self.shape is not None and self.region is not None:
            try:
                self.desired = make_target(self.shape_spec(), self.region.contour, self.region.centroid)
            except InvalidInput as exc:
                self.problem = str(exc)
        elif self.polygon is not None:
            self.desired = np.array(self.polygon)
        elif self.stroke is not None:
            self.desired = np.array(self.stroke)
        if self.region is not None and self.desired is not None:
            self._select()
        self.message = note or self._summary(seg_note)

    def _select(self):
        cx, cy = self.region.centroid
        if not contains(self.desired, self.region.centroid):
            self.problem = (f"the target leaves out the object's centre ({cx:.0f}, {cy:.0f}); "
                            "the polar transform needs it inside")
            return
        try:
            with warnings.catch_warnings(record=True) as caught:  # e.g. reach's ScaleUnknown: shown, not printed
                warnings.simplefilter("always")
                try:
                    self.best = select_grasp(self.region.contour, self.desired, center=self.region.centroid,
                                             **self.selection)
                finally:
                    self.selection_notes = list(dict.fromkeys(str(w.message) for w in caught))
        except NoValidGrasp as exc:
            self.problem = f"{exc} [{exc.reason}]"
            if self.selection.get("method") == "paper":
                self._explain_peaks()
            return
        except InvalidInput as exc:
            self.problem = str(exc)
            return
        self.rank = min(self.rank, len(self.best.ranked) - 1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the same notes as the selection's
            self.grasp = self.best if self.rank == 0 else self.best.option(self.rank)

    def score(self, rank=None):
        """The ranking score of a ranked grasp (``reach``: its ``score``; ``paper``: the total push, px)."""
        opt = self.best.ranked[self.rank if rank is None else rank]
        return opt.score if opt.score is not None else opt.total_delta_r

    def _explain_peaks(self):
        """Say how the two-pass peak rule got its count, when it differs from the maxima one sees in D."""
        from .polar import polar_profile

        step = self.selection.get("step_deg", 1.0)
        try:
            d = (polar_profile(self.region.contour, self.region.centroid, step).r
                 - polar_profile(self.desired, self.region.centroid, step).r)
        except InvalidInput:
            return
        kept = find_peaks(d)
        kept = kept[d[kept] > 0]
        self.peaks_seen = _local_maxima_count(d)
        self.candidates = (kept * step, d[kept])
        if self.peaks_seen != len(kept):
            self.problem += (f"; D has {self.peaks_seen} positive local maxima, of which the paper's second pass "
                             f"keeps {len(kept)} (a peak must be higher than both neighbouring peaks, "
                             "so peaks of equal height drop out)")

    def _summary(self, seg_note=None):
        if self.point is None:
            return "press o and click the object (or drag a rectangle to crop first)"
        if self.region is None:
            return f"no object: {seg_note}"
        obj = f"object {self.region.area:,.0f} px"
        if self.leak:
            obj += f" (warning: {self.leak})"
        for said in self._seg_warnings:
            obj += f" (segmentation: {said})"
        if self.desired is None and self.problem is None:
            return obj + "; now draw (d, f) or pick (l) the desired shape"
        if self.grasp is None:
            return f"{obj}; not graspable: {self.problem.split(';')[0]}"
        return f"{obj}; {self.grasp_line()}"

    def grasp_line(self):
        """One line on the grasp shown: its rank and score."""
        g = self.grasp
        if g is None:
            return ""
        return (f"grasp {self.rank + 1} of {self.n_ranked} ({self.best.valid_grasps} valid, {g.method}): "
                f"theta_c {g.theta_c_deg:.1f} deg, phi {g.phi_deg:.1f} deg, score {self.score():.1f}")

    def explanation(self):
        """Lines saying which grasp is shown and why it was picked (or why there is none)."""
        notes = [f"note: {n.split(':')[0]}" for n in self.selection_notes]  # the first clause; the rest is docs
        if self.grasp is None:
            return ([self.problem] if self.problem else []) + notes
        g, best = self.grasp, self.best
        method = g.method
        what = "predicted error reduction" if method == "reach" else "total push, px"
        if self.rank == 0:
            why = f"{method}: the best of {best.valid_grasps} valid grasps, score {self.score(0):.1f} ({what})"
        else:
            why = (f"{method}: grasp {self.rank + 1} of {self.n_ranked}, chosen by you, score {self.score():.1f} "
                   f"(the best: {self.score(0):.1f}; {what})")
        lines = [why]
        spread = self.selection.get("min_spread_deg", 90.0)
        if method == "paper":
            tol = self.selection.get("tolerance_deg", 2.0)
            lines.append(f"side angles equal within {tol:g}°, spread φ {g.phi_deg:g}° ≥ {spread:g}°")
        else:
            config = ", ".join(f"{k.removesuffix('_deg')} {v:.1f}{'°' if k.endswith('_deg') else ''}"
                               for k, v in (g.config or {}).items())
            lines.append(f"hand {config} (F1 and F2 at least {spread:g}° from F3)")
        peaks = np.asarray(best.candidate_theta_deg, float)
        parts = []
        for f in g.fingers:
            where = ""
            if len(peaks):
                gap = np.abs((peaks - f.theta_deg + 180.0) % 360.0 - 180.0)
                k = int(np.argmin(gap))
                where = "on a peak, " if gap[k] < 1e-9 else f"{gap[k]:.1f}° off the peak at {peaks[k]:g}°, "
            parts.append(f"{f.name} {f.theta_deg:.1f}° ({where}push {f.delta_r:.1f} px)")
        lines.append("; ".join(parts))
        return lines + notes

    # -- result -------------------------------------------------------------
    def save_problem(self):
        """Why saving now would give a setup that ``select`` rejects, or None."""
        if self.region is not None and self.desired is not None and self.grasp is None:
            return f"the target cannot be grasped: {self.problem}"
        return None

    def to_setup(self):
        if self.point is None:
            raise InvalidInput("the setup has no object point yet: click the object (o)")
        if self.desired is None:
            raise InvalidInput("the setup has no desired contour yet: draw (d, f) or pick (l) one"
                               + (f" ({self.problem})" if self.problem else ""))
        grasp = None
        if self.grasp is not None:
            opt = self.best.ranked[self.rank]
            grasp = {"rank": self.rank, "method": self.grasp.method, "theta_c_deg": opt.theta_c_deg,
                     "phi_deg": opt.phi_deg, "finger_theta_deg": list(opt.finger_theta_deg),
                     "total_delta_r": opt.total_delta_r,
                     "config": dict(opt.config) if opt.config is not None else None, "score": opt.score}
        return TaskSetup(point=self.point, desired=np.asarray(self.desired), roi=self.roi,
                         segmentation=self.segmentation(), selection=dict(self.selection),
                         image=self.image_ref, camera=self.camera, grasp=grasp)

    def save(self, path):
        """Write the setup file; a missing folder is a clear error, not a traceback."""
        path = Path(path)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise InvalidInput(f"cannot save to '{path}': the folder '{folder}' does not exist")
        setup = self.to_setup()
        try:
            save_setup(setup, path)
        except OSError as exc:
            raise InvalidInput(f"cannot save to '{path}': {exc.strerror or exc}") from None
        self._saved_state = self.snapshot()
        self.message = f"saved {path}" + (f" with grasp {self.rank + 1} of {self.n_ranked}" if self.grasp else "")
        return path
