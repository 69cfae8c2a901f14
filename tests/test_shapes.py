import numpy as np
import pytest

from common import SHAPES, disk_image
from shapegrasp import extract_object, select_grasp
from shapegrasp.contours import contour_area
from shapegrasp.errors import InvalidInput
from shapegrasp.shapes import make_target, names, parse_target, principal_pose
from shapegrasp.tasksetup import TaskSetup, load_setup, save_setup


def _object():
    """An ellipse turned by 17 deg: a clear principal axis."""
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    e = np.column_stack([90 * np.cos(t), 55 * np.sin(t)])
    a = np.deg2rad(17.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return e @ rot.T + (240.0, 180.0)


SPECS = {
    "circle": "circle:scale=0.8",
    "ellipse": "ellipse:aspect=0.5,scale=0.8",
    "rounded-rectangle": "rounded-rectangle:aspect=0.6,radius=0.3,scale=0.8",
    "superellipse": "superellipse:power=5,aspect=0.7,scale=0.8",
    "flower": "flower:lobes=6,depth=0.25,scale=0.8",
    "star": "star:lobes=5,depth=0.35,scale=0.8",
    "mask": f"mask:path={SHAPES / '3.png'},scale=0.8",
    "dent": "dent:at=0/120/240,depth=8",
}


def test_every_shape_has_a_spec_here():
    assert set(SPECS) == set(names())


@pytest.mark.parametrize("name", sorted(SPECS))
def test_area_centroid_and_setup_round_trip(name, tmp_path):
    obj = _object()
    target = make_target(SPECS[name], obj)
    c_obj, axis_obj = principal_pose(obj)
    c_t, axis_t = principal_pose(target)
    ratio = contour_area(target) / contour_area(obj)
    if name == "dent":
        assert 0.85 < ratio < 1.0  # the object's own contour, pushed in
    else:
        assert ratio == pytest.approx(0.8, rel=0.02)
        np.testing.assert_allclose(c_t, c_obj, atol=1.0)
    if name in ("ellipse", "rounded-rectangle", "superellipse"):  # elongated: along the object's axis
        assert np.rad2deg(abs((axis_t - axis_obj + np.pi / 2) % np.pi - np.pi / 2)) < 2.0
    setup = TaskSetup(point=(240.0, 180.0), desired=target, selection={"step_deg": 1.0})
    save_setup(setup, tmp_path / "s.json")
    back = load_setup(tmp_path / "s.json")
    np.testing.assert_allclose(back.desired, target)


def test_length_angle_and_offsets():
    obj = _object()
    t = make_target("ellipse:aspect=0.5,length=100,angle=90,dx=5,dy=-3", obj)
    c, axis = principal_pose(t)
    np.testing.assert_allclose(c, principal_pose(obj)[0] + (5, -3), atol=0.5)
    assert np.rad2deg(abs((axis - (np.deg2rad(17 + 90)) + np.pi / 2) % np.pi - np.pi / 2)) < 1.0
    extent = np.ptp((t - c) @ np.array([np.cos(axis), np.sin(axis)]))
    assert extent == pytest.approx(100, abs=1.0)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("hexagon", "not a valid target shape"),
        ("circle:scale", "not key=value"),
        ("circle:scale=big", "not a number"),
        ("circle:colour=3", "not a parameter of shape 'circle'"),
        ("ellipse:aspect=3", "aspect"),
        ("star:lobes=2.5", "integer"),
        ("circle:scale=0.5,length=40", "not both"),
        ("circle:scale=0.3,dx=200", "does not contain the centre"),
        ("mask:scale=0.5", "needs path"),
        ("dent:depth=3", "dent:at="),
        ("dent:at=30,depth=nan", "positive finite"),
        ("dent:at=30,depth=5,width=inf", "positive finite"),
    ],
)
def test_bad_specs(spec, message):
    with pytest.raises(InvalidInput, match=message):
        make_target(spec, _object())


@pytest.mark.parametrize("number", [1, 4, 7, 12, 17])
def test_shape_samples_as_targets(number):
    # OpenCV's MPEG-7-style silhouettes, fitted onto a red disk as the desired shape
    img = disk_image(size=(300, 400), center=(200, 150), radius=90, highlight=False)
    region = extract_object(img, (200, 150))
    target = make_target(f"mask:path={SHAPES / f'{number}.png'},scale=0.7", region.contour, region.centroid)
    assert contour_area(target) == pytest.approx(0.7 * contour_area(region.contour), rel=0.03)
    # every target inside the object somewhere gets a reachable grasp that reduces the error
    g = select_grasp(region.contour, target, center=region.centroid, px_per_mm=2.5)
    assert g.predicted_reduction > 0
    assert all(f.push_px > 0 for f in g.fingers if f.delta_r > 2.0)


@pytest.mark.parametrize("spec, message", [("hexagon", "not a valid target shape.*or a contour file"),
                                           ("hexagon.json", "contour file 'hexagon.json' does not exist"),
                                           ("no/such/file", "contour file 'no/such/file' does not exist")])
def test_a_bare_word_is_read_as_a_shape_a_path_as_a_file(spec, message):
    with pytest.raises(InvalidInput, match=message):
        parse_target(spec, _object(), None)
