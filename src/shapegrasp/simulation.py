"""MuJoCo simulation of a hand shaping a soft slab, seen from above.

The scene (``build_scene``) puts the hand, the BH-262 of ``bh262.xml`` or
the parallel-jaw gripper of ``parallel_jaw.xml``, palm up at the origin, a
rigid pedestal at its centre (the paper's cardboard blocks) and a soft slab
on it at fingertip height, and an overhead camera. ``Simulation`` steps it,
renders BGR frames like a camera's (with sensor noise), and reads finger
joints and contact forces. ``SimHand`` (the BH-262) or ``SimJaw`` (the
gripper) and ``SimCamera`` give it the same interface a real hand and camera
have, so the shaping loop cannot tell them apart.

Settings measured on these CPU-only machines (MuJoCo pinned to 4.0.1):
discrete integrator, CG solver, Neo-Hookean flex elasticity switched on with
``MjSpec`` (``flex.elastic3d = 1``; not settable in MJCF; the default StVK
material inverts elements under fingertip pressure), ``impratio=10`` (the
slab creeps away without it), contact ``solref`` 0.004 and friction 1 on
fingers and pedestal.

The support height (the paper's blocks) comes from the real kinematics
(:mod:`shapegrasp.kinematics.bh8`): the slab's mid-plane is
``SimConfig.tip_above_midplane`` (``TIP_ABOVE_MIDPLANE``, 11 mm) below the
fingertip of the contact pose, the proximal angle ``bh8.CONTACT_ANGLE_DEG``
(68 deg) at which the bent fingertip (Barrett's frame kT) is 35 mm from its
anchor. F1 and F2, whose
lines pass off the palm centre, meet the side further in and lower (about
88 mm above the knuckle plane at 18 mm from the pivot). The mid-plane sits
11 mm below F3's kT, so that the rounded fingertips (whose contact with a
vertical side is 4 mm outward of kT, and 2.6 mm above it for F1 and F2)
touch in the slab's upper half: F3 4-9 mm, F1 and F2 2-3 mm above the
mid-plane. At the mid-plane F1's and F2's dents stayed hidden under the
top layer from the camera; below it a fingertip's end (normal inward and
up) wedges the slab up and out (docs/bh262_kinematics.md).

World frame: z up, palm top at z = 0. The camera looks down with image x
along world x and image y along world -y, so an image angle
(:mod:`shapegrasp.contours`) is minus the world angle.
"""

import contextlib
import logging
import os
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cameras.sources import Source
from .checks import FRAME_HEIGHT, FRAME_WIDTH, Range, angles, check_fields
from .drivers.base import Hand, HandState
from .errors import InvalidInput, MissingDependency, SimulationUnstable
from .kinematics import bh8

__all__ = ["SimConfig", "Simulation", "SimHand", "SimJaw", "SimCamera", "MujocoScene", "SimulationUnstable",
           "build_scene", "HANDS", "collect_warnings"]

