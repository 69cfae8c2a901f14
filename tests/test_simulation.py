"""Simulation tests: coarse meshes and short runs, so the suite stays fast."""

import json

import numpy as np
import pytest

from common import finger_columns, log_columns
from shapegrasp import soft_objects
from shapegrasp.errors import InvalidInput, NoValidGrasp, SimulationUnstable
from shapegrasp.experiment import run_simulation
from shapegrasp.kinematics import bh8
from shapegrasp.shaping import LoopConfig, shape
from shapegrasp.simulation import SimCamera, SimHand, Simulation

pytestmark = pytest.mark.slow  # MuJoCo runs: selected out with -m "not slow"; make test runs them

COARSE = {"mesh_size": 0.01}  # about 130 vertices: fast, still stable
FAST = {"material": COARSE, "video": False}


@pytest.fixture(scope="module")
def sponge_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sponge")
    # the default mesh: on the coarse one (COARSE) the rounded fingertips' side contact leaves seed 3 at 0.56
    summary = run_simulation(duration=5.0, out=out, seed=3, video=True)
    return out, summary


@pytest.mark.parametrize("name", soft_objects.names())
def test_every_object_compiles_with_positive_tetrahedra(name):
    obj = soft_objects.load(name, mesh_size=0.01)
    vertices, tets = soft_objects.tetrahedralize(obj.outline, obj.thickness, obj.mesh_size, obj.layers)
    v = vertices[tets]
    vol = np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), v[:, 3] - v[:, 0])
    assert (vol > 0).all()
    sim = Simulation(obj, rng=0)
    assert sim.model.nflex == 1 and sim.spec.flexes[0].elastic3d == 1  # Neo-Hookean switched on
    assert sim.model.nu == 5
    frame = sim.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    b, g, r = frame[240, 320].astype(int)
    assert r > 150 and g > 60 and b < 90  # the object's warm colour at the centre


def test_mask_silhouette_object(tmp_path):

    from common import SHAPES

    obj = soft_objects.load(SHAPES / "1.png", mesh_size=0.01)
    assert obj.name == "1" and 0.02 < obj.radius < 0.06
    Simulation(obj, rng=0).step(10)


def test_unknown_object_and_bad_material():
    with pytest.raises(InvalidInput, match="not a valid object"):
        soft_objects.load("banana")
    with pytest.raises(InvalidInput, match="poisson"):
        soft_objects.load("sponge-disk", poisson=0.7)
    with pytest.raises(InvalidInput, match="not a valid object"):
        run_simulation("banana", duration=0.1)


def test_unreachable_target_is_a_clear_error(tmp_path):
    # a target larger than the object everywhere: fingers cannot pull
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    big = np.column_stack([320 + 150 * np.cos(t), 240 + 150 * np.sin(t)])
    (tmp_path / "big.json").write_text(json.dumps(big.tolist()))
    with pytest.raises(NoValidGrasp) as err:
        run_simulation(target=tmp_path / "big.json", duration=0.5, **FAST)
    assert err.value.reason == "no_reduction"
    with pytest.raises(InvalidInput, match="target spec"):
        run_simulation(target="dent:depth=3", duration=0.5, **FAST)


def test_fingers_move_along_their_lines():
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0)
    hand = SimHand(sim)
    yaw, phi = np.deg2rad(20.0), np.deg2rad(120.0)
    hand.set_yaw(yaw)
    hand.set_spread(np.pi - phi)
    sim.step(300)
    lines = bh8.finger_lines(yaw, phi)
    hand.move_fingers([0.12, 0.12, 0.02])
    misses = {f: [] for f in ("F1", "F2", "F3")}
    for _ in range(40):
        sim.step(5)
        if sim.finger_forces().max() > 0:
            break
        for f in misses:
            tip = sim.data.body(f"{f}_distal").xpos[:2]
            point, direction = lines[f]
            rel = tip - point
            misses[f].append(abs(rel[0] * direction[1] - rel[1] * direction[0]))
    for f, m in misses.items():
        assert len(m) > 5 and max(m) < 1e-3, f  # within 1 mm of the modelled line


def test_same_seed_same_result():
    a = run_simulation(duration=0.6, seed=7, **FAST)
    b = run_simulation(duration=0.6, seed=7, **FAST)
    for s in (a, b):
        for key in ("wall_seconds", "loop_wall_seconds", "real_time_factor", "timings_s", "mujoco_warnings",
                    "selection_ms"):
            s.pop(key)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_short_sponge_run_puts_the_fingers_on_the_dents_and_halves_the_global_error(sponge_run):
    out, s = sponge_run
    assert s["final_global_mse"] <= 0.5 * s["initial_global_mse"]
    if s["stop_reason"] == "converged":
        assert s["final_global_mse"] < s["initial_global_mse"]
    # the default target's dents are Gaussians of 20 deg sigma at 30, 150 and 270 deg: a pad is on one within
    # half a sigma of its centre (88% of its depth there); the balanced grasps touch 7-10 deg off the centres
    for f in s["grasp"]["grasp"]["fingers"]:
        assert min(abs((f["theta_deg"] - a + 180) % 360 - 180) for a in (30, 150, 270)) <= 10.0
    for name in ("fig4_profiles.png", "fig5_sequence.png", "fig6_errors.png", "run.mp4", "summary.json", "log.csv"):
        assert (out / name).stat().st_size > 1000, name
    saved = json.loads((out / "summary.json").read_text())
    for key in ("grasp", "initial_global_mse", "final_global_mse", "final_finger_errors", "stop_reason",
                "sim_seconds", "wall_seconds", "real_time_factor"):
        assert key in saved
    assert set(saved["final_finger_errors"]) == {"F1", "F2", "F3"}
    assert not list(out.glob(".tmp-*"))


