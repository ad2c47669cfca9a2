"""The output controllability matrix N of eq. (7), its SVD (eq. 9-10), and ``error_direction``
(N's or the output Gramian's, `sfcore.gramian`): where joint-torque noise moves the end point most (section III-A).

Under gravity the blocks ``C A^k B`` of ``N`` hold ``(-M^-1 G)^j M^-1``, of size ``|M^-1 G|^j``;
for a vertical arm (10-1000 s^-2) the SVD of eq. (7) follows the highest power ``j = n - 1``, not
the short-time response ``J M^-1``. Eq. (7) is the default; ``block_normalized=True`` (not the
paper's) scales each block to unit norm, and the short-horizon Gramian is the physical
alternative. For a horizontal arm (``G = 0``) the only block is ``J M^-1`` and all agree.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from .control import Controller
from .display import shape, summary, vector
from .exceptions import InvalidInputError, SingularPostureError, SingularPostureWarning
from .gramian import (  # noqa: F401  (the Gramian lived here; kept importable)
    gramian,
    gramian_direction,
    gramian_direction_from,
    output_gramian,
)
from .linearization import LinearModel, PostureTerms, closed_loop, linear_model, linearize, posture_terms
from .model import Arm
from .posture import generic_rank
from .sign_convention import positive_first, sign_fix

#: Sources of the error direction: eq. (7)'s ``u_N1`` or the output Gramian's principal axis.
DIRECTION_SOURCES = ("N", "gramian")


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
        block_normalized: Scale each non-zero block ``C A^k B`` to unit norm (not the paper's N).
    """
    blocks = controllability_blocks(lin)
    if block_normalized:
        norms = np.linalg.norm(blocks, axis=(1, 2))
        scale = np.where(norms > 0.0, 1.0 / np.where(norms > 0.0, norms, 1.0), 0.0)
        blocks = blocks * scale[:, None, None]
    return np.concatenate(list(blocks), axis=1)


def _rank(s: np.ndarray, shape: tuple[int, int], rtol: float | None) -> np.ndarray:
    return np.sum(s > ((max(shape) * np.finfo(float).eps) if rtol is None else rtol) * s[..., :1], axis=-1)


