"""The noise's standard normals, one thread: nanoseconds per draw of numpy's
``default_rng(key).standard_normal((64, periods, n))`` and of the compiled draw of the same
stream (`sfcore.draws.block_draws`), interleaved in one process, for the blocks of the 0.399 s
line (399 periods) on the SR-402DD, the UR5 and the Panda: best and median of ``--repeats``,
their ratio, and whether every number is the same::

    python benchmarks/bench_draws.py [--blocks 20] [--repeats 7]

Check the load (``uptime``) first; the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from sfcore.draws import BLOCK, block_draws


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=20, help="noise blocks (64 trials each) per timing")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    periods = 399
    print(f"load average {os.getloadavg()[0]:.2f} at start; one thread; {args.blocks} blocks of {BLOCK} trials x "
          f"{periods} periods per timing\n")
    print(f"{'arm':8} {'joints':>6} {'numpy ns/draw':>13} {'median':>7} {'compiled':>8} {'median':>7} "
          f"{'x faster':>8} {'same bits':>9}")
    block_draws([0, 0], 2, 2)  # compile (or load the cache) before timing
    for name, n in (("sr402dd", 2), ("ur5", 6), ("panda", 7)):
        draws = args.blocks * BLOCK * periods * n
        draw = {
            "numpy": lambda b: np.random.default_rng([0, b]).standard_normal((BLOCK, periods, n)),
            "compiled": lambda b: block_draws([0, b], periods, n),
        }
        times: dict = {kind: [] for kind in draw}
        for _ in range(args.repeats):
            for kind, fn in draw.items():  # interleaved: a change in the load hits both
                start = time.perf_counter()
                for block in range(args.blocks):
                    fn(block)
                times[kind].append((time.perf_counter() - start) / draws * 1e9)
        same = all(np.array_equal(draw["numpy"](b), draw["compiled"](b)) for b in range(args.blocks))
        best = {kind: min(t) for kind, t in times.items()}
        print(f"{name:8} {n:6d} {best['numpy']:13.2f} {statistics.median(times['numpy']):7.2f} "
              f"{best['compiled']:8.2f} {statistics.median(times['compiled']):7.2f} "
              f"{best['numpy'] / best['compiled']:8.2f} {'yes' if same else 'NO':>9}")


if __name__ == "__main__":
    main()
