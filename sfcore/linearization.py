"""The linearised arm of the paper's section II: A, B, C of eq. (5) at a rest posture.

`posture_terms` evaluates, in one pass of Pinocchio, everything that the linear model and
the planner need at one posture (end point, Jacobian, inertia, gravity and its derivative);
`linearize` assembles A, B, C from it. The planner calls `posture_terms` once per
control period and hands the same terms to every consumer (N, the Gramian, the torque).

Along a trajectory, `Linearisation` is the simulator's discrete step linearised at every sample
(for the prediction and the controllers), and `closed_loop_step` its closed loop under a
(delayed) state feedback.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .aba_derivatives import aba_derivatives_batch
from .exceptions import InvalidInputError
from .fixed_order import cholesky_into, cholesky_solve_into, product
from .model import Arm


class PostureTerms(NamedTuple):
    """The arm's kinematic and static terms at one posture.

    Attributes:
        p: End point ``f(q)``, shape ``(m,)`` [m].
        jacobian: ``J = df/dq``, shape ``(m, n)`` [m/rad].
        mass: ``M(q)``, shape ``(n, n)`` [kg m^2], symmetric.
        gravity: ``g(q)``, shape ``(n,)`` [N m].
        gravity_jacobian: ``G = dg/dq``, shape ``(n, n)`` [N m/rad].
    """

    p: np.ndarray
    jacobian: np.ndarray
    mass: np.ndarray
    gravity: np.ndarray
    gravity_jacobian: np.ndarray


@functools.lru_cache(maxsize=16)
def _lower_triangle(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(n, -1)


def posture_terms(arm: Arm, q: ArrayLike, check: bool = True) -> PostureTerms:
    """Evaluate `PostureTerms` at ``q`` with one forward-kinematics pass.

    Args:
        arm: The arm.
        q: Posture, shape ``(n,)`` [rad or m].
        check: Validate ``q`` (internal loops that built ``q`` themselves pass False).
    """
    q_arr = arm.check_q(q) if check else np.asarray(q)
    model, data = arm.model, arm.data
    q_pin = arm.pin_q(q_arr)
    pin.computeJointJacobians(model, data, q_pin)  # runs the forward kinematics too
    p_world = pin.updateFramePlacement(model, data, arm.tip_id).translation
    rows = list(arm.axes_index)
    jac = pin.getFrameJacobian(model, data, arm.tip_id, pin.LOCAL_WORLD_ALIGNED)[:3][rows]
    mass = np.array(pin.crba(model, data, q_pin))  # Pinocchio fills the upper triangle
    lower = _lower_triangle(mass.shape[0])
    mass[lower] = mass.T[lower]
    gravity = pin.computeGeneralizedGravity(model, data, q_pin).copy()
    gravity_jacobian = np.array(pin.computeGeneralizedGravityDerivatives(model, data, q_pin))
    return PostureTerms(np.array(p_world)[rows], np.array(jac), mass, gravity, gravity_jacobian)


class LinearModel(NamedTuple):
    """State-space model of eq. (3)-(5), linearised at a posture at rest (q̇ = q̈ = 0).

    The state is ``x = [δq, δq̇]`` (``2n``), the input ``δτ`` (``n``), the output ``δp`` (``m``).

    Attributes:
        A: State matrix ``[[0, I], [-M^-1 G, 0]]``, shape ``(2n, 2n)`` [1/s, 1/s^2].
        B: Input matrix ``[[0], [M^-1]]``, shape ``(2n, n)`` [1/(kg m^2)].
        C: Output matrix ``[J, 0]``, shape ``(m, 2n)`` [m/rad].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray


def linear_model(terms: PostureTerms) -> LinearModel:
    """Assemble eq. (5) from the terms at a posture; see `linearize`."""
    n = terms.mass.shape[0]
    m_inv = np.linalg.inv(terms.mass)
    m_inv = 0.5 * (m_inv + m_inv.T)
    a_mat = np.zeros((2 * n, 2 * n))
    a_mat[:n, n:] = np.eye(n)
    a_mat[n:, :n] = -m_inv @ terms.gravity_jacobian
    b_mat = np.zeros((2 * n, n))
    b_mat[n:] = m_inv
    c_mat = np.zeros((terms.jacobian.shape[0], 2 * n))
    c_mat[:, :n] = terms.jacobian
    return LinearModel(a_mat, b_mat, c_mat)


