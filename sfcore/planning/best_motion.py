r"""Beyond the paper, the whole motion optimised for the hit (issue 35): the joint trajectory and
the hit time that give the smallest predicted miss, within the URDF's effort, velocity and joint
limits, under the controller and the noise model that will execute it.

The other planners answer "where should the error point at this hit time"; this one answers
"which motion should the arm run". Its decision is the whole approach, in joint space:

$$
q(t) = H_5\big(q_0, 0, 0;\ q_h, \dot q_h, \ddot q_h;\ t / t_h\big)
       + \sum_{j<K} c_j\, \tau^3 (1 - \tau)^3 P_j(2\tau - 1), \qquad \tau = t / t_h,
$$

a quintic Hermite from rest at the start posture to the hit state ``(q_h, q̇_h, q̈_h)`` plus
``K`` bumps per joint (Legendre polynomials in a window that leaves both ends untouched), then a
quintic brake from the hit state to rest ``T_b`` later (`sfcore.planning.motion_family`). The
variables are ``t_h`` (within the task's window), ``q_h``, ``q̇_h``, ``q̈_h``, the bumps'
coefficients and ``T_b``: ``3n + nK + 2`` numbers, and with ``free_start`` the start posture
``q_0`` too, as a batter chooses his stance. The motion is sampled with the Euler step's own
rates (`sfcore.integration.euler_rates`), so that it is retraced exactly without noise.
The constraints: the end point is at the ball at ``t_h`` (``FK(q_h) = ball``, held by projecting
each candidate's ``q_h`` onto the ball, `sfcore.planning.motion_objective.onto_ball`), every
joint within its effort, velocity and position limits at every sample, optionally the end
point's speed at the ball within ``hit_speed``, and with the start free a run-up: the end point
travels at least the task's start-to-ball distance into the ball (without it the optimum is a
touch from next to the ball).

The objective is the predicted radius that holds 95 % of the hits (r95): the linear prediction
(`sfcore.prediction.propagate_covariance`, with the controller and the noise model, signal-
dependent noise on the nominal torque included) gives the error's covariance across the path at
the hit, and `sfcore.gaussian_disc.gaussian_radius` the radius of that Gaussian's 95 % disc. r95 is
used rather than the batting average at the task's radius because at physical noise a ball is
often hit every time, where the batting average has no gradient; in the linear regime both rank
motions alike. The sampled check is the run's own Monte Carlo.

The engine is SLSQP (`sfcore.planning.slsqp`, NLopt's, in a fixed order: the same plan under
every BLAS kernel) on exact gradients: the predicted r95's by the adjoint of the covariance
recursion (`sfcore.planning.motion_gradient`: one backward pass, where forward differences
predicted the motion once per variable), the constraints' from weights on the motion's samples
(`sfcore.planning.margin_gradient`); each is checked along one direction against the
prediction's own difference, and where that fails (a diverged prediction) or the loop neither is
open nor cancels the arm, every variable is differenced (``gradient="differences"`` always).
Its starts are the best-timed line (`sfcore.planning.best_timed`), fitted into this family, the
line retimed earlier (and later, where the slowest line competes), where the line is past a
limit at every hit time the aligned hit at its own best time (`sfcore.planning.aligned`) and,
with the start free, the wind-up swing (`sfcore.planning.windup`); each is descended a sixth of
the iterations, and the whole budget goes to the one that found the least r95. The prediction
ranks inside the loop, the trials choose at the end (`sfcore.planning.sampled_check`): the line,
each start, where each start's scouting got to and the descent's end are played for a thousand
Monte Carlo trials each, and the least sampled r95 wins; a tie within rounding goes to the line
(`sfcore.ties`). Where the prediction is wrong, the optimiser is drawn to where it is most
optimistic (TALOS's arm with its start free, feed-forward: 2.42 mm predicted, 59.8 mm sampled).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, choice, nonnegative_int, positive_int, real_number
from ..control import Controller
from ..exceptions import InvalidInputError, SfcoreError
from ..fixed_order import matmul, norm
from ..limits import joint_over_limit, speed_over_limit, torque_over_limit
from ..model import Arm
from ..noise import NoiseModel
from ..ties import less
from ..trajectory import Trajectory
from .best_timed import (
    checked_speed_range,
    checked_window,
    plan_best_timed_line,
)
from .gradient_workers import columns_in_parallel, default_workers
from .motion_family import Layout, fit, snapped
from .motion_objective import MotionProblem, onto_ball
from .motion_starts import aligned_start, windup_start
from .sampled_check import CHECK_TRIALS, check_candidates, least_sampled
from .slsqp import minimise
from .straight_line import retimed_line_in_reach


def plan_best_motion(
    arm: Arm,
    start: ArrayLike,
    target: ArrayLike,
    window: tuple[float, float],
    *,
    q0: ArrayLike | None = None,
    noise_variance: ArrayLike,
    noise: NoiseModel | None = None,
    period: float = 1e-3,
    controller: Controller | None = None,
    hit_speed: tuple[float, float] | None = None,
    bumps: int = 3,
    iterations: int = 80,
    dt: float = 1e-3,
    workers: int | None = None,
    free_start: bool = False,
    line: Trajectory | None = None,
    from_task_start: Trajectory | None = None,
    check_trials: int = CHECK_TRIALS,
    seed: int = 1,
    gradient: str = "adjoint",
) -> Trajectory:
    """The motion through the ball with the smallest predicted r95 (the module docstring).

    Args:
        arm: The arm.
        start: Start point, shape ``(m,)`` [m].
        target: Ball centre, shape ``(m,)`` [m].
        window: ``(t_min, t_max)``, the hit times allowed [s], ``0 < t_min < t_max``.
        q0: Start posture, shape ``(n,)`` [rad or m]; default: inverse kinematics of ``start``.
        noise_variance: Torque-noise variance, scalar or shape ``(n,)`` [N^2 m^2] (the floor of ``noise``).
        noise: A signal-dependent model, if any.
        period: Noise period [s].
        controller: The feedback that executes the motion (None: feed-forward).
        hit_speed: ``(v_min, v_max)``, the end point's speed the hit needs at the ball [m/s]; None: any.
        bumps: Shape functions per joint on top of the quintic approach.
        iterations: Most SLSQP iterations (gradients) from each start (then a quarter of it, at least 10, with
            the hit time on a control sample).
        dt: Control period [s].
        workers: Processes that compute each gradient's points (`columns_in_parallel`); default
            `default_workers` (one per core). The plan is the same for any number.
        free_start: The start posture a variable too, within the joint limits, as a batter chooses
            his stance; the end point then runs at least the task's distance ``|target - start|``
            into the ball (a run-up, not a touch), and the wind-up swing at the line's hit time
            (`sfcore.planning.windup`) is one more start.
        line: The best-timed line of these arguments (`plan_best_timed_line`, 25 candidates), if it
            is planned already (a run that shows it beside this motion): its search is not repeated.
        from_task_start: With ``free_start``: this function's plan of the same arguments from the
            task's start, one more start of the search, so that the plan with the start free is
            never predicted worse than it (without it, the UR3's and the Kinova's were 1.19 and
            1.90 times worse under computed torque, session 18).
        check_trials: Monte Carlo trials of each candidate in the sampled final check
            (`sfcore.planning.sampled_check`); 0: no check, the prediction alone decides.
        seed: Seed of those trials; keep it apart from the seed of the run that judges the plan.
        gradient: ``"adjoint"`` (the module's text; ``params["gradients"]`` counts both kinds) or
            ``"differences"``: a prediction per variable at every iterate (the plans before session 29).

    Returns:
        The motion (``source="best_motion"``), its hit on a control sample; status ``"ok"``, or
        ``"over_limits"`` when the optimiser ends outside a limit (its start, the best-timed line,
        was then outside too). ``params`` holds the predicted r95 of the start and of the result
        [m], the limit ratios, the hit time and speed, and the sampled check's record
        (``sampled_check``: each candidate's origin, predicted and sampled r95 [m]).

    Raises:
        InvalidInputError: An empty or negative window or speed range, or ``bumps`` < 1.
        UnreachableError: No line through the ball within the window to start from.
    """
    start, target = as_vector(start, "start", arm.m), as_vector(target, "target", arm.m)
    dt = real_number(dt, "dt", positive=True)
    t_min, t_max = checked_window(window, dt)
    if hit_speed is not None:
        hit_speed = checked_speed_range(hit_speed)
    bumps = positive_int(bumps, "bumps")
    iterations = positive_int(iterations, "iterations")
    check_trials = nonnegative_int(check_trials, "check_trials")
    if check_trials == 1:
        raise InvalidInputError("check_trials should be 0 (no sampled check) or at least 2 (an r95 of trials)")
    seed = nonnegative_int(seed, "seed")
    gradient = choice(gradient, "gradient", GRADIENTS)
    workers = default_workers() if workers is None else positive_int(workers, "workers")
    if free_start and float(norm(target - start)) < 1e-6:
        raise InvalidInputError("free_start needs the task's start away from the ball: its distance is the "
                                "run-up's length")
    variance = np.broadcast_to(np.asarray(noise_variance, dtype=float), (arm.n,)).copy()
    if line is not None and (line.source != "best_timed_line" or line.dt != dt
                             or not t_min - 1e-9 <= line.params["hit_time"] <= t_max + 1e-9):
        raise InvalidInputError(f"line should be the best-timed line of this window {[t_min, t_max]} s and dt {dt} s "
                                f"(plan_best_timed_line), got a {line.source!r} motion")
    if from_task_start is not None:
        _check_task_start_plan(from_task_start, Layout(arm.n, bumps), free_start)
    if line is None:
        line = plan_best_timed_line(arm, start, target, window, noise_variance=variance, dt=dt, q_init=q0,
                                    period=period, controller=controller, noise=noise, hit_speed=hit_speed)
    hit_index = int(round(line.params["hit_time"] / dt))
    layout = Layout(arm.n, bumps, free_start=bool(free_start))
    # The start snapped to 2^-30 of each entry's size: the line's last bits move with the BLAS
    # kernel (its inverse kinematics), and the optimiser would amplify them into the plan.
    run_up = float(norm(target - start)) if free_start else None
    problem = MotionProblem(arm, snapped(line.q[0]), target, layout, dt, variance, period, controller, noise, 0.95,
                       hit_speed, run_up)
    problem.adjoint = gradient == "adjoint"
    x_line = snapped(fit(line, hit_index, layout))
    x_line[0] = hit_index * dt  # on its control sample, exactly
    r_line = problem.evaluate(x_line)["r95"]
    n, brake = arm.n, layout.brake_index
    scale = np.concatenate([[x_line[0]], np.ones(n), np.maximum(1.0, np.abs(x_line[1 + n:1 + 2 * n])),
                            np.maximum(10.0, np.abs(x_line[1 + 2 * n:1 + 3 * n])), np.full(n * bumps, 0.1),
                            [x_line[brake]], np.ones(layout.size - brake - 1)])
    starts = [("best-timed line", x_line)]
    if t_max > 1.5 * hit_index * dt and hit_speed is None and _slow_end_competes(line.params["candidates"],
                                                                               line.params["hit_time"]):
        try:
            slow = retimed_line_in_reach(arm, start, target, t_max, dt=dt, q_init=line.q[0])
            starts.append(("slowest line", snapped(fit(slow, int(round(t_max / dt)), layout))))
            starts[-1][1][0] = int(round(t_max / dt)) * dt
        except SfcoreError:
            pass
    quicker = int(round(EARLY_START_SHARE * hit_index))
    if quicker * dt >= t_min and hit_speed is None:
        try:  # a start earlier in the window: from the line alone, SLSQP's end moved with the last bit
            early = retimed_line_in_reach(arm, start, target, quicker * dt, dt=dt, q_init=line.q[0])
            starts.append(("earlier line", snapped(fit(early, quicker, layout))))
            starts[-1][1][0] = quicker * dt
        except SfcoreError:
            pass
    aligned: list[np.ndarray] = []
    if line.status == "over_limits":  # no line is a motion the arm can run: the aligned hit, at its own time
        reused = _reused_aligned_start(from_task_start, problem)
        aligned = aligned_start(problem, line, (t_min, t_max), hit_speed) if reused is None else reused
        starts.extend(("aligned hit", x) for x in aligned)
    if free_start:
        starts.extend(("wind-up swing", x) for x in windup_start(problem, line, hit_index, hit_speed))
        if from_task_start is not None:
            starts.append(("plan from the task's start", _task_start_decision(from_task_start, problem)))
    # Each start's hit posture onto the ball: the lines pass the ball between samples, so their
    # hit sample is 3-400 um off it, and SLSQP from there did not always close the last micrometre
    # (the feasibility test): on the UR3 it never did, and the plan kept the line.
    starts = [(origin, onto_ball(problem, x0, target)) for origin, x0 in starts]
    with columns_in_parallel(problem, workers):
        x0, scouted = _most_promising(problem, [x for _, x in starts], scale, (t_min, t_max),
                                      max(5, iterations // SCOUT_SHARE), dt)
        _descend(problem, x0, x_line, scale, (t_min, t_max), iterations, dt)
    line_ok = problem.evaluate(x_line)["margins"].min() >= 0.0
    improved = problem.best is not None and (less((problem.best[1],), (r_line,)) or not line_ok)  # a tie: the line
    best = onto_ball(problem, problem.best[0], target) if improved and problem.best is not None else x_line
    check: list[dict[str, Any]] = []
    if check_trials:
        candidates = check_candidates(problem, x_line, r_line, line_ok, starts, scouted, (t_min, t_max))
        if candidates:
            chosen, check = least_sampled(problem, candidates, check_trials, seed)
            best = chosen.decision
    final = problem.evaluate(best)
    motion = problem.trajectory(best)
    torque, speed = torque_over_limit(arm, motion), speed_over_limit(arm, motion)
    params = {"predicted_r95_m": final["r95"], "predicted_r95_line_m": r_line, "hit_time": float(best[0]),
              "line_hit_time": hit_index * dt, "hit_speed_m_s": final["hit_speed"], "brake_time": float(best[brake]),
              "window": [t_min, t_max], "peak_torque_over_limit": torque, "peak_speed_over_limit": speed,
              "joint_over_limit": joint_over_limit(arm, motion),
              "bumps": bumps, "kept_the_line": best is x_line, "evaluations": problem.evaluations,
              "gradients": {"adjoint": problem.adjoint_gradients, "differences": problem.differenced_gradients},
              "decision": best.tolist(), "free_start": bool(free_start), "sampled_check": check,
              "aligned_start": [x.tolist() for x in aligned],
              "check_trials": check_trials, "check_seed": seed}
    status = "over_limits" if max(torque, speed) > 1.0 + 1e-9 or params["joint_over_limit"] > 0.0 else "ok"
    return motion.replace(status=status, params=params, hit_time=float(best[0]))


def _check_task_start_plan(plan: Trajectory, layout: Layout, free_start: bool) -> None:
    """Refuse a ``from_task_start`` that is not `plan_best_motion`'s plan from the task's start in ``layout``."""
    decision = plan.params.get("decision") if isinstance(plan, Trajectory) and plan.source == "best_motion" else None
    if not free_start or decision is None or plan.params.get("free_start") or len(decision) != layout.size:
        raise InvalidInputError("from_task_start should be, with free_start, plan_best_motion's plan of the same "
                                f"arguments from the task's start ({layout.size} decisions), got "
                                f"{type(plan).__name__ if not isinstance(plan, Trajectory) else repr(plan.source)}")


def _task_start_decision(plan: Trajectory, problem: MotionProblem) -> np.ndarray:
    """The decision of ``plan`` (`_check_task_start_plan`) in the free start's layout: its own
    decision, then its start posture, which must be this problem's (the same line's).
    """
    if not np.array_equal(plan.q[0], problem.q0):
        raise InvalidInputError("from_task_start starts elsewhere than this plan's line: plan it with the same "
                                "arguments (and the same line)")
    return np.concatenate([np.asarray(plan.params["decision"], dtype=float), problem.q0])


def _reused_aligned_start(plan: Trajectory | None, problem: MotionProblem) -> list[np.ndarray] | None:
    """The aligned-hit start of ``plan`` (a `from_task_start`, whose ``params`` record it) in
    ``problem``'s free-start layout: its decision, then the task's start posture, which is what
    `aligned_start` returns for the same arguments (the aligned hit starts at the line's start),
    without its 13-time search again (6.6 s of the Kinova's 41 s free plan); None without a plan.
    """
    if plan is None or "aligned_start" not in plan.params:
        return None
    return [np.concatenate([np.asarray(x, dtype=float), problem.q0]) for x in plan.params["aligned_start"]]


def _slow_end_competes(candidates: dict[str, dict[str, Any]], hit_time: float) -> bool:
    """Whether the slowest line tried (`best_hit_time`'s record) is predicted within
    `SLOW_START_RATIO` of the best line's spread across the path, so that a second start there
    may pay. Measured on the ten suite arms (docs/which-motion.md): feed-forward, the slowest line
    is 30 to 10^8 times worse, and a start there costs the most (the longest motion) and never
    won; under computed torque at 5 Hz it is within 1.05 times, and it often won.
    """
    spreads = {float(t): c["normal_spread_m"] for t, c in candidates.items()}
    near, far = spreads.get(round(hit_time, 4)), spreads[max(spreads)]
    return near is not None and far is not None and far <= SLOW_START_RATIO * near


GRADIENTS = ("adjoint", "differences")  #: `plan_best_motion`'s ``gradient``: how the objective's is computed
#: How close the slowest line's predicted spread must be to the best line's for a second start.
SLOW_START_RATIO = 2.0
#: Each start's scouting run (`_most_promising`) is this share of ``iterations`` (at least 5).
SCOUT_SHARE = 6
#: The hit time of the early start, a share of the best-timed line's.
EARLY_START_SHARE = 0.7


def _most_promising(problem: MotionProblem, starts: list[np.ndarray], scale: np.ndarray, window: tuple[float, float],
                    iterations: int, dt: float) -> tuple[np.ndarray, list[np.ndarray | None]]:
    """Where the whole budget goes: ``iterations`` of SLSQP from each start (everything free), and
    the best feasible point each passed; the one with the least predicted r95 (a tie: the earlier
    start), or the first start if none passed one. A full descent from every start cost 4x the
    time (106 s on the UR3 with the start free). Also returns each start's best feasible point
    (None where it passed none; none scouted with one start), for the sampled check.
    """
    if len(starts) == 1:
        return starts[0], [None]
    lower, upper = _bounds(problem, starts[0], starts[0], window, dt)
    found: tuple[tuple[float], np.ndarray] | None = None
    scouted: list[np.ndarray | None] = []
    for x0 in starts:
        problem.best_free = None
        _solve(problem, x0, scale, lower, upper, iterations, margin=0.01)
        scouted.append(None if problem.best_free is None else problem.best_free[0].copy())
        if problem.best_free is not None and (found is None or less((problem.best_free[1],), found[0])):
            found = ((problem.best_free[1],), problem.best_free[0].copy())
    return (starts[0] if found is None else found[1]), scouted


def _bounds(problem: MotionProblem, x0: np.ndarray, x_line: np.ndarray, window: tuple[float, float],
            dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The decision's bounds: the hit time within ``window``, the brake from 4 samples to twice
    the start's or the line's, a free start within the joint limits, the rest unbounded.
    """
    lower, upper = np.full(x0.size, -np.inf), np.full(x0.size, np.inf)
    lower[0], upper[0] = window
    b = problem.layout.brake_index
    lower[b], upper[b] = 4 * dt, max(4 * dt, 2.0 * x0[b], 2.0 * x_line[b])
    if problem.layout.free_start:
        lower[b + 1:], upper[b + 1:] = problem.lower, problem.upper
    return lower, upper


def _descend(problem: MotionProblem, x0: np.ndarray, x_line: np.ndarray, scale: np.ndarray, window: tuple[float, float],
             iterations: int, dt: float) -> None:
    """SLSQP's two stages from start ``x0``; the best feasible decisions they pass are in ``problem``."""
    t_min, t_max = window
    lower, upper = _bounds(problem, x0, x_line, window, dt)
    # 1: everything free, the limits held with a margin that SLSQP's last steps may use up
    problem.best_free = None
    x = _solve(problem, x0, scale, lower, upper, iterations, margin=0.01)
    if problem.best_free is not None:  # SLSQP's last iterate may be outside a limit, or worse
        x = problem.best_free[0].copy()
    # 2: the hit time rounded to a control sample and held, the rest polished back within the limits
    x[0] = float(np.clip(round(x[0] / dt) * dt, t_min, t_max))
    lower[0] = upper[0] = x[0]
    _solve(problem, x, scale, lower, upper, max(10, iterations // 4), margin=0.002)


def _solve(problem: MotionProblem, x0: np.ndarray, scale: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           iterations: int, margin: float) -> np.ndarray:
    """SLSQP (`sfcore.planning.slsqp`, in a fixed order) from ``x0`` on the variables whose
    bounds differ (the others held), the objective ``log r95``, the limits held with ``margin``;
    returns where it ended (the best feasible point it passed is in ``problem.best``). Each
    candidate's hit posture is projected onto the ball (`_polish`) rather than held there by an
    equality: SLSQP's steps along the equality's linearisation left the UR10's and the xArm7's
    candidates 0.3 and 15 mm off the ball under computed torque at speed, so none passed the
    1 um test and the plan kept the line (benchmarks/slsqp_stages.py).
    """
    free, r0 = lower < upper, problem.evaluate(x0)["r95"]
    if not np.isfinite(r0):  # no prediction to descend from (it diverged there)
        return x0.copy()

    def full(y: np.ndarray) -> np.ndarray:  # every candidate's hit posture on the ball, by construction
        x = x0.copy()
        x[free] = y * scale[free]
        return onto_ball(problem, x, problem.target)

    def scaled(out: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.array([math.log(min(out["r95"], 1e6 * r0) / r0)]), np.zeros(0), out["margins"] - margin)

    def values(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return scaled(problem.evaluate(full(y)))

    def values_many(ys: list[np.ndarray]) -> list[tuple[np.ndarray, ...]]:
        return [scaled(out) for out in problem.evaluate_many([full(y) for y in ys])]

    def gradients(y: np.ndarray, points: list[np.ndarray],
                  steps: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        x = full(y)
        r95 = problem.evaluate(x)["r95"]
        # clamped: the differences, as without the adjoint
        found = problem.gradient(x) if problem.adjoint and r95 < 1e6 * r0 else None
        if found is None:
            return None
        by_r95, by_margins = found
        # ∂x/∂y through the projection onto the ball, by the differences' own points
        moves = np.stack([(full(p) - x) / h for p, h in zip(points, steps)], axis=1)  # (size, k)
        return (matmul(by_r95[None, :], moves) / r95, np.zeros((0, len(points))), matmul(by_margins, moves))

    return full(minimise(values, x0[free] / scale[free], lower[free] / scale[free], upper[free] / scale[free],
                         iterations, values_many=values_many, gradients=gradients))
