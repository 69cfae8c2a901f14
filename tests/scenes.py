"""A generator of segmentation scenes with known truth, owned by the tests.

Each scene is one flat-coloured object (a disk, an ellipse, a rounded
polygon, a star-like blob or a cup with a handle) on a plain background,
with anti-aliased edges, Gaussian sensor noise, optionally a specular
highlight, a soft shading gradient and a distractor object of another
colour. The colour pairs come in three kinds:

* ``"random"``: any two colours at least Delta-E 25 apart;
* ``"same_hue"``: one hue, very different saturation and value (the
  saturated blue on a dull dark blue case);
* ``"low_contrast"``: colours Delta-E 9-16 apart, noise up to sigma 4.

The truth is the object's silhouette with its holes filled (what
``extract_object`` promises: the outer contour).
"""

from dataclasses import dataclass

import cv2
import numpy as np

KINDS = ("random", "same_hue", "low_contrast")
SHAPES = ("disk", "ellipse", "polygon", "blob", "cup")


@dataclass(frozen=True)
class Scene:
    image: np.ndarray  # (H, W, 3) uint8 BGR
    truth: np.ndarray  # (H, W) bool, holes filled
    click: tuple  # (x, y) on the object's own pixels, away from its edge and highlight
    kind: str
    shape: str
    delta_e: float  # between object and background colours
    noise: float  # sigma, 8-bit levels


def _lab_to_bgr(lab):
    """CIE Lab (L 0-100) to 8-bit BGR, or None if out of gamut."""
    px = np.array([[lab]], np.float32)
    bgr = cv2.cvtColor(px, cv2.COLOR_Lab2BGR)[0, 0]
    back = cv2.cvtColor(np.clip(bgr, 0, 1)[None, None].astype(np.float32), cv2.COLOR_BGR2Lab)[0, 0]
    if (bgr < 0).any() or (bgr > 1).any() or np.linalg.norm(back - lab) > 1.0:
        return None
    return np.round(bgr * 255.0)


def _bgr_to_lab(bgr):
    return cv2.cvtColor((np.asarray(bgr, np.float32) / 255.0)[None, None], cv2.COLOR_BGR2Lab)[0, 0]


def _colours(kind, rng):
    """(object BGR, background BGR, Delta-E) of a pair of the given kind."""
    while True:
        if kind == "random":
            a, b = rng.integers(0, 256, 3), rng.integers(0, 256, 3)
        elif kind == "same_hue":
            hue = rng.integers(0, 180)
            s1, s2 = rng.integers(150, 256), rng.integers(40, 110)
            v1, v2 = rng.integers(150, 256), rng.integers(50, 130)
            if rng.random() < 0.5:
                s1, s2, v1, v2 = s2, s1, v2, v1  # dull object on a saturated background
            hsv = np.array([[[hue, s1, v1], [hue, s2, v2]]], np.uint8)
            a, b = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0]
        else:
            lab_b = np.array([rng.uniform(25, 85), rng.uniform(-40, 40), rng.uniform(-40, 40)])
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            lab_a = lab_b + rng.uniform(9.0, 16.0) * direction
            a, b = _lab_to_bgr(lab_a.astype(np.float32)), _lab_to_bgr(lab_b.astype(np.float32))
            if a is None or b is None:
                continue
        a, b = np.asarray(a, float), np.asarray(b, float)
        de = float(np.linalg.norm(_bgr_to_lab(a) - _bgr_to_lab(b)))
        if kind == "random" and de < 25.0:
            continue
        if kind == "low_contrast" and not 8.0 <= de <= 17.0:
            continue
        return a, b, de


