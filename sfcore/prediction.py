"""Predict the end-point error instead of sampling it.

Three tools, each checked against Monte Carlo in ``tests/test_prediction.py``:

- `propagate_covariance`: the state covariance of the noisy feed-forward motion, propagated
  along the nominal trajectory with the simulator's own discretisation (semi-implicit Euler,
  noise held over each period), linearised at every step with the ABA derivatives
  (``method="linear"``; compiled in `sfcore.aba_derivatives`, checked against Pinocchio's), or
  with sigma points through the nonlinear dynamics (``method="unscented"``), which also
  captures the bending of the error cloud.
- `predicted_hit_probability`: the probability that the path passes within the hit radius.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtr  # the normal CDF; scipy.stats would add 0.4 s to every import

from .aba_derivatives import aba_derivatives_batch, rnea_derivatives_batch
from .arguments import check_fits_in_memory, choice, real_number
from .control import STABILITY_MARGIN, Controller, FeedForward
from .covariance import closed_loop_covariance, computed_torque_covariance, open_loop_covariance
from .display import shape, summary
from .exceptions import InvalidInputError
from .integration import hold_factor
from .linearization import Linearisation
from .model import Arm
from .noise import NoiseModel, noise_terms
from .trajectory import Trajectory

METHODS = ("linear", "unscented")


@dataclass(frozen=True, eq=False)
class ErrorPrediction:
    """Predicted end-point error along a nominal trajectory.

    Attributes:
        t: Sample times, shape ``(T,)`` [s].
        mean: Predicted mean error ``E[p] - p_nominal``, shape ``(T, m)`` [m] (zero for
            ``"linear"``).
        covariance: Predicted end-point covariance ``Σ_p``, shape ``(T, m, m)`` [m^2].
        state_covariance: Covariance of ``(q, v)``, shape ``(T, 2n, 2n)`` [rad^2, rad^2/s, rad^2/s^2].
        method: ``"linear"`` or ``"unscented"``.
        controller: The controller the prediction includes (`Controller.describe`).
    """

    t: np.ndarray
    mean: np.ndarray
    covariance: np.ndarray
    state_covariance: np.ndarray
    method: str
    controller: str = "feedforward"

    def __repr__(self) -> str:
        return self.format()

    def format(self) -> str:
        """A few lines: the method, the samples, the principal spreads at the end."""
        major, minor, _ = self.principal()
        end = f"major std {1e3 * major[-1]:.3f} mm, minor std {1e3 * minor[-1]:.3f} mm"
        return summary(f"ErrorPrediction ({self.method}, {self.controller}): {self.t.shape[0]} samples, "
                       f"{self.t[-1]:.3f} s",
                       [("covariance", shape(self.covariance, "m^2")), ("at the end", end)]).text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: times [s] and the principal standard deviations [mm] at each sample."""
        major, minor, _ = self.principal()
        return {"method": self.method, "controller": self.controller, "t_s": self.t.tolist(),
                "std_major_mm": (1e3 * major).tolist(), "std_minor_mm": (1e3 * minor).tolist()}

    def principal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Principal standard deviations and axis at every sample.

        Returns:
            ``(std_major (T,), std_minor (T,), axis (T, m))`` [m, m, unit].
        """
        eigval, eigvec = np.linalg.eigh(self.covariance)
        eigval = np.maximum(eigval, 0.0)
        return np.sqrt(eigval[:, -1]), np.sqrt(eigval[:, 0]), eigvec[:, :, -1]


def propagate_covariance(
    arm: Arm,
    trajectory: Trajectory,
    noise_variance: float | np.ndarray | None = None,
    *,
    period: float | None = None,
    method: str = "linear",
    kappa: float = -1.5,
    controller: Controller | None = None,
    noise: NoiseModel | None = None,
) -> ErrorPrediction:
    """Predict the end-point covariance along a trajectory played back under torque noise.

    The model is exactly the simulator's (`sfcore.monte_carlo` with the Euler integrator):
    ``v_{k+1} = v_k + dt a(q_k, v_k, tau_k + w)``, ``q_{k+1} = q_k + dt v_{k+1}``, with ``w``
    Gaussian of variance ``noise_variance`` drawn at the start of each noise period and held. The
    state is augmented with the held noise, so that its correlation with the state within a
    period is kept.

    ``method="linear"`` propagates ``P_{k+1} = F_k P_k F_k^T`` with ``F_k`` the Jacobian of one
    step at the nominal state (ABA derivatives) and maps ``Σ_p = J P_q J^T``. It is exact to
    first order: it gets the principal axis and its variance, but misses the spread across the
    axis that comes from the curvature of the error cloud once the error is large.
    ``method="unscented"`` pushes ``6n + 1`` sigma points of ``(q, v, w)`` through the nonlinear
    steps and the forward kinematics for each period, so the mean shift and the curvature of
    the cloud enter ``Σ_p`` to second order.

    Args:
        arm: The arm.
        trajectory: The nominal motion.
        noise_variance: Variance per joint, scalar or shape ``(n,)`` [N^2 m^2] (or give ``noise``).
        period: Noise period [s], a whole multiple of ``dt``; default ``dt``.
        method: ``"linear"`` or ``"unscented"``.
        kappa: κ of the sigma points (``"unscented"``): weight ``κ / (L + κ)`` on the mean and
            spread ``sqrt(L + κ)``, ``L = 3n``. The default -1.5 was chosen on the SR-402DD's
            section III-B line and section V motions against 2000-trial Monte Carlo (κ = 0
            overestimates the spread across the principal axis by up to 67 %, Julier's
            κ = 3 - L underestimates it by up to 50 %); ``sfcore predict`` checks it on
            further cases.
        controller: The feedback that executes the motion (`sfcore.control`), as in
            `sfcore.monte_carlo`. Under feedback the step is ``x_{k+1} = A_k x_k + B_k (w_k - K_j
            x_j)`` with ``j = k - d``, ``K_j`` the law's linearisation (`FeedbackLaw.gains`), and
            the state is augmented with the ``d`` delayed states; ``method="linear"`` only. The
            prediction ignores saturation (it is linear).
        noise: The noise model instead of ``noise_variance``: any `sfcore.NoiseModel` that gives
            its `floor_variance` (a `GaussianNoise`); one that `depends_on_command` (a
            `SignalDependentNoise`) has the variance ``σ0² + c² τ²`` (``c`` its `command_share`), evaluated on the
            nominal torque (plus, under feedback, the feedback torque's predicted variance; see
            `sfcore.covariance.closed_loop_covariance` for what that neglects); ``"linear"`` only.
    """
    method = choice(method, "method", METHODS)
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError(f"trajectory should be a sfcore.Trajectory, got {type(trajectory).__name__}")
    if trajectory.q.shape[1] != arm.n:
        raise InvalidInputError(f"the trajectory has n = {trajectory.q.shape[1]} joints, the arm n = {arm.n}")
    variance, fraction = noise_terms(arm.n, noise_variance, noise)
    if fraction is not None and method != "linear":
        raise InvalidInputError(f"method='{method}' predicts constant noise only; for signal-dependent noise use "
                                "method='linear'")
    kappa = real_number(kappa, "kappa")
    dt = trajectory.dt
    n, samples = arm.n, trajectory.n_samples
    # the state covariance along the motion (T, 2n, 2n), the linearisation's A and B and the
    # derivatives (about three more of its size)
    check_fits_in_memory(4 * 8 * samples * (2 * n) ** 2 + 8 * samples * arm.m**2,
                         f"propagate_covariance: {samples} samples of a {2 * n}-dimensional state covariance",
                         "predict a shorter trajectory, or a coarser one (a larger dt)")
    hold = hold_factor(dt, dt if period is None else real_number(period, "period", positive=True))
    if controller is not None and not isinstance(controller, Controller):
        raise InvalidInputError(f"controller should be a sfcore.control.Controller, got {type(controller).__name__}")
    if controller is not None and not controller.feeds_back:
        controller.law(arm, trajectory)  # its options checked; the prediction ignores saturation
    elif controller is not None:
        if method != "linear":
            raise InvalidInputError(f"method='{method}' predicts the feed-forward playback only; under the "
                                    f"{controller.kind} controller use method='linear'")
        return _propagate_closed_loop(arm, trajectory, variance, hold, controller, fraction)
    if fraction is not None:  # the feed-forward playback, its noise following the nominal torque
        return _propagate_closed_loop(arm, trajectory, variance, hold, FeedForward(), fraction)
    if method == "linear":
        return _propagate_linear(arm, trajectory, variance, hold)
    if not 3 * arm.n + kappa > 0:
        raise InvalidInputError(f"kappa must exceed -3n = {-3 * arm.n}, got {kappa}")
    return _propagate_unscented(arm, trajectory, variance, hold, kappa)


def _propagate_linear(arm: Arm, trajectory: Trajectory, variance: np.ndarray, hold: int) -> ErrorPrediction:
    samples, dt = trajectory.n_samples, trajectory.dt
    last = max(samples - 1, 1)  # the derivatives at every sample but the last (none is stepped from it)
    # the compiled derivatives (sfcore.aba_derivatives, equal to Pinocchio's computeABADerivatives
    # to 1e-12): one call for all samples instead of one Python call to Pinocchio per sample, on
    # the arm's threads (its num_threads, as the Monte Carlo uses)
    da_dq, da_dv, m_inv = aba_derivatives_batch(arm.dynamics, trajectory.q[:last], trajectory.v[:last],
                                                trajectory.tau[:last], threads=arm.num_threads)
    jac = arm.chain.jacobians(trajectory.q, arm.axes_index)
    state_cov, out_cov = open_loop_covariance(da_dq, da_dv, m_inv, jac, variance, hold, dt, samples)
    return ErrorPrediction(trajectory.t, np.zeros((samples, arm.m)), out_cov, state_cov, "linear")


def _propagate_closed_loop(arm: Arm, trajectory: Trajectory, variance: np.ndarray, hold: int,
                           controller: Controller, fraction: np.ndarray | None = None) -> ErrorPrediction:
    cancelled = cancelling_gains(controller, arm.n, trajectory.dt)
    if cancelled is not None:
        return _propagate_cancelled(arm, trajectory, variance, hold, controller, cancelled, fraction)
    samples, last = trajectory.n_samples, max(trajectory.n_samples - 1, 1)
    lin = Linearisation.along(arm, trajectory.q[:last], trajectory.v[:last], trajectory.tau[:last], trajectory.dt)
    law = controller.law(arm, trajectory, lin, reference_torque=False)  # the gains alone
    jac = arm.chain.jacobians(trajectory.q, arm.axes_index)
    signal = fraction is not None
    state_cov, out_cov, _ = closed_loop_covariance(lin.A, lin.B, law.gains, law.delay_steps, np.sqrt(variance),
                                                np.zeros(arm.n) if fraction is None else fraction,
                                                np.ascontiguousarray(trajectory.tau), signal, hold, samples, jac)
    return ErrorPrediction(trajectory.t, np.zeros((samples, arm.m)), out_cov, state_cov, "linear",
                           controller.describe())


def cancelling_gains(controller: Controller, n: int, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The gains ``(K_p, K_d)`` ``(n,)`` each of a loop that cancels the arm
    (`Controller.cancelled_error_gains`) whose every joint's error step ``[[1 - dt² K_p, dt - dt² K_d],
    [-dt K_p, 1 - dt K_d]]`` is within `STABILITY_MARGIN`: the loops predicted by the error's own
    structure (`computed_torque_covariance`); None for every other (the general recursion, whose
    law reports an unstable loop).
    """
    gains = controller.cancelled_error_gains(n, dt)
    if gains is None:
        return None
    steps = np.array([[[1 - dt * dt * p, dt - dt * dt * d], [-dt * p, 1 - dt * d]] for p, d in zip(*gains)])
    return gains if bool(np.abs(np.linalg.eigvals(steps)).max() <= STABILITY_MARGIN) else None


