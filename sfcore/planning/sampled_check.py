"""The best motion's sampled final check (`sfcore.planning.best_motion`): the prediction ranks the
decisions inside the optimiser, Monte Carlo trials choose among the few it ends with.

Why: the optimiser goes where its objective, the linear prediction of the pass
(`sfcore.passing`), is most optimistic, and where that prediction is wrong it is wrong in the
optimiser's favour. Session 20 measured it on TALOS's left arm, feed-forward with its start free:
the plan was predicted at an r95 of 2.42 mm and sampled at 59.8 mm in 10^4 trials (its open loop
drifts nonlinearly over 1.5 s), where the plan from the task's start, one of its starts, sampled
43.6 mm; under computed torque the SO-101's descent ended at 0.54 mm predicted and 4.33 mm
sampled, where a decision on its way down sampled 1.21 mm (session 21). So the candidates (the
best-timed line, the descent's end, the milestones on its way down, each start of the search and
where its scouting run got to) are each played under the plan's own controller and noise for
`CHECK_TRIALS` trials, and the least sampled r95 wins; a tie within rounding goes to the earlier
candidate, the line first (`sfcore.ties`). Every candidate is played with the same trials (common
random numbers), so two candidates are told apart by their motions, not by their draws; the seed
is the planner's own, apart from the trials of the run that judges the plan.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..batting import HitRadius
from ..exceptions import DivergenceWarning
from ..noise import GaussianNoise, NoiseModel
from ..simulation import monte_carlo
from ..ties import less
from .motion_objective import MotionProblem, onto_ball

#: Trials per candidate: r95 is then their 950th closest approach, within about 10 % (its 95 %
#: interval); a few tenths of a second per candidate on the suite's arms.
CHECK_TRIALS = 1000


@dataclass(frozen=True)
class Candidate:
    """One decision the check plays: where it came from, its decision vector, its predicted r95 [m]."""

    origin: str
    decision: np.ndarray
    predicted_r95: float


def feasible_on_grid(problem: MotionProblem, x: np.ndarray, window: tuple[float, float]) -> np.ndarray | None:
    """``x`` with its hit time rounded to a control sample within ``window`` and its hit posture
    onto the ball, if it then holds every limit (a margin of rounding, 1e-9) and passes within
    1 um of the ball with a finite prediction; else None.
    """
    x = x.copy()
    x[0] = float(np.clip(round(x[0] / problem.dt) * problem.dt, *window))
    x = onto_ball(problem, x, problem.target)
    out = problem.evaluate(x)
    if out["margins"].min() < -1e-9 or np.abs(out["at_ball"]).max() > 1e-6 or not np.isfinite(out["r95"]):
        return None
    return x


def check_candidates(problem: MotionProblem, x_line: np.ndarray, r_line: float, line_ok: bool,
                     starts: list[tuple[str, np.ndarray]], scouted: list[np.ndarray | None],
                     window: tuple[float, float]) -> list[Candidate]:
    """What the sampled check plays, in the order a tie is decided: the line (if within the
    limits), the descent's end, the milestones on the way down (`MotionProblem.milestones`), then
    each start and where its scouting got to, each on a control sample and within the limits
    (`feasible_on_grid`; the line's own start is the line).
    """
    found = [Candidate("best-timed line", x_line, r_line)] if line_ok else []
    if problem.best is not None:
        end = feasible_on_grid(problem, problem.best[0], window)
        if end is not None:
            found.append(Candidate("descent", end, problem.evaluate(end)["r95"]))
    found.extend(Candidate("on the way down", y, problem.evaluate(y)["r95"]) for y in
                 (feasible_on_grid(problem, x, window) for x, _ in problem.milestones) if y is not None)
    for index, ((origin, x0), x_scout) in enumerate(zip(starts, scouted)):
        for name, x in ((origin, None if index == 0 else x0), (f"scouted from the {origin}", x_scout)):
            y = None if x is None else feasible_on_grid(problem, x, window)
            if y is not None:
                found.append(Candidate(name, y, problem.evaluate(y)["r95"]))
    return found


def check_noise(problem: MotionProblem, seed: int) -> NoiseModel:
    """The noise the candidates are played under: the plan's model (signal-dependent) or its
    constant variance, with the check's own ``seed``.
    """
    if problem.noise is not None:
        return problem.noise.replaced(seed=seed)
    return GaussianNoise(problem.variance, seed)


def sampled_r95(problem: MotionProblem, x: np.ndarray, trials: int, seed: int) -> float:
    """The r95 [m] of ``trials`` Monte Carlo trials of decision ``x``'s motion (closest approach),
    under the problem's controller and noise; a trial that diverged counts as a miss (inf: the r95
    of a motion whose trials diverge by more than 5 % is inf).
    """
    motion = problem.trajectory(x)
    with warnings.catch_warnings():  # a diverged trial is a miss here, not a warning about the run
        warnings.simplefilter("ignore", DivergenceWarning)
        rollouts = monte_carlo(problem.arm, motion, trials=trials, noise=check_noise(problem, seed),
                               period=problem.period, controller=problem.controller, keep="statistics",
                               target=problem.target, progress=False)
    miss = rollouts.miss_distance(problem.target)
    if rollouts.diverged is not None:
        miss = np.where(rollouts.diverged >= 0, np.inf, miss)
    return HitRadius.from_misses(miss).radius


def least_sampled(problem: MotionProblem, candidates: list[Candidate], trials: int,
                  seed: int) -> tuple[Candidate, list[dict[str, float | str]]]:
    """The candidate with the least sampled r95 (a tie: the earlier), and the record of every
    candidate played (origin, predicted and sampled r95 [m]); duplicates are played once.
    """
    played: dict[bytes, float] = {}
    record: list[dict[str, float | str]] = []
    best: tuple[Candidate, float] | None = None
    for candidate in candidates:
        key = candidate.decision.tobytes()
        if key in played:
            continue
        played[key] = r95 = sampled_r95(problem, candidate.decision, trials, seed)
        record.append({"origin": candidate.origin, "predicted_r95_m": candidate.predicted_r95, "sampled_r95_m": r95})
        if best is None or less((r95,), (best[1],)):
            best = (candidate, r95)
    assert best is not None, "the check needs a candidate"
    return best[0], record
