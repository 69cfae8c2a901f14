"""The reach method: grasps in the hand's own configuration space."""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cases import planted_case, recovered
from common import dented, pixel_disk, rotate
from shapegrasp import hands, select_grasp
from shapegrasp.errors import InvalidInput, NoValidGrasp, ScaleUnknown
from shapegrasp.kinematics import bh8
from shapegrasp.polar import polar_profile
from shapegrasp.selection import ReachSettings, grasp_at

C = (100.0, 100.0)
K = 1.5  # px/mm: the 50 px disk is a 33 mm sponge


def _line_miss_px(grasp, palm, k):
    """Each contact's distance (px) from its finger's line as the kinematics give it (world -> image), less the
    pad's offset the grasp gives it (the Barrett's rounded pad touches beside its line)."""
    yaw = -np.deg2rad(grasp.config["yaw_deg"])
    phi = np.pi - np.deg2rad(grasp.config["spread_deg"])
    out = []
    for f in grasp.fingers:
        point, direction = bh8.finger_lines(yaw, phi)[f.name]
        p = np.array([palm[0] + 1e3 * k * point[0], palm[1] - 1e3 * k * point[1]])
        d = np.array([direction[0], -direction[1]])
        rel = np.asarray(f.contact) - p
        out.append(abs(rel[0] * d[1] - rel[1] * d[0]) - abs(f.offset_px or 0.0))
    return np.array(out)


@st.composite
def _objects(draw):
    radius = draw(st.floats(40.0, 55.0))
    dents = [(draw(st.floats(0, 360)), draw(st.floats(0.0, 14.0))) for _ in range(draw(st.integers(1, 4)))]
    shrink = draw(st.floats(0.85, 1.02))
    return radius, dents, shrink


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_objects())
def test_every_target_with_positive_d_gets_a_reachable_grasp(obj):
    radius, dents, shrink = obj
    initial = pixel_disk(int(radius))
    desired = rotate(dented(radius * shrink, dents), C, 0.0)
    d_theta = polar_profile(initial, C, 0.5).r - polar_profile(desired, C, 0.5).r
    # "positive D" where a finger can push: D over the pad's flat face (4 mm) above the pixel contour's own
    # half-pixel noise. A dent narrower than the face cannot be made alone: pushing it pushes its sides in past
    # the target too, and the model predicts (rightly) a worse error (e.g. a 1.25 px, 5 deg dent on a 40 px disk)
    face = max(1, int(round(np.rad2deg(2 * hands.load("barrett").pad.flat_half * K / radius) / 0.5)))
    on_face = np.convolve(np.concatenate([d_theta, d_theta[: face - 1]]), np.ones(face) / face, mode="valid")
    assume(on_face.max() > 1.0)
    d = select_grasp(initial, desired, center=C, px_per_mm=K)
    # reachable: each finger's real line, from the kinematics, passes within 1 px of its contact
    assert np.abs(_line_miss_px(d, C, K)).max() < 1.0
    assert d.predicted_reduction > 0
    lo, hi = np.multiply(bh8.TRAVEL, 1e3 * K)
    for f in d.fingers:
        (x1, y1), (x0, y0) = f.path  # open end, closed end (at lo from the anchor)
        assert np.hypot(x1 - x0, y1 - y0) == pytest.approx(hi - lo)
        u = np.array([x1 - x0, y1 - y0]) / (hi - lo)
        s = lo + np.dot(np.subtract(f.contact, (x0, y0)), u)  # the touch lies at most a pad's corner farther out
        assert lo - 1e-6 <= s <= hi + K * hands.load("barrett").pad.radius + 1e-6


def test_a_target_nowhere_inside_has_no_grasp_with_its_reason():
    with pytest.raises(NoValidGrasp) as info:
        select_grasp(pixel_disk(50), dented(60, []), center=C, px_per_mm=K)
    assert info.value.reason == "no_reduction"


def test_an_object_larger_than_the_open_hand_is_unreachable():
    # a 50 px disk at 0.5 px/mm is 100 mm wide: the open fingers (40 mm from their anchors) are inside it
    with pytest.raises(NoValidGrasp) as info:
        select_grasp(pixel_disk(50), dented(45, []), center=C, px_per_mm=0.5)
    assert info.value.reason == "unreachable"


