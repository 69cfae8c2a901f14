"""SetupSession on generated cases: random objects, targets and actions, with invariants checked after each."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from common import disk_image
from shapegrasp.contours import contains
from shapegrasp.errors import ScaleUnknown
from shapegrasp.selection import select_grasp
from shapegrasp.setup_session import LIBRARY, SetupSession
from shapegrasp.tasksetup import chosen_grasp, load_setup

ACTIONS = ("move", "rotate", "scale", "browse", "tolerance", "selection", "shape", "undo")


def _case(rng):
    h, w = 240, 320
    center = (int(rng.integers(110, 210)), int(rng.integers(90, 150)))
    radius = int(rng.integers(40, 80))
    colour = tuple(int(c) for c in rng.integers(0, 256, 3))
    colour = (colour[0] // 4, colour[1] // 4, 150 + colour[2] // 3)  # saturated enough to stand out from the grey
    return disk_image(colour_bgr=colour, size=(h, w), center=center, radius=radius), center


def _check(s):
    """What the window shows is derived from the state, and is consistent."""
    if s.region is not None and s.desired is not None:
        assert (s.grasp is None) == (s.problem is not None)
    if s.grasp is not None:
        assert contains(s.desired, s.region.centroid)
        assert 0 <= s.rank < s.n_ranked
        assert s.grasp.theta_c_deg == s.best.ranked[s.rank].theta_c_deg
    if s.shape is not None and s.desired is not None:
        assert contains(s.desired, s.region.centroid)  # a refused step never leaves the centre out


@pytest.mark.slow
@pytest.mark.parametrize("method,n_cases", [("paper", 30), ("reach", 5)])  # reach: ~0.1 s a selection
def test_generated_sessions_keep_their_invariants_and_save_what_they_show(tmp_path, method, n_cases):
    rng = np.random.default_rng(2026)
    n_actions, graspable, round_trips, refused = 12, 0, 0, 0
    for case in range(n_cases):
        image, center = _case(rng)
        s = SetupSession(image, selection={"method": method})
        assert s.click_object(center[0] + 0.5, center[1] + 0.5)
        s.choose_shape(LIBRARY[int(rng.integers(len(LIBRARY)))])
        _check(s)
        for _ in range(n_actions):
            before = s.snapshot()
            action = ACTIONS[int(rng.integers(len(ACTIONS)))]
            if action == "move":
                args = tuple(rng.normal(0, 15, 2).round(1))
                act = lambda a=args: s.move(*a)  # noqa: E731
            elif action == "rotate":
                act = lambda a=float(rng.integers(-30, 31)): s.rotate(a)  # noqa: E731
            elif action == "scale":
                act = lambda a=float(rng.uniform(0.7, 1.4)): s.scale_by(a)  # noqa: E731
            elif action == "browse":
                act = lambda a=int(rng.choice([-1, 1])): s.browse(a)  # noqa: E731
            elif action == "tolerance":
                act = lambda a=int(rng.integers(0, 40)): s.set_tolerance(hue_tol=a)  # noqa: E731
            elif action == "selection":
                act = lambda a=float(rng.choice([1.0, 2.0, 4.0])), b=float(rng.choice([60.0, 90.0])): (  # noqa: E731
                    s.set_selection(tolerance_deg=a, min_spread_deg=b))
            elif action == "shape":
                act = lambda a=LIBRARY[int(rng.integers(len(LIBRARY)))]: s.choose_shape(a)  # noqa: E731
            else:
                act = s.undo
            done = act()
            if action in ("move", "rotate", "scale") and not done and "not moved" in s.message:
                refused += 1
                assert s.snapshot() == before  # refused: nothing changed, nothing to undo
            _check(s)
            if done and action != "undo":
                after, shown = s.snapshot(), s.message
                s.undo()
                assert s.snapshot() == before  # one undo restores the state before the action
                assert act() and s.snapshot() == after and s.message == shown  # and doing it again is the same
        if s.grasp is None:
            continue
        graspable += 1
        path = s.save(tmp_path / f"s{case}.json")
        setup = load_setup(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ScaleUnknown)  # reach without px_per_mm: the radial model
            best = select_grasp(s.region.contour, setup.desired, center=s.region.centroid, **setup.selection)
            again = chosen_grasp(setup, best)
        if (again.theta_c_deg, again.phi_deg) == (s.grasp.theta_c_deg, s.grasp.phi_deg):
            round_trips += 1
    print(f"{method}: {graspable}/{n_cases} graspable, {round_trips}/{graspable} saved grasps found again, "
          f"{refused} refused pose steps")
    assert graspable >= n_cases // 3 and round_trips == graspable


def test_a_segmentation_warning_other_than_the_border_is_shown(monkeypatch):
    import shapegrasp.setup_session as ss

    real = ss.extract_object

    def warns(*args, **kwargs):
        warnings.warn("the colour is close to the background's", UserWarning, stacklevel=2)
        return real(*args, **kwargs)

    monkeypatch.setattr(ss, "extract_object", warns)
    s = SetupSession(disk_image())
    s.click_object(160, 150)
    assert s.leak is None and "segmentation: the colour is close to the background's" in s.message


@pytest.mark.parametrize("kwargs,message", [({"image": np.zeros((4, 4), np.uint8)}, "image must be"),
                                            ({"selection": {"method": "magic"}}, "'magic' is not a valid method")])
def test_bad_session_input_is_a_clear_error(kwargs, message):
    from shapegrasp.errors import InvalidInput

    args = {"image": disk_image(), **kwargs}
    with pytest.raises(InvalidInput, match=message):
        SetupSession(args.pop("image"), **args)


@pytest.mark.parametrize("call,message", [
    (lambda s: s.set_tolerance(hue_tol=200), "hue_tol must be a number in"),
    (lambda s: s.set_tolerance(colour=3), "'colour' is not a tolerance"),
    (lambda s: s.set_selection(method="magic"), "not a valid method"),
    (lambda s: s.set_selection(px_per_mm=-1.0), "px_per_mm must be a positive"),
    (lambda s: s.set_selection(tolerance_deg=50.0), "tolerance_deg must be a number in"),
    (lambda s: s.set_pose(scale=float("nan")), "scale must be a number"),
    (lambda s: s.choose_shape("blob"), "'blob' is not a library shape"),
])
def test_bad_actions_are_clear_errors_and_change_nothing(call, message):
    from shapegrasp.errors import InvalidInput

    s = SetupSession(disk_image(), selection={"method": "paper"})
    s.click_object(160, 150)
    s.choose_shape("circle")
    before = s.snapshot()
    with pytest.raises(InvalidInput, match=message):
        call(s)
    assert s.snapshot() == before


PHOTOS = Path(__file__).parent / "data" / "opencv"


def test_on_the_bundled_photos_the_leak_warning_is_quiet_on_objects_and_speaks_on_the_background():
    """Clicks on the labelled objects (data/opencv/masks) and on the photos' corners (the background)."""
    import json

    from shapegrasp.segmentation import read_image

    entries = json.loads((PHOTOS / "masks" / "index.json").read_text())
    quiet, spoke, corners = 0, 0, 0
    for e in entries:
        s = SetupSession(read_image(PHOTOS / "photos" / e["photo"]))
        assert s.click_object(*e["click"])
        quiet += s.region is not None and s.leak is None
    for name in sorted({e["photo"] for e in entries}):
        image = read_image(PHOTOS / "photos" / name)
        h, w = image.shape[:2]
        for x, y in ((3, 3), (w - 4, 3), (3, h - 4), (w - 4, h - 4)):
            s = SetupSession(image)
            s.click_object(x, y)
            corners += 1
            spoke += s.region is None or s.leak is not None  # refused by the segmentation, or warned
            assert s.message  # and said either way
    print(f"objects without a leak warning: {quiet}/{len(entries)}; background clicks refused or warned: "
          f"{spoke}/{corners}")
    # 2026-12 with the adaptive segmentation: 9/13 and 12/12. The 4 warned objects: smarties_green2 touches
    # the border (rightly warned), smarties_orange2 and the orange are reported touching it by the
    # segmentation, and the apple really covers 60% of its frame (the area rule's false alarm, worded so).
    assert quiet >= 9 and spoke == corners
