"""A fast fake scene: a numpy model of a soft slab under the BH-262's fingers.

The ``"fake"`` back end of the scene protocol (the same ``hand``, ``camera``,
``settle``, ``check`` as the MuJoCo scene), for tests and benchmarks that
must run the shaping loop far faster than real time. It is a model, not a
simulator: quasi-static, planar, with a handful of parameters chosen to
behave like the MuJoCo sponge (``FakeConfig`` lists them), not calibrated.

The model
---------
World frame in millimetres, the palm centre at the origin, y up (the
simulation's frame seen from above). The object is its rest outline
(``SoftObject.outline``, resampled every ``spacing_mm`` of arc) carried by
a rigid pose ``(x, y, theta)``, plus an elastic displacement of every
outline point.

* **Fingers.** Each fingertip is the BH8's pad seen from above (a stadium:
  a flat middle ``pad_flat_half_mm`` each side of the line, then corners of
  ``tip_radius_mm``; :class:`shapegrasp.hands.base.Pad`) moving along
  its real top-view line, :func:`shapegrasp.kinematics.bh8.finger_lines`
  (F3 through the palm centre, F1 and F2 through pivots 25 mm off it): its
  centre is at ``s(q) = open_mm - mm_per_rad * q`` from the line's anchor,
  down to ``closed_mm`` (the defaults put the contact surface at
  ``bh8.TRAVEL``, 40 mm open to 5 mm closed, and move it 140 mm/rad as the
  loop assumes). Joints follow their targets at most at ``finger_speed``
  (rad/s) and stop at the closed position; a finger that pushes with
  ``stall_force_n`` stops closing. Yaw and spread follow theirs at
  ``wrist_speed``; ``misalign_deg`` turns each finger's line about the
  palm centre, as the simulation's does.
* **Its radians are not Barrett's.** Here 0 is the open finger with its
  contact surface ``open_mm`` (40 mm) from the anchor, and closing moves
  it ``mm_per_rad`` per radian: a top-view stand-in. The MuJoCo hand
  (``bh262.xml``, :class:`shapegrasp.simulation.SimHand`) and the BH8-262
  driver use Barrett's angles (0 = the finger flat in the palm plane; the
  fingertip reaches a 35 mm object at about 1.19 rad,
  docs/bh262_kinematics.md). The loop only ever sends a scene's hand
  angles that hand reported (it starts from ``hand.read()``), so the two
  are never mixed; but a fake run's ``finger_rad`` log columns and a
  MuJoCo run's are not comparable.
* **Indentation.** A finger's indentation ``delta`` is how far its pad's
  end has passed the *undeformed* outline (in its current pose) along its
  line, at the outline point it met first (met at an angle, a corner,
  beside the line: its *touch*, the contact that pushes); its force is ``stiffness * delta`` (N), the stiffness
  ``stiffness_n_per_mm * (young / 15 kPa) * (thickness / 20 mm)`` (linear in
  the modulus and the thickness, as a slab's indentation stiffness is; the
  200 kPa foam ball is 17x the sponge and, as in MuJoCo, can meet the
  loop's force limit).
* **Elastic spreading.** Each outline point is displaced along the
  finger's closing direction by ``delta * exp(-(ds / spread_mm)^2 / 2)``,
  ``ds`` its arc distance from the contact, summed over fingers; the
  displacement relaxes towards that with time constant ``relax_s`` (so a
  retracting finger lets the object spring back), and points still inside a
  pad are then pushed out of it along its line.
* **Rigid motion.** The fingers' net force and torque about the object's
  centroid, beyond a static-friction threshold (``support_friction_n``
  times the object's friction; for torque ``support_torque_nmm`` plus
  ``tip_friction`` times each finger's force and lever), move the object
  with viscous sliding (``slide_damping``, ``turn_damping``): unbalanced
  grasps drift and turn until their forces balance, balanced ones hold.
* **Instabilities.** :meth:`FakeScene.check` raises SimulationUnstable when
  the object's centroid leaves ``max_radius_mm`` of the palm centre
  (ejected) or a finger has pushed through more than half the object.

The camera renders the deformed outline as a filled polygon of the
object's colour (anti-aliased, sub-pixel) and the fingertips as dark
discs on a plain background, plus seeded Gaussian sensor noise, so the
project's colour segmentation runs on it unchanged. World to image:
``x_img = cx + px_per_mm * x``, ``y_img = cy - px_per_mm * y``, with
``(cx, cy)`` the palm centre in the image.

Everything random (placement jitter, noise) comes from the scene's `rng`:
same seed, same frames.
"""

