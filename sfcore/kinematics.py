r"""Batched forward kinematics of a serial chain, compiled with numba.

Pinocchio has no batched forward kinematics, and the Monte Carlo loop needs the tip position of
every trial at every control period: one numpy walk of the chain costs about 100 small array
calls per step, as much as the ABA itself on a 6-DoF arm. Here the chain is re-expressed once so
that every joint turns about (or slides along) z, and the tip position is evaluated from the tip
back to the base, which needs only 3-vectors, never a rotation matrix per trial:

$$
x \leftarrow t_{tip}, \qquad
x \leftarrow R_j \, \mathrm{Rot}_z(q_j) \, x + t_j \quad (j = n, \dots, 1)
$$

(a prismatic joint adds ``q_j e_z`` instead of turning). With ``A_j`` a constant rotation taking
z to joint j's axis, ``R_j = A_{j-1}^T R^{placement}_j A_j`` and ``t_j = A_{j-1}^T t^{placement}_j``.
``tests/test_kinematics.py`` checks it against ``pinocchio.framesForwardKinematics``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from .exceptions import UnsupportedJointError
from .fixed_order import matmul

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}

#: Joint types the chain may hold (Pinocchio's short names).
SUPPORTED_JOINTS = frozenset(_REVOLUTE | _CONTINUOUS | _PRISMATIC)


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector ``axis``."""
    axis = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def _joint_axis(joint: pin.JointModel, q_full: np.ndarray) -> np.ndarray:
    """Unit axis of a one-DoF joint in its own frame, read off its motion subspace S = [v; ω]:
    the angular part for a revolute joint, the linear part for a prismatic one.
    """
    data = joint.createData()
    joint.calc(data, q_full)
    motion = np.asarray(data.S).ravel()
    axis = motion[3:] if np.linalg.norm(motion[3:]) > 0.5 else motion[:3]
    return axis / np.linalg.norm(axis)


# fdlibm's argument reduction by pi/2 (two-part Cody-Waite) and its kernels on [-pi/4, pi/4]:
# within 1 ulp of libm for |x| < 1e6 (tested), and written as straight-line arithmetic so that
# LLVM vectorises it; libm's sin and cos are a quarter of the Monte Carlo loop otherwise.
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # the first 33 bits of pi/2: fn * _PIO2_1 is exact
_PIO2_1T = 6.07710050650619224932e-11  # pi/2 - _PIO2_1
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
#: Beyond this |angle| [rad] the reduction loses bits: libm is used instead.
SINCOS_FAST_RANGE = 1e6


# fastmath stated off: numba would otherwise compile this for a fastmath caller (the ABA) with the
# caller's flags, reassociate the two-part reduction, and cache that version for every caller.
@numba.njit(cache=True, nogil=True, fastmath=False)
def sincos(x: np.ndarray, s_out: np.ndarray, c_out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``sin(x)`` and ``cos(x)`` of a flat array, in place; NaN and inf give NaN."""
    for i in range(x.shape[0]):
        xi = x[i]
        fn = np.floor(xi * _INV_PIO2 + 0.5)
        y = (xi - fn * _PIO2_1) - fn * _PIO2_1T
        z = y * y
        sy = y + z * y * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        r = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
        hz = 0.5 * z
        w = 1.0 - hz
        cy = w + (((1.0 - w) - hz) + z * r)
        quadrant = fn - 4.0 * np.floor(fn * 0.25)
        odd = quadrant == 1.0 or quadrant == 3.0
        s_out[i] = (-1.0 if quadrant >= 2.0 else 1.0) * (cy if odd else sy)
        c_out[i] = (-1.0 if (quadrant == 1.0 or quadrant == 2.0) else 1.0) * (sy if odd else cy)
    for i in range(x.shape[0]):
        if not abs(x[i]) < SINCOS_FAST_RANGE:
            s_out[i] = np.sin(x[i])
            c_out[i] = np.cos(x[i])


@numba.njit(cache=True, nogil=True)
def tip_positions(q: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
                  revolute: np.ndarray, index: np.ndarray, tip: np.ndarray, axes: np.ndarray,
                  out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Write the tip position of every row of ``q`` ``(K, n)`` on ``axes`` ``(m,)`` (indices into
    x, y, z) into ``out`` ``(K, m)``, which may be a strided view.
    """
    sines, cosines = np.empty((rotations.shape[0], q.shape[0])), np.empty((rotations.shape[0], q.shape[0]))
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, out)


