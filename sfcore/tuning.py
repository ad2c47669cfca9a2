"""Gain tuning: search the potential-field gains for the highest *predicted* batting average.

Each candidate is planned, its error predicted (:mod:`sfcore.prediction`, no sampling) and its
predicted miss probability minimised, subject to a hit before the motion's time limit and to the
arm's torque limits. The winner is then confirmed by Monte Carlo beside the config's own gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from .batch import build_arm, plan_motion, task_points
from .config import ConfigError, ExperimentConfig
from .planning.potential_field import STATUS_STOPPED
from .prediction import predicted_miss_probability, propagate_covariance
from .simulation import HitRate, monte_carlo

#: Search box of (k_s [N/m], k_h [N], k_d [N s/m]).
DEFAULT_BOUNDS = ((0.0, 100.0), (10.0, 200.0), (5.0, 80.0))


@dataclass(frozen=True)
class TuningResult:
    """Tuned gains against the config's, each confirmed by Monte Carlo.

    Attributes:
        motion: The tuned motion's name.
        tuned: ``(k_s, k_h, k_d)`` found.
        baseline: The config's ``(k_s, k_h, k_d)``.
        predicted_tuned / predicted_baseline: Predicted batting averages.
        confirmed_tuned / confirmed_baseline: Monte Carlo batting averages.
        hit_time_tuned / hit_time_baseline: Nominal hit times [s].
        evaluations: Number of candidates planned and predicted.
    """

    motion: str
    tuned: tuple[float, float, float]
    baseline: tuple[float, float, float]
    predicted_tuned: float
    predicted_baseline: float
    confirmed_tuned: HitRate
    confirmed_baseline: HitRate
    hit_time_tuned: float | None
    hit_time_baseline: float | None
    evaluations: int

    def format(self) -> str:
        """A side-by-side table."""
        def row(name: str, gains: tuple[float, float, float], predicted: float, rate: HitRate,
                hit: float | None) -> str:
            g = ", ".join(f"{x:7.2f}" for x in gains)
            return f"{name:10} ({g})  {100 * predicted:9.2f} %  {hit if hit is None else round(hit, 3)!s:>8}  {rate}"

        return "\n".join([
            f"motion '{self.motion}': {self.evaluations} candidates planned and predicted",
            f"{'':10} {'(k_s, k_h, k_d)':>27}  {'predicted':>11}  {'t_h [s]':>8}  Monte Carlo",
            row("config", self.baseline, self.predicted_baseline, self.confirmed_baseline, self.hit_time_baseline),
            row("tuned", self.tuned, self.predicted_tuned, self.confirmed_tuned, self.hit_time_tuned),
        ])


def tune_gains(cfg: ExperimentConfig, motion: str | None = None, bounds: Any = DEFAULT_BOUNDS,
               method: str = "unscented", generations: int = 8, population: int = 6, seed: int = 0,
               trials: int | None = None) -> TuningResult:
    """Search ``(k_s, k_h, k_d)`` (before the hit) for the lowest predicted miss probability.

    Constraints: the plan must end with status ``"ok"`` (hit, then stop, within the time limit)
    and its peak torque must stay within the URDF effort limits; a candidate that breaks one is
    scored as a certain miss. The search is scipy's differential evolution, seeded, over
    ``bounds``; the after-hit gains stay the config's.

    Args:
        cfg: The experiment config.
        motion: Which potential-field motion to tune; default: the first.
        bounds: ``((lo, hi),) * 3`` for ``k_s, k_h, k_d``.
        method: Prediction method, ``"unscented"`` or ``"linear"``.
        generations: Differential-evolution generations.
        population: Population size multiplier (scipy's ``popsize``).
        seed: Seed of the search.
        trials: Monte Carlo trials of the confirmation; default the config's.
    """
    fields = [m for m in cfg.motions if m.kind == "potential_field" and (motion is None or m.name == motion)]
    if not fields:
        raise ConfigError(f"{cfg.path}: no potential_field motion named {motion!r} to tune")
    target_motion = fields[0]
    arm = build_arm(cfg)
    limits = arm.effort_limits
    limits = np.where(limits > 0, limits, np.inf)
    variance = np.asarray(cfg.noise.variance)
    count = {"n": 0}

    def configured(gains: tuple[float, float, float]) -> ExperimentConfig:
        k_s, k_h, k_d = (float(x) for x in gains)
        prefix = f"motions.{target_motion.name}"
        return cfg.with_overrides({f"{prefix}.k_s": k_s, f"{prefix}.k_h": k_h, f"{prefix}.k_d": k_d})

    def evaluate(gains: tuple[float, float, float]) -> tuple[float, Any]:
        count["n"] += 1
        candidate = configured(gains)
        plan = plan_motion(candidate, target_motion.name, arm)
        if plan.status != STATUS_STOPPED or np.any(np.abs(plan.tau).max(axis=0) > limits):
            return 1.0, plan
        _, _, target = task_points(candidate, arm)
        prediction = propagate_covariance(arm, plan, variance, period=cfg.noise.period, method=method)
        return predicted_miss_probability(plan, prediction, target, cfg.task.hit_radius), plan

    def objective(x: np.ndarray) -> float:
        miss, _ = evaluate((float(x[0]), float(x[1]), float(x[2])))
        return float(np.log10(max(miss, 1e-300)))  # log scale: ranks gains that all nearly hit

    search = differential_evolution(objective, bounds=list(bounds), maxiter=generations, popsize=population,
                                    seed=seed, polish=False, tol=0.0, init="sobol")
    tuned = (float(search.x[0]), float(search.x[1]), float(search.x[2]))
    baseline = (target_motion.k_s, target_motion.k_h, target_motion.k_d)
    results = {}
    for name, gains in (("tuned", tuned), ("baseline", baseline)):
        miss, plan = evaluate(gains)
        candidate = configured(gains)
        _, _, target = task_points(candidate, arm)
        rollouts = monte_carlo(arm, plan, variance, trials or cfg.simulation.trials, seed=cfg.noise.seed,
                               period=cfg.noise.period, integrator=cfg.simulation.integrator, progress=False)
        results[name] = (1.0 - miss, rollouts.hit_rate(target, cfg.task.hit_radius), plan.hit_time)
    return TuningResult(target_motion.name, tuned, baseline, results["tuned"][0], results["baseline"][0],
                        results["tuned"][1], results["baseline"][1], results["tuned"][2], results["baseline"][2],
                        count["n"])
