"""The shaping loop on the fast fake scene (no MuJoCo): pose tracking, every stop reason, regrasp."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from common import finger_columns, log_columns, rotate
from shapegrasp.errors import EndOfStream, InvalidInput, SimulationUnstable
from shapegrasp.experiment import REGRASP_NEW_DEG, replay, run_simulation
from shapegrasp.recording import read_log
from shapegrasp.shaping import FingerPath, LoopConfig, StopReason
from shapegrasp.tracking import Pose, Tracker

DENTS = "dent:at=30/150/270,depth=12,width=20"


def fake(target=DENTS, obj="sponge-disk", duration=6.0, **kwargs):
    return run_simulation(obj, target, backend="fake", duration=duration, seed=kwargs.pop("seed", 0), video=False,
                          **kwargs)


class Wrapped:
    """A camera that changes the frames after `after` seconds."""

    def __init__(self, camera, after, change):
        self.camera, self.after, self.change = camera, after, change
        self.t0 = None

    def read(self):
        t, frame = self.camera.read()
        self.t0 = t if self.t0 is None else self.t0
        return t, (self.change(frame) if t - self.t0 >= self.after else frame)

    def peek(self):
        return self.camera.peek()


def _raise(exc):
    def change(frame):
        raise exc

    return change


@pytest.mark.parametrize("dx, dy, angle", [(0.0, 0.0, 0.0), (6.0, -3.0, 0.0), (2.0, 4.0, 7.0), (-5.0, 1.0, -12.0)])
def test_tracker_recovers_a_rigid_motion_despite_dents(dx, dy, angle):
    c = np.array([100.0, 100.0])
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    initial = c + np.column_stack([55 * np.cos(t), 38 * np.sin(t)])  # not round: the rotation is observable
    moved = rotate(initial, c, angle) + (dx, dy)
    moved = np.asarray(moved)
    # the fingers dent the current contour at one place: trimmed matching ignores it
    bump = np.exp(-0.5 * (np.hypot(*(moved - moved[0]).T) / 6.0) ** 2)
    moved = moved - 5.0 * bump[:, None] * (moved - c) / np.hypot(*(moved - c).T)[:, None]
    tracker = Tracker(initial, c)
    pose = tracker.pose
    for _ in range(3):  # a few frames, each from the previous pose
        pose = tracker.update(moved)
    assert pose.dx == pytest.approx(dx, abs=0.6) and pose.dy == pytest.approx(dy, abs=0.6)
    assert pose.angle_deg == pytest.approx(angle, abs=0.8)
    back = Pose(pose.dx, pose.dy, pose.angle_deg, tuple(c))
    np.testing.assert_allclose(back.invert(back.apply(initial)), initial, atol=1e-9)


def test_demo_task_on_the_fake_scene_halves_the_error_and_tells_the_truth():
    s = fake()
    assert s["final_global_mse"] <= 0.5 * s["initial_global_mse"]
    assert s["stop_reason"] in {r.value for r in StopReason}
    if s["stop_reason"] == "converged":
        assert s["final_global_mse"] < s["initial_global_mse"]
    for key in ("final_iou", "final_chamfer_mm", "final_rotation_deg", "final_drift_px", "thresholds"):
        assert s[key] is not None, key
    assert 0.0 < s["final_iou"] <= 1.0


@pytest.mark.parametrize("target", ["ellipse:aspect=0.8", "circle:scale=0.85", "rounded-rectangle:aspect=0.8,radius=0.4"])
def test_converged_never_means_worse(target):
    for controller in ("pid", "jacobian"):
        s = fake(target, controller=controller)
        if s["stop_reason"] == "converged":
            assert s["final_global_mse"] < s["initial_global_mse"], (target, controller)


def test_rotation_and_drift_limits_stop_the_loop():
    free = fake()  # the run's own drift and turn, under the default limits
    assert free["stop_reason"] not in ("rotated", "off_centre")
    assert free["max_rotation_deg"] > 0 and free["max_drift_px"] > 0
    # limits below what the run reaches stop it
    assert fake(loop=LoopConfig(max_rotation_deg=free["max_rotation_deg"] / 2))["stop_reason"] == "rotated"
    assert fake(loop=LoopConfig(max_drift_px=free["max_drift_px"] / 2))["stop_reason"] == "off_centre"


def test_a_shape_that_gets_worse_is_diverging_and_the_fingers_go_back_to_the_best_state(tmp_path):
    # from 2 s on the camera sees the object swell: the global error rises above its best
    kernel = np.ones((9, 9), np.uint8)

    def swell(frame):
        return cv2.dilate(frame, kernel)

    s = fake(duration=8.0, out=tmp_path, wrap_camera=lambda cam, scene: Wrapped(cam, 2.0, swell),
             loop=LoopConfig(diverge_frames=10))
    assert s["stop_reason"] == "diverging"
    log = log_columns(tmp_path / "log.csv")
    phase, mse, cmd = log["phase"], log["global_mse"], finger_columns(log, "command_rad")
    assert (phase == "restore").any()
    shaping = np.flatnonzero(phase == "shape")
    best = shaping[np.argmin(mse[shaping])]
    np.testing.assert_allclose(cmd[phase == "restore"][-1], cmd[best], atol=1e-6)


@pytest.mark.parametrize("change, reason", [
    (lambda f: np.full_like(f, 235), "object_lost"),
    (_raise(EndOfStream("no more frames")), "camera_ended"),
    (_raise(SimulationUnstable("NaN")), "unstable"),
    (_raise(KeyboardInterrupt()), "interrupted"),
])
def test_faults_are_stop_reasons(change, reason):
    s = fake(duration=4.0, wrap_camera=lambda cam, scene: Wrapped(cam, 1.5, change))
    assert s["stop_reason"] == reason and s["frames"] > 10


def test_time_limit():
    s = fake(duration=0.5)
    assert s["stop_reason"] == "time_limit" and s["sim_seconds"] == pytest.approx(0.5, abs=0.05)


def test_regrasp_opens_reselects_and_is_logged(tmp_path):
    # a uniform shrink asks for more than three pushes can give: the fingers settle with the error still high
    s = fake("circle:scale=0.85", duration=12.0, max_regrasps=1, loop=LoopConfig(regrasp_above=0.3),
             out=tmp_path / "run")
    assert len(s["grasps"]) == 2, s["stop_reason"]
    assert s["grasps"][1]["config"] != s["grasps"][0]["config"]
    # the log holds both grasps, the second when it was made, with its configuration
    data = read_log(tmp_path / "run" / "rosbag")
    assert [dict(zip(g["config_names"], g["config_values"])) for g in data.grasps] == [
        g["config"] for g in s["grasps"]]
    assert len(data.grasps[1]["path_xy"]) == 12  # open and closed ends of 3 fingers
    # replay gives the live summary back, the thresholds and both grasps included
    replayed = replay(tmp_path / "run" / "rosbag", tmp_path / "replay")
    for key, value in s.items():
        assert replayed[key] == value, key


def test_diverging_with_a_regrasp_left_goes_back_then_tries_another_grasp(tmp_path):
    # from 2 s to 5 s the camera sees the object swell: this grasp diverges, its best state looks no better (the
    # swell goes on), and the next grasp is a new configuration
    kernel = np.ones((9, 9), np.uint8)
    s = fake(duration=8.0, out=tmp_path, max_regrasps=1, loop=LoopConfig(diverge_frames=10),
             wrap_camera=lambda cam, scene: Wrapped(cam, 2.0, lambda f: cv2.dilate(f, kernel)
                                                    if scene.time < 5.0 else f))
    assert len(s["grasps"]) == 2, s["stop_reason"]
    first, second = (g["config"] for g in s["grasps"])
    assert max(abs(first[k] - second[k]) for k in first) >= REGRASP_NEW_DEG == 30.0  # not the grasp that diverged
    log = log_columns(tmp_path / "log.csv")
    index = log["grasp_index"]
    restore = np.flatnonzero(log["phase"] == "restore")[0]
    assert index[restore] == 0 and 1 in index[restore:]  # back to the best state, then the second grasp


def test_paper_grasps_run_on_the_real_finger_lines_too():
    s = fake(method="paper", seed=1)  # at seed 0 the paper finds no triplet within 2 deg on the fake's contour
    assert s["method"] == "paper" and s["stop_reason"] in {r.value for r in StopReason}
    assert "miss_mm" in s["alignment"]


def _finger_bar(frame):
    """A finger-coloured bar 14 px wide across the whole frame and the object, clear of the fingers' contacts."""
    out = frame.copy()
    grey = np.median(frame[:20, :20].reshape(-1, 3), axis=0) + 60  # the fake fingertips' grey, over the background
    y = frame.shape[0] // 2 - 20  # the demo grasp's contacts are at y = 136 and 292
    out[y - 7 : y + 7] = grey.astype(np.uint8)
    return out


