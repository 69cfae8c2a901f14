"""Barrett BH8-262 driver over RS-232 (pyserial): supervisory and RealTime modes.

Supervisory mode (``mode="supervisory"``, the default): each command is
one line ending in a carriage return; the hand echoes it, prints any
result on lines ending in ``\\n\\r``, and ends every reply with the prompt
``=> ``. Errors come as ``ERR n``. Motor prefixes: ``1``, ``2``, ``3``
(fingers), ``S`` or ``4`` (spread), ``G`` (the three fingers); no prefix is
all four motors. A motion command replies only when the motion ends, so
the fingers move together by setting each one's destination
(``kFSET DP n``) and sending one ``123M``; incremental steps go the same
way. A motion that stops short of its target (a stall, or the strain
leaving the ``[LSG, HSG]`` band) answers ``ERR 16``: that is the normal end
of a squeeze, so the driver re-reads positions and strain and goes on
(:attr:`BH262.stopped_short` says which fingers stopped).

RealTime mode (``mode="realtime"``): after ``123LOOP`` the hand takes
binary control blocks, per finger a signed velocity byte and a gain byte,
and answers each with a feedback block (velocity, strain, absolute and
delta position). :meth:`BH262.set_velocities` sends closing speeds
directly; :meth:`BH262.move_fingers` turns position targets into speeds
(a proportional step over ``rt_horizon``). The spread is set in
supervisory mode: the driver leaves and re-enters the loop around it.

Units and conventions: fingers 0-17,500 counts for 0-140 deg, spread
0-3,150 counts for 0-180 deg; the interface is radians in Barrett's
conventions, the same as the simulated hand's (:mod:`shapegrasp.kinematics.bh8`):
a finger's 0 is its proximal link in the palm plane pointing outward (the
open hand after ``HI``), positive closes; spread 0 puts F1 and F2 side by
side opposite F3. Motor ``1`` is F1, ``2`` F2 and ``3`` F3 in Barrett's
labels, which the whole project uses (F1 counter-clockwise of F3 seen from
the finger side), so the loop's per-finger commands reach the fingers they
were computed for. Strain: ``SG`` reads 0-255, 255 on a
finger without a gauge. After ``HI`` the driver takes each finger's
no-load baseline and sets the firmware's band to baseline +/-
``strain_band``; :attr:`HandState.force` is ``|SG - baseline|`` (strain
counts; 0 on a finger without a gauge), the unit of
:attr:`BH262.contact_threshold` and :attr:`BH262.overload_threshold`.

Stop: while a command runs the hand takes nothing but Ctrl-C (0x03), so
``stop()`` sends 0x03, reads to the prompt, then ``T``, which switches the
motors off (it does not hold them: a loaded finger may back off).

Fail-safe: every read has a timeout; positions and velocities are checked
against the limits before anything is sent; any fault (no reply, a garbled
reply, ``ERR n`` other than 16, a lost port) stops the motors where the
port still works and raises :class:`HandFault`.
"""

import functools
import re
import threading
import time
import weakref

import numpy as np

from . import register
from ..checks import Range, number
from ..errors import HandError, HandFault, InvalidInput, optional_import
from .base import Hand, HandState, err_meaning

__all__ = ["BH262", "FINGER_COUNTS", "SPREAD_COUNTS", "MODES"]

