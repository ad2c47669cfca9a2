r"""The gradient of the best motion's predicted r95 (`sfcore.planning.motion_objective`) with
respect to its decision, by the adjoint of the covariance recursion
(`sfcore.covariance_adjoint`) instead of a prediction per variable.

The r95 of decision ``x`` is a chain: the joint samples ``q_k(x)`` (`motion_family`), their
Euler rates and RNEA torques ``z_k = (q_k, v_k, τ_k)``, each step's ABA derivatives and noise,
the state covariances ``P_k``, and the pass at the hit (`sfcore.passing.Pass`). Backwards along
it: the pass's derivative in the error's covariance at the hit and in the hit state by forward
differences (a few dozen radii, no prediction); the recursion's adjoint (one backward pass);
the ABA derivatives' own derivatives in each ``z_k`` by forward differences, ``3n`` per sample in
one compiled batch; the RNEA's derivatives and the Euler rates' differences back to ``q_k``; and
``∂q_k/∂x`` by forward differences of the polynomials. A forward-difference gradient predicts
the whole motion once per variable (``3n + nK + 2``, and ``n`` more with the start free); this
one, about ``3n`` motions' ABA derivatives and two recursions. Feed-forward only (constant or
signal-dependent noise); a controller that feeds back gets None, and the plan differences.
"""

from __future__ import annotations

import math

import numpy as np

from ..aba_derivatives import aba_derivatives_batch, rnea_derivatives_batch
from ..covariance_adjoint import contracted_differences, feedforward_backward, feedforward_forward
from ..exceptions import SfcoreError
from ..fixed_order import matmul
from ..integration import hold_factor
from ..linearization import Linearisation
from ..noise import noise_terms
from ..passing import Pass
from .motion_family import joint_positions
from .slsqp import STEP


def r95_gradient(problem, x: np.ndarray) -> tuple[float, np.ndarray] | None:  # type: ignore[no-untyped-def]
    """The predicted r95 [m] of decision ``x`` (this module's own forward pass; the same as
    ``problem.evaluate(x)["r95"]`` to rounding) and its gradient ``(size,)`` [m per unit of each
    entry]; None where this gradient does not apply (a controller that feeds back) or the r95
    is not finite (no gradient to follow).

    Args:
        problem: A `sfcore.planning.motion_objective.MotionProblem`.
        x: A decision of its layout, shape ``(size,)``.
    """
    if problem.controller is not None and problem.controller.feeds_back:
        return None
    arm, dt, layout, n = problem.arm, problem.dt, problem.layout, problem.arm.n
    t, q, v, a, tau, _ = problem._played(x)
    hit_time = float(x[0])
    k = min(int(np.floor(hit_time / dt + 1e-9)), q.shape[0] - 2)
    steps = k + 1  # the window's linearised steps, samples 0 .. k; the state at k + 1 is its last
    variance, fraction = noise_terms(n, problem.variance, problem.noise)
    hold = hold_factor(dt, problem.period)
    lin = Linearisation.along(arm, q[:steps], v[:steps], tau[:steps], dt)
    spread = _noise_spread(variance, fraction, tau[:steps])
    top, hat, last = feedforward_forward(lin.A, lin.B, spread, hold)
    s = 2 * n
    before, after = hat[k, :s, :s], last[:s, :s]
    _, q_h, v_h, a_h, *_ = layout.split(x)
    at_hit = problem.hit_terms(q_h, v_h, a_h)
    if at_hit is None:
        return None
    w = hit_time / dt - k
    r95, direct, weight = _pass_derivatives(problem, x, before, after, at_hit, w, k)
    if not math.isfinite(r95):
        return None
    weights = np.zeros((steps + 1, s, s))
    weights[k], weights[k + 1] = (1.0 - w) * weight, w * weight
    w_aq, w_av, w_minv, w_spread = feedforward_backward(top, hat, lin.B, spread, hold, dt, weights)
    g_z = _state_derivatives(arm, q[:steps], v[:steps], tau[:steps], (lin.da_dq, lin.da_dv, lin.m_inv),
                             (w_aq, w_av, w_minv))
    g_tau = g_z[:, 2 * n:]
    if fraction is not None:  # the command's share of the noise, c |τ|
        g_tau = g_tau + w_spread[:, np.arange(n), n + np.arange(n)] * fraction * np.sign(tau[:steps])
    dtau_dq, dtau_dv, mass, _ = rnea_derivatives_batch(arm.dynamics, q[:steps], v[:steps], a[:steps],
                                                       threads=arm.num_threads)
    g_q = np.zeros((steps + 1, n))
    g_v = np.zeros((steps + 1, n))
    g_q[:steps] = g_z[:, :n] + matmul(g_tau[:, None, :], dtau_dq)[:, 0]
    g_v[:steps] = g_z[:, n:2 * n] + matmul(g_tau[:, None, :], dtau_dv)[:, 0]
    g_a = matmul(mass, g_tau[:, :, None])[:, :, 0]  # M symmetric
    g_v[1:steps + 1] += g_a / dt  # a_k = (v_{k+1} - v_k) / dt
    g_v[:steps] -= g_a / dt
    g_q[1:] += g_v[1:] / dt  # v_k = (q_k - q_{k-1}) / dt, v_0 = 0
    g_q[:-1] -= g_v[1:] / dt
    return r95, direct + _through_samples(problem, x, q[:steps + 1], g_q, k)


