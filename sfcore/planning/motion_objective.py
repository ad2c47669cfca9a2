"""The best motion's problem (`sfcore.planning.best_motion`): the predicted r95 of a decision
vector of its family (`sfcore.planning.motion_family`) and its constraints' margins, each
evaluated once (cached), the best feasible decisions seen kept; and the projection of a
decision's hit posture onto the ball.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control import Controller
from ..exceptions import SfcoreError
from ..fixed_order import matmul, norm, solve
from ..integration import hold_factor
from ..limits import velocity_limits
from ..model import Arm
from ..noise import NoiseModel
from ..passing import Pass
from ..prediction import propagate_covariance
from ..trajectory import Trajectory
from .best_timed import euler_torques, tip_velocities
from .gradient_workers import compute_in_worker
from .motion_family import Layout, joint_positions
from .motion_gradient import gradients
from .slsqp import STEP

#: A decision's motion as the Euler step plays it: ``t, q, v, a, tau`` ``(T, ·)`` and its hit time [s].
Played = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]


class MotionProblem:
    """The objective and the constraints of one plan, each evaluated once per decision vector."""

    def __init__(self, arm: Arm, q0: np.ndarray, target: np.ndarray, layout: Layout, dt: float,
                 variance: np.ndarray, period: float, controller: Controller | None, noise: NoiseModel | None,
                 share: float, hit_speed: tuple[float, float] | None, run_up: float | None = None):
        self.arm, self.q0, self.target, self.layout, self.dt = arm, q0, target, layout, dt
        self.run_up = run_up  # with the start free: the end point's shortest path into the ball [m]
        self.variance, self.period, self.controller, self.noise, self.share = variance, period, controller, noise, share
        self.effort = np.where(arm.effort_limits > 0, arm.effort_limits, np.inf)
        self.speed = np.where(velocity_limits(arm) > 0, velocity_limits(arm), np.inf)
        self.lower, self.upper = arm.lower_limits, arm.upper_limits
        self.hit_speed = hit_speed
        self.best: tuple[np.ndarray, float] | None = None  # the best feasible decision, its hit on a sample
        self.best_free: tuple[np.ndarray, float] | None = None  # the best feasible one at any hit time
        self.milestones: list[tuple[np.ndarray, float]] = []  # feasible ones, each under half the last's r95
        self.evaluations = 0
        self.adjoint = True  # the objective's gradient by the adjoint where it applies (`gradient`), else differences
        self.adjoint_gradients = self.differenced_gradients = 0
        self.pool: Any = None  # the processes that compute a gradient's points (`gradient_workers`)
        self._cache: dict[bytes, dict[str, Any]] = {}

    def trajectory(self, x: np.ndarray) -> Trajectory:
        """The motion of decision ``x``, its torques and rates as the Euler step plays it."""
        return self._motion(*self.played(x), 0, None)

    def played(self, x: np.ndarray) -> Played:
        """``t, q, v, a, tau`` ``(T, ·)`` and the hit time of decision ``x``'s motion, without its end point."""
        t, q, hit_time = joint_positions(self.q0, x, self.layout, self.dt)
        v, a, tau = euler_torques(self.arm, q, self.dt)  # retraced exactly without noise
        return t, q, v, a, tau, hit_time

    def _motion(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau: np.ndarray, hit_time: float,
                first: int, last: int | None) -> Trajectory:
        """Samples ``first .. last - 1`` of a played motion as a `Trajectory`, its end point computed
        for them alone (the objective predicts from a window of the motion), its clock from 0 at
        ``first``.
        """
        rows = slice(first, last)
        q, v = q[rows], v[rows]
        return Trajectory(t=t[rows] - t[first] if first else t[rows], q=q, v=v, a=a[rows], tau=tau[rows],
                          p=self.arm.position_batch(q), p_dot=tip_velocities(self.arm, q, v), dt=self.dt,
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

    def gradient(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``∂r95/∂x`` ``(size,)`` by the adjoint and the margins' Jacobian ``(c, size)``
        (`sfcore.planning.motion_gradient.gradients`), the first checked along one direction against
        a forward difference of the prediction itself; None where it does not apply or the check
        fails (a diverged, ill-conditioned prediction, whose pass a small change of its covariance
        turns indefinite: TALOS' arm's first lines, r95 ~10^11 m): then the caller differences
        every variable, as without it. `adjoint_gradients` and `differenced_gradients` count the two.
        """
        found = gradients(self, x)
        r95 = self.evaluate(x)["r95"]
        if found is not None and math.isfinite(r95):
            steps = STEP * np.maximum(1.0, np.abs(x)) * _CHECK_SIGNS[np.arange(x.size) % _CHECK_SIGNS.size]
            k = int(np.floor(float(x[0]) / self.dt + 1e-9))
            if int(np.floor((float(x[0]) + steps[0]) / self.dt + 1e-9)) != k:
                steps[0] = -steps[0]  # the hit time within its sample, as the gradient's own difference
            moved = x + steps
            self.evaluations += 1
            change = self.compute(moved)["r95"] - r95  # not recorded: off the ball by the step
            predicted = float(matmul(found[1], moved - x))
            # relative to the sum of its terms' sizes, not to the sum: near a stationary point the
            # slope along the check cancels, and an error of 1e-3 of the smallest ones' would fail
            # it (the xArm7's start-free plan under computed torque: a third of its gradients
            # 1.001-1.004 times the difference along it, which agreed with itself to 1e-5 at
            # half, twice and four times the step)
            terms = float(matmul(np.abs(found[1]), np.abs(moved - x)))
            if abs(change - predicted) <= GRADIENT_CHECK * max(abs(change), terms, 1e-12 * r95):
                self.adjoint_gradients += 1
                return found[1], found[2]
        self.differenced_gradients += 1
        return None

    def compute(self, x: np.ndarray) -> dict[str, Any]:
        """What `evaluate` returns for ``x``, computed (no cache, nothing recorded)."""
        played = self.played(x)
        _, q, v, _, tau, _ = played
        _, q_h, v_h, a_h, *_ = self.layout.split(x)
        speed = norm(matmul(self.arm.jacobian(q_h), v_h))
        margins = [1.0 - np.abs(tau).max(axis=0) / self.effort,
                   1.0 - np.abs(v).max(axis=0) / self.speed,
                   np.where(np.isfinite(self.lower), q.min(axis=0) - self.lower, 1.0),
                   np.where(np.isfinite(self.upper), self.upper - q.max(axis=0), 1.0)]
        if self.hit_speed is not None:
            margins.append(np.array([speed - self.hit_speed[0], self.hit_speed[1] - speed]))
        if self.run_up is not None:  # the end point up to the sample after the hit
            k = min(int(np.floor(float(x[0]) / self.dt + 1e-9)), q.shape[0] - 2)
            margins.append(np.array([path_length(self.arm.position_batch(q[:k + 2]), float(x[0]), self.dt)
                                     / self.run_up - 1.0]))
        return {"at_ball": self.arm.position(q_h) - self.target, "hit_speed": speed, "margins": np.concatenate(margins),
                "r95": self.r95(played, float(x[0]), (q_h, v_h, a_h))}

    def _record(self, x: np.ndarray, out: dict[str, Any]) -> None:
        """Keep ``x`` as `best_free` / `best` if it is feasible and better than those so far."""
        feasible = out["margins"].min() >= 0.0 and np.abs(out["at_ball"]).max() <= 1e-6
        if feasible and (self.best_free is None or out["r95"] < self.best_free[1] - 1e-12):
            self.best_free = (x.copy(), out["r95"])
            if not self.milestones or out["r95"] < MILESTONE_SHARE * self.milestones[-1][1]:
                self.milestones.append((x.copy(), out["r95"]))
        on_grid = abs(x[0] / self.dt - round(x[0] / self.dt)) < 1e-9
        if feasible and on_grid and (self.best is None or out["r95"] < self.best[1] - 1e-12):
            self.best = (x.copy(), out["r95"])

    def r95(self, played: Played, hit_time: float,
            hit_state: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
        """The predicted r95 [m] of the pass (`sfcore.passing.Pass`: where each trial crosses the
        ball, to second order in its error): the state's covariance interpolated between the
        samples either side of ``hit_time``, so that it is continuous in the hit time, mapped to
        the end point's error and its rate at the decision's hit state ``(q_h, q̇_h, q̈_h)``.
        """
        t, q, v, a, tau, motion_hit = played
        k = min(int(np.floor(hit_time / self.dt + 1e-9)), q.shape[0] - 2)
        # the motion after the hit does not count, unless the controller looks ahead
        last = k + 2 if self.controller is None or not self.controller.looks_ahead else None
        first = self.window_start(k)
        window = self._motion(t, q, v, a, tau, motion_hit, first, last)
        try:
            prediction = propagate_covariance(self.arm, window, self.variance, period=self.period,
                                              controller=self.controller, noise=self.noise)
        except SfcoreError:
            return float("inf")
        w = hit_time / self.dt - k
        state = (1 - w) * prediction.state_covariance[k - first] + w * prediction.state_covariance[k + 1 - first]
        at_hit = self.hit_terms(*hit_state)
        return float("inf") if at_hit is None else self.pass_radius(matmul(matmul(at_hit[0], state), at_hit[0].T),
                                                                    *at_hit[1:])

    def hit_terms(self, q_h: np.ndarray, v_h: np.ndarray,
                  a_h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """What maps the state's error to the pass at the hit state ``(q_h, q̇_h, q̈_h)``: the
        rates ``(e, ė)`` of ``(δq, δv)`` ``(2m, 2n)``, the end point's velocity and acceleration
        ``(m,)``; None where it is at rest (no pass).
        """
        jac = self.arm.jacobian(q_h)
        velocity = matmul(jac, v_h[:, None])[:, 0]
        if norm(velocity) < 1e-9:
            return None
        acceleration = matmul(jac, a_h[:, None])[:, 0] + self.arm.jacobian_dot_v(q_h, v_h)
        rates = np.block([[jac, np.zeros_like(jac)], [self.arm.velocity_jacobian(q_h, v_h), jac]])  # (e, ė) of (δq, δv)
        return rates, velocity, acceleration

    def pass_radius(self, covariance: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> float:
        """The pass's r95 [m] (`sfcore.passing.Pass`) of the error's covariance ``(e, ė)`` ``(2m, 2m)``
        at the hit; infinite where the prediction diverged.
        """
        try:
            return Pass(covariance, velocity, acceleration).radius(self.share)
        except SfcoreError:  # the prediction diverged: no candidate
            return float("inf")

    def window_start(self, k: int) -> int:
        """The first sample the covariance at sample ``k`` still depends on: that many control
        periods before it that the closed loop has forgotten an error (`Controller.memory_steps`,
        computed torque's ``|F^N| < 1e-8``, so the covariance from zero there is the whole
        motion's to about 1e-16 of it), on a noise period's start; 0 where the loop's memory is
        not known. A slow hit under computed torque at 5 Hz (the UR5's best motion, 2 s) is then
        predicted from 0.76 s of it, not 2 s.
        """
        memory = None if self.controller is None else self.controller.memory_steps(self.dt)
        if memory is None or k <= memory:
            return 0
        hold = hold_factor(self.dt, self.period)
        return (k - memory) // hold * hold


#: How far the adjoint gradient's change along its check direction may be from the prediction's
#: own forward difference, relative to the larger of that change and the sum of the gradient's
#: terms' sizes along it (where they agree they agree to about 1e-7 of it, the differences'
#: truncation, and 1e-3 of the change where its terms cancel near a stationary point; where the
#: pass is ill-conditioned, by a factor of 10 or more).
GRADIENT_CHECK = 1e-3
#: The check direction's signs, a fixed pattern (no random state: the same check everywhere).
_CHECK_SIGNS = np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, -1.0, 1.0, 1.0])

#: A feasible decision is a milestone when its predicted r95 is under this share of the last
#: one's: the way down, for the sampled check (`sfcore.planning.sampled_check`), a few per plan.
MILESTONE_SHARE = 0.5


def path_length(p: np.ndarray, hit_time: float, dt: float) -> float:
    """The end point's path length [m] from the start to the sample before ``hit_time``, plus
    the share of the next step (continuous in the hit time); an exactly rounded sum.
    """
    step = np.diff(p, axis=0)
    lengths = np.sqrt(sum(step[:, i] * step[:, i] for i in range(p.shape[1])))
    k = min(int(np.floor(hit_time / dt + 1e-9)), lengths.size - 1)
    return math.fsum(lengths[:k]) + (hit_time / dt - k) * float(lengths[k])


def onto_ball(problem: MotionProblem, x: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``x`` with its hit posture moved onto the ball (a few Gauss-Newton steps on
    ``FK(q_h) = ball``, least change); off it still if they do not reach it.
    """
    n = problem.layout.n
    x = x.copy()
    for _ in range(8):
        q_h = x[1:1 + n]
        error = problem.arm.position(q_h) - target
        if norm(error) < 1e-10:
            break
        jac = problem.arm.jacobian(q_h)  # the least-norm step, in a fixed order (sfcore.fixed_order)
        x[1:1 + n] = q_h - matmul(jac.T, solve(matmul(jac, jac.T), error))
    return x


