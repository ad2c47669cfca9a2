"""The linearised arm of the paper's section II: A, B, C of eq. (5) at a rest posture."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .model import Arm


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


def linearize(arm: Arm, q: object) -> LinearModel:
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
    q = arm.check_q(q)
    n, m = arm.n, arm.m
    m_inv = np.linalg.inv(arm.mass(q))
    m_inv = 0.5 * (m_inv + m_inv.T)
    a_mat = np.zeros((2 * n, 2 * n))
    a_mat[:n, n:] = np.eye(n)
    a_mat[n:, :n] = -m_inv @ arm.gravity_jacobian(q)
    b_mat = np.zeros((2 * n, n))
    b_mat[n:] = m_inv
    c_mat = np.zeros((m, 2 * n))
    c_mat[:, :n] = arm.jacobian(q)
    return LinearModel(a_mat, b_mat, c_mat)
