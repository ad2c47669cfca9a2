"""The compiled ABA on eight trials at once: `sfcore.aba`'s algorithm with the trials in the
vector lanes (`sfcore.lanes`).

`sfcore.aba._aba_rows` runs one trial at a time: every multiply-add is a scalar instruction, a
quarter (AVX2) or an eighth (AVX-512) of what the machine's vector units can do. Here every
scalar of that kernel becomes a lane tuple of eight trials, statement for statement, so the
compiler packs eight trials into each instruction. The operations and their order are the
scalar kernel's; none is fused or reordered (no fast-math flags): with contraction allowed, the
kernels embedding this one fused other products depending on whether numba had compiled the ABA
in the same process or loaded it from its cache, and a run's last bits followed. The scalar
kernel fuses multiply-adds, so the two agree to rounding, not to the bit (``tests/test_aba_lanes.py``:
1e-12 on every registry arm, and 1e-10 against Pinocchio).

A block whose trial count is not a multiple of eight runs its last group with the lanes past
its end filled by its last trial, and writes only the trials it was given.
"""

from __future__ import annotations

import numba
import numpy as np

from .aba import ChainDynamics
from .kinematics import joint_sincos
from .lanes import LANES, add, div, load, mul, neg, packed, scale, splat, store, sub
from .threads import run_rows

_KERNEL = dict(cache=True, nogil=True, error_model="numpy", boundscheck=False,
               fastmath=False)
_INLINE = dict(_KERNEL, inline="always")
del _INLINE["nogil"]


@numba.njit(**_INLINE)
def _to_child(x0, x1, x2, ca, sa, c, s):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``Bᵀ x``, ``B = Rx(alpha) Rz(psi)``, ``ca, sa`` scalars and ``c, s`` lanes (`sfcore.aba._to_child`)."""
    y1 = add(scale(ca, x1), scale(sa, x2))
    return add(mul(c, x0), mul(s, y1)), sub(mul(c, y1), mul(s, x0)), sub(scale(ca, x2), scale(sa, x1))


@numba.njit(**_INLINE)
def _to_parent(x0, x1, x2, ca, sa, c, s):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``B x`` (`sfcore.aba._to_parent`)."""
    y1 = add(mul(s, x0), mul(c, x1))
    return sub(mul(c, x0), mul(s, x1)), sub(scale(ca, y1), scale(sa, x2)), add(scale(sa, y1), scale(ca, x2))


