"""An emulated BH8-262 on a pseudo-terminal.

It speaks the hand's supervisory and RealTime protocols as Barrett documents
them, keeps the hand's limits, takes the time a real motion and the serial
line at its baud rate take (scaled by ``time_scale``), can hold an object
in the fingers' way, and can be told to fail. Use it as::

    with HandEmulator(time_scale=0.1, contact_counts=(9000, 9000, 9000)) as emu:
        hand = BH262(emu.device)

Behaviours and their sources. M07 is Barrett's BH8-Series User's Manual,
document D3000 AF.00 (firmware 4.3x; pages 30, 31, 38-41, 81), M44 the same
manual for firmware 4.4 (pages 39, 56), API the BarrettHand API 4.4's
``BHandSerialDriver.cpp``, WIKI Barrett's support wiki (Hand/262/Supervisory,
Hand/262/Realtime). The public serial drivers: YARP
(``zohannn/ARoS_ROS_interface_DEPS``, ``barrett_hand_826X.cpp``), MIT
(``Learning-and-Intelligent-Systems/mit-ros-pkg``, ``handif.c``), LG
(``dmiller12/libgripper``, ``barrett_hand_driver.cpp``) and IJS
(``mmmatjaz/BarrettHand``, ``RtServer/bh262.cpp``).

========================================  ==========================  ================================
behaviour                                 emulator                    source
========================================  ==========================  ================================
framing                                   echo, reply lines ending    API ``Interactive``, LG, YARP
                                          ``\\n\\r``, prompt ``=> ``
power-up banner                           printed at ``start()``,     API ``HandReset``
                                          ``power_cycle()`` and
                                          ``RESET``
motor prefixes                            ``1 2 3``, ``S``/``4``,     LG, YARP
                                          ``G`` = 123, none = all
``FGET P`` / ``FGET SG``                  one line, order 1 2 3 S     YARP, MIT
``kM [n]``                                moves to n (or to ``DP``);  M07 p81, API
                                          replies when done           ``HandGoToDifferentPositionsHand``
several motors in one ``M``               move together: the time of  M07 p81
                                          the longest
``IC``/``IO [n]``                         incremental, same timing    API, YARP, MIT
stop short (stall, strain band)           ``ERR 16`` after the move   M44 p39
strain ``SG``                             0-255, 255 = no gauge,      M07 p31, M44 p56, MIT
                                          no load = per-finger
                                          baseline (about 127)
``HSG``/``LSG``                           0-256; 255/256 = off; the   M07 p30, M44 p39
                                          motion stops when SG
                                          leaves [LSG, HSG]
``MCV``/``MOV``                           16-4080; speed MCV/16       M07 p30 (range)
                                          counts/ms (choice)
busy                                      input ignored while a move  WIKI, LG, YARP, MIT
                                          runs, except Ctrl-C (0x03),
                                          which stops it; prompt
``T``                                     motors off (not held)       M44 p56
``PSET BAUD n``                           echo, then n*100 baud;      API ``HandBaud``,
                                          a host at another rate      ``HandleSupervisoryCall``
                                          reads and writes garbage
``RESET``                                 back to 9600, banner        API ``HandReset``
``LOOP``                                  echo, ``*``, control blocks M07 p38-41, API ``RTStart``,
                                          ``C c A a``, Ctrl-C leaves  ``RTUpdate``, WIKI Realtime
RealTime control data                     per motor: LCV (signed      M07 p38, table 4
                                          byte, 4.4 fixed point, x
                                          LCVC), LCPG (unsigned)
RealTime feedback                         ``*``, per motor LFV (int8, M07 p39-41, table 4
                                          /LFVC), LFS (uint8), LFAP
                                          (uint16 big-endian), LFDP
                                          (int8, /LFDPC)
RealTime error                            ``\\n\\rERR n\\n\\r=> ``,   M07 p40, API
                                          back in supervisory mode    ``ExecuteRealtimeCall``
========================================  ==========================  ================================

Choices where no source was found (the protocol notes list them as not
found): ``HI`` takes ``HI_SECONDS``; the default ``IC``/``IO`` step is
``DEFAULT_STEP``; an out-of-range ``M`` or property value answers
``ERR 128``; the strain rises with load (``strain_sign=-1`` makes it fall);
the velocity unit is one count per millisecond; a RealTime gain of 0 leaves
the motor still; in RealTime mode the strain band stops a finger pushing
deeper, without an error; the firmware takes ``FIRMWARE_SECONDS`` per
RealTime block; Ctrl-C while idle answers a prompt.

Faults on demand: ``fault`` set to ``"silence"`` (never answers),
``"garbage"`` (answers noise), ``"err"`` (answers ``ERR 32`` once),
``"disconnect"`` (hangs up now) or ``"disconnect_mid_move"`` (hangs up
halfway through the next motion).

The emulated object: ``contact_counts`` are the finger positions where it
touches F1, F2, F3 (``None`` for no object at a finger). Past contact the
object gives: the strain moves from the baseline by ``stiffness`` counts per
count pushed, and after ``crush_counts`` it is solid and the finger stalls.
:meth:`HandEmulator.place_object` sets or moves it while the emulator runs.
"""