def _silhouette(shape, size, rng, scale=4):
    """The object's mask drawn at `scale` times the resolution (for anti-aliasing), and its centre."""
    h, w = size
    big = np.zeros((h * scale, w * scale), np.uint8)
    c = np.array([rng.uniform(0.35, 0.65) * w, rng.uniform(0.35, 0.65) * h])
    r = rng.uniform(0.16, 0.3) * min(h, w)
    s = scale
    if shape == "disk":
        cv2.circle(big, tuple(np.round(c * s).astype(int)), int(r * s), 255, -1, cv2.LINE_8)
    elif shape == "ellipse":
        axes = (int(r * s), int(r * rng.uniform(0.45, 0.9) * s))
        cv2.ellipse(big, tuple(np.round(c * s).astype(int)), axes, rng.uniform(0, 180), 0, 360, 255, -1)
    elif shape in ("polygon", "blob"):
        k = int(rng.integers(3, 8)) if shape == "polygon" else int(rng.integers(4, 9))
        t = np.sort(rng.uniform(0, 2 * np.pi, k)) if shape == "polygon" else np.linspace(0, 2 * np.pi, 720)
        if shape == "polygon":
            t = np.linspace(0, 2 * np.pi, k, endpoint=False) + rng.uniform(0, 2 * np.pi) + rng.uniform(-0.2, 0.2, k)
            rad = r * rng.uniform(0.8, 1.1, k)
        else:
            rad = r * (1.0 + 0.25 * np.sin(k * t + rng.uniform(0, 6.3)) + 0.1 * np.cos(2 * t))
        pts = np.column_stack([c[0] + rad * np.cos(t), c[1] + rad * np.sin(t)]) * s
        cv2.fillPoly(big, [np.round(pts).astype(np.int32)], 255)
        if shape == "polygon":  # round the corners a little
            big = cv2.dilate(cv2.erode(big, np.ones((5 * s, 5 * s), np.uint8)), np.ones((5 * s, 5 * s), np.uint8))
    else:  # cup: a rounded body and a ring handle whose hole is well open
        bw, bh = r * 0.8, r
        x0, y0 = c[0] - bw, c[1] - bh
        cv2.rectangle(big, (int(x0 * s), int(y0 * s)), (int((c[0] + bw) * s), int((c[1] + bh) * s)), 255, -1)
        hr = 0.45 * r  # handle on the right
        thick = max(0.12 * r, 4.0)
        cv2.circle(big, (int((c[0] + bw) * s), int(c[1] * s)), int(hr * s), 255, int(thick * s))
    return big, c, r