@numba.njit(**_INLINE)
def _cross(o0, o1, o2, x0, x1, x2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``o × x``, as `sfcore.aba._cross_row` writes each row."""
    return sub(mul(o1, x2), mul(o2, x1)), sub(mul(o2, x0), mul(o0, x2)), sub(mul(o0, x1), mul(o1, x0))


@numba.njit(**_INLINE)
def _times_skew(m0, m1, m2, o0, o1, o2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The row vector ``m r×`` (`sfcore.aba._row_times_skew`)."""
    return (sub(mul(m1, o2), mul(m2, o1)), add(mul(neg(m0), o2), mul(m2, o0)), sub(mul(m0, o1), mul(m1, o0)))


@numba.njit(**_INLINE)
def _joint_turn(r, t, revolute, angle, cq, sq):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Joint ``j``'s turn ``(c, s)`` of ``Rz(theta_j + q_j)`` and its child's origin ``o`` in the
    parent frame, lanes, from ``R_j = r``, ``r_j = t`` and the lanes' ``q_j`` and its cos and sin.
    """
    ca, sa = r[2, 2], -r[1, 2]
    if revolute:
        c, s = add(scale(r[0, 0], cq), scale(r[0, 1], sq)), sub(scale(r[0, 0], sq), scale(r[0, 1], cq))
        return c, s, splat(t[0]), splat(t[1]), splat(t[2])
    return splat(r[0, 0]), splat(-r[0, 1]), splat(t[0]), sub(splat(t[1]), scale(sa, angle)), \
        add(splat(t[2]), scale(ca, angle))


@numba.njit(**_INLINE)
def _motion_to_child(x0, x1, x2, x3, x4, x5, o0, o1, o2, ca, sa, c, s):  # type: ignore[no-untyped-def]  # pragma: no cover
    """A spatial motion (angular; linear) of the parent into the child's frame:
    ``(Bᵀ w, Bᵀ (v - r × w))``.
    """
    r0, r1, r2 = _cross(o0, o1, o2, x0, x1, x2)
    w0, w1, w2 = _to_child(x0, x1, x2, ca, sa, c, s)
    u0, u1, u2 = _to_child(sub(x3, r0), sub(x4, r1), sub(x5, r2), ca, sa, c, s)
    return w0, w1, w2, u0, u1, u2


@numba.njit(**_INLINE)
def _add_force_to_parent(forces, parent, child, row, o0, o1, o2, ca, sa, c, s):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Rows ``parent .. parent + 5`` of the lane array ``forces`` += the child's spatial force
    (rows ``row .. row + 5`` of ``child``) in the parent's frame: ``(B n + r × (B f), B f)``.
    """
    f0, f1, f2 = _to_parent(load(child, row + 3), load(child, row + 4), load(child, row + 5), ca, sa, c, s)
    n0, n1, n2 = _to_parent(load(child, row), load(child, row + 1), load(child, row + 2), ca, sa, c, s)
    store(forces, parent, add(load(forces, parent), sub(add(n0, mul(o1, f2)), mul(o2, f1))))
    store(forces, parent + 1, add(load(forces, parent + 1), sub(add(n1, mul(o2, f0)), mul(o0, f2))))
    store(forces, parent + 2, add(load(forces, parent + 2), sub(add(n2, mul(o0, f1)), mul(o1, f0))))
    store(forces, parent + 3, add(load(forces, parent + 3), f0))
    store(forces, parent + 4, add(load(forces, parent + 4), f1))
    store(forces, parent + 5, add(load(forces, parent + 5), f2))


@numba.njit(**_INLINE)
def _turn_symmetric(m, i, j, c, s):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``m <- G m Gᵀ`` on the lane array ``m`` (36, 8) (row ``6 a + e`` entry ``(a, e)``), ``G``
    turning both 3-blocks in axes ``i < j``'s plane by the lanes ``(c, s)`` (`sfcore.aba._turn_symmetric`).
    """
    cc, ss, cs, k = mul(c, c), mul(s, s), mul(c, s), 3 - i - j
    for o in (k, k + 3):
        for p in (i, i + 3):
            x, y = load(m, 6 * p + o), load(m, 6 * (p + j - i) + o)
            first, second = sub(mul(c, x), mul(s, y)), add(mul(s, x), mul(c, y))
            store(m, 6 * p + o, first)
            store(m, 6 * o + p, first)
            store(m, 6 * (p + j - i) + o, second)
            store(m, 6 * o + p + j - i, second)
    for p in (i, i + 3):
        pj = p + j - i
        a, b, d = load(m, 7 * p), load(m, 6 * p + pj), load(m, 7 * pj)
        two_cs_b = mul(scale(2.0, cs), b)
        store(m, 7 * p, add(sub(mul(cc, a), two_cs_b), mul(ss, d)))
        store(m, 7 * pj, add(add(mul(ss, a), two_cs_b), mul(cc, d)))
        off = add(mul(cs, sub(a, d)), mul(sub(cc, ss), b))
        store(m, 6 * p + pj, off)
        store(m, 6 * pj + p, off)
    a, b, e, f = load(m, 6 * i + i + 3), load(m, 6 * i + j + 3), load(m, 6 * j + i + 3), load(m, 6 * j + j + 3)
    ra, rb, re, rf = sub(mul(c, a), mul(s, e)), sub(mul(c, b), mul(s, f)), add(mul(s, a), mul(c, e)), \
        add(mul(s, b), mul(c, f))
    top_left, top_right = sub(mul(c, ra), mul(s, rb)), add(mul(s, ra), mul(c, rb))
    low_left, low_right = sub(mul(c, re), mul(s, rf)), add(mul(s, re), mul(c, rf))
    store(m, 6 * i + i + 3, top_left)
    store(m, 6 * (i + 3) + i, top_left)
    store(m, 6 * i + j + 3, top_right)
    store(m, 6 * (j + 3) + i, top_right)
    store(m, 6 * j + i + 3, low_left)
    store(m, 6 * (i + 3) + j, low_left)
    store(m, 6 * j + j + 3, low_right)
    store(m, 6 * (j + 3) + j, low_right)


@packed
@numba.njit(**_KERNEL)
def aba_lane_rows(q, v, tau, out, first, last, rotations, translations, revolute, index, inertias, armature,
                  base):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """`sfcore.aba._aba_rows` (same arguments, numbers to 1e-12) eight trials at a time."""
    n, count = rotations.shape[0], last - first
    sines, cosines = np.empty((n, count)), np.empty((n, count))
    joint_sincos(q[first:last], index, sines, cosines)
    aba_lanes_turned(q, v, tau, out, first, last, sines, cosines, rotations, translations, revolute, index,
                     inertias, armature, base)


@packed
@numba.njit(**_KERNEL)
def aba_lanes_turned(q, v, tau, out, first, last, sines, cosines, rotations, translations, revolute, index,
                     inertias, armature, base):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """`aba_lane_rows` with the joints' sines and cosines given, ``(n, last - first)``
    (`sfcore.kinematics.joint_sincos`): the playback computes them once a step, for the end
    points and for this.
    """
    n = rotations.shape[0]
    count = last - first
    groups = (count + LANES - 1) // LANES
    rate_l, tau_l, angle_l = np.empty((n, LANES)), np.empty((n, LANES)), np.empty((n, LANES))
    sin_l, cos_l = np.empty((n, LANES)), np.empty((n, LANES))
    turn = np.empty((2 * n, LANES))  # rows 2j, 2j + 1: cos and sin of theta_j + q_j
    off = np.empty((3 * n, LANES))  # rows 3j..3j + 2: r_j
    bias_acc = np.empty((6 * n, LANES))  # c_j
    ia = np.empty((36 * n, LANES))  # I^A_j, row 36 j + 6 a + e
    pa = np.empty((6 * n, LANES))
    pivot, residual = np.empty((n, LANES)), np.empty((n, LANES))
    ia_a, pa_a = np.empty((36, LANES)), np.empty((6, LANES))
    h, acc, shifted = np.empty((6, LANES)), np.empty((6, LANES)), np.empty((9, LANES))
    zero = splat(0.0)
    for g in range(groups):
        for j in range(n):  # this group's joints into lanes; lanes past the block repeat its last trial
            col = index[j]
            for lane in range(LANES):
                row = min(g * LANES + lane, count - 1)
                k = first + row
                angle_l[j, lane], rate_l[j, lane], tau_l[j, lane] = q[k, col], v[k, col], tau[k, col]
                sin_l[j, lane], cos_l[j, lane] = sines[j, row], cosines[j, row]
        # 1. outwards: transforms, velocities, bias accelerations and forces
        wp0 = wp1 = wp2 = vp0 = vp1 = vp2 = zero
        for j in range(n):
            angle, rate = load(angle_l, j), load(rate_l, j)
            ca, sa = rotations[j, 2, 2], -rotations[j, 1, 2]
            c, s, o0, o1, o2 = _joint_turn(rotations[j], translations[j], revolute[j], angle, load(cos_l, j),
                                           load(sin_l, j))
            store(turn, 2 * j, c)
            store(turn, 2 * j + 1, s)
            store(off, 3 * j, o0)
            store(off, 3 * j + 1, o1)
            store(off, 3 * j + 2, o2)
            w0, w1, w2, u0, u1, u2 = _motion_to_child(wp0, wp1, wp2, vp0, vp1, vp2, o0, o1, o2, ca, sa, c, s)
            if revolute[j]:
                w2 = add(w2, rate)
                store(bias_acc, 6 * j, mul(w1, rate))
                store(bias_acc, 6 * j + 1, mul(neg(w0), rate))
                store(bias_acc, 6 * j + 3, mul(u1, rate))
                store(bias_acc, 6 * j + 4, mul(neg(u0), rate))
            else:
                u2 = add(u2, rate)
                store(bias_acc, 6 * j, zero)
                store(bias_acc, 6 * j + 1, zero)
                store(bias_acc, 6 * j + 3, mul(w1, rate))
                store(bias_acc, 6 * j + 4, mul(neg(w0), rate))
            store(bias_acc, 6 * j + 2, zero)
            store(bias_acc, 6 * j + 5, zero)
            inertia = inertias[j]
            for a in range(6):
                store(h, a, add(add(add(add(add(scale(inertia[a, 0], w0), scale(inertia[a, 1], w1)),
                                                scale(inertia[a, 2], w2)), scale(inertia[a, 3], u0)),
                                        scale(inertia[a, 4], u1)), scale(inertia[a, 5], u2)))
            h0, h1, h2, h3, h4, h5 = load(h, 0), load(h, 1), load(h, 2), load(h, 3), load(h, 4), load(h, 5)
            store(pa, 6 * j, sub(add(sub(mul(w1, h2), mul(w2, h1)), mul(u1, h5)), mul(u2, h4)))
            store(pa, 6 * j + 1, sub(add(sub(mul(w2, h0), mul(w0, h2)), mul(u2, h3)), mul(u0, h5)))
            store(pa, 6 * j + 2, sub(add(sub(mul(w0, h1), mul(w1, h0)), mul(u0, h4)), mul(u1, h3)))
            store(pa, 6 * j + 3, sub(mul(w1, h5), mul(w2, h4)))
            store(pa, 6 * j + 4, sub(mul(w2, h3), mul(w0, h5)))
            store(pa, 6 * j + 5, sub(mul(w0, h4), mul(w1, h3)))
            for a in range(6):
                for e in range(6):
                    store(ia, 36 * j + 6 * a + e, splat(inertia[a, e]))
            wp0, wp1, wp2, vp0, vp1, vp2 = w0, w1, w2, u0, u1, u2
        # 2. inwards: articulated inertias and bias forces
        for j in range(n - 1, -1, -1):
            own = 36 * j
            axis = 2 if revolute[j] else 5
            d = add(load(ia, own + 7 * axis), splat(armature[index[j]]))
            u = sub(load(tau_l, j), load(pa, 6 * j + axis))
            store(pivot, j, d)
            store(residual, j, u)
            if j == 0:
                continue
            for a in range(6):  # I^a = I^A - U Uᵀ / D
                ua = div(load(ia, own + 6 * a + axis), d)
                for e in range(a, 6):
                    entry = sub(load(ia, own + 6 * a + e), mul(ua, load(ia, own + 6 * e + axis)))
                    store(ia_a, 6 * a + e, entry)
                    store(ia_a, 6 * e + a, entry)
            ud = div(u, d)
            c0, c1 = load(bias_acc, 6 * j), load(bias_acc, 6 * j + 1)
            c3, c4 = load(bias_acc, 6 * j + 3), load(bias_acc, 6 * j + 4)
            for a in range(6):
                store(pa_a, a, add(add(add(add(add(load(pa, 6 * j + a), mul(load(ia, own + 6 * a + axis), ud)),
                                               mul(load(ia_a, 6 * a), c0)), mul(load(ia_a, 6 * a + 1), c1)),
                                       mul(load(ia_a, 6 * a + 3), c3)), mul(load(ia_a, 6 * a + 4), c4)))
            c, s = load(turn, 2 * j), load(turn, 2 * j + 1)
            ca, sa = rotations[j, 2, 2], -rotations[j, 1, 2]
            _turn_symmetric(ia_a, 0, 1, c, s)
            _turn_symmetric(ia_a, 1, 2, splat(ca), splat(sa))
            o0, o1, o2 = load(off, 3 * j), load(off, 3 * j + 1), load(off, 3 * j + 2)
            for e in range(3):
                r0, r1, r2 = _cross(o0, o1, o2, load(ia_a, 21 + e), load(ia_a, 27 + e), load(ia_a, 33 + e))
                store(shifted, e, add(load(ia_a, 3 + e), r0))
                store(shifted, 3 + e, add(load(ia_a, 9 + e), r1))
                store(shifted, 6 + e, add(load(ia_a, 15 + e), r2))
            # r × each column e of the lower-left block: the rows a of ``top`` below
            column0 = _cross(o0, o1, o2, load(ia_a, 18), load(ia_a, 24), load(ia_a, 30))
            column1 = _cross(o0, o1, o2, load(ia_a, 19), load(ia_a, 25), load(ia_a, 31))
            column2 = _cross(o0, o1, o2, load(ia_a, 20), load(ia_a, 26), load(ia_a, 32))
            parent = 36 * (j - 1)
            for a in range(3):
                for e in range(3):
                    moved = load(shifted, 3 * a + e)
                    store(ia, parent + 6 * a + 3 + e, add(load(ia, parent + 6 * a + 3 + e), moved))
                    store(ia, parent + 6 * (3 + e) + a, add(load(ia, parent + 6 * (3 + e) + a), moved))
                    store(ia, parent + 6 * (3 + a) + 3 + e,
                          add(load(ia, parent + 6 * (3 + a) + 3 + e), load(ia_a, 6 * (3 + a) + 3 + e)))
                crossed = (column0[a], column1[a], column2[a])
                skewed = _times_skew(load(shifted, 3 * a), load(shifted, 3 * a + 1), load(shifted, 3 * a + 2),
                                     o0, o1, o2)
                for e in range(a, 3):
                    top = sub(add(load(ia_a, 6 * a + e), crossed[e]), skewed[e])
                    store(ia, parent + 6 * a + e, add(load(ia, parent + 6 * a + e), top))
                    if e != a:
                        store(ia, parent + 6 * e + a, add(load(ia, parent + 6 * e + a), top))
            _add_force_to_parent(pa, 6 * (j - 1), pa_a, 0, o0, o1, o2, ca, sa, c, s)
        # 3. outwards: accelerations
        for a in range(6):
            store(acc, a, splat(base[a]))
        for j in range(n):
            c, s = load(turn, 2 * j), load(turn, 2 * j + 1)
            ca, sa = rotations[j, 2, 2], -rotations[j, 1, 2]
            o0, o1, o2 = load(off, 3 * j), load(off, 3 * j + 1), load(off, 3 * j + 2)
            w0, w1, w2, u0, u1, u2 = _motion_to_child(load(acc, 0), load(acc, 1), load(acc, 2), load(acc, 3),
                                                      load(acc, 4), load(acc, 5), o0, o1, o2, ca, sa, c, s)
            store(acc, 0, add(w0, load(bias_acc, 6 * j)))
            store(acc, 1, add(w1, load(bias_acc, 6 * j + 1)))
            store(acc, 2, add(w2, load(bias_acc, 6 * j + 2)))
            store(acc, 3, add(u0, load(bias_acc, 6 * j + 3)))
            store(acc, 4, add(u1, load(bias_acc, 6 * j + 4)))
            store(acc, 5, add(u2, load(bias_acc, 6 * j + 5)))
            axis = 2 if revolute[j] else 5
            total = zero
            for a in range(6):
                total = add(total, mul(load(ia, 36 * j + 6 * a + axis), load(acc, a)))  # Uᵀ a
            qdd = div(sub(load(residual, j), total), load(pivot, j))
            store(acc, axis, add(load(acc, axis), qdd))
            store(h, 0, qdd)
            for lane in range(min(LANES, count - g * LANES)):
                out[first + g * LANES + lane, index[j]] = h[0, lane]


@packed
@numba.njit(cache=True, parallel=True, error_model="numpy", boundscheck=False)
def _aba_parallel(q, v, tau, out, blocks, rotations, translations, revolute, index, inertias, armature,
                  base):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """`aba_lane_rows` over ``blocks`` blocks of whole lane groups on numba's threads."""
    groups = (q.shape[0] + LANES - 1) // LANES
    for block in numba.prange(blocks):
        first = min(block * groups // blocks * LANES, q.shape[0])
        last = min((block + 1) * groups // blocks * LANES, q.shape[0])
        if last > first:
            aba_lane_rows(q, v, tau, out, first, last, rotations, translations, revolute, index, inertias, armature,
                          base)


def aba_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray,
              threads: int = 1) -> np.ndarray:
    """Joint accelerations of a batch of states, in place (no validation: callers check), eight
    trials at a time (the numbers of `sfcore.aba._aba_rows` to 1e-12, not to the bit: that one
    fuses multiply-adds, this one fuses nothing).

    Args:
        dynamics: The chain's constants.
        q: Postures, shape ``(K, n)`` [rad or m], C-contiguous.
        v: Velocities, shape ``(K, n)`` [rad/s or m/s].
        tau: Torques, shape ``(K, n)`` [N m or N].
        out: Accelerations, shape ``(K, n)`` [rad/s^2 or m/s^2], written.
        threads: 1 runs in the calling thread; more splits the trials over numba's threads
            (one in a forked process, `sfcore.threads`), whole lane groups to each, so that a
            trial's numbers do not depend on the thread count.

    Returns:
        ``out``.
    """
    run_rows(aba_lane_rows, _aba_parallel, (q, v, tau, out), q.shape[0], dynamics.arrays, threads)
    return out