def _propagate_cancelled(arm: Arm, trajectory: Trajectory, variance: np.ndarray, hold: int, controller: Controller,
                         gains: tuple[np.ndarray, np.ndarray], fraction: np.ndarray | None) -> ErrorPrediction:
    """`_propagate_closed_loop` for a law that cancels the arm (`Controller.cancelled_error_gains`):
    the inverse dynamics' derivatives at the nominal's own accelerations (what computed torque's
    command is linearised at), and the error's own structure (`computed_torque_covariance`).
    """
    samples, last = trajectory.n_samples, max(trajectory.n_samples - 1, 1)
    signal = fraction is not None
    dtau_dq, dtau_dv, mass, m_inv = rnea_derivatives_batch(arm.dynamics, trajectory.q[:last], trajectory.v[:last],
                                                           trajectory.a[:last], threads=arm.num_threads,
                                                           velocity_terms=signal)
    jac = arm.chain.jacobians(trajectory.q, arm.axes_index)
    share = np.zeros(arm.n) if fraction is None else fraction
    state_cov, out_cov = computed_torque_covariance(mass, m_inv, dtau_dq, dtau_dv, *gains, trajectory.dt,
                                                    np.sqrt(variance), share, np.ascontiguousarray(trajectory.tau),
                                                    signal, hold, samples, jac)
    return ErrorPrediction(trajectory.t, np.zeros((samples, arm.m)), out_cov, state_cov, "linear",
                           controller.describe())