@pytest.mark.parametrize("angle", [30.0, 90.0, 200.0])
def test_rotating_image_and_target_together_rotates_the_grasp(angle):
    initial = pixel_disk(50)
    desired = dented(50, [(20, 12), (140, 9), (250, 12)])
    g = select_grasp(initial, desired, center=C, px_per_mm=K)
    rot_i, rot_d = rotate(initial, C, angle), rotate(desired, C, angle)
    # the model turns with them: the grasp turned by `angle` scores the same on the turned input (a turned pixel
    # contour is not quite the same pixels)
    turned = grasp_at(rot_i, rot_d, center=C, px_per_mm=K,
                      config={"yaw_deg": g.config["yaw_deg"] + angle, "spread_deg": g.config["spread_deg"]})
    assert turned.predicted_reduction == pytest.approx(g.predicted_reduction, rel=0.02)
    assert turned.ranked[0].score == pytest.approx(g.ranked[0].score, rel=0.05)  # balance: a few px of pixels
    # and the search on the turned input finds a grasp nearly as good: the turned one, or one within 20% of it
    # (the coarse pass can land in another basin of a rough score: measured 0.84-1.0)
    h = select_grasp(rot_i, rot_d, center=C, px_per_mm=K)
    assert h.ranked[0].score >= 0.8 * turned.ranked[0].score
    turn = (h.config["yaw_deg"] - g.config["yaw_deg"] - angle + 180.0) % 360.0 - 180.0
    if h.ranked[0].score >= 0.99 * turned.ranked[0].score and abs(turn) <= 3.5:
        assert h.config["spread_deg"] == pytest.approx(g.config["spread_deg"], abs=4.5)


def test_planted_reachable_grasps_are_recovered():
    """On the designed cases the tests own (planted grasps, pixel noise, jitter), reach finds >= 95%."""
    rng = np.random.default_rng(2026)
    cases = [planted_case(rng) for _ in range(40)]
    found = [recovered(select_grasp(c.initial, c.desired, center=c.center, px_per_mm=c.px_per_mm,
                                    palm_center=c.palm), c) for c in cases]
    assert np.mean(found) >= 0.95, f"recovered {np.mean(found):.0%}"


def test_unbalanced_planted_grasps_are_mostly_recovered():
    """Planted grasps whatever their balance: the score prefers balanced pushes, so some give way to one that
    balances better (measured 90% on these 40, 96% on the benchmark's 100)."""
    rng = np.random.default_rng(2026)
    cases = [planted_case(rng, max_imbalance=None) for _ in range(40)]
    found = [recovered(select_grasp(c.initial, c.desired, center=c.center, px_per_mm=c.px_per_mm,
                                    palm_center=c.palm), c) for c in cases]
    assert np.mean(found) >= 0.85, f"recovered {np.mean(found):.0%}"


def test_grasp_at_a_given_configuration_and_its_errors():
    initial, desired = pixel_disk(50), dented(50, [(0, 10), (120, 10), (240, 10)])
    g = grasp_at(initial, desired, center=C, config={"yaw_deg": 0.0, "spread_deg": 30.0}, px_per_mm=K)
    assert g.method == "reach" and g.config == {"yaw_deg": 0.0, "spread_deg": 30.0}
    assert np.abs(_line_miss_px(g, C, K)).max() < 1.0
    with pytest.raises(InvalidInput, match="config must be a dict with keys yaw_deg, spread_deg"):
        grasp_at(initial, desired, center=C, config={"yaw": 0.0}, px_per_mm=K)
    with pytest.raises(InvalidInput, match="spread_deg must be a number in"):
        grasp_at(initial, desired, center=C, config={"yaw_deg": 0.0, "spread_deg": 400.0}, px_per_mm=K)
    with pytest.raises(NoValidGrasp) as info:  # 100 mm wide at 0.5 px/mm: the open fingers are inside
        grasp_at(initial, desired, center=C, config={"yaw_deg": 0.0, "spread_deg": 30.0}, px_per_mm=0.5)
    assert info.value.reason == "unreachable"


