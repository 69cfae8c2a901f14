"""Fuzz the public boundary: any input gives a result or a project error, never another exception.

Random, degenerate, NaN/inf, huge and mis-shaped inputs go to ``select_grasp``,
``extract_object``, ``track_object``, ``load_contour`` and ``shapegrasp select``.
"""

import contextlib
import io
import json
import os
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common import disk_image
from shapegrasp import extract_object, select_grasp
from shapegrasp.cli import main
from shapegrasp.contours import load_contour
from shapegrasp.errors import RegionTouchesBorder, ScaleUnknown, ShapeGraspError, TrackingClipped
from shapegrasp.segmentation import track_object

# SHAPEGRASP_FUZZ_EXAMPLES=3000 for a longer campaign than the suite's
FUZZ = settings(max_examples=int(os.environ.get("SHAPEGRASP_FUZZ_EXAMPLES", 120)), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

special = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e5, -1e5, 1e5 + 1, 1e9, -1e9, 1e300, float("nan"),
                           float("inf"), float("-inf")])
coordinate = st.one_of(st.floats(-300, 300), st.floats(allow_nan=True, allow_infinity=True), special,
                       st.integers(-10**6, 10**6))
point = st.lists(coordinate, min_size=2, max_size=2)
polygon = st.lists(point, min_size=0, max_size=40)


def star(rng_seed, n, radius, center=(100.0, 100.0), jitter=0.5):
    """A random star-shaped polygon around `center` (mostly valid inputs, so selection runs deep)."""
    rng = np.random.default_rng(rng_seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = radius * (1.0 + jitter * rng.uniform(-1, 1, n))
    return np.column_stack([center[0] + r * np.cos(t), center[1] + r * np.sin(t)])


contour_like = st.one_of(
    polygon,
    st.builds(star, st.integers(0, 10**6), st.integers(3, 800), st.floats(0.5, 200.0)),
    st.builds(lambda seed, n, r: star(seed, n, r, jitter=0.0), st.integers(0, 10**6), st.integers(3, 400),
              st.sampled_from([1e-6, 1e4, 9.9e4, 1e5, 1e7, 1e12])),
    st.sampled_from([[], [[]], [[1, 2, 3]], [[0, 0], [1, 1]], "abc", None, 5, {"points": 1}, [[0, 0], [1, 0], [0]],
                     [["a", "b"], [1, 0], [0, 1]], [[0, 0], [1e9, 0], [0, 1e9]], [[True, False]] * 3,
                     np.zeros((3, 1, 2)), np.zeros((4, 3)), np.array([[0, 0], [4, 0], [0, 3]], dtype=np.int8)]),
)


def _project_error_or_result(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionTouchesBorder)
        warnings.simplefilter("ignore", ScaleUnknown)  # documented: no px_per_mm, the paper's radial model
        warnings.simplefilter("ignore", TrackingClipped)  # documented: a jump past track_object's motion limit
        try:
            return fn(*args, **kwargs)
        except ShapeGraspError:
            return None


@FUZZ
@given(initial=contour_like, desired=contour_like, center=st.one_of(point, st.just((100.0, 100.0))),
       step=st.sampled_from([1.0, 0.5, 5.0, 0.0, -1.0, 7.0, float("nan"), "1"]),
       tolerance=st.sampled_from([2.0, 0.0, 45.0, -1.0, float("inf")]),
       spread=st.sampled_from([90.0, 0.0, 180.0, -5.0]))
def test_select_grasp_never_crashes(initial, desired, center, step, tolerance, spread):
    _project_error_or_result(select_grasp, initial, desired, center=center, step_deg=step, tolerance_deg=tolerance,
                             min_spread_deg=spread)


@FUZZ
@given(contour=contour_like)
def test_load_contour_arrays_never_crash(contour):
    _project_error_or_result(load_contour, contour)


json_value = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False), st.integers(-10**30, 10**30), st.text(max_size=5)),
    lambda inner: st.one_of(st.lists(inner, max_size=6), st.dictionaries(st.sampled_from(["points", "x"]), inner,
                                                                        max_size=2)),
    max_leaves=30,
)


@FUZZ
@given(payload=st.one_of(json_value.map(json.dumps), st.text(max_size=50), st.binary(max_size=60)),
       suffix=st.sampled_from([".json", ".png", ".jpg", ".txt", ""]))
def test_load_contour_files_never_crash(payload, suffix):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"c{suffix}"
        if isinstance(payload, bytes):
            path.write_bytes(payload)
        else:
            path.write_text(payload)
        _project_error_or_result(load_contour, path)
        _project_error_or_result(load_contour, str(path))


