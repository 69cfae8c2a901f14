"""The shaping benchmark: tasks, trials, executors, resume after kill -9, crashes, the CLI."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from shapegrasp.bench import Task, make_tasks, read_results, run_bench, run_trial, write_report
from shapegrasp.bench.tasks import OBJECT_FAMILIES, TARGET_FAMILIES, load_object, silhouettes
from shapegrasp.bench.trial import TIMING_FIELDS, found_hidden
from shapegrasp.cli import main
from shapegrasp.errors import InvalidInput

DURATION = 2.0  # (s) short loops keep the tests fast; the numbers are still the model's


@pytest.fixture(scope="module")
def tasks():
    return make_tasks(9, seed=5)


def _strip(records):
    """Records without the measured wall times, by key."""
    return {r["key"]: {k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records}


def test_tasks_cover_every_family_deterministically(tasks):
    assert {(t.object_family, t.target_family) for t in tasks} == {(o, g) for o in OBJECT_FAMILIES
                                                                    for g in TARGET_FAMILIES}
    again = make_tasks(9, seed=5)
    assert [t.to_dict() for t in tasks] == [t.to_dict() for t in again]
    assert [t.to_dict() for t in make_tasks(9, seed=6)] != [t.to_dict() for t in tasks]
    for t in tasks:
        assert Task.from_dict(json.loads(json.dumps(t.to_dict()))) == t
        assert (t.hidden_config is not None) == (t.target_family == "reachable")
        load_object(t.object)  # every object spec resolves


def test_reachable_target_is_the_pushed_object(tasks):
    from shapegrasp.bench.tasks import _scene, reachable_target
    from shapegrasp.contours import contour_area

    t = next(t for t in tasks if t.target_family == "reachable")
    obj = load_object(t.object)
    target = np.array(t.target)
    again = reachable_target(obj, t.scene_seed, t.hidden_config, t.hidden_push_mm)
    np.testing.assert_allclose(again, target, atol=1e-3)  # the hidden grasp is the known answer
    rest = _scene(obj, t.scene_seed).contour_px()
    assert 0.8 < contour_area(target) / contour_area(rest) < 0.99  # pushed in at three places, 2-5 mm each
    assert all(2.0 <= p <= 5.0 for p in t.hidden_push_mm) and 0.0 <= t.hidden_config["spread_deg"] <= 90.0


def test_shipped_silhouettes_have_their_licence():
    from shapegrasp.bench.tasks import SILHOUETTE_DIR

    assert len(silhouettes()) >= 5
    assert (SILHOUETTE_DIR / "PROVENANCE.txt").is_file() and (SILHOUETTE_DIR / "LICENSE-OPENCV.txt").is_file()
    with pytest.raises(InvalidInput, match="not a shipped silhouette"):
        load_object("silhouette:nope")


def test_found_hidden_allows_any_finger_labelling():
    hidden = {"yaw_deg": 10.0, "spread_deg": 60.0}  # fingers at 10, 130, -110
    assert found_hidden({"yaw_deg": 16.0, "spread_deg": 58.0}, hidden)
    assert found_hidden({"yaw_deg": 130.0, "spread_deg": 60.0}, hidden)  # F3 where F1 was
    assert not found_hidden({"yaw_deg": 30.0, "spread_deg": 60.0}, hidden)
    assert found_hidden(None, hidden) is None


@pytest.mark.slow
def test_oracle_reaches_a_reachable_target(tasks):
    t = next(t for t in tasks if t.target_family == "reachable")
    r = run_trial(t, "oracle", seed=0, duration=8.0)
    assert r["stop_reason"] not in ("crashed", "no_grasp", "unstable"), r["stop_message"]
    assert r["found_hidden"] is True and r["config"] == t.hidden_config
    assert r["final_global_mse"] < 0.5 * r["initial_global_mse"] and r["success"]
    assert 0.0 < r["final_iou"] <= 1.0 and r["final_chamfer_mm"] >= 0.0


def _with_failures(task):
    unstable = Task(**{**task.__dict__, "id": "ejected", "scene_overrides": {"max_radius_mm": 0.1}})
    broken = Task(**{**task.__dict__, "id": "broken", "object": "no-such-object"})
    return [unstable, broken, task]


def _check_failures(records, good):
    by_task = {}
    for r in records:
        by_task.setdefault(r["task"], []).append(r)
    assert all(r["stop_reason"] == "unstable" and "ejected" in r["stop_message"] for r in by_task["ejected"])
    assert all(r["stop_reason"] == "crashed" and "no-such-object" in r["stop_message"] and r["error"]
               and not r["success"] for r in by_task["broken"])
    assert all(r["stop_reason"] not in ("crashed", "unstable") for r in by_task[good.id])  # the run went on


@pytest.mark.slow
def test_dask_local_cluster_equals_the_process_pool_and_records_crashes(tasks, tmp_path):
    chosen = _with_failures(tasks[0])
    methods = ["spaced", "random"]
    pool = run_bench(chosen, methods, tmp_path / "pool", workers=2, duration=DURATION, progress=False)
    dask = run_bench(chosen, methods, tmp_path / "dask", executor="dask", workers=2, duration=DURATION,
                     progress=False)
    assert len(pool) == len(dask) == 6
    assert _strip(pool) == _strip(dask)
    for records in (pool, dask):
        _check_failures(records, tasks[0])


def test_crashed_and_unstable_trials_are_recorded_in_one_process(tasks, tmp_path):
    records = run_bench(_with_failures(tasks[0]), ["spaced"], tmp_path, duration=DURATION, progress=False)
    _check_failures(records, tasks[0])
    report = write_report(records, tmp_path)
    assert "| spaced | 3 |" in report.read_text()
    assert (tmp_path / "ratio_by_method.png").is_file()


@pytest.mark.slow
def test_resume_after_kill_9_finishes_without_duplicates(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "shapegrasp.cli", "bench", "--tasks", "2", "--methods", "spaced,random",
           "--duration", "1.5", "--no-progress", "--out", str(out)]
    # killed on a 2-worker Dask LocalCluster (its workers too: one process group), resumed in one process
    proc = subprocess.Popen(cmd + ["--dask", "--workers", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if results.is_file() and results.read_bytes().count(b"\n") >= 1:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stderr.close()
    before = read_results(results)
    assert 1 <= len(before) < 4
    with open(results, "ab") as fh:  # what a kill in the middle of a write leaves
        fh.write(b'{"key": "t000-torn|spa')
    again = subprocess.run(cmd + ["--resume", "--workers", "1"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    after = read_results(results)
    keys = [r["key"] for r in after]
    assert len(keys) == len(set(keys)) == 4
    assert after[: len(before)] == before  # finished trials were kept, not redone
    assert results.read_bytes().endswith(b"\n") and b"torn" not in results.read_bytes()
    assert (out / "report.md").is_file()


def test_cli_refuses_to_overwrite_and_names_bad_methods(tmp_path, capsys):
    (tmp_path / "results.jsonl").write_text("")
    assert main(["bench", "--tasks", "1", "--methods", "spaced", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["bench", "--tasks", "1", "--methods", "spaced,magic", "--out", str(tmp_path / "x"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "'magic' is not a benchmark method" in err and "Traceback" not in err


@pytest.mark.slow
def test_sweep_camera_matches_the_rendered_one():
    import importlib.util

    if importlib.util.find_spec("mujoco") is None:  # not importorskip: importing it early would fix its GL back end
        pytest.skip("needs MuJoCo (pip install 'shapegrasp[sim]')")
    from shapegrasp.bench.sweep import run_sweep

    s = run_sweep("sponge-disk", duration=1.0, validate_every=5)
    sweep = s["sweep"]
    assert sweep["validated_frames"] >= 5
    assert sweep["chamfer_px_mean"] < 1.5 and sweep["iou_min"] > 0.95  # the projected contour is the rendered one
    assert s["stop_reason"] not in ("unstable", "object_lost")


def _bench(out, *extra, methods="spaced,random", duration="0.5"):
    return main(["bench", "--tasks", "1", "--methods", methods, "--backend", "fake", "--workers", "1",
                 "--no-progress", "--out", str(out), *(["--duration", duration] if duration else []), *extra])


def test_resume_keeps_the_stored_settings_and_the_report_says_them(tmp_path, capsys):
    out = tmp_path / "run"
    assert _bench(out) == 0
    results = out / "results.jsonl"
    first = read_results(results)
    assert [(r["duration"], r["backend"]) for r in first] == [(0.5, "fake")] * 2
    results.write_text(json.dumps(first[0]) + "\n")  # as if interrupted after one trial
    capsys.readouterr()
    refused = [((), "1", "--duration 0.5, not --duration 1"),  # another duration
               ((), None, "--duration 0.5, not --duration 10"),  # the default is not the stored one
               (("--backend", "mujoco"), "0.5", "--backend fake, not --backend mujoco"),
               (("--max-regrasps", "2"), "0.5", "--max-regrasps 1, not --max-regrasps 2"),
               (("--regrasp-on", "diverging,limit"), "0.5", "--regrasp-on diverging, not --regrasp-on diverging,limit")]
    for extra, duration, message in refused:
        assert _bench(out, "--resume", *extra, duration=duration) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert _bench(out, "--resume", methods="random") == 2  # a stored method left out
    assert "'spaced' is missing" in capsys.readouterr().err
    assert read_results(results) == first[:1]  # nothing ran
    with pytest.raises(InvalidInput, match="--seed 0, not --seed 3"):  # the same tasks under another seed
        run_bench(make_tasks(1, seed=0), ["spaced"], out, seed=3, resume=True, duration=0.5, progress=False)
    # the same settings: the missing trial runs, and an added method runs under them too
    assert _bench(out, "--resume", methods="spaced,random,paper") == 0
    records = read_results(results)
    assert len(records) == 3 and {r["duration"] for r in records} == {0.5}
    assert records[0] == first[0] and sorted(r["method"] for r in records) == ["paper", "random", "spaced"]
    assert _strip(r for r in records if r["method"] == "random") == _strip(first[1:])  # as the first run had it
    report = (out / "report.md").read_text()
    assert "--methods paper,random,spaced --seed 0 --backend fake --duration 0.5 --workers 1 --resume" in report
    assert "Note" not in report


def test_report_command_comes_from_the_records(tmp_path):
    from shapegrasp.bench.report import bench_command

    records = run_bench(make_tasks(1, seed=0), ["spaced"], tmp_path / "a", duration=0.5, progress=False)
    assert bench_command(records, "a") == ("shapegrasp bench --tasks 1 --methods spaced --seed 0 --backend fake "
                                           "--duration 0.5 --out a")
    more = [{**r, "max_regrasps": 3, "regrasp_on": "diverging,limit", "error_window_mm": 10.0} for r in records]
    assert bench_command(more, "a").endswith("--duration 0.5 --max-regrasps 3 --regrasp-on diverging,limit "
                                             "--error-window-mm 10 --out a")
    mixed = records + [{**records[0], "method": "random", "key": "x", "duration": 20.0}]
    text = write_report(mixed, tmp_path / "a", command=bench_command(mixed, "a"), plots=False).read_text()
    assert "--duration 0.5|20" in text and "different settings (duration 0.5|20)" in text
    old = [{k: v for k, v in r.items() if k != "duration"} for r in records]  # written by an older shapegrasp
    text = write_report(old, tmp_path / "a", command=bench_command(old, "a"), plots=False).read_text()
    assert "--duration ?" in text and "1 of 1 trials do not record their duration" in text
    (tmp_path / "a" / "results.jsonl").write_text(json.dumps(old[0]) + "\n")
    with pytest.raises(InvalidInput, match="do not record their duration"):
        run_bench(make_tasks(1, seed=0), ["spaced"], tmp_path / "a", resume=True, duration=0.5, progress=False)


def test_a_method_given_twice_is_refused(tmp_path, capsys):
    assert _bench(tmp_path / "dup", methods="spaced,spaced") == 2
    err = capsys.readouterr().err
    assert "'spaced' is given twice" in err and err.count("\n") == 1
    assert not (tmp_path / "dup" / "results.jsonl").exists()


def test_a_trial_allows_one_regrasp_and_records_it(tasks, monkeypatch):
    import shapegrasp.experiment as experiment
    from shapegrasp.bench.trial import MAX_REGRASPS

    seen = {}

    def fake_run(obj, target, **kwargs):
        seen.update(kwargs)
        return {"initial_global_mse": 10.0, "final_global_mse": 4.0, "stop_reason": "diverging"}

    monkeypatch.setattr(experiment, "run_simulation", fake_run)
    r = run_trial(tasks[0], "reach", seed=0, duration=DURATION)
    assert MAX_REGRASPS == 1 and seen["max_regrasps"] == MAX_REGRASPS and r["max_regrasps"] == MAX_REGRASPS
    assert r["success"] and r["stop_reason"] == "diverging"
    assert seen["loop"].regrasp_on == ("diverging",) and r["regrasp_on"] == "diverging"
    r = run_trial(tasks[0], "reach", seed=0, duration=DURATION, max_regrasps=3, regrasp_on="diverging, limit")
    assert seen["max_regrasps"] == 3 and seen["loop"].regrasp_on == ("diverging", "limit")
    assert r["max_regrasps"] == 3 and r["regrasp_on"] == "diverging,limit"
    r = run_trial(tasks[0], "reach", seed=0, duration=DURATION, max_regrasps=np.int64(2), regrasp_on="limit,diverging")
    assert r["regrasp_on"] == "diverging,limit" and type(r["max_regrasps"]) is int  # a set, in one order
    assert r["error_window_mm"] == 0.0 and seen["loop"].error_window_mm == 0.0  # on the finger's path
    r = run_trial(tasks[0], "reach", seed=0, duration=DURATION, error_window_mm=10)
    assert r["error_window_mm"] == 10.0 and seen["loop"].error_window_mm == 10.0


@pytest.mark.parametrize("argv, message", [
    (["--max-regrasps", "11"], "max_regrasps (--max-regrasps) must be an integer in [0, 10], got 11"),
    (["--regrasp-on", "converged"], "must list stop reasons a regrasp may follow, from diverging"),
    (["--regrasp-on", ""], "regrasp_on (--regrasp-on) must list stop reasons"),
])
def test_bad_loop_options_are_one_line_and_nothing_is_written(tmp_path, capsys, argv, message):
    assert _bench(tmp_path / "run", *argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "run" / "results.jsonl").exists()


def test_trials_written_before_regrasp_on_was_recorded_resume_as_diverging(tmp_path):
    out = tmp_path / "old"
    first = run_bench(make_tasks(1, seed=0), ["spaced"], out, duration=0.5, progress=False)
    old = [{k: v for k, v in r.items() if k != "regrasp_on"} for r in first]
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in old))
    again = run_bench(make_tasks(1, seed=0), ["spaced", "random"], out, resume=True, duration=0.5, progress=False)
    assert len(again) == 2 and again[1]["regrasp_on"] == "diverging"
    with pytest.raises(InvalidInput, match="--regrasp-on diverging, not --regrasp-on limit"):
        run_bench(make_tasks(1, seed=0), ["spaced"], out, resume=True, duration=0.5, regrasp_on="limit",
                  progress=False)


def test_trials_resume_only_under_their_error_window(tmp_path):
    out = tmp_path / "w"
    first = run_bench(make_tasks(1, seed=0), ["spaced"], out, duration=0.5, error_window_mm=10, progress=False)
    assert first[0]["error_window_mm"] == 10.0
    with pytest.raises(InvalidInput, match="--error-window-mm 10, not --error-window-mm 0"):
        run_bench(make_tasks(1, seed=0), ["spaced"], out, resume=True, duration=0.5, progress=False)
    old = [{k: v for k, v in r.items() if k != "error_window_mm"} for r in first]  # before it was recorded: 0
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in old))
    again = run_bench(make_tasks(1, seed=0), ["spaced", "random"], out, resume=True, duration=0.5, progress=False)
    assert len(again) == 2 and again[1]["error_window_mm"] == 0.0


def test_the_trials_error_window_is_checked_as_the_loop_checks_it():
    from shapegrasp.bench.trial import check_loop_options

    assert check_loop_options(1, "diverging", np.int64(10)) == (1, "diverging", 10.0)
    for bad in (0.5, 31.0, True, "10"):
        with pytest.raises(InvalidInput, match=r"error_window_mm \(--error-window-mm\)"):
            check_loop_options(1, "diverging", bad)


@pytest.mark.parametrize("value", ["-2", "1e308", "abc"])
def test_a_bad_error_window_is_one_argparse_line_and_nothing_is_written(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as exit_:
        _bench(tmp_path / "run", "--error-window-mm", value)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "--error-window-mm must be 0 (on the fingers' paths) or an arc sigma in [1, 30] mm" in err
    assert not (tmp_path / "run").exists()


def test_a_results_file_with_a_line_that_is_not_a_record_is_refused_by_name(tmp_path, capsys):
    (tmp_path / "results.jsonl").write_text('{"key": "t000|spaced|0"}\nhello\n')
    assert _bench(tmp_path, "--resume") == 2
    err = capsys.readouterr().err
    assert "results.jsonl' line 2 is not a JSON record" in err and err.count("\n") == 1


def test_a_resume_on_another_task_set_names_both(tmp_path, capsys):
    assert _bench(tmp_path / "run", methods="spaced") == 0
    capsys.readouterr()
    assert main(["bench", "--tasks", "2", "--methods", "spaced", "--backend", "fake", "--workers", "1", "--no-progress",
                 "--duration", "0.5", "--out", str(tmp_path / "run"), "--resume"]) == 2
    assert "holds another task set (1 task(s)) than this run's --tasks 2 --seed 0" in capsys.readouterr().err


def test_a_bench_that_cannot_start_leaves_no_files(tmp_path, capsys, monkeypatch):
    from shapegrasp.bench import runner

    def unreachable(*args, **kwargs):
        raise InvalidInput("cannot reach the Dask scheduler at 'tcp://127.0.0.1:1': refused")

    monkeypatch.setattr(runner, "_run_dask", unreachable)
    assert _bench(tmp_path / "new", "--scheduler", "tcp://127.0.0.1:1", methods="spaced") == 2
    assert not (tmp_path / "new").exists()  # no tasks.json, no empty results.jsonl, no folder
    (tmp_path / "kept").mkdir()
    assert _bench(tmp_path / "kept", "--scheduler", "tcp://127.0.0.1:1", methods="spaced") == 2
    assert (tmp_path / "kept").is_dir() and not any((tmp_path / "kept").iterdir())  # the user's folder stays
