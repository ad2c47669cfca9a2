r"""The gradient of the best motion's predicted r95 (`sfcore.planning.motion_objective`) with
respect to its decision, by the adjoint of the covariance recursion
(`sfcore.covariance_adjoint`) instead of a prediction per variable.

The r95 of decision ``x`` is a chain: the joint samples ``q_k(x)`` (`motion_family`), their
Euler rates ``z_k = (q_k, q̇_k, q̈_k)``, each step's linearisation and noise (functions of the
inverse dynamics' derivatives ``θ_k = (∂RNEA/∂q, ∂RNEA/∂v, M)`` at ``z_k``, and of the nominal
torque), the state covariances ``P_k``, and the pass at the hit (`sfcore.passing.Pass`).
Backwards along it: the pass's derivative in the error's covariance at the hit and in the hit
state by forward differences (a few dozen radii, no prediction); the recursion's adjoint (one
backward pass); ``θ``'s own derivatives in each ``z_k`` by forward differences, ``n`` moves in
``q`` and ``n`` in ``q̇`` a sample in compiled batches (the rest by the symmetry of the mixed
partials); the Euler rates' differences back to ``q_k``; and ``∂q_k/∂x`` by differences of the
polynomials. A forward-difference gradient predicts the whole motion once per variable
(``3n + nK + 2``, and ``n`` more with the start free); this one costs about ``1.3 n`` motions'
RNEA derivatives and two recursions. Feed-forward (constant or signal-dependent noise) and
under a loop that cancels the arm (computed torque); any other feedback gets None, and the plan
differences.
"""

from __future__ import annotations

import math

import numpy as np

from ..aba_derivatives import rnea_derivatives_batch, velocity_derivatives_batch
from ..covariance_adjoint import contracted_differences, noise_backward, noise_forward, swapped_differences
from ..exceptions import SfcoreError
from ..fixed_order import matmul, symmetric_eigen
from ..integration import hold_factor
from ..linearization import Linearisation
from ..model import Arm
from ..noise import noise_terms
from ..passing import Pass
from ..prediction import cancelling_gains
from .margin_gradient import margin_weights
from .motion_family import joint_positions_at
from .slsqp import STEP


def r95_gradient(problem, x: np.ndarray) -> tuple[float, np.ndarray] | None:  # type: ignore[no-untyped-def]
    """The predicted r95 [m] of decision ``x`` (this module's own forward pass; the same as
    ``problem.evaluate(x)["r95"]`` to rounding) and its gradient ``(size,)`` [m per unit of each
    entry]; None where this gradient does not apply (a feedback other than one that cancels the
    arm, `sfcore.control.Controller.cancelled_error_gains`) or the r95 is not finite (no gradient
    to follow).

    Args:
        problem: A `sfcore.planning.motion_objective.MotionProblem`.
        x: A decision of its layout, shape ``(size,)``.
    """
    found = _r95_weights(problem, x, problem.played(x))
    if found is None:
        return None
    r95, g_q, direct, k = found
    return r95, direct + _through_samples(problem, x, g_q[None], k)[0]


def gradients(problem, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray] | None:  # type: ignore[no-untyped-def]
    """`r95_gradient` and the constraints' Jacobian ``(c, size)`` (`MotionProblem.compute`'s
    margins, `sfcore.planning.margin_gradient`), the positions differenced once for both; None
    where `r95_gradient` is.
    """
    played = problem.played(x)
    found = _r95_weights(problem, x, played)
    if found is None:
        return None
    r95, g_q, direct, k = found
    _, q, v, _, tau, _ = played
    on_q, by_margin = margin_weights(problem, x, q, v, tau)
    weights = np.zeros((1 + on_q.shape[0], q.shape[0], q.shape[1]))
    weights[0, :k + 2], weights[1:] = g_q, on_q
    jac = _through_samples(problem, x, weights, k)
    return r95, jac[0] + direct, jac[1:] + by_margin