FINGER_COUNTS = 17500  # counts at 140 deg
SPREAD_COUNTS = 3150  # counts at 180 deg
FINGER_RAD_PER_COUNT = np.deg2rad(140.0) / FINGER_COUNTS
SPREAD_RAD_PER_COUNT = np.pi / SPREAD_COUNTS
PROMPT = b"=> "
CTRL_C = b"\x03"
NO_GAUGE = 255  # SG of a finger without a strain gauge
NOMINAL_BASELINE = 127  # no-load SG used until initialize() measures it (MIT's figure)
VELOCITY_RANGE = (16, 4080)  # MCV/MOV (M07 p30)
BAUD_RATES = (600, 1200, 2400, 4800, 9600, 19200, 38400)
MODES = ("supervisory", "realtime")
RT_MAX_SPEED = 1.1  # (rad/s) the RealTime velocity byte's most: 7.9 counts/ms
DEFAULT_STRAIN_BAND = 60  # firmware band half-width around the baseline (strain counts)
DEFAULT_CONTACT_STRAIN = 8  # |SG - baseline| that counts as contact (strain counts)
BASELINE_READS = 5  # SG readings whose median is the baseline
SHORT_COUNTS = 50  # a finger this far from its target after ERR 16 stopped short (counts)
RT_FEEDBACK = ("LFV", "LFS", "LFAP", "LFDP")  # per finger, in this order (M07 p39)
_RT_SIZE = {"LFV": 1, "LFS": 1, "LFAP": 2, "LFDP": 1}
_ERR = re.compile(r"ERR\s+(\d+)")
_OPTIONS = {"baud": int, "timeout": float, "move_timeout": float, "init_timeout": float, "strain_band": int,
            "contact_strain": float, "overload_strain": float, "velocity": int, "mode": str, "switch_baud": int,
            "baud_settle": float, "rt_gain": int, "rt_horizon": float, "rt_max_speed": float, "rt_watchdog": float}
RT_WATCHDOG_S = 0.5  # (s) a RealTime speed with no new block for this long is stopped (a stalled camera or loop)
RT_WATCHDOG_MIN_S = 0.05  # (s) the shortest: a few RealTime cycles


try:
    from termios import error as _TermiosError
except ImportError:  # not a POSIX system
    class _TermiosError(Exception):
        pass


def _serial():
    return optional_import("serial", "the BH8-262 driver", "hardware", package="pyserial")


