r"""The paper's potential-field planner, eq. (14)-(18) with the gains of Table I.

A virtual force ``f_p = f_s + f_h + f_d`` acts on the end point:

$$
f_s = k_s \lVert p_h - p \rVert \operatorname{sgn}(u_{N1}^T (p_h - p))\, u_{N1}, \quad
f_h = k_h u_h, \quad f_d = -k_d \dot p
$$

and the joint torque is ``tau = J^T f_p`` (eq. 18), integrated through the arm's forward
dynamics at the control period. ``f_s`` pulls the end point along the singular vector, so the
path bends until ``u_N1`` is tangent to it; ``f_h`` has constant magnitude so that the end point
still arrives with speed. When the end point enters the target (``|p_h - p| < D_t / 2``) the
gains switch to the after-hit set (only damping), and the motion ends once ``|ṗ| < v_stop``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..arguments import as_vector, bounded_duration, choice, per_joint, real_number
from ..control import Controller
from ..controllability import error_direction, output_controllability_matrix
from ..exceptions import IKConvergenceError, InvalidInputError, PlanningError
from ..fixed_order import cholesky_into, cholesky_solve_into, product, product_transposed, symmetric_eigen
from ..gramian import output_gramian
from ..ik import solve_ik
from ..integration import euler_step, hold_factor
from ..linearization import closed_loop, linear_model, posture_terms
from ..model import Arm
from ..trajectory import Trajectory

#: Status values of a planned motion.
STATUS_OK = "ok"  # hit the target, then braked to rest
STATUS_NOT_REACHED = "not_reached"  # the time limit passed before the hit
STATUS_NOT_STOPPED = "not_stopped"  # hit, but still moving at the time limit
STATUS_JOINT_LIMIT = "joint_limit"  # a joint crossed its limit

#: Sources of the direction of f_s.
DIRECTIONS = ("N", "gramian", "propagated")


@dataclass(frozen=True)
class Gains:
    """One set of potential-field gains.

    Attributes:
        k_s: Singular-direction gain of eq. (15) [N/m].
        k_h: Magnitude of the attractive force of eq. (16) [N].
        k_d: End-point damping of eq. (17) [N s/m].
    """

    k_s: float
    k_h: float
    k_d: float

    def __post_init__(self) -> None:
        for name in ("k_s", "k_h", "k_d"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"gain {name}", nonnegative=True))


@dataclass(frozen=True)
class PlannerGains:
    """Gains before and after the hit; the default is the paper's Table I."""

    before: Gains = field(default_factory=lambda: Gains(35.0, 75.0, 30.0))
    after: Gains = field(default_factory=lambda: Gains(0.0, 0.0, 40.0))


#: Table I of the paper.
TABLE_I = PlannerGains()


def virtual_force(p: np.ndarray, p_dot: np.ndarray, target: np.ndarray, u1: np.ndarray,
                  gains: Gains) -> np.ndarray:
    """The virtual end-point force ``f_p = f_s + f_h + f_d`` of eq. (14)-(17), shape ``(m,)`` [N].

    ``sgn(0)`` is taken as +1: when ``u_N1`` is normal to the goal direction, ``f_s`` pushes
    along ``+u_N1`` (the sign convention of `sfcore.OutputControllability`). At the goal
    itself (``p = p_h``) both ``f_s`` and ``f_h`` vanish.

    Args:
        p: End point [m], shape ``(m,)``.
        p_dot: End-point velocity [m/s], shape ``(m,)``.
        target: Hitting point ``p_h`` [m], shape ``(m,)``.
        u1: Singular vector ``u_N1``, unit, shape ``(m,)``.
        gains: The gains in force.
    """
    to_goal = target - p
    dist = float(np.linalg.norm(to_goal))
    f_d = -gains.k_d * p_dot
    if dist == 0.0:
        return f_d
    sign = 1.0 if float(u1 @ to_goal) >= 0.0 else -1.0
    f_s = gains.k_s * dist * sign * u1
    f_h = gains.k_h * to_goal / dist
    return f_s + f_h + f_d