def closed_loop(lin: LinearModel, gain: np.ndarray) -> LinearModel:
    """The rest posture's model under the state feedback ``δτ = -K δx + w``: ``(A - B K, B, C)``.

    The noise still enters at the torque, through ``B``, so the closed loop's output
    controllability matrix and Gramian (`sfcore.controllability`) tell where the noise moves the
    end point *with* the feedback, beside the open loop's N of eq. (7).

    Args:
        lin: The open-loop model of eq. (5).
        gain: ``K``, shape ``(n, 2n)`` [N m/rad, N m s/rad] (`sfcore.control.Controller.rest_gain`).
    """
    a_mat, b_mat, c_mat = lin
    return LinearModel(a_mat - b_mat @ np.asarray(gain, dtype=float), b_mat, c_mat)


def linearize(arm: Arm, q: ArrayLike) -> LinearModel:
    """Linearise the arm's dynamics, eq. (1)-(2), about the rest posture ``q``: eq. (5).

    Linearising ``M q̈ + h(q, q̇) + g(q) = τ`` at ``q̇ = 0`` leaves ``M δq̈ + G δq = δτ``
    (h is quadratic in q̇, so its first-order term vanishes), with ``G = ∂g/∂q`` from
    Pinocchio's gravity derivatives and ``J = ∂f/∂q`` the tip Jacobian.

    Args:
        arm: The arm.
        q: Rest posture, shape ``(n,)`` [rad or m].

    Returns:
        The matrices A ``(2n, 2n)``, B ``(2n, n)``, C ``(m, 2n)``.
    """
    return linear_model(posture_terms(arm, q))


@dataclass(frozen=True, eq=False)
class Linearisation:
    """The simulator's Euler step linearised along a nominal, ``δx_{k+1} = A_k δx_k + B_k δτ_k``.

    Attributes:
        A: ``∂x_{k+1}/∂x_k``, shape ``(K, 2n, 2n)``, ``x = (q, v)``.
        B: ``∂x_{k+1}/∂τ_k``, shape ``(K, 2n, n)`` [s^2/(kg m^2), s/(kg m^2)].
        da_dq: ``∂q̈/∂q`` at each sample, shape ``(K, n, n)`` [1/s^2].
        da_dv: ``∂q̈/∂v``, shape ``(K, n, n)`` [1/s].
        m_inv: ``M⁻¹``, shape ``(K, n, n)`` [1/(kg m^2)].
    """

    A: np.ndarray
    B: np.ndarray
    da_dq: np.ndarray
    da_dv: np.ndarray
    m_inv: np.ndarray

    @classmethod
    def along(cls, arm: Arm, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float) -> Linearisation:
        """At the states ``(K, n)`` with torques ``(K, n)``, compiled (`sfcore.aba_derivatives`)."""
        da_dq, da_dv, m_inv = aba_derivatives_batch(arm.dynamics, q, v, tau, threads=arm.num_threads)
        count, n = q.shape
        eye = np.eye(n)
        a_mat = np.zeros((count, 2 * n, 2 * n))
        # v' = v + dt a(q, v, tau);  q' = q + dt v'
        a_mat[:, n:, :n] = dt * da_dq
        a_mat[:, n:, n:] = eye + dt * da_dv
        a_mat[:, :n, :n] = eye + dt * a_mat[:, n:, :n]
        a_mat[:, :n, n:] = dt * eye + dt * dt * da_dv
        b_mat = np.concatenate([dt * dt * m_inv, dt * m_inv], axis=1)
        return cls(a_mat, b_mat, da_dq, da_dv, m_inv)


