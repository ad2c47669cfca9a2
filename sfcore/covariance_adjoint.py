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
def feedforward_forward(a_mat: np.ndarray, b_mat: np.ndarray, spread: np.ndarray,
                        hold: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The forward recursion, kept for `feedforward_backward`.

    Args:
        a_mat: ``A_k``, shape ``(K, 2n, 2n)`` (`sfcore.linearization.Linearisation.A`: ``v' = v + dt
            (a_q δq + a_v δv + M⁻¹ w)``, ``q' = q + dt v'``).
        b_mat: ``B_k = (dt² M⁻¹, dt M⁻¹)``, shape ``(K, 2n, n)``.
        spread: ``S_k``, the noise ``w_k = S_k ε``, shape ``(K, n, d)`` [N m].
        hold: Control periods per noise period.

    Returns:
        ``F_k``'s ``x`` rows ``(A_k, B_k S_k)`` ``(K, 2n, 2n + d)``, ``P̂_k`` ``(K, 2n + d, 2n + d)``
        (``P_k[x, x]`` is its state block) and ``P_K`` ``(2n + d, 2n + d)``.
    """
    count, s = a_mat.shape[0], a_mat.shape[1]
    n, d = b_mat.shape[2], spread.shape[2]
    size = s + d
    top = np.empty((count, s, size))
    for k in range(count):
        top[k, :, :s] = a_mat[k]
        for a in range(s):
            for j in range(d):
                total = 0.0
                for i in range(n):
                    total += b_mat[k, a, i] * spread[k, i, j]
                top[k, a, s + j] = total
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
    return top, hat, cov


@numba.njit(cache=True, nogil=True, fastmath=False)
def feedforward_backward(top: np.ndarray, hat: np.ndarray, b_mat: np.ndarray, spread: np.ndarray, hold: int, dt: float,
                         weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                       np.ndarray]:  # pragma: no cover - compiled
    """What ``L`` weighs each step's ABA derivatives and noise by (the module's recursion), from
    `feedforward_forward`'s ``top`` and ``hat``.

    Args:
        top: `feedforward_forward`'s ``F_k`` rows.
        hat: `feedforward_forward`'s ``P̂_k``.
        b_mat: ``B_k``, shape ``(K, 2n, n)``.
        spread: ``S_k``, shape ``(K, n, d)``.
        hold: Control periods per noise period.
        dt: The control period [s].
        weights: ``G_k = ∂L/∂P_k[x, x]``, shape ``(K + 1, 2n, 2n)``, each symmetric.

    Returns:
        ``∂L/∂a_q``, ``∂L/∂a_v``, ``∂L/∂M⁻¹`` ``(K, n, n)`` and ``∂L/∂S_k`` ``(K, n, d)``, where
        ``a_q = ∂q̈/∂q``, ``a_v = ∂q̈/∂v`` and ``M⁻¹`` are those of sample ``k``.
    """
    count, s, size = top.shape[0], top.shape[1], top.shape[2]
    n, d = b_mat.shape[2], spread.shape[2]
    rows = np.empty((s, size))
    w_aq, w_av, w_minv = np.zeros((count, n, n)), np.zeros((count, n, n)), np.zeros((count, n, n))
    w_spread = np.zeros((count, n, d))
    lam = np.zeros((size, size))
    lam[:s, :s] = weights[count]
    times = np.empty((size, size))  # Λ F
    d_top = np.empty((s, size))  # ∂L/∂(F's x rows)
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
        # A = (I + dt² a_q, dt I + dt² a_v; dt a_q, I + dt a_v), B S = (dt² M⁻¹ S; dt M⁻¹ S)
        for i in range(n):
            for j in range(n):
                w_aq[k, i, j] = dt * dt * d_top[i, j] + dt * d_top[n + i, j]
                w_av[k, i, j] = dt * dt * d_top[i, n + j] + dt * d_top[n + i, n + j]
        for i in range(n):
            for j in range(d):  # ∂L/∂(M⁻¹ S) = dt² (x's q rows) + dt (its v rows)
                through = dt * dt * d_top[i, s + j] + dt * d_top[n + i, s + j]
                for c in range(n):  # ∂L/∂M⁻¹[i, c] += through S[c, j]
                    w_minv[k, i, c] += through * spread[k, c, j]
        for c in range(n):  # ∂L/∂S = Bᵀ ∂L/∂(B S)
            for j in range(d):
                total = 0.0
                for a in range(s):
                    total += b_mat[k, a, c] * d_top[a, s + j]
                w_spread[k, c, j] = total
    return w_aq, w_av, w_minv, w_spread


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
def contracted_differences(w_aq: np.ndarray, w_av: np.ndarray, w_minv: np.ndarray, base: tuple[np.ndarray, ...],
                           moved: tuple[np.ndarray, ...], steps: np.ndarray) -> np.ndarray:  # pragma: no cover
    """``∂L/∂z_k`` for each sample's ``z_k = (q_k, v_k, τ_k)`` ``(K, 3n)``: the weights of
    `feedforward_adjoint` times the forward differences of the ABA derivatives ``(a_q, a_v, M⁻¹)``,
    ``base`` at each ``z_k`` ``(K, n, n)`` and ``moved`` at ``z_k + h e_j`` ``(3n K, n, n)``
    (sample ``k``'s ``3n`` rows together), ``h = steps[k, j]``.
    """
    count, n = w_aq.shape[0], w_aq.shape[1]
    out = np.empty((count, 3 * n))
    for k in range(count):
        for j in range(3 * n):
            row = 3 * n * k + j
            total = 0.0
            for a in range(n):
                for b in range(n):
                    total += w_aq[k, a, b] * (moved[0][row, a, b] - base[0][k, a, b])
                    total += w_av[k, a, b] * (moved[1][row, a, b] - base[1][k, a, b])
                    total += w_minv[k, a, b] * (moved[2][row, a, b] - base[2][k, a, b])
            out[k, j] = total / steps[k, j]
    return out