def plan_potential_field(
    arm: Arm,
    target: ArrayLike,
    start: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    *,
    gains: PlannerGains = TABLE_I,
    ball_diameter: float = 0.010,
    stop_speed: float = 0.005,
    dt: float = 1e-3,
    time_limit: float = 2.0,
    null_damping: float = 1.0,
    gravity_compensation: bool = True,
    block_normalized: bool = False,
    direction: str = "N",
    gramian_horizon: float = 0.1,
    noise_variance: float | np.ndarray = 1.0,
    noise_period: float | None = None,
    controller: Controller | None = None,
) -> Trajectory:
    """Plan a hitting motion with the potential field of eq. (14)-(18).

    The arm starts at rest at ``q0`` (or at the inverse-kinematics solution for ``start``,
    near ``arm.q_home``). At every control period it computes ``u_N1`` at the current posture,
    the virtual force, ``tau = J^T f_p`` (eq. 18) plus, for an arm under gravity, ``g(q)``
    (gravity compensation; zero for the horizontal reference arm), and for a redundant arm
    (n > m) a null-space damping ``-c (I - J^T J^{+T}) v`` that stops the self-motion without
    acting on the end point. The state advances with ``a = ABA(q, v, tau)``,
    ``v += dt a``, ``q += dt v`` (semi-implicit Euler, the simulator's default, so a noise-free
    playback retraces the plan exactly). Where the damping alone would decay faster than one
    control period (light wrists: ``dt max eig(M^-1 D) > 1``), the damping is taken at the step's
    end velocity instead, and the torque recorded is the one that does that.

    Statuses: ``"ok"`` (hit, then ``|ṗ| < stop_speed``), ``"not_reached"`` (no hit within
    ``time_limit``), ``"not_stopped"`` (hit, still moving at ``time_limit``), ``"joint_limit"``
    (a joint crossed its limit; the trajectory ends there). A failed status is never silent:
    check ``trajectory.status``, or call `require_ok`.

    Args:
        arm: The arm.
        target: Hitting point ``p_h``, shape ``(m,)`` [m].
        start: Start point ``p_0``, shape ``(m,)`` [m] (ignored if ``q0`` is given).
        q0: Start posture, shape ``(n,)``; default: IK of ``start`` from ``arm.q_home``.
        gains: Before- and after-hit gains; default Table I.
        ball_diameter: ``D_t`` [m]; the hit is ``|p_h - p| < D_t / 2``.
        stop_speed: End-point speed below which the motion ends after the hit [m/s].
        dt: Control period [s].
        time_limit: Longest motion [s].
        null_damping: ``c`` of the null-space damping [N m s/rad] (redundant arms).
        gravity_compensation: Add ``g(q)`` to the torque.
        block_normalized: Take ``u_N1`` from the block-normalised N (see
            `sfcore.controllability`).
        direction: Where the direction of ``f_s`` comes from: ``"N"`` (the paper: ``u_N1`` of
            eq. 7), ``"gramian"`` (principal direction of the output Gramian over
            ``gramian_horizon``) or ``"propagated"`` (principal axis of the end-point error
            covariance predicted along the motion so far, for noise of variance ``noise_variance``;
            ``u_N1`` until that covariance is non-zero). See `sfcore.prediction`.
        gramian_horizon: Horizon of the Gramian [s].
        noise_variance: Noise variance for ``"propagated"`` [N^2 m^2]; only its ratios between joints matter.
        noise_period: How long each noise sample is held, for ``"propagated"`` [s]: a whole
            multiple of ``dt``; default ``dt`` (a new sample every control period).
        controller: The feedback that will execute the motion (`sfcore.control`): the direction
            of ``f_s`` is then the closed loop's, with the controller's gain at the current
            posture as if at rest (`Controller.rest_gain`): ``u_N1`` of the closed loop's N,
            its Gramian's axis, or the covariance propagated through ``A - B K``. None: the
            paper's open loop.

    Raises:
        UnreachableError: The target or start is out of reach (found by inverse kinematics).
    """
    target = as_vector(target, "target", arm.m)
    ball_diameter = real_number(ball_diameter, "ball_diameter", positive=True)
    stop_speed = real_number(stop_speed, "stop_speed", positive=True)
    dt = real_number(dt, "dt", positive=True)
    time_limit = real_number(time_limit, "time_limit", positive=True)
    null_damping = real_number(null_damping, "null_damping", nonnegative=True)
    gramian_horizon = real_number(gramian_horizon, "gramian_horizon", positive=True)
    direction = choice(direction, "direction", DIRECTIONS)
    variance = per_joint(noise_variance, "noise_variance (torque-noise variance per joint [N^2 m^2])", arm.n)
    hold = 1 if noise_period is None else hold_factor(dt, real_number(noise_period, "noise_period", positive=True))
    if not isinstance(gains, PlannerGains):
        raise InvalidInputError(f"gains should be a sfcore.PlannerGains, got {type(gains).__name__}")
    for name, flag in (("gravity_compensation", gravity_compensation), ("block_normalized", block_normalized)):
        if not isinstance(flag, (bool, np.bool_)):
            raise InvalidInputError(f"{name} should be True or False, got {flag!r}")
    bounded_duration(time_limit, "time_limit", dt)
    if start is not None:
        start = as_vector(start, "start", arm.m)
    if q0 is None:
        if start is None:
            raise InvalidInputError("give the start point (start=) or the start posture (q0=)")
        q = solve_ik(arm, start, arm.q_home, label="the start point")
    else:
        q = arm.check_q(q0, "q0").copy()
    try:
        solve_ik(arm, target, q, tol=1e-8, label="the target")
    except IKConvergenceError:
        pass  # slow convergence is no proof that the target is out of reach

    error_cov = np.zeros((3 * arm.n, 3 * arm.n))  # of (q, v, held noise), for "propagated"
    v = np.zeros(arm.n)
    radius = 0.5 * ball_diameter
    lower, upper = arm.lower_limits, arm.upper_limits
    max_steps = int(round(time_limit / dt))
    rows: list[tuple[np.ndarray, ...]] = []
    hit_step: int | None = None
    status = STATUS_NOT_REACHED
    n = arm.n
    redundant = n > arm.m and null_damping > 0
    model, data = arm.model, arm.data
    for k in range(max_steps + 1):
        # One pass of Pinocchio per step; every consumer below reads these terms.
        terms = posture_terms(arm, q, check=False)
        jac, p = terms.jacobian, terms.p
        p_dot = jac @ v
        if hit_step is None and np.linalg.norm(target - p) < radius:
            hit_step = k
        if hit_step is not None and k > hit_step and np.linalg.norm(p_dot) < stop_speed:
            status = STATUS_OK
            rows.append((q, v, np.zeros(n), np.zeros(n), p, p_dot))
            break
        if np.any(q < lower) or np.any(q > upper):
            status = STATUS_JOINT_LIMIT
            rows.append((q, v, np.zeros(n), np.zeros(n), p, p_dot))
            break
        phase = gains.before if hit_step is None else gains.after
        u1 = None
        if direction == "propagated":
            p_cov = product_transposed(product(jac, error_cov[:n, :n]), jac)
            if np.trace(p_cov) > 0:
                u1 = symmetric_eigen(p_cov)[1][:, -1]
        gain = None if controller is None else controller.rest_gain_from(arm, terms)
        if u1 is None and gain is not None:
            loop = closed_loop(linear_model(terms), gain)
            if direction == "gramian":
                u1 = symmetric_eigen(output_gramian(loop, gramian_horizon))[1][:, -1]
            else:
                u1 = np.linalg.svd(output_controllability_matrix(loop, block_normalized))[0][:, 0]
        if u1 is None:
            u1 = error_direction(arm, q, "gramian" if direction == "gramian" else "N", gramian_horizon,
                                 block_normalized, terms=terms)
        tau = jac.T @ virtual_force(p, p_dot, target, u1, phase)
        if gravity_compensation:
            tau = tau + terms.gravity
        projector = _null_space_projector(jac) if redundant else None
        if projector is not None:
            tau = tau - null_damping * projector @ v
        a = pin.aba(model, data, arm.pin_q(q), v, tau).copy()
        damping = phase.k_d * jac.T @ jac + (null_damping * projector if projector is not None else 0.0)
        if _damping_outruns_the_step(terms.mass, damping, dt):
            a, tau = _implicit_damping(terms.mass, damping, a, tau, v, dt)
        rows.append((q, v, a, tau, p, p_dot))
        if direction == "propagated":
            if k % hold == 0:  # a new noise sample, independent of everything so far, held for `hold` steps
                error_cov[2 * n:, :] = 0.0
                error_cov[:, 2 * n:] = 0.0
                error_cov[2 * n:, 2 * n:] = np.diag(variance)
            error_cov = _propagated(error_cov, *arm._forward_dynamics_derivatives(q, v, tau), dt,  # q, v: ours
                                    np.zeros((0, 2 * n)) if gain is None else np.ascontiguousarray(gain))
        if k == max_steps:
            status = STATUS_NOT_REACHED if hit_step is None else STATUS_NOT_STOPPED
            break
        q, v = euler_step(q, v, a, dt)

    q_arr, v_arr, a_arr, tau_arr, p_arr, pd_arr = (np.array(col) for col in zip(*rows))
    # The last row's torque is not played back; repeat the previous one so that the torque
    # profile has no artificial drop to zero at the end.
    if len(rows) > 1:
        tau_arr[-1] = tau_arr[-2]
        a_arr[-1] = arm.forward_dynamics(q_arr[-1], v_arr[-1], tau_arr[-1])
    t = np.arange(len(rows)) * dt
    params = {"gains": {"before": asdict(gains.before), "after": asdict(gains.after)},
              "ball_diameter": ball_diameter, "stop_speed": stop_speed,
              "time_limit": time_limit, "null_damping": null_damping,
              "gravity_compensation": gravity_compensation, "block_normalized": block_normalized,
              "direction": direction, "gramian_horizon": gramian_horizon, "noise_period": hold * dt}
    return Trajectory(
        t=t, q=q_arr, v=v_arr, a=a_arr, tau=tau_arr, p=p_arr, p_dot=pd_arr, dt=dt,
        source="potential_field", status=status,
        hit_time=None if hit_step is None else float(hit_step * dt), target=target, params=params,
    )