def _r95_weights(problem, x: np.ndarray,  # type: ignore[no-untyped-def]
                 played: tuple) -> tuple[float, np.ndarray, np.ndarray, int] | None:  # type: ignore[type-arg]
    """The r95 [m] of ``x``, its weights on the motion's samples ``q_0 .. q_{k+1}`` ``(k + 2, n)``
    (``k`` the hit's sample), on ``x`` directly ``(size,)``, and ``k``; None where it has none.
    """
    arm, dt, layout, n = problem.arm, problem.dt, problem.layout, problem.arm.n
    controller = problem.controller
    cancelled = None
    if controller is not None and controller.feeds_back:
        cancelled = cancelling_gains(controller, n, dt)
        if cancelled is None or controller.looks_ahead:
            return None
    t, q, v, a, tau, _ = played
    hit_time = float(x[0])
    k = min(int(np.floor(hit_time / dt + 1e-9)), q.shape[0] - 2)
    first = problem.window_start(k)  # the window the objective predicts from, as `MotionProblem.r95`
    rows = slice(first, k + 1)  # its linearised steps; the state at k + 1 is its last
    steps = k + 1 - first
    variance, fraction = noise_terms(n, problem.variance, problem.noise)
    signal = fraction is not None
    share = np.zeros(n) if fraction is None else np.asarray(fraction, dtype=float)
    hold = hold_factor(dt, problem.period)
    if cancelled is None:
        terms = _Terms.feedforward(arm, q[rows], v[rows], a[rows], tau[rows], dt)
    else:
        terms = _Terms.cancelled(arm, q[rows], v[rows], a[rows], dt, *cancelled)
    torque = np.ascontiguousarray(tau[rows])
    top, hat, last, spread = noise_forward(terms.a_mat, terms.b_mat, terms.gains, np.sqrt(variance), share, torque,
                                           signal, hold)
    s = 2 * n
    before, after = hat[k - first, :s, :s], last[:s, :s]
    _, q_h, v_h, a_h, *_ = layout.split(x)
    at_hit = problem.hit_terms(q_h, v_h, a_h)
    if at_hit is None:
        return None
    w = hit_time / dt - k
    r95, direct, weight = _pass_derivatives(problem, x, before, after, at_hit, w, k)
    if not math.isfinite(r95):
        return None
    weights = np.zeros((steps + 1, s, s))
    weights[k - first], weights[steps] = (1.0 - w) * weight, w * weight
    w_a, w_b, w_gain, w_tau = noise_backward(top, hat, spread, terms.b_mat, terms.gains, share, torque, signal, hold,
                                             weights)
    g_q_z, g_v_z, g_a_z = terms.state_derivatives(arm, terms.weights(w_a, w_b, w_gain, dt))
    # the nominal torque τ = RNEA(q, v, q̈), which the noise's command share reads
    g_q, g_v = np.zeros((k + 2, n)), np.zeros((k + 2, n))
    g_q[rows] = g_q_z + matmul(w_tau[:, None, :], terms.dtau_dq)[:, 0]
    g_v[rows] = g_v_z + matmul(w_tau[:, None, :], terms.dtau_dv)[:, 0]
    g_a = matmul(terms.mass, w_tau[:, :, None])[:, :, 0] + g_a_z  # M symmetric
    g_v[first + 1:k + 2] += g_a / dt  # a_j = (v_{j+1} - v_j) / dt
    g_v[rows] -= g_a / dt
    g_q[1:] += g_v[1:] / dt  # v_j = (q_j - q_{j-1}) / dt, v_0 = 0
    g_q[:-1] -= g_v[1:] / dt
    return r95, g_q, direct, k