def riccati_gains(a_mat: np.ndarray, b_mat: np.ndarray, q_mat: np.ndarray, r_mat: np.ndarray) -> np.ndarray:
    """Finite-horizon discrete LQR gains by the backward Riccati recursion, compiled, each product
    and solve in a fixed order (`sfcore.fixed_order`: LAPACK's solve moved the gains' last bit,
    and with them every LQR result, with the BLAS kernel).

    Args:
        a_mat: ``A_k``, shape ``(K, s, s)``.
        b_mat: ``B_k``, shape ``(K, s, n)``.
        q_mat: State weight ``Q``, shape ``(s, s)``, also the terminal cost.
        r_mat: Input weight ``R``, shape ``(n, n)``, positive definite.

    Returns:
        ``K_k``, shape ``(K, n, s)``: ``u_k = -K_k x_k``.

    Raises:
        InvalidInputError: ``R + Bᵀ S B`` is not positive definite at some step.
    """
    gains, ok = _riccati(np.ascontiguousarray(a_mat, dtype=float), np.ascontiguousarray(b_mat, dtype=float),
                         np.ascontiguousarray(q_mat, dtype=float), np.ascontiguousarray(r_mat, dtype=float))
    if not ok:
        raise InvalidInputError("LQR: R + B^T S B is not positive definite; give R positive definite (r > 0)")
    return gains


@numba.njit(cache=True, nogil=True)
def _riccati(a_mat: np.ndarray, b_mat: np.ndarray, q_mat: np.ndarray,
             r_mat: np.ndarray) -> tuple[np.ndarray, bool]:  # pragma: no cover - compiled
    count, s, n = a_mat.shape[0], a_mat.shape[1], b_mat.shape[2]
    gains = np.empty((count, n, s))
    cost = q_mat.copy()
    low = np.zeros((n, n))
    column = np.empty(n)
    solved = np.empty(n)
    for k in range(count - 1, -1, -1):
        a, b = a_mat[k], b_mat[k]
        sb = product(cost, b)  # S B (s, n)
        lhs = r_mat + product(np.ascontiguousarray(b.T), sb)
        rhs = product(np.ascontiguousarray(sb.T), a)  # Bᵀ S A (n, s)
        if not cholesky_into(lhs, low, 1e-14):
            return gains, False
        for j in range(s):
            column[:] = rhs[:, j]
            cholesky_solve_into(low, column, solved)
            gains[k, :, j] = solved
        cost = q_mat + product(product(np.ascontiguousarray(a.T), cost), a - product(b, gains[k]))
        cost = 0.5 * (cost + cost.T)
    return gains, True


def closed_loop_spectral_radius(a_mat: np.ndarray, b_mat: np.ndarray, gain: np.ndarray,
                                delay: int) -> tuple[float, complex]:
    """Largest eigenvalue modulus of ``x_{k+1} = A x_k - B K x_{k-d}`` (delayed states stacked).

    Returns:
        ``(|λ|_max, λ)``.
    """
    step = closed_loop_step(a_mat, b_mat, gain, delay)
    eig = np.linalg.eigvals(step)
    worst = int(np.argmax(np.abs(eig)))
    return float(np.abs(eig[worst])), complex(eig[worst])


def closed_loop_step(a_mat: np.ndarray, b_mat: np.ndarray, gain: np.ndarray, delay: int) -> np.ndarray:
    """The step of ``z_k = (x_k, x_{k-1}, ..., x_{k-d})`` under ``x_{k+1} = A x_k - B K x_{k-d}``.

    Args:
        a_mat: ``A``, shape ``(s, s)``.
        b_mat: ``B``, shape ``(s, n)``.
        gain: ``K``, shape ``(n, s)``.
        delay: ``d`` (0: ``A - B K``).

    Returns:
        Shape ``(s (d + 1), s (d + 1))``.
    """
    s = a_mat.shape[0]
    size = s * (delay + 1)
    step = np.zeros((size, size))
    step[:s, :s] = a_mat
    step[:s, delay * s:] -= b_mat @ gain
    for i in range(delay):
        step[(i + 1) * s:(i + 2) * s, i * s:(i + 1) * s] = np.eye(s)
    return step
