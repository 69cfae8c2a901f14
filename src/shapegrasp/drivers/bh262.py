"""Barrett BH8-262 driver over RS-232 (pyserial), supervisory ASCII protocol.

Each command is one line terminated by a carriage return; the hand echoes
it, prints any result, and ends every reply with the prompt ``=> ``. Errors
come back as ``ERR n``. Motor prefixes: ``1``, ``2``, ``3`` (fingers), ``S``
(spread), ``G`` (the three fingers). Commands used: ``HI`` (initialise),
``M`` (move to counts), ``IC``/``IO`` (incremental close/open), ``T``
(terminate: stop the motors), ``FGET P`` (positions), ``FGET SG`` (strain
gauges), ``FSET`` (velocity and strain limits), ``PSET BAUD`` (baud rate).

Units: fingers 0-17,500 counts for 0-140 deg, spread 0-3,150 counts for
0-180 deg; the interface is radians.

Fail-safe: every read has a timeout; positions are checked against the
limits before anything is sent; a strain above ``strain_limit`` stops the
motors; any fault (no reply, a garbled reply, ``ERR n``, a lost port)
sends ``T`` where the port still works, and raises :class:`HandFault`.
"""

import re
import time

import numpy as np

from ..errors import HandFault, InvalidInput, MissingDependency
from . import register
from .base import Hand, HandError, HandState

__all__ = ["BH262", "FINGER_COUNTS", "SPREAD_COUNTS"]

FINGER_COUNTS = 17500  # counts at 140 deg
SPREAD_COUNTS = 3150  # counts at 180 deg
FINGER_RAD_PER_COUNT = np.deg2rad(140.0) / FINGER_COUNTS
SPREAD_RAD_PER_COUNT = np.pi / SPREAD_COUNTS
PROMPT = b"=> "
_ERR = re.compile(r"ERR\s+(\d+)")


try:
    from termios import error as _TermiosError
except ImportError:  # not a POSIX system
    class _TermiosError(Exception):
        pass


def _serial():
    try:
        import serial
    except ImportError:
        raise MissingDependency("the BH8-262 driver needs pyserial: pip install 'shapegrasp[hardware]'") from None
    return serial