HAND_XML = Path(__file__).with_name("bh262.xml")
JAW_XML = Path(__file__).with_name("parallel_jaw.xml")
FINGERS = ("F1", "F2", "F3")
KNUCKLE_HEIGHT = 0.016  # (m) the knuckle plane (proximal joint axes) above the palm's top face, as in bh262.xml
CONTACT_ANGLE = np.deg2rad(bh8.CONTACT_ANGLE_DEG)  # (rad) the contact pose: fingertip 35 mm from its anchor
TIP_ABOVE_MIDPLANE = 0.011  # (m) that pose's fingertip (Barrett's frame kT) above the slab's mid-plane
NOISE_BANK = 6  # sensor-noise frames drawn at start


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings.

    Attributes
    ----------
    timestep : float
        Physics step (s).
    frame_rate : float
        Camera frames per simulated second (Hz).
    width, height : int
        Frame size (px).
    camera_height : float
        Camera above the slab's top face (m).
    fovy_deg : float
        Vertical field of view.
    misalign_deg : tuple of 3 float
        Deliberate misalignment of F1, F2, F3 about the palm centre (deg,
        image convention: positive turns clockwise on the image).
    solver_tolerance : float
        CG solver tolerance.
    solver_iterations : int, optional
        Most CG iterations a step; by default the object's own
        (``SoftObject.solver_iterations``: soft sponges need few, stiff foam
        jitters unless the solver converges).
    pixel_noise : float
        Standard deviation of the camera's sensor noise (grey levels).
    placement_jitter : float
        Random offset of the object's initial position, each axis (m).
    tip_above_midplane : float
        How far the slab's mid-plane sits below the contact pose's fingertip
        (m, 0-0.03; the height of the paper's blocks under the object). At
        the default 11 mm F3 touches 4-9 mm above the mid-plane and F1 and F2
        2-3 mm; on MuJoCo benchmark tasks they slide below it as they push
        and wedge the sponge up, and 13-17 mm halved more tasks but moves
        F3 to a 20 mm slab's top edge (README). MuJoCo only: the fake back
        end (:mod:`shapegrasp.fakesim`) is a top view with no heights, and
        takes only the camera's, the noise's, the placement's and the
        misalignment's settings from a ``SimConfig``.
    """

    timestep: float = 0.005
    frame_rate: float = 30.0
    width: int = 640
    height: int = 480
    camera_height: float = 0.30
    fovy_deg: float = 30.0
    misalign_deg: tuple = (0.0, 0.0, 0.0)
    solver_tolerance: float = 1e-4
    solver_iterations: int = None
    pixel_noise: float = 2.0
    placement_jitter: float = 0.001
    tip_above_midplane: float = TIP_ABOVE_MIDPLANE

    def __post_init__(self):
        check_fields(self, SIM_CONFIG_RANGES)
        object.__setattr__(self, "misalign_deg", angles("misalign_deg", self.misalign_deg, 3, 20.0))


SIM_CONFIG_RANGES = {  # what SimConfig's numbers allow
    "timestep": Range(0.0005, 0.01, unit="s"),
    "frame_rate": Range(1.0, 120.0, unit="Hz"),
    "width": FRAME_WIDTH,
    "height": FRAME_HEIGHT,
    "camera_height": Range(0.05, 5.0, unit="m"),
    "fovy_deg": Range(5.0, 150.0, unit="deg"),
    "solver_tolerance": Range(0.0, 0.1),  # 0: MuJoCo runs every iteration
    "solver_iterations": Range(1, 100_000, integer=True, optional=True),
    "pixel_noise": Range(0.0, 255.0, unit="grey levels"),
    "placement_jitter": Range(0.0, 0.05, unit="m"),
    "tip_above_midplane": Range(0.0, 0.03, unit="m"),
}


@dataclass(frozen=True)
class _Rig:
    """What the simulation needs to know of a hand's MJCF model."""

    xml: Path
    fingers: tuple  # finger names, the hand model's order
    joints: tuple  # each finger's driven joint (rad for a hinge, m for a slide)
    tips: tuple  # each finger's contact geom (every geom on its body counts as the finger's)
    spread: bool  # has a spread joint


HANDS = {
    "barrett": _Rig(HAND_XML, FINGERS, tuple(f"{f}_prox" for f in FINGERS), tuple(f"{f}_tip" for f in FINGERS), True),
    "parallel-jaw": _Rig(JAW_XML, ("A", "B"), ("A_slide", "B_slide"), ("A_pad", "B_pad"), False),
}


def _rig(hand):
    if hand not in HANDS:
        raise InvalidInput(f"{hand!r} is not a valid simulated hand, must be one of "
                           + ", ".join(f"'{h}'" for h in HANDS))
    return HANDS[hand]


def _fmt(values):
    return " ".join(f"{v:.6g}" for v in np.ravel(values))


def _tip_height(q):
    """Height (m) of the coupled fingertip (frame kT) above the palm's top face at proximal angle `q` (rad)."""
    return KNUCKLE_HEIGHT + float(bh8.reach(q)[1])


def build_scene(obj, config=SimConfig(), rng=None, hand="barrett"):
    """The scene as an ``MjSpec``, with Neo-Hookean elasticity switched on.

    `hand` is ``"barrett"`` (``bh262.xml``) or ``"parallel-jaw"``
    (``parallel_jaw.xml``, whose pads are at the slab's mid-plane); the
    pedestal, slab and camera are the same for both. ``misalign_deg`` is
    the BH-262's only.

    Returns
    -------
    spec : mujoco.MjSpec
    layout : dict
        ``mid_z`` (slab mid-plane height), ``top_z``, ``camera_z`` and the
        initial object offset, all in metres.
    """
    from .soft_objects import tetrahedralize

    mujoco = _mujoco()
    rng = np.random.default_rng(rng)
    rig = _rig(hand)
    if not rig.spread and any(float(a) for a in config.misalign_deg):
        raise InvalidInput(f"misalign_deg turns the BH-262's F1, F2, F3; it must be (0, 0, 0) with the {hand} hand, "
                           f"got {tuple(config.misalign_deg)!r}")
    root = ET.parse(rig.xml).getroot()
    mid_z = _tip_height(CONTACT_ANGLE) - config.tip_above_midplane
    top_z = mid_z + obj.thickness / 2
    camera_z = top_z + config.camera_height
    offset = rng.uniform(-1.0, 1.0, 2) * config.placement_jitter

    ET.SubElement(
        root, "option",
        timestep=f"{config.timestep}", integrator="discrete", solver="CG",
        tolerance=f"{config.solver_tolerance}", iterations=str(config.solver_iterations or obj.solver_iterations), impratio="10",
        cone="pyramidal",
    )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth=str(config.width), offheight=str(config.height))
    ET.SubElement(visual, "quality", shadowsize="0", offsamples="0")
    ET.SubElement(visual, "headlight", ambient="0.45 0.45 0.45", diffuse="0.55 0.55 0.55", specular="0.05 0.05 0.05")
    world = root.find("worldbody")
    ET.SubElement(world, "camera", name="overhead", pos=f"0 0 {camera_z:.6f}", xyaxes="1 0 0 0 1 0",
                  fovy=f"{config.fovy_deg}")
    pedestal_h = (mid_z - obj.thickness / 2) / 2
    ET.SubElement(world, "geom", name="pedestal", type="cylinder", size=f"0.02 {pedestal_h:.6f}",
                  pos=f"0 0 {pedestal_h:.6f}", rgba="0.35 0.33 0.30 1", contype="1", conaffinity="0",
                  friction=f"{obj.friction} 0.005 0.0001", solref="0.004 1")
    vertices, tets = tetrahedralize(obj.outline, obj.thickness, obj.mesh_size, obj.layers)
    body = ET.SubElement(world, "body", name="object", pos=f"{offset[0]:.6f} {offset[1]:.6f} {mid_z:.6f}")
    volume = _volumes(vertices, tets).sum()
    flex = ET.SubElement(
        body, "flexcomp", name="object", type="direct", dim="3", radius="0.0005",
        rgba=_fmt(obj.rgba), mass=f"{obj.density * volume:.6g}", point=_fmt(vertices),
        element=" ".join(str(i) for i in tets.ravel()),
    )
    ET.SubElement(flex, "edge", equality="false")
    ET.SubElement(flex, "elasticity", young=f"{obj.young:g}", poisson=f"{obj.poisson:g}", damping=f"{obj.damping:g}")
    ET.SubElement(flex, "contact", condim="3", solref="0.004 1", friction=f"{obj.friction}", selfcollide="none")

    # Deliberate misalignment: turn each finger's base about the palm centre.
    for name, angle in zip(FINGERS if rig.spread else (), config.misalign_deg):
        if angle:
            base = world.find(f".//body[@name='{name}_{'base' if name == 'F3' else 'pivot'}']")
            world_angle = -np.deg2rad(float(angle))  # image -> world
            pos = np.array([float(v) for v in base.get("pos").split()])
            c, s = np.cos(world_angle), np.sin(world_angle)
            base.set("pos", _fmt([c * pos[0] - s * pos[1], s * pos[0] + c * pos[1], pos[2]]))
            turn = float((base.get("euler") or "0 0 0").split()[2])  # the pivots are turned 180 deg already
            base.set("euler", f"0 0 {turn + np.rad2deg(world_angle):.6f}")

    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    spec.flexes[0].elastic3d = 1  # Neo-Hookean; not settable in MJCF
    layout = {"mid_z": mid_z, "top_z": top_z, "camera_z": camera_z, "object_offset": offset.tolist(),
              "n_vertices": len(vertices), "n_tetrahedra": len(tets)}
    return spec, layout


