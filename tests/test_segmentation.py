import json
import warnings

import cv2
import numpy as np
import pytest

from common import MASKS, PHOTOS, disk_image
from scenes import KINDS, iou, make_cluttered_scene, make_scene, make_shaded_scene
from shapegrasp import extract_object, read_image
from shapegrasp.segmentation import track_object
from shapegrasp.errors import InvalidInput, RegionTouchesBorder, SegmentationError, TrackingClipped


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


def _labelled():
    """The photos' hand-checked masks (tests/data/opencv/masks/README.txt says how they were made)."""
    index = json.loads((MASKS / "index.json").read_text())
    return [pytest.param(e, id=e["mask"][:-4]) for e in index]


@pytest.mark.parametrize("entry", _labelled())
def test_real_photos_against_hand_labelled_masks(entry):
    img = read_image(PHOTOS / entry["photo"])
    truth = cv2.imread(str(MASKS / entry["mask"]), cv2.IMREAD_GRAYSCALE) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionTouchesBorder)
        plain = extract_object(img, entry["click"])
        refined = extract_object(img, entry["click"], refine=True)
    n_regions, _ = cv2.connectedComponents(refined.mask.astype(np.uint8))
    assert n_regions == 2  # background and one region
    # The issue's goal of 0.97 for the candies (measured 0.985-1.0 plain, the rim redrawn at half coverage as
    # the labels' rim is; 0.95-1.0 refined: GrabCut takes red3's shadow wedge). The fruit's floors are measured,
    # not the goal: their shaded sides (the orange's dark side is grey, L* 31 a* 0 b* 1, as its dark table and
    # background are; the apple's dark bottom is nearer the table's colour than the clicked one) are as far
    # from the clicked colour as the background (orange 0.64, apple 0.88 plain).
    # refine=True (GrabCut, a probable-object band around the colour region): apple 0.977, orange 0.688, candies
    # 0.952-1.0 (red 0.952: GrabCut takes a strip of its grey cast shadow).
    plain_floor, refined_floor = {"orange": (0.6, 0.66), "apple": (0.85, 0.96)}.get(entry["mask"][:-4], (0.97, 0.94))
    assert iou(plain.mask, truth) >= plain_floor
    assert iou(refined.mask, truth) >= refined_floor


@pytest.mark.parametrize("colour_bgr", [(30, 30, 220), (60, 200, 40), (200, 120, 40), (90, 90, 90)])
def test_rim_is_at_half_coverage(colour_bgr):
    # an anti-aliased disk (radius 52.75 px) on a light background: the region is the pixels the disk covers
    # at least half of, whatever the colours (Otsu's threshold alone sits nearer one side: IoU 0.994 on red)
    big = np.zeros((960, 1280), np.uint8)
    cv2.circle(big, (640, 480), 211, 255, -1)
    cover = cv2.resize(big.astype(np.float32) / 255.0, (320, 240), interpolation=cv2.INTER_AREA)[:, :, None]
    img = np.round(240.0 * (1.0 - cover) + cover * np.array(colour_bgr)).astype(np.uint8)
    assert iou(extract_object(img, (160, 120)).mask, cover[:, :, 0] >= 0.5) >= 0.998


@pytest.mark.parametrize("name, plain_floor, refined_floor", [("apple", 0.96, 0.94), ("orange", 0.72, 0.76)])
def test_shaded_fruit_with_hue_only(name, plain_floor, refined_floor):
    # shading=True compares hue alone: the apple's dark bottom matches its lit side (IoU 0.97
    # measured; 0.88 without); the orange's dark side is too grey to keep its hue (0.75). With refine=True
    # too: apple 0.956, orange 0.785 measured.
    img = read_image(PHOTOS / f"{name}.jpg")
    truth = cv2.imread(str(MASKS / f"{name}.png"), cv2.IMREAD_GRAYSCALE) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionTouchesBorder)
        assert iou(extract_object(img, (256, 256), shading=True).mask, truth) >= plain_floor
        assert iou(extract_object(img, (256, 256), shading=True, refine=True).mask, truth) >= refined_floor
        assert iou(extract_object(img, (256, 256)).mask, truth) < plain_floor  # what shading=True is for


