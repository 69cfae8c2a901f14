"""Designed selection cases the tests own: planted reachable grasps with pixel noise and jitter.

Each case is a smooth random object (a star-shaped blob, 25-38 mm in radius,
seen at 2.5-3.5 px/mm), rasterised to a pixel mask so its contour has the
camera's jaggies; a hidden Barrett configuration whose three fingers all
reach it on their real paths and whose pushes balance (see
:func:`planted_case`); and a target made by pushing the object's
smooth outline in at each hidden contact, along the finger's path, by
6-14 px (a Gaussian dent 5-8 mm wide), with sub-pixel jitter on the target's
points and the palm centre up to 1 mm off the centroid.
"""

from dataclasses import dataclass
from itertools import permutations

import cv2
import numpy as np

from shapegrasp import hands
from shapegrasp.contours import mask_contour
from shapegrasp.reach import evaluate_config, ray_hits


@dataclass(frozen=True)
class PlantedCase:
    initial: np.ndarray
    desired: np.ndarray
    center: tuple
    palm: tuple
    px_per_mm: float
    config: dict
    contacts: np.ndarray  # (3, 2) hidden contacts, image px
    depth_px: np.ndarray


def _blob(rng, n_modes=4):
    amp = rng.uniform(0.0, 0.12, n_modes) / np.arange(1, n_modes + 1) ** 0.5
    phase = rng.uniform(0, 2 * np.pi, n_modes)

    def r(t):
        return 1.0 + sum(a * np.cos((k + 2) * t + p) for k, (a, p) in enumerate(zip(amp, phase)))

    return r


MAX_IMBALANCE = 0.25  # of the total push (the reach model's measure): a target a hand could make


def planted_case(rng, max_tries=200, max_imbalance=MAX_IMBALANCE):
    """One :class:`PlantedCase` from a numpy Generator.

    The hidden grasp's pushes balance (net force and torque at most
    `max_imbalance` of the total; None: any): an unbalanced push slides or
    turns the object instead of denting it, so it makes no target a hand
    could shape.
    """
    model = hands.load("barrett")
    for _ in range(max_tries):
        k = rng.uniform(2.5, 3.5)
        radius_px = rng.uniform(25.0, 38.0) * k
        shape = _blob(rng)
        size = int(2 * radius_px * 1.4) + 40
        c0 = np.array([size / 2 + rng.uniform(-0.5, 0.5), size / 2 + rng.uniform(-0.5, 0.5)])
        t = np.linspace(0, 2 * np.pi, 1440, endpoint=False)
        smooth = c0 + radius_px * shape(t)[:, None] * np.column_stack([np.cos(t), np.sin(t)])
        mask = np.zeros((size, size), np.uint8)
        cv2.fillPoly(mask, [np.round(smooth * 16).astype(np.int32).reshape(-1, 1, 2)], 255, shift=4)
        initial = mask_contour(mask)
        m = cv2.moments(mask, binaryImage=True)
        center = (m["m10"] / m["m00"], m["m01"] / m["m00"])
        palm = tuple(np.add(center, rng.uniform(-1.0, 1.0, 2) * k))
        config = {"yaw_deg": float(rng.uniform(-180, 180)), "spread_deg": float(rng.uniform(0.0, 90.0))}
        rays = model.rays(np.array([[config["yaw_deg"], config["spread_deg"]]]), palm, k)
        anchor = rays.anchors[rays.anchor_id[0]]
        u = np.column_stack([np.cos(np.deg2rad(rays.direction_deg[0])), np.sin(np.deg2rad(rays.direction_deg[0]))])
        s, normal = ray_hits(smooth, anchor, u)
        lo, hi = rays.travel_px[0]
        if not np.all(np.isfinite(s)) or np.any(s > hi - 2 * k) or np.any(s < lo + 6 * k):
            continue
        if np.any(np.abs(np.einsum("ij,ij->i", normal, u)) < np.cos(np.deg2rad(50.0))):
            continue  # a planted contact the fingers would graze: not a fair case
        # where the fingers touch: beside their lines for the Barrett's rounded pads (the reach model's exact pass)
        ev, _ = evaluate_config(model, smooth, smooth, center, palm, k, [config["yaw_deg"], config["spread_deg"]])
        contacts = ev.contact()[0]
        depth = rng.uniform(6.0, 14.0, 3)
        width = rng.uniform(5.0, 8.0) * k
        desired = smooth.copy()
        for c, d, uf in zip(contacts, depth, u):
            g = np.exp(-0.5 * (np.hypot(*(desired - c).T) / (width / 2)) ** 2)
            desired -= d * g[:, None] * uf
        desired += rng.normal(0.0, 0.3, desired.shape)
        if max_imbalance is not None:
            ev, _ = evaluate_config(model, initial, desired, center, palm, k,
                                    [config["yaw_deg"], config["spread_deg"]])
            if not ev.imbalance[0] <= max_imbalance:
                continue
        return PlantedCase(initial, desired, center, palm, k, config, contacts, depth)
    raise RuntimeError("no planted case found")


def recovered(grasp, case, tolerance_mm=3.0):
    """Whether `grasp` touches every planted contact within `tolerance_mm`, one finger on each.

    Which finger takes which dent is free: three dents a Barrett can reach
    one way can often be reached with the fingers turned round (another
    yaw and spread), and the model may score that higher.
    """
    got = np.array([f.contact for f in grasp.fingers])
    worst = min(np.hypot(*(got[list(p)] - case.contacts).T).max() for p in permutations(range(len(got))))
    return bool(worst / case.px_per_mm <= tolerance_mm)
