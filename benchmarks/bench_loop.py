"""Real-time factor of the simulated closed loop, and where the time goes.

Runs the default demo task (sponge disk, default target, no video) at
several mesh and solver settings, one process, and prints the real-time
factor (simulated seconds per wall second inside the loop) split into
physics, rendering and perception.

Run: .venv/bin/python benchmarks/bench_loop.py
"""

import time

from shapegrasp.experiment import run_simulation
from shapegrasp.simulation import SimConfig

VARIANTS = [
    ("default: 7.5 mm mesh, 5 ms step, CG <= 25 iter", {}, {}),
    ("4 ms step, CG <= 100 iterations (measured probe)", {}, {"timestep": 0.004, "solver_iterations": 100}),
    ("4 ms step, CG <= 20 iterations", {}, {"timestep": 0.004, "solver_iterations": 20}),
    ("5 ms step, CG <= 100 iterations", {}, {"solver_iterations": 100}),
    ("8.5 mm mesh (216 vertices)", {"mesh_size": 0.0085}, {}),
]


def main():
    print(f"{'variant':48s} {'verts':>5s} {'RTF':>5s} {'physics':>8s} {'render':>7s} {'percep':>7s} "
          f"{'MSE0':>6s} {'MSE':>6s} stop")
    for label, material, sim in VARIANTS:
        t0 = time.perf_counter()
        s = run_simulation(duration=4.0, material=material, sim_config=SimConfig(**sim), video=False)
        frames = s["frames"]
        per_frame = {k: 1e3 * v / frames for k, v in s["timings_s"].items()}
        print(f"{label:48s} {s['object']['n_vertices']:5d} {s['real_time_factor']:5.2f} "
              f"{per_frame['physics']:6.1f}ms {per_frame['render']:5.1f}ms {per_frame['perception']:5.1f}ms "
              f"{s['initial_global_mse']:6.1f} {s['final_global_mse']:6.1f} {s['stop_reason']} "
              f"({s['sim_seconds']:.1f} s sim, {time.perf_counter() - t0:.1f} s wall with setup)")


if __name__ == "__main__":
    main()
