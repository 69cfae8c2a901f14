import pytest

from shapegrasp.errors import InvalidInput
from shapegrasp.runrecord import RUN_RECORD_VERSION, RunRecord

FIELDS = dict(object={"name": "sponge"}, target="contour", seed=0, backend="fake", hand="barrett", method="reach",
              controller="pid", config={"yaw_deg": 1.0, "spread_deg": 2.0}, alignment={"method": "reach"},
              px_per_mm=3.0, palm_center_px=[320.0, 240.0], settings={}, selection={}, center=[1.0, 2.0],
              initial_contour=[[0, 0], [1, 0], [0, 1]], desired_contour=[[0, 0], [1, 0], [0, 1]])


def test_round_trip_and_versions():
    r = RunRecord(**FIELDS)
    d = r.to_dict()
    assert d["version"] == RUN_RECORD_VERSION and RunRecord.from_dict(d) == r
    with pytest.raises(InvalidInput, match="has version 1, this shapegrasp reads version"):
        RunRecord.from_dict(d | {"version": 1}, "run log 'x'")
    broken = dict(d)
    del broken["config"]
    with pytest.raises(InvalidInput, match="lacks field.*config"):
        RunRecord.from_dict(broken)
