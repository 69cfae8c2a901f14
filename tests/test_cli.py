import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from common import PHOTOS, disk_image, dented
from shapegrasp.cli import example_paths, main


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def scene(tmp_path):
    img = disk_image()
    cv2.imwrite(str(tmp_path / "scene.png"), img)
    target = dented(60, [(10, 14), (130, 14), (250, 14)], center=(160.0, 120.0))
    (tmp_path / "target.json").write_text(json.dumps(target.tolist()))
    return tmp_path


def test_select_json(capsys, scene):
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                         "--target", str(scene / "target.json"), "--json", "--method", "paper")
    assert code == 0, err
    result = json.loads(out)
    assert result["center"] == pytest.approx([160, 120], abs=0.5)
    g = result["grasp"]
    assert g["hand"] == "barrett" and g["theta_c_deg"] in (10.0, 130.0, 250.0)
    assert sorted(f["theta_deg"] for f in g["fingers"]) == [10.0, 130.0, 250.0]
    assert result["valid_grasps"] >= 1 and len(result["candidates"]) >= 3


def test_select_writes_figures(capsys, scene):
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                         "--target", str(scene / "target.json"), "--out", str(scene / "figs"))
    assert code == 0, err
    for name in ("fig4_profiles.png", "fig5_selection.png"):
        img = cv2.imread(str(scene / "figs" / name))
        assert img is not None and img.shape[0] > 300 and img.std() > 10
    assert not list((scene / "figs").glob(".tmp-*"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["select", "missing.png", "--point", "1,1", "--target", "t.json"], "does not exist"),
        (["select", "{scene}", "--point", "1", "--target", "{target}"], "--point must be 2"),
        (["select", "{scene}", "--point", "9999,1", "--target", "{target}"], "outside the image"),
        (["select", "{scene}", "--point", "160,150", "--target", "{target}", "--roi", "0,0,10"], "--roi"),
        (["select", "{scene}", "--point", "160,150", "--target", "{target}", "--step-deg", "0.7"], "step_deg"),
        (["select", "{scene}", "--point", "160,150", "--target", "{target}", "--hand", "x"], "invalid choice"),
        (["select", "{scene}", "--point", "160,150", "--target", "nope.json"], "does not exist"),
        (["select", "{scene}", "--point", "160,150"], "--target"),
        (["select", "{scene}", "--point", "160,150", "--target", "circle:scale=0.8,scale=0.5"], "given twice"),
        (["select", "{scene}", "--point", "160,150", "--target", "{target}", "--out", ""], "--out must name"),
        (["select", "{scene}", "--point", "160,150", "--target", "{target}", "--step-deg", "120"], "step_deg must be in (0, 5]"),
        (["simulate", "--backend", "fake", "--seed", "-1"], "--seed must be an integer >= 0"),
        (["simulate", "--backend", "fake", "--alignment", "paper"], "applies to --method paper only"),
        (["simulate", "--backend", "fake", "--regrasp-on", "limit,magic"], "--regrasp-on) must list stop reasons"),
        (["simulate", "--backend", "fake", "--error-window-mm", "-1"], "--error-window-mm must be 0 (on the fingers' "
                                                                        "paths) or an arc sigma in [1, 30] mm"),
        (["simulate", "--backend", "fake", "--error-window-mm", "nan"], "--error-window-mm must be 0"),
        (["simulate", "--backend", "fake", "--error-window-mm", "abc"], "--error-window-mm must be 0"),
        (["simulate", "--backend", "fake", "--error-window-mm", "0.01"], "an arc sigma in [1, 30] mm, got '0.01'"),
        (["simulate", "--backend", "fake", "--error-window-mm", "1000"], "an arc sigma in [1, 30] mm, got '1000'"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, scene, argv, message):
    argv = [a.format(scene=scene / "scene.png", target=scene / "target.json") for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_json_output_on_an_error_is_an_object_too(capsys, scene, tmp_path):
    bigger = dented(80, [], center=(160.0, 120.0))
    (tmp_path / "big.json").write_text(json.dumps(bigger.tolist()))
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150", "--target",
                         str(tmp_path / "big.json"), "--px-per-mm", "2", "--json")
    assert code == 3 and json.loads(out) == {"error": err.strip().removeprefix("shapegrasp: "), "exit": 3}


def test_a_negative_comma_list_is_an_option_value(capsys):
    code, out, err = run(capsys, "simulate", "--backend", "fake", "--duration", "0.2", "--no-video",
                         "--no-progress", "--misalign", "-20,0,0", "--json")
    assert code == 0 and json.loads(out)["stop_reason"]


def test_no_valid_grasp_exits_3_with_reason(capsys, scene, tmp_path):
    bigger = dented(80, [], center=(160.0, 120.0))
    (tmp_path / "big.json").write_text(json.dumps(bigger.tolist()))
    for method, reason in (("paper", "too_few_peaks"), ("reach", "no_reduction")):
        code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                             "--target", str(tmp_path / "big.json"), "--method", method, "--px-per-mm", "2")
        assert code == 3
        assert reason in err and len(err.strip().splitlines()) == 1


