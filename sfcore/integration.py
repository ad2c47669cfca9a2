r"""The one time discretisation shared by the planner, the simulator, the predictor and the line.

sfcore integrates the arm at its control period ``dt`` with the torque held over each period,
by semi-implicit (symplectic) Euler,

$$
v_{k+1} = v_k + dt\, a(q_k, v_k, \tau_k), \qquad q_{k+1} = q_k + dt\, v_{k+1},
$$

or by classical RK4 with the torque held over the step. Torque noise is resampled every noise
period, a whole number `hold_factor` of control periods, and held in between. Because the
planner steps with `euler_step` and the simulator with the same arithmetic, a noise-free
playback of a plan retraces it exactly; `euler_step_jacobian` is the derivative of that
same step, which the covariance prediction propagates. The compiled batch steps of the Monte
Carlo loop (`euler_advance`, `euler_flag_tips`, `flag_divergence`) live here too.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from .exceptions import InvalidInputError
from .kinematics import tip_positions
from .model import Arm

#: The integrators of the simulator.
INTEGRATORS = ("euler", "rk4")


def hold_factor(dt: float, period: float) -> int:
    """Control periods per noise period; error unless ``period`` is a whole multiple of ``dt``."""
    ratio = period / dt
    if not np.isfinite(ratio):
        raise InvalidInputError(f"noise period {period} s and control period {dt} s should be finite and > 0")
    hold = int(round(ratio))
    if hold < 1 or abs(ratio - hold) > 1e-9 * ratio:
        raise InvalidInputError(
            f"noise period {period} s should be a whole multiple of the control period {dt} s"
        )
    return hold


def euler_rates(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The velocities and accelerations ``(T, n)`` that `euler_step` turns back into the
    postures ``q (T, n)`` sampled every ``dt`` from rest: ``v_k = (q_k - q_{k-1}) / dt`` (``v_0 =
    0``), ``a_k = (v_{k+1} - v_k) / dt`` (the last 0). A motion sampled from a curve with the
    curve's own rates is retraced only to O(dt) without noise; with these rates, and their
    torques the RNEA's, open loop or under computed torque, it is retraced exactly (the Panda's
    best motion under computed torque at 5 Hz missed by 0.26 mm, beside an r95 of 0.1 mm).
    """
    v = np.zeros_like(q)
    v[1:] = (q[1:] - q[:-1]) / dt
    a = np.zeros_like(q)
    a[:-1] = (v[1:] - v[:-1]) / dt
    return v, a