class _Terms:
    """One window's step terms for `noise_forward` (``A_k``, ``B_k``, ``K_k``) and how a weight on
    them is a weight on each sample's state ``z_k = (q_k, q̇_k, q̈_k)``. Both loops' terms are
    functions of the inverse dynamics' ``θ = (∂RNEA/∂q, ∂RNEA/∂v, M)`` there: feed-forward ``A`` and
    ``B`` of ``(a_q, a_v, M⁻¹) = (-M⁻¹ ∂RNEA/∂q, -M⁻¹ ∂RNEA/∂v, M⁻¹)`` (the nominal torque being the
    RNEA's at ``z_k``), computed torque's gains of ``θ`` directly. ``dtau_dq``, ``dtau_dv``,
    ``mass`` and ``m_inv`` are ``θ`` and ``M⁻¹`` at the window's samples.
    """

    def __init__(self, a_mat: np.ndarray, b_mat: np.ndarray, gains: np.ndarray, z: np.ndarray,
                 rnea: tuple[np.ndarray, ...], open_loop: tuple[np.ndarray, np.ndarray] | None,
                 gains_of: tuple[np.ndarray, np.ndarray] | None):
        self.a_mat, self.b_mat, self.gains, self.z = a_mat, b_mat, gains, z
        self.dtau_dq, self.dtau_dv, self.mass, self.m_inv = rnea
        self.open_loop = open_loop  # (a_q, a_v) feed-forward
        self.gains_of = gains_of  # (K_p, K_d) under computed torque

    @classmethod
    def feedforward(cls, arm: Arm, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau: np.ndarray, dt: float) -> _Terms:
        """The open loop's: ``A_k``, ``B_k`` of `sfcore.linearization.Linearisation`, no gains."""
        lin = Linearisation.along(arm, q, v, tau, dt)
        rnea = rnea_derivatives_batch(arm.dynamics, q, v, a, threads=arm.num_threads)
        gains = np.zeros((q.shape[0], arm.n, 2 * arm.n))
        return cls(lin.A, lin.B, gains, np.concatenate([q, v, a], axis=1), rnea, (lin.da_dq, lin.da_dv), None)

    @classmethod
    def cancelled(cls, arm: Arm, q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float, kp: np.ndarray,
                  kd: np.ndarray) -> _Terms:
        """Computed torque's (`sfcore.covariance.computed_torque_covariance`): every joint's
        error step, ``B = (dt² M⁻¹; dt M⁻¹)`` and the command's gains ``K = (M K_p - ∂τ/∂q, M K_d - ∂τ/∂v)``.
        """
        n = arm.n
        dtau_dq, dtau_dv, mass, m_inv = rnea = rnea_derivatives_batch(arm.dynamics, q, v, a, threads=arm.num_threads)
        step = np.zeros((2 * n, 2 * n))
        joints = np.arange(n)
        step[joints, joints], step[joints, n + joints] = 1.0 - dt * dt * kp, dt - dt * dt * kd
        step[n + joints, joints], step[n + joints, n + joints] = -dt * kp, 1.0 - dt * kd
        a_mat = np.ascontiguousarray(np.broadcast_to(step, (q.shape[0], 2 * n, 2 * n)))
        b_mat = np.concatenate([dt * dt * m_inv, dt * m_inv], axis=1)
        gains = np.concatenate([mass * kp - dtau_dq, mass * kd - dtau_dv], axis=2)
        return cls(a_mat, b_mat, gains, np.concatenate([q, v, a], axis=1), rnea, None, (kp, kd))

    def weights(self, w_a: np.ndarray, w_b: np.ndarray, w_gain: np.ndarray,
                dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``∂L/∂θ`` ``(K, n, n)`` each, of `noise_backward`'s weights on ``A_k``, ``B_k``, ``K_k``:
        feed-forward ``A = (I + dt² a_q, dt I + dt² a_v; dt a_q, I + dt a_v)``, under computed torque
        ``K = (M K_p - ∂τ/∂q, M K_d - ∂τ/∂v)``; ``B = (dt² M⁻¹; dt M⁻¹)`` both, ``M⁻¹``'s weight
        ``W`` being ``-M⁻¹ W M⁻¹`` on ``M``.
        """
        n = self.mass.shape[1]
        m_inv = self.m_inv
        by_m_inv = dt * dt * w_b[:, :n] + dt * w_b[:, n:]
        on_mass = -matmul(matmul(m_inv, by_m_inv), m_inv)
        if self.gains_of is None:  # a_q = -M⁻¹ ∂RNEA/∂q: ∂RNEA/∂q weighs -M⁻¹ W, M weighs -M⁻¹ W a_qᵀ
            a_q, a_v = self.open_loop  # type: ignore[misc]
            on_q = -matmul(m_inv, dt * dt * w_a[:, :n, :n] + dt * w_a[:, n:, :n])
            on_v = -matmul(m_inv, dt * dt * w_a[:, :n, n:] + dt * w_a[:, n:, n:])
            on_mass = on_mass + matmul(on_q, np.swapaxes(a_q, 1, 2)) + matmul(on_v, np.swapaxes(a_v, 1, 2))
            return on_q, on_v, on_mass
        kp, kd = self.gains_of
        return -w_gain[:, :, :n], -w_gain[:, :, n:], on_mass + w_gain[:, :, :n] * kp + w_gain[:, :, n:] * kd

    def state_derivatives(self, arm: Arm, weights: tuple[np.ndarray, np.ndarray, np.ndarray]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``∂L/∂z_k`` in ``q``, ``q̇`` and ``q̈`` ``(K, n)`` each: the weights times ``θ``'s forward
        differences, ``2n`` moved states a sample in two compiled batches. Every second derivative
        but one kind is read from ``θ``'s differences in ``q`` alone, the mixed partials being
        equal (`sfcore.covariance_adjoint.swapped_differences`): ``∂RNEA/∂q`` is linear in ``q̈`` by
        ``∂M/∂q`` and its ``q̇`` derivative is ``∂RNEA/∂v``'s in ``q``; ``M`` depends on ``q`` alone.
        What is left, ``∂²RNEA/∂v²``, takes ``n`` moves in ``q̇`` of ``∂RNEA/∂v`` alone.
        """
        count, n, z = self.z.shape[0], arm.n, self.z
        q, v, a = z[:, :n], z[:, n:2 * n], z[:, 2 * n:]
        entries = np.arange(n)

        def moves(part: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            each = np.repeat(part, n, axis=0).reshape(count, n, n)  # sample k's n moved copies
            each[:, entries, entries] += STEP * np.maximum(1.0, np.abs(part))
            return each.reshape(count * n, n), np.ascontiguousarray(each[:, entries, entries] - part)

        moved_q, q_steps = moves(q)
        moved_v, v_steps = moves(v)
        by_q = rnea_derivatives_batch(arm.dynamics, moved_q, np.repeat(v, n, axis=0), np.repeat(a, n, axis=0),
                                      threads=arm.num_threads)[:3]
        by_v = velocity_derivatives_batch(arm.dynamics, np.repeat(q, n, axis=0), moved_v, threads=arm.num_threads)
        on_q, on_v, on_mass = (np.ascontiguousarray(x) for x in weights)
        g_q = contracted_differences((on_q, on_v, on_mass), (self.dtau_dq, self.dtau_dv, self.mass), by_q, q_steps)
        g_v = (contracted_differences((on_v,), (self.dtau_dv,), (by_v,), v_steps)
               + swapped_differences(on_q, self.dtau_dv, by_q[1].reshape(count, n, n, n), q_steps))
        g_a = swapped_differences(on_q, self.mass, by_q[2].reshape(count, n, n, n), q_steps)
        return g_q, g_v, g_a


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
    spreads = symmetric_eigen(error)[0]
    if not spreads[0] > 0.0 or spreads[-1] > MAX_CONDITION * spreads[0]:
        return float("inf"), direct, weight  # a step of an entry would turn it indefinite: differences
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


def _through_samples(problem, x: np.ndarray, weights: np.ndarray, k: int) -> np.ndarray:  # type: ignore
    """``Σ_j weights[:, j] · ∂q_j/∂x`` ``(m, size)`` for weights ``(m, R, n)`` on the motion's
    first ``R`` samples, ``∂q_j/∂x`` by forward differences of the motion's polynomials at the
    samples with a weight (`motion_family.joint_positions_at`).
    """
    dt, layout = problem.dt, problem.layout
    samples = np.flatnonzero(np.any(weights != 0.0, axis=(0, 2)))
    out = np.zeros((weights.shape[0], x.size))
    if samples.size == 0:
        return out
    read = np.ascontiguousarray(weights[:, samples].reshape(weights.shape[0], -1))
    q = joint_positions_at(problem.q0, x, layout, dt, samples)

    def at(i: int, h: float) -> np.ndarray:
        moved = x.copy()
        moved[i] += h
        return joint_positions_at(problem.q0, moved, layout, dt, samples)

    timing = (0, layout.brake_index)  # the hit time and the brake: the positions' only nonlinear variables
    for i in range(x.size):
        # a wide step: the weights read the samples' Euler rates, second differences over dt that
        # turn a last bit of q into 1e-4 of a torque at sqrt(eps)'s step. The positions are linear
        # in every other variable (forward differences exact to rounding), polynomials in these two
        # (central differences, smooth far beyond the step)
        h = POSITION_STEP * max(1.0, abs(float(x[i])))
        crosses = [i == 0 and int(np.floor((x[0] + side) / dt + 1e-9)) != k for side in (h, -h)]
        if i not in timing:
            change = (at(i, h) - q) / h
        elif not any(crosses):
            change = (at(i, h) - at(i, -h)) / (2.0 * h)
        else:  # the hit time on the side that keeps its sample
            side = -h if crosses[0] else h
            change = (at(i, side) - q) / side
        out[:, i] = matmul(read, change.ravel())
    return out


#: The largest condition number of the error's covariance at the hit whose pass is differenced
#: entry by entry (`_pass_derivatives`): a relative step of sqrt(eps) times it must stay well below
#: 1. Beyond it (a diverged prediction: TALOS' arm's first lines, 10^11 m along the path and
#: millimetres across, numerically singular) the plan differences every variable instead.
MAX_CONDITION = 1e6
#: The relative step of the positions' central differences (`_through_samples`).
POSITION_STEP = 1e-5
