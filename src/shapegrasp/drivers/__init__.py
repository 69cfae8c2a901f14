"""Hand drivers: one interface for the simulated and the real hands.

The shaping loop talks to a :class:`Hand`; the simulated BH-262
(:class:`shapegrasp.simulation.SimHand`) and the real one over RS-232
(:class:`shapegrasp.drivers.bh262.BH262`) are implementations. Positions at
the interface are radians; counts are converted inside the drivers.

Drivers register by scheme and open from a spec string::

    hand = drivers.open_hand("bh262:/dev/ttyUSB0")                # the real hand, supervisory mode
    hand = drivers.open_hand("bh262:/dev/pts/5?baud=38400")        # a hand already at 38400 baud
    hand = drivers.open_hand("bh262:/dev/ttyUSB0?mode=realtime&switch_baud=38400")  # RealTime, switched to 38400

Every hand names the unit of its force readings and its contact and
overload thresholds in that unit (``force_unit``, ``contact_threshold``,
``overload_threshold``; :class:`Hand`).

``shapegrasp hand-emulator`` serves an emulated BH8-262 on a pseudo-terminal
and prints its device path, so the real-hardware path can be tried with no
hand.
"""

from ..registry import Registry
from .base import ERR_MEANINGS, Hand, HandError, HandState, stop_on_signals

__all__ = ["Hand", "HandState", "HandError", "ERR_MEANINGS", "register", "open_hand", "names", "stop_on_signals"]

_DRIVERS = Registry("hand driver", attribute="scheme")
register = _DRIVERS.register
names = _DRIVERS.names


def open_hand(spec, **options):
    """Open the hand a spec names, e.g. ``"bh262:/dev/ttyUSB0?baud=9600"``."""
    from ..errors import InvalidInput

    text = str(spec)
    scheme, sep, target = text.partition(":")
    if not sep or scheme not in _DRIVERS:
        allowed = ", ".join(f"'{n}:...'" for n in names())
        raise InvalidInput(f"'{text}' is not a valid hand, must be one of {allowed}")
    target, _, query = target.partition("?")
    given = set()
    for item in filter(None, query.split("&")):
        key, eq, value = item.partition("=")
        if not eq:
            raise InvalidInput(f"hand option '{item}' in '{text}' must be key=value")
        if key in given:
            raise InvalidInput(f"hand option '{key}' is given twice in '{text}': give it once")
        given.add(key)
        options.setdefault(key, value)
    return _DRIVERS.get(scheme).from_spec(target, **options)


from . import bh262  # noqa: E402,F401  (registers the built-in drivers)
