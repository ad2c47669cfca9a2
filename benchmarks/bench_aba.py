"""The bare compiled ABA, one thread: nanoseconds per state (row) of the scalar kernel
(`sfcore.aba._aba_rows`, one trial at a time) and the lane kernel the Monte Carlo runs
(`sfcore.aba_lanes.aba_lane_rows`, eight at a time), interleaved in one process, on the
SR-402DD, the UR5 and the Panda: best and median of ``--repeats``, the ratio of the bests, the
lane kernel's GFLOP/s (669 flops per joint and row, `bench_monte_carlo.FLOPS_PER_JOINT` less the
Euler step's 27), and each kernel's largest deviation from Pinocchio's ``aba`` on 200 rows::

    python benchmarks/bench_aba.py [--rows 20000] [--repeats 7]

Check the load (``uptime``) first; the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pinocchio as pin

import sfcore
from sfcore.aba import _aba_rows
from sfcore.aba_lanes import aba_lane_rows

#: Flops per joint and row of the ABA alone (bench_monte_carlo's 669 less the Euler step's 27).
ABA_FLOPS_PER_JOINT = 642


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=20000, help="states per call")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} at start; one thread; {args.rows} rows per call\n")
    print(f"{'arm':8} {'scalar ns/row':>13} {'median':>7} {'lanes ns/row':>12} {'median':>7} {'x faster':>8} "
          f"{'GFLOP/s':>7} {'scalar vs pin':>13} {'lanes vs pin':>12}")
    for name in ("sr402dd", "ur5", "panda"):
        arm = sfcore.Arm.sr402dd() if name == "sr402dd" else sfcore.Arm.from_example(name)
        rng = np.random.default_rng(0)
        q, v, tau = (np.ascontiguousarray(rng.normal(size=(args.rows, arm.n))) for _ in range(3))
        constants = arm.dynamics.arrays
        outs = {kernel: np.empty_like(q) for kernel in (_aba_rows, aba_lane_rows)}
        times: dict = {kernel: [] for kernel in outs}
        for _ in range(args.repeats):
            for kernel, out in outs.items():  # interleaved: a change in the load hits both
                kernel(q, v, tau, out, 0, 10, *constants)  # warm
                start = time.perf_counter()
                kernel(q, v, tau, out, 0, args.rows, *constants)
                times[kernel].append(time.perf_counter() - start)
        reference = np.array([pin.aba(arm.model, arm.data, q[k], v[k], tau[k]) for k in range(200)])
        per_row = {kernel: (min(t) / args.rows * 1e9, np.median(t) / args.rows * 1e9) for kernel, t in times.items()}
        scalar, lanes = per_row[_aba_rows], per_row[aba_lane_rows]
        gflops = ABA_FLOPS_PER_JOINT * arm.n / lanes[0]
        print(f"{name:8} {scalar[0]:13.0f} {scalar[1]:7.0f} {lanes[0]:12.0f} {lanes[1]:7.0f} "
              f"{scalar[0] / lanes[0]:8.2f} {gflops:7.2f} "
              f"{np.abs(outs[_aba_rows][:200] - reference).max():13.1e} "
              f"{np.abs(outs[aba_lane_rows][:200] - reference).max():12.1e}", flush=True)


if __name__ == "__main__":
    main()
