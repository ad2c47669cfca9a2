"""Whether a comparison of two finished runs depends on the integrator: each motion of a
which-motion study's arm (``--study``) and of a planner's run beside it (``--other``, e.g.
own_best_time.py's ``--out``) planned again from its folder's config and played for the run's
trials under the semi-implicit Euler step (the runs' own), with ``--substeps`` Euler steps a
period, and with RK4; for each, the trials that diverge (and how many before the motion's hit),
the r95 [mm] with its interval, and the r95 with the trials that diverged before the hit counted
as misses (the best motion's sampled check counts every diverged trial so)::

    python benchmarks/integrator_check.py --study DIR/talos_left_arm --other DIR2/talos_left_arm \\
        --motions best_motion potential_field

The plans are the runs' own (the same config, the same bits); only the playback changes. The
best motion is retraced exactly by the Euler step (its rates are the step's), not by RK4, so its
RK4 row carries a small offset of its own.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

import sfcore
from sfcore.batting import HitRadius
from sfcore.runs.config import from_dict
from sfcore.runs.scenario import Scenario


def _text(miss: np.ndarray) -> str:
    radius = HitRadius.from_misses(miss, 0.95)
    return f"{1e3 * radius.radius:.3g} ({1e3 * radius.low:.3g}-{1e3 * radius.high:.3g})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", required=True, help="an arm's folder of a which-motion study")
    parser.add_argument("--other", help="an arm's folder of another planner's run beside it")
    parser.add_argument("--motions", nargs="+", default=["best_motion"])
    parser.add_argument("--substeps", type=int, default=4)
    args = parser.parse_args()
    folders = [Path(args.study)] + ([Path(args.other)] if args.other else [])
    scenarios = [Scenario(from_dict(json.loads((f / "config.json").read_text()))) for f in folders]
    print(f"{'motion':18}{'playback':>11}{'diverged':>10}{'before hit':>12}{'r95 [mm] (95 % CI)':>24}"
          f"{'those as misses':>24}")
    for name in args.motions:
        scenario = next((s for s in scenarios if name in [m.name for m in s.config.motions]), None)
        if scenario is None:
            raise SystemExit(f"no motion {name!r} in {', '.join(map(str, folders))}")
        plan = scenario.plan(name)
        for label, substeps, integrator in (("euler", 1, "euler"), (f"euler x{args.substeps}", args.substeps,
                                                                     "euler"), ("rk4", 1, "rk4")):
            with warnings.catch_warnings():  # counted below instead
                warnings.simplefilter("ignore", sfcore.DivergenceWarning)
                runs = sfcore.monte_carlo(scenario.arm, plan, None, scenario.config.simulation.trials,
                                          noise=scenario.noise_model(), period=scenario.config.noise.period,
                                          controller=scenario.controller, substeps=substeps, integrator=integrator,
                                          progress=False, keep="statistics", target=scenario.target)
            diverged = np.zeros(runs.trials, dtype=int) - 1 if runs.diverged is None else runs.diverged
            early = (diverged >= 0) & (diverged * plan.dt < (plan.hit_time or plan.duration))
            print(f"{name:18}{label:>11}{int(np.sum(diverged >= 0)):10d}{int(np.sum(early)):12d}"
                  f"{_text(runs.miss):>24}{_text(np.where(early, np.inf, runs.miss)):>24}", flush=True)


if __name__ == "__main__":
    main()
