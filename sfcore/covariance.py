"""The compiled covariance recursions of the linear prediction (`sfcore.prediction`): the state
covariance of the simulator's Euler step, noise held over each period, open loop and under a
(delayed) linear feedback. Arrays in, arrays out; the prediction builds them.
"""

from __future__ import annotations

import numba
import numpy as np

from .fixed_order import product_into, product_transposed
from .lanes import packed


@numba.njit(cache=True, nogil=True, fastmath=False)
def open_loop_covariance(da_dq: np.ndarray, da_dv: np.ndarray, m_inv: np.ndarray, jac: np.ndarray,
                       variance: np.ndarray, hold: int, dt: float,
                       samples: int) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """``P_{k+1} = F_k P_k F_k^T`` over the augmented state ``(q, v, w)``, ``F_k`` the Jacobian of
    the Euler step (`sfcore.integration.euler_step_jacobian`), the noise block reset at the
    start of every noise period. The step is applied as its two shears, ``v' = v + dt (a_q q +
    a_v v + M^-1 w)`` then ``q' = q + dt v'``: the same product as the full ``F P F^T`` in a third
    of the work. Returns the ``(q, v)`` covariance ``(T, 2n, 2n)`` and ``J P_q J^T`` ``(T, m, m)``.
    """
    n, m = jac.shape[2], jac.shape[1]
    size = 3 * n
    cov = np.zeros((size, size))
    state_cov = np.empty((samples, 2 * n, 2 * n))
    out_cov = np.empty((samples, m, m))
    shear = np.zeros((n, size))  # the v rows of the first shear: [dt a_q, I + dt a_v, dt M^-1]
    rows = np.empty((n, size))
    for k in range(samples):
        state_cov[k] = cov[:2 * n, :2 * n]
        for a in range(m):  # J P_q J^T, written out: BLAS calls cost more than these small products
            for b in range(m):
                total = 0.0
                for i in range(n):
                    row = 0.0
                    for j in range(n):
                        row += cov[i, j] * jac[k, b, j]
                    total += jac[k, a, i] * row
                out_cov[k, a, b] = total
        if k == samples - 1:
            break
        if k % hold == 0:  # a new noise sample, independent of everything so far
            cov[2 * n:, :] = 0.0
            cov[:, 2 * n:] = 0.0
            for i in range(n):
                cov[2 * n + i, 2 * n + i] = variance[i]
        for a in range(n):
            for b in range(n):
                shear[a, b] = dt * da_dq[k, a, b]
                shear[a, n + b] = (1.0 if a == b else 0.0) + dt * da_dv[k, a, b]
                shear[a, 2 * n + b] = dt * m_inv[k, a, b]
        for a in range(n):  # v rows <- shear @ P
            for b in range(size):
                total = 0.0
                for i in range(size):
                    total += shear[a, i] * cov[i, b]
                rows[a, b] = total
        for a in range(n):
            for b in range(size):
                cov[n + a, b] = rows[a, b]
        # v columns <- P @ shear^T. P is symmetric, so outside the v rows these are the new v
        # rows transposed; only the (v, v) block needs the product.
        for a in range(n):
            for b in range(n):
                total = 0.0
                for i in range(size):
                    total += rows[a, i] * shear[b, i]
                cov[n + a, n + b] = total
        for a in range(size):
            if a < n or a >= 2 * n:
                for b in range(n):
                    cov[a, n + b] = rows[b, a]
        for a in range(n):  # q' = q + dt v': rows, then columns
            for b in range(size):
                cov[a, b] += dt * cov[n + a, b]
        for a in range(size):
            for b in range(n):
                cov[a, b] += dt * cov[a, n + b]
    return state_cov, out_cov


@numba.njit(cache=True, nogil=True, inline="always")
def _step_rows(top: np.ndarray, p: np.ndarray, out: np.ndarray, s: int, delay: int,
               noise: int) -> None:  # pragma: no cover - compiled
    """``out = F p`` for the step ``F`` of `closed_loop_covariance`: its top ``s`` rows ``top``
    times ``p``, then the delayed states shifted down one slot and the held draws copied.
    """
    product_into(top, p, out[:s])
    for i in range(delay):
        out[(i + 1) * s:(i + 2) * s] = p[i * s:(i + 1) * s]
    out[noise:] = p[noise:]