def _volumes(vertices, tets):
    v = vertices[tets]
    return np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), v[:, 3] - v[:, 0]) / 6.0


def _gl_backend():
    """EGL (Mesa, no display needed) when its library is there, else OSMesa."""
    import ctypes.util

    if ctypes.util.find_library("EGL"):
        return "egl"
    if ctypes.util.find_library("OSMesa"):
        return "osmesa"
    return "egl"  # let MuJoCo say what is missing


_LOG = logging.getLogger("shapegrasp.mujoco")
_COLLECTORS = []  # the open collect_warnings() lists: MuJoCo's C callback is global, so they are too


@contextlib.contextmanager
def collect_warnings():
    """Collect MuJoCo's own warning texts while the block runs: ``with collect_warnings() as texts: ...``."""
    texts = []
    _COLLECTORS.append(texts)
    try:
        yield texts
    finally:
        _COLLECTORS.remove(texts)


def _on_mujoco_warning(text):
    for texts in _COLLECTORS:
        texts.append(text.strip())
    _LOG.info("%s", text.strip())  # kept in the summary; instabilities raise SimulationUnstable


def _mujoco():
    os.environ.setdefault("MUJOCO_GL", _gl_backend())
    try:
        import mujoco
    except ImportError:
        raise MissingDependency("the simulation needs MuJoCo: pip install 'shapegrasp[sim]'") from None
    # MuJoCo prints its warnings to stderr; route them to logging (and count them) instead.
    if mujoco.get_mju_user_warning() is not _on_mujoco_warning:
        mujoco.set_mju_user_warning(_on_mujoco_warning)
    return mujoco


