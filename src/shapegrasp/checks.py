"""The numbers a settings record allows, checked with one rule and one message for every record.

A setting's value must be a real number (numpy's included), not a bool and not a string, and finite;
an integer setting must be an integer. A record declares what each of its fields allows as a
:class:`Range` and calls :func:`check_fields` from its ``__post_init__``, which stores each value as a
plain ``float`` (or ``int``), so that its ``to_dict`` is JSON, or raises :class:`InvalidInput` naming the
field, what it allows and what it got:

>>> Range(0.0005, 0.01, unit="s").describe()
'a number in [0.0005, 0.01] s'
>>> number("timestep", "fast", Range(0.0005, 0.01, unit="s"))
Traceback (most recent call last):
...
shapegrasp.errors.InvalidInput: timestep must be a number in [0.0005, 0.01] s, got 'fast'
"""

import math
import numbers
from dataclasses import dataclass

from .errors import InvalidInput

__all__ = ["Range", "POSITIVE", "NON_NEGATIVE", "FINITE", "COUNT", "FRAME_WIDTH", "FRAME_HEIGHT", "is_real", "number",
           "angles", "check_fields"]


def is_real(value):
    """A real number, not a bool (numpy's included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Range:
    """The values a numeric setting allows.

    Attributes
    ----------
    low, high : float
        The bounds (``-inf`` and ``inf``: none).
    low_open, high_open : bool
        Whether a bound itself is refused.
    integer : bool
        Only integers (stored as ``int``).
    optional : bool
        None is allowed too (it means "the default", as the record's docstring says).
    unit : str
        Shown after the bounds in the message (``"s"``, ``"deg"``).
    """

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    optional: bool = False
    unit: str = ""

    def admits(self, value):
        if value is None:
            return self.optional
        if not is_real(value) or (self.integer and not isinstance(value, numbers.Integral)):
            return False
        try:
            if not math.isfinite(value):
                return False
        except OverflowError:  # an int too large for a float: beyond any bound
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def describe(self):
        kind = "integer" if self.integer else "number"
        article = "an" if self.integer else "a"
        if self.high == math.inf and self.low == 0 and self.low_open:
            text = f"a positive {kind}"
        elif self.high == math.inf and self.low == 1 and self.integer and not self.low_open:
            text = "a positive integer"
        elif self.high == math.inf and self.low == -math.inf:
            text = f"a finite {kind}"
        elif self.high == math.inf:
            text = f"{article} {kind} {'>' if self.low_open else '>='} {self.low:g}"
        elif self.low == -math.inf:
            text = f"{article} {kind} {'<' if self.high_open else '<='} {self.high:g}"
        else:
            text = (f"{article} {kind} in {'(' if self.low_open else '['}{self.low:g}, "
                    f"{self.high:g}{')' if self.high_open else ']'}")
        return text + (f" {self.unit}" if self.unit else "") + (" or None" if self.optional else "")


POSITIVE = Range(0.0, low_open=True)
NON_NEGATIVE = Range(0.0)
FINITE = Range()
COUNT = Range(1, integer=True)
FRAME_WIDTH = Range(64, 1920, integer=True, unit="px")  # a simulated camera's frame
FRAME_HEIGHT = Range(48, 1080, integer=True, unit="px")


def number(name, value, allowed, *, prefix=""):
    """`value` as a ``float`` (an ``int`` if `allowed` is an integer range, None if it is None and allowed),
    or :class:`InvalidInput` ``"{prefix}{name} must be {allowed.describe()}, got {value!r}"``."""
    if not allowed.admits(value):
        raise InvalidInput(f"{prefix}{name} must be {allowed.describe()}, got {value!r}")
    if value is None:
        return None
    return int(value) if allowed.integer else float(value)


def angles(name, value, count, limit_deg, *, prefix=""):
    """`value` as a tuple of `count` floats within +-`limit_deg`, or :class:`InvalidInput`."""
    allowed = Range(-limit_deg, limit_deg)
    try:
        items = tuple(value)
    except TypeError:
        items = None
    if items is None or len(items) != count or not all(allowed.admits(a) for a in items):
        raise InvalidInput(f"{prefix}{name} must be {count} angles within +-{limit_deg:g} deg, got {value!r}")
    return tuple(float(a) for a in items)


def check_fields(record, allowed, *, prefix=""):
    """Check the fields of a frozen dataclass `record` named in `allowed` (a dict of name to
    :class:`Range`), in that order, and store each as :func:`number` returns it."""
    for name, rule in allowed.items():
        object.__setattr__(record, name, number(name, getattr(record, name), rule, prefix=prefix))