def _shadow(frame):
    """The left part of the frame, up to the object's centre, half as bright: a shadow across its edge."""
    out = frame.copy()
    x = frame.shape[1] // 2
    out[:, :x] = (out[:, :x] * 0.5).astype(np.uint8)
    return out


@pytest.mark.parametrize("occluder", [_finger_bar, _shadow], ids=["finger", "shadow"])
def test_a_finger_or_shadow_across_the_object_neither_splits_nor_swallows_it(tmp_path, occluder):
    # only the camera's image changes, from 1 s on: the tracked object (the previous region as the prior)
    # keeps its contour, so the loop measures what it measured without the occluder, frame after frame.
    # Measured before: segmenting each frame afresh at the click lost the object within a frame (split by
    # the bar, or halved by the shadow); tracking without keeping what an occluder over the core hides lost
    # it to the bar within 7 frames (the edge under the bar eaten a step a frame until the core split).
    # never converged nor stopped in the 3 s: every frame of both runs is compared
    loop = LoopConfig(tolerance_px=0.05, diverge_frames=1000, progress_s=100.0)
    clean = fake(duration=3.0, out=tmp_path / "clean", loop=loop)
    covered = fake(duration=3.0, out=tmp_path / "covered", loop=loop,
                   wrap_camera=lambda cam, scene: Wrapped(cam, 1.0, occluder))
    assert covered["stop_reason"] == clean["stop_reason"] == "time_limit"
    assert covered["frames"] == clean["frames"]

    def column(run, name):
        lines = (tmp_path / run / "log.csv").read_text().splitlines()
        k = lines[0].split(",").index(name)
        return np.array([float(line.split(",")[k]) for line in lines[1:]])

    # in the second after the occluder comes, both loops still do the same: the same measurements
    first = column("clean", "t") < 2.0
    np.testing.assert_allclose(column("covered", "iou")[first], column("clean", "iou")[first], atol=0.02)
    np.testing.assert_allclose(column("covered", "global_mse")[first], column("clean", "global_mse")[first],
                               rtol=0.15, atol=2.0)
    # later the two closed loops drift apart, and the pixels the bar hides are held as they were while the
    # object deforms under it (measured: 7.8 against 1.9 px^2 in the last 0.2 s); a split or swallowed object
    # would lose far more (half the object: IoU 0.5, hundreds of px^2)
    assert (column("covered", "iou") >= column("clean", "iou") - 0.05).all()
    assert (column("covered", "global_mse")[~first] < 0.5 * clean["initial_global_mse"]).all()