class Simulation:
    """The scene, stepped and rendered.

    Parameters
    ----------
    obj : SoftObject
    config : SimConfig
    rng : None, int or numpy Generator
        Seeds the object's placement jitter and the camera noise.
    hand_pose : (float, float or None), optional
        ``(yaw, spread)`` (rad; yaw in the world frame, spread Barrett's
        ``theta_k1``) the hand starts in, fingers open: as if it was turned
        and spread before the object was put in; spread ``None`` for a hand
        without one.
    hand : {"barrett", "parallel-jaw"}
        The simulated hand (:data:`HANDS`).
    """

    def __init__(self, obj, config=SimConfig(), rng=None, hand_pose=None, hand="barrett"):
        self.mujoco = _mujoco()
        self.rng = np.random.default_rng(rng)
        self.obj = obj
        self.config = config
        self.hand = hand
        self.rig = rig = _rig(hand)
        self.spec, self.layout = build_scene(obj, config, self.rng, hand=hand)
        self.model = self.spec.compile()
        self.data = self.mujoco.MjData(self.model)
        m = self.model
        self.flex_id = 0
        self.fingers = rig.fingers
        self.actuator = {n: m.actuator(n).id for n in ("yaw", *(("spread",) if rig.spread else ()), *rig.fingers)}
        self.prox_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in rig.joints])
        self.prox_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in rig.joints])
        # every geom on a tip geom's body is that finger's (the BH-262's distal link and its rounded end)
        tip_bodies = {int(m.geom_bodyid[m.geom(g).id]): i for i, g in enumerate(rig.tips)}
        self.tip_geoms = {g: tip_bodies[int(b)] for g, b in enumerate(m.geom_bodyid) if int(b) in tip_bodies}
        self._tets = m.flex_elem[: m.flex_elemnum[0] * 4].reshape(-1, 4)  # vertex indices
        self._renderer = None
        self.reset_timers()
        import cv2

        self._cv2 = cv2
        # Sensor noise: a bank of frames drawn once, one picked per render (cheap, seeded).
        shape = (NOISE_BANK, config.height, config.width, 3)
        self._noise = np.round(self.rng.normal(0.0, config.pixel_noise, shape)).astype(np.int16)
        self._camera_id = m.camera("overhead").id
        fovy = np.deg2rad(config.fovy_deg)
        self.focal_px = (config.height / 2) / np.tan(fovy / 2)
        w = self.mujoco.mjtWarning
        self._bad_warnings = [int(w.mjWARN_BADQACC), int(w.mjWARN_BADQVEL), int(w.mjWARN_BADQPOS)]
        if hand_pose is not None:
            yaw, spread = hand_pose
            d = self.data
            d.qpos[m.jnt_qposadr[m.joint("yaw").id]] = float(yaw)
            d.ctrl[self.actuator["yaw"]] = float(yaw)
            if rig.spread and spread is not None:
                spread = float(np.clip(float(spread), 0.0, np.pi))  # both spread joints are Barrett's theta_k1
                d.qpos[m.jnt_qposadr[m.joint("F1_spread").id]] = spread
                d.qpos[m.jnt_qposadr[m.joint("F2_spread").id]] = spread
                d.ctrl[self.actuator["spread"]] = spread
        self.mujoco.mj_forward(m, self.data)
        self._vol0 = _volumes(self.vertices(), self._tets)

    # -- time ---------------------------------------------------------------
    @property
    def time(self):
        return float(self.data.time)

    def reset_timers(self):
        """Zero the wall-clock counters of physics and rendering."""
        self.timers = {"physics": 0.0, "render": 0.0}

    def step(self, n=1):
        """Advance `n` physics steps; raise SimulationUnstable on divergence."""
        t0 = time.perf_counter()
        for _ in range(n):
            self.mujoco.mj_step(self.model, self.data)
        self.timers["physics"] += time.perf_counter() - t0
        if not np.isfinite(self.data.qpos).all():
            raise SimulationUnstable("the simulation state became NaN")
        # MuJoCo resets the state itself when it meets NaN or huge values, and
        # counts a warning: an instability all the same. (Index by integer:
        # d.warning["name"] crashes in 4.0.1.)
        for kind in self._bad_warnings:
            if self.data.warning[kind].number:
                raise SimulationUnstable(f"MuJoCo reported {self.mujoco.mjtWarning(kind).name} at t = {self.time:.3f} s")

    # -- camera -------------------------------------------------------------
    @property
    def px_per_m(self):
        """Image scale at the slab's top face (px per metre)."""
        return self.focal_px / self.config.camera_height

    def world_to_pixel(self, points):
        """Project world points ``(N, 3)`` (or ``(N, 2)`` on the top face) to image ``(x, y)``."""
        p = np.atleast_2d(np.asarray(points, float))
        z = p[:, 2] if p.shape[1] == 3 else np.full(len(p), self.layout["top_z"])
        depth = self.layout["camera_z"] - z
        return np.column_stack([
            self.config.width / 2 + self.focal_px * p[:, 0] / depth,
            self.config.height / 2 - self.focal_px * p[:, 1] / depth,
        ])

    def pixel_to_world(self, pixels):
        """Image ``(x, y)`` to world ``(x, y)`` on the slab's top face."""
        p = np.atleast_2d(np.asarray(pixels, float))
        depth = self.config.camera_height
        return np.column_stack([
            (p[:, 0] - self.config.width / 2) * depth / self.focal_px,
            -(p[:, 1] - self.config.height / 2) * depth / self.focal_px,
        ])

    def render(self):
        """One camera frame: ``(H, W, 3) uint8`` BGR, with sensor noise."""
        if self._renderer is None:
            try:
                self._renderer = self.mujoco.Renderer(self.model, self.config.height, self.config.width)
            except Exception as exc:  # the GL back end is missing or broken
                raise MissingDependency(
                    f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {exc}; "
                    "install Mesa EGL (libegl1, libgl1-mesa-dri) or set MUJOCO_GL=osmesa with libosmesa6"
                ) from None
        t0 = time.perf_counter()
        self._renderer.update_scene(self.data, camera=self._camera_id)
        bgr = np.ascontiguousarray(self._renderer.render()[:, :, ::-1])
        if self.config.pixel_noise > 0:
            bgr = self._cv2.add(bgr, self._noise[self.rng.integers(len(self._noise))], dtype=self._cv2.CV_8U)
        self.timers["render"] += time.perf_counter() - t0
        return bgr

    # -- state --------------------------------------------------------------
    def vertices(self):
        """Flex vertex positions ``(V, 3)`` (m)."""
        return self.data.flexvert_xpos.reshape(-1, 3).copy()

    def object_centroid(self):
        """Mean vertex position ``(x, y, z)`` (m)."""
        return self.vertices().mean(axis=0)

    def finger_angles(self):
        """Each finger's driven joint: the BH-262's proximal angles (rad, Barrett's zero and sign), the jaw's
        pad slides (m)."""
        return self.data.qpos[self.prox_qpos].copy()

    def finger_torques(self):
        """Actuator efforts on those joints (N m for hinges, N for slides)."""
        return np.array([self.data.actuator_force[self.actuator[f]] for f in self.fingers])

    def finger_forces(self):
        """Total normal contact force between each fingertip (or pad) and the object (N)."""
        forces = np.zeros(len(self.fingers))
        wrench = np.zeros(6)
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if c.flex[0] != self.flex_id and c.flex[1] != self.flex_id:
                continue
            finger = self.tip_geoms.get(int(c.geom[0]), self.tip_geoms.get(int(c.geom[1])))
            if finger is None:
                continue
            self.mujoco.mj_contactForce(self.model, d, i, wrench)
            forces[finger] += abs(wrench[0])
        return forces

    def check(self, max_drop=0.03, max_radius=0.12):
        """Raise SimulationUnstable for NaN, inverted tetrahedra or an ejected object."""
        v = self.vertices()
        if not np.isfinite(v).all():
            raise SimulationUnstable("object vertices became NaN")
        inverted = int((_volumes(v, self._tets) * np.sign(self._vol0) <= 0.0).sum())
        if inverted:
            raise SimulationUnstable(f"{inverted} tetrahedra of the object inverted")
        c = v.mean(axis=0)
        if c[2] < self.layout["mid_z"] - max_drop or np.hypot(c[0], c[1]) > max_radius:
            raise SimulationUnstable("the object was ejected from the hand")


