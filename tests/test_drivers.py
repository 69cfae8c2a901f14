"""The BH8-262 driver against the emulator, through a real pyserial port on a pty."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from shapegrasp import drivers
from shapegrasp.drivers import HandError, stop_on_signals
from shapegrasp.drivers.bh262 import BH262, FINGER_RAD_PER_COUNT
from shapegrasp.drivers.emulator import HandEmulator
from shapegrasp.errors import HandFault, InvalidInput


@pytest.fixture
def emu():
    with HandEmulator(time_scale=0.02, contact_counts=(9000, 9000, 9000)) as e:
        yield e


@pytest.fixture
def hand(emu):
    h = BH262(emu.device, timeout=0.3, move_timeout=2.0)
    yield h
    h.close()


def test_happy_path(emu, hand):
    hand.initialize()
    assert emu.received[0] == "HI"
    hand.set_spread(np.deg2rad(60.0))
    assert emu.position["S"] == 1050
    got = hand.move_fingers([0.5, 0.6, 0.7])
    state = hand.read()
    np.testing.assert_allclose(state.finger_rad, [0.5, 0.6, 0.7], atol=FINGER_RAD_PER_COUNT)
    np.testing.assert_allclose(got, state.finger_rad)
    assert state.spread_rad == pytest.approx(np.deg2rad(60.0), abs=1e-3)
    hand.move_fingers([0.1, 0.0, -0.1], incremental=True)
    np.testing.assert_allclose(hand.read().finger_rad, [0.6, 0.6, 0.6], atol=2 * FINGER_RAD_PER_COUNT)
    assert "1IC 716" in emu.received and "3IO 716" in emu.received and "2IC 0" not in emu.received
    hand.move_fingers([0.3, 0.3, 0.3])
    assert emu.received[-1] == "GM 2149"  # equal targets go as one G command (0.3 rad)
    hand.stop()
    assert emu.received[-1] == "T"


def test_strain_limit_stops_the_motion(emu):
    h = BH262(emu.device, timeout=0.3, strain_limit=300)
    h.initialize()
    assert "GFSET HSG 300" in emu.received
    with pytest.raises(HandFault, match="strain .* over the limit 300"):
        h.move_fingers([1.5, 1.5, 1.5])  # 10,744 counts: past the object at 9,000
    time.sleep(0.1)
    assert emu.received[-1] == "T"
    h.close()


def test_limit_violation_is_refused_before_sending(emu, hand):
    hand.initialize()
    before = list(emu.received)
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.move_fingers([0.1, 0.1, 3.0])
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.set_spread(4.0)
    with pytest.raises(InvalidInput, match="outside the hand's range"):
        hand.move_fingers([-0.2, 0.0, 0.0], incremental=True)
    assert emu.received == before


def test_no_reply_times_out(emu, hand):
    emu.fault = "silence"
    t0 = time.monotonic()
    with pytest.raises(HandFault, match="no reply from the hand to 'HI' within 0.3 s"):
        hand.command("HI", timeout=0.3)
    assert time.monotonic() - t0 < 1.0


def test_garbled_reply(emu, hand):
    emu.fault = "garbage"
    with pytest.raises(HandFault, match="garbled reply"):
        hand.read()


def test_err_reply_has_its_meaning_and_stops(emu, hand):
    hand.initialize()
    emu.fault = "err"
    with pytest.raises(HandError, match=r"ERR 32 \(unknown command\)") as err:
        hand.set_spread(1.0)
    assert err.value.code == 32
    time.sleep(0.1)
    assert emu.received[-1] == "T"  # fail-safe: stop sent after the fault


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
    h = drivers.open_hand(f"bh262:{emu.device}?baud=9600&timeout=0.4")
    assert isinstance(h, BH262) and h.timeout == 0.4
    h.close()
    with pytest.raises(InvalidInput, match="not a valid hand"):
        drivers.open_hand("robotiq:/dev/ttyUSB0")
    with pytest.raises(InvalidInput, match="not a BH8-262 option"):
        drivers.open_hand(f"bh262:{emu.device}?speed=3")
    with pytest.raises(InvalidInput, match="not a number"):
        drivers.open_hand(f"bh262:{emu.device}?baud=fast")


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
            np.testing.assert_allclose(h.read().finger_rad, 0.2, atol=FINGER_RAD_PER_COUNT)
            h.close()
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=10)
    assert proc.returncode == 0


def test_baud_rate_change_and_velocity_setting(emu):
    h = BH262(emu.device, timeout=0.3, velocity=60)
    h.initialize()
    assert "GFSET MCV 60 MOV 60" in emu.received and emu.props["MCV"] == 60
    h.set_baud(38400)
    assert emu.baud == 38400 and h._port.baudrate == 38400
    h.close()