def make_scene(rng=None, kind=None, shape=None, size=(240, 320)):
    """One scene; `kind` and `shape` are drawn at random unless given."""
    rng = np.random.default_rng(rng)
    kind = kind or KINDS[rng.integers(len(KINDS))]
    shape = shape or SHAPES[rng.integers(len(SHAPES))]
    h, w = size
    obj, bg, de = _colours(kind, rng)
    big, c, r = _silhouette(shape, size, rng)
    cover = cv2.resize(big.astype(np.float32) / 255.0, (w, h), interpolation=cv2.INTER_AREA)
    truth_raw = cover >= 0.5
    found, _ = cv2.findContours(truth_raw.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    truth = np.zeros((h, w), np.uint8)
    cv2.drawContours(truth, found, -1, 1, thickness=cv2.FILLED)

    img = np.empty((h, w, 3), np.float64)
    img[:] = bg
    distractor = rng.random() < 0.4
    if distractor:  # a second object of a clearly different colour, apart from the first
        while True:
            d_col = rng.integers(0, 256, 3).astype(float)
            if np.linalg.norm(_bgr_to_lab(d_col) - _bgr_to_lab(obj)) > 30 and \
                    np.linalg.norm(_bgr_to_lab(d_col) - _bgr_to_lab(bg)) > 15:
                break
        corner = (int(0.1 * w), int(0.12 * h)) if c[0] > w / 2 else (int(0.9 * w), int(0.88 * h))
        dm = np.zeros((h, w), np.uint8)
        cv2.circle(dm, corner, int(0.08 * min(h, w)), 255, -1)
        if not (dm.astype(bool) & cv2.dilate(truth, np.ones((9, 9), np.uint8)).astype(bool)).any():
            img[dm > 0] = d_col
    img = img * (1.0 - cover[..., None]) + cover[..., None] * obj
    if rng.random() < 0.5:  # soft shading across the frame, a few levels
        yy, xx = np.mgrid[0:h, 0:w]
        g = rng.uniform(-1, 1, 2)
        img += (g[0] * (xx / w - 0.5) + g[1] * (yy / h - 0.5))[..., None] * rng.uniform(0, 12)
    highlight = None
    if kind != "low_contrast" and rng.random() < 0.5:
        hc = (int(c[0] - 0.3 * r), int(c[1] - 0.3 * r))
        hm = np.zeros((h, w), np.uint8)
        cv2.ellipse(hm, hc, (max(int(0.15 * r), 3), max(int(0.09 * r), 2)), 30, 0, 360, 255, -1)
        hm &= cv2.erode(truth * 255, np.ones((9, 9), np.uint8))
        img[hm > 0] = 250
        highlight = hm > 0
    noise = rng.uniform(1.0, 4.0) if kind == "low_contrast" else rng.uniform(1.0, 6.0)
    img += rng.normal(0.0, noise, img.shape)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)

    inner = cv2.erode(truth_raw.astype(np.uint8) * 255, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (13, 13)))
    if highlight is not None:
        inner[cv2.dilate(highlight.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0] = 0
    ys, xs = np.nonzero(inner)
    k = rng.integers(len(xs))
    return Scene(image, truth.astype(bool), (int(xs[k]), int(ys[k])), kind, shape, de, float(noise))


def iou(a, b):
    """Intersection over union of two boolean masks."""
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def _lit_truth_and_click(cover, shade, rng):
    """A shaded scene's truth (the pixels at least half covered, holes filled) and its click: a pixel on the
    lit side (shade over 0.7), 6 px or more inside the edge; the most lit such pixel if none is that lit."""
    h, w = cover.shape
    found, _ = cv2.findContours((cover >= 0.5).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    truth = np.zeros((h, w), np.uint8)
    cv2.drawContours(truth, found, -1, 1, thickness=cv2.FILLED)
    inner = cv2.erode(truth * 255, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (13, 13)))
    ys, xs = np.nonzero((inner > 0) & (shade > 0.7 * cover.clip(1e-6)))
    if len(xs) == 0:  # a light from low behind
        ys, xs = np.nonzero(inner > 0)
        k = int(np.argmax(shade[ys, xs]))
    else:
        k = rng.integers(len(xs))
    return truth.astype(bool), (int(xs[k]), int(ys[k]))


def make_shaded_scene(rng=None, size=(240, 320)):
    """A round object lit from one side on a dark table: a harder case than ``make_scene``'s, for judging rules.

    The object is a disk or an ellipse shaded as a dome (Lambertian: ``ambient + (1 - ambient) * max(0, n.l)``,
    the light 20-70 deg above the table from a random side), plus a grey flare (the camera's pedestal), so its
    dark side fades to grey, as the photos' orange does. The table is a dim colour (L* 15-40) with its own soft
    gradient; sensor noise sigma 1-4. The click is on the lit side (shade over 0.7), away from the edge. The
    truth is the silhouette, holes filled (``Scene.kind`` is ``"shaded"``, ``delta_e`` the lit colour's distance
    to the table).
    """
    rng = np.random.default_rng(rng)
    h, w = size
    shape = ("disk", "ellipse")[rng.integers(2)]
    while True:
        obj = rng.integers(40, 256, 3).astype(float)
        if np.ptp(obj) > 80:  # a coloured object (a grey one has no lit colour to tell from the grey shade)
            break
    while True:
        lab = np.array([rng.uniform(15, 40), rng.uniform(-15, 15), rng.uniform(-15, 15)], np.float32)
        table = _lab_to_bgr(lab)
        if table is not None:
            break
    scale = 4
    c = np.array([rng.uniform(0.4, 0.6) * w, rng.uniform(0.4, 0.6) * h])
    r = rng.uniform(0.2, 0.3) * min(h, w)
    ratio = 1.0 if shape == "disk" else rng.uniform(0.6, 0.9)
    angle = rng.uniform(0, np.pi)
    yy, xx = np.mgrid[0 : h * scale, 0 : w * scale]
    u, v = (xx + 0.5) / scale - c[0], (yy + 0.5) / scale - c[1]
    ca, sa = np.cos(angle), np.sin(angle)
    nx, ny = (ca * u + sa * v) / r, (-sa * u + ca * v) / (r * ratio)  # unit-disk coordinates
    rho2 = nx * nx + ny * ny
    inside = rho2 < 1.0
    nz = np.sqrt(np.clip(1.0 - rho2, 0.0, 1.0))
    az, el = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(20, 70))
    light = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
    ambient = rng.uniform(0.05, 0.3)
    shade = ambient + (1.0 - ambient) * np.clip(nx * light[0] + ny * light[1] + nz * light[2], 0.0, 1.0)
    big = np.where(inside[..., None], shade[..., None] * obj, table)
    img = cv2.resize(big.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA).astype(np.float64)
    cover = cv2.resize(inside.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    shade_s = cv2.resize((shade * inside).astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    ty, tx = np.mgrid[0:h, 0:w]
    g = rng.uniform(-1, 1, 2)
    img += ((g[0] * (tx / w - 0.5) + g[1] * (ty / h - 0.5)) * rng.uniform(0, 15) * (1.0 - cover))[..., None]
    img += rng.uniform(5, 35)  # flare: the dark side fades to grey, not to black
    noise = rng.uniform(1.0, 4.0)
    img += rng.normal(0.0, noise, img.shape)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)
    truth, click = _lit_truth_and_click(cover, shade_s, rng)
    de = float(np.linalg.norm(_bgr_to_lab(obj) - _bgr_to_lab(table)))
    return Scene(image, truth, click, "shaded", shape, de, float(noise))


def make_cluttered_scene(rng=None, size=(240, 320)):
    """A round, shaded object in front of clutter: the photos' fruit, generated (``Scene.kind`` ``"cluttered"``).

    The object is star-shaped about its centre: a disk, an ellipse or a lobed blob (a few harmonics, like an
    apple's bumps). It is shaded as a dome lit from one side (as ``make_shaded_scene``'s), with a grey flare,
    on a background of two dim, textured colours (a wall above a table) with a cast shadow beside its dark
    side. One to three strips (a pencil, a card) lie behind it, partly hidden, some of the object's own hue.
    The image is blurred (sigma 0.7-2 px, the optics) before sensor noise (sigma 1-4). The click is on the lit
    side, away from the edge; the truth is the silhouette, holes filled.
    """
    rng = np.random.default_rng(rng)
    h, w = size
    scale = 4
    shape = ("disk", "ellipse", "blob")[rng.integers(3)]
    while True:
        obj = rng.integers(40, 256, 3).astype(float)
        if np.ptp(obj) > 80:
            break
    obj_lab = _bgr_to_lab(obj)

    def dim_colour():
        while True:
            lab = np.array([rng.uniform(15, 60), rng.uniform(-25, 25), rng.uniform(-25, 25)], np.float32)
            bgr = _lab_to_bgr(lab)
            if bgr is not None:
                return bgr

    wall, table = dim_colour(), dim_colour()
    horizon = rng.uniform(0.45, 0.8) * h
    ty, tx = np.mgrid[0:h, 0:w]
    img = np.where((ty < horizon)[..., None], wall, table).astype(np.float64)
    texture = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), rng.uniform(2, 6))
    img += (texture / max(float(texture.std()), 1e-6) * rng.uniform(0, 6))[..., None]
    c = np.array([rng.uniform(0.4, 0.6) * w, rng.uniform(0.4, 0.6) * h])
    r = rng.uniform(0.2, 0.3) * min(h, w)
    az, el = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(20, 70))
    for _ in range(rng.integers(1, 4)):  # strips behind the object: pencils, cards
        if rng.random() < 0.4:  # the object's own hue, another lightness
            lab = obj_lab * np.array([rng.uniform(0.6, 1.2), 1.0, 1.0])
            col = _lab_to_bgr(lab.astype(np.float32))
            col = obj * rng.uniform(0.6, 1.0) if col is None else col
        else:
            col = rng.integers(0, 256, 3).astype(float)
        length, width = rng.uniform(0.8, 2.0) * r, rng.uniform(0.08, 0.35) * r
        at = c + rng.uniform(0.7, 1.2) * r * np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)])
        box = cv2.boxPoints(((float(at[0]), float(at[1])), (float(length), float(width)),
                             float(rng.uniform(0, 180))))
        cv2.fillPoly(img, [np.round(box).astype(np.int32)], col.tolist())
    shadow = np.zeros((h, w), np.float32)  # cast on the side away from the light
    sc = c - 0.35 * r * np.array([np.cos(az), np.sin(az)])
    cv2.ellipse(shadow, (int(sc[0]), int(sc[1])), (int(1.1 * r), int(1.0 * r)), 0, 0, 360, 1.0, -1)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 0.15 * r)
    img *= (1.0 - rng.uniform(0.3, 0.7) * shadow)[..., None]

    yy, xx = np.mgrid[0 : h * scale, 0 : w * scale]
    u, v = (xx + 0.5) / scale - c[0], (yy + 0.5) / scale - c[1]
    ang, rad = np.arctan2(v, u), np.hypot(u, v)
    if shape == "disk":
        edge = np.full_like(ang, r)
    elif shape == "ellipse":
        ratio, tilt = rng.uniform(0.65, 0.9), rng.uniform(0, np.pi)
        edge = r * ratio / np.sqrt((ratio * np.cos(ang - tilt)) ** 2 + np.sin(ang - tilt) ** 2)
    else:
        edge = r * (1.0 + sum(rng.uniform(-0.06, 0.06) * np.cos(k * ang + rng.uniform(0, 2 * np.pi))
                              for k in range(2, 6)))
    inside = rad < edge
    rho = np.clip(rad / edge, 0.0, 1.0)
    nxy = rho * np.stack([np.cos(ang), np.sin(ang)])
    nz = np.sqrt(np.clip(1.0 - rho**2, 0.0, 1.0))
    light = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
    ambient = rng.uniform(0.05, 0.3)
    shade = ambient + (1.0 - ambient) * np.clip(nxy[0] * light[0] + nxy[1] * light[1] + nz * light[2], 0.0, 1.0)
    cover = cv2.resize(inside.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    colour = cv2.resize((shade * inside)[..., None].astype(np.float32) * obj.astype(np.float32), (w, h),
                        interpolation=cv2.INTER_AREA)
    shade_s = cv2.resize((shade * inside).astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    img = img * (1.0 - cover[..., None]) + colour
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), rng.uniform(0.7, 2.0)).astype(np.float64)
    img += rng.uniform(5, 35)
    noise = rng.uniform(1.0, 4.0)
    img += rng.normal(0.0, noise, img.shape)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)
    truth, click = _lit_truth_and_click(cover, shade_s, rng)
    de = float(np.linalg.norm(obj_lab - _bgr_to_lab(table)))
    return Scene(image, truth, click, "cluttered", shape, de, float(noise))