def _damping_outruns_the_step(mass: np.ndarray, damping: np.ndarray, dt: float) -> bool:
    """``dt max eig(M^-1 D) > 1``: the damping alone decays faster than one step. With ``M``
    positive definite and ``D`` symmetric and positive semi-definite, the eigenvalues of
    ``M^-1 D`` are real and >= 0, so the largest is at most their sum, the trace; the eigenproblem
    is solved only when the trace passes ``1/dt`` (a light wrist), not at every step (it was a
    third of the UR5's planning time).
    """
    if dt * _trace_of_solve(mass, damping) <= 1.0:
        return False
    return dt * float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(mass, damping))))) > 1.0


@numba.njit(cache=True, nogil=True)
def _trace_of_solve(mass: np.ndarray, damping: np.ndarray) -> float:  # pragma: no cover - compiled
    """``trace(M^-1 D)`` by a Cholesky factor of ``M`` (n <= 7: LAPACK's call would cost more);
    inf where ``M`` is not positive definite (the caller then solves the eigenproblem).
    """
    n = mass.shape[0]
    low = np.zeros((n, n))
    if not cholesky_into(mass, low, 0.0):
        return np.inf
    trace, column = 0.0, np.empty(n)
    for c in range(n):  # column c of M^-1 D; its entry c is on the diagonal
        cholesky_solve_into(low, damping[c], column)  # D symmetric: its row c is its column c
        trace += column[c]
    return trace


