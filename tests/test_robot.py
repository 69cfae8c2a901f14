"""`run --dry-run`: the real-hardware path end to end, against the emulator."""

import json

import cv2
import numpy as np
import pytest

from common import disk_image, dented
from shapegrasp.cli import main
from shapegrasp.robot import run_at_robot
from shapegrasp.tasksetup import TaskSetup, load_setup, save_setup


@pytest.fixture
def frames(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(40):
        cv2.imwrite(str(folder / f"{i:03d}.png"), disk_image())
    return folder


def test_dry_run_end_to_end(frames, tmp_path):
    asked = []
    summary = run_at_robot(f"folder:{frames}", None, point=(160, 150), target="dent:at=30/150/270,depth=10,width=20",
                           out=tmp_path / "out", duration=5.0, dry_run=True, emulator_time_scale=0.0,
                           confirm=asked.append, say=lambda text: asked.append(text))
    assert summary["stop_reason"] == "camera_ended" and summary["frames"] == 39  # the first one set the task up
    assert any("Rotate the hand by" in a for a in asked) and any("Press Enter" in a for a in asked)
    for name in ("summary.json", "log.csv", "fig6_errors.png", "fig5_sequence.png"):
        assert (tmp_path / "out" / name).is_file()
    assert (tmp_path / "out" / "rosbag" / "metadata.yaml").is_file()
    log = np.loadtxt(tmp_path / "out" / "log.csv", delimiter=",", skiprows=1, usecols=[9, 10, 11])
    assert (log[-1] > 0).all()  # the emulated fingers were commanded to close


def test_run_cli_with_a_setup_file(frames, tmp_path, capsys):
    setup = TaskSetup(point=(160.0, 150.0), desired=dented(60, [(30, 10), (150, 10), (270, 10)], center=(160.0, 120.0)),
                      segmentation={"hue_tol": 10}, selection={"tolerance_deg": 3.0})
    save_setup(setup, tmp_path / "setup.json")
    assert load_setup(tmp_path / "setup.json").point == (160.0, 150.0)
    code = main(["run", "--camera", str(frames), "--dry-run", "--setup", str(tmp_path / "setup.json"), "--yes",
                 "--duration", "0.5", "--emulator-time-scale", "0", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["stop_reason"] == "time_limit" and "Rotate the hand" in err


@pytest.mark.parametrize(
    "data, message",
    [
        ({"point": [1, 2]}, "field 'version' is missing"),
        ({"version": 0, "point": [1, 2]}, "older"),
        ({"version": 1, "point": [1], "desired": [[0, 0], [1, 0], [0, 1]]}, "field 'point'"),
        ({"version": 1, "point": [1, 2], "desired": [[0, 0]]}, "field 'desired'"),
        ({"version": 1, "point": [1, 2], "desired": [[0, 0], [1, 0], [0, 1]], "selection": {"speed": 1}},
         "selection.speed"),
        ({"version": 1, "point": [1, 2], "desired": [[0, 0], [1, 0], [0, 1]], "colour": 1}, "unknown field 'colour'"),
    ],
)
def test_bad_setup_files_name_the_field(tmp_path, capsys, data, message):
    (tmp_path / "s.json").write_text(json.dumps(data))
    assert main(["run", "--camera", "x.png", "--dry-run", "--setup", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_run_needs_a_hand_or_dry_run(capsys):
    assert main(["run", "--camera", "x.png", "--point", "1,1", "--target", "t.json"]) == 2
    assert "--hand is needed" in capsys.readouterr().err


def test_ctrl_c_at_the_alignment_prompt_stops_the_hand_and_keeps_the_log(frames, tmp_path):
    def interrupt(prompt):
        raise KeyboardInterrupt

    summary = run_at_robot(f"folder:{frames}", None, point=(160, 150), target="dent:at=30/150/270,depth=10,width=20",
                           out=tmp_path / "out", duration=5.0, dry_run=True, emulator_time_scale=0.0,
                           confirm=interrupt, say=lambda text: None)
    assert summary["stop_reason"] == "interrupted" and summary["frames"] == 0
    from shapegrasp.recording import read_log

    data = read_log(tmp_path / "out" / "rosbag")
    assert data.setup["center"] == pytest.approx(summary["grasp"]["center"]) and data.stop["stop_reason"] == "interrupted"


def test_alignment_on_the_real_finger_lines_with_a_scale(frames, tmp_path):
    said = []
    kwargs = dict(point=(160, 150), target="dent:at=30/150/270,depth=10,width=20", duration=0.3, dry_run=True,
                  emulator_time_scale=0.0, assume_yes=True, say=said.append)
    paper = run_at_robot(f"folder:{frames}", None, method="paper", **kwargs)
    lines = run_at_robot(f"folder:{frames}", None, px_per_mm=1.6, method="paper", **kwargs)  # a 37 mm disk
    assert paper["alignment"]["method"] == "paper" and lines["alignment"]["method"] == "lines"
    assert max(lines["alignment"]["miss_mm"].values()) < 0.5
    # F3's line passes through the centre either way; F1/F2 need a different spread on their own pivots
    assert lines["alignment"]["rotation_deg"] == pytest.approx(paper["alignment"]["rotation_deg"], abs=1.0)
    assert abs(lines["alignment"]["spread_deg"] - paper["alignment"]["spread_deg"]) > 5.0


def test_reach_at_the_robot_uses_the_grasp_configuration(frames, tmp_path):
    kwargs = dict(point=(160, 150), target="dent:at=30/150/270,depth=10,width=20", duration=0.3, dry_run=True,
                  emulator_time_scale=0.0, assume_yes=True, say=lambda text: None)
    reach = run_at_robot(f"folder:{frames}", None, px_per_mm=1.6, **kwargs)
    g = reach["grasp"]["grasp"]
    assert reach["alignment"]["method"] == "reach" and reach["method"] == "reach"
    assert reach["alignment"]["rotation_deg"] == pytest.approx(g["config"]["yaw_deg"])
    assert reach["alignment"]["spread_deg"] == pytest.approx(g["config"]["spread_deg"])


def test_an_object_too_small_for_the_real_finger_lines_is_no_grasp_not_bad_input(frames, capsys):
    code = main(["run", "--camera", str(frames), "--dry-run", "--point", "160,150", "--yes", "--px-per-mm", "3",
                 "--target", "dent:at=30/150/270,depth=10,width=20", "--duration", "0.3", "--method", "paper",
                 "--emulator-time-scale", "0"])
    err = capsys.readouterr().err
    assert code == 3 and "cannot reach these contacts" in err and len(err.strip().splitlines()) == 1


def test_dry_run_closes_on_an_emulated_obstacle_at_the_contour_and_stops_by_strain(tmp_path):
    folder = tmp_path / "still"
    folder.mkdir()
    for i in range(300):  # a still camera: the errors never fall, so only the obstacle stops the fingers
        cv2.imwrite(str(folder / f"{i:03d}.png"), disk_image())
    s = run_at_robot(f"folder:{folder}", None, point=(160, 150), target="dent:at=30/150/270,depth=10,width=20",
                     duration=20.0, dry_run=True, emulator_time_scale=0.0, assume_yes=True, say=lambda text: None,
                     px_per_mm=1.6, out=tmp_path / "out")
    assert s["stop_reason"] == "force_limit" and s["thresholds"]["force_unit"] == "strain count"
    assert (tmp_path / "out" / "summary.json").is_file() and (tmp_path / "out" / "fig6_errors.png").is_file()


def test_without_a_scale_the_emulated_fingers_close_through_and_stop_at_their_limit(tmp_path):
    # no --px-per-mm: the emulator has no obstacle; a still image never shows contact, so the approach
    # ends when the fingers reach the end of their travel (it ran to the time limit before)
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), disk_image())
    summary = run_at_robot(str(image), None, point=(160, 150), target="dent:at=30/150/270,depth=10,width=20",
                           out=tmp_path / "out", duration=60.0, dry_run=True, emulator_time_scale=0.0,
                           confirm=lambda text: None, say=lambda text: None)
    assert summary["stop_reason"] == "limit" and "without touching the object" in summary["stop_message"]
    assert summary["sim_seconds"] < 30.0 and (tmp_path / "out" / "summary.json").is_file()


def test_run_without_a_confirmation_stops_before_the_loop_with_exit_130_and_a_closed_log(frames, tmp_path, capsys,
                                                                                        monkeypatch):
    import io
    import json

    from shapegrasp.cli import main
    from shapegrasp.recording import read_log

    monkeypatch.setattr("sys.stdin", io.StringIO(""))  # no terminal: the input has ended
    code = main(["run", "--camera", f"folder:{frames}", "--dry-run", "--point", "160,150", "--target",
                 "dent:at=30/150/270,depth=10,width=20", "--duration", "1", "--out", str(tmp_path / "out"), "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out)  # the prompt went to stderr: stdout is the JSON alone
    assert code == 130 and summary["stop_reason"] == "interrupted" and "pass --yes" in summary["stop_message"]
    assert "Press Enter" in err
    assert read_log(tmp_path / "out" / "rosbag").stop["stop_reason"] == "interrupted"  # closed, with its stop


def test_run_refuses_a_hand_with_dry_run_and_an_out_that_is_a_file(frames, tmp_path, capsys):
    from shapegrasp.cli import main

    argv = ["run", "--camera", f"folder:{frames}", "--point", "160,150", "--target", "circle", "--yes"]
    assert main(argv + ["--dry-run", "--hand", "bh262:/dev/null"]) == 2
    assert "--dry-run runs on the emulated hand" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(argv + ["--dry-run", "--out", str(tmp_path / "file")]) == 2
    assert "cannot create output folder" in capsys.readouterr().err


def test_a_frame_that_cannot_be_read_mid_run_is_a_camera_fault_with_a_closed_log(frames, tmp_path, capsys):
    # a bad file in the frames folder escaped the loop: no summary, and a log replay called "killed"
    import json

    from shapegrasp.cli import main
    from shapegrasp.recording import read_log

    (frames / "010.png").write_text("not an image")
    code = main(["run", "--camera", f"folder:{frames}", "--dry-run", "--point", "160,150", "--target",
                 "dent:at=30/150/270,depth=10,width=20", "--duration", "5", "--yes", "--out", str(tmp_path / "out"),
                 "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 5 and summary["stop_reason"] == "camera_fault" and "cannot be read" in summary["stop_message"]
    assert read_log(tmp_path / "out" / "rosbag").stop["stop_reason"] == "camera_fault"


def test_a_hand_that_does_not_answer_at_the_start_is_a_hand_fault_with_a_closed_log(frames, tmp_path, capsys):
    import json

    from shapegrasp.cli import main
    from shapegrasp.drivers.emulator import HandEmulator
    from shapegrasp.recording import read_log

    with HandEmulator(time_scale=0.0) as emu:
        emu.fault = "silence"  # switched off, or at another baud rate
        code = main(["run", "--camera", f"folder:{frames}", "--hand", f"bh262:{emu.device}?timeout=0.2", "--point",
                     "160,150", "--target", "dent:at=30/150/270,depth=10,width=20", "--yes", "--out",
                     str(tmp_path / "out"), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 5 and summary["stop_reason"] == "hand_fault" and "no prompt from the hand" in summary["stop_message"]
    assert read_log(tmp_path / "out" / "rosbag").stop["stop_reason"] == "hand_fault"
