"""The hit that is most likely to hit: beyond the paper.

The aligned hit (`sfcore.planning.aligned`) puts the predicted error's principal axis along the
path at the ball. That is the right aim when the cloud is a cigar, not when it is flat (its
second axis then lies across the path) or bent (the linear prediction misjudges it), and on
such arms it can hit less often than a straight line (docs/suite.md). This planner
aims at the batting average itself: among the motions of the aligned hit's family (rest at the
start, ``speed * d`` at the ball at ``hit_time``, brake after it), it searches the arrival
direction ``d`` and the speed for the largest hit probability, starting from the aligned hit.

The hit probability is sampled, not predicted: ``trials`` Monte Carlo trials of the planner's
own seed (the same trials for every candidate, so the search sees a smooth landscape), each
counted by a smooth step of the miss distance, ``1 / (1 + exp((miss - r) / (0.1 r)))``, so
that a candidate that brings misses closer scores better before they cross the radius. Plans
beyond the URDF torque limits are penalised in the search; the result carries the status
``"torque_limit"`` if the best one still needs more. The speed at the ball stays between the
mean speed of the approach and ``max_speed_ratio`` times it: a hit, not a stop at the ball.

`plan_optimised_windup` does the same for the wind-up swing (`sfcore.planning.windup`), whose
direction is already the error's all the way: it chooses the speed at the ball.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from ..arguments import as_vector, bounded_duration, keyword_only_since, per_joint, positive_int, real_number
from ..control import Controller
from ..exceptions import InvalidInputError, SfcoreError, UnreachableError
from ..limits import torque_over_limit
from ..model import Arm
from ..simulation import monte_carlo
from ..ties import first_least, less
from ..trajectory import Trajectory
from .aligned import arrival, noise_model, plan_aligned
from .windup import plan_windup

#: Width of the smooth hit count, as a fraction of the hit radius.
SMOOTHING = 0.1


def smooth_hit_rate(misses: np.ndarray, radius: float) -> float:
    """The mean of a smooth step that is 1 well inside ``radius`` and 0 well outside it."""
    return float(np.mean(1.0 / (1.0 + np.exp(np.clip((misses - radius) / (SMOOTHING * radius), -50, 50)))))


def _normal_basis(direction: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the directions normal to ``direction``, shape ``(m - 1, m)``."""
    return np.linalg.svd(direction[None, :])[2][1:]