def _implicit_damping(mass: np.ndarray, damping: np.ndarray, a: np.ndarray, tau: np.ndarray, v: np.ndarray,
                      dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The acceleration and torque of one step with the damping ``-D v`` taken at the step's end
    velocity, ``(M + dt D) v' = M (v + dt a) + dt D v``: on a light wrist (an SO-101's roll,
    ~1e-5 kg m^2) eq. (17)'s end-point damping decays faster than one control period, and taken
    at the start velocity (explicit Euler) it flips the joint over its limit within a few steps.
    The torque returned is the one that gives ``a`` by the forward dynamics, so a noise-free
    playback still retraces the plan.
    """
    v_next = np.linalg.solve(mass + dt * damping, mass @ (v + dt * a) + dt * damping @ v)
    return (v_next - v) / dt, tau + damping @ (v - v_next)


@numba.njit(cache=True, nogil=True)
def _propagated(error_cov: np.ndarray, da_dq: np.ndarray, da_dv: np.ndarray, m_inv: np.ndarray, dt: float,
                gain: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``S P Sᵀ``: the error covariance ``P`` of ``(q, v, held noise)`` ``(3n, 3n)`` one Euler step
    on, ``S`` the step's Jacobian (`sfcore.integration.step_jacobian_from_derivatives`), closed by
    the feedback ``gain`` ``(n, 2n)`` through the torque's column (no rows: feed-forward). In a
    fixed order (numpy's products are the BLAS kernel's), at a fraction of numpy's call costs.
    """
    n = da_dq.shape[0]
    step = np.zeros((3 * n, 3 * n))
    for i in range(n):
        for j in range(n):
            eye = 1.0 if i == j else 0.0
            step[n + i, j] = dt * da_dq[i, j]
            step[n + i, n + j] = eye + dt * da_dv[i, j]
            step[n + i, 2 * n + j] = dt * m_inv[i, j]
            step[i, j] = eye + dt * step[n + i, j]
            step[i, n + j] = dt * eye + dt * dt * da_dv[i, j]
            step[i, 2 * n + j] = dt * dt * m_inv[i, j]
            step[2 * n + i, 2 * n + j] = eye
    if gain.shape[0] > 0:
        closing = product(np.ascontiguousarray(step[:2 * n, 2 * n:]), gain)
        for i in range(2 * n):
            for j in range(2 * n):
                step[i, j] -= closing[i, j]
    return product_transposed(product(step, error_cov), step)