@dataclass(frozen=True)
class OutputControllability:
    """N of eq. (7) at one posture with its economy SVD ``N = U diag(S) Vt``, eq. (9)-(10).

    Sign convention: each column of ``U`` (and the matching row of ``Vt``) is flipped so that its
    largest-magnitude entry is positive: ``u1`` is deterministic (the paper uses its direction).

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

    def __repr__(self) -> str:
        return self.format()

    def format(self) -> str:
        """A few lines: N's shape and rank, u_N1, the singular values."""
        return summary(f"OutputControllability: N {self.N.shape}, rank {self.rank}",
                       [("u_N1", vector(self.u1)), ("singular values", vector(self.S, ".4g"))]).text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: u_N1, the singular values, the rank (not N itself)."""
        return {"u1": self.u1.tolist(), "singular_values": self.S.tolist(), "rank": int(self.rank),
                "N_shape": list(self.N.shape)}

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
    q: ArrayLike,
    block_normalized: bool = False,
    rtol: float | None = None,
    on_singular: str = "warn",
    *,
    controller: Controller | None = None,
) -> OutputControllability:
    """Output controllability matrix of the arm linearised at ``q`` and its SVD (eq. 5, 7, 9).

    Args:
        arm: The arm.
        q: Posture, shape ``(n,)`` [rad or m].
        block_normalized: Use the block-normalised variant (see the module docstring).
        rtol: Relative tolerance for the rank; default ``max(N.shape) * eps``.
        on_singular: What to do when N loses rank: ``"warn"`` (SingularPostureWarning),
            ``"raise"`` (SingularPostureError) or ``"ignore"``.
        controller: The feedback holding ``q`` (`sfcore.control`): N of the closed loop
            ``A - B K`` (`sfcore.linearization.closed_loop`); None: the paper's open-loop N.
    """
    if on_singular not in ("warn", "raise", "ignore"):
        raise InvalidInputError(f"on_singular should be 'warn', 'raise' or 'ignore', got {on_singular!r}")
    lin = linearize(arm, q) if controller is None else closed_loop(linearize(arm, q), controller.rest_gain(arm, q))
    n_mat = output_controllability_matrix(lin, block_normalized)
    u, s, vt = np.linalg.svd(n_mat, full_matrices=False)
    sign = sign_fix(u)
    u = u * sign
    vt = vt * sign[:, None]
    rank = int(_rank(s, n_mat.shape, rtol))
    if rank < arm.m:
        message = (f"N has rank {rank} < m = {arm.m} at q = {np.asarray(q)}: a singular posture, "
                   f"singular values {s}") if not (hint := planar_hint(arm)) else hint
        if on_singular == "raise":
            raise SingularPostureError(message)
        if on_singular == "warn":
            warnings.warn(message, SingularPostureWarning, stacklevel=2)
    return OutputControllability(n_mat, u, s, vt, rank)


def planar_hint(arm: Arm) -> str:
    """What to say when N loses rank because the arm moves in a plane at every posture (a planar
    URDF loaded with the default ``axes="xyz"``), not at one singular posture: the axes to load it
    with; "" when the arm is not planar in its output axes.
    """
    rank = generic_rank(arm.jacobian, arm.lower_limits, arm.upper_limits)
    if rank >= arm.m:
        return ""
    normal = np.linalg.svd(arm.jacobian(arm.q_home))[0][:, -1]  # the output direction it never moves in
    still = int(np.argmax(np.abs(normal)))
    axes = "".join(axis for i, axis in enumerate(arm.axes) if i != still)
    advice = (f"load it with axes={axes!r}, the axes it moves in" if abs(abs(normal[still]) - 1.0) < 1e-9
              else f"choose {rank} output axes it moves in")
    return (f"{arm.name} moves in a plane: its Jacobian has rank {rank} < m = {arm.m} at every posture, so N "
            f"has too; {advice} (Arm.from_urdf(..., axes=...), or robot.axes in a config)")


@dataclass(frozen=True)
class ControllabilityPath:
    """N and its SVD at every posture of a path (see `OutputControllability`).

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

    def __repr__(self) -> str:
        return self.format()

    def format(self) -> str:
        """A few lines: the number of postures, the shapes, the range of sigma_1."""
        return summary(f"ControllabilityPath: {self.N.shape[0]} postures",
                       [("N", shape(self.N)), ("u1", shape(self.u1)),
                        ("sigma_1 range", f"{self.sigma1.min():.4g} .. {self.sigma1.max():.4g}")]).text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: u_N1 ``(K, m)``, the singular values ``(K, m)`` and the ranks ``(K,)``."""
        return {"u1": self.u1.tolist(), "singular_values": self.S.tolist(), "rank": self.rank.tolist()}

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
    n_mats = np.stack([output_controllability_matrix(linear_model(posture_terms(arm, q, check=False)),
                                                     block_normalized) for q in q_path])  # checked above, once
    u, s, _ = np.linalg.svd(n_mats, full_matrices=False)
    u = u * sign_fix(u)[:, None, :]
    return ControllabilityPath(n_mats, u, s, _rank(s, n_mats.shape[1:], rtol))


# ----------------------------------------------------------------------------- fast paths
@numba.njit(cache=True, nogil=True)
def _nonzero_blocks(mass: np.ndarray, gravity_jacobian: np.ndarray, jac: np.ndarray,
                    block_normalized: bool) -> np.ndarray:  # pragma: no cover - compiled
    """The non-zero blocks ``J K^j M^-1`` (``K = -M^-1 G``, ``j = 0 .. n-1``) of N side by side,
    shape ``(m, n^2)``: the blocks ``C A^k B`` of even ``k`` are zero, so N's SVD is theirs.
    """
    m_inv = np.linalg.inv(mass)
    m_inv = 0.5 * (m_inv + m_inv.T)
    k_mat = -(m_inv @ gravity_jacobian)
    n, m = mass.shape[0], jac.shape[0]
    out = np.empty((m, n * n))
    power = m_inv
    for j in range(n):
        block = jac @ power
        if block_normalized:
            norm = np.sqrt(np.sum(block * block))
            block = block / norm if norm > 0 else block
        out[:, j * n:(j + 1) * n] = block
        power = k_mat @ power
    return out


def n_direction(terms: PostureTerms, block_normalized: bool = False) -> np.ndarray:
    """``u_N1`` of eq. (7)-(9) from the posture terms, shape ``(m,)``, with the sign convention of
    `OutputControllability`; the same vector as `output_controllability`'s, built
    from the ``n`` non-zero blocks only (compiled).
    """
    return _n_direction(terms.mass, terms.gravity_jacobian, terms.jacobian, block_normalized)


@numba.njit(cache=True, nogil=True)
def _n_direction(mass: np.ndarray, gravity_jacobian: np.ndarray, jac: np.ndarray,
                 block_normalized: bool) -> np.ndarray:  # pragma: no cover - compiled
    u = np.linalg.svd(_nonzero_blocks(mass, gravity_jacobian, jac, block_normalized), full_matrices=False)[0][:, 0]
    return positive_first(u)


def error_direction(arm: Arm, q: ArrayLike, source: str = "N", gramian_horizon: float = 0.1,
                    block_normalized: bool = False, terms: PostureTerms | None = None) -> np.ndarray:
    """The end-point direction in which torque noise acts most at posture ``q``, shape ``(m,)``.

    Args:
        arm: The arm.
        q: Posture, shape ``(n,)`` [rad or m].
        source: ``"N"`` (``u_N1`` of eq. 7, the paper's) or ``"gramian"`` (the output Gramian's
            principal axis over ``gramian_horizon``, meaningful under gravity).
        gramian_horizon: Horizon of the Gramian [s].
        block_normalized: For ``"N"``, the block-normalised variant (see the module docstring).
        terms: The posture terms at ``q`` if the caller has them (then ``q`` is not re-read).
    """
    if source not in DIRECTION_SOURCES:
        raise InvalidInputError(f"the direction source should be one of {DIRECTION_SOURCES}, got {source!r}")
    terms = posture_terms(arm, q) if terms is None else terms
    if source == "gramian":
        return gramian_direction_from(terms, gramian_horizon)
    return n_direction(terms, block_normalized)