import os
import re
import select
import termios
import threading
import time
import tty

import numpy as np

from .bh262 import FINGER_COUNTS, SPREAD_COUNTS

__all__ = ["HandEmulator", "BANNER"]

BANNER = "\n\rBarrettHand Firmware Version 4.33 (emulated by shapegrasp)\n\r=> "
_COMMAND = re.compile(r"^(?P<motors>[1234SG]*)(?P<cmd>HI|IC|IO|M|T|C|O|FGET|FSET|PSET|LOOP|RESET)\b\s*(?P<args>.*)$")
DEFAULT_VELOCITY = 192  # MCV/MOV default: 12 counts/ms, a full close in about 1.5 s (choice)
SPREAD_SPEED = 3150.0  # (counts/s)
STRAIN_PER_COUNT = 0.05  # object stiffness: strain counts per count pushed past contact
CRUSH_COUNTS = 4000  # compliant travel past contact before the object is solid (counts)
BASELINE = (127, 122, 132)  # no-load SG of F1, F2, F3 (M44 p56: about 100-140)
DEFAULT_STEP = 1000  # IC/IO step when none is given (counts; not found in any source)
HI_SECONDS = 2.0  # how long HI takes at time_scale 1 (not found in any source)
TICK = 0.005  # motion integration step (s of hand time)
RT_CYCLE = 0.01  # hand time one RealTime block advances when time_scale is 0 (s)
FIRMWARE_SECONDS = 0.002  # the firmware's own time per RealTime block (s; not found in any source)
MAX_FINGER_SPEED = 12000.0  # the fastest a finger turns in RealTime mode (counts/s)
RATES = (600, 1200, 2400, 4800, 9600, 19200, 38400)
_TERMIOS_RATE = {getattr(termios, f"B{r}"): r for r in RATES if hasattr(termios, f"B{r}")}
_RT_CONTROL = ("LCV", "LCPG")
_RT_FEEDBACK = (("LFV", 1), ("LFS", 1), ("LFAP", 2), ("LFDP", 1))
FINGERS = "123"
MOTORS = "123S"


def _default_props(motor):
    props = {"MCV": DEFAULT_VELOCITY, "MOV": DEFAULT_VELOCITY, "HSG": 256, "LSG": 256, "DP": 0,
             "LCV": 1, "LCVC": 1, "LCPG": 1, "LFV": 1, "LFVC": 1, "LFS": 1, "LFAP": 1, "LFDP": 1, "LFDPC": 1}
    return props


_PROP_RANGE = {"MCV": (16, 4080), "MOV": (16, 4080), "HSG": (0, 256), "LSG": (0, 256), "DP": (0, FINGER_COUNTS),
               "LCV": (0, 1), "LCVC": (1, 255), "LCPG": (0, 1), "LFV": (0, 1), "LFVC": (1, 255), "LFS": (0, 1),
               "LFAP": (0, 1), "LFDP": (0, 1), "LFDPC": (1, 255)}