class _SimulatedHand(Hand):
    """What the simulated hands share: position servos on MuJoCo actuators named after the fingers."""

    has_wrist = True
    force_unit = "N"  # contact force from MuJoCo's contacts
    contact_threshold = 0.02  # (N)
    overload_threshold = 25.0  # (N)
    JOINT_PER_RAD = 1.0  # actuator units per radian of the interface

    def __init__(self, sim):
        self.sim = sim
        self._target = np.zeros(len(self.finger_names))

    def initialize(self):
        self._target = np.zeros(len(self.finger_names))
        self._apply()

    def set_yaw(self, yaw_rad):
        """Turn the hand about the palm normal (world frame, counter-clockwise from above, radians)."""
        self.sim.data.ctrl[self.sim.actuator["yaw"]] = float(yaw_rad)

    def move_fingers(self, targets_rad, incremental=False):
        t = np.asarray(targets_rad, float)
        if t.shape != (len(self.finger_names),):
            raise InvalidInput(f"this hand takes {len(self.finger_names)} finger targets "
                               f"({', '.join(self.finger_names)}), got shape {t.shape}")
        self._target = np.clip(self._target + t if incremental else t, *self.FINGER_RANGE)
        self._apply()
        return self._target.copy()

    def _apply(self):
        for f, q in zip(self.finger_names, self._target):
            self.sim.data.ctrl[self.sim.actuator[f]] = q * self.JOINT_PER_RAD

    def _fingers(self):
        return self.sim.finger_angles() / self.JOINT_PER_RAD

    def _spread(self):
        return float("nan")

    def read(self):
        return HandState(finger_rad=self._fingers(), spread_rad=self._spread(), force=self.sim.finger_forces(),
                         torque=self.sim.finger_torques())

    @property
    def target(self):
        return self._target.copy()

    def stop(self):
        """Hold the fingers where they are."""
        self._target = np.clip(self._fingers(), *self.FINGER_RANGE)
        self._apply()

    def close(self):
        self.stop()