def test_shading_needs_a_coloured_click():
    img = np.full((120, 160, 3), 30, np.uint8)
    cv2.circle(img, (80, 60), 30, (200, 200, 200), -1)
    with pytest.raises(SegmentationError, match="grey.*shading=False"):
        extract_object(img, (80, 60), shading=True)
    assert extract_object(img, (80, 60)).area == pytest.approx(np.pi * 30**2, rel=0.03)


def test_generated_scenes_iou():
    # 210 scenes the tests own (tests/scenes.py): a third each random, same-hue and low-contrast pairs.
    ious = {kind: [] for kind in KINDS}
    for i in range(210):
        scene = make_scene(np.random.default_rng([12, i]), kind=KINDS[i % 3])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RegionTouchesBorder)
            region = extract_object(scene.image, scene.click)
        ious[scene.kind].append(iou(region.mask, scene.truth))
    worst = {kind: round(min(v), 3) for kind, v in ious.items()}
    assert all(min(v) >= 0.97 for v in ious.values()), worst


def test_same_hue_pair_of_the_issue():
    # a saturated blue object on a dull dark blue background: hue alone cannot tell them apart
    img = np.full((240, 320, 3), 0, np.uint8)
    img[:] = cv2.cvtColor(np.uint8([[[115, 90, 70]]]), cv2.COLOR_HSV2BGR)[0, 0]
    cv2.circle(img, (160, 120), 60, cv2.cvtColor(np.uint8([[[118, 230, 220]]]), cv2.COLOR_HSV2BGR)[0, 0].tolist(), -1)
    img = cv2.add(img, np.random.default_rng(0).integers(0, 8, img.shape, dtype=np.uint8))
    r = extract_object(img, (170, 130))
    assert r.area == pytest.approx(np.pi * 60**2, rel=0.03)
    with pytest.raises(SegmentationError, match="roi.*another point.*tolerances"):
        extract_object(img, (170, 130), hue_tol=10, sat_tol=200, val_tol=200)  # a tolerance that takes all


def test_background_click_is_an_error_naming_the_fixes():
    with pytest.raises(SegmentationError, match="fills 100% of the image.*roi.*another point.*tolerances"):
        extract_object(disk_image(radius=30), (10, 10))
    cross = np.full((240, 320, 3), 235, np.uint8)  # a table edge and a wall edge: 30% of the frame
    cross[100:140, :] = cross[:, 140:180] = (40, 120, 200)
    with pytest.raises(SegmentationError, match="touches all four borders of the image"):
        extract_object(cross, (160, 120))
    with pytest.raises(SegmentationError, match="of the roi"):
        extract_object(disk_image(), (20, 20), roi=(0, 0, 60, 60))


def test_tolerances_override_the_adaptive_rule():
    img = disk_image(highlight=False)
    adaptive = extract_object(img, (160, 150))
    fixed = extract_object(img, (160, 150), hue_tol=10)  # sat_tol, val_tol default to 80
    assert adaptive.threshold > 0 and fixed.threshold is None
    assert fixed.area == pytest.approx(adaptive.area, rel=0.02)
    noisy = cv2.add(img, np.random.default_rng(0).integers(0, 10, img.shape, dtype=np.uint8))
    with pytest.raises(SegmentationError, match="no region"):  # zero tolerance on a noisy frame
        extract_object(noisy, (160, 150), hue_tol=0, sat_tol=0, val_tol=0, close_px=0)