import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from . import soft_objects
from .cameras.sources import Source
from .checks import COUNT, FINITE, FRAME_HEIGHT, FRAME_WIDTH, NON_NEGATIVE, POSITIVE, angles, check_fields
from .drivers.base import Hand, HandState
from .errors import InvalidInput, SimulationUnstable
from .hands.base import Pad
from .kinematics import bh8

__all__ = ["FakeConfig", "FakeScene", "FakeHand", "FakeCamera"]

BACKGROUND_BGR = (40, 42, 45)
FINGER_BGR = (70, 70, 76)
NOISE_SHIFTS = 4096  # offsets into the noise buffer a frame may start at
REFERENCE_YOUNG = 1.5e4  # (Pa) the sponge the stiffness is set for
REFERENCE_THICKNESS = 0.02  # (m)
SUBPIXEL_BITS = 4  # cv2.fillPoly's fixed-point shift
FIXED_FIELDS = ("frame_rate", "substeps", "width", "height", "px_per_mm", "pixel_noise", "placement_jitter_mm",
                "spacing_mm", "misalign_deg")  # read when a scene is built


ZERO_ALLOWED = ("pixel_noise", "placement_jitter_mm", "support_friction_n", "support_torque_nmm", "tip_friction")


@dataclass(frozen=True)
class FakeConfig:
    """Parameters of the fake scene (see the module docstring).

    Attributes
    ----------
    frame_rate : float
        Camera frames per second (Hz).
    substeps : int
        Model steps per frame.
    width, height : int
        Frame size (px).
    px_per_mm : float
        Image scale (px/mm), about the MuJoCo camera's.
    pixel_noise : float
        Standard deviation of the sensor noise (grey levels).
    placement_jitter_mm : float
        Random offset of the object's initial position, each axis (mm).
    spacing_mm : float
        Arc spacing of the outline points (mm).
    open_mm, closed_mm : float
        Fingertip centre from its line's anchor, open (``q = 0``) and fully
        closed (mm).
    mm_per_rad : float
        Fingertip travel per radian of proximal angle (mm/rad).
    tip_radius_mm : float
        Radius of the fingertip's rounded end (mm).
    pad_flat_half_mm : float
        The end's flat middle, each side of the line (mm): the BH8's pad,
        a stadium ``2 (flat + radius)`` wide (0: a disc).
    misalign_deg : tuple of 3 float
        Misalignment of F1, F2, F3 about the palm centre (deg, image
        convention: clockwise on the image).
    finger_speed, wrist_speed : float
        Largest joint speeds (rad/s).
    stall_force_n : float
        A finger pushing this hard stops closing (N).
    stiffness_n_per_mm : float
        Indentation stiffness of the reference sponge (N/mm).
    spread_mm : float
        Arc width of the elastic spreading (mm, Gaussian sigma).
    relax_s : float
        Relaxation time constant of the elastic displacement (s).
    support_friction_n : float
        Static friction of the support against sliding, per unit of the
        object's friction coefficient (N).
    support_torque_nmm : float
        The same against turning (N mm).
    tip_friction : float
        Fingertip friction against turning, per newton and millimetre of
        lever.
    slide_damping : float
        Sliding speed per newton of excess force: ``1 / slide_damping``
        (N s/mm).
    turn_damping : float
        (N mm s/rad)
    max_radius_mm : float
        The object is ejected when its centroid is further from the palm
        centre.
    """

    frame_rate: float = 30.0
    substeps: int = 2
    width: int = 640
    height: int = 480
    px_per_mm: float = 3.0
    pixel_noise: float = 2.0
    placement_jitter_mm: float = 1.0
    spacing_mm: float = 1.0
    open_mm: float = 1e3 * (bh8.TRAVEL[1] + bh8.TIP_RADIUS)
    closed_mm: float = 1e3 * (bh8.TRAVEL[0] + bh8.TIP_RADIUS)
    mm_per_rad: float = 140.0  # as the loop's PX_PER_RAD_MM
    tip_radius_mm: float = 1e3 * bh8.TIP_RADIUS
    pad_flat_half_mm: float = 1e3 * bh8.PAD_FLAT_HALF
    misalign_deg: tuple = (0.0, 0.0, 0.0)
    finger_speed: float = 1.5
    wrist_speed: float = 3.0
    stall_force_n: float = 20.0
    stiffness_n_per_mm: float = 0.4
    spread_mm: float = 12.0
    relax_s: float = 0.08
    support_friction_n: float = 0.3
    support_torque_nmm: float = 5.0
    tip_friction: float = 0.03
    slide_damping: float = 0.5
    turn_damping: float = 40.0
    max_radius_mm: float = 60.0

    def __post_init__(self):
        object.__setattr__(self, "misalign_deg", angles("misalign_deg", self.misalign_deg, 3, 20.0,
                                                        prefix="fake scene "))
        allowed = {name: NON_NEGATIVE if name in ZERO_ALLOWED else POSITIVE
                   for name in self.__dataclass_fields__ if name != "misalign_deg"}
        allowed.update(closed_mm=FINITE, substeps=COUNT,  # a tip may close past its anchor
                       width=FRAME_WIDTH, height=FRAME_HEIGHT)
        check_fields(self, allowed, prefix="fake scene ")
        if self.closed_mm >= self.open_mm:
            raise InvalidInput(f"closed_mm ({self.closed_mm:g}) must be below open_mm ({self.open_mm:g})")

    @property
    def dt(self):
        """Model step (s)."""
        return 1.0 / (self.frame_rate * self.substeps)

    @property
    def timestep(self):
        """Model step (s), under the name the simulation's settings use."""
        return self.dt

    @property
    def closed_rad(self):
        """Proximal angle of the fully closed finger (rad)."""
        return (self.open_mm - self.closed_mm) / self.mm_per_rad

    @classmethod
    def from_sim_config(cls, sim_config):
        """The fake scene matching a :class:`shapegrasp.simulation.SimConfig`'s camera, noise and misalignment."""
        return cls(frame_rate=float(sim_config.frame_rate), width=int(sim_config.width),
                   height=int(sim_config.height), pixel_noise=float(sim_config.pixel_noise),
                   placement_jitter_mm=1e3 * float(sim_config.placement_jitter),
                   misalign_deg=tuple(float(a) for a in sim_config.misalign_deg))