def test_without_a_scale_the_radial_model_is_used_and_said():
    initial, desired = pixel_disk(50), dented(50, [(0, 10), (120, 10), (240, 10)])
    with pytest.warns(ScaleUnknown, match="radial model"):
        g = select_grasp(initial, desired, center=C)
    # every path goes through the palm centre
    for f in g.fingers:
        (x1, y1), (x0, y0) = f.path
        assert (x0, y0) == pytest.approx(C)


def test_ranking_and_option_rebuild_the_same_grasps():
    initial, desired = pixel_disk(50), dented(50, [(20, 12), (140, 12), (260, 12)])
    g = select_grasp(initial, desired, center=C, px_per_mm=K)
    assert len(g.ranked) >= 2 and g.ranked[0].config == g.config
    scores = [o.score for o in g.ranked]
    assert scores == sorted(scores, reverse=True)
    second = g.option(1)
    assert second.config == g.ranked[1].config and second.ranked[0] == g.ranked[1]
    d = g.to_dict()["grasp"]
    for key in ("config", "predicted_reduction", "balance", "fingers", "commands", "theta_c_deg", "phi_deg"):
        assert key in d
    assert all({"path", "push_px", "push_mm", "contact", "target", "delta_r"} <= set(f) for f in d["fingers"])


def test_same_input_same_grasp():
    initial, desired = pixel_disk(50), dented(50, [(20, 12), (140, 12), (260, 12)])
    a = select_grasp(initial, desired, center=C, px_per_mm=K).to_dict()
    b = select_grasp(initial, desired, center=C, px_per_mm=K).to_dict()
    assert a == b


def test_bad_settings_are_clear_errors():
    with pytest.raises(InvalidInput, match=r"graze_deg must be a number in \(0, 90\) deg"):
        ReachSettings(graze_deg=95.0)
    with pytest.raises(InvalidInput, match=r"balance_weight must be a number in \[0, 1\)"):
        ReachSettings(balance_weight=1.0)
    with pytest.raises(InvalidInput, match="px_per_mm must be a positive number"):
        select_grasp(pixel_disk(50), dented(45, []), center=C, px_per_mm=-1.0)


def test_every_hand_in_the_registry_can_be_loaded_and_searched():
    initial, desired = pixel_disk(50), dented(50, [(0, 10), (180, 10)])
    for name in hands.names():
        model = hands.load(name)
        assert model.name == name and model.finger_names
        if model.config_names:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                g = select_grasp(initial, desired, center=C, hand=name, px_per_mm=K)
            assert g.hand == name and set(g.config) == set(model.config_names)


def _first_touch(contour, anchor, u, pad, step=0.05):
    """Where a stadium pad (px) moving in along ``-u`` from far out first has a point inside `contour`: brute force,
    on the pad's outline, independent of the selection's code."""
    import cv2

    left = np.array([-u[1], u[0]])
    t = np.linspace(-np.pi / 2, np.pi / 2, 181)
    corner = lambda side: (side * pad.flat_half + pad.radius * np.sin(t))[:, None] * left + (  # noqa: E731
        pad.radius - pad.radius * np.cos(t))[:, None] * u
    outline = np.vstack([corner(1)[t >= 0], corner(-1)[t <= 0]])  # the end's leading half, face at s = 0
    poly = np.asarray(contour, np.float32).reshape(-1, 1, 2)
    for s in np.arange(200.0, 0.0, -step):
        pts = np.asarray(anchor) + s * u + outline
        inside = [cv2.pointPolygonTest(poly, (float(x), float(y)), False) >= 0 for x, y in pts]
        if any(inside):
            return pts[inside].mean(axis=0)
    raise AssertionError("the pad never touched")