def test_a_finger_path_measures_on_the_line_through_its_pads_touch():
    """A rounded pad touches beside its path: the loop reads that finger's error on the parallel line there."""
    from shapegrasp.selection import Finger

    f = Finger(name="F1", theta_deg=0.0, contact=(10.0, 4.0), target=(6.0, 4.0), delta_r=4.0,
               path=((30.0, 0.0), (0.0, 0.0)), offset_px=4.0)
    p = FingerPath.from_finger(f)
    assert p.anchor == (0.0, 0.0) and p.direction == (1.0, 0.0) and p.offset_px == 4.0
    # left of +x in image coordinates (y down on screen) is +y: the line through the contact
    assert p.measured_anchor().tolist() == [0.0, 4.0]
    assert FingerPath("F3", (0.0, 0.0), (0.0, 1.0)).measured_anchor().tolist() == [0.0, 0.0]
    assert FingerPath.from_finger(Finger("F2", 0.0, (1.0, 0.0), (0.0, 0.0), 1.0, path=((2.0, 0.0), (0.0, 0.0)))
                                  ).offset_px == 0.0


def _phases(tmp_path):
    log = log_columns(tmp_path / "log.csv")
    return log["phase"], log["t"], finger_columns(log, "command_rad")


def test_once_below_hold_below_a_rise_stops_after_hold_frames_not_diverge_frames(tmp_path):
    # the demo is below half its start by 2.5 s; then the camera sees the object swell and the error rises
    kernel = np.ones((7, 7), np.uint8)
    swell = lambda cam, scene: Wrapped(cam, 2.5, lambda f: cv2.dilate(f, kernel))  # noqa: E731
    slow = fake(duration=8.0, out=tmp_path / "slow", wrap_camera=swell,
                loop=LoopConfig(hold_below=0.0, diverge_frames=20))
    quick = fake(duration=8.0, out=tmp_path / "quick", wrap_camera=swell,
                 loop=LoopConfig(hold_below=0.5, hold_frames=3, diverge_frames=20))
    assert slow["stop_reason"] == quick["stop_reason"] == "diverging"
    stops = {}
    for name in ("slow", "quick"):
        phase, t, _ = _phases(tmp_path / name)
        shaping = t[(phase == "shape") & (t >= 2.5)]
        stops[name] = len(shaping)
    assert stops["quick"] <= 4 < 20 <= stops["slow"], stops


