"""Figures like the paper's (matplotlib, Agg; imported only here).

Colours follow the paper: F1 blue, F2 red, F3 (the central finger) green
in Fig. 4; contours ``Ci`` blue, ``Cd`` green and ``CT`` red in Fig. 5.
Finger lines are drawn thick and labelled so they stay apart from the
contours of the same colour.
"""

from pathlib import Path

import numpy as np

from ._files import atomic_path, output_folder
from .errors import optional_import

__all__ = ["FINGER_COLOURS", "CONTOUR_COLOURS", "plot_profiles", "plot_selection", "save_figure"]

FINGER_COLOURS = {"F1": "#1f5fd6", "F2": "#d62728", "F3": "#2ca02c", "A": "#1f5fd6", "B": "#d62728"}
CONTOUR_COLOURS = {"Ci": "#4aa3ff", "Cd": "#3fd13f", "CT": "#ff3030"}


def _pyplot():
    matplotlib = optional_import("matplotlib", "figures", "plot")
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi=120):
    """Save `fig` to `path` atomically (a temporary file, then a rename)."""
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
        _pyplot().close(fig)
    return path


def _grasp_angles(grasp, sep=", "):
    """The grasp's angles for a title: the Barrett's θc and φ, or a spread-less hand's yaw."""
    if grasp.config is not None and "spread_deg" not in grasp.config:
        return f"yaw = {grasp.config['yaw_deg']:g}°"
    return f"θc = {grasp.theta_c_deg:g}°{sep}φ = {grasp.phi_deg:g}°"


def _finger_colour(name):
    return FINGER_COLOURS.get(name, "#ff7f0e")


