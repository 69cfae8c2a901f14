import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shapegrasp import hands
from shapegrasp.errors import InvalidInput
from shapegrasp.hands import HandModel
from shapegrasp.hands import barrett
from shapegrasp.hands.barrett import BarrettHand, algorithm1


def test_load_unknown_hand_names_the_choices():
    with pytest.raises(InvalidInput, match="'shadow' is not a valid hand, must be one of 'barrett'"):
        hands.load("shadow")


def test_register_refuses_duplicates():
    with pytest.raises(ValueError, match="already registered"):
        hands.register("barrett")(type("Other", (HandModel,), {}))


@pytest.mark.parametrize("name", hands.names())
def test_every_hand_finds_a_symmetric_grasp_or_says_it_has_no_paper_method(name):
    hand = hands.load(name)
    assert hand.name == name and len(hand.finger_names) >= 2
    peaks = np.array([0, 120, 240])
    if len(hand.finger_names) == 3:
        found = hand.find_grasps(peaks, np.ones(3), 360, tolerance_deg=2.0, min_spread_deg=90.0)
        assert found.count >= 1
        assert found.finger_bins.shape[1] == len(hand.finger_names)
        assert isinstance(hand.commands({k: v[0] for k, v in found.params.items()}), dict)
    else:
        with pytest.raises(InvalidInput, match="paper's method is defined for the Barrett hand"):
            hand.find_grasps(peaks, np.ones(3), 360, tolerance_deg=2.0, min_spread_deg=90.0, max_grasps=1)


def test_algorithm1_literal():
    assert algorithm1(0.0, 120.0, 240.0, 2.0) == (0.0, 120.0)
    assert algorithm1(100.0, 0.0, 200.0, 2.0) == (100.0, 100.0)  # phi_12 = phi_23
    assert algorithm1(0.0, 10.0, 200.0, 2.0) is None
    # The literal test accepts both others on one side; the hand cannot do that.
    assert algorithm1(0.0, 100.0, 101.0, 2.0) == (0.0, 100.0)
    assert BarrettHand().check([0.0, 100.0, 101.0], 2.0) == []


def test_check_agrees_with_algorithm1_on_reachable_triplets():
    hand = BarrettHand()
    rng = np.random.default_rng(0)
    agreed = 0
    for _ in range(2000):
        t = tuple(float(x) for x in rng.integers(0, 360, 3))
        lit = algorithm1(*t, 2.0)
        found = hand.check(t, 2.0)
        if len(found) == 1 and lit is not None and lit[0] == found[0][0]:
            agreed += 1
            assert abs(lit[1] - found[0][1]) < 2.0
        if lit is None:
            assert found == []
    assert agreed > 10


def test_commands():
    hand = BarrettHand()
    assert hand.commands({"theta_c_deg": 190.0, "phi_deg": 120.0}) == {"spread_deg": 60.0, "rotation_deg": -170.0}
    assert hand.commands({"theta_c_deg": 180.0, "phi_deg": 90.0})["rotation_deg"] == 180.0


@pytest.mark.parametrize("tol, spread", [(0.0, 90.0), (-1.0, 90.0), (float("nan"), 90.0), (2.0, 180.0), (2.0, -5.0)])
def test_bad_options(tol, spread):
    with pytest.raises(InvalidInput):
        BarrettHand().check([0, 120, 240], tol, spread)


angles = st.integers(0, 359).map(float)


@settings(max_examples=200, deadline=None)
@given(st.tuples(angles, angles, angles), st.permutations(range(3)), st.sampled_from([1.0, 2.0, 5.0]))
def test_check_is_symmetric(triplet, perm, tol):
    hand = BarrettHand()
    assert hand.check(triplet, tol) == hand.check([triplet[i] for i in perm], tol)


def _brute_force(hand, bins, values, n, tol, min_spread):
    step = 360.0 / n
    out = []
    for idx in itertools.combinations(range(len(bins)), 3):
        deg = [bins[i] * step for i in idx]
        for theta_c, phi in hand.check(deg, tol, min_spread):
            out.append((round(sum(values[i] for i in idx), 9), theta_c, phi))
    return sorted(out, key=lambda g: (-g[0], g[1]))