def test_restore_hold_keeps_the_fingers_where_they_were_when_it_diverged(tmp_path):
    kernel = np.ones((9, 9), np.uint8)
    s = fake(duration=8.0, out=tmp_path, loop=LoopConfig(diverge_frames=10, restore="hold"),
             wrap_camera=lambda cam, scene: Wrapped(cam, 2.0, lambda f: cv2.dilate(f, kernel)))
    assert s["stop_reason"] == "diverging" and "hold where they are" in s["stop_message"]
    phase, _, cmd = _phases(tmp_path)
    last_shape = np.flatnonzero(phase == "shape")[-1]
    np.testing.assert_allclose(cmd[phase == "restore"], np.repeat(cmd[[last_shape]], (phase == "restore").sum(), 0),
                               atol=1e-9)


def test_torque_terms_ease_the_finger_that_turns_the_object_and_push_the_one_that_opposes_it():
    from types import SimpleNamespace

    from shapegrasp.shaping import _torque_terms

    task = SimpleNamespace(paths=[0, 1, 2], torque=np.array([20.0, -10.0, 0.0]))
    balanced = _torque_terms(task, [1.0, 2.0, 1.0], 2.0)  # 20 - 20: no net torque
    np.testing.assert_allclose(balanced, 0.0, atol=1e-12)
    terms = _torque_terms(task, [2.0, 1.0, 1.0], 2.0)  # net +30 of 50: F1 adds to it, F2 opposes it
    assert terms[0] < 0 < terms[1] and terms[2] == 0
    np.testing.assert_allclose(terms, -2.0 * 0.6 * task.torque / 20.0)
    np.testing.assert_allclose(_torque_terms(task, [0.0, 0.0, 0.0], 2.0), 0.0)  # nothing touches yet
    with pytest.raises(Exception):
        LoopConfig(restore="nowhere")


def test_a_diverging_grasp_whose_best_state_holds_a_good_shape_is_kept_not_regrasped():
    # the swell (2 s to 3.5 s) makes the grasp diverge; back at its best state the shape is below regrasp_above
    # of its start again, so the regrasp left is not spent on it
    kernel = np.ones((9, 9), np.uint8)
    s = fake(duration=8.0, max_regrasps=1, loop=LoopConfig(diverge_frames=10),
             wrap_camera=lambda cam, scene: Wrapped(cam, 2.0, lambda f: cv2.dilate(f, kernel)
                                                    if scene.time < 3.5 else f))
    assert s["stop_reason"] == "diverging" and "kept, no regrasp" in s["stop_message"]
    assert len(s["grasps"]) == 1
    assert s["final_global_mse"] <= 0.5 * s["initial_global_mse"]


def test_a_finger_at_the_end_of_its_travel_stops_the_loop_or_holds_there_as_configured():
    deep = "dent:at=30/150/270,depth=60,width=20"  # F1's target on its line lies beyond its closed end
    on_line = LoopConfig(error_window_mm=0.0)  # (the window also sends F2 there: its dent's flanks are deep too)
    stopped = fake(target=deep, duration=8.0, loop=on_line)
    assert stopped["stop_reason"] == "limit" and stopped["stop_message"] == "F1 reached the end of its travel"
    held = fake(target=deep, duration=8.0, loop=replace(on_line, travel_end="hold"))
    assert held["stop_reason"] != "limit"
    assert held["stop_message"].endswith("(F1 held at the end of travel)")
    assert held["thresholds"]["travel_end"] == "hold"
    with pytest.raises(InvalidInput, match="travel_end"):
        LoopConfig(travel_end="push")


