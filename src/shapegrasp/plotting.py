"""Figures like the paper's (matplotlib, Agg; imported only here).

Colours follow the paper: F1 blue, F2 red, F3 (the central finger) green
in Fig. 4; contours ``Ci`` blue, ``Cd`` green and ``CT`` red in Fig. 5.
Finger lines are drawn thick and labelled so they stay apart from the
contours of the same colour.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import InvalidInput, MissingDependency

__all__ = ["FINGER_COLOURS", "CONTOUR_COLOURS", "plot_profiles", "plot_selection", "save_figure"]

FINGER_COLOURS = {"F1": "#1f5fd6", "F2": "#d62728", "F3": "#2ca02c"}
CONTOUR_COLOURS = {"Ci": "#4aa3ff", "Cd": "#3fd13f", "CT": "#ff3030"}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingDependency("figures need matplotlib: pip install 'shapegrasp[plot]'") from None
    return plt


def save_figure(fig, path, dpi=120):
    """Save `fig` to `path` atomically (a temporary file, then a rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(suffix=path.suffix, dir=path.parent, prefix=".tmp-")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        _pyplot().close(fig)
    return path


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
        f"Polar profiles: θc = {grasp.theta_c_deg:g}°, φ = {grasp.phi_deg:g}°, "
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
    """Finger lines from the centre through each contact, labelled."""
    import matplotlib.patheffects as pe

    x0, y0 = grasp.center
    outline = [pe.Stroke(linewidth=lw + 2, foreground="white"), pe.Normal()]
    for f in grasp.fingers:
        t = np.deg2rad(f.theta_deg)
        reach = 1.25 * np.hypot(f.contact[0] - x0, f.contact[1] - y0)
        end = (x0 + reach * np.cos(t), y0 + reach * np.sin(t))
        colour = _finger_colour(f.name)
        ax.plot([x0, end[0]], [y0, end[1]], color=colour, lw=lw, path_effects=outline)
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
    ax.set_title(
        f"(b) selected grasp: θc = {grasp.theta_c_deg:g}°, φ = {grasp.phi_deg:g}°, "
        f"spread {grasp.commands.get('spread_deg', float('nan')):g}°"
    )
    ax.legend(loc="lower left", fontsize=8, framealpha=0.8)
    return fig


def write_selection_figures(out_dir, grasp, image=None, initial=None, desired=None, *, color_order="bgr"):
    """Write ``fig4_profiles.png`` and ``fig5_selection.png`` into `out_dir`."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"cannot create output folder '{out}': {exc.strerror}") from None
    paths = [
        save_figure(plot_profiles(grasp), out / "fig4_profiles.png"),
        save_figure(plot_selection(grasp, image, initial, desired, color_order=color_order), out / "fig5_selection.png"),
    ]
    return paths
