"""sfcore's joint coordinates against Pinocchio's configuration: one angle (or position) per
joint for sfcore, where Pinocchio stores a continuous joint as ``(cos, sin)``.

An `sfcore.Arm` holds one `CoordinateMap` of its reduced model; ``Arm.pin_q`` and
``Arm.from_pin_q`` are its two directions.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .fixed_order import libm


class CoordinateMap:
    """The map between joint angles ``(..., n)`` and Pinocchio configurations ``(..., nq)``.

    Attributes:
        n: Joints (the tangent dimension, ``model.nv``).
        nq: Pinocchio's configuration size (``n`` plus one per continuous joint).
        simple_q, simple_v: The configuration and tangent index of each one-coordinate joint.
        continuous_q, continuous_v: The same of each continuous joint (its ``(cos, sin)`` start
            at ``continuous_q``).
    """

    def __init__(self, model: Any):
        joints = [model.joints[j] for j in range(1, model.njoints)]
        simple, continuous = [jt for jt in joints if jt.nq == 1], [jt for jt in joints if jt.nq != 1]
        self.n, self.nq = int(model.nv), int(model.nq)
        self.simple_q = np.array([jt.idx_q for jt in simple], dtype=int)
        self.simple_v = np.array([jt.idx_v for jt in simple], dtype=int)
        self.continuous_q = np.array([jt.idx_q for jt in continuous], dtype=int)
        self.continuous_v = np.array([jt.idx_v for jt in continuous], dtype=int)
        # one posture's map as index pairs, for `to_pin`'s Python path (12 -> 2 us on the Kinova, timeit)
        self._simple_pairs = list(zip(self.simple_q.tolist(), self.simple_v.tolist()))
        self._continuous_pairs = list(zip(self.continuous_q.tolist(), self.continuous_v.tolist()))

    def to_pin(self, q: np.ndarray) -> np.ndarray:
        """Joint angles/positions ``(..., n)`` [rad or m] to Pinocchio configurations ``(..., nq)``."""
        q = np.asarray(q, dtype=float)
        if self.nq == self.n:
            return q
        if q.ndim == 1:  # one posture (the planners' inner loops): the same libm values, in lists
            angles, pin_q = q.tolist(), [0.0] * self.nq
            for i, j in self._simple_pairs:
                pin_q[i] = angles[j]
            for i, j in self._continuous_pairs:
                pin_q[i], pin_q[i + 1] = math.cos(angles[j]), math.sin(angles[j])
            return np.array(pin_q)
        out = np.empty(q.shape[:-1] + (self.nq,))
        out[..., self.simple_q] = q[..., self.simple_v]
        angles = q[..., self.continuous_v]
        out[..., self.continuous_q] = libm(math.cos, angles)  # libm's, not numpy's (SVML on AVX-512)
        out[..., self.continuous_q + 1] = libm(math.sin, angles)
        return out

    def from_pin(self, q_pin: np.ndarray) -> np.ndarray:
        """Inverse of `to_pin`: Pinocchio configurations ``(..., nq)`` to angles ``(..., n)``."""
        q_pin = np.asarray(q_pin, dtype=float)
        if self.nq == self.n:
            return q_pin
        out = np.empty(q_pin.shape[:-1] + (self.n,))
        out[..., self.simple_v] = q_pin[..., self.simple_q]
        out[..., self.continuous_v] = libm(math.atan2, q_pin[..., self.continuous_q + 1], q_pin[..., self.continuous_q])
        return out

