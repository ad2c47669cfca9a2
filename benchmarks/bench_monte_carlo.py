"""Monte Carlo throughput: sfcore.monte_carlo against its ceiling and against a hand-written loop.

For each arm (SR-402DD and UR5), 1000 trials x 400 steps with the end point recorded every step:

- sfcore:   ``sfcore.monte_carlo`` (noise generation, integration, end points, all included);
- ceiling:  400 bare calls of ``pinocchio.abaInParallel`` over the same batch, nothing else;
- loop:     what a user would write by hand, ``pin.aba`` + ``pin.forwardKinematics`` per trial
            per step in Python (run on fewer trials and reported as a rate).

Throughput is in trial-steps per second; peak memory is traced by tracemalloc during the sfcore
run. Run: ``make bench`` or ``python benchmarks/bench_monte_carlo.py [--trials N]``.
"""

from __future__ import annotations

import argparse
import os
import tracemalloc

import numpy as np
import pinocchio as pin
from _timing import best_of

import sfcore


def cases():
    arm = sfcore.Arm.sr402dd()
    yield "SR-402DD", arm, sfcore.straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.399)
    ur5 = sfcore.Arm.from_example("ur5")
    p0 = ur5.position(ur5.q_home)
    yield "UR5", ur5, sfcore.straight_line(ur5, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--loop-trials", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    threads = os.cpu_count() or 1
    print(f"{args.trials} trials, threads = {threads}, best of {args.repeats}\n")
    header = (f"{'arm':9} {'steps':>5} {'sfcore [trial-steps/s]':>23} {'ceiling':>12} "
              f"{'of ceiling':>10} {'plain loop':>12} {'x loop':>7} {'peak MB':>8} {'MB/1000':>8}")
    print(header)
    for name, arm, traj in cases():
        steps = traj.n_samples - 1
        work = args.trials * steps

        def run_sfcore():
            sfcore.monte_carlo(arm, traj, 9.0, args.trials, seed=0, progress=False)

        t_sfcore = best_of(args.repeats, run_sfcore)

        rng = np.random.default_rng(0)
        q = np.asfortranarray(arm.pin_q(traj.q[0] + 0.01 * rng.standard_normal((args.trials, arm.n))).T)
        v = np.asfortranarray(rng.standard_normal((arm.n, args.trials)))
        tau = np.asfortranarray(rng.standard_normal((arm.n, args.trials)))
        out = np.empty((arm.n, args.trials), order="F")
        pool = pin.ModelPool(arm.model, threads)

        def run_ceiling():
            for _ in range(steps):
                pin.abaInParallel(threads, pool, q, v, tau, out)

        t_ceiling = best_of(args.repeats, run_ceiling)

        model, data = arm.model, arm.model.createData()
        noise = np.random.default_rng(1).standard_normal((args.loop_trials, steps, arm.n)) * 3.0

        def run_loop():
            for trial in range(args.loop_trials):
                qk, vk = traj.q[0].copy(), traj.v[0].copy()
                ends = np.empty((steps + 1, 3))
                for k in range(steps):
                    acc = pin.aba(model, data, arm.pin_q(qk), vk, traj.tau[k] + noise[trial, k])
                    vk = vk + traj.dt * acc
                    qk = qk + traj.dt * vk
                    pin.forwardKinematics(model, data, arm.pin_q(qk))
                    ends[k + 1] = pin.updateFramePlacement(model, data, arm.tip_id).translation

        t_loop = best_of(1, run_loop) * args.trials / args.loop_trials

        tracemalloc.start()
        run_sfcore()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()

        rate, ceiling, loop = work / t_sfcore, work / t_ceiling, work / t_loop
        print(f"{name:9} {steps:5d} {rate:23.3e} {ceiling:12.3e} {rate / ceiling:10.0%} {loop:12.3e} "
              f"{rate / loop:7.1f} {peak / 2**20:8.1f} {peak / 2**20 * 1000 / args.trials:8.1f}")


if __name__ == "__main__":
    main()
