"""The BH8-262 driver against the emulator, through a real pyserial port on a pty."""

import _thread
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from shapegrasp import drivers
from shapegrasp.drivers import Hand, HandError, stop_on_signals
from shapegrasp.drivers.bh262 import BH262, FINGER_COUNTS, FINGER_RAD_PER_COUNT
from shapegrasp.drivers.emulator import HandEmulator
from shapegrasp.errors import HandFault, InvalidInput

RAD = FINGER_RAD_PER_COUNT


def counts(rad):
    return np.round(np.asarray(rad) / RAD)


@pytest.fixture
def emu():
    with HandEmulator(time_scale=0.02, contact_counts=(9000, 9000, 9000)) as e:
        yield e


@pytest.fixture
def hand(emu):
    h = BH262(emu.device, timeout=0.3, move_timeout=2.0, baud_settle=0.05)
    yield h
    h.close()


def test_happy_path(emu, hand):
    hand.initialize()
    assert emu.received[:2] == ["", "HI"]  # a bare CR past the banner, then HI
    hand.set_spread(np.deg2rad(60.0))
    assert emu.position["S"] == 1050
    got = hand.move_fingers([0.5, 0.6, 0.7])
    assert emu.received[-4:] == ["1FSET DP 3581", "2FSET DP 4297", "3FSET DP 5013", "123M"]
    state = hand.read()
    assert emu.received[-2:] == ["FGET P", "FGET SG"]
    np.testing.assert_allclose(state.finger_rad, [0.5, 0.6, 0.7], atol=RAD)
    np.testing.assert_allclose(got, state.finger_rad, atol=RAD)
    assert state.spread_rad == pytest.approx(np.deg2rad(60.0), abs=1e-3)
    assert not hand.stopped_short.any() and (state.force == 0).all()
    hand.move_fingers([0.1, 0.0, -0.1], incremental=True)  # incremental steps move together too
    assert emu.received[-2:] == ["13FSET DP 4297", "123M"]  # F2's destination is unchanged: not sent
    np.testing.assert_allclose(hand.read().finger_rad, [0.6, 0.6, 0.6], atol=2 * RAD)
    hand.move_fingers([0.3, 0.3, 0.3])
    assert emu.received[-2:] == ["123FSET DP 2149", "123M"]  # equal targets: one FSET for the three
    hand.stop()
    assert emu.received[-2:] == ["^C", "T"]


def test_banner_after_power_up_is_read_past(emu, hand):
    emu.power_cycle()  # the banner lands in the port's input
    hand.initialize()
    assert hand.read().finger_rad.shape == (3,)
    assert "HI" in emu.received


def test_blocked_finger_answers_err_16_and_the_caller_goes_on(emu, hand):
    emu.place_object((6000, None, None))  # only F1 meets the object
    hand.initialize()
    target = np.full(3, 1.2)  # 8,594 counts
    got = hand.move_fingers(target)  # no exception: ERR 16 is "stopped short"
    assert any("ERR 16" in reply for cmd, reply in [(c, " ".join(r)) for c, r in hand.log] if cmd == "123M")
    assert hand.stopped_short.tolist() == [True, False, False]
    state = hand.last_state
    np.testing.assert_allclose(got, target, atol=RAD)
    np.testing.assert_allclose(state.finger_rad[1:], 1.2, atol=RAD)
    assert 6000 < counts(state.finger_rad[0]) < 8594
    assert state.force[0] == pytest.approx(hand.strain_band, abs=1)  # stopped by the firmware's band
    # a loop that keeps closing goes on, frame after frame, with F1 held by the object
    for _ in range(5):
        hand.move_fingers([0.05, 0.05, 0.05], incremental=True)
        assert hand.stopped_short[0]
    opened = hand.move_fingers([0.3, 0.3, 0.3])
    assert not hand.stopped_short.any()
    np.testing.assert_allclose(hand.read().finger_rad, opened, atol=RAD)
    # a solid object: the finger stalls, the same ERR 16
    emu.place_object((None, 5000, None), stiffness=0.0, crush_counts=400)
    hand.move_fingers([1.0, 1.0, 1.0])
    assert hand.stopped_short.tolist() == [False, True, False]
    assert counts(hand.last_state.finger_rad[1]) == pytest.approx(5400, abs=2)


