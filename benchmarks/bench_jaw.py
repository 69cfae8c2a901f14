"""The parallel-jaw gripper on generated cases the tests did not design.

Each case draws an object (sponge disk, sponge rectangle, foam ball), two
dents (the first at a uniform angle, the second 150-210 deg from it), a depth
of 6-10 px and a seed, and runs ``run_simulation(hand="parallel-jaw")`` for 4
simulated seconds (coarse 10 mm mesh unless ``--fine``). It prints each run
and the success rate (final global error at most half its start) and the
converged rate.

Run: .venv/bin/python benchmarks/bench_jaw.py [--cases 12] [--seed 2026] [--fine]
"""

import argparse
import time

import numpy as np

from shapegrasp.experiment import run_simulation

OBJECTS = ("sponge-disk", "sponge-rect", "foam-ball")


def cases(n, rng):
    """``(object, target, seed)`` for `n` generated cases."""
    out = []
    for _ in range(n):
        obj = OBJECTS[rng.integers(len(OBJECTS))]
        a, sep, depth = rng.uniform(0, 360), rng.uniform(150, 210), rng.uniform(6, 10)
        out.append((obj, f"dent:at={a:.0f}/{(a + sep) % 360:.0f},depth={depth:.1f},width=20", int(rng.integers(100))))
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=12)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--fine", action="store_true", help="the objects' own mesh (slower)")
    args = p.parse_args()
    material = None if args.fine else {"mesh_size": 0.01}
    results = []
    print(f"{'object':12s} {'target':34s} {'seed':>4s} {'yaw':>6s} {'MSE0':>6s} {'MSE':>6s} {'ratio':>6s} "
          f"{'wall s':>6s} stop")
    for obj, target, seed in cases(args.cases, np.random.default_rng(args.seed)):
        t0 = time.perf_counter()
        s = run_simulation(obj, target, hand="parallel-jaw", duration=4.0, seed=seed, material=material, video=False)
        results.append(s)
        print(f"{obj:12s} {target:34s} {seed:4d} {s['config']['yaw_deg']:6.1f} {s['initial_global_mse']:6.1f} "
              f"{s['final_global_mse']:6.1f} {s['final_global_mse'] / s['initial_global_mse']:6.2f} "
              f"{time.perf_counter() - t0:6.1f} {s['stop_reason']}", flush=True)
    n = len(results)
    print(f"success (final <= half the start) {sum(s['success'] for s in results)}/{n}; "
          f"converged {sum(s['stop_reason'] == 'converged' for s in results)}/{n}")


if __name__ == "__main__":
    main()
