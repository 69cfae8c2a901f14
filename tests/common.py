"""Shapes and images shared by the tests, built in code."""

from pathlib import Path

import cv2
import numpy as np

from shapegrasp.contours import mask_contour

DATA = Path(__file__).resolve().parent / "data"  # small copies, see data/*/PROVENANCE.txt
PHOTOS = DATA / "opencv" / "photos"
SHAPES = DATA / "opencv" / "shape_sample"
MASKS = DATA / "opencv" / "masks"  # hand-checked object masks for PHOTOS


def radial_contour(r_of_theta, center=(100.0, 100.0), step_deg=0.25, offset_deg=0.1):
    """Contour ``center + r(theta) (cos, sin)`` sampled off the 1-degree bin edges."""
    theta = np.arange(0.0, 360.0, step_deg) + offset_deg
    r = r_of_theta(np.deg2rad(theta))
    t = np.deg2rad(theta)
    return np.column_stack([center[0] + r * np.cos(t), center[1] + r * np.sin(t)])


def bump(theta_rad, at_deg, width_deg=5.0):
    """A smooth bump of height 1 centred on `at_deg`."""
    d = np.angle(np.exp(1j * (theta_rad - np.deg2rad(at_deg))))
    return np.exp(-0.5 * (d / np.deg2rad(width_deg)) ** 2)


def dented(radius, dents, center=(100.0, 100.0), width_deg=5.0):
    """Circle of `radius` pushed in by ``depth`` px at each ``(angle_deg, depth)``."""

    def r(t):
        out = np.full_like(t, float(radius))
        for at, depth in dents:
            out -= depth * bump(t, at, width_deg)
        return out

    return radial_contour(r, center)


def pixel_disk(radius=50, center=(100, 100), size=200):
    """The outer pixel contour of a rasterised disk (noisy like a camera's)."""
    mask = cv2.circle(np.zeros((size, size), np.uint8), center, radius, 255, -1)
    return mask_contour(mask)


def disk_image(colour_bgr=(30, 30, 220), size=(240, 320), center=(160, 120), radius=60, highlight=True):
    """A coloured disk on a light grey background, with a specular highlight."""
    h, w = size
    img = np.full((h, w, 3), 235, np.uint8)
    cv2.circle(img, center, radius, colour_bgr, -1)
    if highlight:
        cv2.ellipse(img, (center[0] - radius // 3, center[1] - radius // 3), (10, 6), 30, 0, 360, (255, 255, 255), -1)
    return img


def rotate(contour, center, angle_deg):
    """Rotate points by `angle_deg` in the project's convention (clockwise on screen)."""
    t = np.deg2rad(angle_deg)
    c, s = np.cos(t), np.sin(t)
    d = contour - center
    return np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]]) + center


def heptagon(center, seed=1, radius=50.0, n=7):
    """An irregular polygon inside the disk, graspable in several ways."""
    rng = np.random.default_rng(seed)
    t = np.deg2rad(np.arange(n) * 360.0 / n + 10.0)
    r = radius + rng.uniform(-4, 4, n)
    return [(float(center[0] + ri * np.cos(ti)), float(center[1] + ri * np.sin(ti))) for ri, ti in zip(r, t)]


def log_columns(path):
    """A run's ``log.csv`` as columns: name -> array (``phase`` as text, every other column as float)."""
    header = Path(path).read_text().splitlines()[0].split(",")
    rows = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=None, encoding=None)
    return {name: np.array([r[i] for r in rows], str if name == "phase" else float) for i, name in enumerate(header)}


def finger_columns(log, prefix, names=("F1", "F2", "F3")):
    """``(frames, fingers)`` of one per-finger quantity of :func:`log_columns` (``command_rad``, ...)."""
    return np.column_stack([log[f"{prefix}_{f}"] for f in names])
