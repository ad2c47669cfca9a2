"""Compiled batched inverse dynamics of a serial chain: the recursive Newton-Euler algorithm (RNEA)
for many states at once, for the computed-torque controller inside the Monte Carlo loop.

Pinocchio's ``rnea`` is the reference (``tests/test_inverse_dynamics.py`` checks this one against
it to 1e-10 on every registry arm and on a chain of mixed, tilted joints, and against the
compiled ABA: ``RNEA(q, v, ABA(q, v, τ)) = τ``). The frames are the joint-aligned ones of
`sfcore.aba`: joint ``j`` moves along ``S_j = e_2`` (revolute) or ``e_5`` (prismatic).

1. outwards: ``v_j = X_j v_{j-1} + S_j q̇_j``, ``a_j = X_j a_{j-1} + S_j q̈_j + v_j × S_j q̇_j``
   from ``a_0 = (0, -g)``, and ``f_j = I_j a_j + v_j ×* I_j v_j``;
2. inwards: ``τ_j = S_jᵀ f_j + armature_j q̈_j``, and the parent gets ``X_jᵀ f_j``.
"""

from __future__ import annotations

import numba
import numpy as np

from .aba import ChainDynamics, _joint_frame
from .aba_derivatives import _cross_force, _cross_motion, _force_to_parent, _inertia_times, _motion_transform
from .threads import run_rows


def rnea_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray,
               threads: int = 1) -> np.ndarray:
    """Joint torques of a batch of states, in place (no validation: callers check).

    Args:
        dynamics: The chain's constants (`sfcore.Arm.dynamics`).
        q: Postures, shape ``(K, n)`` [rad or m], C-contiguous.
        v: Velocities, shape ``(K, n)`` [rad/s or m/s].
        a: Accelerations, shape ``(K, n)`` [rad/s^2 or m/s^2].
        out: Torques ``M(q) a + h(q, v) + g(q)``, shape ``(K, n)`` [N m or N], written.
        threads: 1 runs in the calling thread; more splits the states over numba's threads
            (one in a forked process, `sfcore.threads`).

    Returns:
        ``out``.
    """
    run_rows(_rnea_rows, _rnea_parallel, (q, v, a, out), q.shape[0], dynamics.arrays, threads)
    return out


@numba.njit(cache=True, parallel=True)
def _rnea_parallel(q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray, blocks: int,
                   rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
                   inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover
    count = q.shape[0]
    for block in numba.prange(blocks):
        first = block * count // blocks
        last = (block + 1) * count // blocks
        _rnea_rows(q, v, a, out, first, last, rotations, translations, revolute, index, inertias, armature, base)


@numba.njit(cache=True, nogil=True, fastmath={"contract", "nsz", "arcp"})
def _rnea_rows(q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray, first: int, last: int,
               rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
               inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    """RNEA for the rows ``first .. last - 1``, the torques into ``out`` ``(K, n)``."""
    n = rotations.shape[0]
    rot = np.empty((n, 3, 3))
    off = np.empty((n, 3))
    axis = np.empty(n, dtype=np.int64)
    subspace = np.zeros((n, 6))
    vel = np.empty(6)
    accel = np.empty(6)
    prev_v = np.empty(6)
    prev_a = np.empty(6)
    momentum = np.empty(6)
    force = np.empty((n, 6))
    for j in range(n):
        axis[j] = 2 if revolute[j] else 5
        subspace[j, axis[j]] = 1.0
    for k in range(first, last):
        for e in range(6):
            prev_v[e] = 0.0
            prev_a[e] = base[e]
        for j in range(n):
            col = index[j]
            _joint_frame(rotations[j], translations[j], revolute[j], q[k, col], rot[j], off[j])
            _motion_transform(rot[j], off[j], prev_v, vel)
            _motion_transform(rot[j], off[j], prev_a, accel)
            vel[axis[j]] += v[k, col]
            accel[axis[j]] += a[k, col]
            _cross_motion(vel, subspace[j], v[k, col], accel)
            _inertia_times(inertias[j], vel, momentum)
            _inertia_times(inertias[j], accel, force[j])
            _cross_force(vel, momentum, 1.0, force[j])
            prev_v[:] = vel
            prev_a[:] = accel
        for j in range(n - 1, -1, -1):
            col = index[j]
            out[k, col] = force[j, axis[j]] + armature[col] * a[k, col]
            if j > 0:
                _force_to_parent(rot[j], off[j], force[j], force[j - 1])
