import cv2
import numpy as np
import pytest

from common import PHOTOS, disk_image
from shapegrasp import extract_object, read_image
from shapegrasp.errors import InvalidInput, RegionTouchesBorder, SegmentationError


def test_disk_with_highlight_is_filled():
    img = disk_image()
    r = extract_object(img, (160, 150))
    assert r.area == pytest.approx(np.pi * 60**2, rel=0.02)
    assert r.centroid == pytest.approx((160, 120), abs=0.5)
    assert r.mask.shape == img.shape[:2] and r.mask[100, 140]  # the highlight is inside
    assert r.contour.dtype == np.float64 and r.contour.shape[1] == 2
    assert not r.touches_border


def test_roi_returns_full_image_coordinates():
    img = disk_image()
    full = extract_object(img, (160, 150))
    cropped = extract_object(img, (160, 150), roi=(80, 40, 170, 170))
    assert cropped.centroid == pytest.approx(full.centroid, abs=1e-9)
    np.testing.assert_array_equal(np.sort(cropped.contour, axis=0), np.sort(full.contour, axis=0))


def test_rgb_order():
    img = disk_image(colour_bgr=(200, 40, 40))  # blue in BGR
    r = extract_object(img[:, :, ::-1].copy(), (160, 150), color_order="rgb")
    assert r.area == pytest.approx(np.pi * 60**2, rel=0.02)


def test_red_hue_wraps_around_zero():
    # left half hue 178, right half hue 2: both red, one object
    img = disk_image(highlight=False)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    inside = np.zeros(img.shape[:2], bool)
    cv2.circle(inside.view(np.uint8), (160, 120), 60, 1, -1)
    hsv[inside & (np.arange(320) < 160)[None, :], 0] = 178
    hsv[inside & (np.arange(320) >= 160)[None, :], 0] = 2
    bgr = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    r = extract_object(bgr, (150, 120), hue_tol=8)
    assert r.area == pytest.approx(np.pi * 60**2, rel=0.02)


def test_click_on_one_candy_returns_that_candy_only():
    img = read_image(PHOTOS / "smarties.png")
    r = extract_object(img, (290, 210))  # the red one right of the orange one
    assert 1500 < r.area < 2600  # one candy, about 26 px in radius
    assert r.centroid == pytest.approx((287.4, 213.4), abs=2)
    assert np.ptp(r.contour[:, 0]) < 60 and np.ptp(r.contour[:, 1]) < 60
    other = extract_object(img, (35, 228))  # another red candy: a different region
    assert abs(other.centroid[0] - r.centroid[0]) > 200


@pytest.mark.parametrize("name", ["orange.jpg", "apple.jpg"])
def test_real_fruit_photos(name):
    # The fruit fills the frame and reaches its bottom edge: a warning says so.
    img = read_image(PHOTOS / name)
    h, w = img.shape[:2]
    with pytest.warns(RegionTouchesBorder):
        r = extract_object(img, (w // 2, h // 2))
    assert 0.3 * h * w < r.area < 0.8 * h * w
    assert r.mask[h // 2, w // 2] and r.mask[int(r.centroid[1]), int(r.centroid[0])]
    n_regions, _ = cv2.connectedComponents(r.mask.astype(np.uint8))
    assert n_regions == 2  # background and one region


def test_region_touching_border_warns():
    img = disk_image(center=(40, 120))
    with pytest.warns(RegionTouchesBorder, match="touches the border"):
        r = extract_object(img, (40, 140), roi=(0, 0, 320, 240))
    assert r.touches_border
    with pytest.warns(RegionTouchesBorder, match="roi"):
        extract_object(disk_image(), (160, 150), roi=(130, 80, 100, 100))


@pytest.mark.parametrize(
    "image, message",
    [
        (np.zeros((10, 10), np.uint8), "shape"),
        (np.zeros((10, 10, 4), np.uint8), "shape"),
        (np.zeros((10, 10, 3), np.float32), "dtype uint8"),
        (np.zeros((0, 10, 3), np.uint8), "empty"),
        ([[1, 2, 3]], "numpy array"),
    ],
)
def test_bad_images(image, message):
    with pytest.raises(InvalidInput, match=message):
        extract_object(image, (0, 0))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"point": (500, 10)}, "outside the image"),
        ({"point": (-1, 10)}, "outside the image"),
        ({"point": (10, 10), "roi": (100, 100, 50, 50)}, "outside the roi"),
        ({"point": (10, 10), "roi": (0, 0, 500, 50)}, "roi"),
        ({"point": (10, 10), "roi": (0, 0, -5, 50)}, "roi"),
        ({"point": "here"}, "point must be two numbers"),
        ({"point": (np.nan, 1)}, "finite"),
        ({"point": (160, 150), "hue_tol": 200}, "hue_tol"),
        ({"point": (160, 150), "neighbourhood": 4}, "neighbourhood"),
        ({"point": (160, 150), "color_order": "hsv"}, "color_order"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        extract_object(disk_image(), **kwargs)


def test_tiny_region_is_an_error():
    img = np.full((100, 100, 3), 235, np.uint8)
    cv2.circle(img, (50, 50), 2, (0, 0, 200), -1)
    with pytest.raises(SegmentationError, match="min_area"):
        extract_object(img, (50, 50))


def test_unreadable_image_file(tmp_path):
    (tmp_path / "x.png").write_bytes(b"junk")
    with pytest.raises(InvalidInput, match="cannot be read"):
        read_image(tmp_path / "x.png")
    with pytest.raises(InvalidInput, match="does not exist"):
        read_image(tmp_path / "none.png")