def test_select_reach_json_has_the_configuration_and_the_paths(capsys, scene):
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                         "--target", str(scene / "target.json"), "--json", "--px-per-mm", "2")
    assert code == 0, err
    g = json.loads(out)["grasp"]
    assert set(g["config"]) == {"yaw_deg", "spread_deg"} and g["predicted_reduction"] > 0
    assert set(g["balance"]) == {"net_force_px", "net_torque_px2", "imbalance"}
    # the planted dents at 10, 130 and 250 deg are where the fingers touch (within 4 deg)
    got = sorted(f["theta_deg"] for f in g["fingers"])
    assert np.allclose(got, [10.0, 130.0, 250.0], atol=4.0), got
    for f in g["fingers"]:
        assert len(f["path"]) == 2 and f["push_px"] > 0 and f["push_mm"] == pytest.approx(f["push_px"] / 2)


def test_select_without_a_scale_warns_about_the_radial_model(capsys, scene):
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                         "--target", str(scene / "target.json"))
    assert code == 0 and "px_per_mm) is unknown" in err


def test_console_script_usage_errors_are_one_line(scene):
    cmd = [sys.executable, "-m", "shapegrasp.cli", "select", str(scene / "scene.png"), "--point", "x,y",
           "--target", str(scene / "target.json")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_select_on_a_real_photo(capsys, tmp_path):
    # smarties.png: pinch one red candy at three places
    u = np.deg2rad(np.arange(0, 360, 1.0))
    r = 25 - sum(7 * np.exp(-0.5 * (np.angle(np.exp(1j * (u - np.deg2rad(a)))) / 0.08) ** 2) for a in (30, 160, 260))
    target = np.column_stack([287.4 + r * np.cos(u), 213.4 + r * np.sin(u)])
    (tmp_path / "t.json").write_text(json.dumps({"points": target.tolist()}))
    code, out, err = run(capsys, "select", str(PHOTOS / "smarties.png"), "--point", "290,210",
                         "--target", str(tmp_path / "t.json"), "--json", "--tolerance-deg", "4")
    assert code == 0, err
    angles = sorted(f["theta_deg"] for f in json.loads(out)["grasp"]["fingers"])
    assert angles == pytest.approx([30, 160, 260], abs=4)


def test_bundled_select_example_exists():
    image, target = example_paths()
    assert image.is_file() and target.is_file()


def test_demo_runs_the_simulation(capsys, tmp_path):
    code, out, err = run(capsys, "demo", "--out", str(tmp_path / "demo"), "--json", "--duration", "0.5")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["stop_reason"] == "time_limit" and summary["frames"] >= 10
    assert (tmp_path / "demo" / "summary.json").is_file()


@pytest.mark.parametrize(
    "argv, code, message",
    [
        (["simulate", "--object", "banana", "--duration", "1"], 2, "not a valid object"),
        (["simulate", "--duration", "-1"], 2, "--duration"),
        (["simulate", "--target", "dent:at=x,depth=2"], 2, "not a number"),
        (["simulate", "--misalign", "1,2"], 2, "--misalign must be 3"),
    ],
)
def test_simulate_bad_input(capsys, argv, code, message):
    got, out, err = run(capsys, *argv)
    assert got == code and message in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("cached", [False, True])
def test_a_fresh_install_says_it_is_compiling(capsys, scene, monkeypatch, cached):
    # the first run after an install compiles the kernels for 15-20 s: the terminal says so, once
    from shapegrasp import kernels

    monkeypatch.setattr(kernels, "cached", lambda: cached)
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150",
                         "--target", str(scene / "target.json"), "--json")
    assert code == 0, err
    assert ("compiling the selection's kernels" in err) is not cached
    json.loads(out)  # stdout stays the JSON alone