class HandEmulator:
    """A BH8-262 served on a pty; ``device`` is the path to open.

    Parameters
    ----------
    time_scale : float
        Multiplies every duration: motions, ``HI`` and the serial line
        (0 for instant replies).
    contact_counts : sequence of 3 (int or None), optional
        Finger positions where an object touches F1, F2, F3.
    stiffness : float
        Strain counts per count a finger pushes past contact.
    crush_counts : float
        Compliant travel past contact before the finger stalls (counts).
    baseline : sequence of 3 int
        No-load strain of each finger.
    gauges : sequence of 3 bool
        Which fingers have a strain gauge (the others read 255).
    strain_sign : {1, -1}
        Whether the strain rises (1) or falls (-1) with load.

    Attributes
    ----------
    received : list of str
        Every command line received (Ctrl-C as ``"^C"``, RealTime blocks as
        ``"<rt C>"``), in order.
    position : dict
        Motor positions (counts) by ``"1"``, ``"2"``, ``"3"``, ``"S"``.
    props : dict
        Per motor, the properties set with ``FSET``.
    baud : int
        The hand's baud rate.
    """

    def __init__(self, time_scale=1.0, contact_counts=None, stiffness=STRAIN_PER_COUNT, crush_counts=CRUSH_COUNTS,
                 baseline=BASELINE, gauges=(True, True, True), strain_sign=1):
        self.time_scale = float(time_scale)
        self.stiffness, self.crush = float(stiffness), float(crush_counts)
        self.baseline = np.asarray(baseline, float)
        self.gauges = tuple(bool(g) for g in gauges)
        self.strain_sign = 1.0 if strain_sign >= 0 else -1.0
        self.contact = [None] * 3
        self.place_object(contact_counts)
        self.position = {m: 0.0 for m in MOTORS}
        self.props = {m: _default_props(m) for m in MOTORS}
        self.fault = None
        self.received = []
        self.baud = 9600
        self.powered = False
        self.in_loop = False
        self._loop_motors = ""
        self._velocity = {m: 0.0 for m in MOTORS}  # RealTime velocity (counts/s)
        self._gain = {m: 0 for m in MOTORS}
        self._reported = {m: 0.0 for m in MOTORS}
        self._last_block = None
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        attrs = termios.tcgetattr(self._slave)
        attrs[4] = attrs[5] = termios.B9600  # the line starts at the hand's default rate
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        self.device = os.ttyname(self._slave)
        self._running = False
        self._thread = None
        self._buf = b""

    # -- lifecycle ----------------------------------------------------------
    def start(self):
        """Power the hand up (it prints its banner) and serve."""
        self._running = True
        self.powered = True
        self._write(BANNER.encode("ascii"))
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

    def power_cycle(self):
        """Switch the hand off and on: 9600 baud, motors at rest, the banner again."""
        self.baud = 9600
        self.in_loop = False
        self.props = {m: _default_props(m) for m in MOTORS}
        self._write(BANNER.encode("ascii"))

    def place_object(self, contact_counts, stiffness=None, crush_counts=None):
        """Put an object in the fingers' way (or take it away with ``None``).

        Parameters
        ----------
        contact_counts : sequence of 3 (float or None), or None
            Where the object touches F1, F2, F3 (counts).
        stiffness, crush_counts : float, optional
            As in the constructor.
        """
        if contact_counts is None:
            self.contact = [None] * 3
        else:
            values = list(contact_counts)
            if len(values) != 3:
                raise ValueError(f"contact_counts must give 3 positions (or None), got {contact_counts!r}")
            self.contact = [None if v is None else float(v) for v in values]
        if stiffness is not None:
            self.stiffness = float(stiffness)
        if crush_counts is not None:
            self.crush = float(crush_counts)

    # -- the serial line ----------------------------------------------------
    def host_baud(self):
        """The baud rate the host's end of the pty is set to (None if unknown)."""
        try:
            return _TERMIOS_RATE.get(termios.tcgetattr(self._slave)[4])
        except (termios.error, OSError):
            return None

    def _in_step(self):
        host = self.host_baud()
        return host is None or host == self.baud

    def _line_sleep(self, nbytes):
        if self.time_scale:
            time.sleep(nbytes * 10.0 / self.baud * self.time_scale)

    def _write(self, data):
        if self._master < 0:
            return
        if not self._in_step():  # the host reads our bytes at another rate: noise
            data = bytes((0xF0 | (b & 0x0F)) for b in data[: max(1, len(data) // 4)])
        try:
            os.write(self._master, data)
        except OSError:
            pass

    def _read_ready(self, timeout):
        """Bytes the host sent within `timeout` s (b"" if none); None when hung up."""
        if self._master < 0:
            return None
        try:
            ready, _, _ = select.select([self._master], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return None
        if not ready:
            return b""
        try:
            data = os.read(self._master, 4096)
        except OSError:
            return None
        if not self._in_step():  # the host writes at another rate: the hand sees framing errors
            return b""
        return data

    def _serve(self):
        while self._running:
            data = self._read_ready(0.05)
            if data is None:
                return
            self._buf += data
            while self._running and self._buf:
                if self.in_loop:
                    if not self._realtime_block():
                        break
                    continue
                if self._buf[:1] == b"\x03":  # Ctrl-C with nothing running: a prompt
                    self._buf = self._buf[1:]
                    self.received.append("^C")
                    self._write(b"\n\r=> ")
                    continue
                if b"\r" not in self._buf:
                    break
                line, self._buf = self._buf.split(b"\r", 1)
                self._handle(line.decode("ascii", "replace").strip())

    # -- supervisory mode -----------------------------------------------------
    def _handle(self, line):
        self.received.append(line)
        fault = self.fault
        if fault == "disconnect":
            self.hang_up()
            return
        if fault == "silence":
            return
        if fault == "garbage":
            self._write(b"\xff\xfe\x13#@!\n\r" + b"=> ")
            return
        if fault == "err":
            self.fault = None
            self._reply(line, ["ERR 32"])
            return
        m = _COMMAND.match(line)
        if m and m.group("cmd") == "LOOP":
            self._start_loop(line, m.group("motors"))
            return
        try:
            out = self._execute(line, m)
        except _Err as exc:
            out = [f"ERR {exc.code}"]
        except _Aborted:
            self._write(b"\n\r=> ")
            return
        if self._running and out is not None:
            self._reply(line, out)

    def _reply(self, line, out):
        text = line + "\n\r" + "".join(o + "\n\r" for o in out) + "=> "
        self._line_sleep(len(line) + 1 + len(text))
        self._write(text.encode("ascii"))

    def _motors(self, prefix, default=MOTORS):
        motors = prefix.replace("G", FINGERS).replace("4", "S") or default
        return [k for k in MOTORS if k in motors]

    def _execute(self, line, m):
        if line == "":
            return []
        if not m:
            raise _Err(32)
        motors, cmd, args = m.group("motors"), m.group("cmd"), m.group("args").split()
        if cmd == "HI":
            self._wait(HI_SECONDS)
            for k in self._motors(motors):
                self.position[k] = 0.0
                self._reported[k] = 0.0
            return []
        if cmd == "T":
            return []
        if cmd == "RESET":
            self._reply(line, [])
            self.power_cycle()
            return None
        if cmd in ("M", "C", "O", "IC", "IO"):
            targets = {}
            for k in self._motors(motors, FINGERS if cmd in ("IC", "IO", "C", "O") else MOTORS):
                top = SPREAD_COUNTS if k == "S" else FINGER_COUNTS
                if cmd == "M":
                    if len(args) > 1:
                        raise _Err(1024)
                    value = _int(args[0]) if args else self.props[k]["DP"]
                elif cmd in ("IC", "IO"):
                    step = _int(args[0]) if args else DEFAULT_STEP
                    value = self.position[k] + (step if cmd == "IC" else -step)
                else:
                    value = top if cmd == "C" else 0
                if not 0 <= value <= top:
                    raise _Err(128)
                targets[k] = float(value)
            short = self._motion(targets)
            return ["ERR 16"] if short else []
        if cmd == "FGET":
            if len(args) != 1:
                raise _Err(64 if not args else 1024)
            if args[0] == "P":
                for k in self._motors(motors):
                    self._reported[k] = self.position[k]
                return [" ".join(str(int(round(self.position[k]))) for k in self._motors(motors))]
            if args[0] == "SG":
                return [" ".join(str(self.strain(k)) for k in self._motors(motors))]
            if args[0] in _PROP_RANGE:
                return [" ".join(str(self.props[k][args[0]]) for k in self._motors(motors))]
            raise _Err(64)
        if cmd == "FSET":
            if not args or len(args) % 2:
                raise _Err(128)
            pairs = list(zip(args[::2], args[1::2]))
            for key, value in pairs:  # check every pair before setting any
                if key not in _PROP_RANGE:
                    raise _Err(64)
                lo, hi = _PROP_RANGE[key]
                if not lo <= _int(value) <= hi:
                    raise _Err(128)
            for k in self._motors(motors):
                for key, value in pairs:
                    self.props[k][key] = _int(value)
            return []
        if cmd == "PSET":
            if len(args) != 2 or args[0] != "BAUD":
                raise _Err(64)
            rate = _int(args[1]) * 100
            if rate not in RATES:
                raise _Err(128)
            self._line_sleep(len(line) * 2)
            self._write(line.encode("ascii"))  # the echo, at the old rate
            self.baud = rate  # the rest of the reply comes at the new rate, after the host's CR
            self._buf = b""
            return None
        raise _Err(32)

    def _wait(self, seconds):
        """Let `seconds` of hand time pass; Ctrl-C aborts."""
        end = time.monotonic() + seconds * self.time_scale
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self._check_abort(left)

    def _check_abort(self, timeout):
        data = self._read_ready(timeout)
        if data is None:
            self._running = False
            raise _Aborted
        if b"\x03" in data:
            self.received.append("^C")
            self._buf = data[data.index(b"\x03") + 1:]
            raise _Aborted
        # anything else while busy is ignored, as the hand does

    # -- the hand's physics -------------------------------------------------
    def strain(self, k):
        """SG of motor `k` (0-255): 255 for the spread and fingers without a gauge."""
        if k == "S" or not self.gauges["123".index(k)]:
            return 255
        i = "123".index(k)
        value = self.baseline[i] + self.strain_sign * self.stiffness * self._pushed(k)
        return int(np.clip(round(value), 0, 254))

    def _pushed(self, k, position=None):
        c = self.contact["123".index(k)]
        p = self.position[k] if position is None else position
        return 0.0 if c is None else max(0.0, p - c)

    def _band_ok(self, k, position):
        """Whether the strain at `position` stays inside [LSG, HSG] (or the check is off)."""
        if k == "S" or not self.gauges["123".index(k)]:
            return True
        i = "123".index(k)
        sg = self.baseline[i] + self.strain_sign * self.stiffness * self._pushed(k, position)
        hsg, lsg = self.props[k]["HSG"], self.props[k]["LSG"]
        if hsg < 255 and sg > hsg:
            return False
        if lsg < 255 and sg < lsg:
            return False
        return True

    def _limit(self, k, start, target):
        """How far `k` can go from `start` toward `target`: (reachable position, stopped short)."""
        if k == "S" or target <= start or self.contact["123".index(k)] is None:
            return target, False
        c = self.contact["123".index(k)]
        reach = min(target, c + self.crush)
        # the strain band: the deepest position whose strain is inside it
        lo, hi = max(start, c), reach
        if not self._band_ok(k, hi):
            if not self._band_ok(k, lo):
                return start, True  # already out of the band: it cannot push deeper
            for _ in range(40):  # bisection to well under a count
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if self._band_ok(k, mid) else (lo, mid)
            reach = lo
        return reach, reach < target - 0.5

    def _speed(self, k, start, target):
        if k == "S":
            return SPREAD_SPEED
        velocity = self.props[k]["MCV" if target > start else "MOV"]
        return velocity / 16.0 * 1000.0  # counts/ms (4.4 fixed point) -> counts/s

    def _motion(self, targets):
        """Move the motors together; returns whether any stopped short."""
        start = {k: self.position[k] for k in targets}
        plan = {k: self._limit(k, start[k], v) for k, v in targets.items()}
        speed = {k: self._speed(k, start[k], targets[k]) for k in targets}
        duration = max((abs(plan[k][0] - start[k]) / speed[k] for k in targets), default=0.0)
        t0 = time.monotonic()
        wall = duration * self.time_scale
        if self.fault == "disconnect_mid_move":
            time.sleep(wall / 2)
            self.hang_up()
            raise _Aborted
        while True:
            elapsed = (time.monotonic() - t0) / self.time_scale if self.time_scale else duration
            for k in targets:
                end = plan[k][0]
                step = speed[k] * min(elapsed, duration)
                self.position[k] = end if step >= abs(end - start[k]) else start[k] + np.sign(end - start[k]) * step
            if elapsed >= duration:
                break
            self._check_abort(min(TICK * self.time_scale, wall - (time.monotonic() - t0)))
        return any(short for _, short in plan.values())

    # -- RealTime mode ------------------------------------------------------
    def _start_loop(self, line, prefix):
        motors = "".join(self._motors(prefix))
        self._line_sleep(len(line) * 2 + 1)
        self._write(line.encode("ascii") + b"*")
        self.in_loop, self._loop_motors = True, motors
        for k in MOTORS:
            self._velocity[k], self._gain[k] = 0.0, 0
        self._last_block = time.monotonic()

    def _control_size(self):
        return sum(int(self.props[k][p] != 0) for k in self._loop_motors for p in _RT_CONTROL)

    def _realtime_block(self):
        """Handle one control block from the buffer; False if it is not complete yet."""
        header = self._buf[:1]
        if header == b"\x03":
            self._buf = self._buf[1:]
            self.received.append("^C")
            self._advance()
            self.in_loop = False
            for k in MOTORS:
                self._velocity[k] = 0.0
            self._write(b"\n\r=> ")
            return True
        if header not in (b"C", b"c", b"A", b"a"):
            self._buf = b""
            self.received.append(f"<rt {header!r}>")
            self.in_loop = False
            self._write(b"\n\rERR 2048\n\r=> ")  # invalid real-time header
            return True
        n = 1 + (self._control_size() if header in (b"C", b"c") else 0)
        if len(self._buf) < n:
            return False
        block, self._buf = self._buf[:n], self._buf[n:]
        self.received.append(f"<rt {header.decode()}>")
        if self.fault in ("disconnect", "disconnect_mid_move"):  # (a RealTime block is all mid-move)
            self.hang_up()
            return True
        if self.fault == "silence":
            return True
        if self.fault in ("garbage", "err"):  # the block is refused and the loop left, as for a bad header
            self.in_loop = False
            if self.fault == "err":
                self.fault = None
            self._write(b"\xff\xfe\x13#@!\n\r=> " if self.fault == "garbage" else b"\n\rERR 32\n\r=> ")
            return True
        self._advance()
        if header in (b"C", b"c"):
            data = iter(block[1:])
            for k in self._loop_motors:
                p = self.props[k]
                if p["LCV"]:
                    raw = next(data)
                    raw = raw - 256 if raw > 127 else raw
                    self._velocity[k] = raw / 16.0 * p["LCVC"] * 1000.0  # counts/s
                if p["LCPG"]:
                    self._gain[k] = next(data)
        reply = b"*" + (self._feedback() if header in (b"C", b"A") else b"")
        if self.time_scale:
            time.sleep(FIRMWARE_SECONDS * self.time_scale)
        self._line_sleep(n + len(reply))
        self._write(reply)
        return True

    def _advance(self):
        """Move the loop's motors for the hand time since the last block."""
        now = time.monotonic()
        dt = min((now - self._last_block) / self.time_scale, 1.0) if self.time_scale else RT_CYCLE
        self._last_block = now
        for k in self._loop_motors:
            v = float(np.clip(self._velocity[k], -MAX_FINGER_SPEED, MAX_FINGER_SPEED))
            if not v or not self._gain[k]:
                continue
            top = SPREAD_COUNTS if k == "S" else FINGER_COUNTS
            start = self.position[k]
            target = float(np.clip(start + v * dt, 0.0, top))
            self.position[k], _ = self._limit(k, start, target)

    def _feedback(self):
        out = bytearray()
        for k in self._loop_motors:
            p = self.props[k]
            if p["LFV"]:
                v = self._velocity[k] if self._gain[k] else 0.0
                out += _int8(v / 1000.0 / p["LFVC"])
            if p["LFS"]:
                out.append(self.strain(k))
            if p["LFAP"]:
                out += int(round(self.position[k])).to_bytes(2, "big")
            if p["LFDP"]:
                delta = _int8((self.position[k] - self._reported[k]) / p["LFDPC"])
                out += delta
                self._reported[k] += int.from_bytes(delta, "big", signed=True) * p["LFDPC"]
        return bytes(out)


def _int8(value):
    return int(np.clip(round(value), -128, 127)).to_bytes(1, "big", signed=True)


class _Err(Exception):
    def __init__(self, code):
        self.code = code


class _Aborted(Exception):
    """A command stopped by Ctrl-C or a hang-up."""


def _int(text):
    try:
        return int(text)
    except ValueError:
        raise _Err(128) from None
