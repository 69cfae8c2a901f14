"""An emulated BH8-262 on a pseudo-terminal.

It speaks the supervisory protocol the driver speaks (echo, reply, ``=> ``
prompt, ``ERR n``), keeps the hand's limits, takes the time a real motion
and the serial line at its baud rate take (scaled by ``time_scale``), and
can be told to fail: ``fault`` set to
``"silence"`` (never answers), ``"garbage"`` (answers noise), ``"err"``
(answers ``ERR 32`` once), ``"disconnect"`` (hangs up now) or
``"disconnect_mid_move"`` (hangs up halfway through the next motion).
``contact_counts`` puts an object in the fingers' way: a finger stops there
and its strain rises with how far it is pushed past it.

    with HandEmulator(time_scale=0.1) as emu:
        hand = BH262(emu.device)
"""

import os
import re
import select
import threading
import time
import tty

import numpy as np

from .bh262 import FINGER_COUNTS, SPREAD_COUNTS

__all__ = ["HandEmulator"]

_COMMAND = re.compile(r"^(?P<motors>[123SG]*)(?P<cmd>HI|IC|IO|M|T|C|O|FGET|FSET|PSET)\b\s*(?P<args>.*)$")
FINGER_SPEED = 12000.0  # (counts/s) about 1.5 s for a full close
SPREAD_SPEED = 3150.0  # (counts/s)
STRAIN_PER_COUNT = 0.2  # strain-gauge counts per count pushed past contact
DEFAULT_STEP = 1000  # IC/IO step when none is given (counts)


class HandEmulator:
    """A BH8-262 served on a pty; ``device`` is the path to open.

    Parameters
    ----------
    time_scale : float
        Multiplies every motion's duration (0 for instant motions).
    contact_counts : sequence of 3 int, optional
        Finger positions where an object blocks F1, F2, F3.
    """

    def __init__(self, time_scale=1.0, contact_counts=None):
        self.time_scale = float(time_scale)
        self.contact = None if contact_counts is None else np.asarray(contact_counts, float)
        self.position = {"1": 0.0, "2": 0.0, "3": 0.0, "S": 0.0}
        self.props = {"HSG": None, "MCV": None, "MOV": None}
        self.fault = None
        self.received = []  # every command line received, in order
        self.baud = 9600
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        self._running = False
        self._thread = None
        self._lock = threading.Lock()

    # -- lifecycle ----------------------------------------------------------
    def start(self):
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="bh262-emulator", daemon=True)
        self._thread.start()
        return self

    def close(self):
        self.hang_up()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()
        return False

    def hang_up(self):
        """Close the emulator's side: the client sees the device disappear."""
        self._running = False
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = -1

    # -- serving ------------------------------------------------------------
    def _write(self, data):
        if self._master >= 0:
            os.write(self._master, data)

    def _serve(self):
        buf = b""
        while self._running:
            try:
                ready, _, _ = select.select([self._master], [], [], 0.05)
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                data = os.read(self._master, 1024)
            except OSError:
                return
            buf += data
            while b"\r" in buf:
                line, buf = buf.split(b"\r", 1)
                self._handle(line.decode("ascii", "replace").strip())
                if not self._running:
                    return

    def _handle(self, line):
        self.received.append(line)
        fault = self.fault
        if fault == "disconnect":
            self.hang_up()
            return
        if fault == "silence":
            return
        if fault == "garbage":
            self._write(b"\xff\xfe\x13#@!\r\n" + b"=> ")
            return
        if fault == "err":
            self.fault = None
            self._reply(line, ["ERR 32"])
            return
        try:
            out = self._execute(line)
        except _Err as exc:
            out = [f"ERR {exc.code}"]
        if self._running:
            self._reply(line, out)

    def _reply(self, line, out):
        text = line + "\r\n" + "".join(o + "\r\n" for o in out) + "=> "
        if self.time_scale:  # the serial line's own time: 10 bits a byte, both ways
            time.sleep((len(line) + 1 + len(text)) * 10.0 / self.baud * self.time_scale)
        self._write(text.encode("ascii"))

    # -- the hand -----------------------------------------------------------
    def _motors(self, prefix, default="123S"):
        motors = prefix.replace("G", "123") or default
        return [m for m in "123S" if m in motors]

    def _execute(self, line):
        if line == "":
            return []
        m = _COMMAND.match(line)
        if not m:
            raise _Err(32)
        motors, cmd, args = m.group("motors"), m.group("cmd"), m.group("args").split()
        if cmd == "HI":
            for k in self._motors(motors):
                self._move(k, 0.0)
            return []
        if cmd == "T":
            return []
        if cmd in ("M", "C", "O", "IC", "IO"):
            targets = {}
            for k in self._motors(motors, "123" if cmd in ("IC", "IO", "C", "O") else "123S"):
                top = SPREAD_COUNTS if k == "S" else FINGER_COUNTS
                if cmd == "M":
                    if len(args) != 1:
                        raise _Err(1024 if len(args) > 1 else 128)
                    value = _int(args[0])
                elif cmd in ("IC", "IO"):
                    step = _int(args[0]) if args else DEFAULT_STEP
                    value = self.position[k] + (step if cmd == "IC" else -step)
                else:
                    value = top if cmd == "C" else 0
                if not 0 <= value <= top:
                    raise _Err(128)
                targets[k] = float(value)
            self._motion(targets)
            return []
        if cmd == "FGET":
            if not args:
                raise _Err(64)
            if args[0] == "P":
                return [" ".join(str(int(round(self.position[k]))) for k in self._motors(motors))]
            if args[0] == "SG":
                return [" ".join(str(int(round(self._strain(k)))) for k in self._motors(motors, "123") if k != "S")]
            raise _Err(64)
        if cmd == "FSET":
            if len(args) % 2:
                raise _Err(128)
            for key, value in zip(args[::2], args[1::2]):
                if key not in self.props:
                    raise _Err(64)
                self.props[key] = _int(value)
            return []
        if cmd == "PSET":
            if len(args) != 2 or args[0] != "BAUD":
                raise _Err(64)
            self.baud = _int(args[1])
            return []
        raise _Err(32)

    def _strain(self, k):
        if self.contact is None or k == "S":
            return 0.0
        past = getattr(self, "_pushed", {}).get(k, 0.0)
        return STRAIN_PER_COUNT * past

    def _move(self, k, value):
        self.position[k] = value

    def _motion(self, targets):
        """Move like the hand: for the time it takes, stopping at contact or the strain limit."""
        if not hasattr(self, "_pushed"):
            self._pushed = {}
        durations = [abs(v - self.position[k]) / (SPREAD_SPEED if k == "S" else FINGER_SPEED)
                     for k, v in targets.items()]
        duration = max(durations, default=0.0) * self.time_scale
        if self.fault == "disconnect_mid_move":
            time.sleep(duration / 2)
            self.hang_up()
            return
        if duration:
            time.sleep(duration)
        for k, v in targets.items():
            if k != "S" and self.contact is not None:
                c = self.contact["123".index(k)]
                if v > c:
                    self._pushed[k] = v - c
                    limit = self.props["HSG"]
                    if limit is not None and self._strain(k) > limit:
                        self._pushed[k] = limit / STRAIN_PER_COUNT
                    v = c + 0.25 * self._pushed[k]  # compliant contact: a little travel past it
                else:
                    self._pushed[k] = 0.0
            self.position[k] = v


class _Err(Exception):
    def __init__(self, code):
        self.code = code


def _int(text):
    try:
        return int(text)
    except ValueError:
        raise _Err(128) from None
