r"""The adjoint of the feed-forward covariance recursion (`sfcore.covariance`): what a scalar of
the predicted state covariances (the best motion's r95, `sfcore.planning.motion_gradient`)
weighs each step's linearisation by, in one backward pass instead of a prediction per variable.

The recursion is the prediction's: over ``z = (x, ε)``, ``x = (δq, δv)`` and the held standard
normal draws ``ε`` (reset to ``I`` at the start of every noise period),

$$
P_{k+1} = F_k \hat P_k F_k^\top, \qquad F_k = \begin{pmatrix} A_k & B_k S_k \\ 0 & I \end{pmatrix},
$$

``\hat P_k`` the covariance after the reset, ``w_k = S_k ε`` the torque noise. For a scalar
``L`` of the state blocks ``P_k[x, x]`` with weights ``G_k = ∂L/∂P_k[x, x]``, reverse mode runs

$$
Λ_K = G_K, \quad \frac{∂L}{∂F_k} = 2 Λ_{k+1} F_k \hat P_k, \quad
Λ_k = \mathrm{reset}^\top\big(F_k^\top Λ_{k+1} F_k\big) + G_k,
$$

``reset^T`` zeroing the draws' rows and columns where a period starts (their entries there are
constants). Everything is summed in a fixed order (compiled without fast-math), as the forward
recursion is, so that a gradient is the same on every machine.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, fastmath=False)
def noise_forward(a_mat: np.ndarray, b_mat: np.ndarray, gains: np.ndarray, floor_std: np.ndarray, fraction: np.ndarray,
                  tau_ff: np.ndarray, signal: bool,
                  hold: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The forward recursion, kept for `noise_backward`.

    Args:
        a_mat: ``A_k``, shape ``(K, s, s)``: the open loop's step (`sfcore.linearization.Linearisation.A`)
            or a cancelled loop's error step (`sfcore.covariance.computed_torque_covariance`'s ``F``).
        b_mat: ``B_k``, shape ``(K, s, n)``: how the torque noise enters.
        gains: ``K_k``, shape ``(K, n, s)``: the feedback whose torque's variance the noise's
            command share follows (zero feed-forward).
        floor_std: ``σ0`` per joint, shape ``(n,)`` [N m].
        fraction: ``c`` per joint, shape ``(n,)`` (read with ``signal``).
        tau_ff: The nominal torque, shape ``(K, n)`` [N m] (read with ``signal``).
        signal: Whether the noise has the command share: ``S_k = (diag σ0, diag c s_k)``, ``s_k =
            sqrt(τ_ff,k² + diag(K_k P_k K_kᵀ))``; else ``S_k = diag σ0``.
        hold: Control periods per noise period.

    Returns:
        ``F_k``'s ``x`` rows ``(A_k, B_k S_k)`` ``(K, s, s + d)``, ``P̂_k`` ``(K, s + d, s + d)``
        (``P_k[x, x]`` is its state block), ``P_K`` ``(s + d, s + d)`` and ``S_k`` ``(K, n, d)``.
    """
    count, s, n = a_mat.shape[0], a_mat.shape[1], b_mat.shape[2]
    d = 2 * n if signal else n
    size = s + d
    top = np.empty((count, s, size))
    spread = np.zeros((count, n, d))
    hat = np.empty((count, size, size))
    cov = np.zeros((size, size))
    rows = np.empty((s, size))
    for k in range(count):
        if k % hold == 0:
            cov[s:, :] = 0.0
            cov[:, s:] = 0.0
            for i in range(d):
                cov[s + i, s + i] = 1.0
        hat[k] = cov
        for i in range(n):
            spread[k, i, i] = floor_std[i]
            if signal:
                spread[k, i, n + i] = fraction[i] * np.sqrt(tau_ff[k, i] ** 2 + max(_feedback(gains[k], cov, i), 0.0))
        top[k, :, :s] = a_mat[k]
        for a in range(s):
            for j in range(d):
                total = 0.0
                for i in range(n):
                    total += b_mat[k, a, i] * spread[k, i, j]
                top[k, a, s + j] = total
        _rows_into(top[k], cov, rows)  # F P̂'s x rows
        for a in range(s):  # F P̂ Fᵀ: (x, x) = rows topᵀ, (x, ε) = rows' ε columns, (ε, ε) unchanged
            for b in range(s):
                total = 0.0
                for i in range(size):
                    total += rows[a, i] * top[k, b, i]
                cov[a, b] = total
            for b in range(s, size):
                cov[a, b] = rows[a, b]
                cov[b, a] = rows[a, b]
        for a in range(s):  # symmetrised, as the prediction does
            for b in range(a + 1):
                both = 0.5 * (cov[a, b] + cov[b, a])
                cov[a, b] = both
                cov[b, a] = both
    return top, hat, cov, spread


