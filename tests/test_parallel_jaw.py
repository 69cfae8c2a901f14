"""The parallel-jaw gripper in the MuJoCo scene: the second hand, end to end."""

import json

import numpy as np
import pytest

from shapegrasp import hands, soft_objects
from shapegrasp.cli import main
from shapegrasp.errors import InvalidInput
from shapegrasp.experiment import PX_PER_RAD_MM, replay, run_simulation
from shapegrasp.simulation import SimConfig, SimJaw, Simulation

pytestmark = pytest.mark.slow  # MuJoCo runs

COARSE = {"mesh_size": 0.01}
PAD_HALF_THICKNESS = 0.005  # (m) parallel_jaw.xml


def _pad_faces(sim):
    """Each pad's contact-face centre at the slab mid-plane, in the top view (m)."""
    out = []
    for pad in ("A_pad", "B_pad"):
        g = sim.data.geom(pad)
        rot = g.xmat.reshape(3, 3)
        h = (sim.layout["mid_z"] - g.xpos[2] + PAD_HALF_THICKNESS * rot[2, 0]) / rot[2, 2]
        out.append((g.xpos + rot @ [-PAD_HALF_THICKNESS, 0.0, h])[:2])
    return np.array(out)


def test_pads_move_along_their_modelled_rays():
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0, hand="parallel-jaw")
    assert sim.model.nu == 3  # yaw, A, B
    for pad in ("A_pad", "B_pad"):  # centred where the BH-262's fingertips meet the slab, 8 mm above its mid-plane
        assert abs(sim.data.geom(pad).xpos[2] - sim.layout["mid_z"] - 0.008) < 1e-3
    hand = SimJaw(sim)
    hand.initialize()
    yaw_img = -35.0  # image angle of pad A
    yaw_world = -np.deg2rad(yaw_img)
    hand.set_yaw(yaw_world)
    sim.step(300)
    model = hands.load("parallel-jaw")
    palm = sim.world_to_pixel([[0.0, 0.0]])[0]
    k = sim.px_per_m / 1e3
    rays = model.rays([[yaw_img]], palm, k)
    dirs = np.deg2rad(rays.direction_deg[0])
    u = np.column_stack([np.cos(dirs), np.sin(dirs)])
    misses, along = [], []
    for _ in range(60):  # closing at the loop's approach speed, 0.15 rad/s (21 mm/s)
        hand.move_fingers([0.15 * 0.025] * 2, incremental=True)
        sim.step(5)
        if sim.finger_forces().max() > 0:
            break
        faces = sim.world_to_pixel(_pad_faces(sim))
        rel = faces - palm
        misses.append(np.abs(rel[:, 0] * u[:, 1] - rel[:, 1] * u[:, 0]))
        s_px = np.einsum("ij,ij->i", rel, u)
        s_model = rays.travel_px[:, 1] - hand.read().finger_rad * PX_PER_RAD_MM * k  # open minus travel
        along.append(np.abs(s_px - s_model))
    assert len(misses) > 5
    assert np.max(misses) < 0.5  # px (0.17 mm) off the modelled ray
    assert np.max(along) < 0.5  # px: the travel maps to the modelled surface position
    assert sim.finger_forces().max() > 0  # and they reached the object