@numba.njit(cache=True, nogil=True)
def joint_sincos(q: np.ndarray, index: np.ndarray, sines: np.ndarray,
                 cosines: np.ndarray) -> None:  # pragma: no cover - compiled
    """``sin`` and ``cos`` of every joint's coordinate over a batch ``q`` ``(K, n)``, joint ``j``
    (column ``index[j]``) into ``sines[j]`` and ``cosines[j]`` (`sincos`), shapes ``(n, K)``:
    what `tip_positions_turned` and `sfcore.aba_lanes` share within one step.
    """
    angle = np.empty(q.shape[0])
    for j in range(index.shape[0]):
        for k in range(q.shape[0]):
            angle[k] = q[k, index[j]]
        sincos(angle, sines[j], cosines[j])


@numba.njit(cache=True, nogil=True)
def tip_positions_turned(q: np.ndarray, sines: np.ndarray, cosines: np.ndarray, rotations: np.ndarray,
                         translations: np.ndarray, revolute: np.ndarray, index: np.ndarray, tip: np.ndarray,
                         axes: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """`tip_positions` with the joints' sines and cosines given (`joint_sincos`, ``(n, K)``)."""
    count, joints = q.shape[0], rotations.shape[0]
    angle = np.empty(count)
    x0 = np.full(count, tip[0])
    x1 = np.full(count, tip[1])
    x2 = np.full(count, tip[2])
    # Joint by joint from the tip, each an affine map of all K points: loops that vectorise.
    for j in range(joints - 1, -1, -1):
        col = index[j]
        for k in range(count):
            angle[k] = q[k, col]
        if revolute[j]:
            sin, cos = sines[j], cosines[j]
            for k in range(count):
                a0 = cos[k] * x0[k] - sin[k] * x1[k]
                x1[k] = sin[k] * x0[k] + cos[k] * x1[k]
                x0[k] = a0
        else:
            for k in range(count):
                x2[k] = x2[k] + angle[k]
        r00, r01, r02 = rotations[j, 0, 0], rotations[j, 0, 1], rotations[j, 0, 2]
        r10, r11, r12 = rotations[j, 1, 0], rotations[j, 1, 1], rotations[j, 1, 2]
        r20, r21, r22 = rotations[j, 2, 0], rotations[j, 2, 1], rotations[j, 2, 2]
        t0, t1, t2 = translations[j, 0], translations[j, 1], translations[j, 2]
        for k in range(count):
            y0 = r00 * x0[k] + r01 * x1[k] + r02 * x2[k] + t0
            y1 = r10 * x0[k] + r11 * x1[k] + r12 * x2[k] + t1
            x2[k] = r20 * x0[k] + r21 * x1[k] + r22 * x2[k] + t2
            x0[k] = y0
            x1[k] = y1
    for i in range(axes.shape[0]):
        source = x0 if axes[i] == 0 else (x1 if axes[i] == 1 else x2)
        for k in range(count):
            out[k, i] = source[k]


@numba.njit(cache=True, nogil=True)
def tip_jacobians(q: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
                  revolute: np.ndarray, index: np.ndarray, tip: np.ndarray, axes: np.ndarray,
                  out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Write the translational tip Jacobian (world-aligned, rows ``axes``) of every row of
    ``q`` ``(K, n)`` into ``out`` ``(K, m, n)``: column j is ``z_j × (p - o_j)`` for a joint
    that turns about the world axis ``z_j`` through ``o_j``, and ``z_j`` for one that slides.
    """
    joints = rotations.shape[0]
    origin = np.empty((joints, 3))
    axis = np.empty((joints, 3))
    rot = np.empty((3, 3))
    for k in range(q.shape[0]):
        for a in range(3):
            for b in range(3):
                rot[a, b] = 1.0 if a == b else 0.0
        p0, p1, p2 = 0.0, 0.0, 0.0
        for j in range(joints):
            t = translations[j]
            p0 += rot[0, 0] * t[0] + rot[0, 1] * t[1] + rot[0, 2] * t[2]
            p1 += rot[1, 0] * t[0] + rot[1, 1] * t[1] + rot[1, 2] * t[2]
            p2 += rot[2, 0] * t[0] + rot[2, 1] * t[1] + rot[2, 2] * t[2]
            r = rotations[j]
            for a in range(3):
                x, y, z = rot[a, 0], rot[a, 1], rot[a, 2]
                rot[a, 0] = x * r[0, 0] + y * r[1, 0] + z * r[2, 0]
                rot[a, 1] = x * r[0, 1] + y * r[1, 1] + z * r[2, 1]
                rot[a, 2] = x * r[0, 2] + y * r[1, 2] + z * r[2, 2]
            origin[j, 0], origin[j, 1], origin[j, 2] = p0, p1, p2
            axis[j, 0], axis[j, 1], axis[j, 2] = rot[0, 2], rot[1, 2], rot[2, 2]
            angle = q[k, index[j]]
            if revolute[j]:
                c, s = np.cos(angle), np.sin(angle)
                for a in range(3):
                    x, y = rot[a, 0], rot[a, 1]
                    rot[a, 0] = c * x + s * y
                    rot[a, 1] = c * y - s * x
            else:
                p0 += rot[0, 2] * angle
                p1 += rot[1, 2] * angle
                p2 += rot[2, 2] * angle
        p0 += rot[0, 0] * tip[0] + rot[0, 1] * tip[1] + rot[0, 2] * tip[2]
        p1 += rot[1, 0] * tip[0] + rot[1, 1] * tip[1] + rot[1, 2] * tip[2]
        p2 += rot[2, 0] * tip[0] + rot[2, 1] * tip[1] + rot[2, 2] * tip[2]
        for j in range(joints):
            z0, z1, z2 = axis[j, 0], axis[j, 1], axis[j, 2]
            if revolute[j]:
                d0, d1, d2 = p0 - origin[j, 0], p1 - origin[j, 1], p2 - origin[j, 2]
                col = (z1 * d2 - z2 * d1, z2 * d0 - z0 * d2, z0 * d1 - z1 * d0)
            else:
                col = (z0, z1, z2)
            for i in range(axes.shape[0]):
                out[k, i, index[j]] = col[axes[i]]


@numba.njit(cache=True, nogil=True)
def tip_terms(q: np.ndarray, v: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
              revolute: np.ndarray, index: np.ndarray, tip: np.ndarray, axes: np.ndarray, p_out: np.ndarray,
              j_out: np.ndarray, jdv_out: np.ndarray) -> None:  # pragma: no cover - compiled
    """The tip's position ``p_out (m,)``, translational Jacobian ``j_out (m, n)`` and velocity
    product ``jdv_out (m,)`` = J̇(q, v) v (world-aligned, rows ``axes``) of one state, in one pass.

    Walking out from the base, each joint's axis ``z_j`` and origin ``o_j`` are fixed in its
    parent link, so ``ż_j = ω × z_j`` and ``ȯ_j = ȯ + ω × (o_j - o)`` with ``ω``, ``o``, ``ȯ``
    the parent's angular velocity, origin and its velocity; then ``J̇_j = ż_j × (p - o_j) +
    z_j × (ṗ - ȯ_j)`` for a joint that turns and ``ż_j`` for one that slides, and
    ``J̇ v = Σ_j J̇_j v_j``: Pinocchio's classical tip acceleration at zero joint acceleration
    (``tests/test_kinematics.py``).
    """
    joints = rotations.shape[0]
    origin = np.empty((joints, 3))
    axis = np.empty((joints, 3))
    axis_dot = np.empty((joints, 3))
    origin_dot = np.empty((joints, 3))
    rot = np.eye(3)
    pos = np.zeros(3)
    pos_dot = np.zeros(3)
    w = np.zeros(3)
    for j in range(joints):
        t, r = translations[j], rotations[j]
        o = pos + rot @ t
        od = pos_dot + np.cross(w, o - pos)
        rot = rot @ r
        z = rot[:, 2].copy()
        zd = np.cross(w, z)
        origin[j], axis[j], axis_dot[j], origin_dot[j] = o, z, zd, od
        angle, rate = q[index[j]], v[index[j]]
        if revolute[j]:
            c, s_ = np.cos(angle), np.sin(angle)
            turned = rot.copy()
            for a in range(3):
                turned[a, 0] = c * rot[a, 0] + s_ * rot[a, 1]
                turned[a, 1] = c * rot[a, 1] - s_ * rot[a, 0]
            rot = turned
            w = w + z * rate
            pos, pos_dot = o, od
        else:
            pos = o + z * angle
            pos_dot = od + zd * angle + z * rate
    p = pos + rot @ tip
    p_dot = pos_dot + np.cross(w, p - pos)
    jdv = np.zeros(3)
    for j in range(joints):
        rate = v[index[j]]
        if revolute[j]:
            col = np.cross(axis[j], p - origin[j])
            jdv += (np.cross(axis_dot[j], p - origin[j]) + np.cross(axis[j], p_dot - origin_dot[j])) * rate
        else:
            col = axis[j].copy()
            jdv += axis_dot[j] * rate
        for i in range(axes.shape[0]):
            j_out[i, index[j]] = col[axes[i]]
    for i in range(axes.shape[0]):
        p_out[i] = p[axes[i]]
        jdv_out[i] = jdv[axes[i]]


@dataclass(frozen=True, eq=False)
class ChainKinematics:
    """The chain from the base to a tip frame, re-expressed for batched forward kinematics.

    Attributes:
        rotations: ``R_j``, shape ``(J, 3, 3)``.
        translations: ``t_j``, shape ``(J, 3)`` [m].
        revolute: True for a joint that turns, False for one that slides; shape ``(J,)``.
        index: Each joint's index in ``q``, shape ``(J,)``.
        tip_offset: The tip frame's origin in the last joint's z-aligned frame, shape ``(3,)`` [m].
    """

    rotations: np.ndarray
    translations: np.ndarray
    revolute: np.ndarray
    index: np.ndarray
    tip_offset: np.ndarray

    @classmethod
    def from_model(cls, model: pin.Model, tip_id: int) -> ChainKinematics:
        """Build it from a Pinocchio model that is a chain of one-DoF joints and a tip frame id.

        Raises:
            UnsupportedJointError: A joint that is not revolute, continuous or prismatic, or a
                model that is not a chain.
        """
        rotations, translations, revolute, index = [], [], [], []
        previous = np.eye(3)
        neutral = pin.neutral(model)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            short = joint.shortname()
            if short not in SUPPORTED_JOINTS:
                raise UnsupportedJointError(
                    f"joint {model.names[j]!r} is a {short}; sfcore handles revolute, "
                    "continuous and prismatic joints on the chain"
                )
            if model.parents[j] != j - 1:
                raise UnsupportedJointError("the reduced model is not a chain")
            placement = model.jointPlacements[j]
            align = _z_to(_joint_axis(joint, neutral))
            rotations.append(matmul(matmul(previous.T, np.asarray(placement.rotation)), align))
            translations.append(matmul(previous.T, np.asarray(placement.translation)))
            revolute.append(short not in _PRISMATIC)
            index.append(joint.idx_v)
            previous = align
        tip = np.asarray(model.frames[tip_id].placement.translation)
        return cls(
            rotations=np.ascontiguousarray(rotations, dtype=float).reshape(-1, 3, 3),
            translations=np.ascontiguousarray(translations, dtype=float).reshape(-1, 3),
            revolute=np.array(revolute, dtype=np.bool_),
            index=np.array(index, dtype=np.int64),
            tip_offset=matmul(previous.T, tip),
        )

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """``(rotations, translations, revolute, index, tip_offset)``, the arguments of the
        compiled `tip_positions`.
        """
        return self.rotations, self.translations, self.revolute, self.index, self.tip_offset

    def world_positions(self, q: np.ndarray) -> np.ndarray:
        """World tip positions of a batch of postures (no validation: callers check ``q``).

        Args:
            q: Postures, shape ``(K, n)`` [rad or m] (any leading shape ``(..., n)`` works).

        Returns:
            Tip positions, shape ``(K, 3)`` (or ``(..., 3)``) [m].
        """
        q = np.asarray(q, dtype=float)
        lead = q.shape[:-1]
        flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]))
        out = np.empty((flat.shape[0], 3))
        tip_positions(flat, *self.arrays, _XYZ, out)
        return out.reshape(lead + (3,))


    def jacobians(self, q: np.ndarray, axes: Sequence[int] | np.ndarray) -> np.ndarray:
        """Translational tip Jacobians of a batch of postures ``(K, n)`` on ``axes`` (indices
        into x, y, z), world-aligned, shape ``(K, m, n)`` [m/rad or m/m]; no validation.
        """
        flat = np.ascontiguousarray(np.asarray(q, dtype=float))
        out = np.zeros((flat.shape[0], len(axes), flat.shape[1]))
        tip_jacobians(flat, *self.arrays, np.asarray(axes, dtype=np.int64), out)
        return out

_XYZ = np.arange(3, dtype=np.int64)
