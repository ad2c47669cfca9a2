"""Compiled batched derivatives of the forward dynamics: ``∂q̈/∂q``, ``∂q̈/∂v`` and ``M⁻¹`` for
many states in one call, numba-compiled, for the linear covariance prediction; and those of the
inverse dynamics, ``∂RNEA/∂q``, ``∂RNEA/∂v`` and ``M``, for computed torque's (`rnea_derivatives_batch`).

Pinocchio's ``computeABADerivatives`` is the reference (``tests/test_aba_derivatives.py`` checks
this one against it to 1e-9 on every registry arm and on a chain of mixed, tilted joints, and
against finite differences of `sfcore.aba`). This version exists because the prediction needs
the derivatives at every sample of a trajectory: one Pinocchio call from Python costs 2-4 µs,
most of it the call itself, which on a two-joint arm is ten times the arithmetic.

The method is Pinocchio's (Carpentier and Mansard, RSS 2018): with ``q̈ = ABA(q, v, τ)`` and
``τ = RNEA(q, v, q̈)`` its inverse,

    ∂q̈/∂q = -M⁻¹ ∂RNEA/∂q,   ∂q̈/∂v = -M⁻¹ ∂RNEA/∂v,   ∂q̈/∂τ = M⁻¹,   M = ∂RNEA/∂q̈,

evaluated at ``(q, v, q̈)``. The RNEA's derivatives are taken forward (one tangent pass per
column) in the same aligned frames as `sfcore.aba`: joint ``j`` moves along ``S_j = e_2`` or
``e_5`` of its own spatial coordinates, and the only derivative of its transform is
``∂(X_j m)/∂q_j = -S_j × (X_j m)`` for a motion vector and ``∂(X_jᵀ f)/∂q_j = X_jᵀ (S_j ×* f)``
for a force.
"""

from __future__ import annotations

import numba
import numpy as np

from .aba import ChainDynamics, _aba_rows, _joint_frame
from .threads import usable_threads

#: What `_derivative_rows` computes: the forward dynamics' derivatives (the accelerations by ABA
#: first), the inverse dynamics' with the inertia, the inertia alone, or ``∂RNEA/∂v`` alone.
ACCELERATION, INVERSE, INERTIA, VELOCITY = 0, 1, 2, 3