def _noise_spread(variance: np.ndarray, fraction: np.ndarray | None, tau: np.ndarray) -> np.ndarray:
    """``S_k`` ``(K, n, d)`` of the torque noise ``w_k = S_k ε``: the floor's standard deviation,
    and with a signal-dependent share ``c |τ_k|`` beside it (as `sfcore.covariance.closed_loop_covariance`).
    """
    count, n = tau.shape
    spread = np.zeros((count, n, n if fraction is None else 2 * n))
    joints = np.arange(n)
    spread[:, joints, joints] = np.sqrt(variance)
    if fraction is not None:
        spread[:, joints, n + joints] = fraction * np.sqrt(tau**2)
    return spread


def _pass_derivatives(problem, x: np.ndarray, before: np.ndarray, after: np.ndarray,  # type: ignore[no-untyped-def]
                      at_hit: tuple[np.ndarray, np.ndarray, np.ndarray], w: float,
                      k: int) -> tuple[float, np.ndarray, np.ndarray]:
    """The r95 [m], its derivative in ``x`` with the state covariances either side of the hit
    held (the hit time's interpolation and the hit state's rates, ``(size,)``), and ``∂r95/∂P``
    of the interpolated state covariance ``(2n, 2n)``; r95 infinite where the pass is not
    differentiable here (the prediction diverged).

    r95 solves ``p(r95; θ) = share`` (`sfcore.passing.Pass.radius`), so its derivative in each of
    the pass's inputs ``θ`` (the error's covariance, the end point's velocity and acceleration) is
    ``-(∂p/∂θ) / (∂p/∂r)``: one probability of each moved pass at the same radius, by forward
    differences, instead of a root of each. The hit state enters through the pass's inputs alone,
    by differences of the kinematics.
    """
    n, dt = problem.arm.n, problem.dt
    rates, velocity, acceleration = at_hit
    state = (1 - w) * before + w * after
    error = matmul(matmul(rates, state), rates.T)
    r95 = problem.pass_radius(error, velocity, acceleration)
    direct = np.zeros(x.size)
    weight = np.zeros((2 * n, 2 * n))
    if not math.isfinite(r95) or r95 <= 0.0:
        return float("inf"), direct, weight
    share = Pass(error, velocity, acceleration).probability(r95)
    step = STEP * r95
    by_radius = (Pass(error, velocity, acceleration).probability(r95 + step) - share) / step
    if not by_radius > 0.0:
        return float("inf"), direct, weight

    def moved_radius(covariance: np.ndarray, moved_velocity: np.ndarray, moved_acceleration: np.ndarray) -> float:
        try:  # the radius moves by what the share moved, over the share's slope in the radius
            return -(Pass(covariance, moved_velocity, moved_acceleration).probability(r95) - share) / by_radius
        except SfcoreError:
            return float("nan")

    size = error.shape[0]
    by_error = np.zeros((size, size))
    for i in range(size):
        for j in range(i + 1):
            h = STEP * max(abs(error[i, j]), math.sqrt(abs(error[i, i] * error[j, j])), 1e-300)
            moved = error.copy()
            moved[i, j] += h
            if i != j:
                moved[j, i] += h
            slope = moved_radius(moved, velocity, acceleration) / h
            by_error[i, j] = by_error[j, i] = slope if i == j else 0.5 * slope
    by_motion = np.zeros((2, velocity.size))  # ∂r95/∂(velocity, acceleration)
    for row, vector in enumerate((velocity, acceleration)):
        for i in range(vector.size):
            h = STEP * max(1.0, abs(float(vector[i])))
            moved_vector = vector.copy()
            moved_vector[i] += h
            ends = (moved_vector, acceleration) if row == 0 else (velocity, moved_vector)
            by_motion[row, i] = moved_radius(error, *ends) / h
    if not (np.all(np.isfinite(by_error)) and np.all(np.isfinite(by_motion))):
        return float("inf"), direct, weight
    weight = matmul(matmul(rates.T, by_error), rates)
    by_rates = 2.0 * matmul(matmul(by_error, rates), state)  # C = R P Rᵀ
    direct[0] = float(matmul(weight.ravel(), (after - before).ravel())) / dt  # the interpolation's share
    for i in range(1, 1 + 3 * n):  # q_h, q̇_h, q̈_h through the pass's inputs
        h = _step(x, i, k, dt)
        moved_x = x.copy()
        moved_x[i] += h
        _, q_h, v_h, a_h, *_ = problem.layout.split(moved_x)
        terms = problem.hit_terms(q_h, v_h, a_h)
        if terms is None:
            return float("inf"), direct, weight
        direct[i] = (float(matmul(by_rates.ravel(), (terms[0] - rates).ravel()))
                     + float(matmul(by_motion[0], terms[1] - velocity))
                     + float(matmul(by_motion[1], terms[2] - acceleration))) / h
    return r95, direct, weight