@numba.njit(cache=True, nogil=True, inline="always")
def _feedback(gain: np.ndarray, cov: np.ndarray, i: int) -> float:  # pragma: no cover - compiled
    """``(K P Kᵀ)_ii`` over the state block of ``cov``, each sum in order."""
    s = gain.shape[1]
    total = 0.0
    for a in range(s):
        row = 0.0
        for b in range(s):
            row += cov[a, b] * gain[i, b]
        total += gain[i, a] * row
    return total


@numba.njit(cache=True, nogil=True, fastmath=False)
def noise_backward(top: np.ndarray, hat: np.ndarray, spread: np.ndarray, b_mat: np.ndarray, gains: np.ndarray,
                   fraction: np.ndarray, tau_ff: np.ndarray, signal: bool, hold: int,
                   weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]:  # pragma: no cover - compiled
    """What ``L`` weighs each step's terms by (the module's recursion).

    Args:
        top: `noise_forward`'s ``F_k`` rows.
        hat: `noise_forward`'s ``P̂_k``.
        spread: `noise_forward`'s ``S_k``.
        b_mat: ``B_k``, shape ``(K, s, n)``.
        gains: ``K_k``, shape ``(K, n, s)``.
        fraction: ``c``, shape ``(n,)``.
        tau_ff: The nominal torque, shape ``(K, n)``.
        signal: Whether the noise has the command share.
        hold: Control periods per noise period.
        weights: ``G_k = ∂L/∂P_k[x, x]``, shape ``(K + 1, s, s)``, each symmetric.

    Returns:
        ``∂L/∂A_k`` ``(K, s, s)``, ``∂L/∂B_k`` ``(K, s, n)``, ``∂L/∂K_k`` ``(K, n, s)`` and
        ``∂L/∂τ_ff,k`` ``(K, n)``.
    """
    count, s, size = top.shape[0], top.shape[1], top.shape[2]
    n, d = b_mat.shape[2], spread.shape[2]
    rows = np.empty((s, size))
    w_a, w_b = np.zeros((count, s, s)), np.zeros((count, s, n))
    w_gain, w_tau = np.zeros((count, n, s)), np.zeros((count, n))
    lam = np.zeros((size, size))
    lam[:s, :s] = weights[count]
    times = np.empty((size, size))  # Λ F
    d_top = np.empty((s, size))  # ∂L/∂(F's x rows)
    by_spread = np.empty((n, d))
    for k in range(count - 1, -1, -1):
        _rows_into(top[k], hat[k], rows)  # F P̂'s x rows
        for a in range(s):  # ∂L/∂F = 2 Λ F P̂, its x rows: 2 (Λ_xx (top P̂) + Λ_xε P̂_ε)
            for b in range(size):
                total = 0.0
                for r in range(s):
                    total += lam[a, r] * rows[r, b]
                for r in range(s, size):
                    total += lam[a, r] * hat[k, r, b]
                d_top[a, b] = 2.0 * total
        for a in range(size):  # Λ F: (Λ F)[a, j] = Λ[a, :s] top[:, j] + Λ[a, j] for a draw's column j
            for j in range(size):
                total = 0.0
                for r in range(s):
                    total += lam[a, r] * top[k, r, j]
                if j >= s:
                    total += lam[a, j]
                times[a, j] = total
        for i in range(size):  # Fᵀ (Λ F)
            for j in range(size):
                total = 0.0
                for r in range(s):
                    total += top[k, r, i] * times[r, j]
                if i >= s:
                    total += times[i, j]
                lam[i, j] = total
        if k % hold == 0:  # P̂'s draws were set, not carried
            lam[s:, :] = 0.0
            lam[:, s:] = 0.0
        for i in range(size):
            for j in range(i + 1):
                both = 0.5 * (lam[i, j] + lam[j, i])
                lam[i, j] = both
                lam[j, i] = both
        for i in range(s):
            for j in range(s):
                lam[i, j] += weights[k, i, j]
        for a in range(s):
            for b in range(s):
                w_a[k, a, b] = d_top[a, b]
            for c in range(n):  # ∂L/∂B = ∂L/∂(B S) Sᵀ
                total = 0.0
                for j in range(d):
                    total += d_top[a, s + j] * spread[k, c, j]
                w_b[k, a, c] = total
        for c in range(n):  # ∂L/∂S = Bᵀ ∂L/∂(B S)
            for j in range(d):
                total = 0.0
                for a in range(s):
                    total += b_mat[k, a, c] * d_top[a, s + j]
                by_spread[c, j] = total
        if not signal:
            continue
        for i in range(n):  # S[i, n + i] = c_i r_i, r_i = sqrt(τ_i² + (K P_k Kᵀ)_ii): into τ, K and P_k
            if fraction[i] == 0.0 or spread[k, i, n + i] == 0.0:
                continue
            root = spread[k, i, n + i] / fraction[i]
            w_tau[k, i] = by_spread[i, n + i] * fraction[i] * tau_ff[k, i] / root
            if _feedback(gains[k], hat[k], i) <= 0.0:
                continue
            by_feedback = by_spread[i, n + i] * fraction[i] * 0.5 / root
            for a in range(s):
                row = 0.0
                for b in range(s):
                    row += hat[k, a, b] * gains[k, i, b]
                w_gain[k, i, a] = 2.0 * by_feedback * row
                for b in range(s):
                    lam[a, b] += by_feedback * gains[k, i, a] * gains[k, i, b]
    return w_a, w_b, w_gain, w_tau


