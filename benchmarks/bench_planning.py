"""Planning time of the paper's potential field on the UR5 (Table I's gains, the ball 0.10, 0.15,
-0.05 m from home), per simulated second, for each direction source, against a baseline commit
measured in the same run: each round plans in a fresh process of this checkout and one of the
baseline's (a temporary git worktree), in turn, so that a change in the machine's load hits both.

    python benchmarks/bench_planning.py                  # against HEAD~1
    python benchmarks/bench_planning.py --baseline b5581c0 --rounds 5

The bar (issue 33): at most 0.2 s per simulated second on every direction source. Check the load
(`uptime`) first; the table gives the best and the median of the rounds, and their spread.
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path

from _timing import interleaved_rounds, snippet_in

#: What one process runs: a warm-up plan (compiling and caching), then ``timed`` plans per source.
SNIPPET = """
import json, sys, time
import numpy as np
import sfcore
from sfcore.planning.potential_field import DIRECTIONS
arm = sfcore.Arm.from_example("ur5")
target = arm.position(arm.q_home) + np.array([0.10, 0.15, -0.05])
out = {}
for direction in DIRECTIONS:
    def plan():
        return sfcore.plan_potential_field(arm, target, q0=arm.q_home, direction=direction, gramian_horizon=0.1)
    plan()
    times = []
    for _ in range(int(sys.argv[1])):
        start = time.perf_counter()
        motion = plan()
        times.append((time.perf_counter() - start) / motion.duration)
    out[direction] = min(times)
print(json.dumps(out))
"""


def per_simulated_second(tree: Path, timed: int) -> dict[str, float]:
    """Seconds of planning per simulated second, best of ``timed``, by direction, in a fresh process."""
    return snippet_in(tree, SNIPPET, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default="HEAD~1", help="the commit to compare with (default HEAD~1)")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (each a fresh process per tree)")
    parser.add_argument("--timed", type=int, default=3, help="timed plans per process and direction (best kept)")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    rows = interleaved_rounds(args.baseline, args.rounds, lambda tree: per_simulated_second(tree, args.timed))
    print(f"{'direction':12}{'baseline best / median':>26}{'this best / median':>22}{'ratio':>8}{'spread':>9}")
    for direction in rows["this"]:
        old, new = rows["baseline"][direction], rows["this"][direction]
        spread = (max(new) - min(new)) / min(new)
        print(f"{direction:12}{min(old):12.3f} / {statistics.median(old):.3f}{min(new):14.3f} / "
              f"{statistics.median(new):.3f}{min(old) / min(new):7.2f}x{100 * spread:7.0f} %")
    print("seconds of planning per simulated second (bar: 0.2)")


if __name__ == "__main__":
    main()
