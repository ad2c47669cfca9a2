"""A/B of the Monte Carlo against a baseline commit measured in the same run: the 0.399 s line of
bench_monte_carlo.py on the SR-402DD, the UR5 and the Panda, feed-forward under constant noise,
at 1000 and 10000 trials (``--trials``). Each round runs a fresh process of this checkout and one
of the baseline's (a temporary git worktree), in turn, so that a change in the machine's load
hits both; each process times ``--timed`` runs per case and keeps the best. The table gives the
best and the median over the rounds of trial-steps per second, and their ratio; the relative
difference of an end-point checksum says how close the two trees' trials are.

    python benchmarks/ab_monte_carlo.py --baseline 85afce7
    python benchmarks/ab_monte_carlo.py --baseline HEAD~3 --rounds 5 --trials 1000
    python benchmarks/ab_monte_carlo.py --baseline 30be6b6 --closed-loop

``--closed-loop`` times the physical setting instead: computed torque at 5 Hz, saturating at the
effort limits, under the actuator noise (a floor and a signal-dependent share).

The bar (issue 33): at least 2 times the baseline's trial-steps per second. Check the load
(`uptime`) first.
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path

from _timing import interleaved_rounds, snippet_in

#: What one process runs: per arm and trial count, a warm-up run, then ``timed`` runs (best kept).
SNIPPET = """
import json, sys, time
import numpy as np
import sfcore
timed, counts, closed = int(sys.argv[1]), [int(x) for x in sys.argv[2].split(",")], sys.argv[3] == "closed"
out = {}
for name in ("sr402dd", "ur5", "panda"):
    arm = sfcore.Arm.sr402dd() if name == "sr402dd" else sfcore.Arm.from_example(name)
    if name == "sr402dd":
        line = sfcore.plan_straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.399)
    else:
        p0 = arm.position(arm.q_home)
        line = sfcore.plan_straight_line(arm, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399)
    steps = line.n_samples - 1
    options = {"noise_variance": 1.0}
    if closed:  # the physical setting: computed torque at 5 Hz, saturating, under the actuator noise
        from sfcore.control import ComputedTorque
        from sfcore.noise import SignalDependentNoise
        options = {"noise": SignalDependentNoise.actuator(arm.effort_limits),
                   "controller": ComputedTorque(frequency_hz=5.0, saturate=True)}
    sfcore.monte_carlo(arm, line, trials=100, seed=0, progress=False, **options)
    for trials in counts:
        best = np.inf
        for _ in range(timed):
            start = time.perf_counter()
            run = sfcore.monte_carlo(arm, line, trials=trials, seed=0, progress=False, **options)
            best = min(best, time.perf_counter() - start)
        out[f"{name} {trials}"] = [trials * steps / best, float(np.nansum(run.p))]
print(json.dumps(out))
"""


def rates(tree: Path, timed: int, trials: list[int], closed: bool) -> dict[str, list[float]]:
    """Trial-steps per second (best of ``timed``) and an end-point checksum, per case, in a fresh process."""
    return snippet_in(tree, SNIPPET, timed, ",".join(map(str, trials)), "closed" if closed else "ff")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default="HEAD~1", help="the commit to compare with (default HEAD~1)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (each a fresh process per tree)")
    parser.add_argument("--timed", type=int, default=3, help="timed runs per process and case (best kept)")
    parser.add_argument("--trials", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--closed-loop", action="store_true",
                        help="computed torque at 5 Hz, saturating, under the actuator noise (signal-dependent)")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the start, {os.cpu_count()} cores; baseline {args.baseline}")
    rows = interleaved_rounds(args.baseline, args.rounds,
                              lambda tree: rates(tree, args.timed, args.trials, args.closed_loop))
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the end\n")
    print(f"{'case':14}{'baseline best / median':>26}{'this best / median':>24}{'ratio':>7}{'spread':>8}"
          f"  end points' checksum, relative difference")
    for case in rows["this"]:
        old, new = [r[0] for r in rows["baseline"][case]], [r[0] for r in rows["this"][case]]
        checksums = rows["baseline"][case][0][1], rows["this"][case][0][1]
        difference = abs(checksums[1] - checksums[0]) / abs(checksums[0])
        spread = max(new) / min(new)
        print(f"{case:14}{max(old):12.3e} / {statistics.median(old):.3e}{max(new):12.3e} / "
              f"{statistics.median(new):.3e}{max(new) / max(old):6.2f}x{spread:8.2f}  "
              f"{difference:.1e}")
    print("trial-steps per second, " + ("computed torque at 5 Hz, saturating, actuator noise" if args.closed_loop
                                         else "feed-forward, constant noise (bar: 2x the baseline)"))


if __name__ == "__main__":
    main()
