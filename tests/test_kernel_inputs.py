"""Inputs that once crashed, hung or read past an array in the compiled loops (numba checks no bounds): each
now gives the project's own error or a sane result. Found by a fuzzing pass over the public API."""

import warnings

import numpy as np
import pytest

from common import dented, pixel_disk
from shapegrasp import hands, polar, reach, select_grasp
from shapegrasp.contours import load_contour
from shapegrasp.errors import InvalidInput
from shapegrasp.selection import find_peaks, grasp_at

SQ = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
C = (100.0, 100.0)


@pytest.mark.parametrize("call", [
    lambda: polar.densify(SQ, 2.0**-62),  # the points' count once wrapped int64 to 0: a segfault
    lambda: polar.polar_profile(SQ, (0, 0), 1.0, densify_px=2.0**-62),  # the same sum: a 2^62-step loop
    lambda: polar.polar_profile(np.arange(10.0).reshape(-1, 1), (0, 0), 90.0),  # (N, 1): read past the end
    lambda: polar.densify(np.array([5.0]), 1.0),
    lambda: polar.polar_profiles([], (0, 0)),
    lambda: polar.polar_profile(SQ, (0, 0), 1.0, densify_px=float("nan")),
])
def test_polar_inputs_the_kernels_cannot_take_are_errors(call):
    with pytest.raises(InvalidInput):
        call()


def test_polar_takes_opencv_layout():
    p = polar.polar_profile(SQ[:, None, :] * 10 + 5, (10, 10), 1.0)
    assert np.allclose(p.r[:1], 5.0)


def test_ray_hits_checks_its_rays():
    with pytest.raises(InvalidInput):  # fewer directions than origins: once read past the directions
        reach.ray_hits(SQ * 10, np.full((5, 2), 5.0), np.array([[1.0, 0.0], [0.0, 1.0]]))
    with pytest.raises(InvalidInput):  # an empty polygon: once read an empty tangent array
        reach.ray_hits(np.zeros((0, 2)), [[5, 5]], [[1, 0]])
    d, _ = reach.ray_hits(SQ * 10, np.full((5, 2), 5.0), np.array([1.0, 0.0]))  # one direction for all
    assert np.allclose(d, 5.0)


def test_a_huge_scale_does_not_allocate_a_huge_bump():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in (1e7, 1e300):  # the bump's half-width is capped at the whole outline (once 2-205 GiB)
            try:
                select_grasp(pixel_disk(50), dented(50, [(20, 8), (140, 8), (260, 8)]), center=C, px_per_mm=k)
            except Exception as exc:  # noqa: BLE001 - the project's own errors only
                assert type(exc).__module__ == "shapegrasp.errors", exc


def test_find_grasps_checks_its_peaks():
    hand = hands.load("barrett")
    for bins, values, n in (([0, 120, 240], [1.0], 360), ([0, 120, 400], [1.0, 1.0, 1.0], 360),
                            ([240, 120, 0], [1.0, 1.0, 1.0], 360), ([0, 1, 2], [1.0, np.nan, 1.0], 360),
                            ([0, 1, 2], [1.0, 1.0, 1.0], 0)):
        with pytest.raises(InvalidInput):
            hand.find_grasps(bins, values, n, tolerance_deg=2.0, min_spread_deg=90.0)
    for tol in (1e30, "a", float("nan")):
        with pytest.raises(InvalidInput):
            hand.find_grasps([0, 120, 240], [1.0, 1.0, 1.0], 360, tolerance_deg=tol, min_spread_deg=90.0)


def test_selection_options_beyond_the_kernels_types_are_handled():
    disk, target = pixel_disk(50), dented(50, [(20, 8), (140, 8), (260, 8)])
    with pytest.raises(InvalidInput):
        select_grasp(disk, target, center=C, method="paper", tolerance_deg=1e30)
    g = select_grasp(disk, target, center=C, px_per_mm=1.5, max_grasps=10**30)  # once a numba TypingError
    assert len(g.ranked) >= 1
    with pytest.raises(InvalidInput):
        find_peaks(np.zeros((3, 3)))
    with pytest.raises(InvalidInput):
        grasp_at(disk, target, center=C, config={"yaw_deg": 0.0, "spread_deg": 30.0}, px_per_mm=1.5, settings="x")


def test_evaluate_config_checks_its_inputs():
    model = hands.load("barrett")
    disk, target = pixel_disk(50), dented(50, [(20, 8)])
    for args in ((disk, target, C, C, float("nan"), [0.0, 30.0]), (disk[:1], target, C, C, 1.5, [0.0, 30.0]),
                 (disk, target, C, C, 1.5, [0.0]), (disk, target, (np.nan, 1.0), C, 1.5, [0.0, 30.0])):
        with pytest.raises(InvalidInput):
            reach.evaluate_config(model, *args)


@pytest.mark.parametrize("text", ["[[1" + "0" * 5000 + ", 0], [0, 1], [1, 1]]", "[" * 100_000])
def test_contour_files_too_long_or_too_deep_are_errors(tmp_path, text):
    path = tmp_path / "target.json"
    path.write_text(text)
    with pytest.raises(InvalidInput):
        load_contour(path)