@numba.njit(cache=True, nogil=True, inline="always")
def _rows_into(top: np.ndarray, cov: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out = top @ cov``, each entry summed in order."""
    for a in range(top.shape[0]):
        for b in range(cov.shape[1]):
            total = 0.0
            for i in range(cov.shape[0]):
                total += top[a, i] * cov[i, b]
            out[a, b] = total


@numba.njit(cache=True, nogil=True, fastmath=False)
def contracted_differences(weights: tuple[np.ndarray, ...], base: tuple[np.ndarray, ...], moved: tuple[np.ndarray, ...],
                           steps: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``∂L/∂z_k`` along each of a sample's moves ``(K, J)``: the weights ``∂L/∂θ`` on each of a
    sample's terms ``θ`` (``(K, n, n)`` each) times the terms' forward differences, ``base`` at
    each ``z_k`` ``(K, n, n)`` and ``moved`` at ``z_k + h e_j`` ``(J K, n, n)`` (sample ``k``'s
    ``J`` rows together), ``h = steps[k, j]``.
    """
    count, n, moves = weights[0].shape[0], weights[0].shape[1], steps.shape[1]
    out = np.empty((count, moves))
    for k in range(count):
        for j in range(moves):
            row = moves * k + j
            total = 0.0
            for t in range(len(weights)):
                for a in range(n):
                    for b in range(n):
                        total += weights[t][k, a, b] * (moved[t][row, a, b] - base[t][k, a, b])
            out[k, j] = total / steps[k, j]
    return out


@numba.njit(cache=True, nogil=True, fastmath=False)
def swapped_differences(weights: np.ndarray, base: np.ndarray, moved: np.ndarray,
                        steps: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``Σ_ij W[k, i, j] ∂T[k, i, c]/∂y_j`` ``(K, n)`` for a term ``T = ∂τ/∂x`` ``(K, n, n)``:
    a weight ``W`` on ``∂τ/∂y`` read as one on ``x`` (``∂²τ_i/∂y_j ∂x_c``, the mixed partials
    being equal), from ``T``'s forward differences in ``y``: ``base`` at each sample, ``moved``
    ``(K, n, n, n)`` at ``y_k + h e_j`` (``h = steps[k, j]``).
    """
    count, n = weights.shape[0], weights.shape[1]
    out = np.empty((count, n))
    for k in range(count):
        for c in range(n):
            total = 0.0
            for j in range(n):
                part = 0.0
                for i in range(n):
                    part += weights[k, i, j] * (moved[k, j, i, c] - base[k, i, c])
                total += part / steps[k, j]
            out[k, c] = total
    return out