@settings(max_examples=150, deadline=None)
@given(
    st.sets(st.integers(0, 359), min_size=3, max_size=25),
    st.sampled_from([1.0, 2.0, 4.5]),
    st.sampled_from([0.0, 60.0, 90.0]),
    st.integers(0, 2**32 - 1),
)
def test_fast_search_matches_brute_force(bin_set, tol, min_spread, seed):
    hand = BarrettHand()
    bins = np.array(sorted(bin_set))
    values = np.random.default_rng(seed).uniform(0.1, 10.0, len(bins))
    expected = _brute_force(hand, bins, values, 360, tol, min_spread)
    found = hand.find_grasps(bins, values, 360, tolerance_deg=tol, min_spread_deg=min_spread, max_grasps=5)
    assert found.count == len(expected)
    got = np.round(found.total_delta_r, 9)
    np.testing.assert_allclose(got, [g[0] for g in expected[:5]], atol=1e-9)
    for row, phi, tc in zip(found.finger_bins, found.params["phi_deg"], found.params["theta_c_deg"]):
        f1, f2, f3 = row  # F2 on the + side (clockwise on the screen), F1 on the - side: Barrett's labels
        assert f3 == round(tc) and (f2 - f3) % 360 == round(phi) and (f3 - f1) % 360 == round(phi)
        assert phi >= min_spread


@settings(max_examples=100, deadline=None)
@given(
    st.sets(st.integers(0, 719), min_size=3, max_size=24),
    st.sampled_from([0.5, 2.0, 4.5]),
    st.sampled_from([0.0, 90.0]),
    st.integers(1, 30),
    st.integers(0, 2**32 - 1),
)
def test_few_peaks_path_gives_what_the_search_gives(bin_set, tol, min_spread, max_grasps, seed):
    bins = np.array(sorted(bin_set))
    values = np.random.default_rng(seed).choice([1.0, 2.5, 4.0], len(bins))  # ties: the order must match too
    few = BarrettHand().find_grasps(bins, values, 720, tolerance_deg=tol, min_spread_deg=min_spread,
                                    max_grasps=max_grasps)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(barrett, "SMALL_PEAKS", 0)
        found = BarrettHand().find_grasps(bins, values, 720, tolerance_deg=tol, min_spread_deg=min_spread,
                                          max_grasps=max_grasps)
    assert few.count == found.count
    for a, b in ((few.finger_bins, found.finger_bins), (few.peak_index, found.peak_index),
                 (few.total_delta_r, found.total_delta_r), (few.params["phi_deg"], found.params["phi_deg"]),
                 (few.params["theta_c_deg"], found.params["theta_c_deg"])):
        np.testing.assert_array_equal(a, b)


def test_fine_grid_tolerance_is_exclusive():
    hand = BarrettHand()
    n = 3600  # 0.1 deg bins; an F1 peak 2.0 deg off F2's mirror image is refused, 1.9 accepted
    f3, f2 = 0, 1000
    for off, ok in [(19, 1), (20, 0), (-19, 1), (-20, 0)]:
        bins = np.array(sorted([f3, f2, (n - 1000 - off) % n]))
        found = hand.find_grasps(bins, np.ones(3), n, tolerance_deg=2.0, min_spread_deg=90.0)
        assert found.count == ok


def test_config_distance_knows_when_a_hand_looks_the_same_turned():
    jaw, hand = hands.load("parallel-jaw"), hands.load("barrett")
    assert jaw.config_distance({"yaw_deg": 90.0}, {"yaw_deg": -90.0}) == 0.0  # pads A and B swapped
    assert jaw.config_distance({"yaw_deg": 0.0}, {"yaw_deg": 100.0}) == 80.0
    assert hand.config_distance({"yaw_deg": 90.0, "spread_deg": 0.0}, {"yaw_deg": -90.0, "spread_deg": 0.0}) == 180.0
    assert hand.config_distance({"yaw_deg": 175.0, "spread_deg": 10.0},
                                {"yaw_deg": -175.0, "spread_deg": 40.0}) == 30.0  # yaw round 360, spread not