@numba.njit(cache=True, nogil=True)
def _null_space_projector(jac: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``I - J^T J^{+T}``, shape ``(n, n)``: torques through it do not act on the end point.

    With ``J`` of full row rank ``J^+ = J^T (J J^T)^-1``, so the projector is
    ``I - J^T (J J^T)^-1 J``, by a Cholesky factor of ``J J^T`` in a fixed order (the
    pseudo-inverse's SVD is LAPACK's, whose bits follow the BLAS kernel, and costs more); at a
    singular ``J`` (the factor fails) the pseudo-inverse.
    """
    m, n = jac.shape
    gram = product_transposed(jac, jac)
    low = np.zeros((m, m))
    if not cholesky_into(gram, low, 1e-12):
        return np.eye(n) - jac.T @ np.linalg.pinv(jac).T
    solved = np.empty((m, n))  # (J J^T)^-1 J, column by column
    column, out = np.empty(m), np.empty(m)
    for c in range(n):
        for i in range(m):
            column[i] = jac[i, c]
        cholesky_solve_into(low, column, out)
        for i in range(m):
            solved[i, c] = out[i]
    projector = -product(jac.T.copy(), solved)
    for i in range(n):
        projector[i, i] += 1.0
    return projector


def require_ok(trajectory: Trajectory) -> Trajectory:
    """Return the trajectory if its status is ``"ok"``; raise PlanningError otherwise."""
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError(f"require_ok takes a sfcore.Trajectory, got {type(trajectory).__name__}")
    if trajectory.status != STATUS_OK:
        raise PlanningError(
            f"the {trajectory.source} plan ended with status {trajectory.status!r} at "
            f"t = {trajectory.duration:.3f} s (hit time: {trajectory.hit_time})"
        )
    return trajectory