def test_jaw_interface_and_bad_input():
    assert SimJaw.MM_PER_RAD == PX_PER_RAD_MM  # the loop's speeds mean the same fingertip motion
    assert SimJaw.FINGER_RANGE[1] * SimJaw.MM_PER_RAD == pytest.approx(np.ptp(hands.load("parallel-jaw").TRAVEL_MM))
    sim = Simulation(soft_objects.load("sponge-disk", **COARSE), rng=0, hand="parallel-jaw")
    hand = SimJaw(sim)
    with pytest.raises(InvalidInput, match="no spread"):
        hand.set_spread(1.0)
    with pytest.raises(InvalidInput, match="2 finger targets"):
        hand.move_fingers([0.1, 0.1, 0.1])
    assert hand.move_fingers([1.0, -1.0]).tolist() == list(SimJaw.FINGER_RANGE[::-1])  # clipped to the travel
    state = hand.read()
    assert state.finger_rad.shape == state.force.shape == (2,)
    with pytest.raises(InvalidInput, match="not a valid simulated hand"):
        Simulation(soft_objects.load("sponge-disk", **COARSE), hand="gripper")
    with pytest.raises(InvalidInput, match="misalign"):
        Simulation(soft_objects.load("sponge-disk", **COARSE), SimConfig(misalign_deg=(2.0, 0.0, 0.0)),
                   hand="parallel-jaw")
    with pytest.raises(InvalidInput, match="Barrett hand only"):
        run_simulation(hand="parallel-jaw", method="paper", duration=0.5, material=COARSE, video=False)
    with pytest.raises(InvalidInput, match="fake back end models the Barrett hand only"):
        run_simulation(hand="parallel-jaw", backend="fake", duration=0.5, material=COARSE, video=False)


def test_short_jaw_run_reduces_the_global_error(tmp_path):
    s = run_simulation(hand="parallel-jaw", target="dent:at=30/210,depth=8,width=20", duration=3.0, out=tmp_path,
                       material=COARSE, video=False)
    assert s["hand"] == s["grasp"]["grasp"]["hand"] == "parallel-jaw"
    assert abs((s["config"]["yaw_deg"] - 30.0 + 90.0) % 180.0 - 90.0) < 5.0  # the pads on the two dents
    assert s["stop_reason"] == "converged", s["stop_message"]
    assert s["final_global_mse"] <= 0.5 * s["initial_global_mse"]
    assert set(s["final_finger_errors"]) == {"A", "B"}
    assert all(abs(e) < 2.0 for e in s["final_finger_errors"].values())
    for name in ("fig4_profiles.png", "fig5_sequence.png", "fig6_errors.png", "summary.json", "log.csv"):
        assert (tmp_path / name).stat().st_size > 1000, name
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    assert {"error_px_A", "error_px_B", "force_A", "force_B"} <= set(header) and "error_px_F3" not in header
    assert json.loads((tmp_path / "summary.json").read_text())["config"] == s["config"]
    from shapegrasp.recording import read_log

    log = read_log(tmp_path / "rosbag")
    assert log.finger_names == ["A", "B"] and len(log.rows) == s["frames"]
    again = replay(tmp_path / "rosbag", out=tmp_path / "replayed")  # the grasp selected again with the jaw
    assert again["grasp"] == s["grasp"] and again["final_global_mse"] == pytest.approx(s["final_global_mse"])
    assert (tmp_path / "replayed" / "fig6_errors.png").is_file()


def test_jaw_regrasps_onto_the_other_two_dents():
    # four dents, two pads: the second grasp turns the jaw by 90 deg
    s = run_simulation(target="dent:at=0/90/180/270,depth=8,width=20", hand="parallel-jaw", duration=8.0,
                       max_regrasps=1, material=COARSE, video=False)
    yaws = [g["config"]["yaw_deg"] for g in s["grasps"]]
    assert len(yaws) == 2 and abs(((yaws[1] - yaws[0]) % 180.0) - 90.0) < 5.0
    assert s["stop_reason"] == "converged", s["stop_message"]  # not "limit": no jump after the regrasp's settle
    assert s["final_global_mse"] < 0.8 * s["initial_global_mse"]


def test_cli_simulate_with_the_jaw(tmp_path, capsys):
    out = tmp_path / "jaw"
    code = main(["simulate", "--hand", "parallel-jaw", "--target", "dent:at=120/300,depth=8,width=20",
                 "--duration", "1", "--no-video", "--json", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary["hand"] == "parallel-jaw" and set(summary["config"]) == {"yaw_deg"}
    assert summary["final_global_mse"] < summary["initial_global_mse"]
    assert (out / "summary.json").is_file()
    code = main(["simulate", "--hand", "parallel-jaw", "--method", "paper", "--duration", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "Barrett hand only" in err and len(err.strip().splitlines()) == 1
