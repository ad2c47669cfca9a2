"""The output controllability matrix N of eq. (7) and its singular value decomposition, eq. (9)-(10).

The singular vector ``u_N1`` of the largest singular value is the end-point direction in which
joint-torque noise acts most strongly (section III-A).

A caution for arms under gravity. The blocks ``C A^k B`` of ``N`` contain ``(-M^-1 G)^j M^-1``,
whose size grows like ``|M^-1 G|^j`` [1/s^2]^j. For a vertical arm ``|M^-1 G|`` can be 10-1000
s^-2, so the SVD of eq. (7) is dominated by the highest power ``j = n - 1`` and ``u_N1`` then
follows ``J (M^-1 G)^(n-1) M^-1`` rather than the short-time response ``J M^-1``. We implement
eq. (7) faithfully by default; ``block_normalized=True`` scales each block to unit Frobenius
norm first, a clearly non-paper variant that weighs every power equally. For a horizontal arm
(``G = 0``) the only non-zero block is ``J M^-1`` and both agree.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .exceptions import SingularPostureError, SingularPostureWarning
from .linearization import LinearModel, linearize
from .model import Arm


def controllability_blocks(lin: LinearModel) -> np.ndarray:
    """The blocks ``C A^k B`` of eq. (7) for ``k = 0 .. 2n-1``; shape ``(2n, m, n)``."""
    a_mat, b_mat, c_mat = lin
    two_n = a_mat.shape[0]
    blocks = np.empty((two_n, c_mat.shape[0], b_mat.shape[1]))
    power_b = b_mat
    for k in range(two_n):
        blocks[k] = c_mat @ power_b
        power_b = a_mat @ power_b
    return blocks


def output_controllability_matrix(lin: LinearModel, block_normalized: bool = False) -> np.ndarray:
    """N = C [B, AB, ..., A^(2n-1) B] of eq. (7); shape ``(m, 2n^2)``.

    Args:
        lin: The linear model of eq. (5).
        block_normalized: Scale each non-zero block ``C A^k B`` to unit Frobenius norm
            (not the paper's N; see the module docstring).
    """
    blocks = controllability_blocks(lin)
    if block_normalized:
        norms = np.linalg.norm(blocks, axis=(1, 2))
        scale = np.where(norms > 0.0, 1.0 / np.where(norms > 0.0, norms, 1.0), 0.0)
        blocks = blocks * scale[:, None, None]
    return np.concatenate(list(blocks), axis=1)


def _sign_fix(u: np.ndarray) -> np.ndarray:
    """+1 or -1 per column so that each column's largest-magnitude entry is positive."""
    idx = np.argmax(np.abs(u), axis=-2)
    picked = np.take_along_axis(u, idx[..., None, :], axis=-2)[..., 0, :]
    return np.where(picked < 0.0, -1.0, 1.0)


def _rank(s: np.ndarray, shape: tuple[int, int], rtol: float | None) -> np.ndarray:
    tol = (max(shape) * np.finfo(float).eps) if rtol is None else rtol
    return np.sum(s > tol * s[..., :1], axis=-1)


@dataclass(frozen=True)
class OutputControllability:
    """N of eq. (7) at one posture with its economy SVD ``N = U diag(S) Vt``, eq. (9)-(10).

    Sign convention: each left singular vector (column of ``U``) is flipped so that its entry of
    largest magnitude is positive, and the matching row of ``Vt`` with it, so ``u1`` is
    deterministic. Its direction, not its sign, is what the paper uses.

    Attributes:
        N: Output controllability matrix, shape ``(m, 2n^2)`` [m/(N m s^k)].
        U: Left singular vectors as columns, shape ``(m, m)``.
        S: Singular values, descending, shape ``(m,)``.
        Vt: Right singular vectors as rows (economy form), shape ``(m, 2n^2)``.
        rank: Numerical rank of N (singular values above ``rtol * S[0]``).
    """

    N: np.ndarray
    U: np.ndarray
    S: np.ndarray
    Vt: np.ndarray
    rank: int

    @property
    def u1(self) -> np.ndarray:
        """The singular vector ``u_N1``, unit length, shape ``(m,)``."""
        return self.U[:, 0]

    @property
    def sigma1(self) -> float:
        """The largest singular value ``σ_N1``."""
        return float(self.S[0])

    @property
    def full_rank(self) -> bool:
        """True when N has rank m: the end point can be steered in every output direction."""
        return self.rank == self.U.shape[0]


def output_controllability(
    arm: Arm,
    q: object,
    block_normalized: bool = False,
    rtol: float | None = None,
    on_singular: str = "warn",
) -> OutputControllability:
    """Output controllability matrix of the arm linearised at ``q`` and its SVD (eq. 5, 7, 9).

    Args:
        arm: The arm.
        q: Posture, shape ``(n,)`` [rad or m].
        block_normalized: Use the block-normalised variant (see the module docstring).
        rtol: Relative tolerance for the rank; default ``max(N.shape) * eps``.
        on_singular: What to do when N loses rank: ``"warn"`` (SingularPostureWarning),
            ``"raise"`` (SingularPostureError) or ``"ignore"``.
    """
    if on_singular not in ("warn", "raise", "ignore"):
        raise ValueError(f"on_singular should be 'warn', 'raise' or 'ignore', got {on_singular!r}")
    n_mat = output_controllability_matrix(linearize(arm, q), block_normalized)
    u, s, vt = np.linalg.svd(n_mat, full_matrices=False)
    sign = _sign_fix(u)
    u = u * sign
    vt = vt * sign[:, None]
    rank = int(_rank(s, n_mat.shape, rtol))
    if rank < arm.m:
        message = (f"N has rank {rank} < m = {arm.m} at q = {np.asarray(q)}: a singular posture, "
                   f"singular values {s}")
        if on_singular == "raise":
            raise SingularPostureError(message)
        if on_singular == "warn":
            warnings.warn(message, SingularPostureWarning, stacklevel=2)
    return OutputControllability(n_mat, u, s, vt, rank)


@dataclass(frozen=True)
class ControllabilityPath:
    """N and its SVD at every posture of a path (see :class:`OutputControllability`).

    Attributes:
        N: Shape ``(K, m, 2n^2)``.
        U: Shape ``(K, m, m)``.
        S: Shape ``(K, m)``, descending per row.
        rank: Shape ``(K,)``.
    """

    N: np.ndarray
    U: np.ndarray
    S: np.ndarray
    rank: np.ndarray

    @property
    def u1(self) -> np.ndarray:
        """The singular vector at each posture, shape ``(K, m)``."""
        return self.U[:, :, 0]

    @property
    def sigma1(self) -> np.ndarray:
        """The largest singular value at each posture, shape ``(K,)``."""
        return self.S[:, 0]


def output_controllability_along(
    arm: Arm, q_path: np.ndarray, block_normalized: bool = False, rtol: float | None = None
) -> ControllabilityPath:
    """Evaluate N and its SVD along a path of postures in one call.

    Args:
        arm: The arm.
        q_path: Postures, shape ``(K, n)`` [rad or m].
        block_normalized: Use the block-normalised variant.
        rtol: Relative tolerance for the rank.
    """
    q_path = arm.check_batch(q_path)
    n_mats = np.stack([output_controllability_matrix(linearize(arm, q), block_normalized)
                       for q in q_path])
    u, s, _ = np.linalg.svd(n_mats, full_matrices=False)
    u = u * _sign_fix(u)[:, None, :]
    return ControllabilityPath(n_mats, u, s, _rank(s, n_mats.shape[1:], rtol))
