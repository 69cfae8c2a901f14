"""Every settings record refuses a bad number with the project's one-line error, and stores good ones plainly."""

import dataclasses
import json
import math

import numpy as np
import pytest

from shapegrasp import soft_objects
from shapegrasp.checks import COUNT, NON_NEGATIVE, POSITIVE, Range, angles, number
from shapegrasp.control import JacobianGains, PIDGains
from shapegrasp.errors import InvalidInput
from shapegrasp.fakesim import FakeConfig
from shapegrasp.reach import ReachSettings
from shapegrasp.shaping import LoopConfig
from shapegrasp.simulation import SimConfig

RECORDS = [PIDGains, JacobianGains, FakeConfig, ReachSettings, LoopConfig, SimConfig]
NOT_NUMBERS = {  # fields that hold something else (checked by their own rules)
    LoopConfig: {"controller", "gains", "jacobian", "restore", "travel_end", "regrasp_on", "segmentation"},
}
OPTIONAL = {(LoopConfig, "max_force"), (LoopConfig, "contact_force"), (SimConfig, "solver_iterations")}


def _numeric_fields(cls):
    return [f.name for f in dataclasses.fields(cls) if f.name not in NOT_NUMBERS.get(cls, set())
            and f.name != "misalign_deg"]


@pytest.mark.parametrize("cls", RECORDS, ids=lambda c: c.__name__)
def test_every_number_of_every_record_refuses_what_is_not_a_number(cls):
    for name in _numeric_fields(cls):
        for bad in ("1", True, False, float("nan"), math.inf, [1.0], object()) + (() if (cls, name) in OPTIONAL
                                                                                 else (None,)):
            with pytest.raises(InvalidInput, match=rf"^(\w+ )*{name}( \(--[-a-z]+\))? must be .*, got "):
                cls(**{name: bad})


@pytest.mark.parametrize("cls", RECORDS, ids=lambda c: c.__name__)
def test_numpy_numbers_are_taken_and_stored_as_their_fields_type(cls):
    default = cls()
    annotations = {f.name: f.type for f in dataclasses.fields(cls)}
    for name in _numeric_fields(cls):
        value = getattr(default, name)
        if value is None:
            continue
        kind = {"int": int, "float": float}.get(annotations[name], annotations[name])  # the declared type
        given = np.int64(value) if kind is int else np.float32(value)
        if kind is float and float(np.float32(value)) != value:  # float32 rounding may leave the range
            given = np.float64(value)
        stored = getattr(cls(**{name: given}), name)
        assert type(stored) is kind and stored == pytest.approx(value, rel=1e-6), name
    if hasattr(default, "to_dict"):
        json.dumps(default.to_dict())


@pytest.mark.parametrize("cls", RECORDS, ids=lambda c: c.__name__)
def test_every_number_of_every_record_refuses_what_is_out_of_its_range(cls):
    # a far value on either side of every field's range (the ranges each record declares)
    for name in _numeric_fields(cls):
        default = getattr(cls(), name)
        for bad in (-1e12, 1e12):
            try:
                got = getattr(cls(**{name: int(bad) if isinstance(default, int) else bad}), name)
            except InvalidInput as exc:
                assert name in str(exc)  # its range, or (closed_mm) the field it must stay below
            else:  # unbounded on that side: the value is kept as given
                assert got == bad, name


def test_pad_lengths_are_checked():
    from shapegrasp.hands.base import Pad

    assert type(Pad(np.float32(2.0), 9).radius) is float
    for bad in ("2", -1.0, float("nan"), None):
        with pytest.raises(InvalidInput, match=r"^pad flat_half must be a number >= 0, got"):
            Pad(bad, 9.5)


@pytest.mark.parametrize("cls", [FakeConfig, SimConfig], ids=lambda c: c.__name__)
def test_misalignment_is_three_angles(cls):
    assert cls(misalign_deg=np.array([1, -2, 3])).misalign_deg == (1.0, -2.0, 3.0)
    for bad in (None, 5.0, (1.0, 2.0), (0.0, 0.0, 25.0), ("a", 0, 0), (0.0, float("nan"), 0.0)):
        with pytest.raises(InvalidInput, match=r"misalign_deg must be 3 angles within \+-20 deg, got"):
            cls(misalign_deg=bad)


def test_soft_object_material_is_checked_the_same_way():
    sponge = soft_objects.load("sponge-disk")
    assert type(sponge.with_material(young=np.float32(2e4)).young) is float
    for name, bad in (("young", "stiff"), ("friction", True), ("layers", 2.0), ("thickness", float("nan"))):
        with pytest.raises(InvalidInput, match=rf"^object {name} must be .*, got"):
            sponge.with_material(**{name: bad})


def test_ranges_say_what_they_allow():
    assert POSITIVE.describe() == "a positive number"
    assert NON_NEGATIVE.describe() == "a number >= 0"
    assert COUNT.describe() == "a positive integer"
    assert Range(0.0, 90.0, low_open=True, high_open=True, unit="deg").describe() == "a number in (0, 90) deg"
    assert Range(0, 10, integer=True).describe() == "an integer in [0, 10]"
    assert Range(0.0, low_open=True, optional=True).describe() == "a positive number or None"
    assert number("n", np.int32(3), COUNT) == 3 and type(number("n", np.int32(3), COUNT)) is int
    assert number("x", None, Range(optional=True)) is None
    with pytest.raises(InvalidInput, match=r"^n must be a positive integer, got 0$"):
        number("n", 0, COUNT)
    with pytest.raises(InvalidInput, match=r"^x must be a number in \[0, 1\), got 1$"):
        number("x", 1, Range(0.0, 1.0, high_open=True))
    assert angles("a", [0, 1, 2], 3, 5.0) == (0.0, 1.0, 2.0)
