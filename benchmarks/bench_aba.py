"""The bare compiled ABA, one thread: nanoseconds per state (row) of `sfcore.aba._aba_rows` on
the SR-402DD, the UR5 and the Panda, best and median of ``--repeats``, and its largest deviation
from Pinocchio's ``aba`` on the first 200 rows; for the sfcore found first on ``sys.path``, so
that two checkouts compare in the same minutes::

    git worktree add /tmp/before <commit>
    PYTHONPATH=/tmp/before python benchmarks/bench_aba.py   # the old code
    python benchmarks/bench_aba.py                          # this checkout
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import sfcore
from sfcore.aba import _aba_rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=20000, help="states per call")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    where = Path(sfcore.__file__).parent.parent
    for name in ("sr402dd", "ur5", "panda"):
        arm = sfcore.Arm.sr402dd() if name == "sr402dd" else sfcore.Arm.from_example(name)
        rng = np.random.default_rng(0)
        q, v, tau = (np.ascontiguousarray(rng.normal(size=(args.rows, arm.n))) for _ in range(3))
        out = np.empty_like(q)
        constants = arm.dynamics.arrays
        _aba_rows(q, v, tau, out, 0, 10, *constants)  # compiled and warm
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            _aba_rows(q, v, tau, out, 0, args.rows, *constants)
            times.append(time.perf_counter() - start)
        reference = np.array([pin.aba(arm.model, arm.data, q[k], v[k], tau[k]) for k in range(200)])
        print(f"{where}  {name:8} best {min(times) / args.rows * 1e9:6.0f} ns/row  "
              f"median {np.median(times) / args.rows * 1e9:6.0f}  "
              f"against Pinocchio {np.abs(out[:200] - reference).max():.1e}", flush=True)


if __name__ == "__main__":
    main()