@register("bh262")
class BH262(Hand):
    """The real BH8-262 (or its emulator) on a serial port.

    Parameters
    ----------
    port : str
        Device path or pyserial URL.
    baud : int
        Baud rate (the hand's default is 9600).
    timeout : float
        Longest wait for a reply to an ordinary command (s).
    move_timeout : float
        Longest wait for a motion command, which replies when done (s).
    init_timeout : float
        Longest wait for ``HI`` (s).
    strain_limit : int, optional
        Strain-gauge reading that stops the motion (counts).
    velocity : int, optional
        Finger close/open velocity set with ``FSET`` at initialisation.
    """

    def __init__(self, port, baud=9600, timeout=1.0, move_timeout=15.0, init_timeout=30.0, strain_limit=None,
                 velocity=None):
        serial = _serial()
        self.port_name = str(port)
        self.timeout, self.move_timeout, self.init_timeout = float(timeout), float(move_timeout), float(init_timeout)
        self.strain_limit = None if strain_limit is None else int(strain_limit)
        self.velocity = None if velocity is None else int(velocity)
        try:
            self._port = serial.serial_for_url(self.port_name, baudrate=int(baud), timeout=0.05, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise HandFault(f"cannot open serial port '{self.port_name}': {exc}") from None
        self._targets = np.zeros(3)
        self.log = []  # (command, reply) pairs, for diagnosis

    @classmethod
    def from_spec(cls, target, **options):
        kwargs = {}
        for key, value in options.items():
            if key not in {"baud", "timeout", "move_timeout", "init_timeout", "strain_limit", "velocity"}:
                raise InvalidInput(f"'{key}' is not a BH8-262 option, must be one of baud, timeout, move_timeout, "
                                   "init_timeout, strain_limit, velocity")
            try:
                kwargs[key] = float(value) if "timeout" in key else int(value)
            except ValueError:
                raise InvalidInput(f"BH8-262 option {key}={value!r} is not a number") from None
        return cls(target, **kwargs)

    # -- protocol -----------------------------------------------------------
    def command(self, text, timeout=None):
        """Send one command; return its reply lines (echo and prompt removed)."""
        serial = _serial()
        timeout = self.timeout if timeout is None else timeout
        try:
            self._port.reset_input_buffer()
            self._port.write(text.encode("ascii") + b"\r")
            buf = b""
            deadline = time.monotonic() + timeout
            while not buf.endswith(PROMPT):
                if time.monotonic() > deadline:
                    raise HandFault(f"no reply from the hand to '{text}' within {timeout:g} s")
                chunk = self._port.read(self._port.in_waiting or 1)
                buf += chunk
        except (serial.SerialException, OSError, _TermiosError) as exc:
            raise HandFault(f"lost the serial port '{self.port_name}' during '{text}': {exc}") from None
        try:
            reply = buf[: -len(PROMPT)].decode("ascii")
        except UnicodeDecodeError:
            raise HandFault(f"garbled reply from the hand to '{text}': {buf[:40]!r}") from None
        lines = [ln.strip() for ln in reply.replace("\r", "\n").split("\n") if ln.strip()]
        if not lines or lines[0] != text:
            raise HandFault(f"garbled reply from the hand to '{text}': expected its echo, got {reply[:40]!r}")
        self.log.append((text, lines[1:]))
        for line in lines[1:]:
            m = _ERR.search(line)
            if m:
                raise HandError(int(m.group(1)), text)
        return lines[1:]

    def _safe(self, fn, *args, **kwargs):
        """Run a protocol step; on any fault try to stop the motors, then re-raise."""
        try:
            return fn(*args, **kwargs)
        except HandError:
            self._try_stop()
            raise
        except HandFault:
            self._try_stop()
            raise

    def _try_stop(self):
        try:
            self._port.write(b"T\r")
            self._port.flush()
        except Exception:  # the port may be gone: nothing more can be done
            pass

    # -- the interface ------------------------------------------------------
    def initialize(self):
        self._safe(self.command, "HI", self.init_timeout)
        if self.velocity is not None:
            self._safe(self.command, f"GFSET MCV {self.velocity} MOV {self.velocity}")
        if self.strain_limit is not None:
            self._safe(self.command, f"GFSET HSG {self.strain_limit}")
        self._targets = self.read().finger_rad

    def set_spread(self, spread_rad):
        lo, hi = self.SPREAD_RANGE
        if not (np.isfinite(spread_rad) and lo <= spread_rad <= hi + 1e-9):
            raise InvalidInput(f"spread {spread_rad!r} rad is outside the hand's range [0, pi]: not sent")
        counts = int(round(min(spread_rad, hi) / SPREAD_RAD_PER_COUNT))
        self._safe(self.command, f"SM {counts}", self.move_timeout)

    def move_fingers(self, targets_rad, incremental=False):
        t = np.asarray(targets_rad, float).reshape(-1)
        if t.shape != (3,) or not np.isfinite(t).all():
            raise InvalidInput(f"finger targets must be 3 finite angles (rad), got {targets_rad!r}")
        new = self._targets + t if incremental else t
        lo, hi = self.FINGER_RANGE
        if (new < lo - 1e-9).any() or (new > hi + 1e-9).any():
            raise InvalidInput(
                f"finger targets {np.round(new, 4).tolist()} rad are outside the hand's range [0, {hi:.4f}]: not sent"
            )
        counts = np.round(np.clip(new, lo, hi) / FINGER_RAD_PER_COUNT).astype(int)
        if incremental:
            steps = counts - np.round(self._targets / FINGER_RAD_PER_COUNT).astype(int)
            for motor, step in zip("123", steps):
                if step:
                    self._safe(self.command, f"{motor}{'IC' if step > 0 else 'IO'} {abs(step)}", self.move_timeout)
        elif (counts == counts[0]).all():
            self._safe(self.command, f"GM {counts[0]}", self.move_timeout)
        else:
            for motor, c in zip("123", counts):
                self._safe(self.command, f"{motor}M {c}", self.move_timeout)
        self._targets = counts * FINGER_RAD_PER_COUNT
        self._check_strain()
        return self._targets.copy()

    def _numbers(self, lines, n, what):
        values = [int(v) for line in lines for v in re.findall(r"-?\d+", line)]
        if len(values) != n:
            raise HandFault(f"garbled reply to {what}: expected {n} numbers, got {lines!r}")
        return np.array(values)

    def read_strain(self):
        return self._numbers(self._safe(self.command, "123FGET SG"), 3, "FGET SG")

    def _check_strain(self):
        if self.strain_limit is None:
            return
        strain = self.read_strain()
        if (strain >= self.strain_limit).any():
            self._try_stop()
            raise HandFault(f"strain {strain.tolist()} at or over the limit {self.strain_limit}: motors stopped")

    def read(self):
        pos = self._numbers(self._safe(self.command, "123SFGET P"), 4, "FGET P")
        strain = self.read_strain()
        if self.strain_limit is not None and (strain >= self.strain_limit).any():
            self._try_stop()
            raise HandFault(f"strain {strain.tolist()} at or over the limit {self.strain_limit}: motors stopped")
        return HandState(finger_rad=pos[:3] * FINGER_RAD_PER_COUNT, spread_rad=float(pos[3] * SPREAD_RAD_PER_COUNT),
                         force=strain.astype(float))

    @property
    def target(self):
        return self._targets.copy()

    def stop(self):
        """Terminate motor control (``T``); never raises."""
        try:
            self.command("T")
        except HandFault:
            self._try_stop()

    def set_baud(self, baud):
        """Change the hand's baud rate (``PSET BAUD``) and the port's."""
        self._safe(self.command, f"PSET BAUD {int(baud)}")
        self._port.baudrate = int(baud)

    def close(self):
        try:
            self._port.close()
        except Exception:
            pass
