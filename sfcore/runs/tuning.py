"""Gain tuning: search the potential-field gains for the highest *predicted* batting average.

Each candidate is planned, its error predicted (`sfcore.prediction`, no sampling) and its
predicted miss probability minimised, subject to a hit before the motion's time limit and to the
arm's torque limits. The winner is then confirmed by Monte Carlo beside the config's own gains.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution
from tqdm import tqdm

from ..batting import HitRate
from ..exceptions import InvalidInputError
from ..planning.potential_field import STATUS_OK
from ..prediction import predicted_miss_probability, propagate_covariance
from .config import ExperimentConfig
from .errors import ConfigError
from .planners import PotentialFieldMotion
from .scenario import Scenario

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

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: gains, predicted and confirmed batting averages, hit times [s]."""
        def side(gains: tuple[float, float, float], predicted: float, rate: HitRate,
                 hit: float | None) -> dict[str, Any]:
            return {"k_s": gains[0], "k_h": gains[1], "k_d": gains[2], "predicted_batting_average": predicted,
                    "confirmed": rate.to_dict(), "hit_time_s": hit}

        return {"motion": self.motion, "evaluations": self.evaluations,
                "config": side(self.baseline, self.predicted_baseline, self.confirmed_baseline, self.hit_time_baseline),
                "tuned": side(self.tuned, self.predicted_tuned, self.confirmed_tuned, self.hit_time_tuned)}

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


class _Candidate:
    """Plan and predict one candidate's gains: the objective of the search.

    Picklable, so that candidates can be evaluated in worker processes; each process builds its
    arm once, on its first call.
    """

    def __init__(self, cfg: ExperimentConfig, motion: str, method: str):
        self.cfg, self.motion, self.method = cfg, motion, method
        self._scenario: Scenario | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {"cfg": self.cfg, "motion": self.motion, "method": self.method, "_scenario": None}

    @property
    def scenario(self) -> Scenario:
        if self._scenario is None:
            self._scenario = Scenario(self.cfg, check=False)
        return self._scenario

    def evaluate(self, gains: tuple[float, float, float]) -> tuple[float, Any]:
        """Predicted miss probability (1 for a plan that fails or breaks a torque limit), plan."""
        scenario = self.scenario
        limits = scenario.arm.effort_limits
        limits = np.where(limits > 0, limits, np.inf)
        k_s, k_h, k_d = (float(x) for x in gains)
        motion = self.cfg.motion(self.motion, PotentialFieldMotion)
        plan = scenario.plan_motion(dataclasses.replace(motion, k_s=k_s, k_h=k_h, k_d=k_d))
        if plan.status != STATUS_OK or np.any(np.abs(plan.tau).max(axis=0) > limits):
            return 1.0, plan
        prediction = propagate_covariance(scenario.arm, plan, scenario.noise_variance,
                                          period=self.cfg.noise.period, method=self.method,
                                          controller=scenario.controller)
        return predicted_miss_probability(plan, prediction, scenario.target, self.cfg.task.hit_radius), plan

    def __call__(self, x: np.ndarray) -> float:
        miss, _ = self.evaluate((float(x[0]), float(x[1]), float(x[2])))
        return float(np.log10(max(miss, 1e-300)))  # log scale: ranks gains that all nearly hit


def tune_gains(cfg: ExperimentConfig, motion: str | None = None, bounds: Any = DEFAULT_BOUNDS,
               method: str = "unscented", generations: int = 8, population: int = 6, seed: int = 0,
               trials: int | None = None, workers: int | None = None,
               progress: bool | None = None) -> TuningResult:
    """Search ``(k_s, k_h, k_d)`` (before the hit) for the lowest predicted miss probability.

    Constraints: the plan must end with status ``"ok"`` (hit, then stop, within the time limit)
    and its peak torque must stay within the URDF effort limits; a candidate that breaks one is
    scored as a certain miss. The search is scipy's differential evolution, seeded, over
    ``bounds``, with the population of each generation evaluated together (``updating=
    "deferred"``), in ``workers`` processes: the answer does not depend on ``workers``. The
    after-hit gains stay the config's.

    Args:
        cfg: The experiment config.
        motion: Which potential-field motion to tune; default: the first.
        bounds: ``((lo, hi),) * 3`` for ``k_s, k_h, k_d``.
        method: Prediction method, ``"unscented"`` or ``"linear"`` (``"linear"`` only, under a
            ``[controller]``: the prediction then includes the feedback).
        generations: Differential-evolution generations.
        population: Population size multiplier (scipy's ``popsize``).
        seed: Seed of the search.
        trials: Monte Carlo trials of the confirmation; default the config's.
        workers: Processes that evaluate candidates; default: one per core.
        progress: Show a progress bar (candidates evaluated); None shows one on a terminal.
    """
    fields = [m for m in cfg.motions if isinstance(m, PotentialFieldMotion) and (motion is None or m.name == motion)]
    if not fields:
        raise ConfigError(f"{cfg.where}: no potential_field motion named {motion!r} to tune")
    if not isinstance(generations, int) or isinstance(generations, bool) or generations < 1:
        raise InvalidInputError(f"generations should be a positive integer, got {generations!r}")
    if not isinstance(population, int) or isinstance(population, bool) or population < 1:
        raise InvalidInputError(f"population should be a positive integer, got {population!r}")
    target_motion = fields[0]
    if method == "unscented" and cfg.controller.kind != "feedforward":
        raise ConfigError(f"{cfg.where}: controller.kind = {cfg.controller.kind!r}: the unscented prediction is "
                          f"feed-forward only; tune with method='linear' (--method linear)")
    objective = _Candidate(cfg, target_motion.name, method)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidInputError(f"workers should be a positive integer, got {workers!r}")
    size = 2 ** int(np.ceil(np.log2(population * len(bounds))))  # Sobol sampling rounds up to 2^k
    bar = tqdm(total=(generations + 1) * size, unit="candidate", desc=f"tuning '{target_motion.name}'",
               disable=(not progress) if progress is not None else None, leave=False)

    def advanced(intermediate_result: Any) -> None:  # scipy passes the result so far by this name
        bar.update(int(intermediate_result.nfev) - bar.n)

    pool = multiprocessing.get_context("fork").Pool(workers) if workers > 1 else None
    try:
        search = differential_evolution(objective, bounds=list(bounds), maxiter=generations, popsize=population,
                                        seed=seed, polish=False, tol=0.0, init="sobol", updating="deferred",
                                        workers=pool.map if pool is not None else 1, callback=advanced)
    finally:
        bar.close()
        if pool is not None:
            pool.terminate()
    tuned = (float(search.x[0]), float(search.x[1]), float(search.x[2]))
    baseline = (target_motion.k_s, target_motion.k_h, target_motion.k_d)
    scenario = objective.scenario
    results = {}
    for name, gains in (("tuned", tuned), ("baseline", baseline)):
        miss, plan = objective.evaluate(gains)
        rollouts = scenario.monte_carlo(plan, trials=trials)
        results[name] = (1.0 - miss, rollouts.hit_rate(scenario.target, cfg.task.hit_radius), plan.hit_time)
    return TuningResult(target_motion.name, tuned, baseline, results["tuned"][0], results["baseline"][0],
                        results["tuned"][1], results["baseline"][1], results["tuned"][2], results["baseline"][2],
                        int(search.nfev))
