import json

import cv2
import numpy as np
import pytest

from shapegrasp.contours import as_contour, contains, load_contour, validate_contour
from shapegrasp.errors import InvalidInput

SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10]]


def test_as_contour_copies_and_accepts_opencv_layout():
    src = np.array(SQUARE, dtype=np.float64)
    out = as_contour(src)
    out[0, 0] = 99
    assert src[0, 0] == 0
    assert as_contour(np.array(SQUARE, np.int32).reshape(-1, 1, 2)).shape == (4, 2)


@pytest.mark.parametrize(
    "points, message",
    [
        ([[0, 0], [1, 1]], "at least 3 points"),
        ([[0, 0], [1, np.nan], [0, 1]], "non-finite"),
        ([[0, 0], [1, np.inf], [0, 1]], "non-finite"),
        ([[0, 0], [1, 1], [2, 2]], "zero area"),
        ([[0, 0], [0, 0], [0, 0]], "zero area"),
        ([[0, 0, 0], [1, 1, 1], [2, 2, 2]], "shape"),
        ("abc", "pairs of numbers"),
        ([["a", "b"], [1, 2], [3, 4]], "pairs of numbers"),
    ],
)
def test_as_contour_rejects(points, message):
    with pytest.raises(InvalidInput, match=message):
        as_contour(points)


def test_validate_requires_center_inside():
    assert validate_contour(SQUARE, (5, 5)).shape == (4, 2)
    with pytest.raises(InvalidInput, match="not inside the desired contour"):
        validate_contour(SQUARE, (15, 5), "desired contour")
    assert not contains(SQUARE, (10, 5))  # on the edge is not inside


def test_load_json_list_and_object(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps(SQUARE))
    (tmp_path / "b.json").write_text(json.dumps({"points": SQUARE}))
    np.testing.assert_array_equal(load_contour(tmp_path / "a.json"), SQUARE)
    np.testing.assert_array_equal(load_contour(str(tmp_path / "b.json")), SQUARE)


def test_load_mask_takes_largest_region(tmp_path):
    mask = np.zeros((100, 100), np.uint8)
    cv2.circle(mask, (60, 60), 20, 255, -1)
    cv2.circle(mask, (10, 10), 3, 255, -1)
    cv2.imwrite(str(tmp_path / "m.png"), mask)
    c = load_contour(tmp_path / "m.png")
    assert np.allclose(c.mean(axis=0), (60, 60), atol=1.0)


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("bad.json", "{not json", "not valid JSON"),
        ("obj.json", '{"pts": []}', "without a 'points' field"),
        ("few.json", "[[0, 0], [1, 1]]", "at least 3 points"),
        ("c.txt", "0 0", "unknown type"),
        ("m.png", b"not an image", "cannot be read"),
    ],
)
def test_load_rejects(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(InvalidInput, match=message):
        load_contour(path)


def test_load_missing_file_and_empty_mask(tmp_path):
    with pytest.raises(InvalidInput, match="does not exist"):
        load_contour(tmp_path / "nothing.json")
    cv2.imwrite(str(tmp_path / "empty.png"), np.zeros((10, 10), np.uint8))
    with pytest.raises(InvalidInput, match="no nonzero pixels"):
        load_contour(tmp_path / "empty.png")