@pytest.mark.parametrize("spread", [10.0, 30.0, 60.0])
def test_a_rounded_pad_touches_beside_its_line_where_it_really_meets_the_object(spread):
    """The Barrett's fingertip ends in a capsule: met at an angle, it touches on a corner, beside its line."""
    k = 3.0  # px/mm: a 35 mm disk, as in the demo
    initial, desired = pixel_disk(105, center=(160, 160), size=320), dented(105, [(30, 12)], center=(160.0, 160.0))
    g = grasp_at(initial, desired, center=(160.0, 160.0), config={"yaw_deg": 30.0, "spread_deg": spread}, px_per_mm=k)
    pad = hands.load("barrett").pad.scaled(k)
    for f in g.fingers:
        (x1, y1), (x0, y0) = f.path
        u = np.array([x1 - x0, y1 - y0]) / np.hypot(x1 - x0, y1 - y0)
        if f.incidence_deg < 10.0:
            continue  # square-on, the flat face touches a whole pixel row at once: F3, checked below
        touch = _first_touch(initial, (x0, y0), u, pad)
        assert np.hypot(*(np.asarray(f.contact) - touch)) < 3.0, f.name  # within 3 px (1 mm)
        left = np.array([-u[1], u[0]])
        assert f.offset_px == pytest.approx(np.dot(touch - (x0, y0), left), abs=3.0)
    # F1 and F2 meet the disk obliquely: their touches are millimetres off their lines, towards the disk's middle
    assert min(abs(g.fingers[0].offset_px), abs(g.fingers[1].offset_px)) > 2.0 * k
    assert abs(g.fingers[2].offset_px) < 1.0  # F3 meets it square-on, on its line


def test_the_search_puts_the_pads_real_touches_on_the_dents():
    """Not the lines: the points the pads touch (brute force) land on the target's three dents."""
    k = 3.0
    c = (160.0, 160.0)
    initial, desired = pixel_disk(105, center=(160, 160), size=320), dented(105, [(30, 12), (150, 12), (270, 12)],
                                                                            center=c, width_deg=8.0)
    g = select_grasp(initial, desired, center=c, px_per_mm=k, palm_center=c)
    pad = hands.load("barrett").pad.scaled(k)
    angles = []
    for f in g.fingers:
        (x1, y1), (x0, y0) = f.path
        u = np.array([x1 - x0, y1 - y0]) / np.hypot(x1 - x0, y1 - y0)
        touch = _first_touch(initial, (x0, y0), u, pad, step=0.1)
        angles.append(np.rad2deg(np.arctan2(touch[1] - c[1], touch[0] - c[0])) % 360.0)
    miss = [min(abs((a - d + 180.0) % 360.0 - 180.0) for d in (30.0, 150.0, 270.0)) for a in angles]
    assert max(miss) < 3.0, angles


def test_a_hand_without_a_pad_touches_on_its_line():
    initial, desired = pixel_disk(50), dented(50, [(0, 10), (180, 10)])
    model = hands.load("parallel-jaw")
    assert model.pad is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = select_grasp(initial, desired, center=C, hand=model.name, px_per_mm=K)
    assert all(f.offset_px == 0.0 for f in g.fingers)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.booleans(), st.integers(2, 6))
def test_one_polygon_gives_one_grasp_whatever_its_direction_or_start(start, backwards, axes_ratio_tenths):
    # a drawn ellipse (a new user's case): both directions and different starts gave spreads of 38.5 or 44 deg
    t = np.linspace(0.0, 2.0 * np.pi, 240, endpoint=False)
    a, b, turn = 60.0, 60.0 * (1.0 - axes_ratio_tenths / 20.0), np.deg2rad(20.0)
    x, y = a * np.cos(t), b * np.sin(t)
    initial = np.column_stack([100 + x * np.cos(turn) - y * np.sin(turn), 100 + x * np.sin(turn) + y * np.cos(turn)])
    desired = dented(b - 2.0, [(30, 8), (150, 8), (270, 8)])
    ref = select_grasp(initial, desired, center=C, px_per_mm=K)
    other = np.roll(initial[::-1] if backwards else initial, start % len(initial), axis=0)
    got = select_grasp(other, np.roll(desired, start % len(desired), axis=0), center=C, px_per_mm=K)
    assert got.config == ref.config and got.predicted_reduction == ref.predicted_reduction
    assert ref.option(0).predicted_reduction == pytest.approx(ref.predicted_reduction, abs=1e-9)