def _locked(method):
    """Run `method` holding the hand's port lock (an RLock: methods nest), so that the watchdog thread's stop
    never interleaves with another exchange."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


def _check_int(name, value, lo, hi):
    if not (isinstance(value, (int, np.integer)) and lo <= value <= hi):
        raise InvalidInput(f"{name}={value!r} is out of range, must be an integer in {lo}-{hi}")
    return int(value)


@register("bh262")
class BH262(Hand):
    """The real BH8-262 (or its emulator) on a serial port.

    Parameters
    ----------
    port : str
        Device path or pyserial URL.
    baud : int
        The rate the hand talks at now (9600 after power-up or ``RESET``).
    timeout : float
        Longest wait for a reply to an ordinary command (s).
    move_timeout : float
        Longest wait for a motion command, which replies when done (s).
    init_timeout : float
        Longest wait for ``HI`` (s; no source gives its duration, Barrett's
        API waits 15 s).
    strain_band : int
        Half-width of the firmware's strain band around each finger's
        baseline (strain counts, 1-127): ``HSG = baseline + band``,
        ``LSG = baseline - band``.
    contact_strain : float
        ``|SG - baseline|`` that counts as contact (strain counts).
    overload_strain : float, optional
        ``|SG - baseline|`` the loop must not exceed (strain counts); by
        default 90% of `strain_band`, so that the loop stops before the
        firmware's band does.
    velocity : int, optional
        ``MCV``/``MOV`` (16-4080) set at initialisation.
    mode : {"supervisory", "realtime"}
    switch_baud : int, optional
        Switch the hand to this rate at initialisation (``PSET BAUD``).
    baud_settle : float
        Wait after a baud switch before talking at the new rate (s).
    rt_gain : int
        RealTime proportional-gain byte (0-255; 0 leaves the motors still).
    rt_horizon : float
        RealTime :meth:`move_fingers`: the time over which a position error
        is closed (s).
    rt_max_speed : float
        RealTime speed limit (rad/s; the velocity byte reaches 7.9
        counts/ms, 1.1 rad/s).
    rt_watchdog : float
        RealTime: a speed commanded with no new block for this long
        (``RT_WATCHDOG_S``, 0.5 s; 0 turns it off) is stopped from a
        watchdog thread (Ctrl-C, ``T``), and the next call raises
        :class:`HandFault`. The hand keeps a RealTime speed until told
        otherwise, so a loop that stalls (a camera that hangs) must not
        leave it closing.

    Attributes
    ----------
    force_unit : str
        ``"strain count"``: ``|SG - baseline|``.
    contact_threshold, overload_threshold : float
        In strain counts.
    baseline : (3,) int ndarray
        No-load SG per finger, from :meth:`initialize`.
    has_gauge : (3,) bool ndarray
    stopped_short : (3,) bool ndarray
        Which fingers the last motion left short of their targets.
    """

    force_unit = "strain count"

    @property
    def holds_speed(self):
        return self.mode == "realtime"

    def __init__(self, port, baud=9600, timeout=1.0, move_timeout=15.0, init_timeout=30.0,
                 strain_band=DEFAULT_STRAIN_BAND, contact_strain=DEFAULT_CONTACT_STRAIN, overload_strain=None,
                 velocity=None, mode="supervisory", switch_baud=None, baud_settle=1.0, rt_gain=100, rt_horizon=0.1,
                 rt_max_speed=1.0, rt_watchdog=RT_WATCHDOG_S):
        serial = _serial()
        if mode not in MODES:
            raise InvalidInput(f"'{mode}' is not a BH8-262 mode, must be one of 'supervisory', 'realtime'")
        self.mode = mode
        self.port_name = str(port)
        # every wait must end (a NaN or infinite timeout never would): finite and positive
        self.timeout = number("timeout", timeout, Range(0.0, 60.0, low_open=True, unit="s"))
        self.move_timeout = number("move_timeout", move_timeout, Range(0.0, 600.0, low_open=True, unit="s"))
        self.init_timeout = number("init_timeout", init_timeout, Range(0.0, 600.0, low_open=True, unit="s"))
        self.strain_band = _check_int("strain_band", strain_band, 1, 127)
        self.contact_threshold = number("contact_strain", contact_strain, Range(0.0, 127.0, low_open=True))
        band = Range(0.0, float(self.strain_band), low_open=True, unit="strain counts (the firmware's band)")
        self.overload_threshold = (0.9 * self.strain_band if overload_strain is None
                                   else number("overload_strain", overload_strain, band))
        if not 0 < self.contact_threshold < self.overload_threshold:
            raise InvalidInput(f"contact_strain={contact_strain!r} and overload_strain={overload_strain!r} must "
                               "satisfy 0 < contact < overload (strain counts)")
        self.velocity = None if velocity is None else _check_int("velocity", velocity, *VELOCITY_RANGE)
        baud = _check_baud("baud", baud)
        self.switch_baud = None if switch_baud is None else _check_baud("switch_baud", switch_baud)
        self.baud_settle = number("baud_settle", baud_settle, Range(0.0, 10.0, unit="s"))
        self.rt_gain = _check_int("rt_gain", rt_gain, 0, 255)
        self.rt_horizon = number("rt_horizon", rt_horizon, Range(0.0, 10.0, low_open=True, unit="s"))
        self.rt_max_speed = number("rt_max_speed", rt_max_speed,
                                   Range(0.0, RT_MAX_SPEED, low_open=True, unit="rad/s (the velocity byte's most)"))
        self.rt_watchdog = number("rt_watchdog", rt_watchdog, Range(0.0, 10.0, unit="s (0: off)"))
        if 0 < self.rt_watchdog < RT_WATCHDOG_MIN_S:
            raise InvalidInput(f"rt_watchdog must be 0 (off) or at least {RT_WATCHDOG_MIN_S:g} s (a few RealTime "
                               f"cycles), got {rt_watchdog!r}")
        self._lock = threading.RLock()  # one exchange at a time on the port: the watchdog's stop comes from a thread
        self._halted = None  # why the watchdog stopped the fingers (the next call raises it)
        self._watchdog = _Watchdog(weakref.WeakMethod(self._watchdog_stop)) if self.rt_watchdog > 0 else None
        try:
            self._port = serial.serial_for_url(self.port_name, baudrate=baud, timeout=0.05, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise HandFault(f"cannot open serial port '{self.port_name}': {exc}") from None
        self._targets = np.zeros(3)
        self._dp = [None, None, None]  # the DP each finger was last given
        self.baseline = np.full(3, NOMINAL_BASELINE)
        self.has_gauge = np.ones(3, bool)
        self.stopped_short = np.zeros(3, bool)
        self.last_state = None
        self._in_loop = False
        self._initialized = False
        self._spread_rad = 0.0
        self.log = []  # (command, reply) pairs, for diagnosis

    @classmethod
    def from_spec(cls, target, **options):
        kwargs = {}
        for key, value in options.items():
            if key == "strain_limit":
                raise InvalidInput("'strain_limit' is no longer a BH8-262 option: use strain_band=N, the strain "
                                   "counts either side of each finger's no-load reading (1-127)")
            if key not in _OPTIONS:
                raise InvalidInput(f"'{key}' is not a BH8-262 option, must be one of {', '.join(_OPTIONS)}")
            try:
                kwargs[key] = _OPTIONS[key](value)
            except ValueError:
                raise InvalidInput(f"BH8-262 option {key}={value!r} is not a number") from None
        return cls(target, **kwargs)

    # -- the serial line ----------------------------------------------------
    def _io(self, what, fn, *args):
        serial = _serial()
        try:
            return fn(*args)
        except (serial.SerialException, OSError, _TermiosError) as exc:
            raise HandFault(f"lost the serial port '{self.port_name}' during '{what}': {exc}") from None

    def _read_until(self, end, timeout, what):
        """Read up to the first `end` (anything after it, such as a banner, stays unread or is dropped)."""
        buf = b""
        deadline = time.monotonic() + timeout
        while end not in buf:
            if time.monotonic() > deadline:
                raise HandFault(f"no reply from the hand to '{what}' within {timeout:g} s")
            buf += self._io(what, lambda: self._port.read(self._port.in_waiting or 1))
        return buf[: buf.index(end) + len(end)]

    def _read_exactly(self, n, timeout, what):
        buf = b""
        deadline = time.monotonic() + timeout
        while len(buf) < n:
            if time.monotonic() > deadline:
                raise HandFault(f"no reply from the hand to '{what}' within {timeout:g} s (got {buf!r})")
            buf += self._io(what, lambda: self._port.read(n - len(buf)))
            if buf[:1] not in (b"", b"*"):  # not a feedback block (an error, noise): the caller reads the rest
                break
        return buf

    def _write(self, data, what):
        self._io(what, self._port.write, data)

    def _quiet(self, what):
        """Read until the line is quiet (a banner or a late prompt ends)."""
        quiet = max(0.05, 40 * 10.0 / self._port.baudrate)
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            time.sleep(quiet)
            if not self._io(what, lambda: self._port.in_waiting):
                return
            self._io(what, lambda: self._port.read(self._port.in_waiting))

    @_locked
    def wake(self):
        """Send a bare CR and read to the prompt (past a power-up banner)."""
        self._io("CR", self._port.reset_input_buffer)
        self._write(b"\r", "CR")
        try:
            self._read_until(PROMPT, self.timeout, "CR")
        except HandFault:
            raise HandFault(f"no prompt from the hand on '{self.port_name}' at {self._port.baudrate} baud: is it "
                            "on, and at that rate?") from None
        self._quiet("CR")

    def command(self, text, timeout=None):
        """:meth:`_command`, under the port lock; :class:`HandFault` if the watchdog has stopped the fingers
        (until :meth:`initialize`)."""
        with self._lock:
            self._check_halted()
            return self._command(text, timeout)

    def _check_halted(self):
        if self._halted is not None:
            raise HandFault(self._halted)

    def _command(self, text, timeout=None):
        """Send one supervisory command; return its reply lines (echo and prompt removed).

        Raises
        ------
        HandError
            The hand answered ``ERR n`` (``code`` is n).
        HandFault
            No reply, a garbled reply or a lost port.
        """
        if self._in_loop:
            self._leave_loop()
        timeout = self.timeout if timeout is None else timeout
        self._io(text, self._port.reset_input_buffer)
        self._write(text.encode("ascii") + b"\r", text)
        buf = self._read_until(PROMPT, timeout, text)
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
                raise HandError(int(m.group(1)), text, err_meaning(int(m.group(1))))
        return lines[1:]

    def _safe(self, fn, *args, **kwargs):
        """Run a protocol step; on any fault try to stop the motors, then re-raise."""
        try:
            return fn(*args, **kwargs)
        except HandFault:
            self._try_stop()
            raise

    def _motion(self, text):
        """A motion command: ERR 16 (stopped short) is an outcome, not a fault; returns whether it came."""
        try:
            self.command(text, self.move_timeout)
        except HandError as exc:
            if exc.code != 16:
                self._try_stop()
                raise
            return True
        except HandFault:
            self._try_stop()
            raise
        return False

    @_locked
    def _try_stop(self):
        """Ctrl-C, then ``T``, each read to its prompt where one comes; never raises (the port may be gone).
        Whether ``T`` got its prompt."""
        if self._watchdog is not None:  # out of the loop no speed is held
            self._watchdog.disarm()
        confirmed = False
        for data in (CTRL_C, b"T\r"):
            try:
                self._port.write(data)
                self._port.flush()
                self._read_until(PROMPT, min(self.timeout, 0.3), "stop")
                confirmed = data != CTRL_C
            except Exception:  # noqa: BLE001  the port may be gone or silent: nothing more can be done
                pass
        self._in_loop = False
        return confirmed

    # -- the interface ------------------------------------------------------
    @_locked
    def initialize(self):
        """Wake the hand, ``HI``, set velocities, take the strain baselines and set the band."""
        if self._watchdog is not None:
            self._watchdog.disarm()
        self._halted = None  # (a watchdog stop is cleared by a new start)
        if self._in_loop:
            self._leave_loop()
        self._safe(self.wake)
        self._safe(self.command, "HI", self.init_timeout)
        if self.velocity is not None:
            self._safe(self.command, f"123FSET MCV {self.velocity} MOV {self.velocity}")
        samples = np.array([self._read_sg() for _ in range(BASELINE_READS)])
        self.has_gauge = (samples != NO_GAUGE).all(axis=0)
        self.baseline = np.where(self.has_gauge, np.round(np.median(samples, axis=0)), NO_GAUGE).astype(int)
        for i, motor in enumerate("123"):
            if self.has_gauge[i]:
                hsg = min(int(self.baseline[i]) + self.strain_band, 254)
                lsg = max(int(self.baseline[i]) - self.strain_band, 0)
            else:
                hsg = lsg = 256  # no gauge: the check off
            self._safe(self.command, f"{motor}FSET HSG {hsg} LSG {lsg}")
        if self.switch_baud is not None:
            self.set_baud(self.switch_baud)
        if self.mode == "realtime":
            fb = " ".join(f"{p} {int(p in RT_FEEDBACK)}" for p in ("LFV", "LFS", "LFAP", "LFDP"))
            self._safe(self.command, f"123FSET LCV 1 LCVC 1 LCPG 1 LFVC 1 LFDPC 1 {fb}")
        self._dp = [None, None, None]
        pos = self._numbers(self._safe(self.command, "FGET P"), 4, "FGET P")
        self._spread_rad = float(pos[3] * SPREAD_RAD_PER_COUNT)
        self._initialized = True
        state = self.read()
        self._targets = state.finger_rad.copy()

    def set_spread(self, spread_rad):
        lo, hi = self.SPREAD_RANGE
        if not (np.isfinite(spread_rad) and lo <= spread_rad <= hi + 1e-9):
            raise InvalidInput(f"spread {spread_rad!r} rad is outside the hand's range [0, pi]: not sent")
        counts = int(round(min(spread_rad, hi) / SPREAD_RAD_PER_COUNT))
        self._motion(f"SM {counts}")
        if self.mode == "realtime":  # the loop's feedback has no spread: read it once here
            pos = self._numbers(self._safe(self.command, "FGET P"), 4, "FGET P")
            self._spread_rad = float(pos[3] * SPREAD_RAD_PER_COUNT)

    def _finger_counts(self, targets_rad, incremental):
        t = np.asarray(targets_rad, float).reshape(-1)
        if t.shape != (3,) or not np.isfinite(t).all():
            raise InvalidInput(f"finger targets must be 3 finite angles (rad), got {targets_rad!r}")
        new = self._targets + t if incremental else t
        lo, hi = self.FINGER_RANGE
        if (new < lo - 1e-9).any() or (new > hi + 1e-9).any():
            raise InvalidInput(
                f"finger targets {np.round(new, 4).tolist()} rad are outside the hand's range [0, {hi:.4f}]: not sent"
            )
        return np.round(np.clip(new, lo, hi) / FINGER_RAD_PER_COUNT).astype(int)

    def move_fingers(self, targets_rad, incremental=False):
        """Move F1, F2, F3 together to `targets_rad` (or by it); returns the targets set (rad).

        A finger that stops short (``ERR 16``: it stalled on the object or
        its strain left the band) is not an error: the positions and strain
        are read again (:attr:`last_state`) and :attr:`stopped_short` says
        which fingers stopped.
        """
        counts = self._finger_counts(targets_rad, incremental)
        if self.mode == "realtime":
            state = self.last_state if self._in_loop and self.last_state is not None else self.read()
            error = counts * FINGER_RAD_PER_COUNT - state.finger_rad
            self.set_velocities(np.clip(error / self.rt_horizon, -self.rt_max_speed, self.rt_max_speed))
            self._targets = counts * FINGER_RAD_PER_COUNT
            return self._targets.copy()
        groups = {}
        for i, c in enumerate(counts):
            if self._dp[i] != c:
                groups.setdefault(int(c), []).append("123"[i])
        for c, motors in groups.items():
            self._safe(self.command, f"{''.join(motors)}FSET DP {c}")
            for m in motors:
                self._dp["123".index(m)] = c
        short = self._motion("123M")
        self._targets = counts * FINGER_RAD_PER_COUNT
        if short:
            self.last_state = self.read()
            reached = np.round(self.last_state.finger_rad / FINGER_RAD_PER_COUNT)
            self.stopped_short = np.abs(counts - reached) > SHORT_COUNTS
        else:
            self.stopped_short = np.zeros(3, bool)
        return self._targets.copy()

    def _numbers(self, lines, n, what):
        values = [int(v) for line in lines for v in re.findall(r"-?\d+", line)]
        if len(values) != n:
            raise HandFault(f"garbled reply to {what}: expected {n} numbers, got {lines!r}")
        return np.array(values)

    def _read_sg(self):
        return self._numbers(self._safe(self.command, "FGET SG"), 4, "FGET SG")[:3]

    def _force(self, sg):
        sg = np.asarray(sg, int)
        return np.where(self.has_gauge, np.abs(sg - self.baseline), 0).astype(float)

    def read_strain(self):
        """Raw ``SG`` of F1, F2, F3 (0-255; 255 = no gauge)."""
        if self.mode == "realtime" and self._in_loop:
            return self._rt_exchange(b"A")[1]
        return self._read_sg()

    def read(self):
        """Positions and strain now (``FGET P``, ``FGET SG``; in RealTime mode one feedback block)."""
        if self.mode == "realtime" and self._initialized:
            self.last_state = self._rt_exchange(b"A")[0]
            return self.last_state
        pos = self._numbers(self._safe(self.command, "FGET P"), 4, "FGET P")
        sg = self._read_sg()
        self.last_state = HandState(finger_rad=pos[:3] * FINGER_RAD_PER_COUNT,
                                    spread_rad=float(pos[3] * SPREAD_RAD_PER_COUNT), force=self._force(sg))
        return self.last_state

    @property
    def target(self):
        return self._targets.copy()

    def stop(self):
        """Abort what runs (Ctrl-C), read to the prompt, then ``T`` (motors off, not held); never raises a
        fault. A Ctrl-C or signal that comes during the stop is held until ``T`` has been sent, then raised.

        Returns
        -------
        bool
            Whether the hand answered ``T`` (False: the port is gone or the hand is silent, and it may still
            be moving).
        """
        if self._watchdog is not None:
            self._watchdog.disarm()
        with self._lock:
            return self._stop()

    def _stop(self):
        interrupted = False
        try:
            self._write(CTRL_C, "Ctrl-C")
            try:
                self._read_until(PROMPT, min(self.timeout, 0.5), "Ctrl-C")
            except HandFault:
                pass  # nothing was running and no prompt came: go on to T
            self._in_loop = False
            self._command("T")  # (not command(): a stop goes through after a watchdog stop too)
            confirmed = True
        except HandFault:
            confirmed = self._try_stop()
        except KeyboardInterrupt:  # a second Ctrl-C (or SIGTERM) while stopping: finish the stop first
            interrupted = True
            confirmed = self._try_stop()
        if interrupted:
            raise KeyboardInterrupt
        return confirmed

    @_locked
    def set_baud(self, baud):
        """Switch the hand and the port to `baud` (``PSET BAUD baud/100``)."""
        baud = _check_baud("baud", baud)
        if self._in_loop:
            self._leave_loop()
        text = f"PSET BAUD {baud // 100}"
        self._io(text, self._port.reset_input_buffer)
        self._write(text.encode("ascii") + b"\r", text)
        self._safe(self._read_until, text.encode("ascii"), self.timeout, text)  # the echo, at the old rate
        self._io(text, lambda: setattr(self._port, "baudrate", baud))
        time.sleep(self.baud_settle)
        self._io(text, self._port.reset_input_buffer)
        self._write(b"\r", text)
        try:
            self._read_until(PROMPT, self.timeout, text)
        except HandFault:
            raise HandFault(f"no prompt from the hand at {baud} baud after '{text}'") from None
        self._quiet(text)

    @_locked
    def reset(self):
        """``RESET``: the hand goes back to 9600 baud and prints its banner; the port follows."""
        self._safe(self.command, "RESET")
        self._io("RESET", lambda: setattr(self._port, "baudrate", 9600))
        time.sleep(self.baud_settle)
        self._safe(self.wake)
        self._initialized = False

    def close(self):
        if self._watchdog is not None:
            self._watchdog.close()
        try:
            self._port.close()
        except Exception:  # noqa: BLE001  closing a lost port may fail: it is closed either way
            pass

    # -- RealTime mode --------------------------------------------------------
    def _enter_loop(self):
        text = "123LOOP"
        self._io(text, self._port.reset_input_buffer)
        self._write(text.encode("ascii") + b"\r", text)
        buf = self._safe(self._read_until, b"*", self.timeout, text)
        if text.encode("ascii") not in buf:
            self._try_stop()
            raise HandFault(f"garbled reply from the hand to '{text}': {buf[:40]!r}")
        self._in_loop = True

    @_locked
    def _leave_loop(self):
        if self._watchdog is not None:  # Ctrl-C zeroes the loop's speeds: none is held
            self._watchdog.disarm()
        self._write(CTRL_C, "Ctrl-C")
        self._in_loop = False
        self._safe(self._read_until, PROMPT, self.timeout, "Ctrl-C (leave RealTime mode)")

    def _rt_exchange(self, header, control=b""):
        """One control block; returns (HandState, raw SG)."""
        with self._lock:
            self._check_halted()
            return self._rt_block(header, control)

    def _rt_block(self, header, control):
        if not self._in_loop:
            self._enter_loop()
        what = f"RealTime block {header.decode()}"
        size = 1 + 3 * sum(_RT_SIZE[p] for p in RT_FEEDBACK)
        self._write(header + control, what)
        buf = self._safe(self._read_exactly, size, self.timeout, what)
        if buf[:1] != b"*":
            self._in_loop = False
            rest = buf + self._safe(self._read_until, PROMPT, self.timeout, what) if not buf.endswith(PROMPT) else buf
            m = _ERR.search(rest.decode("ascii", "replace"))
            self._try_stop()
            if m:
                raise HandError(int(m.group(1)), what, err_meaning(int(m.group(1))))
            raise HandFault(f"garbled reply from the hand to a {what}: {rest[:40]!r}")
        pos, sg = np.zeros(3), np.zeros(3, int)
        at = 1
        for i in range(3):
            for p in RT_FEEDBACK:
                field = buf[at:at + _RT_SIZE[p]]
                at += _RT_SIZE[p]
                if p == "LFS":
                    sg[i] = field[0]
                elif p == "LFAP":
                    pos[i] = int.from_bytes(field, "big")
        state = HandState(finger_rad=pos * FINGER_RAD_PER_COUNT, spread_rad=self._spread_rad, force=self._force(sg))
        self.last_state = state
        return state, sg

    def set_velocities(self, rad_per_s):
        """RealTime mode: drive F1, F2, F3 at `rad_per_s` (closing positive); returns the feedback state."""
        if self.mode != "realtime":
            raise InvalidInput("set_velocities needs mode='realtime'")
        v = np.asarray(rad_per_s, float).reshape(-1)
        if v.shape != (3,) or not np.isfinite(v).all() or (np.abs(v) > self.rt_max_speed + 1e-9).any():
            raise InvalidInput(f"finger velocities must be 3 finite speeds within +/-{self.rt_max_speed:g} rad/s, "
                               f"got {rad_per_s!r}")
        counts_per_ms = v / FINGER_RAD_PER_COUNT / 1000.0
        lcv = np.clip(np.round(counts_per_ms * 16), -128, 127).astype(int)  # 4.4 fixed point, LCVC = 1
        block = b"".join(int(x).to_bytes(1, "big", signed=True) + bytes([self.rt_gain]) for x in lcv)
        with self._lock:
            state = self._rt_exchange(b"C", block)[0]
            if self._watchdog is not None:  # a speed holds until the next block: it must come within rt_watchdog
                self._watchdog.arm(self.rt_watchdog) if lcv.any() else self._watchdog.disarm()
        return state

    def _watchdog_stop(self, generation):
        """The watchdog's stop (its thread): the fingers stop, and every later call raises until
        :meth:`initialize`; nothing if a block re-armed it while this waited for the lock."""
        with self._lock:
            if not self._watchdog.expired(generation):
                return
            self._halted = (f"the RealTime watchdog stopped the fingers: no new command for {self.rt_watchdog:g} s "
                            "(a stalled camera or loop)")
            self._stop()


class _Watchdog:
    """Calls ``fire(generation)`` from its own thread when armed and not re-armed (or disarmed) within the time
    given. `fire` is a weak reference to a method: a hand that is gone ends the thread."""

    def __init__(self, fire):
        self._fire = fire
        self._cond = threading.Condition()
        self._deadline = None
        self._generation = 0
        self._closed = False
        self._thread = None

    def arm(self, seconds):
        with self._cond:
            self._deadline = time.monotonic() + seconds
            self._generation += 1
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._run, name="bh262-watchdog", daemon=True)
                self._thread.start()
            self._cond.notify()

    def disarm(self):
        with self._cond:
            self._deadline = None
            self._generation += 1
            self._cond.notify()

    def expired(self, generation):
        """Whether the arming `generation` fired is still the last one (no block or disarm came since)."""
        with self._cond:
            return generation == self._generation

    def close(self):
        with self._cond:
            self._closed, self._deadline = True, None
            self._cond.notify()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def _run(self):
        while True:
            with self._cond:
                while not self._closed and (self._deadline is None or time.monotonic() < self._deadline):
                    self._cond.wait(None if self._deadline is None else max(self._deadline - time.monotonic(), 0))
                if self._closed:
                    return
                self._deadline, generation = None, self._generation
            fire = self._fire()
            if fire is None:  # the hand is gone
                return
            try:
                fire(generation)  # outside the condition: the stop takes the port's lock
            except Exception:  # noqa: BLE001  the stop never raises a fault; keep watching whatever happens
                pass
            del fire


def _check_baud(name, baud):
    if baud not in BAUD_RATES:
        raise InvalidInput(f"{name}={baud!r} is not a BH8-262 baud rate, must be one of "
                           f"{', '.join(map(str, BAUD_RATES))}")
    return int(baud)