def _sqrt_psd(cov: np.ndarray) -> np.ndarray:
    eigval, eigvec = np.linalg.eigh(0.5 * (cov + cov.T))
    return eigvec * np.sqrt(np.maximum(eigval, 0.0))


def _propagate_unscented(arm: Arm, trajectory: Trajectory, variance: np.ndarray, hold: int,
                         kappa: float) -> ErrorPrediction:
    n, m, samples, dt = arm.n, arm.m, trajectory.n_samples, trajectory.dt
    dim = 3 * n
    # Julier's sigma points: the mean, and the mean ± sqrt(L + κ) columns of a square root.
    spread = np.sqrt(dim + kappa)
    offsets = spread * np.vstack([np.zeros(dim), np.eye(dim), -np.eye(dim)])  # (2L + 1, L)
    weights = np.full(2 * dim + 1, 0.5 / (dim + kappa))
    weights[0] = kappa / (dim + kappa)

    def stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean = weights @ x
        centred = x - mean
        return mean, (weights[:, None] * centred).T @ centred

    mean_x = np.concatenate([trajectory.q[0], trajectory.v[0]])
    cov_x = np.zeros((2 * n, 2 * n))
    mean_p = np.empty((samples, m))
    cov_p = np.empty((samples, m, m))
    state_cov = np.empty((samples, 2 * n, 2 * n))
    mean_p[0], cov_p[0], state_cov[0] = trajectory.p[0], 0.0, 0.0
    k = 0
    while k < samples - 1:
        cov_aug = np.zeros((dim, dim))
        cov_aug[:2 * n, :2 * n] = cov_x
        cov_aug[2 * n:, 2 * n:] = np.diag(variance)
        points = np.concatenate([mean_x, np.zeros(n)]) + offsets @ _sqrt_psd(cov_aug).T
        q, v, w = points[:, :n].copy(), points[:, n:2 * n].copy(), points[:, 2 * n:]
        for _ in range(min(hold, samples - 1 - k)):
            tau = trajectory.tau[k] + w
            v += dt * arm.forward_dynamics_batch(q, v, tau, check=False, threads=1)
            q += dt * v
            k += 1
            mean_p[k], cov_p[k] = stats(arm.position_batch(q))
            mean_x, state_cov[k] = stats(np.hstack([q, v]))
        cov_x = state_cov[k]
    return ErrorPrediction(trajectory.t, mean_p - trajectory.p, cov_p, state_cov, "unscented")


