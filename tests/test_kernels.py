"""The compiled loops' own approximations (shapegrasp.kernels)."""

import numpy as np

from shapegrasp import kernels


def test_polynomial_phase_is_atan2_within_2e5_deg():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, 20000)) * rng.uniform(1e-3, 1e3, (2, 20000))
    x[:8] = [1, 0, -1, 0, 1, -1, -1, 1]
    y[:8] = [0, 1, 0, -1, 1, 1, -1, -1]
    got = np.array([kernels.phase_deg(a, b) for a, b in zip(x, y)])
    ref = np.rad2deg(np.arctan2(y, x)) % 360.0
    assert np.all((got >= 0.0) & (got < 360.0))
    assert np.abs((got - ref + 180.0) % 360.0 - 180.0).max() < 2e-5


def test_find_peaks_on_short_signals():
    for d in ([], [1.0], [1.0, 2.0], [0.0, 3.0, 0.0, 1.0, 0.0, 5.0, 0.0, 2.0, 0.0]):
        out = kernels.find_peaks(np.asarray(d, float))
        assert out.dtype == np.int64
    assert kernels.find_peaks(np.array([0, 3, 0, 1, 0, 5, 0, 2, 0], float)).tolist() == [1, 5]


def test_point_in_polygon_answers_as_opencv_does_on_edges_vertices_and_crossings():
    import cv2

    rng = np.random.default_rng(1)
    for _ in range(1000):
        poly = rng.integers(0, 20, (int(rng.integers(3, 12)), 2)).astype(float)  # self-crossing ones too
        for x, y in rng.integers(-1, 21, (10, 2)).astype(float):  # on the grid: many on edges and vertices
            want = int(cv2.pointPolygonTest(poly.astype(np.float32).reshape(-1, 1, 2), (x, y), False))
            assert kernels.point_in_polygon(poly, x, y) == want, (poly.tolist(), x, y)


def test_contour_check_reads_range_area_and_centre_in_one_pass():
    square = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    assert kernels.contour_check(square, 2.0, 2.0) == (4.0, 16.0, 1)
    assert kernels.contour_check(square, 4.0, 2.0)[2] == 0 and kernels.contour_check(square, 5.0, 2.0)[2] == -1
    bad = square.copy()
    bad[2, 1] = np.inf
    top, area, _ = kernels.contour_check(bad, 2.0, 2.0)
    assert np.isnan(top) and np.isnan(area)
