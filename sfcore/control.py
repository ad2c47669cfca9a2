r"""Controllers: the feedback law that executes a trajectory on the arm.

A trajectory's nominal is ``(q_ref, v_ref, a_ref, tau_ff)`` at every control period. A controller
turns it into the torque the motors are commanded at step ``k``,

$$
\tau_k = \tau_{ff,k} + u_k(\hat x_{k-d}), \qquad \hat x_j = (q_j, v_j),
$$

where ``d`` is the feedback delay in control periods and ``u`` vanishes on the nominal. Torque
noise is added after the command (it is the actuator's), and the command is optionally clipped
at the URDF's effort limits first. Four laws:

- `FeedForward`: ``u = 0``, the paper's execution (a swing played back) and the default.
- `PD`: ``u = K_p (q_ref - q) + K_d (v_ref - v)``, gains per joint [N m/rad, N m s/rad].
- `ComputedTorque`: ``τ = M(q) (a_ref + K_p e + K_d ė) + h(q, v) + g(q)``, i.e. an RNEA at the
  measured state, with ``K_p = ω²`` and ``K_d = 2 ζ ω`` from a natural frequency [Hz] and a
  damping ratio: every joint's error then rings like the same second-order system.
- `LQR`: time-varying LQR along the nominal, ``u_k = -K_k (x_k - x_ref,k)``, from the backward
  Riccati recursion on the discretised linearisation that the prediction uses (the feedback a DDP
  solver such as Crocoddyl returns).

Each law is compiled into a `sfcore.feedback.FeedbackLaw` for one (arm, trajectory): the arrays
the Monte Carlo loop needs (`sfcore.monte_carlo` evaluates the law for every trial inside its step loop) and
its linearisation ``δu_k = -K_j δx_j`` (``j = k - d``) that `sfcore.propagate_covariance` puts
into the covariance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from . import fixed_order
from .arguments import as_real_array, bounded_duration, per_joint, real_number
from .controller import (
    CONTROLLER_CLASSES,
    FORGOTTEN,
    MAX_DELAY_STEPS,
    STABILITY_MARGIN,
    Controller,
    LinearFeedback,
    holding,
    make_controller,
)
from .exceptions import InvalidInputError
from .feedback import COMPUTED_TORQUE, NO_FEEDBACK
from .linearization import Linearisation, PostureTerms, linear_model, riccati_gains
from .model import Arm
from .trajectory import Trajectory

#: The built-in controller kinds, as the config's ``controller.kind`` names them (a kind added
#: since is in `sfcore.controller.CONTROLLER_CLASSES`).
CONTROLLER_KINDS = ("feedforward", "pd", "computed_torque", "lqr")


@dataclass(frozen=True)
class FeedForward(Controller):
    """No feedback: the trajectory's torque played back, as in the paper (the default)."""

    kind: ClassVar[str] = "feedforward"
    feeds_back: ClassVar[bool] = False

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        steps = max(trajectory.n_samples - 1, 1)
        return NO_FEEDBACK, np.zeros((steps, arm.n, 2 * arm.n)), np.zeros(arm.n), np.zeros(arm.n)


