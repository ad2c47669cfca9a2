r"""The best motion's family of joint trajectories (`sfcore.planning.best_motion`): a quintic
Hermite from rest at the start posture to the hit state, plus windowed Legendre bumps, then a
quintic brake to rest; and its decision vector ``[t_h, q_h, q̇_h, q̈_h, c (K, n), T_b]``, with
the start posture ``q_0 (n)`` after it when the start is free.

$$
q(t) = H_5\big(q_0, 0, 0;\ q_h, \dot q_h, \ddot q_h;\ t / t_h\big)
       + \sum_{j<K} c_j\, \tau^3 (1 - \tau)^3 P_j(2\tau - 1), \qquad \tau = t / t_h.
$$
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.polynomial import legendre

from ..fixed_order import matmul
from ..trajectory import Trajectory


def hermite5(y0: np.ndarray, v0: np.ndarray, a0: np.ndarray, y1: np.ndarray, v1: np.ndarray, a1: np.ndarray,
              h: float, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic from ``(y0, v0, a0)`` to ``(y1, v1, a1)`` over ``h`` seconds at ``tau = t / h``
    (shape ``(T,)``); returns position, velocity and acceleration, each ``(T, n)``.
    """
    s = tau[:, None]
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    d1 = (-30 * s2 + 60 * s3 - 30 * s4, 1 - 18 * s2 + 32 * s3 - 15 * s4, 0.5 * (2 * s - 9 * s2 + 12 * s3 - 5 * s4),
          30 * s2 - 60 * s3 + 30 * s4, -12 * s2 + 28 * s3 - 15 * s4, 0.5 * (3 * s2 - 8 * s3 + 5 * s4))
    d2 = (-60 * s + 180 * s2 - 120 * s3, -36 * s + 96 * s2 - 60 * s3, 0.5 * (2 - 18 * s + 36 * s2 - 20 * s3),
          60 * s - 180 * s2 + 120 * s3, -24 * s + 84 * s2 - 60 * s3, 0.5 * (6 * s - 24 * s2 + 20 * s3))
    ends = (y0, h * v0, h * h * a0, y1, h * v1, h * h * a1)
    v = np.asarray(sum(b * e for b, e in zip(d1, ends))) / h
    a = np.asarray(sum(b * e for b, e in zip(d2, ends))) / h**2
    return hermite5_position(y0, v0, a0, y1, v1, a1, h, tau), v, a


def hermite5_position(y0: np.ndarray, v0: np.ndarray, a0: np.ndarray, y1: np.ndarray, v1: np.ndarray,
                      a1: np.ndarray, h: float, tau: np.ndarray) -> np.ndarray:
    """`hermite5`'s position alone, shape ``(T, n)`` (the best motion's objective takes the rates
    from the positions, as the Euler step plays them).
    """
    s = tau[:, None]
    # products, not ``**``: numpy's power is its own SIMD code (SVML) on AVX-512 and libm's elsewhere,
    # a last bit apart, which the optimiser would amplify into the plan
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    basis = (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5, 0.5 * (s2 - 3 * s3 + 3 * s4 - s5),
             10 * s3 - 15 * s4 + 6 * s5, -4 * s3 + 7 * s4 - 3 * s5, 0.5 * (s3 - 2 * s4 + s5))
    ends = (y0, h * v0, h * h * a0, y1, h * v1, h * h * a1)
    return np.asarray(sum(b * e for b, e in zip(basis, ends)))


def bump_coefficients(count: int) -> np.ndarray:
    """Power-series coefficients of the shape functions ``w(τ) P_j(2τ - 1)``, ``w = τ^3 (1 - τ)^3``
    (zero with their first two derivatives at both ends), and of their first two derivatives in
    ``τ``: shape ``(3, count, count + 7)``.
    """
    window = np.polynomial.Polynomial([0, 0, 0, 1, -3, 3, -1])
    out = np.zeros((3, count, count + 7))
    for j in range(count):
        shape = window * np.polynomial.Polynomial(legendre.leg2poly(np.eye(count)[j]))(
            np.polynomial.Polynomial([-1, 2]))
        for order in range(3):
            coef = shape.deriv(order).coef
            out[order, j, : coef.size] = coef
    return out