def aba_derivatives_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                          threads: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Derivatives of the joint accelerations of a batch of states (no validation: callers check).

    Args:
        dynamics: The chain's constants (`sfcore.Arm.dynamics`).
        q: Postures, shape ``(K, n)`` [rad or m].
        v: Velocities, shape ``(K, n)`` [rad/s or m/s].
        tau: Torques, shape ``(K, n)`` [N m or N].
        threads: 1 runs in the calling thread; more splits the states over numba's threads (one
            fork and join per call, so a busy machine costs little; one in a forked process).

    Returns:
        ``(da_dq, da_dv, m_inv)``, each shape ``(K, n, n)``: ``∂q̈/∂q`` [1/s^2], ``∂q̈/∂v`` [1/s]
        and ``M⁻¹ = ∂q̈/∂τ`` [1/(kg m^2)], all full (not only a triangle).
    """
    q, v, tau = (np.ascontiguousarray(x, dtype=float) for x in (q, v, tau))
    count, n = q.shape
    acc = np.empty_like(q)
    da_dq, da_dv, m_inv = (np.empty((count, n, n)) for _ in range(3))
    _run(dynamics, q, v, tau, acc, (da_dq, da_dv, np.empty((0, n, n)), m_inv), ACCELERATION, threads)
    return da_dq, da_dv, m_inv


def rnea_derivatives_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                           threads: int = 1, velocity_terms: bool = True) -> tuple[np.ndarray, np.ndarray,
                                                                                   np.ndarray, np.ndarray]:
    """Derivatives of the inverse dynamics ``τ = RNEA(q, v, q̈)`` of a batch of states, and the
    inertia and its inverse there (no validation: callers check): what the linearised command of
    computed torque needs, ``δτ = ∂RNEA/∂q δq + ∂RNEA/∂v δv + M δq̈`` (`sfcore.covariance.computed_torque_covariance`).

    Args:
        dynamics: The chain's constants (`sfcore.Arm.dynamics`).
        q: Postures, shape ``(K, n)`` [rad or m].
        v: Velocities, shape ``(K, n)`` [rad/s or m/s].
        a: Accelerations, shape ``(K, n)`` [rad/s^2 or m/s^2].
        threads: As `aba_derivatives_batch`.
        velocity_terms: Compute ``∂RNEA/∂q`` and ``∂RNEA/∂v``; False leaves them zero and costs a
            third of the work (the inertia alone).

    Returns:
        ``(dtau_dq, dtau_dv, mass, m_inv)``, each shape ``(K, n, n)``: ``∂RNEA/∂q`` [N m/rad],
        ``∂RNEA/∂v`` [N m s/rad], ``M`` [kg m^2] and ``M⁻¹`` [1/(kg m^2)], all full.
    """
    q, v, a = (np.ascontiguousarray(x, dtype=float) for x in (q, v, a))
    count, n = q.shape
    dtau_dq, dtau_dv, mass, m_inv = (np.zeros((count, n, n)) for _ in range(4))
    _run(dynamics, q, v, a, a, (dtau_dq, dtau_dv, mass, m_inv), INVERSE if velocity_terms else INERTIA, threads)
    return dtau_dq, dtau_dv, mass, m_inv


def velocity_derivatives_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray,
                               threads: int = 1) -> np.ndarray:
    """``∂RNEA/∂v`` ``(K, n, n)`` [N m s/rad] of a batch of states alone (no validation), a third
    of `rnea_derivatives_batch`'s work: it does not depend on the accelerations.
    """
    q, v = (np.ascontiguousarray(x, dtype=float) for x in (q, v))
    count, n = q.shape
    dtau_dv, empty = np.zeros((count, n, n)), np.empty((0, n, n))
    _run(dynamics, q, v, np.zeros_like(q), np.zeros_like(q), (empty, dtau_dv, empty, empty), VELOCITY, threads)
    return dtau_dv


def _run(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, tau: np.ndarray, acc: np.ndarray,
         out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], what: int, threads: int) -> None:
    count = q.shape[0]
    threads = min(usable_threads(threads), numba.config.NUMBA_NUM_THREADS)
    if threads > 1 and count >= 32 * threads:
        numba.set_num_threads(threads)
        _derivatives_parallel(q, v, tau, acc, *out, threads, what, *dynamics.arrays)
    else:
        if what == ACCELERATION:
            _aba_rows(q, v, tau, acc, 0, count, *dynamics.arrays)
        _derivative_rows(q, v, acc, *out, 0, count, what, *dynamics.arrays)


@numba.njit(cache=True, parallel=True)
def _derivatives_parallel(q: np.ndarray, v: np.ndarray, tau: np.ndarray, acc: np.ndarray, d_q: np.ndarray,
                          d_v: np.ndarray, mass: np.ndarray, m_inv: np.ndarray, blocks: int, what: int,
                          rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
                          inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover
    count = q.shape[0]
    for block in numba.prange(blocks):
        first = block * count // blocks
        last = (block + 1) * count // blocks
        if what == ACCELERATION:
            _aba_rows(q, v, tau, acc, first, last, rotations, translations, revolute, index, inertias, armature,
                      base)
        _derivative_rows(q, v, acc, d_q, d_v, mass, m_inv, first, last, what, rotations, translations, revolute,
                         index, inertias, armature, base)


@numba.njit(cache=True, nogil=True, inline="always", fastmath=False)
def _motion_transform(b: np.ndarray, r: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = X m``: a parent's motion vector in the child's frame, ``(Bᵀ w, Bᵀ (u - r × w))``."""
    w0, w1, w2 = m[0], m[1], m[2]
    l0 = m[3] - (r[1] * w2 - r[2] * w1)
    l1 = m[4] - (r[2] * w0 - r[0] * w2)
    l2 = m[5] - (r[0] * w1 - r[1] * w0)
    for a in range(3):
        out[a] = b[0, a] * w0 + b[1, a] * w1 + b[2, a] * w2
        out[3 + a] = b[0, a] * l0 + b[1, a] * l1 + b[2, a] * l2