class SimHand(_SimulatedHand):
    """The simulated BH-262: one implementation of :class:`shapegrasp.drivers.Hand`.

    Positions are radians in Barrett's conventions, as the BH8-262
    driver's: finger proximal joints 0-140 deg from Barrett's zero (the
    link in the palm plane, pointing outward; positive closes), spread
    0-180 deg (``phi = pi - spread``; F1 counter-clockwise of F3 seen from
    above), yaw the wrist rotation about the palm normal (world frame,
    counter-clockwise seen from above). See :mod:`shapegrasp.kinematics.bh8`.
    """

    def set_spread(self, spread_rad):
        spread = float(np.clip(spread_rad, *self.SPREAD_RANGE))
        self.sim.data.ctrl[self.sim.actuator["spread"]] = spread  # the F1_spread joint is Barrett's theta_k1

    def _spread(self):
        return float(self.sim.data.joint("F1_spread").qpos[0])


class SimJaw(_SimulatedHand):
    """The simulated parallel-jaw gripper: the same :class:`shapegrasp.drivers.Hand` interface.

    A pad's "angle" is its closing travel in radian-equivalents: travel (mm)
    over ``MM_PER_RAD``, the BH-262 fingertip's travel per radian of its
    proximal joint near contact (``experiment.PX_PER_RAD_MM``, in mm). So the
    loop's speeds (rad/s), stall lag and the Jacobian's starting model mean
    the same fingertip motion on both hands: 0.15 rad/s approach is 21 mm/s.
    ``FINGER_RANGE`` is the pads' travel, 0 (open, 40 mm from the palm
    centre) to 38 mm (closed, 2 mm), i.e. 0 .. 0.271 rad. Yaw turns the
    hand as :meth:`SimHand.set_yaw`; there is no spread.
    """

    finger_names = ("A", "B")
    MM_PER_RAD = 140.0  # (mm/rad) pad travel per radian-equivalent
    TRAVEL_M = 0.038  # (m) slide range: pad face 40 mm .. 2 mm from the palm centre
    FINGER_RANGE = (0.0, 1e3 * TRAVEL_M / MM_PER_RAD)  # (rad-equivalent)
    JOINT_PER_RAD = MM_PER_RAD / 1e3  # (m of slide per rad-equivalent)

    def set_spread(self, spread_rad):
        raise InvalidInput("the parallel-jaw gripper has no spread: its configuration is the yaw alone")