def _resample(outline, spacing):
    closed = np.vstack([outline, outline[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(round(arc[-1] / spacing)), 32)
    s = np.linspace(0.0, arc[-1], n, endpoint=False)
    return np.column_stack([np.interp(s, arc, closed[:, 0]), np.interp(s, arc, closed[:, 1])])


def _rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _line_crossings(points, p, d, nxt=None):
    """Where the line ``p + t d`` crosses the closed polygon: ``(t, segment, fraction)`` arrays.

    `nxt` is ``(i + 1) % N`` for each vertex, if already at hand.
    """
    nxt = np.roll(np.arange(len(points)), -1) if nxt is None else nxt
    h = (points[:, 1] - p[1]) * d[0] - (points[:, 0] - p[0]) * d[1]
    h_next = h[nxt]
    idx = np.flatnonzero((h * h_next < 0) | ((h == 0) & (h_next != 0)))
    if len(idx) == 0:
        return np.zeros(0), idx, np.zeros(0)
    lam = h[idx] / (h[idx] - h_next[idx])
    a = points[idx]
    x = a + lam[:, None] * (points[nxt[idx]] - a)
    return (x - p) @ d, idx, lam


class FakeScene:
    """The fake scene: object, hand and camera; see the module docstring.

    Parameters
    ----------
    obj : str, Path or SoftObject
        A name from :func:`shapegrasp.soft_objects.names`, a mask image
        path or an object.
    config : FakeConfig or SimConfig
        A ``SimConfig`` (what :func:`shapegrasp.experiment.run_simulation`
        passes) takes its camera, noise, jitter and misalignment
        (:meth:`FakeConfig.from_sim_config`), the model's defaults otherwise.
    rng : None, int or numpy Generator
        Seeds the placement jitter and the camera noise.
    hand_pose : (float, float), optional
        ``(yaw, spread)`` (rad, world frame) the hand starts in, fingers
        open: as if it was turned and spread before the object was put in.

    Attributes
    ----------
    hand : FakeHand
    camera : FakeCamera
    px_per_mm : float
    palm_center_px : tuple of float
    frame_size : tuple of int
        ``(width, height)``.
    frame_rate : float
    timers : dict
        Wall seconds spent in ``"physics"`` and ``"render"``.
    """

    name = "fake"

    def __init__(self, obj, config=FakeConfig(), rng=None, hand_pose=None):
        if not isinstance(config, FakeConfig):
            if not all(hasattr(config, k) for k in ("frame_rate", "width", "height", "pixel_noise",
                                                   "placement_jitter", "misalign_deg")):
                raise InvalidInput(f"config must be a FakeConfig or a SimConfig, got {type(config).__name__}")
            config = FakeConfig.from_sim_config(config)
        self.obj = soft_objects.load(obj)
        self.config = config
        self.rng = np.random.default_rng(rng)
        self.px_per_mm = float(config.px_per_mm)
        self.palm_center_px = (config.width / 2.0, config.height / 2.0)
        self.frame_size = (config.width, config.height)
        self.frame_rate = float(config.frame_rate)
        self.rest = _resample(self.obj.outline * 1e3, config.spacing_mm)
        self._next = np.roll(np.arange(len(self.rest)), -1)
        seg = np.hypot(*(self.rest[self._next] - self.rest).T)
        self._arc = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
        self._seg = seg
        self._perimeter = float(seg.sum())
        jitter = self.rng.uniform(-1.0, 1.0, 2) * config.placement_jitter_mm
        self._pose0 = np.array([jitter[0], jitter[1], 0.0])
        self.pose = self._pose0.copy()  # x (mm), y (mm), theta (rad, counter-clockwise)
        self.displacement = np.zeros_like(self.rest)  # object frame (mm)
        self._deformed = False
        self.time = 0.0
        self.timers = {"physics": 0.0, "render": 0.0}
        self._misalign = -np.deg2rad(np.asarray(config.misalign_deg, float))  # image -> world
        self.q = np.zeros(3)
        self.q_target = np.zeros(3)
        self.yaw = self.yaw_target = 0.0
        self.phi = self.phi_target = np.pi / 2
        if hand_pose is not None:
            yaw, spread = (float(v) for v in hand_pose)
            self.yaw = self.yaw_target = yaw
            self.phi = self.phi_target = np.pi - float(np.clip(spread, 0.0, np.pi))
        self.force = np.zeros(3)
        self.indent = np.zeros(3)
        self._through = None
        self._noise = None
        if config.pixel_noise > 0:
            # One buffer of signed noise, a little longer than a frame, as two saturating uint8 parts
            # (add one, subtract the other); each frame reads it from a random offset.
            size = config.height * config.width * 3 + NOISE_SHIFTS
            noise = np.round(self.rng.standard_normal(size, dtype=np.float32) * config.pixel_noise)
            noise = np.clip(noise, -255, 255)
            self._noise = (np.maximum(noise, 0).astype(np.uint8), np.maximum(-noise, 0).astype(np.uint8))
        bgr = np.round(np.array(self.obj.rgba[:3])[::-1] * 255).astype(int)
        self._colour = tuple(int(c) for c in bgr)
        self._background = np.empty((config.height, config.width, 3), np.uint8)
        self._background[:] = BACKGROUND_BGR
        self.hand = FakeHand(self)
        self.camera = FakeCamera(self)
        self._update_contacts()

    @property
    def stiffness(self):
        """Indentation stiffness of this object (N/mm)."""
        return (self.config.stiffness_n_per_mm * (self.obj.young / REFERENCE_YOUNG)
                * self.obj.thickness / REFERENCE_THICKNESS)

    def reconfigure(self, **changes):
        """Change model parameters of a running scene (``FakeConfig`` fields but those of the camera and mesh).

        For fault injection and parameter sweeps: e.g. ``scene.reconfigure(max_radius_mm=1.0)``.
        """
        fixed = set(FIXED_FIELDS) & set(changes)
        if fixed:
            raise InvalidInput(f"'{sorted(fixed)[0]}' is set when the scene is built; a running scene can change "
                               f"any FakeConfig field but {', '.join(FIXED_FIELDS)}")
        try:
            self.config = replace(self.config, **changes)
        except TypeError:
            unknown = sorted(set(changes) - set(self.config.__dict__))
            raise InvalidInput(f"'{unknown[0]}' is not a FakeConfig field") from None

    # -- geometry -------------------------------------------------------------
    def finger_lines(self):
        """Each finger's ``(point, outward direction)`` in the world (mm)."""
        lines = bh8.finger_lines(self.yaw, self.phi)
        out = {}
        for (k, (p, d)), turn in zip(lines.items(), self._misalign):
            if turn:
                r = _rotation(turn)
                p, d = r @ p, r @ d
            out[k] = (p * 1e3, d)
        return out

    def tip_centres(self):
        """Fingertip disc centres, ``(3, 2)`` world mm, in F1, F2, F3 order."""
        lines = self.finger_lines()
        s = np.maximum(self.config.open_mm - self.config.mm_per_rad * self.q, self.config.closed_mm)
        return np.array([lines[f][0] + lines[f][1] * s[i] for i, f in enumerate(Hand.finger_names)])

    def _rest_world(self):
        x, y, theta = self.pose
        return self.rest @ _rotation(theta).T + (x, y)

    def contour_mm(self):
        """The deformed outline in the world, ``(N, 2)`` mm (counter-clockwise)."""
        return self._deformed_at(self.pose)

    def shape_mm(self):
        """The deformed outline at the object's initial pose, ``(N, 2)`` mm: its shape, without its rigid motion."""
        return self._deformed_at(self._pose0)

    def _deformed_at(self, pose):
        x, y, theta = pose
        return (self.rest + self.displacement) @ _rotation(theta).T + (x, y)

    def world_to_pixel(self, points_mm):
        """World ``(N, 2)`` mm to image ``(x, y)`` pixels."""
        p = np.atleast_2d(np.asarray(points_mm, float))
        cx, cy = self.palm_center_px
        return np.column_stack([cx + self.px_per_mm * p[:, 0], cy - self.px_per_mm * p[:, 1]])

    def pixel_to_world(self, pixels):
        """Image ``(x, y)`` pixels to world ``(N, 2)`` mm."""
        p = np.atleast_2d(np.asarray(pixels, float))
        cx, cy = self.palm_center_px
        return np.column_stack([(p[:, 0] - cx) / self.px_per_mm, -(p[:, 1] - cy) / self.px_per_mm])

    def contour_px(self):
        """The deformed outline as the camera sees it, ``(N, 2)`` image pixels, without noise."""
        return self.world_to_pixel(self.contour_mm())

    def object_click_px(self):
        """An image pixel inside the object: its projected centroid."""
        return tuple(float(v) for v in self.world_to_pixel(self.pose[None, :2])[0])

    def object_pose(self):
        """The object's motion since placement: ``dx_mm``, ``dy_mm`` (world) and ``rotation_deg`` (CCW)."""
        d = self.pose - self._pose0
        return {"dx_mm": float(d[0]), "dy_mm": float(d[1]), "rotation_deg": float(np.rad2deg(d[2]))}

    def contact_angles(self):
        """Proximal angle at which each finger would touch the undeformed object now, ``(3,)`` rad.

        NaN for a finger whose line misses the object; it may be below 0 (the
        open finger is already inside the object).
        """
        cfg = self.config
        rest = self._rest_world()
        out = np.full(3, np.nan)
        for i, (p, d) in enumerate(self.finger_lines().values()):
            key, _ = self._touch(rest, p, d)
            if np.isfinite(key):
                out[i] = (cfg.open_mm - cfg.tip_radius_mm - key) / cfg.mm_per_rad
        return out

    @property
    def pad(self):
        """The fingertip's end seen from above (mm), as the hand models describe it."""
        return Pad(self.config.pad_flat_half_mm, self.config.tip_radius_mm)

    def _touch(self, points, p, d):
        """Where a pad closing along ``p + t d`` first meets `points`: its leading face's ``t`` then, and the
        point's index (``-inf``, -1 when no point lies ahead under the pad)."""
        rel = points - p
        t = rel @ d
        key = np.where(t > 0, t - self.pad.drop(rel[:, 1] * d[0] - rel[:, 0] * d[1]), -np.inf)
        k = int(np.argmax(key))
        return (float(key[k]), k) if np.isfinite(key[k]) else (-np.inf, -1)

    # -- model ----------------------------------------------------------------
    def _update_contacts(self):
        """Indentation, force, contact point and arc position of each finger."""
        cfg = self.config
        rest = self._rest_world()
        tips = self.tip_centres()
        lines = self.finger_lines()
        self.indent = np.zeros(3)
        self._contact = np.zeros((3, 2))
        self._contact_arc = np.zeros(3)
        self._chord = np.full(3, np.inf)
        for i, f in enumerate(Hand.finger_names):
            p, d = lines[f]
            key, k = self._touch(rest, p, d)
            if k < 0:
                continue
            lead = (tips[i] - p) @ d - cfg.tip_radius_mm
            self.indent[i] = max(0.0, key - lead)
            self._contact[i] = rest[k]
            self._contact_arc[i] = self._arc[k]
            t, _, _ = _line_crossings(rest, p, d, self._next)
            self._chord[i] = float(t.max() - t.min()) if len(t) > 1 else np.inf
        self.force = self.stiffness * self.indent

    def _step(self, dt):
        cfg = self.config
        # Joints: wrist towards its targets, fingers rate-limited and stopped by a stall force.
        w = cfg.wrist_speed * dt
        self.yaw += float(np.clip(self.yaw_target - self.yaw, -w, w))
        self.phi += float(np.clip(self.phi_target - self.phi, -w, w))
        dq = np.clip(self.q_target - self.q, -cfg.finger_speed * dt, cfg.finger_speed * dt)
        dq = np.where((self.force >= cfg.stall_force_n) & (dq > 0), 0.0, dq)
        self.q = np.minimum(self.q + dq, cfg.closed_rad)
        self._update_contacts()
        lines = self.finger_lines()
        closing = -np.array([lines[f][1] for f in Hand.finger_names])  # (3, 2)

        # Rigid motion from the net force and torque, beyond static friction.
        centre = self.pose[:2]
        forces = self.force[:, None] * closing
        net = forces.sum(axis=0)
        lever = self._contact - centre
        torque = float(np.sum(lever[:, 0] * forces[:, 1] - lever[:, 1] * forces[:, 0]))
        mag = float(np.hypot(*net))
        f_static = cfg.support_friction_n * self.obj.friction
        if mag > f_static:
            self.pose[:2] += net / mag * (mag - f_static) / cfg.slide_damping * dt
        t_static = (cfg.support_torque_nmm * self.obj.friction
                    + cfg.tip_friction * float(np.sum(self.force * np.hypot(*lever.T))))
        if abs(torque) > t_static:
            self.pose[2] += np.sign(torque) * (abs(torque) - t_static) / cfg.turn_damping * dt

        # Elastic displacement (world frame), relaxed towards, then kept out of the discs.
        self.time += dt
        if not self.indent.any() and not self._deformed:
            return  # nothing touches the object and it is at rest: nothing moves
        target = np.zeros_like(self.rest)
        for i in np.flatnonzero(self.indent > 0):
            ds = np.abs(self._arc - self._contact_arc[i])
            ds = np.minimum(ds, self._perimeter - ds)
            target += self.indent[i] * np.exp(-0.5 * (ds / cfg.spread_mm) ** 2)[:, None] * closing[i]
        rot = _rotation(self.pose[2])
        current = self.displacement @ rot.T
        current += (target - current) * (1.0 - np.exp(-dt / cfg.relax_s))
        world = self._rest_world() + current
        pad = self.pad
        for tip, (p, d) in zip(self.tip_centres(), (lines[f] for f in Hand.finger_names)):
            rel = world - p
            t = rel @ d
            centre = float((tip - p) @ d)
            surface = centre - cfg.tip_radius_mm + pad.drop(rel[:, 1] * d[0] - rel[:, 0] * d[1])
            inside = (t > surface) & (t < centre + cfg.tip_radius_mm)
            if inside.any():
                world[inside] -= (t[inside] - surface[inside])[:, None] * d
        self.displacement = (world - self._rest_world()) @ rot
        self._deformed = bool(np.abs(self.displacement).max() > 1e-6)
        if not self._deformed:
            self.displacement[:] = 0.0
        through = self.indent > 0.5 * self._chord
        self._through = Hand.finger_names[int(np.argmax(through))] if through.any() else self._through

    def reset_timers(self):
        """Zero the wall-clock counters of physics and rendering."""
        self.timers = {"physics": 0.0, "render": 0.0}

    def settle(self, seconds):
        """Advance the model by `seconds` with no frame."""
        n = int(round(float(seconds) / self.config.dt))
        t0 = time.perf_counter()
        for _ in range(max(n, 0)):
            self._step(self.config.dt)
        self.timers["physics"] += time.perf_counter() - t0

    def advance_frame(self):
        """Advance one frame period (``substeps`` model steps)."""
        t0 = time.perf_counter()
        for _ in range(self.config.substeps):
            self._step(self.config.dt)
        self.timers["physics"] += time.perf_counter() - t0

    def check(self):
        """Raise SimulationUnstable if the object was ejected or pushed through."""
        if not np.isfinite(self.displacement).all() or not np.isfinite(self.pose).all():
            raise SimulationUnstable("the fake object's state became NaN")
        r = float(np.hypot(*self.pose[:2]))
        if r > self.config.max_radius_mm:
            raise SimulationUnstable(f"the object was ejected from the hand: its centre is {r:.0f} mm "
                                     f"from the palm centre (limit {self.config.max_radius_mm:g})")
        if self._through is not None:
            raise SimulationUnstable(f"{self._through} pushed through the object")

    def render(self):
        """One camera frame, ``(H, W, 3) uint8`` BGR, with sensor noise."""
        t0 = time.perf_counter()
        img = self._background.copy()
        scale = float(1 << SUBPIXEL_BITS)
        poly = np.round(self.contour_px() * scale).astype(np.int32)
        cv2.fillPoly(img, [poly], self._colour, cv2.LINE_AA, SUBPIXEL_BITS)
        r = int(round(self.config.tip_radius_mm * self.px_per_mm * scale))
        for tip in self.world_to_pixel(self.tip_centres()):
            centre = tuple(int(v) for v in np.round(tip * scale))
            cv2.circle(img, centre, r, FINGER_BGR, -1, cv2.LINE_AA, SUBPIXEL_BITS)
        if self._noise is not None:
            k = int(self.rng.integers(NOISE_SHIFTS))
            n = img.size
            cv2.add(img, self._noise[0][k:k + n].reshape(img.shape), dst=img)
            cv2.subtract(img, self._noise[1][k:k + n].reshape(img.shape), dst=img)
        self.timers["render"] += time.perf_counter() - t0
        return img


class FakeHand(Hand):
    """The fake BH-262 (:class:`shapegrasp.drivers.Hand`): joints in radians, forces in newtons."""

    has_wrist = True
    LEVER_M = 0.07  # (m) proximal link: torque = force * lever

    def __init__(self, scene):
        self.scene = scene

    @property
    def FINGER_RANGE(self):  # noqa: N802 (the Hand interface's name)
        """Proximal angles from open to the fully closed finger (rad)."""
        return (0.0, self.scene.config.closed_rad)

    def initialize(self):
        self.scene.q_target = np.zeros(3)

    def set_yaw(self, yaw_rad):
        """Turn the hand about the palm normal (world frame, counter-clockwise from above, radians)."""
        self.scene.yaw_target = float(yaw_rad)

    def set_spread(self, spread_rad):
        spread = float(np.clip(spread_rad, *self.SPREAD_RANGE))
        self.scene.phi_target = np.pi - spread

    def move_fingers(self, targets_rad, incremental=False):
        t = np.asarray(targets_rad, float)
        base = self.scene.q_target if incremental else 0.0
        self.scene.q_target = np.clip(base + t, *self.FINGER_RANGE)
        return self.scene.q_target.copy()

    def read(self):
        s = self.scene
        return HandState(finger_rad=s.q.copy(), spread_rad=float(np.pi - s.phi), force=s.force.copy(),
                         torque=s.force * self.LEVER_M)

    @property
    def target(self):
        return self.scene.q_target.copy()

    def stop(self):
        """Hold the fingers where they are."""
        self.scene.q_target = self.scene.q.copy()

    def close(self):
        self.stop()


class FakeCamera(Source):
    """Frames of the fake scene; each ``read`` advances one frame period."""

    def __init__(self, scene):
        self.scene = scene

    def read(self):
        self.scene.advance_frame()
        return self.scene.time, self.scene.render()

    def peek(self):
        """Render without advancing time."""
        return self.scene.time, self.scene.render()