def test_closing_size_keeps_a_cup_handle_open():
    img = np.full((240, 320, 3), 235, np.uint8)
    cv2.rectangle(img, (100, 70), (180, 170), (40, 120, 200), -1)
    cv2.circle(img, (196, 120), 22, (40, 120, 200), 6)  # a handle ring 3 px from the body
    truth = np.zeros(img.shape[:2], np.uint8)
    cv2.rectangle(truth, (100, 70), (180, 170), 1, -1)
    cv2.circle(truth, (196, 120), 25, 1, -1)
    small = extract_object(img, (140, 120), close_px=1)
    assert iou(small.mask, truth > 0) > 0.99  # the handle hole is inside the outer contour
    big = extract_object(img, (140, 120), close_px=12)
    assert big.area >= small.area


def test_grabcut_refinement_is_deterministic_and_stays_on_the_object():
    img = disk_image()
    a = extract_object(img, (160, 150), refine=True)
    b = extract_object(img, (160, 150), refine=True)
    np.testing.assert_array_equal(a.mask, b.mask)
    assert a.area == pytest.approx(np.pi * 60**2, rel=0.03)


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


def _moving_disk(t, size=(240, 320), radius=40, finger=False):
    img = np.full((*size, 3), 200, np.uint8)
    center = (100 + 6 * t, 120 + 2 * t)
    cv2.circle(img, center, radius, (40, 60, 200), -1)
    if finger:  # a grey finger across the object
        cv2.rectangle(img, (center[0] - 6, 0), (center[0] + 6, size[0]), (120, 120, 120), -1)
    img = cv2.add(img, np.random.default_rng(t).integers(0, 6, img.shape, dtype=np.uint8))
    truth = cv2.circle(np.zeros(size, np.uint8), center, radius, 1, -1) > 0
    return img, truth


def test_track_follows_a_moving_object():
    img, truth = _moving_disk(0)
    region = extract_object(img, (100, 120))
    for t in range(1, 15):
        img, truth = _moving_disk(t)
        region = track_object(img, region)
        assert iou(region.mask, truth) > 0.97
        assert region.mask.shape == img.shape[:2] and region.contour.dtype == np.float64


def test_track_keeps_the_object_whole_under_a_finger():
    img, truth = _moving_disk(0)
    region = extract_object(img, (100, 120))
    img, _ = _moving_disk(1, finger=True)
    plain = extract_object(img, (86, 130))  # without a prior, the finger splits the disk: half is lost
    tracked = track_object(img, region)
    n_regions, _ = cv2.connectedComponents(tracked.mask.astype(np.uint8))
    assert n_regions == 2
    assert plain.area < 0.7 * region.area
    assert tracked.area == pytest.approx(region.area, rel=0.1)


def test_track_is_not_swallowed_by_a_same_coloured_neighbour():
    img, _ = _moving_disk(0)
    region = extract_object(img, (100, 120))
    cv2.circle(img, (100 + 75, 120), 40, (40, 60, 200), -1)  # an identical disk now touches it
    assert extract_object(img, (100, 120)).area > 1.8 * region.area
    with pytest.warns(TrackingClipped, match="a neighbour of its colour touches it"):  # cut at the motion limit
        tracked = track_object(img, region)
    assert tracked.area < 1.15 * region.area


@pytest.mark.parametrize("shift, warned", [(0, False), (8, False), (30, True), (60, True)])
def test_an_object_that_jumps_past_the_motion_limit_is_said(shift, warned):
    # a new user's case: an ellipse moved 30-100 px between frames came back cut and stale (IoU 0.39-0.83), unsaid
    def frame(dx):
        img = np.full((480, 640, 3), 40, np.uint8)
        cv2.ellipse(img, (300 + dx, 240), (110, 75), 20, 0, 360, (0, 200, 255), -1)
        return img

    first = extract_object(frame(0), (300, 240))  # max_step_px 16 by default for its 26,000 px
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        track_object(frame(shift), first)
    assert any(issubclass(w.category, TrackingClipped) for w in caught) == warned


def test_track_works_in_a_window_and_downsamples_large_ones():
    img = np.full((1080, 1920, 3), 200, np.uint8)
    cv2.circle(img, (960, 540), 300, (40, 60, 200), -1)
    first = extract_object(img, (960, 540))
    tracked = track_object(img, first)  # a 800x800 window, worked at 1/4 resolution
    assert iou(tracked.mask, first.mask) > 0.98
    assert tracked.centroid == pytest.approx(first.centroid, abs=1.0)
    exact = track_object(img, first, max_window_px=10**7)
    assert iou(exact.mask, first.mask) > 0.995