def test_fingers_move_together_in_one_moves_time():
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.5, move_timeout=5.0)
        hand.initialize()
        emu.time_scale = 0.5

        def timed(targets):
            t0 = time.monotonic()
            hand.move_fingers(targets)
            return time.monotonic() - t0

        one = timed([0.8, 0.0, 0.0])  # 5,729 counts: 0.48 s of hand time, 0.24 s at this scale
        hand.move_fingers([0.0, 0.0, 0.0])
        n = len(emu.received)
        three = timed([0.8, 0.8, 0.8])
        moves = [c for c in emu.received[n:] if c.endswith("M")]
        assert moves == ["123M"]
        expected = 5729 / 12000 * 0.5
        assert one > 0.9 * expected and three > 0.9 * expected
        assert three < one + 0.5 * expected  # one after another would be about 3 x `one`
        hand.close()


def test_strain_baseline_and_band():
    with HandEmulator(time_scale=0.0, baseline=(110, 131, 127), gauges=(True, True, False), strain_sign=-1,
                      contact_counts=(5000, 5000, 5000)) as emu:
        hand = BH262(emu.device, timeout=0.3, strain_band=40, contact_strain=5)
        assert (hand.force_unit, hand.contact_threshold, hand.overload_threshold) == ("strain count", 5.0, 36.0)
        hand.initialize()
        assert hand.baseline.tolist() == [110, 131, 255] and hand.has_gauge.tolist() == [True, True, False]
        assert "1FSET HSG 150 LSG 70" in emu.received and "2FSET HSG 171 LSG 91" in emu.received
        assert "3FSET HSG 256 LSG 256" in emu.received  # no gauge: the check off
        assert (emu.props["1"]["HSG"], emu.props["1"]["LSG"]) == (150, 70)
        hand.move_fingers([1.2, 1.2, 1.2])
        state = hand.read()
        # strain falls with load on this emulated hand: the band's low edge stops F1 and F2, F3 has no gauge
        assert emu.strain("1") == 70 and emu.strain("2") == 91 and emu.strain("3") == 255
        assert state.force.tolist() == [40.0, 40.0, 0.0]
        assert hand.stopped_short.tolist() == [True, True, False]
        hand.close()
    with pytest.raises(InvalidInput, match="strain_band=300 is out of range"):
        BH262("/dev/null", strain_band=300)
    assert Hand.force_unit == "N" and (Hand.contact_threshold, Hand.overload_threshold) == (0.02, 25.0)


