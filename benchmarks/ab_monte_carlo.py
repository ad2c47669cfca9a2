"""A/B of the Monte Carlo between two checkouts: the UR5 and Panda line of bench_monte_carlo.py,
1000 and 10000 trials (``--trials``), best and median of ``--repeats``, for the sfcore found
first on ``sys.path``.

Run it once per checkout, interleaved, in the same minutes::

    git worktree add /tmp/before <commit>
    PYTHONPATH=/tmp/before python benchmarks/ab_monte_carlo.py   # the old code
    python benchmarks/ab_monte_carlo.py                          # this checkout
    python benchmarks/ab_monte_carlo.py --trials 100 200 --repeats 15
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import sfcore

sys.path.insert(0, str(Path(__file__).parent))
from bench_monte_carlo import line  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    where = Path(sfcore.__file__).parent.parent
    for name in ("ur5", "panda"):
        arm = sfcore.Arm.from_example(name)
        trajectory = line(arm)
        steps = trajectory.n_samples - 1
        for trials in args.trials:
            sfcore.monte_carlo(arm, trajectory, 1.0, 100, seed=0, progress=False)  # compiled and warm
            times = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                sfcore.monte_carlo(arm, trajectory, 1.0, trials, seed=0, progress=False)
                times.append(time.perf_counter() - start)
            print(f"{where}  {name:6} {trials:6d}  best {trials * steps / min(times):.3e}  "
                  f"median {trials * steps / np.median(times):.3e} trial-steps/s", flush=True)


if __name__ == "__main__":
    main()