def _normal_offset(trajectory: Trajectory, prediction: ErrorPrediction,
                   target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``(m-1,)`` and covariance ``(m-1, m-1)`` of the offset normal to the path where the
    nominal path passes the ball.
    """
    dist = np.linalg.norm(trajectory.p - target, axis=1)
    k = int(np.argmin(dist))
    tangent = trajectory.p_dot[k]
    if np.linalg.norm(tangent) < 1e-9:
        raise InvalidInputError("the nominal path is at rest where it passes the ball; no tangent")
    tangent = tangent / np.linalg.norm(tangent)
    m = tangent.size
    basis = np.linalg.svd(np.eye(m) - np.outer(tangent, tangent))[0][:, : m - 1]  # normal basis (m, m-1)
    offset = basis.T @ (trajectory.p[k] + prediction.mean[k] - target)
    return offset, basis.T @ prediction.covariance[k] @ basis


def predicted_mean_angle(trajectory: Trajectory, prediction: ErrorPrediction, until: float) -> float:
    """Mean angle [deg] between the predicted error's principal axis and the path's tangent, over
    the moving samples up to ``until`` [s]: under a controller, the closed loop's counterpart of
    u_N1's angle (`sfcore.statistics.mean_tangent_angle`); NaN when no sample moves.
    """
    keep = (trajectory.t <= until + 1e-12) & (np.linalg.norm(trajectory.p_dot, axis=1) > 1e-9)
    keep[0] = False  # the start: no error yet, its axis is rounding
    if not keep.any():
        return float("nan")
    axis = prediction.principal()[2][keep]
    tangent = trajectory.p_dot[keep] / np.linalg.norm(trajectory.p_dot[keep], axis=1, keepdims=True)
    cosine = np.minimum(1.0, np.abs(np.sum(axis * tangent, axis=1)))
    return float(np.mean(np.degrees(np.arccos(cosine))))


def normal_spread(trajectory: Trajectory, prediction: ErrorPrediction, target: ArrayLike) -> float:
    """The predicted error's root-mean-square spread across the path where the nominal passes
    ``target`` [m]: ``sqrt(trace(N^T Σ_p N))``, what r95 scales with while the error is linear.

    Raises:
        InvalidInputError: The nominal is at rest there (no tangent).
    """
    _, cov = _normal_offset(trajectory, prediction, np.asarray(target, dtype=float))
    return float(np.sqrt(max(float(np.trace(cov)), 0.0)))


def normal_covariance(trajectory: Trajectory, prediction: ErrorPrediction, target: ArrayLike) -> np.ndarray:
    """The predicted covariance of the error across the path where the nominal passes
    ``target``, shape ``(m - 1, m - 1)`` [m^2] (the principal axes of what decides a hit).

    Raises:
        InvalidInputError: The nominal is at rest there (no tangent).
    """
    return _normal_offset(trajectory, prediction, np.asarray(target, dtype=float))[1]




def predicted_miss_probability(
    trajectory: Trajectory,
    prediction: ErrorPrediction,
    target: ArrayLike,
    radius: float,
    samples: int = 200_000,
    seed: int = 0,
) -> float:
    """``1 -`` `predicted_hit_probability`, computed without cancellation when the hit is
    nearly certain (planar arms), so that it can rank gains that all hit.
    """
    target = np.asarray(target, dtype=float)
    offset, cov = _normal_offset(trajectory, prediction, target)
    if offset.size == 0:
        return 0.0
    if offset.size == 1:
        sigma = float(np.sqrt(max(cov[0, 0], 1e-30)))
        return float(ndtr(-(radius - offset[0]) / sigma) + ndtr((-radius - offset[0]) / sigma))
    draws = np.random.default_rng(seed).multivariate_normal(offset, cov, size=samples, method="eigh")
    return float(np.mean(np.linalg.norm(draws, axis=1) >= radius))


def predicted_hit_probability(
    trajectory: Trajectory,
    prediction: ErrorPrediction,
    target: ArrayLike,
    radius: float,
    samples: int = 200_000,
    seed: int = 0,
) -> float:
    """Probability that the noisy end point passes within ``radius`` of ``target``.

    The estimate: where the nominal path comes closest to the ball, the perturbed path crosses
    the ball's neighbourhood with a normal offset ``N^T (p + e - p_h)``, ``N`` an orthonormal
    basis normal to the path tangent and ``e ~ N(mean, Σ_p)`` the predicted error there. The
    error along the path only shifts *when* the ball is passed, not *whether*: that is why a
    motion whose error runs along the path hits. The hit probability is the Gaussian
    probability that the normal offset is shorter than the radius: closed form for a planar
    arm (one normal direction), a fixed-seed quadrature by sampling for a 3-D arm (two).
    It neglects the non-Gaussian tails of a large, bent error cloud; ``sfcore predict`` prints
    how far it is from Monte Carlo.

    Args:
        trajectory: The nominal motion.
        prediction: Its predicted error (`propagate_covariance`).
        target: Ball centre, shape ``(m,)`` [m].
        radius: Hit radius [m].
        samples: Samples of the 2-D Gaussian for a 3-D arm.
        seed: Seed of those samples.
    """
    return 1.0 - predicted_miss_probability(trajectory, prediction, target, radius, samples, seed)
