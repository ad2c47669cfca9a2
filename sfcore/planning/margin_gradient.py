"""The gradients of the best motion's constraints (`MotionProblem.compute`'s margins), as
weights on the motion's joint samples and on the decision itself, for
`sfcore.planning.motion_gradient` to carry to the decision with the objective's: no motion
played per variable.

Each margin is a function of a few samples: a joint's torque margin of its peak's ``τ_k =
RNEA(q_k, v_k, a_k)`` (the RNEA's derivatives there, the Euler rates back to ``q_{k-1..k+1}``), its
speed margin of ``v_k = (q_k - q_{k-1}) / dt`` at its peak, a limit's margin of the extreme
sample; the run-up's of the end point's path to the hit (the Jacobian at every sample); the hit
speed's of the hit state (differences of the kinematics). Where a peak is shared by two samples
the first decides, as ``argmax`` does: the gradient of the branch the value took.
"""

from __future__ import annotations

import numpy as np

from ..aba_derivatives import rnea_derivatives_batch
from ..fixed_order import matmul, norm
from .slsqp import STEP


def margin_weights(problem, x: np.ndarray, q: np.ndarray, v: np.ndarray,  # type: ignore[no-untyped-def]
                   tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The margins' weights on the samples ``q (T, n)`` of decision ``x``'s played motion
    (``v``, ``tau`` its Euler rates and torques), shape ``(c, T, n)``, and on ``x`` directly,
    ``(c, size)``, in `MotionProblem.compute`'s order: ``∂margin/∂x = Σ_j W[:, j] · ∂q_j/∂x + D``.
    """
    arm, dt, n = problem.arm, problem.dt, problem.arm.n
    count = q.shape[0]
    margins = 4 * n + (2 if problem.hit_speed is not None else 0) + (1 if problem.run_up is not None else 0)
    on_q = np.zeros((margins, count, n))
    direct = np.zeros((margins, x.size))

    def through_v(row: int, k: int, weight: np.ndarray) -> None:  # v_k = (q_k - q_{k-1}) / dt, v_0 = 0
        if k >= 1:
            on_q[row, k] += weight / dt
            on_q[row, k - 1] -= weight / dt

    peaks = np.abs(tau).argmax(axis=0)
    dtau_dq, dtau_dv, mass, _ = rnea_derivatives_batch(arm.dynamics, q[peaks], v[peaks], _accelerations(v, dt)[peaks])
    for j in range(n):  # 1 - |τ_kj| / effort_j at the peak
        if not np.isfinite(problem.effort[j]):
            continue
        k, factor = int(peaks[j]), -np.sign(tau[peaks[j], j]) / problem.effort[j]
        on_q[j, k] += factor * dtau_dq[j, j]
        through_v(j, k, factor * dtau_dv[j, j])
        if k <= count - 2:  # a_k = (v_{k+1} - v_k) / dt; the last is 0
            through_v(j, k + 1, factor * mass[j, j] / dt)
            through_v(j, k, -factor * mass[j, j] / dt)
    fastest = np.abs(v).argmax(axis=0)
    for j in range(n):  # 1 - |v_kj| / speed_j at the peak
        if np.isfinite(problem.speed[j]):
            weight = np.zeros(n)
            weight[j] = -np.sign(v[fastest[j], j]) / problem.speed[j]
            through_v(n + j, int(fastest[j]), weight)
    lowest, highest = q.argmin(axis=0), q.argmax(axis=0)
    for j in range(n):
        if np.isfinite(problem.lower[j]):
            on_q[2 * n + j, lowest[j], j] = 1.0
        if np.isfinite(problem.upper[j]):
            on_q[3 * n + j, highest[j], j] = -1.0
    row = 4 * n
    if problem.hit_speed is not None:
        by_hit = _hit_speed_derivatives(problem, x)
        direct[row], direct[row + 1] = by_hit, -by_hit
        row += 2
    if problem.run_up is not None:
        _run_up_weights(problem, x, q, on_q[row], direct[row])
    return on_q, direct


def _accelerations(v: np.ndarray, dt: float) -> np.ndarray:
    """``a_k = (v_{k+1} - v_k) / dt``, the last 0 (`sfcore.integration.euler_rates`)."""
    a = np.zeros_like(v)
    a[:-1] = (v[1:] - v[:-1]) / dt
    return a


def _hit_speed_derivatives(problem, x: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``∂|J(q_h) q̇_h|/∂x`` ``(size,)`` by forward differences of the kinematics in ``q_h``, ``q̇_h``."""
    n = problem.arm.n
    _, q_h, v_h, *_ = problem.layout.split(x)
    speed = norm(matmul(problem.arm.jacobian(q_h), v_h))
    out = np.zeros(x.size)
    for i in range(1, 1 + 2 * n):
        h = STEP * max(1.0, abs(float(x[i])))
        moved = x.copy()
        moved[i] += h
        _, q_m, v_m, *_ = problem.layout.split(moved)
        out[i] = (norm(matmul(problem.arm.jacobian(q_m), v_m)) - speed) / h
    return out


def _run_up_weights(problem, x: np.ndarray, q: np.ndarray, on_q: np.ndarray,  # type: ignore[no-untyped-def]
                    direct: np.ndarray) -> None:
    """The run-up margin's weights (`motion_objective.path_length` over ``run_up``, minus 1), in
    place: ``L = Σ_{j<k} |p_{j+1} - p_j| + w |p_{k+1} - p_k|``, ``w = t_h / dt - k``, so ``dL =
    Σ u_jᵀ J (dq_{j+1} - dq_j)`` with its share ``w`` on the last step, and ``|p_{k+1} - p_k| / dt``
    on the hit time.
    """
    dt = problem.dt
    k = min(int(np.floor(float(x[0]) / dt + 1e-9)), q.shape[0] - 2)
    share = float(x[0]) / dt - k
    p = problem.arm.position_batch(q[:k + 2])
    jac = problem.arm.jacobian_batch(q[:k + 2])
    step = np.diff(p, axis=0)
    lengths = np.sqrt(np.sum(step * step, axis=1))
    units = np.divide(step, lengths[:, None], out=np.zeros_like(step), where=lengths[:, None] > 0.0)
    units[k] *= share
    by_point = np.zeros_like(p)  # ∂L/∂p_j
    by_point[1:] += units
    by_point[:-1] -= units
    on_q[:k + 2] = matmul(by_point[:, None, :], jac)[:, 0] / problem.run_up
    direct[0] = float(lengths[k]) / dt / problem.run_up
