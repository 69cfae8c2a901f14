import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common import radial_contour
from shapegrasp.errors import InvalidInput
from shapegrasp.polar import angle_grid, polar_profile


def test_circle_is_constant():
    c = radial_contour(lambda t: np.full_like(t, 40.0))
    p = polar_profile(c, (100, 100), 1.0)
    assert p.r.shape == (360,)
    np.testing.assert_allclose(p.r, 40.0, atol=1e-9)
    assert p.multi_crossing_fraction == 0.0


def test_angle_convention_is_clockwise_on_screen():
    # a bulge straight down in the image (+y) shows at 90 degrees
    c = radial_contour(lambda t: 40.0 + 10.0 * np.exp(-0.5 * ((t - np.pi / 2) / 0.1) ** 2))
    p = polar_profile(c, (100, 100), 1.0)
    assert p.theta_deg[np.argmax(p.r)] == 90.0


def test_ellipse_matches_analytic_radius():
    a, b = 60.0, 30.0
    t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    c = np.column_stack([100 + a * np.cos(t), 100 + b * np.sin(t)])
    p = polar_profile(c, (100, 100), 1.0)
    # each bin keeps its largest radius, over [theta - 0.5, theta + 0.5)
    th = np.deg2rad(p.theta_deg[:, None] + np.linspace(-0.5, 0.5, 21))
    expected = (a * b / np.hypot(b * np.cos(th), a * np.sin(th))).max(axis=1)
    np.testing.assert_allclose(p.r, expected, atol=0.05)


def test_sparse_polygon_is_densified_and_gaps_interpolated():
    square = np.array([[60.0, 60.0], [140.0, 60.0], [140.0, 140.0], [60.0, 140.0]])
    p = polar_profile(square, (100, 100), 0.1)
    th = np.deg2rad(p.theta_deg)
    expected = 40.0 / np.maximum(np.abs(np.cos(th)), np.abs(np.sin(th)))
    np.testing.assert_allclose(p.r, expected, atol=0.25)


def _arc(radius, start_deg, stop_deg):
    t = np.deg2rad(np.linspace(start_deg, stop_deg, 200))
    return np.column_stack([100 + radius * np.cos(t), 100 + radius * np.sin(t)])


def test_multi_crossing_fraction_of_a_hook():
    # Arcs at r = 50 (0..300), back at r = 40 (300..240), on at r = 30 (240..360):
    # rays between 240 and 300 degrees cross the contour three times.
    c = np.vstack([_arc(50, 0, 300), _arc(40, 300, 240), _arc(30, 240, 359.5)])
    p = polar_profile(c, (100, 100), 1.0)
    assert p.multi_crossing_fraction == pytest.approx(60 / 360, abs=3 / 360)  # +-1 ray at each vertex
    assert p.r[270] == pytest.approx(50, abs=0.1)  # the largest r is kept


@pytest.mark.parametrize("step", [0, -1, 0.7, 361, float("nan"), "x"])
def test_step_must_divide_360(step):
    with pytest.raises(InvalidInput, match="step_deg"):
        angle_grid(step)


def test_input_not_modified():
    c = radial_contour(lambda t: 40 + 5 * np.cos(3 * t))
    before = c.copy()
    polar_profile(c, (100, 100), 0.5)
    np.testing.assert_array_equal(c, before)


harmonics = st.lists(st.tuples(st.integers(1, 6), st.floats(-4, 4), st.floats(0, 6.28)), min_size=1, max_size=4)


@settings(max_examples=40, deadline=None)
@given(harmonics, st.sampled_from([0.5, 1.0, 2.0]))
def test_polar_round_trip(terms, step):
    def r(t):
        return 40.0 + sum(a * np.cos(k * t + ph) for k, a, ph in terms)

    p = polar_profile(radial_contour(r), (100, 100), step)
    exact = polar_profile(p.points(), (100, 100), step, densify_px=None)
    np.testing.assert_allclose(exact.r, p.r, atol=1e-9)
    dense = polar_profile(p.points(), (100, 100), step)
    np.testing.assert_allclose(dense.r, p.r, atol=np.abs(np.diff(p.r, append=p.r[0])).max() / 2 + 1e-9)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([1.0, 0.5, 2.0, 0.1]))
def test_bins_are_the_arctan2_bins(seed, step):
    """The profile's bins (the compiled kernel's atan2) are exactly those np.arctan2 gives."""
    rng = np.random.default_rng(seed)
    n = int(round(360 / step))
    t = np.sort(rng.uniform(0, 2 * np.pi, 500))
    t[::5] = np.deg2rad((np.arange(len(t[::5])) % n + 0.5) * step)  # points right at bin edges
    r = rng.uniform(20.0, 80.0, len(t))
    c = np.column_stack([100 + r * np.cos(t), 100 + r * np.sin(t)])
    d = c - 100.0
    k = np.floor(np.arctan2(d[:, 1], d[:, 0]) * (n / (2 * np.pi)) + 0.5).astype(int) % n
    expected = np.full(n, -1.0)
    np.maximum.at(expected, k, np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2))
    got = polar_profile(c, (100.0, 100.0), step, densify_px=0).r
    hit = expected >= 0
    np.testing.assert_array_equal(got[hit], expected[hit])


def test_profiles_of_non_finite_contours_do_not_crash():
    """The compiled binning does not check bounds: NaN or infinite vertices must still bin somewhere (the
    public callers reject them first; polar_profile itself must not crash)."""
    for bad in (np.nan, np.inf, -np.inf, 1e308):
        c = np.array([[0.0, 0.0], [10.0, 0.0], [bad, 10.0], [0.0, 10.0]])
        p = polar_profile(c, (5.0, 5.0), 1.0)
        assert p.r.shape == (360,)