def test_a_stop_listed_in_regrasp_on_opens_the_fingers_and_regrasps_on_the_relaxed_contour(tmp_path):
    deep = "dent:at=30/150/270,depth=60,width=20"  # F1 reaches its closed end before the shape is half its start
    loop = LoopConfig(regrasp_on=("diverging", "limit"), regrasp_above=0.05)
    s = fake(target=deep, duration=8.0, max_regrasps=1, loop=loop, out=tmp_path)
    assert len(s["grasps"]) == 2, s["stop_message"]
    assert s["thresholds"]["regrasp_on"] == ["diverging", "limit"] and s["settings"]["loop"]["regrasp_on"] == [
        "diverging", "limit"]
    log = log_columns(tmp_path / "log.csv")
    phase, index, cmd = log["phase"], log["grasp_index"], finger_columns(log, "command_rad")
    opening = np.flatnonzero(phase == "open")
    assert opening.size >= 10 and (index[opening] == 0).all() and (cmd[opening] == 0).all()  # open, then watched
    assert (index[opening[-1] + 1:] == 1).all()  # the second grasp comes after the object has sprung back
    # without "limit" in regrasp_on the same run stops there, as before
    assert fake(target=deep, duration=8.0, max_regrasps=1, loop=replace(loop, regrasp_on=("diverging",)))[
        "stop_reason"] == "limit"


def test_regrasp_on_keeps_each_stop_once_and_max_regrasps_is_bounded():
    assert LoopConfig(regrasp_on=("limit", "diverging", "limit")).regrasp_on == ("limit", "diverging")
    assert LoopConfig(max_regrasps=10).max_regrasps == 10
    for bad in (-1, 11, 1.0, True):
        with pytest.raises(InvalidInput, match=r"max_regrasps \(--max-regrasps\) must be an integer in \[0, 10\]"):
            LoopConfig(max_regrasps=bad)


@pytest.mark.parametrize("bad", ["limit", ("limit", "converged"), 3, ("time_limit",)])
def test_regrasp_on_takes_only_stops_a_regrasp_can_follow(bad):
    with pytest.raises(InvalidInput, match="must list stop reasons a regrasp may follow, from diverging"):
        LoopConfig(regrasp_on=bad)


def test_a_regrasp_that_finds_no_grasp_goes_back_to_the_best_state(monkeypatch):
    # before: the loop stopped with the fingers open, the shape back at its start (6 of 260 benchmark runs)
    from shapegrasp import experiment
    from shapegrasp.errors import NoValidGrasp

    def nothing(*args, **kwargs):
        raise NoValidGrasp("the object reaches past the open fingers", "unreachable")

    monkeypatch.setattr(experiment, "_regrasp_in_scene", nothing)
    s = fake("circle:scale=0.85", duration=12.0, max_regrasps=1, loop=LoopConfig(regrasp_above=0.3))
    assert s["stop_reason"] == "shape_not_reached" and "regrasp 1 found no grasp" in s["stop_message"]
    assert "went back to this grasp's best state" in s["stop_message"]
    assert len(s["grasps"]) == 1
    assert s["final_global_mse"] <= s["best_global_mse"] * 1.3 + 2.0  # not the open fingers' start again
    assert s["final_global_mse"] < 0.8 * s["initial_global_mse"]


def test_no_regrasp_starts_without_the_time_to_open_choose_and_close(tmp_path):
    deep = "dent:at=30/150/270,depth=60,width=20"
    loop = LoopConfig(regrasp_on=("diverging", "limit"), regrasp_above=0.05)
    fake(target=deep, duration=8.0, max_regrasps=1, loop=loop, out=tmp_path)
    phase, t, _ = _phases(tmp_path)
    t_open = t[phase == "open"].min()
    late = fake(target=deep, duration=t_open + 0.2, max_regrasps=1, loop=loop)  # the same stop, 0.2 s from the end
    assert late["stop_reason"] == "limit" and late["stop_message"].endswith("(no time left for a regrasp)")
    assert len(late["grasps"]) == 1


