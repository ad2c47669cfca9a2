"""A/B of the best motion's planning time against a baseline commit measured in the same run:
each case is which-motion's plan of one arm (``sfcore.runs.which_motion``, the actuator noise)
from nothing, the best-timed line's search and, with the start free, the plan from the task's
start included, on the default workers. Each round runs a fresh process of the baseline (a
temporary git worktree) and one of this checkout, in turn, so that a change in the machine's load
hits both; each process first plans the SR-402DD's best motion untimed (numba's kernels compiled
or loaded). The table gives the best and the median over the rounds, their ratio, and whether
the two trees planned the same motion (a digest of its postures and torques): a change that is
only faster must say "yes".

    python benchmarks/ab_best_motion.py --baseline 260482d
    python benchmarks/ab_best_motion.py --baseline HEAD~1 --cases kinova:ff:free talos_left_arm:ff:free-speed

A case is ``arm:controller:variant``, the controller ``ff`` or ``ct`` (computed torque at 5 Hz),
the variant ``task`` (from the task's start), ``speed`` (at the speed the hit needs), ``free``
(the start free) or ``free-speed``. The bar (issue 35): at most 60 s per arm. Check the load
(`uptime`) first; nothing else should run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

from _timing import interleaved_rounds, snippet_in

#: The cases over 60 s with the start free in session 25 (benchmarks/bench_best_motion.py --free-start).
DEFAULT_CASES = ["kinova:ff:free", "talos_left_arm:ff:free", "ur3:ff:free-speed", "kinova:ff:free-speed",
                 "talos_left_arm:ff:free-speed"]

#: What one process runs: the warm-up, then each case's plan from nothing, timed, and its digest.
SNIPPET = """
import hashlib, json, sys, time
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import FREE, which_motion_config
axes = dict(SUITE_ARMS)
Scenario(which_motion_config("sr402dd", "xy", 100)).plan("best_motion")  # numba's kernels, untimed
out = {}
for case in sys.argv[1].split(","):
    arm, controller, variant = case.split(":")
    law = {"kind": "computed_torque", "frequency_hz": 5.0} if controller == "ct" else None
    free = variant.startswith("free")
    scenario = Scenario(which_motion_config(arm, axes[arm], 100, law, speed=variant.endswith("speed"),
                                            free_start=free))
    start = time.perf_counter()
    motion = scenario.plan(FREE if free else "best_motion")
    seconds = time.perf_counter() - start
    out[case] = [seconds, hashlib.sha1(motion.q.tobytes() + motion.tau.tobytes()).hexdigest()[:12]]
print(json.dumps(out))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default="HEAD~1", help="the commit to compare with (default HEAD~1)")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds (each a fresh process per tree)")
    parser.add_argument("--cases", nargs="+", default=DEFAULT_CASES, help="arm:ff|ct:task|speed|free|free-speed")
    args = parser.parse_args()
    for case in args.cases:
        parts = case.split(":")
        if len(parts) != 3 or parts[1] not in ("ff", "ct") or parts[2] not in ("task", "speed", "free", "free-speed"):
            parser.error(f"a case is arm:ff|ct:task|speed|free|free-speed, got {case!r}")
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the start, {os.cpu_count()} cores; baseline {args.baseline}")
    rows = interleaved_rounds(args.baseline, args.rounds, lambda tree: snippet_in(tree, SNIPPET, ",".join(args.cases)))
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the end\n")
    print(f"{'case':30}{'baseline best / median':>24}{'this best / median':>22}{'ratio':>7}{'same plan':>11}"
          f"{'<= 60 s':>9}")
    for case in args.cases:
        before, after = rows["baseline"][case], rows["this"][case]
        old, new = [s for s, _ in before], [s for s, _ in after]
        same = len({d for _, d in before + after}) == 1
        print(f"{case:30}{min(old):>11.1f} / {statistics.median(old):>6.1f} s{min(new):>9.1f} / "
              f"{statistics.median(new):>6.1f} s{min(old) / min(new):>7.2f}{'yes' if same else 'NO':>11}"
              f"{'yes' if max(new) <= 60.0 else 'no':>9}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
