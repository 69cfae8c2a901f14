"""The reach method: selection time at a 0.5 x 0.5 deg grid, and planted-grasp recovery, beside the paper's.

Both methods run on the same inputs in the same process. The planted cases
come from the tests' own generator (tests/cases.py: smooth random objects
with a hidden reachable Barrett grasp whose pushes balance, pixel noise and
jitter); recovery is also printed for hidden grasps whatever their balance.

Run: .venv/bin/python benchmarks/bench_reach.py [N_CASES]
"""

import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from cases import planted_case, recovered  # noqa: E402
from shapegrasp import select_grasp  # noqa: E402
from shapegrasp.errors import NoValidGrasp  # noqa: E402
from timing import interleaved_ms  # noqa: E402




def main(n_cases=100):
    rng = np.random.default_rng(7)
    cases = [planted_case(rng) for _ in range(n_cases)]
    points = [len(c.initial) for c in cases]
    print(f"{n_cases} planted cases, contours of {min(points)}-{max(points)} points "
          f"(median {int(np.median(points))}), 2.5-3.5 px/mm")
    big = [c for c in cases if len(c.initial) >= 650][:10] or cases[:10]
    reach_ms, paper_ms = zip(*[interleaved_ms(
        lambda c=c: select_grasp(c.initial, c.desired, center=c.center, px_per_mm=c.px_per_mm, palm_center=c.palm,
                                 step_deg=0.5),
        lambda c=c: _paper(c, 0.5), 31) for c in big])
    print(f"selection time on {len(big)} contours of {int(np.mean([len(c.initial) for c in big]))} points "
          f"(median of 31 runs each, the two methods in turn, then median and range over contours):")
    print(f"  reach, 0.5 x 0.5 deg grid with refinement: {statistics.median(reach_ms):.1f} ms "
          f"(range {min(reach_ms):.1f}-{max(reach_ms):.1f})")
    print(f"  paper, 0.5 deg grid:                        {statistics.median(paper_ms):.2f} ms "
          f"(range {min(paper_ms):.2f}-{max(paper_ms):.2f})")
    unbalanced = [planted_case(np.random.default_rng(7 + i), max_imbalance=None) for i in range(n_cases)]
    for title, group in (("balanced hidden grasps (the tests' generator)", cases),
                         ("hidden grasps whatever their balance", unbalanced)):
        found = {"reach": 0, "paper": 0}
        no_grasp = {"reach": 0, "paper": 0}
        for c in group:
            g = select_grasp(c.initial, c.desired, center=c.center, px_per_mm=c.px_per_mm, palm_center=c.palm)
            found["reach"] += recovered(g, c)
            try:
                found["paper"] += recovered(_paper(c, 1.0), c)
            except NoValidGrasp:
                no_grasp["paper"] += 1
        for m in ("reach", "paper"):
            print(f"{title}: planted contacts recovered within 3 mm, {m}: {found[m]}/{len(group)} "
                  f"({100 * found[m] / len(group):.0f}%)" + (f"; no grasp in {no_grasp[m]}" if no_grasp[m] else ""))


def _paper(c, step):
    return select_grasp(c.initial, c.desired, center=c.center, method="paper", step_deg=step)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