@numba.njit(cache=True, nogil=True, inline="always", fastmath=False)
def _force_to_parent(b: np.ndarray, r: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out += Xᵀ f``: a child's force in the parent's frame, ``(B n + r × B f, B f)``."""
    f0 = b[0, 0] * f[3] + b[0, 1] * f[4] + b[0, 2] * f[5]
    f1 = b[1, 0] * f[3] + b[1, 1] * f[4] + b[1, 2] * f[5]
    f2 = b[2, 0] * f[3] + b[2, 1] * f[4] + b[2, 2] * f[5]
    for a in range(3):
        out[a] += b[a, 0] * f[0] + b[a, 1] * f[1] + b[a, 2] * f[2]
    out[0] += r[1] * f2 - r[2] * f1
    out[1] += r[2] * f0 - r[0] * f2
    out[2] += r[0] * f1 - r[1] * f0
    out[3] += f0
    out[4] += f1
    out[5] += f2


@numba.njit(cache=True, nogil=True, inline="always", fastmath=False)
def _cross_motion(m: np.ndarray, x: np.ndarray, scale: float, out: np.ndarray) -> None:  # pragma: no cover
    """``out += scale (m × x)``, the spatial cross product of motion vectors."""
    out[0] += scale * (m[1] * x[2] - m[2] * x[1])
    out[1] += scale * (m[2] * x[0] - m[0] * x[2])
    out[2] += scale * (m[0] * x[1] - m[1] * x[0])
    out[3] += scale * (m[1] * x[5] - m[2] * x[4] + m[4] * x[2] - m[5] * x[1])
    out[4] += scale * (m[2] * x[3] - m[0] * x[5] + m[5] * x[0] - m[3] * x[2])
    out[5] += scale * (m[0] * x[4] - m[1] * x[3] + m[3] * x[1] - m[4] * x[0])


@numba.njit(cache=True, nogil=True, inline="always", fastmath=False)
def _cross_force(m: np.ndarray, f: np.ndarray, scale: float, out: np.ndarray) -> None:  # pragma: no cover
    """``out += scale (m ×* f)``, a motion vector crossed with a force."""
    out[0] += scale * (m[1] * f[2] - m[2] * f[1] + m[4] * f[5] - m[5] * f[4])
    out[1] += scale * (m[2] * f[0] - m[0] * f[2] + m[5] * f[3] - m[3] * f[5])
    out[2] += scale * (m[0] * f[1] - m[1] * f[0] + m[3] * f[4] - m[4] * f[3])
    out[3] += scale * (m[1] * f[5] - m[2] * f[4])
    out[4] += scale * (m[2] * f[3] - m[0] * f[5])
    out[5] += scale * (m[0] * f[4] - m[1] * f[3])


@numba.njit(cache=True, nogil=True, fastmath=False)
def _derivative_rows(q: np.ndarray, v: np.ndarray, acc: np.ndarray, d_q: np.ndarray, d_v: np.ndarray,
                     mass: np.ndarray, m_inv: np.ndarray, first: int, last: int, what: int, rotations: np.ndarray,
                     translations: np.ndarray, revolute: np.ndarray, index: np.ndarray, inertias: np.ndarray,
                     armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    """The derivatives of the states ``first .. last - 1``, whose accelerations are in ``acc``:
    ``what`` `ACCELERATION` writes ``∂q̈/∂q``, ``∂q̈/∂v`` into ``d_q``, ``d_v`` (``mass`` unused),
    `INVERSE` ``∂RNEA/∂q``, ``∂RNEA/∂v`` and ``M``, `INERTIA` ``M`` alone (``M⁻¹`` with each of
    those three), `VELOCITY` ``∂RNEA/∂v`` alone.
    """
    n = rotations.shape[0]
    rot = np.empty((n, 3, 3))
    off = np.empty((n, 3))
    axis = np.empty(n, dtype=np.int64)
    subspace = np.zeros((n, 6))  # S_j
    moved = np.empty((n, 6))  # X_j v_{j-1}
    moved_acc = np.empty((n, 6))  # X_j a_{j-1}
    vel = np.empty((n, 6))
    accel = np.empty((n, 6))
    force = np.empty((n, 6))  # f_j with its children's forces once the inward pass is done
    d_vel = np.empty(6)
    d_acc = np.empty(6)
    d_force = np.zeros((n, 6))
    tmp = np.empty(6)
    prev_v = np.empty(6)
    prev_a = np.empty(6)
    d_prev_v = np.empty(6)
    d_prev_a = np.empty(6)
    momentum = np.empty((n, 6))  # I_j v_j
    d_tau = np.empty((3 * n, n))  # rows: ∂RNEA/∂q_c, ∂RNEA/∂v_c, M's columns
    position = np.empty(n, dtype=np.int64)  # each q column's joint along the chain
    for j in range(n):
        axis[j] = 2 if revolute[j] else 5
        subspace[j, axis[j]] = 1.0
        position[index[j]] = j
    for k in range(first, last):
        # the nominal RNEA at (q, v, q̈): transforms, velocities, accelerations, forces
        for a in range(6):
            prev_v[a] = 0.0
            prev_a[a] = base[a]
        for j in range(n):
            col = index[j]
            _joint_frame(rotations[j], translations[j], revolute[j], q[k, col], rot[j], off[j])
            _motion_transform(rot[j], off[j], prev_v, moved[j])
            _motion_transform(rot[j], off[j], prev_a, moved_acc[j])
            for a in range(6):
                vel[j, a] = moved[j, a] + subspace[j, a] * v[k, col]
                accel[j, a] = moved_acc[j, a] + subspace[j, a] * acc[k, col]
            _cross_motion(vel[j], subspace[j], v[k, col], accel[j])
            _inertia_times(inertias[j], vel[j], momentum[j])
            _inertia_times(inertias[j], accel[j], force[j])
            _cross_force(vel[j], momentum[j], 1.0, force[j])
            prev_v[:] = vel[j]
            prev_a[:] = accel[j]
        for j in range(n - 1, 0, -1):
            _force_to_parent(rot[j], off[j], force[j], force[j - 1])
        # one tangent pass per column: direction kind 0 moves q_c, 1 moves v_c, 2 moves q̈_c. Joints
        # inboard of c do not move, so the outward pass starts at c's joint.
        rows = (2 * n, 3 * n) if what == INERTIA else (n, 2 * n) if what == VELOCITY else (0, 3 * n)
        for row in range(rows[0], rows[1]):  # M's columns alone, or ∂RNEA/∂v's
            kind, target = row // n, row % n
            start = position[target]
            for j in range(start):
                for a in range(6):
                    d_force[j, a] = 0.0
            for a in range(6):
                d_prev_v[a] = 0.0
                d_prev_a[a] = 0.0
            for j in range(start, n):
                col = index[j]
                seed = 1.0 if j == start else 0.0
                _motion_transform(rot[j], off[j], d_prev_a, d_acc)
                if kind == 2:  # M's column: no velocity moves, so f_j's tangent is I δa_j
                    d_acc[axis[j]] += seed
                    _inertia_times(inertias[j], d_acc, d_force[j])
                    d_prev_a[:] = d_acc
                    continue
                _motion_transform(rot[j], off[j], d_prev_v, d_vel)
                dv = seed if kind == 1 else 0.0
                if kind == 0 and seed != 0.0:
                    _cross_motion(subspace[j], moved[j], -1.0, d_vel)
                    _cross_motion(subspace[j], moved_acc[j], -1.0, d_acc)
                d_vel[axis[j]] += dv
                # a_j = X a + S q̈ + v_j × S q̇: its tangent has δv_j × S q̇ + v_j × S δq̇
                _cross_motion(d_vel, subspace[j], v[k, col], d_acc)
                if dv != 0.0:
                    _cross_motion(vel[j], subspace[j], dv, d_acc)
                # f_j = I a_j + v_j ×* I v_j
                _inertia_times(inertias[j], d_acc, d_force[j])
                _cross_force(d_vel, momentum[j], 1.0, d_force[j])
                _inertia_times(inertias[j], d_vel, tmp)
                _cross_force(vel[j], tmp, 1.0, d_force[j])
                d_prev_v[:] = d_vel
                d_prev_a[:] = d_acc
            for j in range(n - 1, -1, -1):
                col = index[j]
                d_tau[row, col] = d_force[j, axis[j]]
                if kind == 2 and col == target:
                    d_tau[row, col] += armature[col]
                if j == 0:
                    continue
                if kind == 0 and col == target:
                    _cross_force(subspace[j], force[j], 1.0, d_force[j])
                _force_to_parent(rot[j], off[j], d_force[j], d_force[j - 1])
        if what == VELOCITY:
            for a in range(n):
                for b in range(n):
                    d_v[k, a, b] = d_tau[n + b, a]
            continue
        _inverse_mass(d_tau, n, m_inv[k])
        if what == ACCELERATION:
            _accelerations(d_tau, n, m_inv[k], d_q[k], d_v[k])
        else:
            for a in range(n):
                for b in range(n):
                    mass[k, a, b] = d_tau[2 * n + b, a]
                    if what == INVERSE:
                        d_q[k, a, b] = d_tau[b, a]
                        d_v[k, a, b] = d_tau[n + b, a]


@numba.njit(cache=True, nogil=True, inline="always", fastmath=False)
def _inertia_times(inertia: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = I m`` (overwrites)."""
    for a in range(6):
        total = 0.0
        for e in range(6):
            total += inertia[a, e] * m[e]
        out[a] = total


@numba.njit(cache=True, nogil=True)
def _inverse_mass(d_tau: np.ndarray, n: int, m_inv: np.ndarray) -> None:  # pragma: no cover - compiled
    """``M⁻¹`` by Gauss-Jordan (M is symmetric positive definite: no pivoting needed). ``d_tau``'s
    rows are columns of the RNEA's Jacobians (see `_derivative_rows`).
    """
    work = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            work[a, b] = d_tau[2 * n + b, a]
            m_inv[a, b] = 1.0 if a == b else 0.0
    for p in range(n):
        scale = 1.0 / work[p, p]
        for b in range(n):
            work[p, b] *= scale
            m_inv[p, b] *= scale
        for a in range(n):
            if a != p:
                factor = work[a, p]
                if factor != 0.0:
                    for b in range(n):
                        work[a, b] -= factor * work[p, b]
                        m_inv[a, b] -= factor * m_inv[p, b]


@numba.njit(cache=True, nogil=True)
def _accelerations(d_tau: np.ndarray, n: int, m_inv: np.ndarray, da_dq: np.ndarray,
                   da_dv: np.ndarray) -> None:  # pragma: no cover - compiled
    """``∂q̈/∂q = -M⁻¹ ∂RNEA/∂q`` and ``∂q̈/∂v = -M⁻¹ ∂RNEA/∂v``."""
    for a in range(n):
        for b in range(n):
            sq = 0.0
            sv = 0.0
            for e in range(n):
                sq += m_inv[a, e] * d_tau[b, e]
                sv += m_inv[a, e] * d_tau[n + b, e]
            da_dq[a, b] = -sq
            da_dv[a, b] = -sv
