"""Make the bundled example: a yellow sponge seen from above, and a target.

Writes ``src/shapegrasp/data/sponge.png`` (640x480 BGR) and
``src/shapegrasp/data/sponge_target.json`` (the sponge's rounded rectangle
pinched at three places a Barrett hand can reach). Deterministic.
"""

import json
from pathlib import Path

import cv2
import numpy as np

OUT = Path(__file__).resolve().parents[1] / "src" / "shapegrasp" / "data"
CENTER = np.array([322.0, 236.0])


def rounded_rectangle(half_w, half_h, power=5.0, n=1440):
    """A superellipse ``|x/a|^p + |y/b|^p = 1``: a rectangle with round corners."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    x = half_w * np.sign(c) * np.abs(c) ** (2 / power)
    y = half_h * np.sign(s) * np.abs(s) ** (2 / power)
    return np.column_stack([x, y])


def main(rng=0):
    rng = np.random.default_rng(rng)
    img = np.full((480, 640, 3), (60, 55, 50), np.uint8)
    img = cv2.add(img, rng.integers(0, 12, img.shape, dtype=np.uint8))
    cv2.circle(img, tuple(CENTER.astype(int)), 150, (90, 90, 95), -1)  # the palm
    sponge = (rounded_rectangle(110, 80) + CENTER).astype(np.int32)
    cv2.fillPoly(img, [sponge], (40, 200, 235))
    pores = rng.integers(0, 2, img.shape[:2]).astype(bool) & (rng.random(img.shape[:2]) < 0.08)
    inside = np.zeros(img.shape[:2], np.uint8)
    cv2.fillPoly(inside, [sponge], 1)
    img[pores & (inside > 0)] = (30, 170, 205)
    img = cv2.GaussianBlur(img, (3, 3), 0)
    OUT.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(OUT / "sponge.png"), img)

    # Target: the sponge outline pinched by 18 px at 0, 130 and 230 degrees.
    pts = rounded_rectangle(110, 80)
    ang = np.arctan2(pts[:, 1], pts[:, 0])
    r = np.hypot(pts[:, 0], pts[:, 1])
    for at in np.deg2rad([0.0, 130.0, 230.0]):
        d = np.angle(np.exp(1j * (ang - at)))
        r = r - 18.0 * np.exp(-0.5 * (d / np.deg2rad(9.0)) ** 2)
    target = np.column_stack([r * np.cos(ang), r * np.sin(ang)]) + CENTER
    (OUT / "sponge_target.json").write_text(json.dumps({"points": np.round(target, 2).tolist()}))
    print(f"wrote {OUT / 'sponge.png'} and {OUT / 'sponge_target.json'}")


if __name__ == "__main__":
    main()
