"""Speed of segmentation: a whole frame, and tracking in a window (issue 12). Prints figures.

For each frame size, one flat-coloured object of radius 0.15 * height with
sensor noise: the adaptive Lab rule on the whole frame, the plain HSV
tolerance rule on the whole frame (the earlier method, as the baseline),
and ``track_object`` from the previous frame's region, all in this run.
Then the same with ``star=True`` (the star-shaped edge outline, which is
not the default): whole frame and tracked.

Run: .venv/bin/python benchmarks/bench_segmentation.py
"""

import warnings

import cv2
import numpy as np

from shapegrasp.segmentation import extract_object, track_object
from timing import median_ms




def frame(w, h, shift=0, rng=0):
    img = np.full((h, w, 3), 200, np.uint8)
    cv2.circle(img, (w // 2 + shift, h // 2), int(0.15 * h), (40, 60, 200), -1)
    return cv2.add(img, np.random.default_rng(rng).integers(0, 8, img.shape, dtype=np.uint8))


def main():
    warnings.simplefilter("ignore")
    print(f"{'frame':>10} {'object px':>10} {'whole, Lab':>11} {'whole, HSV':>11} {'tracked':>9}")
    for w, h in ((640, 480), (1920, 1080), (3840, 2160)):
        repeat = 200 if w < 1000 else 40
        first, second = frame(w, h), frame(w, h, shift=h // 100, rng=1)
        click = (w // 2, h // 2)
        region = extract_object(first, click)
        lab = median_ms(lambda: extract_object(second, click), repeat)
        hsv = median_ms(lambda: extract_object(second, click, hue_tol=10), repeat)
        tracked = median_ms(lambda: track_object(second, region), repeat * 2)
        print(f"{w:>5}x{h:<4} {region.area:>10.0f} {lab:>8.2f} ms {hsv:>8.2f} ms {tracked:>6.2f} ms")
    print(f"\nstar=True\n{'frame':>10} {'object px':>10} {'whole':>11} {'tracked':>9}")
    for w, h in ((640, 480), (1920, 1080), (3840, 2160)):
        repeat = 20 if w < 1000 else 5
        first, second = frame(w, h), frame(w, h, shift=h // 100, rng=1)
        click = (w // 2, h // 2)
        region = extract_object(first, click, star=True)
        whole = median_ms(lambda: extract_object(second, click, star=True), repeat)
        tracked = median_ms(lambda: track_object(second, region, star=True), repeat)
        print(f"{w:>5}x{h:<4} {region.area:>10.0f} {whole:>8.2f} ms {tracked:>6.2f} ms")


if __name__ == "__main__":
    main()