image_like = st.one_of(
    st.builds(lambda s, h, w, c: np.random.default_rng(s).integers(0, 256, (h, w, c), dtype=np.uint8),
              st.integers(0, 999), st.integers(1, 40), st.integers(1, 40), st.sampled_from([3, 3, 1, 4])),
    st.builds(lambda v, h, w: np.full((h, w, 3), v, np.uint8), st.integers(0, 255), st.integers(1, 30),
              st.integers(1, 30)),
    st.builds(lambda r, x, y: disk_image(radius=r, center=(x, y)), st.integers(1, 200), st.integers(-50, 400),
              st.integers(-50, 300)),
    st.sampled_from([np.zeros((0, 5, 3), np.uint8), np.zeros((5, 5, 3), np.float64), np.zeros((5, 5), np.uint8),
                     None, [[1, 2, 3]], "image"]),
)
options = st.fixed_dictionaries({}, optional={
    "hue_tol": st.one_of(st.integers(-5, 200), st.none(), st.floats()),
    "sat_tol": st.integers(-5, 300),
    "close_px": st.one_of(st.integers(-2, 25), st.floats()),
    "smooth_px": st.integers(-1, 12),
    "l_weight": st.one_of(st.floats(allow_nan=True), st.integers(-2, 5)),
    "neighbourhood": st.one_of(st.integers(-3, 120), st.just(True)),
    "min_area": st.one_of(st.floats(allow_nan=True), st.integers(-5, 10**6)),
    "max_fill": st.one_of(st.floats(allow_nan=True), st.just(0.0)),
    "refine": st.one_of(st.booleans(), st.just("yes")),
    "shading": st.one_of(st.booleans(), st.just(1)),
    "star": st.one_of(st.booleans(), st.just("yes")),
    "color_order": st.sampled_from(["bgr", "rgb", "hsv", None]),
    "roi": st.one_of(st.lists(coordinate, min_size=0, max_size=5), st.just(None)),
})


@FUZZ
@given(image=image_like, point=st.one_of(point, st.lists(coordinate, max_size=3), st.just("x")), opts=options)
def test_extract_object_never_crashes(image, point, opts):
    region = _project_error_or_result(extract_object, image, point, **opts)
    if region is not None:
        assert region.mask.shape == image.shape[:2] and region.area >= 0


@FUZZ
@given(dx=st.integers(-80, 80), dy=st.integers(-80, 80), colour=st.integers(0, 255), opts=options,
       size=st.sampled_from([(240, 320), (100, 100), (241, 321)]))
def test_track_object_never_crashes(dx, dy, colour, opts, size):
    first = extract_object(disk_image(), (160, 150))
    frame = disk_image(colour_bgr=(colour, 30, 220), center=(160 + dx, 120 + dy), size=size)
    opts.pop("roi", None)
    _project_error_or_result(track_object, frame, first, **opts)


@pytest.fixture(scope="module")
def photo(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "disk.png"
    cv2.imwrite(str(path), disk_image())
    return path


@settings(FUZZ, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(target=st.one_of(contour_like.map(lambda c: json.dumps(np.asarray(c).tolist() if isinstance(c, np.ndarray)
                                                               else c, allow_nan=True)),
                        st.sampled_from(["dent:at=0/120/240,depth=8", "dent:at=1e9,depth=8", "scale:1e300",
                                         "dent:depth=nan", "circle:r=-1", "", "mask:path=/nonexistent.png"])),
       px=st.one_of(st.integers(-10, 400).map(str), st.sampled_from(["nan", "1e309", "a", "1,2,3", ""])),
       extra=st.sampled_from([[], ["--tolerance-deg", "1e9"], ["--step-deg", "0"], ["--roi", "0,0,10,10"],
                              ["--hue-tol", "-1"], ["--json"]]))
def test_cli_select_never_shows_a_traceback(photo, target, px, extra):
    with tempfile.TemporaryDirectory() as tmp:
        target_path = Path(tmp) / "t.json"
        target_path.write_text(target)
        arg = str(target_path) if target.startswith(("[", "{", "n", "\"", "t", "f")) or not target else target
        argv = ["select", str(photo), "--point", f"{px},150", "--target", arg, *extra]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's own usage error
                code = exc.code
        assert code in (0, 1, 2, 3, 4), (argv, err.getvalue())
        assert "Traceback" not in err.getvalue()