@pytest.fixture
def ctrl_c():
    """Ctrl-C raises KeyboardInterrupt, as in a terminal: a shell's background job starts with SIGINT ignored,
    and interrupt_main does nothing then."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_aborts_a_move_midway(ctrl_c):
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.5, move_timeout=15.0)
        hand.initialize()
        emu.time_scale = 8.0  # the move takes about 7 s: 2,000 counts at 1.7 s, 9,000 at 6.3 s
        sent = []

        def ctrl_c_midway():  # Ctrl-C once every finger is a fifth of the way: a late thread still lands in the move
            end = time.monotonic() + 10.0
            while time.monotonic() < end and min(emu.position[k] for k in "123") < 2000:
                time.sleep(0.01)
            sent.append(time.monotonic())
            _thread.interrupt_main()

        threading.Thread(target=ctrl_c_midway, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            hand.move_fingers([2.8 / 2, 2.8 / 2, 2.8 / 2])  # 10,000 counts
        hand.stop()
        stopped = time.monotonic() - sent[0]
        assert emu.received[-2:] == ["^C", "T"]
        assert stopped < 0.8
        state = hand.read()  # the hand answers again, fingers where the abort left them
        assert (counts(state.finger_rad) > 2000).all() and (counts(state.finger_rad) < 9000).all()
        hand.close()


def test_baud_switch(emu, hand):
    hand.initialize()
    hand.set_baud(38400)
    i = emu.received.index("PSET BAUD 384")
    assert emu.received[i + 1] == ""  # the CR at the new rate
    assert emu.baud == 38400 and hand._port.baudrate == 38400
    np.testing.assert_allclose(hand.read().finger_rad, 0.0, atol=RAD)
    emu.baud = 19200  # the hand changes rate behind the driver's back: it no longer understands
    with pytest.raises(HandFault):
        hand.read()
    with pytest.raises(InvalidInput, match="not a BH8-262 baud rate"):
        hand.set_baud(57600)
    emu.baud = 38400
    hand.reset()  # RESET: back to 9600, the banner at the new rate, read past
    assert emu.baud == 9600 and hand._port.baudrate == 9600 and emu.received[-2:] == ["RESET", ""]
    hand.initialize()


def test_baud_switch_at_initialisation():
    with HandEmulator(time_scale=0.0) as emu:
        hand = drivers.open_hand(f"bh262:{emu.device}?switch_baud=38400&baud_settle=0.05&timeout=0.3")
        hand.initialize()
        assert emu.baud == 38400 and "PSET BAUD 384" in emu.received
        hand.move_fingers([0.4, 0.4, 0.4])
        np.testing.assert_allclose(hand.read().finger_rad, 0.4, atol=RAD)
        hand.close()


def test_limits_and_velocity_are_refused_before_sending(emu, hand):
    hand.initialize()
    before = list(emu.received)
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.move_fingers([0.1, 0.1, 3.0])
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.set_spread(4.0)
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.move_fingers([-0.2, 0.0, 0.0], incremental=True)
    assert emu.received == before
    for bad in (10, 5000):
        with pytest.raises(InvalidInput, match=f"velocity={bad} is out of range.*16-4080"):
            BH262(emu.device, velocity=bad)
    h = BH262(emu.device, timeout=0.3, velocity=60)
    h.initialize()
    assert "123FSET MCV 60 MOV 60" in emu.received and emu.props["2"]["MCV"] == 60
    h.close()


def test_no_reply_times_out(emu, hand):
    emu.fault = "silence"
    t0 = time.monotonic()
    with pytest.raises(HandFault, match="no reply from the hand to 'HI' within 0.3 s"):
        hand.command("HI", timeout=0.3)
    assert time.monotonic() - t0 < 1.0
    with pytest.raises(HandFault, match="no prompt from the hand"):
        hand.initialize()


def test_garbled_reply(emu, hand):
    emu.fault = "garbage"
    with pytest.raises(HandFault, match="garbled reply"):
        hand.read()


def test_other_errors_have_their_meaning_and_stop(emu, hand):
    hand.initialize()
    emu.fault = "err"
    with pytest.raises(HandError, match=r"ERR 32 \(unknown command\)") as err:
        hand.set_spread(1.0)
    assert err.value.code == 32
    time.sleep(0.1)
    assert emu.received[-2:] == ["^C", "T"]  # fail-safe: abort and motors off after the fault


def test_disconnect_mid_move(emu, hand):
    hand.initialize()
    emu.time_scale = 1.0
    emu.fault = "disconnect_mid_move"
    with pytest.raises(HandFault, match="lost the serial port|no reply"):
        hand.move_fingers([1.0, 1.0, 1.0])
    hand.stop()  # never raises, even with the port gone


def test_disconnect_now(emu, hand):
    emu.fault = "disconnect"
    with pytest.raises(HandFault):
        hand.read()


def test_port_that_cannot_be_opened(tmp_path):
    with pytest.raises(HandFault, match="cannot open serial port"):
        BH262(str(tmp_path / "no-such-tty"))


def test_open_hand_specs(emu):
    h = drivers.open_hand(f"bh262:{emu.device}?baud=9600&timeout=0.4&mode=realtime&strain_band=50")
    assert isinstance(h, BH262) and h.timeout == 0.4 and h.mode == "realtime" and h.overload_threshold == 45.0
    h.close()
    with pytest.raises(InvalidInput, match="not a valid hand"):
        drivers.open_hand("robotiq:/dev/ttyUSB0")
    with pytest.raises(InvalidInput, match="not a BH8-262 option"):
        drivers.open_hand(f"bh262:{emu.device}?speed=3")
    with pytest.raises(InvalidInput, match="not a number"):
        drivers.open_hand(f"bh262:{emu.device}?baud=fast")
    with pytest.raises(InvalidInput, match="no longer a BH8-262 option: use strain_band"):
        drivers.open_hand(f"bh262:{emu.device}?strain_limit=900")
    with pytest.raises(InvalidInput, match="not a BH8-262 mode"):
        drivers.open_hand(f"bh262:{emu.device}?mode=torque")


def test_sigterm_in_the_loop_stops_the_hand(emu, hand):
    hand.initialize()
    with pytest.raises(KeyboardInterrupt):
        with stop_on_signals(hand):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
    assert emu.received[-1] == "T"


def test_hand_emulator_command_prints_a_usable_device():
    cmd = [sys.executable, "-m", "shapegrasp.cli", "hand-emulator", "--time-scale", "0", "--seconds", "20"]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
        try:
            device = proc.stdout.readline().strip()
            assert device.startswith("/dev/")
            h = BH262(device, timeout=1.0)
            h.initialize()
            h.move_fingers([0.2, 0.2, 0.2])
            np.testing.assert_allclose(h.read().finger_rad, 0.2, atol=RAD)
            h.close()
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
    assert proc.returncode == 0


# -- RealTime mode ------------------------------------------------------------

def test_realtime_loop_closes_on_velocity_and_stops_at_the_band():
    with HandEmulator(time_scale=0.0, contact_counts=(3000, None, None)) as emu:
        hand = BH262(emu.device, timeout=0.3, mode="realtime")
        hand.initialize()
        assert "123FSET LCV 1 LCVC 1 LCPG 1 LFVC 1 LFDPC 1 LFV 1 LFS 1 LFAP 1 LFDP 1" in emu.received
        assert emu.received[-1] == "<rt A>" and emu.in_loop  # the loop entered with 123LOOP
        assert "123LOOP" in emu.received
        hand.set_spread(np.deg2rad(30.0))  # leaves the loop for a supervisory SM, then comes back
        assert not emu.in_loop and emu.received[-2] == "SM 525"
        state = hand.set_velocities([0.5, 0.5, -0.0])  # each block advances 10 ms of hand time here
        assert emu.in_loop and emu.received[-1] == "<rt C>"
        assert state.spread_rad == pytest.approx(np.deg2rad(30.0), abs=1e-3)
        for _ in range(60):
            state = hand.set_velocities([0.5, 0.5, 0.0])
        # 0.5 rad/s is 3,581 counts/s: the byte holds 57/16 counts/ms = 3,562 counts/s
        np.testing.assert_allclose(counts(state.finger_rad[1]), 60 * 35.6, atol=40)
        assert state.finger_rad[2] == 0.0
        np.testing.assert_allclose(counts(state.finger_rad), np.round([emu.position[k] for k in "123"]), atol=1)
        for _ in range(100):  # F1 meets the object and the firmware's band holds it there
            state = hand.set_velocities([0.5, 0.0, 0.0])
        assert state.force[0] == pytest.approx(hand.strain_band, abs=1) and state.force[1] == 0
        assert counts(state.finger_rad[0]) == pytest.approx(3000 + hand.strain_band / emu.stiffness, abs=20)
        target = hand.move_fingers([0.2, 0.2, 0.2])  # position targets become speeds
        assert emu.received[-1] == "<rt C>" and (target == counts([0.2] * 3) * RAD).all()
        with pytest.raises(InvalidInput, match="within"):
            hand.set_velocities([5.0, 0.0, 0.0])
        hand.stop()
        assert not emu.in_loop and emu.received[-2:] == ["^C", "T"]
        hand.close()


def test_realtime_error_comes_back_as_hand_error():
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.3, mode="realtime")
        hand.initialize()
        with pytest.raises(HandError, match="ERR 2048"):
            hand._rt_exchange(b"X")
        assert not emu.in_loop
        assert hand.read().finger_rad.shape == (3,)  # the loop is entered again
        hand.close()


# -- generated cases ------------------------------------------------------------

def _cases(n, rng):
    for _ in range(n):
        contact = [None if rng.random() < 0.3 else float(rng.integers(1000, 15000)) for _ in range(3)]
        yield {"contact": contact, "stiffness": float(rng.uniform(0.0, 0.2)), "crush": float(rng.uniform(100, 5000)),
               "baseline": rng.integers(100, 141, 3).tolist(), "sign": int(rng.choice([-1, 1])),
               "band": int(rng.integers(10, 100)), "target": rng.uniform(0.0, 2.4, 3)}


def test_generated_objects_stop_fingers_where_the_physics_says():
    """Random objects, stiffness, baselines, bands and targets: the move always ends, never raises,
    and each finger ends at its target or at the first of the band and the stall."""
    rng = np.random.default_rng(13)
    failures = []
    for i, case in enumerate(_cases(30, rng)):
        with HandEmulator(time_scale=0.0, contact_counts=case["contact"], stiffness=case["stiffness"],
                          crush_counts=case["crush"], baseline=case["baseline"], strain_sign=case["sign"]) as emu:
            hand = BH262(emu.device, timeout=0.3, strain_band=case["band"], contact_strain=1,
                         overload_strain=case["band"])
            hand.initialize()
            hand.move_fingers(case["target"])
            got = counts(hand.read().finger_rad)
            hand.close()
        for f in range(3):
            want = counts(case["target"][f])
            c = case["contact"][f]
            if c is not None and want > c:
                limit = c + case["crush"]
                if case["stiffness"] > 0:
                    limit = min(limit, c + case["band"] / case["stiffness"])
                want = min(want, limit)
            if abs(got[f] - want) > 2:
                failures.append((i, f, got[f], want))
    assert not failures, failures


def test_finger_range_constants():
    assert FINGER_COUNTS == 17500 and RAD == pytest.approx(np.deg2rad(140) / 17500)


def test_the_shaping_loop_goes_on_through_err_16(tmp_path):
    """Today's loop against the emulator: F1 stalls on a solid object (ERR 16 frame after frame), the run goes on."""
    import cv2

    from common import dented, disk_image
    from shapegrasp.cameras import open_camera
    from shapegrasp.segmentation import extract_object
    from shapegrasp.selection import select_grasp
    from shapegrasp.shaping import LoopConfig, shape

    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(30):
        cv2.imwrite(str(folder / f"{i:03d}.png"), disk_image())
    with HandEmulator(time_scale=0.0, contact_counts=(200, None, None), stiffness=0.0, crush_counts=50) as emu, \
            open_camera(f"folder:{folder}") as cam:
        hand = BH262(emu.device, timeout=0.5)
        hand.initialize()
        _, first = cam.read()
        region = extract_object(first, (160, 150))
        grasp = select_grasp(region.contour, dented(60, [(30, 10), (150, 10), (270, 10)], center=(160.0, 120.0)),
                             method="paper",
                             center=region.centroid)
        config = LoopConfig(duration=10.0, contact_force=hand.contact_threshold, max_force=hand.overload_threshold)
        result = shape(cam, hand, grasp, config)
        hand.close()
    assert result.stop_reason == "camera_ended", result.message  # not "hand_fault"
    stopped_short = [reply for cmd, reply in hand.log if cmd == "123M" and reply == ["ERR 16"]]
    assert len(stopped_short) >= 10
    assert emu.position["1"] == pytest.approx(250, abs=1) and emu.position["2"] > 500
    assert len(result.log.arrays()["t"]) == 29


