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

import abc
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from . import fixed_order
from .arguments import as_real_array, bounded_duration, per_joint, real_number
from .exceptions import ControllerWarning, InvalidInputError, UnstableControllerError
from .feedback import COMPUTED_TORQUE, LINEAR, NO_FEEDBACK, FeedbackLaw
from .inverse_dynamics import rnea_batch
from .linearization import (
    Linearisation,
    PostureTerms,
    closed_loop_spectral_radius,
    linear_model,
    posture_terms,
    riccati_gains,
)
from .model import Arm
from .trajectory import Trajectory

#: The controller kinds, as the config's ``controller.kind`` names them.
CONTROLLER_KINDS = ("feedforward", "pd", "computed_torque", "lqr")
#: Spectral radius above which a closed loop counts as unstable (1 is marginal: an undamped loop).
STABILITY_MARGIN = 1.0 + 1e-9
#: The longest feedback delay in control periods (0.1 s at 1 ms): the stability check and the
#: prediction stack the ``d + 1`` delayed states, an eigenproblem of size ``2 n (d + 1)``.
MAX_DELAY_STEPS = 100



@dataclass(frozen=True)
class Controller(abc.ABC):
    """A feedback law around a trajectory's nominal (see the module's text).

    Attributes:
        delay: Feedback delay [s], a whole number of control periods (at most `MAX_DELAY_STEPS`):
            the command of step ``k`` uses the state measured at step ``k - d``.
        saturate: Clip the commanded torque at the URDF effort limits (joints with no limit, or
            0, are not clipped); `sfcore.Rollouts.saturated` counts the clipped periods.
        allow_unstable: Run a closed loop that is unstable at the start posture (with a
            `ControllerWarning`) instead of refusing it with `UnstableControllerError`.
    """

    kind: ClassVar[str]
    #: The law at a sample depends on the motion after it (LQR's Riccati recursion runs back from
    #: the end), so a prediction up to the hit must still be given the whole motion.
    looks_ahead: ClassVar[bool] = False
    delay: float = 0.0
    saturate: bool = False
    allow_unstable: bool = False

    def __post_init__(self) -> None:
        real_number(self.delay, "controller delay [s]", nonnegative=True)
        for name in ("saturate", "allow_unstable"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise InvalidInputError(f"controller {name} should be True or False, got {getattr(self, name)!r}")

    @abc.abstractmethod
    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation) -> tuple[int, np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
        """``(kind_code, gains (T-1, n, 2n), kp (n,), kd (n,))``."""

    def rest_gain(self, arm: Arm, q: ArrayLike) -> np.ndarray:
        """The continuous-time feedback ``δτ = -K δx`` that the controller applies while holding
        ``q`` at rest, shape ``(n, 2n)``: with `sfcore.linearization.closed_loop`, the closed loop
        whose N and Gramian go beside the open loop's (delay and saturation left out).
        """
        return self._rest_gain(arm, posture_terms(arm, q))

    def rest_gain_from(self, arm: Arm, terms: PostureTerms) -> np.ndarray:
        """`rest_gain` from the posture's terms, for a caller that has them (the planner)."""
        return self._rest_gain(arm, terms)

    def _rest_gain(self, arm: Arm, terms: PostureTerms) -> np.ndarray:
        return np.zeros((arm.n, 2 * arm.n))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: the kind and its parameters."""
        out: dict[str, Any] = {"kind": self.kind}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            out[name] = np.asarray(value).tolist() if isinstance(value, np.ndarray) else value
        return out

    def describe(self) -> str:
        """One line, e.g. ``computed_torque (2 Hz, damping 1)``."""
        return self.kind

    def delay_steps(self, dt: float) -> int:
        """The delay in control periods; `InvalidInputError` unless it is a whole number of ``dt``."""
        steps = self.delay / dt
        if steps > MAX_DELAY_STEPS:  # the stability check and the prediction stack d + 1 states
            raise InvalidInputError(f"controller delay {self.delay} s is {steps:.3g} control periods of {dt} s; "
                                    f"at most {MAX_DELAY_STEPS}")
        whole = int(round(steps))
        if abs(steps - whole) > 1e-9 * max(1.0, steps):
            raise InvalidInputError(f"controller delay {self.delay} s should be a whole number of control periods "
                                    f"(dt = {dt} s), e.g. {max(whole, 1) * dt:g} s")
        return whole

    def law(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None = None) -> FeedbackLaw:
        """Compile the controller for ``trajectory`` on ``arm``; checks it first.

        Args:
            arm: The arm.
            trajectory: The nominal.
            lin: Its linearisation, if the caller has it (the prediction does).

        Raises:
            InvalidInputError: Gains of the wrong length, negative or not finite; a delay that
                is not a whole number of control periods.
            UnstableControllerError: The closed loop at the start posture is unstable (unless
                ``allow_unstable``).
        """
        delay = self.delay_steps(trajectory.dt)
        if self.kind == "feedforward" and delay:
            raise InvalidInputError("a feed-forward controller has no feedback to delay: give delay = 0, or a "
                                    "feedback kind ('pd', 'computed_torque', 'lqr')")
        self._check_lengths(arm.n)
        steps = max(trajectory.n_samples - 1, 1)
        if lin is None and self.kind != "feedforward":
            lin = Linearisation.along(arm, trajectory.q[:steps], trajectory.v[:steps], trajectory.tau[:steps],
                                      trajectory.dt)
        kind_code, gains, kp, kd = self._gains(arm, trajectory, lin)  # type: ignore[arg-type]
        if kind_code != NO_FEEDBACK:
            assert lin is not None
            self._check_stability(lin.A[0], lin.B[0], gains[0], delay)
        limits = arm.effort_limits.copy()
        limits[~(limits > 0)] = np.inf
        tau_id = np.zeros((0, arm.n))
        if kind_code == COMPUTED_TORQUE:
            tau_id = rnea_batch(arm.dynamics, np.ascontiguousarray(trajectory.q), np.ascontiguousarray(trajectory.v),
                                np.ascontiguousarray(trajectory.a), np.empty_like(trajectory.q))
        return FeedbackLaw(self, gains, delay, limits, bool(self.saturate), kind_code, kp, kd, tau_id)

    def check_at_rest(self, arm: Arm, q0: ArrayLike, dt: float) -> None:
        """Check the controller before any work: lengths, delay, and its stability while holding
        ``q0`` at rest (gravity compensated), the start of every motion from there.
        """
        q0 = arm.check_q(q0)
        # one second held: long enough for LQR's finite-horizon gain at the start to be its stationary one
        hold = _holding(arm, q0, dt, samples=int(round(1.0 / dt)) + 1)
        self.law(arm, hold)

    def _check_lengths(self, n: int) -> None:  # noqa: B027 - a hook: only kinds with per-joint gains check
        """Per-joint gains against ``n``; subclasses check theirs."""

    def _check_stability(self, a_mat: np.ndarray, b_mat: np.ndarray, gain: np.ndarray, delay: int) -> None:
        radius, eig = closed_loop_spectral_radius(a_mat, b_mat, gain, delay)
        if radius <= STABILITY_MARGIN:
            return
        text = (f"the {self.describe()} closed loop linearised at the start posture is unstable: eigenvalue "
                f"{eig:.6g} (|λ| = {radius:.6g} > 1) of its discrete step")
        if not self.allow_unstable:
            raise UnstableControllerError(f"{text}. Lower the gains or the delay (or raise the damping), or pass "
                                          f"allow_unstable=True to run it anyway")
        warnings.warn(text, ControllerWarning, stacklevel=4)


@dataclass(frozen=True)
class FeedForward(Controller):
    """No feedback: the trajectory's torque played back, as in the paper (the default)."""

    kind: ClassVar[str] = "feedforward"

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        steps = max(trajectory.n_samples - 1, 1)
        return NO_FEEDBACK, np.zeros((steps, arm.n, 2 * arm.n)), np.zeros(arm.n), np.zeros(arm.n)


@dataclass(frozen=True)
class PD(Controller):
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

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        n, steps = arm.n, max(trajectory.n_samples - 1, 1)
        gain = np.hstack([np.diag(per_joint(self.kp, "pd kp", n)), np.diag(per_joint(self.kd, "pd kd", n))])
        return LINEAR, np.broadcast_to(gain, (steps, n, 2 * n)).copy(), np.zeros(n), np.zeros(n)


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

    def describe(self) -> str:
        """``computed_torque (2 Hz, damping 1)``."""
        return f"computed_torque ({self.frequency_hz:g} Hz, damping {self.damping:g})"

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        assert lin is not None
        omega = 2 * np.pi * float(self.frequency_hz)
        kp = np.full(arm.n, omega**2)
        kd = np.full(arm.n, 2 * float(self.damping) * omega)
        # δu = ∂RNEA/∂q δq + ∂RNEA/∂v δv - M (K_p δq + K_d δv), and ∂RNEA/∂(q, v) = -M ∂q̈/∂(q, v)
        mass = fixed_order.inverse(lin.m_inv)  # not BLAS: the best motion's optimiser amplifies a last bit
        gains = np.concatenate([fixed_order.matmul(mass, lin.da_dq + np.diag(kp)),
                                fixed_order.matmul(mass, lin.da_dv + np.diag(kd))], axis=2)
        return COMPUTED_TORQUE, gains, kp, kd


@dataclass(frozen=True)
class LQR(Controller):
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

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None) -> tuple[int, np.ndarray,
                                                                                           np.ndarray, np.ndarray]:
        assert lin is not None
        q_diag, r_diag = self._weights(arm.n)
        return LINEAR, riccati_gains(lin.A, lin.B, np.diag(q_diag), np.diag(r_diag)), np.zeros(arm.n), np.zeros(arm.n)