def test_track_errors():
    img, _ = _moving_disk(0)
    region = extract_object(img, (100, 120))
    with pytest.raises(InvalidInput, match="previous must be an ObjectRegion"):
        track_object(img, None)
    with pytest.raises(InvalidInput, match="frame"):
        track_object(img[:100], region)
    with pytest.raises(InvalidInput, match="'hue' is not a segmentation option"):
        track_object(img, region, hue=3)
    empty = np.full_like(img, 200)
    with pytest.raises(SegmentationError):
        track_object(empty, region)


def test_large_frames_take_the_coarse_to_fine_path_with_the_same_result(monkeypatch):
    from shapegrasp import segmentation

    for i in range(6):
        scene = make_scene(np.random.default_rng([7, i]), kind=KINDS[i % 3], size=(480, 640))
        fast = extract_object(scene.image, scene.click)
        monkeypatch.setattr(segmentation, "COARSE_PX", 10**9)  # the whole frame at full resolution
        whole = extract_object(scene.image, scene.click)
        monkeypatch.undo()
        assert iou(fast.mask, whole.mask) > 0.995
        assert iou(fast.mask, scene.truth) >= 0.97


def test_tracking_keeps_the_generated_scenes_accuracy():
    # the object moved by a few pixels between frames: the scene re-drawn with the same seed, shifted
    for i in range(30):
        scene = make_scene(np.random.default_rng([12, i]), kind=KINDS[i % 3])
        first = extract_object(scene.image, scene.click)
        shifted = np.roll(scene.image, (2, -3), axis=(0, 1))
        tracked = track_object(shifted, first)
        assert iou(tracked.mask, np.roll(scene.truth, (2, -3), axis=(0, 1))) >= 0.97, i


@pytest.mark.parametrize("occluder", ["finger", "shadow"])
def test_tracking_survives_fingers_and_shadows_on_generated_scenes(occluder):
    kept = 0
    for i in range(24):
        scene = make_scene(np.random.default_rng([5, i]), kind=KINDS[i % 2])  # random and same-hue pairs
        first = extract_object(scene.image, scene.click)
        img = scene.image.copy()
        x, y = (int(v) for v in first.centroid)
        if occluder == "finger":  # a grey bar 10 px wide across the whole object
            cv2.rectangle(img, (x - 5, 0), (x + 5, img.shape[0]), (128, 128, 128), -1)
        else:  # the left half of the frame 35% darker
            img[:, :x] = (img[:, :x] * 0.65).astype(np.uint8)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tracked = track_object(img, first)
        n_regions, _ = cv2.connectedComponents(tracked.mask.astype(np.uint8))
        ok = n_regions == 2 and abs(tracked.area / first.area - 1.0) < 0.1
        kept += ok
        clipped = any(issubclass(w.category, TrackingClipped) for w in caught)
        assert not (ok and clipped), f"scene {i}: TrackingClipped on a region that was kept"
    # measured: every finger; 22 of 24 shadows (on a Delta-E 26 pair and a same-hue pair the shaded
    # edge moves by up to max_step_px, the area by 24-29%)
    assert kept >= {"finger": 24, "shadow": 22}[occluder]