@dataclass(frozen=True)
class PD(LinearFeedback):
    """Joint PD around the nominal: ``u = K_p (q_ref - q) + K_d (v_ref - v)``.

    Attributes:
        kp: Stiffness, scalar or per joint ``(n,)`` [N m/rad or N/m].
        kd: Damping, scalar or per joint ``(n,)`` [N m s/rad or N s/m].
    """

    kind: ClassVar[str] = "pd"
    kp: Any = 0.0
    kd: Any = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("kp", "kd"):
            arr = as_real_array(getattr(self, name), f"pd {name}")
            if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise InvalidInputError(f"pd {name} should be a finite number >= 0 or a vector of them, got {arr}")
            object.__setattr__(self, name, arr.ravel() if arr.ndim else float(arr))

    @classmethod
    def from_bandwidth(cls, arm: Arm, q: ArrayLike, frequency_hz: float, damping: float = 1.0,
                       **options: Any) -> PD:
        """Gains that give each joint, alone, the natural frequency ``frequency_hz`` [Hz] and the
        damping ratio ``damping`` at posture ``q``: ``K_p = M_ii ω²``, ``K_d = 2 ζ ω M_ii``.
        """
        omega = 2 * np.pi * real_number(frequency_hz, "frequency_hz", positive=True)
        zeta = real_number(damping, "damping", nonnegative=True)
        inertia = np.diag(arm.mass(q)).copy()
        return cls(kp=inertia * omega**2, kd=2 * zeta * omega * inertia, **options)

    def _rest_gain(self, arm: Arm, terms: PostureTerms) -> np.ndarray:
        return np.hstack([np.diag(per_joint(self.kp, "pd kp", arm.n)), np.diag(per_joint(self.kd, "pd kd", arm.n))])

    def describe(self) -> str:
        """``pd (kp ..., kd ...)``."""
        return f"pd (kp {np.round(self.kp, 4).tolist()}, kd {np.round(self.kd, 4).tolist()})"

    def _check_lengths(self, n: int) -> None:
        for name in ("kp", "kd"):
            per_joint(getattr(self, name), f"pd {name}", n)

    def feedback_gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> np.ndarray:
        """The same ``[diag K_p, diag K_d]`` at every step."""
        n, steps = arm.n, max(trajectory.n_samples - 1, 1)
        gain = np.hstack([np.diag(per_joint(self.kp, "pd kp", n)), np.diag(per_joint(self.kd, "pd kd", n))])
        return np.broadcast_to(gain, (steps, n, 2 * n)).copy()


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed torque: ``τ = M(q) (a_ref + K_p e + K_d ė) + h(q, v) + g(q)``, ``e = q_ref - q``.

    Attributes:
        frequency_hz: Natural frequency ``f`` of every joint's error [Hz]: ``K_p = (2π f)²``.
        damping: Damping ratio ``ζ``: ``K_d = 2 ζ (2π f)``.
    """

    kind: ClassVar[str] = "computed_torque"
    frequency_hz: float = 2.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        real_number(self.frequency_hz, "computed_torque frequency_hz [Hz]", nonnegative=True)
        real_number(self.damping, "computed_torque damping", nonnegative=True)

    def _rest_gain(self, arm: Arm, terms: PostureTerms) -> np.ndarray:
        # at rest ∂q̈/∂q = -M⁻¹ G and ∂q̈/∂v = 0: K = [M K_p - G, M K_d], so A - B K = [[0, I], [-K_p, -K_d]]
        omega = 2 * np.pi * float(self.frequency_hz)
        return np.hstack([omega**2 * terms.mass - terms.gravity_jacobian, 2 * float(self.damping) * omega * terms.mass])

    def memory_steps(self, dt: float) -> int | None:
        """Without a delay, computed torque cancels the linearised arm: every joint's error steps
        as ``e' = e + dt ė'``, ``ė' = ė - dt (K_p e + K_d ė)`` on any arm and motion (``A - B K``,
        `sfcore.linearization.Linearisation`). The steps until that 2 x 2 step's power, in the
        loop's own units ``(e, ė / ω)``, has a Frobenius norm (above its 2-norm) below
        `FORGOTTEN` (755 steps of 1 ms at 5 Hz, damping 1); None with a delay (then the arm's
        terms no longer cancel), with no damping, or beyond ten million steps.
        """
        if self.delay_steps(dt) != 0 or not float(self.damping) > 0 or not float(self.frequency_hz) > 0:
            return None
        omega = 2 * np.pi * float(self.frequency_hz)
        return _forgetting_steps(omega**2, 2 * float(self.damping) * omega, float(dt))

    def cancelled_error_gains(self, n: int, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``(K_p, K_d)`` of every joint without a delay (`Controller.cancelled_error_gains`);
        None with one (the arm's terms are then a step old and no longer cancel).
        """
        return None if self.delay_steps(dt) != 0 else self._error_gains(n)

    def _error_gains(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        omega = 2 * np.pi * float(self.frequency_hz)
        return np.full(n, omega**2), np.full(n, 2 * float(self.damping) * omega)

    def describe(self) -> str:
        """``computed_torque (2 Hz, damping 1)``."""
        return f"computed_torque ({self.frequency_hz:g} Hz, damping {self.damping:g})"

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        assert lin is not None
        kp, kd = self._error_gains(arm.n)
        # δu = ∂RNEA/∂q δq + ∂RNEA/∂v δv - M (K_p δq + K_d δv), and ∂RNEA/∂(q, v) = -M ∂q̈/∂(q, v)
        mass = fixed_order.inverse(lin.m_inv)  # not BLAS: the best motion's optimiser amplifies a last bit
        gains = np.concatenate([fixed_order.matmul(mass, lin.da_dq + np.diag(kp)),
                                fixed_order.matmul(mass, lin.da_dv + np.diag(kd))], axis=2)
        return COMPUTED_TORQUE, gains, kp, kd


@functools.cache
def _forgetting_steps(kp: float, kd: float, dt: float) -> int | None:
    """The least ``N`` with ``|S⁻¹ F^N S|_F < FORGOTTEN`` for ``F = [[1 - dt² K_p, dt - dt² K_d],
    [-dt K_p, 1 - dt K_d]]`` and ``S = diag(1, ω)``, ``ω = √K_p`` (`ComputedTorque.memory_steps`):
    the error ``(e, ė / ω)`` in the loop's own units, where a position error and the velocity
    error that rings with it weigh alike (in radians and radians per second the ``e -> ė`` entry
    is ω times the others and would set the count). Plain float arithmetic, the same on every
    machine; None beyond ten million steps.
    """
    omega = math.sqrt(kp)
    f00, f01, f10, f11 = 1.0 - dt * dt * kp, dt - dt * dt * kd, -dt * kp, 1.0 - dt * kd
    p00, p01, p10, p11 = f00, f01, f10, f11  # F^count
    for count in range(1, 10_000_001):
        if math.hypot(p00, p01 * omega, p10 / omega, p11) < FORGOTTEN:
            return count
        p00, p01, p10, p11 = (p00 * f00 + p01 * f10, p00 * f01 + p01 * f11, p10 * f00 + p11 * f10,
                              p10 * f01 + p11 * f11)
    return None


@dataclass(frozen=True)
class LQR(LinearFeedback):
    """Time-varying LQR along the nominal: ``u_k = -K_k (x_k - x_ref,k)``.

    ``K_k`` minimises ``Σ δxᵀ Q δx + δτᵀ R δτ`` over the rest of the motion for the Euler step
    linearised along the nominal (`Linearisation`), from the backward Riccati recursion
    ``S_{T-1} = Q``, ``K_k = (R + Bᵀ S B)⁻¹ Bᵀ S A``, ``S_k = Q + Aᵀ S (A - B K_k)``.

    Attributes:
        state_weight: ``Q``'s diagonal: a scalar, ``(w_q, w_v)`` or ``(2n,)``
            [1/rad^2, s^2/rad^2].
        torque_weight: ``R``'s diagonal: a scalar or ``(n,)`` [1/(N m)^2].
    """

    kind: ClassVar[str] = "lqr"
    looks_ahead: ClassVar[bool] = True
    state_weight: Any = 1e4
    torque_weight: Any = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, positive in (("state_weight", False), ("torque_weight", True)):
            arr = as_real_array(getattr(self, name), f"lqr {name}")
            bad = not np.all(np.isfinite(arr)) or np.any(arr <= 0 if positive else arr < 0)
            if arr.ndim > 1 or bad:
                bound = "> 0" if positive else ">= 0"
                raise InvalidInputError(f"lqr {name} should be a finite number {bound} or a vector of them, got {arr}")
            object.__setattr__(self, name, arr.ravel() if arr.ndim else float(arr))

    @classmethod
    def from_bandwidth(cls, arm: Arm, q: ArrayLike, frequency_hz: float, **options: Any) -> LQR:
        """Weights that give each joint, alone, roughly the bandwidth ``frequency_hz`` [Hz]:
        ``Q = diag(ω⁴ I, 0)`` and ``R = diag(M_ii(q))⁻²``. For one joint ``M q̈ = τ`` the stationary
        gain is then ``K_p = M ω²``, ``K_d = √2 M ω`` (damping ratio 1/√2); on the arm the Riccati
        recursion also weighs the coupling and gravity.
        """
        omega = 2 * np.pi * real_number(frequency_hz, "frequency_hz", positive=True)
        inertia = np.diag(arm.mass(q)).copy()
        state = np.concatenate([np.full(arm.n, omega**4), np.zeros(arm.n)])
        return cls(state_weight=state, torque_weight=inertia**-2.0, **options)

    def _rest_gain(self, arm: Arm, terms: PostureTerms) -> np.ndarray:
        lin = linear_model(terms)  # the stationary LQR of the rest posture's eq. (5)
        q_diag, r_diag = self._weights(arm.n)
        cost = scipy.linalg.solve_continuous_are(lin.A, lin.B, np.diag(q_diag), np.diag(r_diag))
        return (lin.B.T @ cost) / r_diag[:, None]

    def describe(self) -> str:
        """``lqr (Q ..., R ...)``."""
        return f"lqr (Q {np.round(self.state_weight, 6).tolist()}, R {np.round(self.torque_weight, 6).tolist()})"

    def _weights(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        state = np.atleast_1d(np.asarray(self.state_weight, dtype=float))
        if state.size == 2 and n != 1:
            state = np.repeat(state, n)
        elif state.size == 1:
            state = np.full(2 * n, state[0])
        if state.size != 2 * n:
            raise InvalidInputError(f"lqr state_weight should be a scalar, (w_q, w_v) or have 2n = {2 * n} entries, "
                                    f"got {state.size}")
        return state, per_joint(self.torque_weight, "lqr torque_weight", n)

    def _check_lengths(self, n: int) -> None:
        self._weights(n)

    def feedback_gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation) -> np.ndarray:
        """The backward Riccati recursion's gains on the discretised linearisation."""
        q_diag, r_diag = self._weights(arm.n)
        return riccati_gains(lin.A, lin.B, np.diag(q_diag), np.diag(r_diag))


def holding_trajectory(arm: Arm, q0: ArrayLike, duration: float, dt: float = 1e-3) -> Trajectory:
    """The arm held at rest at ``q0`` for ``duration`` [s] by the gravity torque ``g(q0)``."""
    q0 = arm.check_q(q0)
    dt = real_number(dt, "dt", positive=True)
    samples = int(round(bounded_duration(duration, "duration", dt) / dt)) + 1
    return holding(arm, q0, dt, samples)


__all__ = ["CONTROLLER_CLASSES", "CONTROLLER_KINDS", "MAX_DELAY_STEPS", "PD", "STABILITY_MARGIN", "ComputedTorque",
           "Controller", "FeedForward", "LQR", "LinearFeedback",
           "holding_trajectory", "make_controller", "riccati_gains"]
