"""How fast the BH8-262 path can run a control loop, against the emulator at real timing.

The emulator takes the time the serial line takes at its baud rate (10 bits
a byte), the time a motion takes (fingers 12,000 counts/s) and, in RealTime
mode, 2 ms of firmware time a block (no source gives the firmware's cycle).

A control frame is what the shaping loop does each camera frame: read the
hand, then send the new finger command.

- Supervisory mode (the plain baseline): ``FGET P`` + ``FGET SG``, then
  ``kFSET DP`` for the fingers whose target changed and one ``123M``,
  which replies when the motion is done.
- RealTime mode: one feedback block (``A``) and one control block (``C``:
  a velocity and a gain byte per finger, answered with a feedback block);
  the fingers keep moving between blocks.

Both at 9600 and at 38400 baud. The paper saw about 20 frames/s without
moving the fingers and 2 with, in supervisory mode on its hand.

Run: .venv/bin/python benchmarks/bench_hand.py
"""

import statistics
import time

import numpy as np

from shapegrasp.drivers.bh262 import BH262
from shapegrasp.drivers.emulator import HandEmulator

FRAMES = 40
STEP = 0.004  # rad a frame, 29 counts: the loop's approach speed at 30 frames/s is 0.005


def median_time(fn, n):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def supervisory(baud):
    with HandEmulator(time_scale=1.0) as emu:
        hand = BH262(emu.device, switch_baud=None if baud == 9600 else baud)
        hand.initialize()
        hand.set_spread(np.deg2rad(60.0))
        t_read = median_time(hand.read, 10)

        def frame():
            hand.read()
            hand.move_fingers(hand.target + STEP)

        t_move = median_time(frame, FRAMES)
        hand.stop()
        hand.close()
    return t_read, t_move


def realtime(baud):
    with HandEmulator(time_scale=1.0) as emu:
        hand = BH262(emu.device, mode="realtime", switch_baud=None if baud == 9600 else baud)
        hand.initialize()
        hand.set_spread(np.deg2rad(60.0))
        t_read = median_time(hand.read, 10)
        start = hand.read().finger_rad

        def frame():
            hand.read()
            hand.move_fingers(np.minimum(hand.target + STEP, 2.0))

        hand._targets = start
        t0 = time.perf_counter()
        t_move = median_time(frame, FRAMES)
        elapsed = time.perf_counter() - t0
        moved = hand.read().finger_rad - start
        hand.stop()
        hand.close()
    return t_read, t_move, moved, elapsed


def main():
    print(f"{'mode':<12} {'baud':>6} {'state read':>11} {'control frame':>14} {'frames/s':>9}")
    for baud in (9600, 38400):
        t_read, t_move = supervisory(baud)
        print(f"{'supervisory':<12} {baud:>6} {1e3 * t_read:>8.1f} ms {1e3 * t_move:>11.1f} ms {1 / t_move:>9.1f}")
    for baud in (9600, 38400):
        t_read, t_move, moved, elapsed = realtime(baud)
        print(f"{'realtime':<12} {baud:>6} {1e3 * t_read:>8.1f} ms {1e3 * t_move:>11.1f} ms {1 / t_move:>9.1f}"
              f"   (fingers moved {np.round(moved, 3).tolist()} rad in {elapsed:.2f} s)")


if __name__ == "__main__":
    main()