def test_refine_recovers_part_of_a_shaded_side():
    # tests/scenes.make_shaded_scene: a dome lit from one side on a dim table, the click on the lit side. The
    # colour rule stops where the shade turns grey; refine=True's GrabCut band takes back part of it.
    # Measured on these 20: default median 0.71, refine median 0.975 (worst 0.67); on 40, refine before the band 0.79.
    plain, refined = [], []
    for i in range(20):
        scene = make_shaded_scene(np.random.default_rng([99, i]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RegionTouchesBorder)
            plain.append(iou(extract_object(scene.image, scene.click).mask, scene.truth))
            refined.append(iou(extract_object(scene.image, scene.click, refine=True).mask, scene.truth))
    assert np.median(refined) >= np.median(plain) + 0.15, (np.median(plain), np.median(refined))
    assert np.median(refined) >= 0.93


@pytest.mark.parametrize("name, floor", [("apple", 0.97), ("orange", 0.94)])
def test_star_outline_on_the_shaded_fruit(name, floor):
    # star=True follows the strongest edges round the colour region. Measured: apple 0.983 (0.88 default, 0.977
    # refine), orange 0.947 (0.64, 0.69): its lower left, where the dark side meets its own shadow and no edge
    # shows, leaks along a card's edge; the floor there is the measurement, not the issue's 0.97.
    img = read_image(PHOTOS / f"{name}.jpg")
    truth = cv2.imread(str(MASKS / f"{name}.png"), cv2.IMREAD_GRAYSCALE) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionTouchesBorder)
        first = extract_object(img, (256, 256), star=True)
        again = extract_object(img, (256, 256), star=True)
        tracked = first
        for _ in range(5):  # the loop's call on a still scene: the outline neither drifts nor shrinks
            tracked = track_object(img, tracked, star=True)
    assert np.array_equal(first.mask, again.mask)
    assert iou(first.mask, truth) >= floor
    assert iou(tracked.mask, truth) >= floor


def test_star_outline_on_generated_shaded_and_cluttered_scenes():
    # Scenes the outline's settings were not chosen on (those came from make_cluttered_scene(0..39)): a shaded
    # dome on a dim table, and one before strips and its own cast shadow. Measured on these: shaded median 0.990
    # (default 0.697), 36 of 40 at 0.97; cluttered, the first 40 of seed family 31 tested here (on all 200 of the
    # family: median 0.976, 114 at 0.97 and 178 at 0.9; default 0.685: 3 and 14; refine 0.822: 25 and 72).
    shaded, cluttered, plain = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionTouchesBorder)
        for i in range(40):
            scene = make_shaded_scene(np.random.default_rng([99, i]))
            shaded.append(iou(extract_object(scene.image, scene.click, star=True).mask, scene.truth))
        for i in range(40):
            scene = make_cluttered_scene(np.random.default_rng([31, i]))
            cluttered.append(iou(extract_object(scene.image, scene.click, star=True).mask, scene.truth))
            plain.append(iou(extract_object(scene.image, scene.click).mask, scene.truth))
    shaded, cluttered = np.array(shaded), np.array(cluttered)
    assert np.median(shaded) >= 0.98 and np.sum(shaded >= 0.97) >= 32, np.round(shaded, 3)
    assert np.median(cluttered) >= 0.96 and np.sum(cluttered >= 0.9) >= 32, np.round(cluttered, 3)
    assert np.median(cluttered) >= np.median(plain) + 0.2


def test_star_outline_takes_back_a_shaded_side_and_refuses_bad_values():
    disk = np.zeros((200, 240), np.uint8)
    cv2.circle(disk, (120, 100), 60, 1, -1)
    light = np.clip((np.arange(240) - 60) / 90.0, 0.25, 1.0)[None, :, None]  # shade fading to the left
    img = np.where(disk[:, :, None] > 0, light * np.array([40.0, 140.0, 230.0]), 40.0).astype(np.uint8)
    plain = extract_object(img, (150, 100))
    star = extract_object(img, (150, 100), star=True)
    assert iou(plain.mask, disk > 0) < 0.85  # measured 0.78
    assert iou(star.mask, disk > 0) >= 0.97
    for bad in ("yes", 1, None):
        with pytest.raises(InvalidInput, match="star must be True or False"):
            extract_object(img, (150, 100), star=bad)