def test_the_kernel_cache_is_found_after_a_call():
    from shapegrasp import kernels

    kernels.polygon_area(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    assert kernels.cached() is True


@pytest.mark.parametrize("argv", [["simulate", "--backend", "fake", "--controller", "foo"],
                                  ["simulate", "--seed", "abc"], ["select", "x.png", "--point", "1"]])
def test_a_usage_error_with_json_is_also_a_json_object(capsys, argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert json.loads(out) == {"error": err.strip().split(": error: ", 1)[1], "exit": 2}
    code, out, err = run(capsys, *argv)  # without --json, stdout stays empty
    assert code == 2 and out == "" and err.count("\n") == 1


@pytest.mark.parametrize("argv", [["setup", "--json"], ["bench", "--json"], ["bench", "--out", "x", "--js"]])
def test_a_command_without_json_keeps_stdout_empty_on_a_usage_error(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err


def test_an_empty_target_is_a_usage_error_not_a_crash(capsys, scene):
    code, out, err = run(capsys, "select", str(scene / "scene.png"), "--point", "160,150", "--target", "", "--json")
    assert code == 2 and "'' is not a valid target shape" in err and "Traceback" not in err
    assert json.loads(out)["exit"] == 2


@pytest.mark.parametrize("argv, message", [
    (["select", "{dir}", "--point", "1,1", "--target", "circle"], "image '{dir}' is a folder, not a file"),
    (["select", "{img}", "--point", "160,150", "--target", "{dir}"], "contour file '{dir}' is a folder, not a file"),
    (["select", "{img}", "--setup", "{dir}"], "setup file '{dir}' is a folder, not a file"),
    (["simulate", "--backend", "fake", "--object", "{dir}"], "object '{dir}' is a folder, not a mask image"),
])
def test_a_folder_given_for_a_file_is_named_as_such(capsys, scene, argv, message):
    (scene / "folder").mkdir()
    fill = {"dir": str(scene / "folder"), "img": str(scene / "scene.png")}
    code, out, err = run(capsys, *[a.format(**fill) for a in argv])
    assert code == 2 and err.strip() == "shapegrasp: error: " + message.format(**fill)


def test_a_run_that_finds_no_grasp_leaves_no_output_folder(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--backend", "fake", "--target", "circle:scale=2", "--no-video",
                         "--no-progress", "--out", str(tmp_path / "out"))
    assert code == 3 and "no valid grasp" in err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, message", [
    (["--seconds", "-1"], "--seconds must be a number of seconds >= 0 (0: until Ctrl-C), got '-1'"),
    (["--seconds", "nan"], "--seconds must be a number of seconds >= 0 (0: until Ctrl-C), got 'nan'"),
    (["--time-scale", "nan"], "--time-scale must be a number >= 0 (0: instant), got nan"),
    (["--contact", "1,2"], "--contact must be 3 comma-separated numbers, got '1,2'"),
    (["--contact", "1e9,10,10"], "--contact must be 3 finger positions in [0, 17500] counts, got '1e9,10,10'"),
])
def test_the_hand_emulators_options_are_checked(capsys, argv, message):
    code, out, err = run(capsys, "hand-emulator", *argv)
    assert code == 2 and message in err and err.count("\n") == 1


def test_the_commands_with_json_are_those_cli_lists(capsys):
    from shapegrasp.cli import COMMANDS, JSON_COMMANDS

    for command in COMMANDS:
        code, out, err = run(capsys, command, "--json", "--no-such-option")
        assert code == 2 and (out != "") == (command in JSON_COMMANDS), command
        if command in JSON_COMMANDS:
            assert json.loads(out)["exit"] == 2
        assert ("--json" in run(capsys, command, "--help")[1]) == (command in JSON_COMMANDS), command