class SimCamera(Source):
    """Frames from the overhead camera; each read advances one frame period.

    One implementation of the camera sources (:mod:`shapegrasp.cameras`).
    """

    def __init__(self, sim):
        self.sim = sim
        self._start_step = None  # the step of the first read: frames are timed from there
        self._frames = 0

    def read(self):
        """Step the physics to the next frame time and render: ``(t, frame)``.

        Frames come at ``frame_rate`` on average: the number of physics
        steps per frame alternates (6 or 7 at 5 ms and 30 Hz) so that frame
        ``k`` is the step nearest to ``k / frame_rate``.
        """
        return self.advance(), self.sim.render()

    def advance(self):
        """Step the physics to the next frame time (see :meth:`read`); returns that time (s)."""
        cfg = self.sim.config
        now = int(round(self.sim.time / cfg.timestep))
        if self._start_step is None:
            self._start_step = now
        self._frames += 1
        target = self._start_step + int(round(self._frames / (cfg.frame_rate * cfg.timestep)))
        self.sim.step(max(target - now, 1))
        return self.sim.time

    def peek(self):
        """Render without advancing time."""
        return self.sim.time, self.sim.render()


class MujocoScene:
    """The simulated task behind the scene interface the task runner uses.

    Attributes: ``sim``, ``hand`` (:class:`SimHand`, or :class:`SimJaw`
    with ``hand="parallel-jaw"``), ``camera``
    (:class:`SimCamera`), ``px_per_mm``, ``palm_center_px``, ``frame_size``
    and ``timers``; methods ``settle(seconds)``, ``check()`` and
    ``object_click_px()``.
    """

    name = "mujoco"

    def __init__(self, obj, config=SimConfig(), rng=None, hand_pose=None, hand="barrett"):
        self.sim = Simulation(obj, config, rng=rng, hand_pose=hand_pose, hand=hand)
        self.hand = SimHand(self.sim) if self.sim.rig.spread else SimJaw(self.sim)
        self.hand.initialize()
        self.camera = SimCamera(self.sim)
        self.px_per_mm = self.sim.px_per_m / 1e3
        self.palm_center_px = tuple(float(v) for v in self.sim.world_to_pixel([[0.0, 0.0]])[0])
        self.frame_size = (config.width, config.height)
        self.frame_rate = config.frame_rate
        self.layout = self.sim.layout

    @property
    def timers(self):
        return self.sim.timers

    def reset_timers(self):
        self.sim.reset_timers()

    def settle(self, seconds):
        self.sim.step(max(int(round(seconds / self.sim.config.timestep)), 1))

    def check(self):
        self.sim.check()

    def object_click_px(self):
        return tuple(float(v) for v in self.sim.world_to_pixel(self.sim.object_centroid()[None, :2])[0])