@numba.njit(cache=True, nogil=True, inline="always")
def _times_transposed_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out = a bᵀ`` for ``a (i, j)``, ``b (k, j)``, each entry summed over ``j`` in order
    (``J P_q Jᵀ`` from ``J P_q``; no allocation, unlike `product_transposed`).
    """
    for i in range(a.shape[0]):
        for k in range(b.shape[0]):
            total = 0.0
            for j in range(a.shape[1]):
                total += a[i, j] * b[k, j]
            out[i, k] = total


@packed  # product_into's lanes
@numba.njit(cache=True, nogil=True)
def closed_loop_covariance(a_mat: np.ndarray, b_mat: np.ndarray, gains: np.ndarray, delay: int, floor_std: np.ndarray,
                           fraction: np.ndarray, tau_ff: np.ndarray, signal: bool, hold: int, samples: int,
                           jac: np.ndarray, keep: int = -1) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:  # pragma: no cover - compiled
    """``P_{k+1} = F_k P_k F_kᵀ`` over ``z = (x_k, x_{k-1}, ..., x_{k-d}, ε)``: ``x_{k+1} = A_k x_k +
    B_k (w_k - K_{k-d} x_{k-d})``, the delayed states shifted down, the held standard normal draws
    ``ε`` reset to ``I`` at the start of every noise period.

    The noise is ``w_k = σ0 ε0`` (constant), or with ``signal`` ``w_k = σ0 ε0 + c s_k ε1`` where
    ``s_k = sqrt(τ_ff,k² + diag(K_j P_j K_jᵀ))`` is the RMS of the commanded torque: exact for the
    feed-forward playback (``s_k = |τ_ff,k|``); under feedback it keeps the feedback torque's
    variance and neglects the correlation between the held ``ε1`` and the state within a period,
    and the product's departure from a Gaussian.

    Returns:
        The ``x_k`` covariance ``(T, 2n, 2n)``, ``J P_q Jᵀ`` ``(T, m, m)``, and the covariance of
        ``(x_k, ..., x_{k-d})`` at sample ``k = keep`` (before its noise period's draws are
        reset), shape ``(s (d + 1), s (d + 1))``, where a draw of the closed loop can start
        (`sfcore.approach`); zero if ``keep`` is not a sample.
    """
    s, n, m = a_mat.shape[1], b_mat.shape[2], jac.shape[1]
    noise = s * (delay + 1)  # where the held draws start in z
    draws = 2 * n if signal else n
    size = noise + draws
    cov = np.zeros((size, size))
    work = np.empty((size, size))
    turned = np.empty((size, size))  # work transposed
    top = np.zeros((s, size))
    spread = np.zeros((n, draws))  # w = spread @ ε
    fed = np.empty((s, s))  # B_k K_{k-d}
    seen_gain = np.empty((n, s))  # K_{k-d} P_{k-d}
    jac_cov = np.empty((m, n))
    feedback = np.zeros(n)
    state_cov = np.empty((samples, s, s))
    out_cov = np.empty((samples, m, m))
    kept = np.zeros((noise, noise))
    # every buffer written in place: the products' sums in the order `product_into` keeps, the
    # same arithmetic as products allocated at every step, without the allocations
    for k in range(samples):
        state_cov[k] = cov[:s, :s]
        product_into(jac[k], cov[:n, :n], jac_cov)
        _times_transposed_into(jac_cov, jac[k], out_cov[k])
        if k == keep:
            kept[:, :] = cov[:noise, :noise]
        if k == samples - 1:
            break
        if k % hold == 0:
            cov[noise:, :] = 0.0
            cov[:, noise:] = 0.0
            for i in range(draws):
                cov[noise + i, noise + i] = 1.0
        for i in range(n):
            spread[i, i] = floor_std[i]
        if signal:
            feedback[:] = 0.0
            if k >= delay:
                product_into(gains[k - delay], cov[delay * s:(delay + 1) * s, delay * s:(delay + 1) * s], seen_gain)
                for i in range(n):  # the diagonal of K P Kᵀ, each entry summed in order
                    total = 0.0
                    for j in range(s):
                        total += seen_gain[i, j] * gains[k - delay, i, j]
                    feedback[i] = total
            for i in range(n):
                spread[i, n + i] = fraction[i] * np.sqrt(tau_ff[k, i] ** 2 + max(feedback[i], 0.0))
        top[:, :] = 0.0  # the rows of x_{k+1} in F; below them the delayed states shift down, the draws stay
        top[:, :s] = a_mat[k]
        if k >= delay:
            product_into(b_mat[k], gains[k - delay], fed)
            for a in range(s):
                for b in range(s):
                    top[a, delay * s + b] -= fed[a, b]
        product_into(b_mat[k], spread, top[:, noise:])
        # F P F^T = F (F P)^T for a symmetric P, each product the top rows' and a shift, in a fixed
        # order (sfcore.fixed_order: numba's @ calls BLAS, whose last bit moves with its kernel)
        _step_rows(top, cov, work, s, delay, noise)
        for i in range(size):
            for j in range(size):
                turned[i, j] = work[j, i]
        _step_rows(top, turned, cov, s, delay, noise)
        for i in range(size):  # symmetrised: 0.5 (P + Pᵀ), both halves from the same sum
            for j in range(i + 1):
                both = 0.5 * (cov[i, j] + cov[j, i])
                cov[i, j] = both
                cov[j, i] = both
    return state_cov, out_cov, kept


@numba.njit(cache=True, nogil=True)
def closed_loop_mean(a_mat: np.ndarray, b_mat: np.ndarray, gains: np.ndarray, delay: int, residual: np.ndarray,
             first: int) -> np.ndarray:  # pragma: no cover - compiled
    """``(x_first, ..., x_{first-delay})`` of the noise-free linear loop ``x_{k+1} = A_k x_k - B_k
    K_{k-d} x_{k-d} + r_k`` from ``x_0 = 0`` (earlier states zero), shape ``(s (d + 1),)``: the
    mean of the linear prediction's error where the nominal's Euler steps leave residuals
    ``r_k`` ``(K, s)`` (`sfcore.approach`).
    """
    s, n = a_mat.shape[1], b_mat.shape[2]
    path = np.zeros((first + 1, s))
    command = np.empty(n)
    for k in range(first):
        for i in range(n):
            total = 0.0
            if k >= delay:
                for j in range(s):
                    total -= gains[k - delay, i, j] * path[k - delay, j]
            command[i] = total
        for a in range(s):
            total = residual[k, a]
            for b in range(s):
                total += a_mat[k, a, b] * path[k, b]
            for b in range(n):
                total += b_mat[k, a, b] * command[b]
            path[k + 1, a] = total
    out = np.zeros(s * (delay + 1))
    for i in range(delay + 1):
        if first - i >= 0:
            out[i * s:(i + 1) * s] = path[first - i]
    return out


@numba.njit(cache=True, nogil=True)
def computed_torque_covariance(mass: np.ndarray, m_inv: np.ndarray, dtau_dq: np.ndarray, dtau_dv: np.ndarray,
                               kp: np.ndarray, kd: np.ndarray, dt: float, floor_std: np.ndarray,
                               fraction: np.ndarray, tau_ff: np.ndarray, signal: bool, hold: int, samples: int,
                               jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """`closed_loop_covariance` for computed torque without a delay, in its own structure.

    Computed torque cancels the arm: the linearised Euler step of the error ``x = (δq, δv)`` is
    ``δv' = δv + dt (-K_p δq - K_d δv + M⁻¹ w)``, ``δq' = δq + dt δv'``, the same 2 x 2 step ``F``
    on every joint, its noise entering through ``G = (dt² H, dt H)``, ``H = M_k⁻¹ S_k`` (``w = S_k ε``,
    the held draws ``ε``). With ``C = cov(x, ε)``, reset to zero with the draws at the start of a
    noise period, a step is ``P' = F P Fᵀ + F C Gᵀ + G Cᵀ Fᵀ + G Gᵀ`` and ``C' = F C + G``: no ABA
    derivatives and ``O(n² d)`` a step (``d`` draws) instead of ``O((4n)³)``. The signal-dependent
    share follows ``s_k = sqrt(τ_ff,k² + diag(K_k P_k K_kᵀ))`` as there, with the command's gains
    ``K_k = (M K_p - ∂RNEA/∂q, M K_d - ∂RNEA/∂v)`` at the nominal (`sfcore.aba_derivatives.rnea_derivatives_batch`).

    Args:
        mass: ``M_k``, shape ``(K, n, n)`` [kg m^2], ``K >= samples - 1``.
        m_inv: ``M_k⁻¹``, shape ``(K, n, n)``.
        dtau_dq: ``∂RNEA/∂q``, shape ``(K, n, n)`` [N m/rad] (read with ``signal`` only).
        dtau_dv: ``∂RNEA/∂v``, shape ``(K, n, n)`` [N m s/rad] (read with ``signal`` only).
        kp: The error's stiffness ``K_p``, shape ``(n,)`` [1/s^2].
        kd: Its damping ``K_d``, shape ``(n,)`` [1/s].
        dt: The control period [s].
        floor_std: ``σ0`` per joint, shape ``(n,)`` [N m].
        fraction: ``c`` per joint, shape ``(n,)``.
        tau_ff: The nominal torque, shape ``(K, n)`` [N m].
        signal: Whether the noise has the signal-dependent share.
        hold: Control periods per noise period.
        samples: ``T``, the samples predicted.
        jac: The tip Jacobians, shape ``(T, m, n)`` [m/rad].

    Returns:
        The ``x_k`` covariance ``(T, 2n, 2n)`` and ``J P_q Jᵀ`` ``(T, m, m)``.
    """
    n, m = mass.shape[1], jac.shape[1]
    s = 2 * n
    draws = 2 * n if signal else n
    f00, f01, f10, f11 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)  # F per joint, (q, v) rows
    for i in range(n):
        f00[i] = 1.0 - dt * dt * kp[i]
        f01[i] = dt - dt * dt * kd[i]
        f10[i] = -dt * kp[i]
        f11[i] = 1.0 - dt * kd[i]
    cov = np.zeros((s, s))
    cross = np.zeros((s, draws))  # C = cov(x, ε)
    rows = np.empty((s, s))  # F P
    moved = np.empty((s, draws))  # F C
    noise = np.empty((n, draws))  # H = M⁻¹ S
    gain = np.empty((n, s))
    feedback = np.zeros(n)
    jac_cov = np.empty((m, n))
    state_cov = np.empty((samples, s, s))
    out_cov = np.empty((samples, m, m))
    for k in range(samples):
        state_cov[k] = cov
        for a in range(m):  # J P_q Jᵀ
            for j in range(n):
                total = 0.0
                for i in range(n):
                    total += jac[k, a, i] * cov[i, j]
                jac_cov[a, j] = total
        _times_transposed_into(jac_cov, jac[k], out_cov[k])
        if k == samples - 1:
            break
        if k % hold == 0:  # new draws, independent of the state so far
            cross[:, :] = 0.0
        if signal:
            for i in range(n):  # K_i = (M K_p - ∂RNEA/∂q, M K_d - ∂RNEA/∂v)_i, then (K P Kᵀ)_ii
                for j in range(n):
                    gain[i, j] = mass[k, i, j] * kp[j] - dtau_dq[k, i, j]
                    gain[i, n + j] = mass[k, i, j] * kd[j] - dtau_dv[k, i, j]
                total = 0.0
                for a in range(s):
                    row = 0.0
                    for b in range(s):
                        row += cov[a, b] * gain[i, b]
                    total += gain[i, a] * row
                feedback[i] = total
        for i in range(n):  # H = M⁻¹ S: S's columns are the floor's, then the command share's
            for j in range(n):
                noise[i, j] = m_inv[k, i, j] * floor_std[j]
                if signal:
                    noise[i, n + j] = m_inv[k, i, j] * fraction[j] * np.sqrt(tau_ff[k, j] ** 2
                                                                             + max(feedback[j], 0.0))
        for i in range(n):  # F P and F C, joint by joint
            for b in range(s):
                rows[i, b] = f00[i] * cov[i, b] + f01[i] * cov[n + i, b]
                rows[n + i, b] = f10[i] * cov[i, b] + f11[i] * cov[n + i, b]
            for b in range(draws):
                moved[i, b] = f00[i] * cross[i, b] + f01[i] * cross[n + i, b]
                moved[n + i, b] = f10[i] * cross[i, b] + f11[i] * cross[n + i, b]
        for a in range(s):  # (F P) Fᵀ
            for j in range(n):
                cov[a, j] = rows[a, j] * f00[j] + rows[a, n + j] * f01[j]
                cov[a, n + j] = rows[a, j] * f10[j] + rows[a, n + j] * f11[j]
        shared = product_transposed(moved, noise)  # (F C) Hᵀ; G = (dt² H, dt H): F C Gᵀ is it times dt², dt
        outer = product_transposed(noise, noise)  # H Hᵀ
        dt2, dt3, dt4 = dt * dt, dt * dt * dt, dt * dt * dt * dt
        for i in range(n):  # + F C Gᵀ + G Cᵀ Fᵀ + G Gᵀ, block by block
            for j in range(n):
                cov[i, j] += dt2 * (shared[i, j] + shared[j, i]) + dt4 * outer[i, j]
                cov[i, n + j] += dt * shared[i, j] + dt2 * shared[n + j, i] + dt3 * outer[i, j]
                cov[n + i, n + j] += dt * (shared[n + i, j] + shared[n + j, i]) + dt2 * outer[i, j]
        for i in range(n):
            for j in range(n):
                cov[n + j, i] = cov[i, n + j]
        for i in range(s):  # symmetrised, both halves from the same sum
            for j in range(i + 1):
                both = 0.5 * (cov[i, j] + cov[j, i])
                cov[i, j] = both
                cov[j, i] = both
        for a in range(n):  # C' = F C + G
            for b in range(draws):
                cross[a, b] = moved[a, b] + dt2 * noise[a, b]
                cross[n + a, b] = moved[n + a, b] + dt * noise[a, b]
    return state_cov, out_cov