def _step(x: np.ndarray, i: int, k: int, dt: float) -> float:
    """The forward difference's step of ``x[i]`` (`sfcore.planning.slsqp.STEP`, relative); for
    the hit time, backwards where forwards would cross into the next sample.
    """
    h = STEP * max(1.0, abs(float(x[i])))
    if i == 0 and int(np.floor((x[0] + h) / dt + 1e-9)) != k:
        h = -h
    return h


def _state_derivatives(arm, q: np.ndarray, v: np.ndarray, tau: np.ndarray,  # type: ignore[no-untyped-def]
                       base: tuple[np.ndarray, ...], weights: tuple[np.ndarray, ...]) -> np.ndarray:
    """``∂L/∂z_k``, ``z_k = (q_k, v_k, τ_k)`` ``(K, 3n)``: the weights on each sample's ABA
    derivatives ``(a_q, a_v, M⁻¹)`` times their forward differences in each entry of ``z_k``.
    """
    count, n = q.shape
    z = np.concatenate([q, v, tau], axis=1)
    steps = STEP * np.maximum(1.0, np.abs(z))
    each = np.repeat(z, 3 * n, axis=0).reshape(count, 3 * n, 3 * n)  # sample k's 3n moved copies
    joints = np.arange(3 * n)
    each[:, joints, joints] += steps
    steps = each[:, joints, joints] - z  # the steps the arithmetic took
    moved = each.reshape(count * 3 * n, 3 * n)
    derivatives = aba_derivatives_batch(arm.dynamics, moved[:, :n], moved[:, n:2 * n], moved[:, 2 * n:],
                                        threads=arm.num_threads)
    return contracted_differences(*weights, base, derivatives, steps)


def _through_samples(problem, x: np.ndarray, q: np.ndarray, g_q: np.ndarray,  # type: ignore[no-untyped-def]
                     k: int) -> np.ndarray:
    """``Σ_k g_q[k] · ∂q_k/∂x`` ``(size,)``, ``∂q_k/∂x`` by forward differences of the motion's
    polynomials (`motion_family.joint_positions`) over the samples ``q (k + 2, n)``.
    """
    out = np.zeros(x.size)
    rows = q.shape[0]
    for i in range(x.size):
        h = _step(x, i, k, problem.dt)
        moved = x.copy()
        moved[i] += h
        moved_q = joint_positions(problem.q0, moved, problem.layout, problem.dt)[1][:rows]
        out[i] = float(matmul(g_q.ravel(), (moved_q - q).ravel())) / h  # summed in order
    return out