def test_the_error_window_pushes_each_finger_to_the_depth_that_fits_the_profile_around_it(tmp_path):
    # A uniform shrink: the contour on both sides of each finger is as far out as on its line. A finger that
    # stops where its own line meets the target leaves its flanks out; the window's least-squares depth of the
    # finger's dent over the profile around it is deeper, and the global error ends lower (0.47 against 0.52
    # of the start, measured).
    runs = {}
    for window in (0.0, 10.0):
        out = tmp_path / f"w{window:g}"
        s = fake("circle:scale=0.85", duration=8.0, out=out, loop=LoopConfig(error_window_mm=window))
        runs[window] = (s, log_columns(out / "log.csv"))
    (path, path_log), (win, win_log) = runs[0.0], runs[10.0]
    assert win["settings"]["loop"]["error_window_mm"] == 10.0 and win["settings"]["loop"]["px_per_mm"] == 3.0
    # the first frame, before any push: each finger's windowed error exceeds its error on the path
    assert np.all(finger_columns(win_log, "error_px")[0] > finger_columns(path_log, "error_px")[0] + 0.5)
    # so the fingers close further, and the shape comes nearer the target
    assert finger_columns(win_log, "command_rad").max(axis=0).sum() > finger_columns(path_log,
                                                                                      "command_rad").max(axis=0).sum()
    assert win["final_global_mse"] < 0.95 * path["final_global_mse"]
    assert win["final_global_mse"] <= 0.5 * win["initial_global_mse"] < path["final_global_mse"]


@pytest.mark.parametrize("name", ["error_window_mm", "px_per_mm"])
def test_the_error_window_and_its_scale_must_be_numbers_at_least_zero(name):
    for bad in (-1.0, True, float("nan"), "3"):
        with pytest.raises(InvalidInput, match=f"{name} must be a number >= 0"):
            LoopConfig(**{name: bad})
    assert LoopConfig(**{name: np.int64(3)}).to_dict()[name] == 3.0 and type(LoopConfig(**{name: 3}).px_per_mm) is float


@pytest.mark.parametrize("window", [0.01, 0.99, 30.5, 1e308])
def test_an_error_window_narrower_than_a_touch_or_wider_than_the_object_is_refused(window):
    # 0.01 mm was narrower than a profile bin: every error read 0 and the run "converged" without pushing;
    # 1000 mm gave every finger the mean residual of the whole outline
    with pytest.raises(InvalidInput, match=r"error_window_mm must be 0 .* or an arc sigma in \[1, 30\] mm"):
        LoopConfig(error_window_mm=window)


def test_an_error_window_without_an_image_scale_warns_and_reads_the_paths():
    from shapegrasp.shaping import _window_px

    class Unscaled:  # a grasp chosen without px_per_mm (the paper's method at a click, no scale)
        settings = {}

    with pytest.warns(UserWarning, match="needs the image scale"):
        assert _window_px(LoopConfig(error_window_mm=10.0), Unscaled()) == 0.0
    assert _window_px(LoopConfig(error_window_mm=10.0, px_per_mm=3.0), Unscaled()) == 30.0


def test_a_regrasp_on_an_object_slid_off_the_palm_centre_finds_no_grasp_instead_of_crashing():
    # MuJoCo, 24 benchmark tasks: 3 trials crashed with InvalidInput from the regrasp's selection
    # ("palm_center ... is not inside the object's contour") after the object slid off the palm
    from shapegrasp import hands, soft_objects
    from shapegrasp.errors import NoValidGrasp
    from shapegrasp.experiment import DEFAULT_TARGET, _first_view, _regrasp_in_scene, make_scene, parse_target
    from shapegrasp.fakesim import FakeConfig

    scene = make_scene("fake", soft_objects.load("sponge-disk"), FakeConfig(), 0)
    _, region = _first_view(scene, {})
    slid = region.contour + np.array([160.0, 0.0])  # the palm centre is left of it now
    desired = parse_target(DEFAULT_TARGET, slid, slid.mean(axis=0))
    with pytest.raises(NoValidGrasp, match="slid off the palm centre"):
        _regrasp_in_scene(scene, hands.load("barrett"), slid, desired, {"step_deg": None, "min_spread_deg": 90.0})
    # MuJoCo, task seed 23, t015 (Jacobian controller): the desired contour, carried with the object's tracked
    # pose, no longer surrounded the object's centre ("the centre ... is not inside the desired contour")
    desired = parse_target(DEFAULT_TARGET, region.contour, region.centroid)
    with pytest.raises(NoValidGrasp, match="no longer surrounds the object's centre"):
        _regrasp_in_scene(scene, hands.load("barrett"), region.contour, desired + np.array([200.0, 0.0]),
                          {"step_deg": None, "min_spread_deg": 90.0})