def make_controller(kind: str = "feedforward", **options: Any) -> Controller:
    """A controller by kind name (``controller.kind`` of a config) and its options."""
    classes: dict[str, type[Controller]] = {"feedforward": FeedForward, "pd": PD, "computed_torque": ComputedTorque,
                                            "lqr": LQR}
    if not isinstance(kind, str) or kind not in classes:
        raise InvalidInputError(f"controller kind should be one of {CONTROLLER_KINDS}, got {kind!r}")
    cls = classes[kind]
    unknown = sorted(set(options) - set(cls.__dataclass_fields__))
    if unknown:
        raise InvalidInputError(f"controller '{kind}' takes {sorted(cls.__dataclass_fields__)}, not {unknown}")
    return cls(**options)


def _holding(arm: Arm, q0: np.ndarray, dt: float, samples: int = 3) -> Trajectory:
    """A trajectory that holds ``q0`` at rest against gravity (for checks at the start posture)."""
    n = arm.n
    tau = np.tile(arm.gravity(q0), (samples, 1))
    p = np.tile(arm.position(q0), (samples, 1))
    return Trajectory(dt * np.arange(samples), np.tile(q0, (samples, 1)), np.zeros((samples, n)),
                      np.zeros((samples, n)), tau, p, np.zeros_like(p), dt, "hold")


def holding_trajectory(arm: Arm, q0: ArrayLike, duration: float, dt: float = 1e-3) -> Trajectory:
    """The arm held at rest at ``q0`` for ``duration`` [s] by the gravity torque ``g(q0)``."""
    q0 = arm.check_q(q0)
    dt = real_number(dt, "dt", positive=True)
    samples = int(round(bounded_duration(duration, "duration", dt) / dt)) + 1
    return _holding(arm, q0, dt, samples)


__all__ = ["CONTROLLER_KINDS", "PD", "ComputedTorque", "Controller", "FeedForward", "LQR",
           "holding_trajectory", "make_controller", "riccati_gains"]
