"""Compiled batched forward dynamics of a serial chain: Featherstone's articulated-body algorithm
(ABA) for many states at once, numba-compiled and threaded over the trials.

Pinocchio's ``aba`` is the reference (``tests/test_aba.py`` checks this one against it to 1e-10
on every registry arm and on a chain of mixed, tilted joints). This version exists for speed
only: every joint of the chain is re-expressed, as in `sfcore.kinematics`, so that it turns
about (or slides along) its own z axis, which makes the joint's motion subspace a unit vector
``e_2`` (revolute) or ``e_5`` (prismatic) of the spatial (angular; linear) coordinates: the
articulated inertia's column, its pivot and the projections are single entries, and the
parent transform is one rotation ``B = R_j Rz(q_j)`` and one offset ``r_j``.

With ``X_j`` the motion transform from joint ``j-1``'s frame to joint ``j``'s, ``I_j`` the body's
spatial inertia and ``S_j`` its subspace, per trial:

1. outwards: ``v_j = X_j v_{j-1} + S_j q̇_j``, ``c_j = v_j × S_j q̇_j``, ``p_j = v_j ×* I_j v_j``;
2. inwards: ``U = I^A_j S_j``, ``D = S_jᵀ U``, ``u = τ_j - S_jᵀ p^A_j``, and the parent gets
   ``X_jᵀ (I^A_j - U Uᵀ/D) X_j`` and ``X_jᵀ (p^A_j + I^a c_j + U u/D)``;
3. outwards: ``a_j = X_j a_{j-1} + c_j``, ``q̈_j = (u - Uᵀ a_j)/D``, ``a_j += S_j q̈_j``, from
   ``a_0 = (0, -g)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from .exceptions import UnsupportedJointError
from .kinematics import _PRISMATIC, SUPPORTED_JOINTS, _joint_axis, _z_to
from .threads import usable_threads


@dataclass(frozen=True, eq=False)
class ChainDynamics:
    """A serial chain's constants for the compiled ABA, every joint's axis along its own z.

    Attributes:
        rotations: ``R_j``, shape ``(n, 3, 3)``: joint ``j``'s aligned frame in ``j-1``'s at q = 0.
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
            rotations.append(previous.T @ np.asarray(placement.rotation) @ align)
            translations.append(previous.T @ np.asarray(placement.translation))
            revolute.append(joint.shortname() not in _PRISMATIC)
            index.append(joint.idx_v)
            inertia = model.inertias[j]
            com = align.T @ np.asarray(inertia.lever)
            rotational = align.T @ np.asarray(inertia.inertia) @ align  # about the centre of mass
            skew = np.array([[0.0, -com[2], com[1]], [com[2], 0.0, -com[0]], [-com[1], com[0], 0.0]])
            spatial = np.zeros((6, 6))
            spatial[:3, :3] = rotational + inertia.mass * skew @ skew.T
            spatial[:3, 3:] = inertia.mass * skew
            spatial[3:, :3] = inertia.mass * skew.T
            spatial[3:, 3:] = inertia.mass * np.eye(3)
            inertias.append(spatial)
            previous = align
        base = np.zeros(6)
        base[3:] = -np.asarray(model.gravity.linear)
        return cls(np.ascontiguousarray(rotations, dtype=float).reshape(-1, 3, 3),
                   np.ascontiguousarray(translations, dtype=float).reshape(-1, 3),
                   np.array(revolute, dtype=np.bool_), np.array(index, dtype=np.int64),
                   np.ascontiguousarray(inertias, dtype=float).reshape(-1, 6, 6),
                   np.array(model.armature, dtype=float), base)

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arguments of `aba_batch` after the states."""
        return (self.rotations, self.translations, self.revolute, self.index, self.inertias, self.armature,
                self.base_acceleration)


# Fused multiply-adds and reassociation make the kernel 10-12 % faster (UR5, Panda); NaN and
# infinity keep their meaning (no "nnan"/"ninf"), so a diverging trial is still flagged. End
# points move by < 1e-15 m against strict IEEE order (checked on the README's runs).
@numba.njit(cache=True, nogil=True, fastmath={"contract", "reassoc", "nsz", "arcp"})
def _aba_rows(q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray, first: int, last: int,
              rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
              inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    """ABA for the trials ``first .. last - 1`` (rows of ``q``, ``v``, ``tau`` ``(K, n)``), the
    accelerations into ``out`` ``(K, n)``.
    """
    n = rotations.shape[0]
    rot = np.empty((n, 3, 3))  # child -> parent rotation B_j = R_j Rz(q_j)
    off = np.empty((n, 3))  # child origin in the parent frame r_j
    vel = np.empty((n, 6))
    bias_acc = np.empty((n, 6))  # c_j
    ia = np.empty((n, 6, 6))
    pa = np.empty((n, 6))
    pivot = np.empty(n)  # D_j
    residual = np.empty(n)  # u_j
    h = np.empty(6)
    ia_a = np.empty((6, 6))
    pa_a = np.empty(6)
    tmp = np.empty((6, 6))
    acc = np.empty(6)
    for k in range(first, last):
        # 1. outwards: transforms, velocities, bias accelerations and forces
        wp0 = wp1 = wp2 = vp0 = vp1 = vp2 = 0.0
        for j in range(n):
            col = index[j]
            angle, rate = q[k, col], v[k, col]
            _joint_frame(rotations[j], translations[j], revolute[j], angle, rot[j], off[j])
            b = rot[j]
            o0, o1, o2 = off[j, 0], off[j, 1], off[j, 2]
            # (w, v) = (Bᵀ w_p, Bᵀ (v_p - r × w_p))
            lv0 = vp0 - (o1 * wp2 - o2 * wp1)
            lv1 = vp1 - (o2 * wp0 - o0 * wp2)
            lv2 = vp2 - (o0 * wp1 - o1 * wp0)
            w0 = b[0, 0] * wp0 + b[1, 0] * wp1 + b[2, 0] * wp2
            w1 = b[0, 1] * wp0 + b[1, 1] * wp1 + b[2, 1] * wp2
            w2 = b[0, 2] * wp0 + b[1, 2] * wp1 + b[2, 2] * wp2
            u0 = b[0, 0] * lv0 + b[1, 0] * lv1 + b[2, 0] * lv2
            u1 = b[0, 1] * lv0 + b[1, 1] * lv1 + b[2, 1] * lv2
            u2 = b[0, 2] * lv0 + b[1, 2] * lv1 + b[2, 2] * lv2
            if revolute[j]:
                w2 += rate
                # c = v × (rate e_z, 0) = (w × rate e_z, u × rate e_z)
                bias_acc[j, 0], bias_acc[j, 1], bias_acc[j, 2] = w1 * rate, -w0 * rate, 0.0
                bias_acc[j, 3], bias_acc[j, 4], bias_acc[j, 5] = u1 * rate, -u0 * rate, 0.0
            else:
                u2 += rate
                bias_acc[j, 0], bias_acc[j, 1], bias_acc[j, 2] = 0.0, 0.0, 0.0
                bias_acc[j, 3], bias_acc[j, 4], bias_acc[j, 5] = w1 * rate, -w0 * rate, 0.0
            vel[j, 0], vel[j, 1], vel[j, 2], vel[j, 3], vel[j, 4], vel[j, 5] = w0, w1, w2, u0, u1, u2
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
            axis = 2 if revolute[j] else 5
            d = ia[j, axis, axis] + armature[index[j]]
            u = tau[k, index[j]] - pa[j, axis]
            pivot[j], residual[j] = d, u
            if j == 0:
                continue
            for a in range(6):
                ua = ia[j, a, axis] / d
                for e in range(6):
                    ia_a[a, e] = ia[j, a, e] - ua * ia[j, e, axis]
            for a in range(6):
                s_ = pa[j, a] + ia[j, a, axis] * (u / d)
                for e in range(6):
                    s_ += ia_a[a, e] * bias_acc[j, e]
                pa_a[a] = s_
            b = rot[j]
            o0, o1, o2 = off[j, 0], off[j, 1], off[j, 2]
            # rotate every 3x3 block into the parent's orientation: B M Bᵀ
            for blk_r in range(2):
                for blk_c in range(2):
                    for a in range(3):
                        for e in range(3):
                            s_ = 0.0
                            for f in range(3):
                                s_ += ia_a[3 * blk_r + a, 3 * blk_c + f] * b[e, f]
                            tmp[a, e] = s_  # M Bᵀ
                    for a in range(3):
                        for e in range(3):
                            s_ = 0.0
                            for f in range(3):
                                s_ += b[a, f] * tmp[f, e]
                            ia_a[3 * blk_r + a, 3 * blk_c + e] = s_
            # then shift by r: [[A + r×Bᵀ - (B + r×C) r×, B + r×C], [Bᵀ - C r×, C]]
            for a in range(3):  # tmp = [B + r×C, A + r×Bᵀ] (the top rows, before the last product)
                for e in range(3):
                    tmp[a, e] = ia_a[a, 3 + e] + _cross_row(o0, o1, o2, a, ia_a[3, 3 + e], ia_a[4, 3 + e],
                                                            ia_a[5, 3 + e])
                    tmp[a, 3 + e] = ia_a[a, e] + _cross_row(o0, o1, o2, a, ia_a[3, e], ia_a[4, e], ia_a[5, e])
            parent = ia[j - 1]
            for a in range(3):
                for e in range(3):
                    # top left: A + r×Bᵀ - (B + r×C) r×; the rest as in the comment above
                    m_rx = _row_times_skew(tmp[a, 0], tmp[a, 1], tmp[a, 2], o0, o1, o2, e)
                    parent[a, e] += tmp[a, 3 + e] - m_rx
                    parent[a, 3 + e] += tmp[a, e]
                    parent[3 + a, 3 + e] += ia_a[3 + a, 3 + e]
                    c_rx = _row_times_skew(ia_a[3 + a, 3], ia_a[3 + a, 4], ia_a[3 + a, 5], o0, o1, o2, e)
                    parent[3 + a, e] += ia_a[3 + a, e] - c_rx
            # the bias force to the parent: (B n + r × (B f), B f)
            f0 = b[0, 0] * pa_a[3] + b[0, 1] * pa_a[4] + b[0, 2] * pa_a[5]
            f1 = b[1, 0] * pa_a[3] + b[1, 1] * pa_a[4] + b[1, 2] * pa_a[5]
            f2 = b[2, 0] * pa_a[3] + b[2, 1] * pa_a[4] + b[2, 2] * pa_a[5]
            n0 = b[0, 0] * pa_a[0] + b[0, 1] * pa_a[1] + b[0, 2] * pa_a[2]
            n1 = b[1, 0] * pa_a[0] + b[1, 1] * pa_a[1] + b[1, 2] * pa_a[2]
            n2 = b[2, 0] * pa_a[0] + b[2, 1] * pa_a[1] + b[2, 2] * pa_a[2]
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
            b = rot[j]
            o0, o1, o2 = off[j, 0], off[j, 1], off[j, 2]
            wp0, wp1, wp2, vp0, vp1, vp2 = acc[0], acc[1], acc[2], acc[3], acc[4], acc[5]
            lv0 = vp0 - (o1 * wp2 - o2 * wp1)
            lv1 = vp1 - (o2 * wp0 - o0 * wp2)
            lv2 = vp2 - (o0 * wp1 - o1 * wp0)
            acc[0] = b[0, 0] * wp0 + b[1, 0] * wp1 + b[2, 0] * wp2 + bias_acc[j, 0]
            acc[1] = b[0, 1] * wp0 + b[1, 1] * wp1 + b[2, 1] * wp2 + bias_acc[j, 1]
            acc[2] = b[0, 2] * wp0 + b[1, 2] * wp1 + b[2, 2] * wp2 + bias_acc[j, 2]
            acc[3] = b[0, 0] * lv0 + b[1, 0] * lv1 + b[2, 0] * lv2 + bias_acc[j, 3]
            acc[4] = b[0, 1] * lv0 + b[1, 1] * lv1 + b[2, 1] * lv2 + bias_acc[j, 4]
            acc[5] = b[0, 2] * lv0 + b[1, 2] * lv1 + b[2, 2] * lv2 + bias_acc[j, 5]
            axis = 2 if revolute[j] else 5
            s_ = 0.0
            for a in range(6):
                s_ += ia[j, a, axis] * acc[a]  # Uᵀ a (I^A is symmetric)
            qdd = (residual[j] - s_) / pivot[j]
            acc[axis] += qdd
            out[k, index[j]] = qdd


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
        for a in range(3):
            rot[a, 0] = r[a, 0]
            rot[a, 1] = r[a, 1]
            rot[a, 2] = r[a, 2]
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
    """Entry ``e`` of the row vector ``m r×`` (``r×`` the skew matrix of r)."""
    # r× = [[0, -o2, o1], [o2, 0, -o0], [-o1, o0, 0]]
    if e == 0:
        return m1 * o2 - m2 * o1
    if e == 1:
        return -m0 * o2 + m2 * o0
    return m0 * o1 - m1 * o0


@numba.njit(cache=True, parallel=True)
def _aba_parallel(q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray, blocks: int,
                  rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray, index: np.ndarray,
                  inertias: np.ndarray, armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover
    count = q.shape[0]
    for block in numba.prange(blocks):
        first = block * count // blocks
        last = (block + 1) * count // blocks
        _aba_rows(q, v, tau, out, first, last, rotations, translations, revolute, index, inertias, armature, base)


def aba_batch(dynamics: ChainDynamics, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray,
              threads: int = 1) -> np.ndarray:
    """Joint accelerations of a batch of states, in place (no validation: callers check).

    Args:
        dynamics: The chain's constants.
        q: Postures, shape ``(K, n)`` [rad or m], C-contiguous.
        v: Velocities, shape ``(K, n)``.
        tau: Torques, shape ``(K, n)`` [N m or N].
        out: Accelerations, shape ``(K, n)``, written.
        threads: 1 runs in the calling thread; more splits the trials over numba's threads
            (one in a forked process, `sfcore.threads`).

    Returns:
        ``out``.
    """
    run_rows(_aba_rows, _aba_parallel, (q, v, tau, out), q.shape[0], dynamics.arrays, threads)
    return out


def run_rows(rows: Callable[..., None], parallel: Callable[..., None], states: tuple, count: int,
             arrays: tuple, threads: int) -> None:
    """Run a compiled per-row kernel over ``count`` rows: ``rows(*states, first, last, *arrays)`` in
    the calling thread, or ``parallel(*states, blocks, *arrays)`` over numba's threads when there
    are ``threads`` > 1 (one in a forked process, `sfcore.threads`) and rows enough for them.
    """
    threads = usable_threads(threads)
    if threads > 1 and count >= 2 * threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        parallel(*states, threads, *arrays)
    else:
        rows(*states, 0, count, *arrays)
