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
