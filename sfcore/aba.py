"""Compiled batched forward dynamics of a serial chain: Featherstone's articulated-body algorithm
(ABA) one trial at a time (`_aba_rows`), and the chain's constants it runs on (`ChainDynamics`).

Pinocchio's ``aba`` is the reference (``tests/test_aba.py`` checks this one against it to 1e-10
on every registry arm and on a chain of mixed, tilted joints). This kernel is in turn the
reference of `sfcore.aba_lanes`, the same algorithm eight trials at a time, which the Monte
Carlo runs (`sfcore.aba_lanes.aba_batch`); the derivatives (`sfcore.aba_derivatives`) call this
one. It exists for speed only: every joint of the chain is re-expressed, as in `sfcore.kinematics`, so that it turns
about (or slides along) its own z axis, which makes the joint's motion subspace a unit vector
``e_2`` (revolute) or ``e_5`` (prismatic) of the spatial (angular; linear) coordinates: the
articulated inertia's column, its pivot and the projections are single entries, and the
parent transform is one rotation ``B = R_j Rz(q_j)`` and one offset ``r_j``. The frames are then
turned about their z axes as Denavit and Hartenberg's are, so that ``R_j = Rx(alpha_j) Rz(theta_j)``:
``B`` is two plane rotations, and turning the articulated inertia costs half of a general rotation.

With ``X_j`` the motion transform from joint ``j-1``'s frame to joint ``j``'s, ``I_j`` the body's
spatial inertia and ``S_j`` its subspace, per trial:

1. outwards: ``v_j = X_j v_{j-1} + S_j q̇_j``, ``c_j = v_j × S_j q̇_j``, ``p_j = v_j ×* I_j v_j``;
2. inwards: ``U = I^A_j S_j``, ``D = S_jᵀ U``, ``u = τ_j - S_jᵀ p^A_j``, and the parent gets
   ``X_jᵀ (I^A_j - U Uᵀ/D) X_j`` and ``X_jᵀ (p^A_j + I^a c_j + U u/D)``;
3. outwards: ``a_j = X_j a_{j-1} + c_j``, ``q̈_j = (u - Uᵀ a_j)/D``, ``a_j += S_j q̈_j``, from
   ``a_0 = (0, -g)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from .exceptions import UnsupportedJointError
from .fixed_order import matmul as mm  # the constants the same under every BLAS kernel
from .kinematics import _PRISMATIC, SUPPORTED_JOINTS, _joint_axis, _z_to, sincos


@dataclass(frozen=True, eq=False)
class ChainDynamics:
    """A serial chain's constants for the compiled ABA, every joint's axis along its own z.

    Attributes:
        rotations: ``R_j = Rx(alpha_j) Rz(theta_j)`` (n, 3, 3): joint ``j``'s frame in ``j-1``'s at q = 0.
        translations: ``r_j``, shape ``(n, 3)`` [m]: its origin there.
        revolute: True for a joint that turns, False for one that slides, shape ``(n,)``.
        index: Each joint's index in ``q``, shape ``(n,)``.
        inertias: Each body's spatial inertia at its joint's origin, aligned frame, angular part
            first, shape ``(n, 6, 6)`` [kg m^2, kg m, kg].
        armature: Rotor inertia added to each joint's pivot, shape ``(n,)`` [kg m^2 or kg].
        base_acceleration: ``(0, -g)`` in the base frame, shape ``(6,)`` [m/s^2].
    """

    rotations: np.ndarray
    translations: np.ndarray
    revolute: np.ndarray
    index: np.ndarray
    inertias: np.ndarray
    armature: np.ndarray
    base_acceleration: np.ndarray

    @classmethod
    def from_model(cls, model: pin.Model) -> ChainDynamics:
        """Read the constants off a Pinocchio model that is a chain of one-DoF joints.

        Raises:
            UnsupportedJointError: A joint that is not revolute, continuous or prismatic, or a
                model that is not a chain.
        """
        rotations, translations, revolute, index, inertias = [], [], [], [], []
        previous = np.eye(3)
        neutral = pin.neutral(model)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.shortname() not in SUPPORTED_JOINTS or model.parents[j] != j - 1:
                raise UnsupportedJointError(f"joint {model.names[j]!r}: the compiled ABA needs a chain of "
                                            "revolute, continuous or prismatic joints")
            placement = model.jointPlacements[j]
            align = _z_to(_joint_axis(joint, neutral))
            rotations.append(mm(mm(previous.T, np.asarray(placement.rotation)), align))
            translations.append(mm(previous.T, np.asarray(placement.translation)))
            revolute.append(joint.shortname() not in _PRISMATIC)
            index.append(joint.idx_v)
            inertia = model.inertias[j]
            com = mm(align.T, np.asarray(inertia.lever))
            rotational = mm(mm(align.T, np.asarray(inertia.inertia)), align)  # about the centre of mass
            skew = np.array([[0.0, -com[2], com[1]], [com[2], 0.0, -com[0]], [-com[1], com[0], 0.0]])
            inertias.append(np.block([[rotational + inertia.mass * mm(skew, skew.T), inertia.mass * skew],
                                      [inertia.mass * skew.T, inertia.mass * np.eye(3)]]))
            previous = align
        base = np.concatenate([np.zeros(3), -np.asarray(model.gravity.linear)])
        return cls._turned(np.array(rotations, dtype=float).reshape(-1, 3, 3),
                           np.array(translations, dtype=float).reshape(-1, 3), np.array(revolute, dtype=np.bool_),
                           np.array(index, dtype=np.int64), np.array(inertias, dtype=float).reshape(-1, 6, 6),
                           np.array(model.armature, dtype=float), base)

    @classmethod
    def _turned(cls, rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
                inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> ChainDynamics:
        """The chain with every frame (the base's too) turned about its z: ``R_j = Rx(alpha_j) Rz(theta_j)``."""
        n = len(rotations)
        turn = np.zeros(n + 1)  # frame j's turn about its z; j = 0 is the base's
        for j in range(n):
            w = rotations[j][:, 2]  # joint j's axis in its parent's frame
            if np.hypot(w[0], w[1]) > 1e-12:
                turn[j] = math.atan2(-w[0], w[1])  # libm's, not numpy's (SVML on AVX-512): `fixed_order.libm`
        rz = [_rz(angle) for angle in turn]
        for j in range(n):
            turned = mm(mm(rz[j].T, rotations[j]), rz[j + 1])
            alpha = math.atan2(-turned[1, 2], turned[2, 2])
            theta = math.atan2(-turned[0, 1], turned[0, 0])
            rotations[j] = mm(_rx(alpha), _rz(theta))
            assert np.allclose(rotations[j], turned, atol=1e-9), "the turned frame is Rx Rz"
            translations[j] = mm(rz[j].T, translations[j])
            spatial = np.kron(np.eye(2), rz[j + 1].T)
            inertias[j] = mm(mm(spatial, inertias[j]), spatial.T)
        base = mm(np.kron(np.eye(2), rz[0].T), base)
        return cls(np.ascontiguousarray(rotations), np.ascontiguousarray(translations), revolute, index,
                   np.ascontiguousarray(inertias), armature, base)

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arguments of `aba_batch` after the states."""
        return (self.rotations, self.translations, self.revolute, self.index, self.inertias, self.armature,
                self.base_acceleration)


def _rz(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def _rx(a: float) -> np.ndarray:
    return np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])


# No fast-math flags at all: plain IEEE arithmetic, the same bits on every x86-64 CPU. With
# reassociation each kernel embedding these rows (threaded, whole-horizon) reordered them its own
# way, a row's last bits depending on which kernel a process loaded first from the cache; with
# contraction alone, a CPU with FMA fused what one without it rounds twice, and the best motion's
# optimiser, fed the derivatives built on these rows, ended elsewhere (session 18: the SR-402DD's
# plan with its start free under numba's Sandybridge target against the host's).
@numba.njit(cache=True, nogil=True, fastmath=False)
def _aba_rows(q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray, first: int, last: int,
              rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
              inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    """ABA for the trials ``first .. last - 1`` (rows of ``q``, ``v``, ``tau`` ``(K, n)``), the
    accelerations into ``out`` ``(K, n)``. ``B_j = Rx(alpha_j) Rz(theta_j + q_j)`` (`ChainDynamics`)
    is applied as two plane rotations, never as a matrix.
    """
    n = rotations.shape[0]
    turn = np.empty((n, 2))  # cos and sin of theta_j + q_j (of theta_j for a joint that slides)
    off = np.empty((n, 3))  # child origin in the parent frame r_j
    bias_acc = np.empty((n, 6))  # c_j
    ia = np.empty((n, 6, 6))  # I^A_j, kept symmetric
    pa = np.empty((n, 6))
    pivot = np.empty(n)  # D_j
    residual = np.empty(n)  # u_j
    h, pa_a, acc = np.empty(6), np.empty(6), np.empty(6)
    ia_a, shifted = np.empty((6, 6)), np.empty((3, 3))
    angles, sines, cosines = np.empty(last - first), np.empty((n, last - first)), np.empty((n, last - first))
    for j in range(n):  # the joints' sin and cos for the whole block at once, in vector lanes
        for k in range(first, last):
            angles[k - first] = q[k, index[j]]
        sincos(angles, sines[j], cosines[j])
    for k in range(first, last):
        # 1. outwards: transforms, velocities, bias accelerations and forces
        wp0 = wp1 = wp2 = vp0 = vp1 = vp2 = 0.0
        for j in range(n):
            col = index[j]
            angle, rate = q[k, col], v[k, col]
            r, t = rotations[j], translations[j]
            ca, sa = r[2, 2], -r[1, 2]
            if revolute[j]:
                cq, sq = cosines[j, k - first], sines[j, k - first]
                c, s = r[0, 0] * cq + r[0, 1] * sq, r[0, 0] * sq - r[0, 1] * cq
                o0, o1, o2 = t[0], t[1], t[2]
            else:
                c, s = r[0, 0], -r[0, 1]
                o0, o1, o2 = t[0], t[1] - sa * angle, t[2] + ca * angle
            turn[j, 0], turn[j, 1] = c, s
            off[j, 0], off[j, 1], off[j, 2] = o0, o1, o2
            # (w, v) = (Bᵀ w_p, Bᵀ (v_p - r × w_p))
            w0, w1, w2 = _to_child(wp0, wp1, wp2, ca, sa, c, s)
            u0, u1, u2 = _to_child(vp0 - (o1 * wp2 - o2 * wp1), vp1 - (o2 * wp0 - o0 * wp2),
                                   vp2 - (o0 * wp1 - o1 * wp0), ca, sa, c, s)
            if revolute[j]:
                w2 += rate
                # c = v × (rate e_z, 0) = (w × rate e_z, u × rate e_z)
                bias_acc[j, 0], bias_acc[j, 1], bias_acc[j, 2] = w1 * rate, -w0 * rate, 0.0
                bias_acc[j, 3], bias_acc[j, 4], bias_acc[j, 5] = u1 * rate, -u0 * rate, 0.0
            else:
                u2 += rate
                bias_acc[j, 0], bias_acc[j, 1], bias_acc[j, 2] = 0.0, 0.0, 0.0
                bias_acc[j, 3], bias_acc[j, 4], bias_acc[j, 5] = w1 * rate, -w0 * rate, 0.0
            inertia = inertias[j]
            for a in range(6):
                h[a] = (inertia[a, 0] * w0 + inertia[a, 1] * w1 + inertia[a, 2] * w2
                        + inertia[a, 3] * u0 + inertia[a, 4] * u1 + inertia[a, 5] * u2)
            # p = v ×* h = (w × h_ang + u × h_lin, w × h_lin)
            pa[j, 0] = w1 * h[2] - w2 * h[1] + u1 * h[5] - u2 * h[4]
            pa[j, 1] = w2 * h[0] - w0 * h[2] + u2 * h[3] - u0 * h[5]
            pa[j, 2] = w0 * h[1] - w1 * h[0] + u0 * h[4] - u1 * h[3]
            pa[j, 3] = w1 * h[5] - w2 * h[4]
            pa[j, 4] = w2 * h[3] - w0 * h[5]
            pa[j, 5] = w0 * h[4] - w1 * h[3]
            for a in range(6):
                for e in range(6):
                    ia[j, a, e] = inertia[a, e]
            wp0, wp1, wp2, vp0, vp1, vp2 = w0, w1, w2, u0, u1, u2
        # 2. inwards: articulated inertias and bias forces
        for j in range(n - 1, -1, -1):
            own = ia[j]
            axis = 2 if revolute[j] else 5
            d = own[axis, axis] + armature[index[j]]
            u = tau[k, index[j]] - pa[j, axis]
            pivot[j], residual[j] = d, u
            if j == 0:
                continue
            for a in range(6):  # I^a = I^A - U Uᵀ / D
                ua = own[a, axis] / d
                for e in range(a, 6):
                    ia_a[a, e] = ia_a[e, a] = own[a, e] - ua * own[e, axis]
            # p^a = p^A + U u / D + I^a c, where c_2 = c_5 = 0 (and c_0 = c_1 = 0 for a joint that slides)
            ud, c0, c1, c3, c4 = u / d, bias_acc[j, 0], bias_acc[j, 1], bias_acc[j, 3], bias_acc[j, 4]
            for a in range(6):
                pa_a[a] = (pa[j, a] + own[a, axis] * ud + ia_a[a, 0] * c0 + ia_a[a, 1] * c1 + ia_a[a, 3] * c3
                           + ia_a[a, 4] * c4)
            # into the parent's orientation, B I^a Bᵀ: Rz(theta + q), then Rx(alpha)
            c, s, ca, sa = turn[j, 0], turn[j, 1], rotations[j, 2, 2], -rotations[j, 1, 2]
            _turn_symmetric(ia_a, 0, 1, c, s)
            _turn_symmetric(ia_a, 1, 2, ca, sa)
            # then shift by r: [[A + r×Gᵀ - (G + r×C) r×, G + r×C], [(G + r×C)ᵀ, C]] of [[A, G], [Gᵀ, C]]
            o0, o1, o2 = off[j, 0], off[j, 1], off[j, 2]
            for a in range(3):
                for e in range(3):
                    shifted[a, e] = ia_a[a, 3 + e] + _cross_row(o0, o1, o2, a, ia_a[3, 3 + e], ia_a[4, 3 + e],
                                                                ia_a[5, 3 + e])
            parent = ia[j - 1]
            for a in range(3):
                for e in range(3):
                    parent[a, 3 + e] += shifted[a, e]
                    parent[3 + e, a] += shifted[a, e]
                    parent[3 + a, 3 + e] += ia_a[3 + a, 3 + e]
                for e in range(a, 3):
                    top = (ia_a[a, e] + _cross_row(o0, o1, o2, a, ia_a[3, e], ia_a[4, e], ia_a[5, e])
                           - _row_times_skew(shifted[a, 0], shifted[a, 1], shifted[a, 2], o0, o1, o2, e))
                    parent[a, e] += top
                    if e != a:
                        parent[e, a] += top
            # the bias force to the parent: (B n + r × (B f), B f)
            f0, f1, f2 = _to_parent(pa_a[3], pa_a[4], pa_a[5], ca, sa, c, s)
            n0, n1, n2 = _to_parent(pa_a[0], pa_a[1], pa_a[2], ca, sa, c, s)
            pa[j - 1, 0] += n0 + o1 * f2 - o2 * f1
            pa[j - 1, 1] += n1 + o2 * f0 - o0 * f2
            pa[j - 1, 2] += n2 + o0 * f1 - o1 * f0
            pa[j - 1, 3] += f0
            pa[j - 1, 4] += f1
            pa[j - 1, 5] += f2
        # 3. outwards: accelerations
        for a in range(6):
            acc[a] = base[a]
        for j in range(n):
            c, s, ca, sa = turn[j, 0], turn[j, 1], rotations[j, 2, 2], -rotations[j, 1, 2]
            o0, o1, o2 = off[j, 0], off[j, 1], off[j, 2]
            wp0, wp1, wp2, vp0, vp1, vp2 = acc[0], acc[1], acc[2], acc[3], acc[4], acc[5]
            w0, w1, w2 = _to_child(wp0, wp1, wp2, ca, sa, c, s)
            u0, u1, u2 = _to_child(vp0 - (o1 * wp2 - o2 * wp1), vp1 - (o2 * wp0 - o0 * wp2),
                                   vp2 - (o0 * wp1 - o1 * wp0), ca, sa, c, s)
            acc[0], acc[1], acc[2] = w0 + bias_acc[j, 0], w1 + bias_acc[j, 1], w2 + bias_acc[j, 2]
            acc[3], acc[4], acc[5] = u0 + bias_acc[j, 3], u1 + bias_acc[j, 4], u2 + bias_acc[j, 5]
            axis = 2 if revolute[j] else 5
            s_ = 0.0
            for a in range(6):
                s_ += ia[j, a, axis] * acc[a]  # Uᵀ a (I^A is symmetric)
            qdd = (residual[j] - s_) / pivot[j]
            acc[axis] += qdd
            out[k, index[j]] = qdd


@numba.njit(cache=True, inline="always")
def _to_child(x0: float, x1: float, x2: float, ca: float, sa: float, c: float,
              s: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """``Bᵀ x``, ``B = Rx(alpha) Rz(psi)``: ``Rx(alpha)ᵀ`` (cos, sin ``ca, sa``), then ``Rz(psi)ᵀ`` (``c, s``)."""
    y1 = ca * x1 + sa * x2
    return c * x0 + s * y1, c * y1 - s * x0, ca * x2 - sa * x1


@numba.njit(cache=True, inline="always")
def _to_parent(x0: float, x1: float, x2: float, ca: float, sa: float, c: float,
               s: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """``B x`` for ``B = Rx(alpha) Rz(psi)``: ``Rz(psi)``, then ``Rx(alpha)``."""
    y1 = s * x0 + c * x1
    return c * x0 - s * x1, ca * y1 - sa * x2, sa * y1 + ca * x2


@numba.njit(cache=True, inline="always")
def _turn_symmetric(m: np.ndarray, i: int, j: int, c: float, s: float) -> None:  # pragma: no cover - compiled
    """``m <- G m Gᵀ``, ``m`` (6, 6) symmetric, ``G`` turning both 3-blocks in axes ``i < j``' plane by (c, s)."""
    cc, ss, cs, k = c * c, s * s, c * s, 3 - i - j  # k: the axis that stays
    for o in (k, k + 3):  # the entries with one index on the fixed axis: vectors
        for p in (i, i + 3):
            x, y = m[p, o], m[p + j - i, o]
            m[p, o] = m[o, p] = c * x - s * y
            m[p + j - i, o] = m[o, p + j - i] = s * x + c * y
    for p in (i, i + 3):  # the two symmetric 2x2 blocks on the diagonal
        pj = p + j - i
        a, b, d = m[p, p], m[p, pj], m[pj, pj]
        m[p, p] = cc * a - 2.0 * cs * b + ss * d
        m[pj, pj] = ss * a + 2.0 * cs * b + cc * d
        m[p, pj] = m[pj, p] = cs * (a - d) + (cc - ss) * b
    # the 2x2 block between the two 3-blocks: G (.) Gᵀ, rows then columns
    a, b, e, f = m[i, i + 3], m[i, j + 3], m[j, i + 3], m[j, j + 3]
    ra, rb, re, rf = c * a - s * e, c * b - s * f, s * a + c * e, s * b + c * f
    m[i, i + 3] = m[i + 3, i] = c * ra - s * rb
    m[i, j + 3] = m[j + 3, i] = s * ra + c * rb
    m[j, i + 3] = m[i + 3, j] = c * re - s * rf
    m[j, j + 3] = m[j + 3, j] = s * re + c * rf


@numba.njit(cache=True, inline="always")
def _joint_frame(r: np.ndarray, translation: np.ndarray, revolute: bool, angle: float, rot: np.ndarray,
                 off: np.ndarray) -> None:  # pragma: no cover - compiled
    """A joint's child-to-parent rotation ``B = R Rz(angle)`` (revolute; ``R`` when it slides) and
    its child's origin in the parent frame (``r``, plus ``R e_z angle`` when it slides), into
    ``rot`` (3, 3) and ``off`` (3,).
    """
    if revolute:
        c, s = np.cos(angle), np.sin(angle)
        for a in range(3):
            rot[a, 0] = c * r[a, 0] + s * r[a, 1]
            rot[a, 1] = c * r[a, 1] - s * r[a, 0]
            rot[a, 2] = r[a, 2]
            off[a] = translation[a]
    else:
        rot[:, :] = r
        for a in range(3):
            off[a] = translation[a] + r[a, 2] * angle


@numba.njit(cache=True, inline="always")
def _cross_row(o0: float, o1: float, o2: float, a: int, x0: float, x1: float, x2: float) -> float:  # pragma: no cover
    """Row ``a`` of ``r × x``."""
    if a == 0:
        return o1 * x2 - o2 * x1
    if a == 1:
        return o2 * x0 - o0 * x2
    return o0 * x1 - o1 * x0


@numba.njit(cache=True, inline="always")
def _row_times_skew(m0: float, m1: float, m2: float, o0: float, o1: float, o2: float,
                    e: int) -> float:  # pragma: no cover
    """Entry ``e`` of the row vector ``m r×``, ``r× = [[0, -o2, o1], [o2, 0, -o0], [-o1, o0, 0]]``."""
    if e == 0:
        return m1 * o2 - m2 * o1
    if e == 1:
        return -m0 * o2 + m2 * o0
    return m0 * o1 - m1 * o0