def test_video_has_the_run_frames(sponge_run):
    import cv2

    out, s = sponge_run
    cap = cv2.VideoCapture(str(out / "run.mp4"))
    frames = []
    ok, frame = cap.read()
    while ok:
        frames.append(frame)
        ok, frame = cap.read()
    cap.release()
    assert len(frames) == s["frames"] and frames[0].shape == (480, 640, 3)
    # annotated: the finger lines' colours are drawn on the frames
    blue_line = (frames[-1][:, :, 0] > 150) & (frames[-1][:, :, 2] < 80)
    assert blue_line.sum() > 50


@pytest.mark.parametrize(
    "loop, reason",
    [
        ({"duration": 0.4}, "time_limit"),
        ({"max_force": 0.005}, "force_limit"),
        ({"max_drift_px": 0.05}, "off_centre"),
        ({"stall_rad": 0.0005, "stall_frames": 2, "contact_force": 0.001}, "finger_stall"),
    ],
)
def test_stop_conditions_save_results(tmp_path, loop, reason):
    s = run_simulation(duration=loop.pop("duration", 3.0), loop=LoopConfig(**loop), out=tmp_path, **FAST)
    assert s["stop_reason"] == reason, s["stop_message"]
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["stop_reason"] == reason and saved["frames"] == s["frames"] >= 1
    assert (tmp_path / "fig6_errors.png").is_file() and (tmp_path / "log.csv").is_file()


class _Faulty:
    """Wraps the simulated camera and injects a fault at the `at`-th frame."""

    def __init__(self, camera, sim, fault, at=6):
        self.camera, self.sim, self.fault, self.at, self.n = camera, sim, fault, at, 0

    def read(self):
        self.n += 1
        if self.n == self.at:
            if self.fault == "nan":
                self.sim.data.qvel[-5:] = np.nan  # an instability, injected
            elif self.fault == "interrupt":
                raise KeyboardInterrupt
        t, frame = self.camera.read()
        if self.fault == "blind" and self.n >= self.at:
            frame = np.zeros_like(frame)
        return t, frame


@pytest.mark.parametrize("fault, reason", [("nan", "unstable"), ("blind", "object_lost"), ("interrupt", "interrupted")])
def test_injected_faults_stop_and_save(tmp_path, fault, reason):
    s = run_simulation(duration=3.0, out=tmp_path, wrap_camera=lambda cam, scene: _Faulty(cam, scene.sim, fault),
                       **FAST)
    assert s["stop_reason"] == reason
    assert s["frames"] >= 4  # the frames before the fault are kept
    assert json.loads((tmp_path / "summary.json").read_text())["stop_reason"] == reason


def test_inverted_elements_are_detected():
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0)
    sim.check()
    # push one vertex of a tetrahedron 5 cm down, through the slab: its tetrahedra invert
    k = sim._tets[0, 3]
    body = sim.model.flex_vertbodyid[k]
    adr = sim.model.jnt_qposadr[sim.model.body_jntadr[body]]
    sim.data.qpos[adr : adr + 3] -= [0.0, 0.0, 0.05]
    sim.mujoco.mj_kinematics(sim.model, sim.data)
    sim.mujoco.mj_flex(sim.model, sim.data)
    with pytest.raises(SimulationUnstable, match="inverted"):
        sim.check()


def test_shaping_loop_holds_fingers_after_a_stop():
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0)
    hand, camera = SimHand(sim), SimCamera(sim)

    from shapegrasp.experiment import parse_target
    from shapegrasp.segmentation import extract_object
    from shapegrasp.selection import select_grasp

    sim.step(100)
    _, frame = camera.peek()
    region = extract_object(frame, (320, 240))
    grasp = select_grasp(region.contour, parse_target("dent:at=30/150/270,depth=12,width=20", region.contour,
                                                      region.centroid), center=region.centroid, method="paper")
    result = shape(camera, hand, grasp, LoopConfig(duration=0.3))
    assert result.stop_reason == "time_limit"
    np.testing.assert_allclose(hand.target, np.clip(sim.finger_angles(), 0, None), atol=1e-9)


def test_paper_result_2_stiff_ball_with_a_misaligned_finger():
    # The paper's ball: stiffer foam, F3 not aligned; the ball is pushed off
    # centre and the global error, as the paper measures it (on rays from the
    # initial centroid, the fixed frame), rises instead of falling.
    s = run_simulation("foam-ball", "dent:at=30/150/270,depth=10,width=20", duration=6.0, method="paper",
                       misalign_deg=(0, 0, 20), material={"friction": 0.1}, video=False)
    assert s["final_global_mse_fixed"] > s["initial_global_mse"]
    assert s["final_drift_px"] > 4.0
    assert s["stop_reason"] in {"force_limit", "off_centre", "finger_stall", "no_progress", "time_limit"}


