"""Shape a simulated sponge, then rebuild the run from its rosbag2 log alone.

    .venv/bin/python examples/simulate_and_replay.py
"""

from shapegrasp.experiment import replay, run_simulation

summary = run_simulation("sponge-disk", "dent:at=30/150/270,depth=12,width=20", duration=5.0, seed=0,
                         out="out/example-sim", video=False)
print(f"stop: {summary['stop_reason']} after {summary['sim_seconds']:.2f} s; global MSE "
      f"{summary['initial_global_mse']:.1f} -> {summary['final_global_mse']:.1f} px^2; "
      f"real-time factor {summary['real_time_factor']:.2f}")

again = replay("out/example-sim/rosbag", "out/example-sim/replay")
same = all(again[k] == summary[k] for k in ("final_global_mse", "final_finger_errors", "stop_reason", "frames"))
print(f"replayed {again['frames']} frames from the log: {'the same' if same else 'DIFFERENT'} result")