def plot_profiles(grasp, ax=None):
    """The paper's Fig. 4: ``Ci``, ``Cd`` and ``D`` against theta.

    Vertical lines mark the selected finger angles in the finger colours;
    dots mark the candidate peaks.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
    else:
        fig = ax.figure
    theta = grasp.initial.theta_deg
    ax.plot(theta, grasp.initial.r, color=CONTOUR_COLOURS["Ci"], lw=1.6, label=r"$C_i(\theta)$")
    ax.plot(theta, grasp.desired.r, color=CONTOUR_COLOURS["Cd"], lw=1.6, label=r"$C_d(\theta)$")
    ax.plot(theta, grasp.difference, color="black", lw=1.2, label=r"$D(\theta)=C_i-C_d$")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(grasp.candidate_theta_deg, grasp.candidate_delta_r, "o", ms=4, mfc="none", mec="0.25", label="candidates M")
    for f in grasp.fingers:
        ax.axvline(f.theta_deg, color=_finger_colour(f.name), lw=2.0, label=f"{f.name} at {f.theta_deg:g}°")
    ax.set_xlim(0, 360)
    ax.set_xticks(np.arange(0, 361, 45))
    ax.set_xlabel(r"$\theta$ (deg, clockwise on the image from +x)")
    ax.set_ylabel("r (px)")
    ax.set_title(
        f"Polar profiles: {_grasp_angles(grasp)}, "
        f"total Δr = {grasp.total_delta_r:.1f} px ({grasp.valid_grasps} valid grasps)"
    )
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _to_rgb(image, color_order):
    if image is None:
        return None
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    return image[:, :, ::-1] if color_order == "bgr" else image


def draw_contour(ax, contour, colour, label, lw=1.5):
    closed = np.vstack([contour, contour[:1]])
    ax.plot(closed[:, 0], closed[:, 1], color=colour, lw=lw, label=label)


def draw_grasp(ax, grasp, lw=3.0):
    """Each finger's path, its contact (circle) and target (square), labelled.

    A ``reach`` grasp has the fingers' real paths (F1 and F2 from their
    spread pivots); a ``paper`` grasp is drawn as the paper draws it, on
    lines from the centre through each contact.
    """
    import matplotlib.patheffects as pe

    x0, y0 = grasp.center
    outline = [pe.Stroke(linewidth=lw + 2, foreground="white"), pe.Normal()]
    for f in grasp.fingers:
        if f.path is not None:
            start, end = f.path[1], f.path[0]  # closed end .. open end
        else:
            t = np.deg2rad(f.theta_deg)
            reach = 1.25 * np.hypot(f.contact[0] - x0, f.contact[1] - y0)
            start, end = (x0, y0), (x0 + reach * np.cos(t), y0 + reach * np.sin(t))
        colour = _finger_colour(f.name)
        ax.plot([start[0], end[0]], [start[1], end[1]], color=colour, lw=lw, path_effects=outline)
        ax.plot(*f.contact, "o", color=colour, mec="white", ms=7)
        ax.plot(*f.target, "s", color=colour, mec="white", ms=6)
        ax.annotate(
            f.name, end, color="white", fontsize=10, fontweight="bold", ha="center", va="center",
            bbox={"boxstyle": "round,pad=0.2", "fc": colour, "ec": "white"},
        )


def _frame_axes(ax, image, color_order, grasp, contours):
    if image is not None:
        ax.imshow(_to_rgb(image, color_order))
    else:
        ax.invert_yaxis()
        ax.set_aspect("equal")
    x0, y0 = grasp.center
    pts = np.vstack([c for c in contours if c is not None])
    span = np.ptp(pts, axis=0).max() * 0.85
    ax.set_xlim(x0 - span, x0 + span)
    ax.set_ylim(y0 + span, y0 - span)
    ax.set_xticks([])
    ax.set_yticks([])


def plot_selection(grasp, image=None, initial=None, desired=None, *, color_order="bgr"):
    """Fig. 5's first panels: the candidates, then the selected grasp.

    Parameters
    ----------
    grasp : Grasp
    image : (H, W, 3) uint8 ndarray, optional
        The frame the contours come from.
    initial, desired : (N, 2) float ndarray, optional
        ``Ci`` and ``Cd`` in image pixels; their polar profiles are drawn
        when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    initial = grasp.initial.points() if initial is None else initial
    desired = grasp.desired.points() if desired is None else desired
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.8), layout="constrained")
    fig.get_layout_engine().set(h_pad=0.15)
    x0, y0 = grasp.center
    ax = axes[0]
    _frame_axes(ax, image, color_order, grasp, [initial, desired])
    draw_contour(ax, initial, CONTOUR_COLOURS["Ci"], r"$C_i$")
    draw_contour(ax, desired, CONTOUR_COLOURS["Cd"], r"$C_d$")
    dr = np.asarray(grasp.candidate_delta_r)
    scale = 0.9 * float(np.max(grasp.initial.r)) / max(float(dr.max(initial=0.0)), 1e-9)
    for theta, d in zip(grasp.candidate_theta_deg, dr):
        t = np.deg2rad(theta)
        ax.plot([x0, x0 + scale * d * np.cos(t)], [y0, y0 + scale * d * np.sin(t)], color="#ffbf00", lw=2)
    ax.plot([], [], color="#ffbf00", lw=2, label=f"candidates ({len(dr)}), length ∝ D")
    ax.plot(x0, y0, "+", color="magenta", ms=14, mew=2, label="centre")
    ax.set_title("(a) candidate grasp angles")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.8)

    ax = axes[1]
    _frame_axes(ax, image, color_order, grasp, [initial, desired])
    draw_contour(ax, initial, CONTOUR_COLOURS["Ci"], r"$C_i$")
    draw_contour(ax, desired, CONTOUR_COLOURS["Cd"], r"$C_d$")
    draw_grasp(ax, grasp)
    ax.plot(x0, y0, "+", color="magenta", ms=14, mew=2)
    ax.plot([], [], "o", color="0.3", label="contact on $C_i$")
    ax.plot([], [], "s", color="0.3", label="target on $C_d$")
    spread = grasp.commands.get("spread_deg")
    ax.set_title(f"(b) selected grasp: {_grasp_angles(grasp)}" + ("" if spread is None else f", spread {spread:g}°"))
    ax.legend(loc="lower left", fontsize=8, framealpha=0.8)
    return fig


def write_selection_figures(out_dir, grasp, image=None, initial=None, desired=None, *, color_order="bgr"):
    """Write ``fig4_profiles.png`` and ``fig5_selection.png`` into `out_dir`."""
    out = output_folder(out_dir)
    paths = [
        save_figure(plot_profiles(grasp), out / "fig4_profiles.png"),
        save_figure(plot_selection(grasp, image, initial, desired, color_order=color_order), out / "fig5_selection.png"),
    ]
    return paths