@keyword_only_since('radius', 'q0', 'noise_variance')
def plan_optimised(
    arm: Arm,
    target: ArrayLike,
    hit_time: float,
    *,
    q0: ArrayLike,
    radius: float,
    noise_variance: float | np.ndarray,
    period: float | None = None,
    dt: float = 1e-3,
    max_speed_ratio: float = 4.0,
    evaluations: int = 60,
    trials: int = 200,
    seed: int = 1,
    controller: Controller | None = None,
    torque_fraction: float | np.ndarray = 0.0,
) -> Trajectory:
    """Plan a hit through ``target`` at ``hit_time`` with the largest sampled hit probability.

    Args:
        arm: The arm.
        target: The ball centre, shape ``(m,)`` [m].
        hit_time: When the end point passes the ball [s].
        radius: Hit radius [m]: a trial hits if its end point passes within it.
        q0: Start posture, shape ``(n,)``.
        noise_variance: Torque-noise variance per joint [N^2 m^2] (its size matters here).
        period: Noise period [s]; default ``dt``.
        dt: Control period [s].
        max_speed_ratio: Fastest speed at the ball, as a multiple of the approach's mean speed.
        evaluations: Most candidate motions the search plans and samples.
        trials: Monte Carlo trials per candidate.
        seed: Seed of those trials; keep it apart from the seed of the run that judges the plan.
        controller: The feedback that will execute the hit (`sfcore.control`): the candidates are
            sampled under it, and the aligned start predicted under it; None: feed-forward.
        torque_fraction: Signal-dependent noise's ``c`` (``noise_variance`` its floor): a faster
            arrival then costs noise, and the speed is traded against it; 0: constant noise.

    Returns:
        The trajectory (``source="optimised"``; status ``"ok"``, or ``"torque_limit"``);
        ``params`` records the direction, the speed, the sampled hit probability of the
        aligned start and of the result, and the evaluations used.
    """
    target = as_vector(target, "target", arm.m)
    dt = real_number(dt, "dt", positive=True)
    hit_time = bounded_duration(hit_time, "hit_time", dt)
    radius = real_number(radius, "radius", positive=True)
    variance = per_joint(noise_variance, "noise_variance (torque-noise variance per joint [N^2 m^2])", arm.n)
    max_speed_ratio = real_number(max_speed_ratio, "max_speed_ratio")
    if max_speed_ratio < 1.0:
        raise InvalidInputError(f"max_speed_ratio should be at least 1 (the approach's mean speed), "
                                f"got {max_speed_ratio}")
    evaluations = positive_int(evaluations, "evaluations")
    trials = positive_int(trials, "trials")
    noise = noise_model(variance, torque_fraction, arm.n, seed)
    aligned = plan_aligned(arm, target, hit_time, q0=q0, noise_variance=variance, dt=dt, controller=controller,
                               torque_fraction=torque_fraction)
    q_start = aligned.q[0]
    d0 = np.asarray(aligned.params["direction"])
    mean_speed = float(np.linalg.norm(target - aligned.p[0])) / hit_time
    normals = _normal_basis(d0)
    brake_time = float(aligned.params["brake_time"])
    found: dict[tuple[float, ...], tuple[float, float, Trajectory | None]] = {}  # score, hit rate, motion

    def candidate(x: np.ndarray) -> tuple[float, float, Trajectory | None]:
        key = tuple(np.round(x, 12))
        if key not in found:
            direction = d0 + x[:-1] @ normals
            direction = direction / np.linalg.norm(direction)
            try:
                motion, _ = arrival(arm, q_start, target, direction, mean_speed * np.exp(x[-1]), hit_time,
                                    brake_time, dt)
            except SfcoreError:  # out of reach or singular on the way: the worst score
                found[key] = (2.0, 0.0, None)
                return found[key]
            misses = monte_carlo(arm, motion, variance, trials, seed=seed, period=period, progress=False,
                                 controller=controller, noise=noise).miss_distance(target)
            excess = max(0.0, torque_over_limit(arm, motion) - 1.0)
            rate = smooth_hit_rate(misses, radius)
            found[key] = (1.0 - rate + 10.0 * excess, rate, motion)
        return found[key]

    # start from the aligned hit at its own speed (within the bounds), a simplex 0.4 rad wide
    start_speed = float(np.clip(np.log(float(aligned.params["speed"]) / mean_speed), 0.0, np.log(max_speed_ratio)))
    x0 = np.append(np.zeros(arm.m - 1), start_speed)
    simplex = np.vstack([x0, x0 + 0.4 * np.eye(arm.m)])
    simplex[:, -1] = np.clip(simplex[:, -1], 0.0, np.log(max_speed_ratio))
    if np.isclose(simplex[-1, -1], simplex[0, -1]):
        simplex[-1, -1] = 0.5 * np.log(max_speed_ratio)
    bounds = [(None, None)] * (arm.m - 1) + [(0.0, np.log(max_speed_ratio))]
    start_rate = candidate(x0)[1]
    result = minimize(lambda x: candidate(x)[0], x0, method="Nelder-Mead", bounds=bounds,
                      options={"maxfev": evaluations, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4})
    _, rate, best = first_least(found.values(), key=lambda item: (item[0],))  # a tie: the first evaluated
    if best is None:  # no candidate was reachable: the aligned hit itself is what there is
        best, rate = aligned, start_rate
    direction = best.p_dot[int(round(hit_time / dt))]
    ratio = torque_over_limit(arm, best)
    params = {"direction": (direction / np.linalg.norm(direction)).tolist(),
              "speed": float(np.linalg.norm(direction)), "peak_torque_over_limit": ratio,
              "sampled_hit_probability": rate, "aligned_hit_probability": start_rate,
              "evaluations": int(result.nfev) + 1, "trials": trials, "seed": seed}
    return best.replace(source="optimised", status="torque_limit" if ratio > 1.0 else "ok", params=params)


#: Speeds at the ball that `plan_optimised_windup` tries, in multiples of the mean speed.
WINDUP_SPEED_RATIOS = (0.5, 1.0, 1.5, 2.0)
#: Swing lengths it tries, in multiples of the distance from the task's start to the ball.
SWING_SCALES = (1.0, 0.6)