def bumps(tau: np.ndarray, coefficients: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shape functions (`bump_coefficients`) at ``tau = t / h`` and their first two time
    derivatives; each ``(T, count)``.
    """
    powers = _powers(tau, coefficients.shape[2])
    return (matmul(powers, coefficients[0].T), matmul(powers, coefficients[1].T) / h,
            matmul(powers, coefficients[2].T) / h**2)


def _powers(tau: np.ndarray, count: int) -> np.ndarray:
    """``tau^j`` for ``j < count``, shape ``(T, count)``, by products (as in `hermite5_position`)."""
    powers = np.empty((tau.size, count))
    powers[:, 0] = 1.0
    for j in range(1, count):
        powers[:, j] = powers[:, j - 1] * tau
    return powers


@dataclass(frozen=True)
class Layout:
    """Where each part of the decision vector sits: ``[t_h, q_h (n), q̇_h (n), q̈_h (n), c (K, n), T_b]``,
    then ``q_0 (n)`` if ``free_start``.
    """

    n: int
    bumps: int
    free_start: bool = False

    @cached_property
    def coefficients(self) -> np.ndarray:
        """`bump_coefficients` of ``bumps`` shape functions."""
        return bump_coefficients(self.bumps)

    @property
    def size(self) -> int:
        """The decision's length, ``3n + nK + 2`` (and ``n`` more if ``free_start``)."""
        return self.brake_index + 1 + (self.n if self.free_start else 0)

    @property
    def brake_index(self) -> int:
        """Where ``T_b`` sits, ``3n + nK + 1``."""
        return 3 * self.n + self.n * self.bumps + 1

    def start(self, x: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """The start posture of decision ``x``: its own if ``free_start``, else ``q0``."""
        return x[self.brake_index + 1:] if self.free_start else q0

    def split(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """``(t_h, q_h, q̇_h, q̈_h, c (K, n), T_b)`` of a decision ``x``."""
        n, k = self.n, self.bumps
        return (float(x[0]), x[1:1 + n], x[1 + n:1 + 2 * n], x[1 + 2 * n:1 + 3 * n],
                x[1 + 3 * n:1 + 3 * n + n * k].reshape(k, n), float(x[self.brake_index]))


def joint_motion(q0: np.ndarray, x: np.ndarray, layout: Layout,
                  dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The motion of decision ``x``, every ``dt`` from 0 to the end of the brake: ``t, q, v, a``
    and the hit time [s]; from rest at ``q0`` (or at ``x``'s own start, `Layout.start`).
    """
    hit_time, q_h, v_h, a_h, c, brake = layout.split(x)
    q0 = layout.start(x, q0)
    t, tau, s, stop = _clock(hit_time, brake, q_h, v_h, dt)
    zero = np.zeros_like(q0)
    q1, v1, a1 = hermite5(q0, zero, zero, q_h, v_h, a_h, hit_time, tau)
    b, db, ddb = bumps(tau, layout.coefficients, hit_time)
    q1, v1, a1 = q1 + matmul(b, c), v1 + matmul(db, c), a1 + matmul(ddb, c)
    q2, v2, a2 = hermite5(q_h, v_h, a_h, stop, zero, zero, brake, s)
    return t, np.vstack([q1, q2]), np.vstack([v1, v2]), np.vstack([a1, a2]), hit_time


def joint_positions(q0: np.ndarray, x: np.ndarray, layout: Layout, dt: float) -> tuple[np.ndarray, np.ndarray, float]:
    """`joint_motion`'s ``t, q`` and hit time alone (the same numbers), for the objective, whose
    rates are the Euler step's of these positions.
    """
    hit_time, q_h, v_h, a_h, c, brake = layout.split(x)
    q0 = layout.start(x, q0)
    t, tau, s, stop = _clock(hit_time, brake, q_h, v_h, dt)
    zero = np.zeros_like(q0)
    q1 = hermite5_position(q0, zero, zero, q_h, v_h, a_h, hit_time, tau)
    q1 = q1 + matmul(matmul(_powers(tau, layout.coefficients.shape[2]), layout.coefficients[0].T), c)
    q2 = hermite5_position(q_h, v_h, a_h, stop, zero, zero, brake, s)
    return t, np.vstack([q1, q2]), hit_time


def joint_positions_at(q0: np.ndarray, x: np.ndarray, layout: Layout, dt: float, samples: np.ndarray) -> np.ndarray:
    """`joint_positions`'s ``q`` at the given samples alone (indices, increasing), shape
    ``(len(samples), n)``: the best motion's gradient differences the samples its objective and
    constraints read, not the whole motion.
    """
    hit_time, q_h, v_h, a_h, c, brake = layout.split(x)
    q0 = layout.start(x, q0)
    t = np.asarray(samples) * dt  # `_clock`'s times and shares, at these samples (past the end: at rest)
    before = t <= hit_time + 1e-9
    tau, s, stop = t[before] / hit_time, np.minimum((t[~before] - hit_time) / brake, 1.0), q_h + v_h * brake / 2
    zero = np.zeros_like(q0)
    parts = []
    if tau.size:
        q1 = hermite5_position(q0, zero, zero, q_h, v_h, a_h, hit_time, tau)
        parts.append(q1 + matmul(matmul(_powers(tau, layout.coefficients.shape[2]), layout.coefficients[0].T), c))
    if s.size:
        parts.append(hermite5_position(q_h, v_h, a_h, stop, zero, zero, brake, s))
    return np.vstack(parts)


def _clock(hit_time: float, brake: float, q_h: np.ndarray, v_h: np.ndarray,
           dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The samples ``t`` [s] of a motion, ``t / t_h`` up to the hit, the brake's own ``tau``
    after it, and where the brake stops.
    """
    steps = int(np.ceil((hit_time + brake) / dt - 1e-9)) + 2  # the last two samples at rest: its Euler rate 0 too
    t = np.arange(steps) * dt
    before = t <= hit_time + 1e-9
    return t, t[before] / hit_time, np.minimum((t[~before] - hit_time) / brake, 1.0), q_h + v_h * brake / 2


def fit(reference: Trajectory, hit_index: int, layout: Layout) -> np.ndarray:
    """The decision vector closest to ``reference`` (a motion through the ball at sample
    ``hit_index``): its hit state, and the bumps fitted to its approach by least squares.
    """
    dt = reference.dt
    hit_time = hit_index * dt
    brake = max(reference.duration - hit_time, 4 * dt)
    q_h, v_h, a_h = reference.q[hit_index], reference.v[hit_index], reference.a[hit_index]
    tau = reference.t[: hit_index + 1] / hit_time
    zero = np.zeros(layout.n)
    base = hermite5(reference.q[0], zero, zero, q_h, v_h, a_h, hit_time, tau)[0]
    b = bumps(tau, layout.coefficients, hit_time)[0]
    c = np.linalg.lstsq(b, reference.q[: hit_index + 1] - base, rcond=None)[0]
    own_start = [reference.q[0]] if layout.free_start else []
    return np.concatenate([[hit_time], q_h, v_h, a_h, c.ravel(), [brake], *own_start])


def snapped(x: np.ndarray) -> np.ndarray:
    """``x`` rounded to 2^-30 of each entry's own power of two (exact arithmetic: a change of
    the last bits moves the result only when it straddles a step, about once in 10^7).
    """
    exponent = np.frexp(np.where(x == 0.0, 1.0, x))[1]
    quantum = np.ldexp(1.0, exponent - 30)
    return np.round(x / quantum) * quantum