def test_star_outline_warns_near_the_border_and_follows_a_long_ellipse():
    # the outline keeps 8 px inside the image: an object reaching nearer may be cut, and says so
    img = np.full((240, 320, 3), 150, np.uint8)
    cv2.circle(img, (30, 120), 40, (40, 140, 230), -1)
    with pytest.warns(RegionTouchesBorder, match="within 8 px"):
        assert extract_object(img, (30, 120), star=True).touches_border
    img = np.full((240, 320, 3), 150, np.uint8)
    cv2.circle(img, (50, 120), 40, (40, 140, 230), -1)  # 10 px clear: no warning, and whole
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionTouchesBorder)
        region = extract_object(img, (50, 120), star=True)
    assert region.area == pytest.approx(np.pi * 40**2, rel=0.02)
    # a 4:1 ellipse (measured 0.99; longer ones are cut short where the rays graze their long sides: 0.63-0.76
    # at 6:1, documented)
    big = np.zeros((960, 1280), np.uint8)
    cv2.ellipse(big, (640, 480), (300, 75), 30, 0, 360, 255, -1)
    cover = cv2.resize(big.astype(np.float32) / 255, (320, 240), interpolation=cv2.INTER_AREA)[..., None]
    img = np.round(150 * (1 - cover) + cover * np.array([40, 140, 230])).astype(np.uint8)
    assert iou(extract_object(img, (160, 120), star=True).mask, cover[..., 0] >= 0.5) >= 0.95


def test_a_region_in_a_1x1_roi_fills_all_of_it_not_more():
    # OpenCV's Python binding (5.1) reads a one-element array as a scalar: a 1x1 crop's colour mask came back
    # 4x1, and the message said the region filled 400% of the roi
    img = disk_image()
    with pytest.raises(SegmentationError, match=r"fills 100% of the roi"):
        extract_object(img, (160, 120), roi=(160, 120, 1, 1))


def _shaded_disk():
    disk = np.zeros((240, 320), np.uint8)
    cv2.circle(disk, (160, 120), 50, 1, -1)
    light = np.clip((np.arange(320) - 80) / 100.0, 0.25, 1.0)[None, :, None]  # fading to the left
    return np.where(disk[:, :, None] > 0, light * np.array([40.0, 140.0, 230.0]), 40.0).astype(np.uint8), disk > 0


def test_star_outline_in_a_roi_and_tracked_with_a_narrow_window():
    img, disk = _shaded_disk()
    first = extract_object(img, (190, 120), star=True, roi=(90, 50, 140, 140))
    assert iou(first.mask, disk) >= 0.98
    # the tracking window's own edges are not the image's: a narrow window does not eat the outline (it shrank
    # 7841 -> 7465 px in 2 frames at margin_px=4 when the outline was found in the window)
    for margin in (None, 4, 2):
        tracked = first
        for _ in range(5):
            tracked = track_object(img, tracked, star=True, margin_px=margin)
        assert tracked.area == pytest.approx(first.area, rel=0.005), margin
        assert iou(tracked.mask, disk) >= 0.98


def test_star_outline_path_is_closed_and_within_its_slope():
    # the best path's middle turn of two is closed in practice on images; on random scores it was not (6 of
    # 300 seams jumped up to 12 bins), and it is now found again from its start when so
    from shapegrasp.outline import MAX_SLOPE_PX, closed_path

    for seed in range(300):
        score = np.random.default_rng(seed).random((90, 40))
        radius = closed_path(score, MAX_SLOPE_PX, 0.1)
        assert np.abs(np.diff(np.r_[radius, radius[0]])).max() <= MAX_SLOPE_PX, seed


def test_a_roi_all_inside_a_textured_object_says_it_is_full_not_a_speck():
    # a new user's crop inside the bundled sponge: the near class split again found a 38 px patch of its
    # texture ("under min_area") where the crop is simply all object
    from shapegrasp.cli import example_paths

    img = read_image(example_paths()[0])
    for point in ((322, 236), (300, 240), (280, 220)):
        with pytest.raises(SegmentationError, match=r"fills 9\d% of the roi \(250, 200, 100, 80\)"):
            extract_object(img, point, roi=(250, 200, 100, 80))
