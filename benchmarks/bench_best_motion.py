"""How long the best motion (sfcore.planning.best_motion) takes to plan, arm by arm (issue 35's
bar: at most 60 s per arm on the 2-core machine), against its own start, the best-timed line,
planned in the same run: each arm's which-motion task at the actuator noise, feed-forward and
under computed torque at 5 Hz. The best motion is timed with its gradients on one process (the
baseline) and on its default workers (one per core, `sfcore.planning.best_motion.columns_in_parallel`),
in turn; the two plans must be the same to the bit. One untimed warm-up plan (numba's kernels),
then ``--repeats`` timings of each; the load before and after. Each timing plans from nothing
(the best-timed line's search included); "given the line" is the default workers' plan once the
run has planned the line (a run that shows both shares it). ``--free-start`` times the best
motion with its start free (which-motion's ``best_free``), ``--speed`` each motion at the speed
the hit needs (which-motion's ``--speed``). Run:
``python benchmarks/bench_best_motion.py`` (``--arms ur5 panda``, ``--repeats 3``, ``--controllers ff``;
``--skip-one-process`` times the default workers alone, the bar's row; the one-process columns then
repeat them; ``--skip-given-line`` leaves out the plan given the line, whose column then repeats the
plan from nothing).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import time

from sfcore.planning import best_motion
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import FREE, which_motion_config


def _seconds(scenario: Scenario, name: str, repeats: int, after: str | None = None) -> tuple[float, float, object]:
    times, plan = [], None
    for _ in range(repeats):
        fresh = Scenario(scenario.config)  # nothing planned yet
        if after is not None:
            fresh.plan(after)  # untimed
        start = time.perf_counter()
        plan = fresh.plan(name)
        times.append(time.perf_counter() - start)
    return min(times), max(times), plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="*", default=[name for name, _ in SUITE_ARMS])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--controllers", nargs="*", default=["ff", "ct"], choices=["ff", "ct"])
    parser.add_argument("--free-start", action="store_true", help="the best motion with its start free")
    parser.add_argument("--speed", action="store_true", help="each motion at the speed the hit needs at the ball")
    parser.add_argument("--skip-one-process", action="store_true",
                        help="time only the default workers (the 60 s bar), not the one-process baseline")
    parser.add_argument("--skip-given-line", action="store_true",
                        help="do not time the plan given the line (its column then repeats the plan from nothing)")
    args = parser.parse_args()
    name = FREE if args.free_start else "best_motion"
    axes = dict(SUITE_ARMS)
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average; {os.cpu_count()} cores)")
    Scenario(which_motion_config("sr402dd", "xy", 100)).plan("best_line")  # warm-up: numba's kernels
    workers = best_motion.default_workers()
    print(f"{'arm':15}{'controller':>11}{'line [s]':>9}{'best, 1 process':>17}{f'best, {workers} workers':>18}"
          f"{'ratio':>7}{'same plan':>11}{'given the line':>16}{'r95 line/best':>15}{'status':>12}")
    print(f"{'':35}{'[s] (spread)':>17}{'[s] (spread)':>18}{'':18}{'[s]':>16}{'(predicted)':>15}")
    default = best_motion.default_workers
    for arm in args.arms:
        for label, controller in (("ff", None), ("ct 5 Hz", {"kind": "computed_torque", "frequency_hz": 5.0})):
            if label.split()[0] not in args.controllers:
                continue
            scenario = Scenario(which_motion_config(arm, axes.get(arm, "xyz"), 100, controller,
                                                    speed=args.speed, free_start=args.free_start))
            line, _, _ = _seconds(scenario, "best_line", args.repeats)
            best, worst, plan = _seconds(scenario, name, args.repeats)
            one, one_worst, single = best, worst, plan
            if not args.skip_one_process:
                best_motion.default_workers = lambda: 1  # type: ignore[assignment]  # the baseline: one process
                try:
                    one, one_worst, single = _seconds(scenario, name, args.repeats)
                finally:
                    best_motion.default_workers = default  # type: ignore[assignment]
            given, shared = best, plan
            if not args.skip_given_line:
                given, _, shared = _seconds(scenario, name, args.repeats, after="best_line")
            same = _digest(single) == _digest(plan) == _digest(shared)
            p = plan.params
            ratio = p["predicted_r95_line_m"] / p["predicted_r95_m"]
            print(f"{arm:15}{label:>11}{line:9.1f}{one:10.1f} ({one_worst - one:4.1f})"
                  f"{best:11.1f} ({worst - best:4.1f}){one / best:7.2f}{'yes' if same else 'NO':>11}"
                  f"{given:16.1f}{ratio:15.3g}{plan.status:>12}", flush=True)
    print(f"load after: {os.getloadavg()[0]:.2f}")


def _digest(plan: object) -> str:
    return hashlib.sha1(plan.q.tobytes() + plan.tau.tobytes()).hexdigest()  # type: ignore[attr-defined]


if __name__ == "__main__":
    main()