def _bgr(hex_colour):
    h = hex_colour.lstrip("#")
    r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    return (b, g, r)


def annotate_frame(frame, grasp, initial, desired, current, t=None, row=None):
    """A camera frame with Ci blue, Cd green, CT red and the finger lines.

    Drawn with OpenCV (fast enough for every video frame). Returns a new
    BGR image; `frame` is not modified.
    """
    import cv2

    out = frame.copy()
    for contour, key in ((initial, "Ci"), (desired, "Cd"), (current, "CT")):
        if contour is not None:
            pts = np.round(np.asarray(contour) * 4).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(out, [pts], True, _bgr(CONTOUR_COLOURS[key]), 1, cv2.LINE_AA, shift=2)
    x0, y0 = grasp.center
    for f in grasp.fingers:
        if f.path is not None:  # the finger's real path, closed end to open end
            start = tuple(int(round(v)) for v in f.path[1])
            end = tuple(int(round(v)) for v in f.path[0])
        else:
            t_rad = np.deg2rad(f.theta_deg)
            reach = 1.3 * np.hypot(f.contact[0] - x0, f.contact[1] - y0)
            start = (int(round(x0)), int(round(y0)))
            end = (int(round(x0 + reach * np.cos(t_rad))), int(round(y0 + reach * np.sin(t_rad))))
        colour = _bgr(FINGER_COLOURS.get(f.name, "#ff7f0e"))
        cv2.line(out, start, end, colour, 2, cv2.LINE_AA)
        cv2.circle(out, tuple(int(round(v)) for v in f.target), 3, colour, -1, cv2.LINE_AA)
        (w, h), _ = cv2.getTextSize(f.name, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
        cv2.rectangle(out, (end[0] - w // 2 - 3, end[1] - h // 2 - 4), (end[0] + w // 2 + 3, end[1] + h // 2 + 4),
                      colour, -1)
        cv2.putText(out, f.name, (end[0] - w // 2, end[1] + h // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
    cv2.drawMarker(out, (int(round(x0)), int(round(y0))), (255, 0, 255), cv2.MARKER_CROSS, 12, 1)
    if t is not None:
        text = f"t = {t:5.2f} s"
        if row is not None:
            text += "   E " + "  ".join(f"{f.name} {e:+5.1f}" for f, e in zip(grasp.fingers, row["error_px"]))
            text += f" px   Eg {row['global_mse']:.1f} px^2"
        cv2.putText(out, text, (10, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def _crop_box(grasp, contours, margin=1.35):
    x0, y0 = grasp.center
    pts = np.vstack([c for c in contours if c is not None])
    half = margin * np.abs(pts - (x0, y0)).max()
    return x0 - half, x0 + half, y0 + half, y0 - half


def plot_sequence(grasp, first_frame, initial, desired, snapshots, n_frames=4):
    """Fig. 5 for a run: candidates, selected grasp, then frames over time.

    Parameters
    ----------
    snapshots : list of (t, annotated_bgr)
        Frames kept during the run; `n_frames` evenly spaced ones are shown,
        the last included.
    """
    plt = _pyplot()
    if snapshots:
        idx = np.unique(np.linspace(0, len(snapshots) - 1, min(n_frames, len(snapshots))).round().astype(int))
        chosen = [snapshots[i] for i in idx]
    else:
        chosen = []
    cols = 2 + len(chosen)
    fig, axes = plt.subplots(1, cols, figsize=(3.3 * cols, 3.8), layout="constrained")
    x0, y0 = grasp.center
    box = _crop_box(grasp, [initial, desired])
    ax = axes[0]
    ax.imshow(first_frame[:, :, ::-1])
    draw_contour(ax, initial, CONTOUR_COLOURS["Ci"], r"$C_i$", lw=1.2)
    draw_contour(ax, desired, CONTOUR_COLOURS["Cd"], r"$C_d$", lw=1.2)
    dr = np.asarray(grasp.candidate_delta_r)
    scale = 0.9 * float(np.max(grasp.initial.r)) / max(float(dr.max(initial=0.0)), 1e-9)
    for theta, d in zip(grasp.candidate_theta_deg, dr):
        t = np.deg2rad(theta)
        ax.plot([x0, x0 + scale * d * np.cos(t)], [y0, y0 + scale * d * np.sin(t)], color="#ffbf00", lw=1.8)
    ax.plot(x0, y0, "+", color="magenta", ms=10, mew=2)
    ax.set_title(f"(a) {len(dr)} candidate{'s' if len(dr) != 1 else ''}", fontsize=9)
    ax = axes[1]
    ax.imshow(first_frame[:, :, ::-1])
    draw_contour(ax, initial, CONTOUR_COLOURS["Ci"], r"$C_i$", lw=1.2)
    draw_contour(ax, desired, CONTOUR_COLOURS["Cd"], r"$C_d$", lw=1.2)
    draw_grasp(ax, grasp, lw=2.0)
    ax.set_title(f"(b) grasp {_grasp_angles(grasp, ' ')}", fontsize=9)
    for ax, (t, img) in zip(axes[2:], chosen):
        ax.imshow(img[:, :, ::-1])
        ax.set_title(f"t = {t:.1f} s", fontsize=9)
    for ax in axes:
        ax.set_xlim(box[0], box[1])
        ax.set_ylim(box[2], box[3])
        ax.set_xticks([])
        ax.set_yticks([])
    axes[-1].plot([], [], color=CONTOUR_COLOURS["Ci"], label="$C_i$")
    axes[-1].plot([], [], color=CONTOUR_COLOURS["Cd"], label="$C_d$")
    axes[-1].plot([], [], color=CONTOUR_COLOURS["CT"], label="$C_T$")
    axes[-1].legend(loc="lower right", fontsize=7, framealpha=0.7)
    return fig


def plot_errors(log, finger_names, summary=None):
    """Fig. 6: per-finger control error, the global error, and the object's shape and pose over time."""
    plt = _pyplot()
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 7.4), sharex=True, layout="constrained")
    t = np.asarray(log["t"], float)
    e = np.asarray(log["error_px"], float).reshape(len(t), len(finger_names))
    phase = np.asarray(log["phase"])
    shaping = np.flatnonzero(phase == "shape")
    for ax in (ax1, ax2, ax3):
        if len(shaping) and shaping[0] > 0:
            ax.axvspan(t[0], t[shaping[0]], color="0.9", lw=0)
        ax.grid(alpha=0.3)
    for i, name in enumerate(finger_names):
        ax1.plot(t, e[:, i], color=FINGER_COLOURS.get(name, "#ff7f0e"), lw=1.6, label=name)
    ax1.axhline(0, color="0.4", lw=0.8)
    ax1.set_ylabel("finger error along its path (px)")
    ax1.legend(loc="upper right", fontsize=8, ncol=3)
    title = "Control error per finger, in the object's frame (grey: approach)"
    if summary is not None:
        title += f" — stop: {summary['stop_reason']}"
    ax1.set_title(title)
    ax2.plot(t, log["global_mse"], color="black", lw=1.6, label="object frame")
    if "global_mse_fixed" in log:
        ax2.plot(t, log["global_mse_fixed"], color="0.5", lw=1.0, ls="--", label="fixed image frame")
    ax2.set_ylabel(r"global error $E_g$ (px$^2$)")
    ax2.set_ylim(bottom=0)
    ax2.legend(loc="upper right", fontsize=8)
    if "iou" in log:
        ax3.plot(t, log["iou"], color="#2ca02c", lw=1.4, label="IoU with the carried $C_d$")
        ax3.set_ylabel("IoU")
        right = ax3.twinx()
        drift = np.hypot(*np.asarray(log["drift_px"], float).reshape(len(t), 2).T)
        right.plot(t, drift, color="#9467bd", lw=1.2, label="drift (px)")
        right.plot(t, log["rotation_deg"], color="#8c564b", lw=1.2, label="rotation (deg)")
        right.set_ylabel("drift (px), rotation (deg)")
        lines = ax3.get_lines() + right.get_lines()
        ax3.legend(lines, [ln.get_label() for ln in lines], loc="lower right", fontsize=8)
    ax3.set_xlabel("time (s)")
    return fig