@keyword_only_since('radius', 'q0', 'noise_variance')
def plan_optimised_windup(
    arm: Arm,
    target: ArrayLike,
    hit_time: float,
    *,
    q0: ArrayLike,
    radius: float,
    noise_variance: float | np.ndarray,
    period: float | None = None,
    dt: float = 1e-3,
    distance: float | None = None,
    speed_ratios: tuple[float, ...] = WINDUP_SPEED_RATIOS,
    trials: int = 200,
    seed: int = 1,
    controller: Controller | None = None,
    torque_fraction: float | np.ndarray = 0.0,
) -> Trajectory:
    """The wind-up swing (`sfcore.planning.windup.plan_windup`) at the speed, among
    ``speed_ratios`` times the mean ``distance / hit_time``, with the largest sampled hit
    probability (the smooth count of `smooth_hit_rate` on ``trials`` trials of ``seed``). A swing
    within the URDF torque limits beats one beyond them, a settled field (status ``"ok"``) one
    that did not settle; only when no swing of the full length settles are swings of
    `SWING_SCALES` times it tried too (a wind-up point may lie beyond the workspace).

    With the error along the whole swing, what still decides a hit is the spread across the
    path, and that depends on the speed: on the suite's Kinova the swing at twice the mean speed
    hits 62 % of the time, at the mean 42 %; on its UR5 the speeds are within 4 points.

    Under a ``controller`` the swings are planned and sampled under it; with a ``torque_fraction``
    under signal-dependent noise (`sfcore.noise.SignalDependentNoise`, ``noise_variance`` its floor).

    Returns:
        The chosen swing; its ``params`` add ``speed_ratio``, ``sampled_hit_probability`` and
        ``speed_ratio_rates`` (the sampled probability of every length scale and ratio tried).
    """
    radius = real_number(radius, "radius", positive=True)
    trials = positive_int(trials, "trials")
    variance = per_joint(noise_variance, "noise_variance (torque-noise variance per joint [N^2 m^2])", arm.n)
    noise = noise_model(variance, torque_fraction, arm.n, seed)
    target = as_vector(target, "target", arm.m)
    q_start = arm.check_q(q0, "q0")
    length = float(np.linalg.norm(target - arm.position(q_start))) if distance is None else distance
    ratios = [real_number(r, "speed_ratios", positive=True) for r in speed_ratios]
    if not ratios:
        raise InvalidInputError("speed_ratios should name at least one multiple of the mean speed")
    hit_time = real_number(hit_time, "hit_time", positive=True)
    best: tuple[tuple[bool, bool, float], float, Trajectory] | None = None
    rates: dict[str, float] = {}
    for scale in SWING_SCALES:  # a shorter swing only when no swing of the full length settles
        if best is not None and best[0][1]:
            break
        for ratio in ratios:
            try:
                swing = plan_windup(arm, target, hit_time, q0=q_start, noise_variance=variance,
                                        distance=scale * length, speed=ratio * scale * length / hit_time, dt=dt,
                                        controller=controller, torque_fraction=torque_fraction)
            except UnreachableError:  # its wind-up point is out of reach
                continue
            rollouts = monte_carlo(arm, swing, variance, trials, seed=seed, period=period, progress=False,
                                   controller=controller, noise=noise)
            rate = smooth_hit_rate(rollouts.miss_distance(target), radius)
            rates[f"{scale:g} x {ratio:g}"] = rate
            # within the torque limits first, then settled, then the most likely to hit
            rank = (float(swing.params["peak_torque_over_limit"]) <= 1.0, swing.status == "ok", rate)
            if best is None or less(best[0], rank):  # a tie within rounding keeps the earlier swing
                best = (rank, ratio, swing)
    if best is None:
        raise UnreachableError(f"every wind-up point of swings {list(SWING_SCALES)} times {length:.3f} m long is out "
                               "of reach")
    (_, _, rate), ratio, swing = best
    return swing.replace(params={**swing.params, "speed_ratio": ratio, "sampled_hit_probability": rate,
                                 "speed_ratio_rates": rates, "trials": trials, "seed": seed})
