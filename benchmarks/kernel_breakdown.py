"""Where a trial-step's time goes beyond the ABA (issue 33's bar of 90 % of the bare kernel's
ceiling): one 64-trial block of bench_monte_carlo's 0.399 s line on the SR-402DD, the UR5 and the
Panda, on the calling thread, best of 15 each: the bare lane ABA over the horizon (the ceiling's
work, `bench_monte_carlo._bare_block`), the horizon kernel with its noise given
(`sfcore.stepping.horizon_rows`: the ABA, the Euler step, the joints' sines and cosines, the end
point, the divergence check, the next torque), and the block's draws, compiled (`sfcore.draws`) and
numpy's; the ceiling's share of the kernel and its draws::

    python benchmarks/kernel_breakdown.py

Check the load (``uptime``) first; the machine is shared.
"""

import os
import statistics
import time

import numpy as np
from bench_monte_carlo import _bare_block

import sfcore
from sfcore.draws import block_draws
from sfcore.stepping import horizon_rows


def best(fn, reps=15):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), statistics.median(ts)


def _line(arm: sfcore.Arm, name: str) -> sfcore.Trajectory:
    """bench_monte_carlo's 0.399 s line."""
    if name == "sr402dd":
        return sfcore.plan_straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.399)
    p0 = arm.position(arm.q_home)
    return sfcore.plan_straight_line(arm, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399)


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} at start; the calling thread; best of 15; ns per trial-step\n")
    print(f"{'arm':8} {'bare ABA':>8} {'kernel':>7} {'draws':>6} {'numpy draws':>11} {'of ceil.':>8} "
          f"{'with numpy':>10}")
    for name in ("sr402dd", "ur5", "panda"):
        arm = sfcore.Arm.sr402dd() if name == "sr402dd" else sfcore.Arm.from_example(name)
        line = _line(arm, name)
        trials, n, steps = 64, arm.n, line.n_samples - 1
        rng = np.random.default_rng(0)
        q = line.q[0] + 0.01 * rng.standard_normal((trials, n))
        v, tau, out = rng.standard_normal((trials, n)), rng.standard_normal((trials, n)), np.empty((trials, n))
        bare = best(lambda: _bare_block(0, trials, q, v, tau, out, steps, arm.dynamics.arrays))
        draws = block_draws([0, 0], steps + 1, n)
        p_out, flags = np.empty((trials, line.n_samples, arm.m)), np.full(trials, -1, dtype=np.int64)
        rest = (1, line.tau, line.dt, 1, arm.dynamics.arrays, arm.chain.arrays,
                np.array(arm.axes_index, dtype=np.int64))
        kernel = best(lambda: horizon_rows(0, trials, line.q[0].copy(), line.v[0].copy(), draws, np.ones(n), *rest,
                                           p_out, flags))
        compiled = best(lambda: block_draws([0, 1], steps + 1, n))
        numpy = best(lambda: np.random.default_rng([0, 1]).standard_normal((64, steps + 1, n)))
        per = trials * steps / 1e9
        print(f"{name:8} {bare[0] / per:8.1f} {kernel[0] / per:7.1f} {compiled[0] / per:6.1f} {numpy[0] / per:11.1f} "
              f"{bare[0] / (kernel[0] + compiled[0]):8.0%} {bare[0] / (kernel[0] + numpy[0]):10.0%}")
    print("\nbare ABA: the ceiling's work; kernel: the horizon kernel with its noise given; draws: the block's,"
          " compiled (sfcore.draws) and numpy's; of ceil.: the bare ABA over the kernel and its draws;"
          " with numpy: the same with numpy's draws")


if __name__ == "__main__":
    main()
