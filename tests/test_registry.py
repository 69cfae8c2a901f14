"""One test over every entry of every registry: hands, soft objects, target shapes, camera sources, drivers."""

import cv2
import numpy as np
import pytest

from common import SHAPES, dented, pixel_disk
from shapegrasp import cameras, drivers, hands, select_grasp, shapes, soft_objects
from shapegrasp.contours import contains, contour_area
from shapegrasp.errors import ShapeGraspError

C = (100.0, 100.0)


@pytest.mark.parametrize("name", hands.names())
def test_every_hand_loads_and_selects_a_grasp(name):
    model = hands.load(name)
    assert model.name == name and len(model.finger_names) >= 2
    g = select_grasp(pixel_disk(50), dented(50, [(0, 10), (120, 10), (180, 10), (240, 10)]), center=C, hand=name,
                     px_per_mm=1.5)
    assert g.hand == name and len(g.fingers) == len(model.finger_names) and g.predicted_reduction > 0
    assert set(g.config) == set(model.config_names)


@pytest.mark.parametrize("name", soft_objects.names())
def test_every_soft_object_has_a_valid_outline_and_material(name):
    obj = soft_objects.load(name)
    assert obj.name == name and contour_area(np.asarray(obj.outline)) > 0
    assert obj.young > 0 and 0 < obj.poisson < 0.5 and obj.thickness > 0


SPEC_PARAMS = {"dent": "at=0/120/240,depth=8", "mask": f"path={SHAPES / '1.png'},scale=0.7"}


@pytest.mark.parametrize("name", shapes.names())
def test_every_target_shape_fits_on_the_object(name):
    obj = pixel_disk(50)
    spec = f"{name}:{SPEC_PARAMS[name]}" if name in SPEC_PARAMS else name
    target = shapes.parse_target(spec, obj, C)
    assert target.shape[1] == 2 and contains(target, C)
    assert 0.3 * contour_area(obj) < contour_area(target) < 1.2 * contour_area(obj)


@pytest.mark.parametrize("name", cameras.names())
def test_every_camera_source_opens_or_says_why(name, tmp_path):
    img = np.full((48, 64, 3), 200, np.uint8)
    cv2.imwrite(str(tmp_path / "a.png"), img)
    target = {"file": str(tmp_path / "a.png"), "folder": str(tmp_path)}.get(name, str(tmp_path / "missing"))
    try:
        with cameras.open_camera(f"{name}:{target}") as cam:
            t, frame = cam.read()
        assert frame.shape == (48, 64, 3)
    except ShapeGraspError as exc:  # a missing device, recording or package: one clear line
        assert name not in ("file", "folder"), exc
        assert "\n" not in str(exc) and len(str(exc)) > 10


@pytest.mark.parametrize("name", drivers.names())
def test_every_driver_refuses_a_missing_port_clearly(name):
    with pytest.raises(ShapeGraspError) as info:
        drivers.open_hand(f"{name}:/dev/no-such-port")
    assert "\n" not in str(info.value)
