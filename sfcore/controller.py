"""What a controller is: the interface the Monte Carlo and the prediction ask a feedback law
through (they never ask which kind it is), and the registry of its kinds by name.

A law is a frozen dataclass subclassing `Controller` with a ``kind`` name. A law that is linear
state feedback around the nominal, ``δu_k = -K_k δx_{k-d}``, subclasses `LinearFeedback` and
gives its gains (`LinearFeedback.feedback_gains`); the compiled Monte Carlo then runs it as it
runs PD and LQR. `sfcore.control` has the built-in laws; each subclass with a ``kind`` is found
by `make_controller` (`CONTROLLER_CLASSES`).
"""

from __future__ import annotations

import abc
import dataclasses
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .arguments import real_number
from .exceptions import ControllerWarning, InvalidInputError, UnstableControllerError
from .feedback import COMPUTED_TORQUE, LINEAR, NO_FEEDBACK, FeedbackLaw
from .inverse_dynamics import rnea_batch
from .linearization import Linearisation, PostureTerms, closed_loop_spectral_radius, posture_terms
from .model import Arm
from .trajectory import Trajectory

#: Spectral radius above which a closed loop counts as unstable (1 is marginal: an undamped loop).
STABILITY_MARGIN = 1.0 + 1e-9
#: The longest feedback delay in control periods (0.1 s at 1 ms): the stability check and the
#: prediction stack the ``d + 1`` delayed states, an eigenproblem of size ``2 n (d + 1)``.
MAX_DELAY_STEPS = 100
#: Where a closed loop has forgotten an error (`Controller.memory_steps`): its transition's norm.
FORGOTTEN = 1e-8
#: Every controller class with a ``kind``, by kind: `make_controller` builds from it.
CONTROLLER_CLASSES: dict[str, type[Controller]] = {}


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
    #: It feeds the measured state back (False: the torque played back, `sfcore.control.FeedForward`).
    feeds_back: ClassVar[bool] = True
    #: The law at a sample depends on the motion after it (LQR's Riccati recursion runs back from
    #: the end), so a prediction up to the hit must still be given the whole motion.
    looks_ahead: ClassVar[bool] = False
    delay: float = 0.0
    saturate: bool = False
    allow_unstable: bool = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if isinstance(cls.__dict__.get("kind"), str):
            CONTROLLER_CLASSES[cls.kind] = cls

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
        for name in (f.name for f in dataclasses.fields(self)):  # its parameters, not its class's flags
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

    def memory_steps(self, dt: float) -> int | None:
        """How many control periods the linearised closed loop remembers an error for, whatever
        the motion: after that many steps the error's transition has fallen below `FORGOTTEN` of
        its start, so a covariance predicted from zero that many steps before a sample differs
        from the whole motion's by about `FORGOTTEN` squared of the covariance then (the best
        motion's objective starts there, `sfcore.planning.motion_objective`). None (the default)
        where that depends on the motion, or where nothing is fed back.
        """
        return None

    def cancelled_error_gains(self, n: int, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the law cancels the linearised arm, so that every joint's error steps alone as
        ``δq̈ = -K_p δq - K_d δv + M⁻¹ w`` whatever the motion (computed torque without a delay):
        ``(K_p, K_d)``, each shape ``(n,)`` [1/s^2, 1/s]. The prediction then propagates that
        structure (`sfcore.covariance.computed_torque_covariance`) instead of the general closed
        loop, a few times faster, with no ABA derivatives. None (the default) otherwise. A kind
        that changes computed torque's command must override it.
        """
        return None

    def law(self, arm: Arm, trajectory: Trajectory, lin: Linearisation | None = None,
            reference_torque: bool = True) -> FeedbackLaw:
        """Compile the controller for ``trajectory`` on ``arm``; checks it first.

        Args:
            arm: The arm.
            trajectory: The nominal.
            lin: Its linearisation, if the caller has it (the prediction does).
            reference_torque: Compute computed torque's RNEA along the nominal (``tau_id``), which
                only the Monte Carlo's command needs; the prediction, which needs the gains alone,
                skips it (an RNEA per sample, a sixth of a computed-torque prediction's work).

        Raises:
            InvalidInputError: Gains of the wrong length, negative or not finite; a delay that
                is not a whole number of control periods.
            UnstableControllerError: The closed loop at the start posture is unstable (unless
                ``allow_unstable``).
        """
        delay = self.delay_steps(trajectory.dt)
        if not self.feeds_back and delay:
            raise InvalidInputError("a feed-forward controller has no feedback to delay: give delay = 0, or a "
                                    "feedback kind ('pd', 'computed_torque', 'lqr')")
        self._check_lengths(arm.n)
        steps = max(trajectory.n_samples - 1, 1)
        if lin is None and self.feeds_back:
            lin = Linearisation.along(arm, trajectory.q[:steps], trajectory.v[:steps], trajectory.tau[:steps],
                                      trajectory.dt)
        kind_code, gains, kp, kd = self._gains(arm, trajectory, lin)  # type: ignore[arg-type]
        if kind_code != NO_FEEDBACK:
            assert lin is not None
            self._check_stability(lin.A[0], lin.B[0], gains[0], delay)
        limits = arm.effort_limits.copy()
        limits[~(limits > 0)] = np.inf
        tau_id = np.zeros((0, arm.n))
        if kind_code == COMPUTED_TORQUE and reference_torque:
            tau_id = rnea_batch(arm.dynamics, np.ascontiguousarray(trajectory.q), np.ascontiguousarray(trajectory.v),
                                np.ascontiguousarray(trajectory.a), np.empty_like(trajectory.q))
        return FeedbackLaw(self, gains, delay, limits, bool(self.saturate), kind_code, kp, kd, tau_id)

    def check_at_rest(self, arm: Arm, q0: ArrayLike, dt: float) -> None:
        """Check the controller before any work: lengths, delay, and its stability while holding
        ``q0`` at rest (gravity compensated), the start of every motion from there.
        """
        q0 = arm.check_q(q0)
        # one second held: long enough for LQR's finite-horizon gain at the start to be its stationary one
        self.law(arm, holding(arm, q0, dt, samples=int(round(1.0 / dt)) + 1))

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
class LinearFeedback(Controller):
    """A law that is linear state feedback around the nominal, ``u_k = -K_j (x_j - x_ref,j)``
    with ``j = k - d``: a subclass gives ``K`` (`feedback_gains`), and the compiled Monte Carlo
    and the prediction run it (PD and LQR are two).
    """

    @abc.abstractmethod
    def feedback_gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation) -> np.ndarray:
        """``K_k`` at every step, shape ``(T - 1, n, 2n)`` [N m/rad, N m s/rad], from the nominal
        and its linearisation ``lin``.
        """

    def _gains(self, arm: Arm, trajectory: Trajectory, lin: Linearisation) -> tuple[int, np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
        gains = np.asarray(self.feedback_gains(arm, trajectory, lin), dtype=float)
        steps = max(trajectory.n_samples - 1, 1)
        if gains.shape != (steps, arm.n, 2 * arm.n) or not np.all(np.isfinite(gains)):
            raise InvalidInputError(f"{self.kind}: feedback_gains should be finite, shape ({steps}, {arm.n}, "
                                    f"{2 * arm.n}), got shape {gains.shape}")
        return LINEAR, gains, np.zeros(arm.n), np.zeros(arm.n)


def holding(arm: Arm, q0: np.ndarray, dt: float, samples: int = 3) -> Trajectory:
    """A trajectory that holds ``q0`` at rest against gravity (for checks at the start posture)."""
    n = arm.n
    tau = np.tile(arm.gravity(q0), (samples, 1))
    p = np.tile(arm.position(q0), (samples, 1))
    return Trajectory(dt * np.arange(samples), np.tile(q0, (samples, 1)), np.zeros((samples, n)),
                      np.zeros((samples, n)), tau, p, np.zeros_like(p), dt, "hold")


def make_controller(kind: str = "feedforward", **options: Any) -> Controller:
    """A controller by kind name (``controller.kind`` of a config) and its options: any subclass
    with a ``kind`` (the built-in ones are `sfcore.control`'s, imported with sfcore).
    """
    if not isinstance(kind, str) or kind not in CONTROLLER_CLASSES:
        raise InvalidInputError(f"controller kind should be one of {tuple(CONTROLLER_CLASSES)}, got {kind!r}")
    cls = CONTROLLER_CLASSES[kind]
    unknown = sorted(set(options) - set(cls.__dataclass_fields__))
    if unknown:
        raise InvalidInputError(f"controller '{kind}' takes {sorted(cls.__dataclass_fields__)}, not {unknown}")
    return cls(**options)


__all__ = ["CONTROLLER_CLASSES", "Controller", "LinearFeedback", "MAX_DELAY_STEPS", "STABILITY_MARGIN", "holding",
           "make_controller"]