@pytest.mark.parametrize("name", ["SIGHUP", "SIGQUIT"])
def test_a_dropped_terminal_stops_the_hand_too(emu, hand, name):
    # an SSH session that drops sends SIGHUP: it killed the process with no stop, a RealTime hand still closing
    hand.initialize()
    with pytest.raises(KeyboardInterrupt):
        with stop_on_signals(hand):
            os.kill(os.getpid(), getattr(signal, name))
            time.sleep(1.0)
    assert emu.received[-1] == "T"


@pytest.mark.parametrize("option", ["timeout=nan", "timeout=inf", "timeout=0", "move_timeout=-5", "init_timeout=nan",
                                    "baud_settle=-1", "overload_strain=1000", "overload_strain=inf",
                                    "rt_max_speed=100", "contact_strain=nan", "baud=9600&baud=38400"])
def test_options_that_would_switch_off_a_safeguard_are_refused(emu, option):
    # a NaN timeout never expires: a silent hand then hung the run with its fingers unsupervised
    with pytest.raises(InvalidInput, match=r"must be a number in|given twice"):
        drivers.open_hand(f"bh262:{emu.device}?{option}")


def test_a_ctrl_c_during_the_stop_is_held_until_t_is_sent(emu, hand, monkeypatch):
    hand.initialize()

    def interrupted(text, timeout=None):
        raise KeyboardInterrupt  # a second Ctrl-C (or SIGTERM) while the first one's stop runs

    monkeypatch.setattr(hand, "_command", interrupted)
    with pytest.raises(KeyboardInterrupt):
        hand.stop()
    assert emu.received[-1] == "T"  # sent all the same, then the interrupt went on


