import numpy as np
import pytest

from shapegrasp.errors import InvalidInput
from shapegrasp.kinematics import bh8


@pytest.mark.parametrize("phi_deg", [60.0, 90.0, 120.0, 175.0])
@pytest.mark.parametrize("yaw_deg", [-170.0, -30.0, 0.0, 85.0, 179.0])
def test_align_puts_the_real_finger_lines_through_their_contacts(phi_deg, yaw_deg):
    yaw, phi = np.deg2rad(yaw_deg), np.deg2rad(phi_deg)
    lines = bh8.finger_lines(yaw, phi)
    # contacts 5 mm inside each finger's knuckle, on its real line
    contacts = {f: p + (bh8.PALM_OFFSET - 0.005 if f != "F3" else 0.045) * d for f, (p, d) in lines.items()}
    pose = bh8.align(contacts, method="lines")
    assert np.rad2deg(pose["phi"]) == pytest.approx(phi_deg, abs=1e-6)
    assert np.rad2deg((pose["yaw"] - yaw + np.pi) % (2 * np.pi) - np.pi) == pytest.approx(0.0, abs=1e-6)
    assert max(pose["miss"].values()) < 1e-9
    # the paper's approximation (lines through the centre) misses F1 and F2 unless phi is 90 deg
    paper = bh8.align(contacts, method="paper")
    assert paper["miss"]["F3"] < 1e-9
    if abs(np.cos(phi)) > 0.3:
        assert paper["miss"]["F1"] > 1e-3 and paper["miss"]["F2"] > 1e-3
    else:
        assert paper["miss"]["F1"] < 0.01 and paper["miss"]["F2"] < 0.01


def test_lines_miss_the_palm_centre_by_the_pivot_offset_times_cos_phi():
    for phi_deg in (90.0, 120.0, 150.0, 180.0):
        lines = bh8.finger_lines(0.3, np.deg2rad(phi_deg))
        for f in ("F1", "F2"):
            p, d = lines[f]
            miss = abs(p[0] * d[1] - p[1] * d[0])
            assert miss == pytest.approx(bh8.PIVOT_OFFSET * abs(np.cos(np.deg2rad(phi_deg))), abs=1e-12)


def test_align_refuses_an_unknown_method():
    with pytest.raises(InvalidInput, match="not a valid alignment"):
        bh8.align({"F1": [0, 1], "F2": [0, -1], "F3": [1, 0]}, method="nearest")
