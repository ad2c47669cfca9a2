r"""The path follower of redundant arms (n > m): resolved acceleration with a null-space posture
task, integrated by RK4 over the whole path in one compiled call.

For a path ``p_d(t)`` the joint acceleration is

$$ \ddot q = J^+ \left(\ddot p_d + K_d (\dot p_d - J \dot q) + K_p (p_d - p) - \dot J \dot q\right)
   + (I - J^+ J)\left(-2 \sqrt{k} \dot q + k (q_0 - q)\right), \qquad J^+ = J^T (J J^T)^{-1}, $$

the path interpolated linearly between its samples at the RK4 half steps. The aligned,
optimised and wind-up planners follow every candidate path with it (the arm suite: ~300 000
evaluations per arm), so the whole loop is compiled (`sfcore.kinematics.tip_terms` gives p, J
and J̇ q̇ in one pass, ``J J^T`` is factored by Cholesky); where ``J J^T`` is not positive
definite (a singular posture) the same law runs in Python with the SVD's pseudo-inverse, which
is also the reference the compiled one is tested against (``tests/test_planning.py``).
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from ..exceptions import UnreachableError
from ..fixed_order import cholesky_into, cholesky_solve_into
from ..ik import solve_ik
from ..integration import rk4_step
from ..kinematics import tip_terms
from ..model import Arm

#: Status of `_follow`: the whole path followed.
FOLLOWED = -1
#: Status of `_follow`: ``J J^T`` was not positive definite (the path crosses a singular posture).
SINGULAR = -2


def follow_redundant(arm: Arm, q_guess: np.ndarray, t: np.ndarray, p_des: np.ndarray, pd_des: np.ndarray,
                     pdd_des: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, k_post: float,
                     gains: tuple[float, float], ik_tol: float) -> None:
    """Follow the sampled path ``p_des (T, m)`` (its rates ``pd_des``, ``pdd_des``) from the IK
    solution nearest ``q_guess``, writing ``q``, ``v``, ``a`` ``(T, n)`` in place.

    Raises:
        UnreachableError: The joints run away (the path leaves the workspace or passes a
            singularity), or the end point ends more than 0.1 mm off the path.
    """
    kp, kd = gains
    dt = t[1] - t[0]
    q_k = solve_ik(arm, p_des[0], q_guess, tol=ik_tol, label="sample 0 (t = 0 s)")
    v_k = np.linalg.pinv(arm.jacobian(q_k)) @ pd_des[0]
    q_rest = q_k.copy()
    axes = np.array(arm.axes_index, dtype=np.int64)
    status = _follow(q_k, v_k, q_rest, dt, p_des, pd_des, pdd_des, k_post, kp, kd, arm.chain.arrays, axes, q, v, a)
    if status == SINGULAR:
        _follow_in_python(arm, q_k, v_k, q_rest, t, p_des, pd_des, pdd_des, q, v, a, k_post, kp, kd)
    elif status != FOLLOWED:
        _runaway(t, p_des, status)
    residual = np.linalg.norm(arm.position_batch(q) - p_des, axis=1)
    worst = int(np.argmax(residual))
    if residual[worst] > 1e-4:
        raise UnreachableError(
            f"the redundant arm could not follow the line: {residual[worst] * 1e3:.2f} mm off at "
            f"sample {worst} (t = {t[worst]:.4f} s, p = {p_des[worst]}); the path may leave the "
            "workspace or pass a singularity"
        )


def _runaway(t: np.ndarray, p_des: np.ndarray, k: int) -> None:
    raise UnreachableError(
        f"the redundant arm could not follow the path: its joints run away at t = {t[k]:.4f} s "
        f"(p = {p_des[k]}); the path may leave the workspace or pass a singularity"
    )


@numba.njit(cache=True, nogil=True)
def _acceleration(k0: int, frac: float, q: np.ndarray, v: np.ndarray, q_rest: np.ndarray, p_des: np.ndarray,
                  pd_des: np.ndarray, pdd_des: np.ndarray, k_post: float, kp: float, kd: float, chain: tuple,
                  axes: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """The law's acceleration at ``(q, v)`` and the fraction ``frac`` of sample ``k0``'s step
    into ``out``; False where ``J J^T`` is not positive definite.
    """
    m, n = p_des.shape[1], q.shape[0]
    k1 = min(k0 + 1, p_des.shape[0] - 1)
    rotations, translations, revolute, index, tip = chain
    p = np.empty(m)
    jac = np.zeros((m, n))
    jdv = np.empty(m)
    tip_terms(q, v, rotations, translations, revolute, index, tip, axes, p, jac, jdv)
    posture = -2.0 * np.sqrt(k_post) * v + k_post * (q_rest - q)
    rhs = np.empty(m)
    for i in range(m):
        p_d = (1 - frac) * p_des[k0, i] + frac * p_des[k1, i]
        pd_d = (1 - frac) * pd_des[k0, i] + frac * pd_des[k1, i]
        pdd_d = (1 - frac) * pdd_des[k0, i] + frac * pdd_des[k1, i]
        task = pdd_d + kd * (pd_d - jac[i] @ v) + kp * (p_d - p[i]) - jdv[i]
        rhs[i] = task - jac[i] @ posture
    gram = jac @ jac.T
    low = np.zeros((m, m))  # Cholesky factor of J J^T
    if not cholesky_into(gram, low, 1e-14):
        return False
    y = np.empty(m)
    cholesky_solve_into(low, rhs, y)  # (J J^T)^-1 rhs
    for j in range(n):  # J^+ (task - J posture) + posture
        s_ = posture[j]
        for i in range(m):
            s_ += jac[i, j] * y[i]
        out[j] = s_
    return True


@numba.njit(cache=True, nogil=True)
def _follow(q_k: np.ndarray, v_k: np.ndarray, q_rest: np.ndarray, dt: float, p_des: np.ndarray,
            pd_des: np.ndarray, pdd_des: np.ndarray, k_post: float, kp: float, kd: float, chain: tuple,
            axes: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> int:  # pragma: no cover - compiled
    """RK4 over the law from ``(q_k, v_k)`` along the whole path; `FOLLOWED`, `SINGULAR`, or the
    sample at which the joints ran away (non-finite, or turning more than π per step).
    """
    samples, n = p_des.shape[0], q_k.shape[0]
    q_k, v_k = q_k.copy(), v_k.copy()
    a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n)
    args = (q_rest, p_des, pd_des, pdd_des, k_post, kp, kd, chain, axes)
    for k in range(samples):
        if not (np.all(np.isfinite(q_k)) and np.all(np.isfinite(v_k))) or np.abs(v_k).max() * dt > np.pi:
            return k
        q[k], v[k] = q_k, v_k
        if not _acceleration(k, 0.0, q_k, v_k, *args, a[k]):
            return SINGULAR
        if k == samples - 1:
            break
        a1 = a[k]
        q2, v2 = q_k + 0.5 * dt * v_k, v_k + 0.5 * dt * a1
        if not _acceleration(k, 0.5, q2, v2, *args, a2):
            return SINGULAR
        q3, v3 = q_k + 0.5 * dt * v2, v_k + 0.5 * dt * a2
        if not _acceleration(k, 0.5, q3, v3, *args, a3):
            return SINGULAR
        q4, v4 = q_k + dt * v3, v_k + dt * a3
        if not _acceleration(k, 1.0, q4, v4, *args, a4):
            return SINGULAR
        q_k = q_k + dt / 6 * (v_k + 2 * v2 + 2 * v3 + v4)
        v_k = v_k + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return FOLLOWED


def _acceleration_in_python(arm: Arm, q_k: np.ndarray, v_k: np.ndarray, q_rest: np.ndarray, p_d: np.ndarray,
                            pd_d: np.ndarray, pdd_d: np.ndarray, k_post: float, kp: float, kd: float) -> np.ndarray:
    """The law on Pinocchio with the SVD's pseudo-inverse: the reference, and the follower at a
    singular posture.
    """
    position, jac, jdv = arm.position(q_k), arm.jacobian(q_k), arm.jacobian_dot_v(q_k, v_k)
    pinv = np.linalg.pinv(jac)
    task = pdd_d + kd * (pd_d - jac @ v_k) + kp * (p_d - position) - jdv
    posture = -2.0 * np.sqrt(k_post) * v_k + k_post * (q_rest - q_k)
    return pinv @ (task - jac @ posture) + posture  # J⁺ task + (I - J⁺ J) posture


def _follow_in_python(arm: Arm, q_k: np.ndarray, v_k: np.ndarray, q_rest: np.ndarray, t: np.ndarray,
                      p_des: np.ndarray, pd_des: np.ndarray, pdd_des: np.ndarray, q: np.ndarray, v: np.ndarray,
                      a: np.ndarray, k_post: float, kp: float, kd: float) -> None:
    dt = t[1] - t[0]

    def accel(k0: int, frac: float, qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        k1 = min(k0 + 1, len(t) - 1)

        def mix(x: np.ndarray) -> np.ndarray:
            return (1 - frac) * x[k0] + frac * x[k1]

        return _acceleration_in_python(arm, qq, vv, q_rest, mix(p_des), mix(pd_des), mix(pdd_des), k_post, kp, kd)

    for k in range(len(t)):
        if not (np.all(np.isfinite(q_k)) and np.all(np.isfinite(v_k))) or np.abs(v_k).max() * dt > np.pi:
            _runaway(t, p_des, k)
        q[k], v[k] = q_k, v_k
        a[k] = accel(k, 0.0, q_k, v_k)
        if k == len(t) - 1:
            break
        q_k, v_k = rk4_step(q_k, v_k, dt, functools.partial(accel, k), a1=a[k])
