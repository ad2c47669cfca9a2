"""Inverse kinematics of the end point: damped least squares (Levenberg-Marquardt) on Pinocchio."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from .arguments import as_vector, positive_int, real_number
from .exceptions import IKConvergenceError, UnreachableError
from .model import Arm


def solve_ik(
    arm: Arm,
    target: ArrayLike,
    q_init: ArrayLike,
    *,
    tol: float = 1e-10,
    max_iter: int = 200,
    damping: float = 1e-6,
    label: str | Callable[[], str] = "",
) -> np.ndarray:
    """Find a posture whose end point is ``target``, starting from ``q_init``.

    Damped least-squares steps ``dq = J^T (J J^T + λ^2 I)^-1 e`` with ``e = target - p(q)`` and
    ``λ^2 = |e|^2 + damping^2`` (Levenberg-Marquardt). The posture
    branch is the one ``q_init`` lies on (steps are small and follow the error's gradient).
    For a redundant arm (n > m) this gives the solution nearest ``q_init`` to first order.

    Args:
        arm: The arm.
        target: End-point position, shape ``(m,)`` [m].
        q_init: Initial guess, shape ``(n,)`` [rad or m].
        tol: Stop when the residual ``|target - p(q)|`` is below this [m].
        max_iter: Iteration limit.
        damping: λ of the damped pseudo-inverse [m].
        label: Names the sample in error messages, e.g. ``"sample 12 (t = 0.012 s)"``, or a
            function that returns it (called only for an error).

    Returns:
        The posture, shape ``(n,)``.

    Raises:
        UnreachableError: The iteration ends at a non-zero residual normal to every direction
            the tip can move (``J^T e`` ~ 0): the edge of the workspace, the target is out of reach.
        IKConvergenceError: No convergence within ``max_iter`` iterations and a trust-region
            fallback (``scipy.optimize.least_squares``).
    """
    target = as_vector(target, "target", arm.m)
    q = arm.check_q(q_init, "q_init").copy()
    tol = real_number(tol, "tol", positive=True)
    max_iter = positive_int(max_iter, "max_iter")
    damping = real_number(damping, "damping", nonnegative=True)
    return newton_ik(arm, target, q, tol, max_iter, damping, label)


def tip_position(arm: Arm, q: np.ndarray) -> np.ndarray:
    """`Arm.position` without its check, for inner loops (the same arithmetic), shape ``(m,)`` [m]."""
    pin.forwardKinematics(arm.model, arm.data, arm.pin_q(q))
    return np.array(pin.updateFramePlacement(arm.model, arm.data, arm.tip_id).translation)[list(arm.axes_index)]


def tip_jacobian(arm: Arm, q: np.ndarray) -> np.ndarray:
    """`Arm.jacobian` without its check, for inner loops (the same arithmetic), shape ``(m, n)``."""
    full = pin.computeFrameJacobian(arm.model, arm.data, arm.pin_q(q), arm.tip_id, pin.LOCAL_WORLD_ALIGNED)
    return np.array(full[:3][list(arm.axes_index)])


def newton_ik(arm: Arm, target: np.ndarray, q: np.ndarray, tol: float, max_iter: int, damping: float,
              label: str | Callable[[], str] = "") -> np.ndarray:
    """`solve_ik` on checked arguments (``q`` a float copy it may keep): the inner loop of the
    path followers, which call it once per sample.
    """
    eye = np.eye(arm.m)
    best_q, best_residual = q, np.inf
    for _ in range(max_iter):
        err = target - tip_position(arm, q)
        residual = float(np.linalg.norm(err))
        if residual < best_residual:
            best_q, best_residual = q, residual
        if residual < tol:
            return q
        jac = tip_jacobian(arm, q)
        # Levenberg-Marquardt damping that grows with the residual (Sugihara 2011): Newton-like
        # near the solution, a stable gradient step far from it.
        lam2 = residual**2 + damping**2
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + lam2 * eye, err)

    # Near a singularity or beyond reach the fast iteration can stall or bounce; a trust-region
    # solver then either finishes the job or finds the closest reachable point.
    fit = least_squares(lambda x: arm.position(x) - target, best_q, jac=arm.jacobian,
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=max_iter)
    residual = float(np.linalg.norm(fit.fun))
    if residual < tol:
        return np.asarray(fit.x)
    label = label() if callable(label) else label
    where = f" at {label}" if label else ""
    jac = arm.jacobian(fit.x)
    # At the edge of the workspace the error is normal to every direction the tip can move.
    alignment = np.linalg.norm(jac.T @ fit.fun) / (np.linalg.norm(jac, 2) * residual)
    if residual > 10 * tol and alignment < 1e-3:
        raise UnreachableError(
            f"target {target} m{where} is out of reach: the closest end point found is "
            f"{residual * 1e3:.3f} mm away, at the edge of the workspace"
        )
    raise IKConvergenceError(
        f"inverse kinematics did not converge{where}: residual {residual:.3e} m after "
        f"{max_iter} iterations (target {target} m)"
    )