def test_a_lost_port_says_the_stop_was_not_confirmed(emu, hand):
    hand.initialize()
    assert hand.stop() is True
    emu.fault = "disconnect"
    assert hand.stop() is False


def test_a_realtime_speed_with_no_new_block_is_stopped_by_the_watchdog():
    # a stalled camera left the last closing speed commanded on a RealTime hand
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.3, mode="realtime", rt_watchdog=0.3)
        hand.initialize()
        for _ in range(8):  # a loop at ~20 Hz keeps it fed
            hand.set_velocities([0.2, 0.2, 0.2])
            time.sleep(0.05)
        assert emu.received[-1] == "<rt C>"
        time.sleep(0.7)  # the loop stalls
        assert emu.received[-2:] == ["^C", "T"]  # stopped from the watchdog's thread
        with pytest.raises(HandFault, match="RealTime watchdog stopped the fingers: no new command for 0.3 s"):
            hand.set_velocities([0.2, 0.2, 0.2])
        with pytest.raises(HandFault, match="RealTime watchdog"):  # supervisory commands too, until initialize
            hand.set_spread(1.0)
        hand.stop()  # a stop still goes through
        assert emu.received[-1] == "T"
        hand.initialize()  # a new start clears it
        hand.set_velocities([0.0, 0.0, 0.0])  # zero speeds do not arm it
        time.sleep(0.5)
        assert emu.received[-1] == "<rt C>"
        hand.stop()
        hand.close()
    with pytest.raises(InvalidInput, match="rt_watchdog must be a number in"):
        drivers.open_hand("bh262:/dev/null?rt_watchdog=nan")
    with pytest.raises(InvalidInput, match=r"rt_watchdog must be 0 \(off\) or at least 0.05 s"):
        drivers.open_hand("bh262:/dev/null?rt_watchdog=0.001")


