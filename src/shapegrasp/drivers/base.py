"""The hand interface, its state record and fail-safe helpers."""

import contextlib
import signal
from dataclasses import dataclass, field

import numpy as np

from ..errors import HandError, HandFault  # noqa: F401  (HandError: re-exported)

# Barrett's status codes (a bitmask), as the BarrettHand API documents them.
ERR_MEANINGS = {
    1: "no motor board found",
    2: "no motor found",
    4: "motor not initialized",
    16: "could not reach position",
    32: "unknown command",
    64: "unknown parameter name",
    128: "invalid value",
    256: "write to a read-only parameter",
    1024: "too many arguments",
    2048: "invalid real-time header",
    4096: "invalid motor prefix",
    8192: "overtemperature fault",
    16384: "aborted by Ctrl-C",
}


def err_meaning(code):
    """What an ``ERR n`` means, decoding Barrett's bitmask where it can."""
    if code in ERR_MEANINGS:
        return ERR_MEANINGS[code]
    parts = [text for bit, text in ERR_MEANINGS.items() if code & bit]
    return " and ".join(parts) if parts else "meaning unknown (see the BH8-262 manual)"


@dataclass
class HandState:
    """One reading of a hand.

    Attributes
    ----------
    finger_rad : (3,) float ndarray
        Proximal joint angles of F1, F2, F3.
    spread_rad : float
    force : (3,) float ndarray
        Contact force per finger, in the hand's :attr:`Hand.force_unit` (N
        for the simulation; for the BH8-262, strain counts away from each
        finger's no-load reading).
    """

    finger_rad: np.ndarray
    spread_rad: float
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))


class Hand:
    """Interface of every hand the loop can drive.

    Subclasses implement ``initialize``, ``set_spread``, ``move_fingers``,
    ``read``, ``stop`` and ``close``. ``has_wrist`` says whether
    ``set_yaw`` exists (the BH-262 has no wrist: the user turns it).
    ``holds_speed`` says whether ``move_fingers`` sets a speed that lasts
    until the next command (the BH8-262 in RealTime mode) rather than a
    target: the loop then commands it every frame, while it only watches
    too.

    Attributes
    ----------
    force_unit : str
        The unit of :attr:`HandState.force` for this hand: ``"N"`` here and
        for the simulated hand, ``"strain count"`` for the BH8-262 (the
        distance of ``SG`` from the finger's no-load baseline).
    contact_threshold : float
        A force above this, in `force_unit`, is contact with the object.
    overload_threshold : float
        A force above this, in `force_unit`, must stop the loop. The
        defaults (0.02 N and 25 N) are the shaping loop's former
        ``contact_force`` and ``max_force``.
    """

    finger_names = ("F1", "F2", "F3")
    FINGER_RANGE = (0.0, np.deg2rad(140.0))
    SPREAD_RANGE = (0.0, np.pi)
    has_wrist = False
    holds_speed = False
    force_unit = "N"
    contact_threshold = 0.02  # (force_unit)
    overload_threshold = 25.0  # (force_unit)

    def initialize(self):
        raise NotImplementedError

    def set_spread(self, spread_rad):
        raise NotImplementedError

    def move_fingers(self, targets_rad, incremental=False):
        """Move F1, F2, F3 to `targets_rad` (or by it); returns the targets set."""
        raise NotImplementedError

    def read(self):
        raise NotImplementedError

    def stop(self):
        """Stop every motor; never raises a fault.

        What the motors do next is the hand's: the BH8-262's ``T`` switches
        them off (a loaded finger may back off), it does not hold.

        Returns
        -------
        bool or None
            False when the stop could not be confirmed (the hand did not
            answer it: it may still be moving), True when it was; None
            for a hand that cannot tell (a simulation's stop always holds).
        """
        raise NotImplementedError

    def close(self):
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            self.stop()
        finally:
            self.close()
        return False


STOP_SIGNALS = ("SIGTERM", "SIGHUP", "SIGQUIT")  # besides Ctrl-C (SIGINT): each stops the fingers


@contextlib.contextmanager
def stop_on_signals(hand):
    """Turn SIGTERM, SIGHUP and SIGQUIT into KeyboardInterrupt and stop the hand on any exit.

    Inside the block, Ctrl-C and those signals all raise KeyboardInterrupt
    (the loop catches it and stops the fingers): a terminal or SSH session
    that drops (SIGHUP) must not leave a RealTime hand closing at its last
    speed. Whatever happens, ``hand.stop()`` runs on the way out.
    """

    def _terminate(signum, frame):
        raise KeyboardInterrupt

    previous = {}
    for name in STOP_SIGNALS:
        number = getattr(signal, name, None)
        if number is None:  # (not on this platform)
            continue
        try:
            previous[number] = signal.signal(number, _terminate)
        except ValueError:  # not the main thread: signals cannot be caught here
            break
    try:
        yield hand
    finally:
        try:
            hand.stop()
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)
