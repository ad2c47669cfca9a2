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
from .aba_lanes import _add_force_to_parent, _joint_turn, _motion_to_child
from .kinematics import joint_sincos
from .lanes import LANES, add, load, mul, packed, scale, splat, store, sub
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


@numba.njit(cache=True, nogil=True, fastmath=False)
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


@packed
@numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath=False)
def rnea_lane_rows(q, v, a, out, first, last, rotations, translations, revolute, index, inertias, armature,
                   base):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """`_rnea_rows` (same arguments, the torques to 1e-12) eight trials at a time, on the lane
    tuples of `sfcore.lanes` and the turned frames' two plane rotations of `sfcore.aba_lanes`.
    Its callers are `sfcore.lanes.packed` too.
    """
    n, count = rotations.shape[0], last - first
    groups = (count + LANES - 1) // LANES
    sines, cosines = np.empty((n, count)), np.empty((n, count))
    joint_sincos(q[first:last], index, sines, cosines)
    angle_l, rate_l, acc_l = np.empty((n, LANES)), np.empty((n, LANES)), np.empty((n, LANES))
    sin_l, cos_l = np.empty((n, LANES)), np.empty((n, LANES))
    turn, off, force = np.empty((2 * n, LANES)), np.empty((3 * n, LANES)), np.empty((6 * n, LANES))
    h, torque = np.empty((6, LANES)), np.empty((1, LANES))
    zero = splat(0.0)
    for g in range(groups):
        for j in range(n):
            col = index[j]
            for lane in range(LANES):
                row = min(g * LANES + lane, count - 1)
                k = first + row
                angle_l[j, lane], rate_l[j, lane], acc_l[j, lane] = q[k, col], v[k, col], a[k, col]
                sin_l[j, lane], cos_l[j, lane] = sines[j, row], cosines[j, row]
        wp0 = wp1 = wp2 = vp0 = vp1 = vp2 = zero
        ap0, ap1, ap2 = splat(base[0]), splat(base[1]), splat(base[2])
        ap3, ap4, ap5 = splat(base[3]), splat(base[4]), splat(base[5])
        for j in range(n):  # outwards: velocities, accelerations, the bodies' forces
            angle, rate, qdd = load(angle_l, j), load(rate_l, j), load(acc_l, j)
            ca, sa = rotations[j, 2, 2], -rotations[j, 1, 2]
            c, s, o0, o1, o2 = _joint_turn(rotations[j], translations[j], revolute[j], angle, load(cos_l, j),
                                           load(sin_l, j))
            store(turn, 2 * j, c)
            store(turn, 2 * j + 1, s)
            store(off, 3 * j, o0)
            store(off, 3 * j + 1, o1)
            store(off, 3 * j + 2, o2)
            w0, w1, w2, u0, u1, u2 = _motion_to_child(wp0, wp1, wp2, vp0, vp1, vp2, o0, o1, o2, ca, sa, c, s)
            b0, b1, b2, e0, e1, e2 = _motion_to_child(ap0, ap1, ap2, ap3, ap4, ap5, o0, o1, o2, ca, sa, c, s)
            if revolute[j]:  # + S q̈ + v × S q̇, v × (q̇ e_z, 0) = (w × q̇ e_z, u × q̇ e_z)
                w2 = add(w2, rate)
                b0, b1, b2 = add(b0, mul(w1, rate)), sub(b1, mul(w0, rate)), add(b2, qdd)
                e0, e1 = add(e0, mul(u1, rate)), sub(e1, mul(u0, rate))
            else:  # v × (0, q̇ e_z) = (0, w × q̇ e_z)
                u2 = add(u2, rate)
                e0, e1, e2 = add(e0, mul(w1, rate)), sub(e1, mul(w0, rate)), add(e2, qdd)
            inertia = inertias[j]
            for row in range(6):  # I v
                store(h, row, add(add(add(add(add(scale(inertia[row, 0], w0), scale(inertia[row, 1], w1)),
                                                  scale(inertia[row, 2], w2)), scale(inertia[row, 3], u0)),
                                          scale(inertia[row, 4], u1)), scale(inertia[row, 5], u2)))
            h0, h1, h2, h3, h4, h5 = load(h, 0), load(h, 1), load(h, 2), load(h, 3), load(h, 4), load(h, 5)
            p = (sub(add(sub(mul(w1, h2), mul(w2, h1)), mul(u1, h5)), mul(u2, h4)),  # v ×* I v
                 sub(add(sub(mul(w2, h0), mul(w0, h2)), mul(u2, h3)), mul(u0, h5)),
                 sub(add(sub(mul(w0, h1), mul(w1, h0)), mul(u0, h4)), mul(u1, h3)),
                 sub(mul(w1, h5), mul(w2, h4)), sub(mul(w2, h3), mul(w0, h5)), sub(mul(w0, h4), mul(w1, h3)))
            for row in range(6):  # f = I a + v ×* I v
                store(force, 6 * j + row,
                      add(add(add(add(add(add(scale(inertia[row, 0], b0), scale(inertia[row, 1], b1)),
                                          scale(inertia[row, 2], b2)), scale(inertia[row, 3], e0)),
                                  scale(inertia[row, 4], e1)), scale(inertia[row, 5], e2)), p[row]))
            wp0, wp1, wp2, vp0, vp1, vp2 = w0, w1, w2, u0, u1, u2
            ap0, ap1, ap2, ap3, ap4, ap5 = b0, b1, b2, e0, e1, e2
        for j in range(n - 1, -1, -1):  # inwards: τ_j = S_jᵀ f_j + armature q̈_j; the parent gets X_jᵀ f_j
            axis = 2 if revolute[j] else 5
            store(torque, 0, add(load(force, 6 * j + axis), scale(armature[index[j]], load(acc_l, j))))
            for lane in range(min(LANES, count - g * LANES)):
                out[first + g * LANES + lane, index[j]] = torque[0, lane]
            if j == 0:
                continue
            c, s = load(turn, 2 * j), load(turn, 2 * j + 1)
            ca, sa = rotations[j, 2, 2], -rotations[j, 1, 2]
            o0, o1, o2 = load(off, 3 * j), load(off, 3 * j + 1), load(off, 3 * j + 2)
            _add_force_to_parent(force, 6 * (j - 1), force, 6 * j, o0, o1, o2, ca, sa, c, s)