def test_the_watchdog_is_not_tripped_by_leaving_the_loop_or_a_new_start():
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.3, mode="realtime", rt_watchdog=0.2)
        try:
            hand.initialize()
            hand.set_velocities([0.2, 0.2, 0.2])
            hand.set_spread(0.5)  # leaves the loop (Ctrl-C zeroes the speeds): nothing is held
            time.sleep(0.4)
            hand.set_velocities([0.2, 0.2, 0.2])  # no watchdog stop came in between
            hand.initialize()  # a new start while armed: it disarms first
            time.sleep(0.4)
            assert emu.received[-1] != "T"
            hand.read()
        finally:
            hand.close()


@pytest.mark.parametrize("fault, raised, match", [("garbage", HandFault, "garbled reply"), ("err", HandError, "ERR 32"),
                                                  ("disconnect_mid_move", HandFault, "lost the serial port|no reply"),
                                                  ("silence", HandFault, "no reply")])
def test_realtime_faults_stop_the_hand_and_raise(fault, raised, match):
    # the emulator's RealTime blocks ignored garbage, err and disconnect_mid_move: the driver's paths went untested
    with HandEmulator(time_scale=0.0) as emu:
        hand = BH262(emu.device, timeout=0.3, mode="realtime", rt_watchdog=0)
        hand.initialize()
        hand.set_velocities([0.2, 0.2, 0.2])
        emu.fault = fault
        with pytest.raises(raised, match=match):
            hand.set_velocities([0.2, 0.2, 0.2])
        assert "T" in emu.received[-3:] or fault.startswith("disconnect")  # a lost port cannot carry the stop
        hand.close()


def test_a_realtime_restore_feeds_the_watchdog_and_ends_with_its_stop(monkeypatch):
    # the restore after a 'diverging' stop only read the hand for 1 s: the watchdog (0.5 s) stopped it, and its
    # HandFault escaped shape() (raised inside the stop's handler) with no summary
    from common import dented, disk_image
    from shapegrasp import shaping
    from shapegrasp.segmentation import extract_object
    from shapegrasp.selection import select_grasp
    from shapegrasp.shaping import LoopConfig, StopReason, shape

    class Camera:  # 30 frames a second, in real time
        def __init__(self):
            self.i, self.image = 0, disk_image()

        def read(self):
            time.sleep(1 / 30)
            self.i += 1
            return self.i / 30.0, self.image.copy()

    calls = []
    check = shaping._check_shape

    def diverging_at_the_fifth(*args):
        calls.append(1)
        if len(calls) == 5:
            raise shaping._Stop(StopReason.DIVERGING, "diverging (forced)")
        return check(*args)

    monkeypatch.setattr(shaping, "_check_shape", diverging_at_the_fifth)
    with HandEmulator(time_scale=1.0, contact_counts=(6000, 6000, 6000)) as emu:
        hand = BH262(emu.device, timeout=0.5, mode="realtime")
        try:
            hand.initialize()
            camera = Camera()
            region = extract_object(camera.read()[1], (160, 150))
            grasp = select_grasp(region.contour, dented(60, [(30, 10), (150, 10), (270, 10)], center=(160.0, 120.0)),
                                 method="paper", center=region.centroid)
            result = shape(camera, hand, grasp, LoopConfig(duration=20.0, contact_force=hand.contact_threshold,
                                                           max_force=hand.overload_threshold))
        finally:
            hand.close()
    assert result.stop_reason == "diverging" and "there, the global error is" in result.message
    assert emu.received[-2:] == ["^C", "T"]