def test_simulate_with_a_setup_made_on_its_first_frame(tmp_path):
    from shapegrasp.experiment import parse_target
    from shapegrasp.segmentation import extract_object, read_image
    from shapegrasp.tasksetup import TaskSetup, load_setup, save_setup

    first = run_simulation(duration=0.2, out=tmp_path / "a", **FAST)
    frame = read_image(tmp_path / "a" / "first_frame.png")
    region = extract_object(frame, (320, 240))
    desired = parse_target("dent:at=90/210/330,depth=12,width=20", region.contour, region.centroid)
    save_setup(TaskSetup(point=(320.0, 240.0), desired=desired, selection={"tolerance_deg": 4.0}), tmp_path / "s.json")
    s = run_simulation(duration=0.3, setup=load_setup(tmp_path / "s.json"), **FAST)
    assert s["target"] == "setup file" and s["frames"] >= 5
    assert first["grasp"] != s["grasp"]


def test_camera_frames_come_at_the_frame_rate():
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0)
    sim.step(37)  # whatever happened before the first frame
    camera = SimCamera(sim)
    times = [camera.read()[0] for _ in range(31)]
    assert times[-1] - times[0] == pytest.approx(1.0, abs=1e-9)
    assert max(np.diff(times)) - min(np.diff(times)) <= 0.0051  # 6 or 7 steps of 5 ms


def test_regrasp_opens_only_clear_of_the_object_and_closes_to_the_new_ready_pose():
    from shapegrasp import hands
    from shapegrasp.experiment import _first_view, _regrasp_in_scene, clear_angles, parse_target, ready_angles
    from shapegrasp.experiment import DEFAULT_TARGET, make_scene
    from shapegrasp.simulation import SimConfig

    scene = make_scene("mujoco", soft_objects.load("sponge-disk", **COARSE), SimConfig(), 0)
    _, region = _first_view(scene, {})
    desired = parse_target(DEFAULT_TARGET, region.contour, region.centroid)
    model = hands.load("barrett")
    grasp, paths = _regrasp_in_scene(scene, model, region.contour, desired,
                                     {"step_deg": None, "min_spread_deg": 90.0}, preshape=True)
    q = scene.hand.read().finger_rad
    np.testing.assert_allclose(q, ready_angles(grasp, paths, scene.px_per_mm), atol=0.02)
    assert (q > 0.8).all()  # nowhere near flat (0); a contact of the 35 mm sponge is at 1.19-1.4 rad
    assert (q[:2] > clear_angles(35.0)[:2]).all()  # F1 and F2 closer than the pose the turn needed
    assert not (scene.hand.read().force > scene.hand.contact_threshold).any()  # not touching yet


def test_a_barrett_regrasp_opens_the_fingers_and_watches_before_choosing(tmp_path):
    # MuJoCo's BH-262 opens flat (Barrett's 0) before the next grasp is chosen on the relaxed sponge; measured:
    # 2 grasps, 17 frames of phase 'open', 67.6 -> 37.7 px^2 on the default mesh (coarse here)
    s = run_simulation(target="circle:scale=0.85", duration=14.0, max_regrasps=1, out=tmp_path, **FAST)
    assert len(s["grasps"]) == 2, s["stop_message"]
    log = log_columns(tmp_path / "log.csv")
    phase, index, q = log["phase"], log["grasp_index"], finger_columns(log, "finger_rad")
    opening = np.flatnonzero(phase == "open")
    assert opening.size >= 10 and (index[opening] == 0).all()
    assert np.abs(q[opening[-1]]).max() <= 0.05 or opening.size >= 55  # open, or the 2 s cap
    assert (index[opening[-1] + 1:] == 1).all()
    assert s["best_global_mse"] < s["initial_global_mse"]


def test_the_slabs_support_height_is_a_setting():
    from shapegrasp.simulation import TIP_ABOVE_MIDPLANE, SimConfig, build_scene

    obj = soft_objects.load("sponge-disk", **COARSE)
    default = build_scene(obj, SimConfig(), rng=0)[1]
    lower = build_scene(obj, SimConfig(tip_above_midplane=TIP_ABOVE_MIDPLANE + 0.004), rng=0)[1]
    assert default["mid_z"] - lower["mid_z"] == pytest.approx(0.004)  # the blocks 4 mm lower
    assert default["top_z"] - lower["top_z"] == pytest.approx(0.004)
    for bad in (-0.001, 0.05, float("nan"), "0.01", None, True, False):
        with pytest.raises(InvalidInput, match=r"tip_above_midplane must be a number in \[0, 0.03\] m, got"):
            SimConfig(tip_above_midplane=bad)
    assert SimConfig(tip_above_midplane=np.float32(0.015)).tip_above_midplane == pytest.approx(0.015)
    assert SimConfig(tip_above_midplane=np.int64(0)).tip_above_midplane == 0.0