def euler_step(q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step: ``v' = v + dt a``, ``q' = q + dt v'``; any shape ``(..., n)``."""
    v_next = v + dt * a
    return q + dt * v_next, v_next


@numba.njit(cache=True, nogil=True)
def euler_step_inplace(q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> None:  # pragma: no cover
    """`euler_step` on a batch ``(K, n)``, in place, compiled (same arithmetic, bit for bit)."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            v[k, i] = v[k, i] + dt * a[k, i]
            q[k, i] = q[k, i] + dt * v[k, i]


def rk4_step(
    q: np.ndarray,
    v: np.ndarray,
    dt: float,
    accel: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    a1: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``q̇ = v``, ``v̇ = accel(s, q, v)``.

    Args:
        q: Positions, shape ``(..., n)``.
        v: Velocities, shape ``(..., n)``.
        dt: Step [s].
        accel: Acceleration at the fraction ``s`` of the step (0, 0.5 or 1) and state ``(q, v)``;
            with the torque held over the step it ignores ``s``.
        a1: ``accel(0, q, v)`` if the caller has it already.

    Returns:
        ``(q', v')``.
    """
    a1 = accel(0.0, q, v) if a1 is None else a1
    q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = accel(0.5, q2, v2)
    q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = accel(0.5, q3, v3)
    q4, v4 = q + dt * v3, v + dt * a3
    a4 = accel(1.0, q4, v4)
    return q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def euler_step_jacobian(arm: Arm, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
    """Jacobian of one semi-implicit Euler step of the state ``(q, v, w)`` with the noise ``w`` held.

    Args:
        arm: The arm.
        q: Posture, shape ``(n,)`` [rad].
        v: Velocity, shape ``(n,)`` [rad/s].
        tau: Torque held over the step, shape ``(n,)`` [N m].
        dt: Step [s].

    Returns:
        Shape ``(3n, 3n)``: ``d(q', v', w') / d(q, v, w)``.
    """
    da_dq, da_dv, m_inv = arm.forward_dynamics_derivatives(q, v, tau)
    return step_jacobian_from_derivatives(da_dq, da_dv, m_inv, dt)


def step_jacobian_from_derivatives(da_dq: np.ndarray, da_dv: np.ndarray, m_inv: np.ndarray,
                                   dt: float) -> np.ndarray:
    """`euler_step_jacobian` from the ABA derivatives ``(n, n)`` each; shape ``(3n, 3n)``."""
    n = da_dq.shape[0]
    eye = np.eye(n)
    step = np.zeros((3 * n, 3 * n))
    # v' = v + dt a(q, v, tau + w);  q' = q + dt v'
    step[n:2 * n, :n] = dt * da_dq
    step[n:2 * n, n:2 * n] = eye + dt * da_dv
    step[n:2 * n, 2 * n:] = dt * m_inv
    step[:n, :n] = eye + dt * step[n:2 * n, :n]
    step[:n, n:2 * n] = dt * eye + dt * dt * da_dv
    step[:n, 2 * n:] = dt * dt * m_inv
    step[2 * n:, 2 * n:] = eye
    return step


@numba.njit(cache=True, nogil=True)
def flag_divergence(q: np.ndarray, v: np.ndarray, h: float, sample: int,
                     diverged: np.ndarray) -> None:  # pragma: no cover - compiled
    """Mark trials whose state is non-finite or turns faster than π per step ``h``; set it NaN."""
    limit = np.pi / h
    for k in range(q.shape[0]):
        if diverged[k] >= 0:
            continue
        bad = False
        for i in range(q.shape[1]):
            if not (np.isfinite(q[k, i]) and abs(v[k, i]) <= limit):  # NaN fails the comparison
                bad = True
        if bad:
            diverged[k] = sample
            for i in range(q.shape[1]):
                q[k, i] = np.nan
                v[k, i] = np.nan

@numba.njit(cache=True, nogil=True)
def euler_advance(q: np.ndarray, v: np.ndarray, acc: np.ndarray, dt: float, chain: tuple,
                   axes: np.ndarray, p_row: np.ndarray, noise_next: np.ndarray, std: np.ndarray,
                   tau_next: np.ndarray, tau: np.ndarray, sample: int,
                   diverged: np.ndarray) -> None:  # pragma: no cover - compiled
    """One Euler step of the batch in place, divergence flagged, its end points into ``p_row``
    ``(K, m)``, and the torque ``tau = tau_next + std noise_next`` for the next step: the whole
    loop body but the ABA.
    """
    euler_step_inplace(q, v, acc, dt)
    flag_divergence(q, v, dt, sample, diverged)
    rotations, translations, revolute, index, tip = chain
    tip_positions(q, rotations, translations, revolute, index, tip, axes, p_row)
    for k in range(tau.shape[0]):
        for i in range(tau.shape[1]):
            tau[k, i] = noise_next[k, i] * std[i] + tau_next[i]


@numba.njit(cache=True, nogil=True)
def euler_flag_tips(q: np.ndarray, v: np.ndarray, acc: np.ndarray, dt: float, chain: tuple, axes: np.ndarray,
                     p_row: np.ndarray, sample: int, diverged: np.ndarray) -> None:  # pragma: no cover - compiled
    """`euler_advance` without the next torque (the closed loop's law commands it)."""
    euler_step_inplace(q, v, acc, dt)
    flag_divergence(q, v, dt, sample, diverged)
    rotations, translations, revolute, index, tip = chain
    tip_positions(q, rotations, translations, revolute, index, tip, axes, p_row)
