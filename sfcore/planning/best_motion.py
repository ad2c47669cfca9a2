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
coefficients and ``T_b``: ``3n + nK + 2`` numbers. The motion is sampled with the Euler step's own
rates (`sfcore.integration.euler_rates`), so that it is retraced exactly without noise.
The constraints: the end point is at the ball at ``t_h`` (``FK(q_h) = ball``), every
joint within its effort, velocity and position limits at every sample, and optionally the end
point's speed at the ball within ``hit_speed``.

The objective is the predicted radius that holds 95 % of the hits (r95): the linear prediction
(`sfcore.prediction.propagate_covariance`, with the controller and the noise model, signal-
dependent noise on the nominal torque included) gives the error's covariance across the path at
the hit, and `sfcore.gaussian_disc.gaussian_radius` the radius of that Gaussian's 95 % disc. r95 is
used rather than the batting average at the task's radius because at physical noise a ball is
often hit every time, where the batting average has no gradient; in the linear regime both rank
motions alike. The sampled check is the run's own Monte Carlo.

The engine is SLSQP on finite differences (`sfcore.planning.slsqp`, NLopt's, every step in a
fixed order so that the plan is the same under every BLAS kernel): the prediction costs a few
milliseconds, so a gradient of 40 variables is a fraction of a second, and the problem is small
and dense. It is started from the best-timed line (`sfcore.planning.best_timed`), fitted into
this family, so it only returns a motion the prediction ranks at least as good as that line; a
tie within rounding goes to the start (`sfcore.ties`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, positive_int, real_number
from ..control import Controller
from ..exceptions import SfcoreError
from ..fixed_order import matmul, norm, solve
from ..gaussian_disc import across_path_basis, gaussian_radius
from ..limits import speed_over_limit, torque_over_limit, velocity_limits
from ..model import Arm
from ..noise import NoiseModel
from ..prediction import propagate_covariance
from ..ties import less
from ..trajectory import Trajectory
from .best_timed import (
    checked_speed_range,
    checked_window,
    euler_played,
    plan_best_timed_line,
)
from .gradient_workers import columns_in_parallel, compute_in_worker, default_workers
from .motion_family import Layout, fit, joint_motion, snapped
from .slsqp import minimise
from .straight_line import retimed_line_in_reach


class _Problem:
    """The objective and the constraints of one plan, each evaluated once per decision vector."""

    def __init__(self, arm: Arm, q0: np.ndarray, target: np.ndarray, layout: Layout, dt: float,
                 variance: np.ndarray, period: float, controller: Controller | None, noise: NoiseModel | None,
                 share: float, hit_speed: tuple[float, float] | None):
        self.arm, self.q0, self.target, self.layout, self.dt = arm, q0, target, layout, dt
        self.variance, self.period, self.controller, self.noise, self.share = variance, period, controller, noise, share
        self.effort = np.where(arm.effort_limits > 0, arm.effort_limits, np.inf)
        self.speed = np.where(velocity_limits(arm) > 0, velocity_limits(arm), np.inf)
        self.lower, self.upper = arm.lower_limits, arm.upper_limits
        self.hit_speed = hit_speed
        self.best: tuple[np.ndarray, float] | None = None  # the best feasible decision, its hit on a sample
        self.best_free: tuple[np.ndarray, float] | None = None  # the best feasible one at any hit time
        self.evaluations = 0
        self.pool: Any = None  # the processes that compute a gradient's points (`gradient_workers`)
        self._cache: dict[bytes, dict[str, Any]] = {}

    def trajectory(self, x: np.ndarray) -> Trajectory:
        t, q, _, _, hit_time = joint_motion(self.q0, x, self.layout, self.dt)
        v, a, tau, p_dot = euler_played(self.arm, q, self.dt)  # retraced exactly without noise
        return Trajectory(t=t, q=q, v=v, a=a, tau=tau, p=self.arm.position_batch(q), p_dot=p_dot, dt=self.dt,
                          source="best_motion", hit_time=hit_time, target=self.target)

    def evaluate(self, x: np.ndarray) -> dict[str, Any]:
        """The constraints' margins and the predicted r95 [m] of decision ``x`` (cached); the best
        feasible decision seen with its hit on a control sample is kept (`best`).
        """
        return self.evaluate_many([x])[0]

    def evaluate_many(self, xs: list[np.ndarray]) -> list[dict[str, Any]]:
        """`evaluate` of each of ``xs``, those not cached computed on the `workers` processes if
        there are any (`columns_in_parallel`), then recorded in their order: the same numbers,
        the same `best`, as one by one.
        """
        found = {x.tobytes(): self._cache[x.tobytes()] for x in xs if x.tobytes() in self._cache}
        new = list({x.tobytes(): x for x in xs if x.tobytes() not in found}.values())
        if self.pool is not None and len(new) > 1:
            outs = self.pool.map(compute_in_worker, new, chunksize=1)
        else:
            outs = [self.compute(x) for x in new]
        for x, out in zip(new, outs):
            self.evaluations += 1
            if len(self._cache) > 512:
                self._cache.clear()
            self._record(x, out)
            self._cache[x.tobytes()] = found[x.tobytes()] = out
        return [found[x.tobytes()] for x in xs]

    def compute(self, x: np.ndarray) -> dict[str, Any]:
        """What `evaluate` returns for ``x``, computed (no cache, nothing recorded)."""
        motion = self.trajectory(x)
        _, q_h, v_h, *_ = self.layout.split(x)
        speed = norm(matmul(self.arm.jacobian(q_h), v_h))
        margins = [1.0 - np.abs(motion.tau).max(axis=0) / self.effort,
                   1.0 - np.abs(motion.v).max(axis=0) / self.speed,
                   np.where(np.isfinite(self.lower), motion.q.min(axis=0) - self.lower, 1.0),
                   np.where(np.isfinite(self.upper), self.upper - motion.q.max(axis=0), 1.0)]
        if self.hit_speed is not None:
            margins.append(np.array([speed - self.hit_speed[0], self.hit_speed[1] - speed]))
        return {"at_ball": self.arm.position(q_h) - self.target, "hit_speed": speed,
                "margins": np.concatenate(margins), "r95": self.r95(motion, float(x[0]), v_h)}

    def _record(self, x: np.ndarray, out: dict[str, Any]) -> None:
        """Keep ``x`` as `best_free` / `best` if it is feasible and better than those so far."""
        feasible = out["margins"].min() >= 0.0 and np.abs(out["at_ball"]).max() <= 1e-6
        if feasible and (self.best_free is None or out["r95"] < self.best_free[1] - 1e-12):
            self.best_free = (x.copy(), out["r95"])
        on_grid = abs(x[0] / self.dt - round(x[0] / self.dt)) < 1e-9
        if feasible and on_grid and (self.best is None or out["r95"] < self.best[1] - 1e-12):
            self.best = (x.copy(), out["r95"])

    def r95(self, motion: Trajectory, hit_time: float, v_h: np.ndarray) -> float:
        """The predicted r95 [m] at the hit: the covariance across the path interpolated between
        the samples either side of ``hit_time``, so that it is continuous in the hit time.
        """
        k = min(int(np.floor(hit_time / self.dt + 1e-9)), motion.n_samples - 2)
        if self.controller is None or not self.controller.looks_ahead:  # the motion after the hit does not count
            motion = _head(motion, k + 2)
        try:
            prediction = propagate_covariance(self.arm, motion, self.variance, period=self.period,
                                              controller=self.controller, noise=self.noise)
        except SfcoreError:
            return float("inf")
        w = hit_time / self.dt - k
        cov = (1 - w) * prediction.covariance[k] + w * prediction.covariance[k + 1]
        tangent = matmul(self.arm.jacobian(motion.q[k]), v_h)
        if norm(tangent) < 1e-9:
            return float("inf")
        basis = across_path_basis(tangent)
        try:
            return gaussian_radius(matmul(matmul(basis.T, cov), basis), self.share)
        except SfcoreError:  # the prediction diverged: no candidate
            return float("inf")


def _head(motion: Trajectory, samples: int) -> Trajectory:
    """The first ``samples`` samples of ``motion``."""
    return motion.replace(**{name: getattr(motion, name)[:samples] for name in ("t", "q", "v", "a", "tau", "p",
                                                                                "p_dot")})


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

    Returns:
        The motion (``source="best_motion"``), its hit on a control sample; status ``"ok"``, or
        ``"over_limits"`` when the optimiser ends outside a limit (its start, the best-timed line,
        was then outside too). ``params`` holds the predicted r95 of the start and of the result
        [m], the limit ratios, the hit time and speed, and the optimiser's message.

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
    workers = default_workers() if workers is None else positive_int(workers, "workers")
    variance = np.broadcast_to(np.asarray(noise_variance, dtype=float), (arm.n,)).copy()
    line = plan_best_timed_line(arm, start, target, window, noise_variance=variance, dt=dt, q_init=q0,
                                period=period, controller=controller, noise=noise, hit_speed=hit_speed)
    hit_index = int(round(line.params["hit_time"] / dt))
    layout = Layout(arm.n, bumps)
    # The start snapped to 2^-30 of each entry's size: the line's last bits move with the BLAS
    # kernel (its inverse kinematics), and the optimiser would amplify them into the plan.
    problem = _Problem(arm, snapped(line.q[0]), target, layout, dt, variance, period, controller, noise, 0.95,
                       hit_speed)
    x_line = snapped(fit(line, hit_index, layout))
    x_line[0] = hit_index * dt  # on its control sample, exactly
    r_line = problem.evaluate(x_line)["r95"]
    n = arm.n
    scale = np.concatenate([[x_line[0]], np.ones(n), np.maximum(1.0, np.abs(x_line[1 + n:1 + 2 * n])),
                            np.maximum(10.0, np.abs(x_line[1 + 2 * n:1 + 3 * n])), np.full(n * bumps, 0.1),
                            [x_line[-1]]])
    starts = [x_line]
    if t_max > 1.5 * hit_index * dt and hit_speed is None and _slow_end_competes(line.params["candidates"],
                                                                               line.params["hit_time"]):
        try:
            slow = retimed_line_in_reach(arm, start, target, t_max, dt=dt, q_init=line.q[0])
            starts.append(snapped(fit(slow, int(round(t_max / dt)), layout)))
            starts[-1][0] = int(round(t_max / dt)) * dt
        except SfcoreError:
            pass
    quicker = int(round(EARLY_START_SHARE * hit_index))
    if quicker * dt >= t_min and hit_speed is None:
        try:  # a start earlier in the window: from the line alone, SLSQP's end moved with the last bit
            early = retimed_line_in_reach(arm, start, target, quicker * dt, dt=dt, q_init=line.q[0])
            starts.append(snapped(fit(early, quicker, layout)))
            starts[-1][0] = quicker * dt
        except SfcoreError:
            pass
    # Each start's hit posture onto the ball: the lines pass the ball between samples, so their
    # hit sample is 3-400 um off it, and SLSQP from there did not always close the last micrometre
    # (the feasibility test): on the UR3 it never did, and the plan kept the line.
    starts = [_polish(problem, x0, target) for x0 in starts]
    with columns_in_parallel(problem, workers):
        for x0 in starts:
            _descend(problem, x0, x_line, scale, (t_min, t_max), iterations, dt)
    line_ok = problem.evaluate(x_line)["margins"].min() >= 0.0
    improved = problem.best is not None and (less((problem.best[1],), (r_line,)) or not line_ok)  # a tie: the line
    best = _polish(problem, problem.best[0], target) if improved and problem.best is not None else x_line
    final = problem.evaluate(best)
    motion = problem.trajectory(best)
    torque, speed = torque_over_limit(arm, motion), speed_over_limit(arm, motion)
    params = {"predicted_r95_m": final["r95"], "predicted_r95_line_m": r_line, "hit_time": float(best[0]),
              "line_hit_time": hit_index * dt, "hit_speed_m_s": final["hit_speed"], "brake_time": float(best[-1]),
              "window": [t_min, t_max], "peak_torque_over_limit": torque, "peak_speed_over_limit": speed,
              "bumps": bumps, "kept_the_line": best is x_line, "evaluations": problem.evaluations}
    status = "over_limits" if max(torque, speed) > 1.0 + 1e-9 else "ok"
    return motion.replace(status=status, params=params, hit_time=float(best[0]))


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


#: How close the slowest line's predicted spread must be to the best line's for a second start.
SLOW_START_RATIO = 2.0
#: The hit time of the early start, a share of the best-timed line's.
EARLY_START_SHARE = 0.7


def _descend(problem: _Problem, x0: np.ndarray, x_line: np.ndarray, scale: np.ndarray, window: tuple[float, float],
             iterations: int, dt: float) -> None:
    """SLSQP's two stages from start ``x0``; the best feasible decisions they pass are in ``problem``."""
    t_min, t_max = window
    lower, upper = np.full(x0.size, -np.inf), np.full(x0.size, np.inf)
    lower[0], upper[0] = t_min, t_max
    lower[-1], upper[-1] = 4 * dt, max(4 * dt, 2.0 * x0[-1], 2.0 * x_line[-1])
    # 1: everything free, the limits held with a margin that SLSQP's last steps may use up
    problem.best_free = None
    x = _solve(problem, x0, scale, lower, upper, iterations, margin=0.01)
    if problem.best_free is not None:  # SLSQP's last iterate may be outside a limit, or worse
        x = problem.best_free[0].copy()
    # 2: the hit time rounded to a control sample and held, the rest polished back within the limits
    x[0] = float(np.clip(round(x[0] / dt) * dt, t_min, t_max))
    lower[0] = upper[0] = x[0]
    _solve(problem, x, scale, lower, upper, max(10, iterations // 4), margin=0.002)


def _solve(problem: _Problem, x0: np.ndarray, scale: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           iterations: int, margin: float) -> np.ndarray:
    """SLSQP (`sfcore.planning.slsqp`, in a fixed order) from ``x0`` on the variables whose
    bounds differ (the others held), the objective ``log r95``, the limits held with ``margin``;
    returns where it ended (the best feasible point it passed is in ``problem.best``).
    """
    free = lower < upper
    r0 = problem.evaluate(x0)["r95"]
    if not np.isfinite(r0):  # no prediction to descend from (it diverged there)
        return x0.copy()

    def full(y: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] = y * scale[free]
        return x

    def scaled(out: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.array([math.log(min(out["r95"], 1e6 * r0) / r0)]), out["at_ball"] * 1e3, out["margins"] - margin)

    def values(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return scaled(problem.evaluate(full(y)))

    def values_many(ys: list[np.ndarray]) -> list[tuple[np.ndarray, ...]]:
        return [scaled(out) for out in problem.evaluate_many([full(y) for y in ys])]

    return full(minimise(values, x0[free] / scale[free], lower[free] / scale[free], upper[free] / scale[free],
                         iterations, values_many=values_many))


def _polish(problem: _Problem, x: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``x`` with its hit posture moved back onto the ball after the hit time was rounded (a few
    Gauss-Newton steps on ``FK(q_h) = ball``, least change).
    """
    n = problem.layout.n
    x = x.copy()
    for _ in range(5):
        q_h = x[1:1 + n]
        error = problem.arm.position(q_h) - target
        if norm(error) < 1e-10:
            break
        jac = problem.arm.jacobian(q_h)  # the least-norm step, in a fixed order (sfcore.fixed_order)
        x[1:1 + n] = q_h - matmul(jac.T, solve(matmul(jac, jac.T), error))
    return x


