"""How fast the BH8-262 path can run a control loop, against the emulator at real timing.

The emulator takes the time the serial line takes at 9600 baud and the time
a motion takes (fingers about 12,000 counts/s), as the real hand does in
supervisory mode, where every command returns only when it is done. Prints
the round trip of one command, one state read (positions and strain), and
the control rate with and without finger motion (the paper measured about
20 frames/s without moving the fingers and 2 with).

Run: .venv/bin/python benchmarks/bench_hand.py
"""

import statistics
import time

import numpy as np

from shapegrasp.drivers.bh262 import BH262
from shapegrasp.drivers.emulator import HandEmulator


def timed(fn, n):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    with HandEmulator(time_scale=1.0) as emu:
        hand = BH262(emu.device)
        hand.initialize()
        hand.set_spread(np.deg2rad(60.0))
        t_cmd = timed(lambda: hand.command("T"), 20)
        t_read = timed(hand.read, 20)
        print(f"one command round trip (T): {1e3 * t_cmd:.1f} ms")
        print(f"one state read (FGET P + FGET SG): {1e3 * t_read:.1f} ms")

        def frame(step):
            hand.read()
            hand.move_fingers(np.full(3, step), incremental=True)

        t_still = timed(lambda: frame(0.0), 20)
        t_move = timed(lambda: frame(0.004), 20)  # 0.004 rad = 29 counts a finger a frame
        print(f"control frame, fingers still: {1e3 * t_still:.0f} ms ({1 / t_still:.1f} frames/s)")
        print(f"control frame, three fingers moving 29 counts each: {1e3 * t_move:.0f} ms "
              f"({1 / t_move:.1f} frames/s)")
        hand.stop()
        hand.close()


if __name__ == "__main__":
    main()
