"""Setup files: version 2 (the picked grasp), version 1 still read, file mode, chosen_grasp."""

import json
import os
import stat

import numpy as np
import pytest

from common import heptagon, pixel_disk
from shapegrasp.errors import InvalidInput
from shapegrasp.selection import select_grasp
from shapegrasp.tasksetup import SETUP_FILE_VERSION, TaskSetup, chosen_grasp, load_setup, save_setup

DESIRED = [[0, 0], [10, 0], [0, 10]]


def test_version_2_round_trips_the_picked_grasp(tmp_path):
    grasp = {"rank": 2, "theta_c_deg": 20.0, "phi_deg": 120.0, "finger_theta_deg": [140.0, 260.0, 20.0],
             "total_delta_r": 29.5}
    save_setup(TaskSetup(point=(1.0, 2.0), desired=np.array(DESIRED, float), grasp=grasp), tmp_path / "s.json")
    data = json.loads((tmp_path / "s.json").read_text())
    assert SETUP_FILE_VERSION == 2 and data["version"] == 2 and data["grasp"] == grasp
    assert load_setup(tmp_path / "s.json").grasp == grasp


def test_version_1_files_are_still_read(tmp_path):
    (tmp_path / "v1.json").write_text(json.dumps({"version": 1, "point": [1, 2], "desired": DESIRED}))
    assert load_setup(tmp_path / "v1.json").grasp is None


@pytest.mark.parametrize("data,message", [
    ({"version": 1, "point": [1, 2], "desired": DESIRED, "grasp": None}, "unknown field 'grasp'"),
    ({"version": 2, "point": [1, 2], "desired": DESIRED, "grasp": {"rank": 0}}, "field 'grasp' must be"),
    ({"version": 2, "point": [1, 2], "desired": DESIRED,
      "grasp": {"rank": -1, "theta_c_deg": 0, "phi_deg": 90, "finger_theta_deg": [1, 2, 3], "total_delta_r": 1}},
     "grasp.rank"),
    ({"version": 2, "point": [1, 2], "desired": DESIRED,
      "grasp": {"rank": 0, "theta_c_deg": "x", "phi_deg": 90, "finger_theta_deg": [1, 2, 3], "total_delta_r": 1}},
     "grasp.theta_c_deg"),
    ({"version": 3, "point": [1, 2], "desired": DESIRED}, "field 'version' is 3"),
])
def test_malformed_grasp_or_version_names_the_field(tmp_path, data, message):
    (tmp_path / "s.json").write_text(json.dumps(data))
    with pytest.raises(InvalidInput, match=message):
        load_setup(tmp_path / "s.json")


def test_bug12_setup_files_get_the_umask_mode(tmp_path):
    # Written through _files.atomic_path, whose mkstemp used to leave 0600 (fixed in atomic_path).
    old = os.umask(0o022)
    try:
        save_setup(TaskSetup(point=(1.0, 2.0), desired=np.array(DESIRED, float)), tmp_path / "s.json")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "s.json").stat().st_mode) == 0o644


@pytest.mark.parametrize("method", ["paper", "reach"])
def test_chosen_grasp_finds_the_picked_rank_again(method):
    center = (100.0, 100.0)
    initial = pixel_disk(radius=60, center=(100, 100), size=200)
    best = select_grasp(initial, np.array(heptagon(center)), center=center, method=method, px_per_mm=1.5)
    assert len(best.ranked) >= 3
    opt = best.ranked[2]
    pick = {"rank": 2, "method": method, "theta_c_deg": opt.theta_c_deg, "phi_deg": opt.phi_deg,
            "finger_theta_deg": list(opt.finger_theta_deg), "total_delta_r": opt.total_delta_r,
            "config": opt.config, "score": opt.score}
    setup = TaskSetup(point=center, desired=np.zeros((3, 2)), grasp=pick)
    assert chosen_grasp(setup, best).theta_c_deg == pytest.approx(opt.theta_c_deg)
    assert chosen_grasp(TaskSetup(point=center, desired=np.zeros((3, 2))), best) is best
    if method == "reach":
        other = {**pick, "config": {k: v + 7 for k, v in opt.config.items()}}
    else:
        other = {**pick, "theta_c_deg": opt.theta_c_deg + 7}
    with pytest.raises(InvalidInput, match="not at that rank"):
        chosen_grasp(TaskSetup(point=center, desired=np.zeros((3, 2)), grasp=other), best)
    with pytest.raises(InvalidInput, match="not at that rank"):  # picked with the other method
        chosen_grasp(TaskSetup(point=center, desired=np.zeros((3, 2)),
                               grasp={**pick, "method": "paper" if method == "reach" else "reach"}), best)


def test_a_saved_best_grasp_far_from_this_images_best_is_said_and_the_best_is_used():
    import warnings

    center = (100.0, 100.0)
    initial = pixel_disk(radius=60, center=(100, 100), size=200)
    best = select_grasp(initial, np.array(heptagon(center)), center=center, method="reach", px_per_mm=1.5)
    saved = {"rank": 0, "method": "reach", "theta_c_deg": best.theta_c_deg, "phi_deg": best.phi_deg,
             "finger_theta_deg": [0.0, 0.0, 0.0], "total_delta_r": 0.0}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # within the tolerance: no word
        near = {**saved, "theta_c_deg": best.theta_c_deg + 359.0}  # 1 deg away, across the wrap
        assert chosen_grasp(TaskSetup(point=center, desired=np.zeros((3, 2)), grasp=near), best) is best
    far = {**saved, "theta_c_deg": best.theta_c_deg + 183.0}
    with pytest.warns(UserWarning, match="177.0 deg from the one the setup saved"):
        assert chosen_grasp(TaskSetup(point=center, desired=np.zeros((3, 2)), grasp=far), best) is best
