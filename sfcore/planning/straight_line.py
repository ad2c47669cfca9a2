"""The straight-line, minimum-jerk reference motion of section III-B, eq. (13)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, bounded_duration, choice, real_number
from ..exceptions import InvalidInputError, UnreachableError
from ..fixed_order import power
from ..ik import newton_ik, tip_jacobian
from ..model import Arm
from ..trajectory import Trajectory
from .follower import follow_redundant


def minimum_jerk(duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Time law ``s(t) = 10 τ^3 - 15 τ^4 + 6 τ^5``, ``τ = t / duration``, and its derivatives.

    This is eq. (13) with the sign of the printed form corrected, so that ``s`` runs from 0 to 1
    with zero velocity and acceleration at both ends.

    Returns:
        ``t`` (T,) [s], ``s`` (T,) [-], ``ds/dt`` (T,) [1/s], ``d2s/dt2`` (T,) [1/s^2].
    """
    t = np.arange(_whole_steps(duration, dt) + 1) * dt
    tau = t / duration
    tau3, tau4, tau5 = (power(tau, k) for k in (3, 4, 5))  # libm's pow: the same bits on every CPU
    s = 10 * tau3 - 15 * tau4 + 6 * tau5
    ds = (30 * tau**2 - 60 * tau3 + 30 * tau4) / duration
    dds = (60 * tau - 180 * tau**2 + 120 * tau3) / duration**2
    return t, s, ds, dds


def _whole_steps(duration: float, dt: float) -> int:
    steps = duration / dt if dt > 0 else np.nan
    if not np.isfinite(steps) or steps < 1 or abs(steps - round(steps)) > 1e-6 * steps:
        raise InvalidInputError(
            f"duration {duration} s should be a positive whole multiple of dt = {dt} s"
        )
    return int(round(bounded_duration(duration, "duration", dt) / dt))


def plan_straight_line(
    arm: Arm,
    p0: ArrayLike,
    pf: ArrayLike,
    duration: float,
    *,
    dt: float = 1e-3,
    q_init: ArrayLike | None = None,
    posture_gain: float = 10.0,
    tracking_gains: tuple[float, float] = (400.0, 40.0),
    ik_tol: float = 1e-12,
    torque_at: str = "sample",
) -> Trajectory:
    """Minimum-jerk straight line ``p0 -> pf`` in task space with its feed-forward torque.

    For a non-redundant arm (n = m), every sample is solved by inverse kinematics, warm-started
    from the previous one (so the posture branch of ``q_init`` is kept), and the joint
    velocities and accelerations follow exactly from ``v = J^-1 ṗ`` and
    ``a = J^-1 (p̈ - J̇ v)``. For a redundant arm (n > m) the joint motion is integrated from
    the acceleration-level resolved rate ``a = J^+ (p̈ + K_d (ṗ_d - ṗ) + K_p (p_d - p) - J̇ v)
    + (I - J^+ J)(-2√k v + k (q_init - q))``: least-norm task motion with a damped posture task
    in the null space, so that q, v and a stay mutually consistent. The torque is
    ``tau = M a + h + g`` by RNEA, eq. (1).

    Torque timing. ``tau[k]`` is held over ``[t_k, t_k+1)`` on playback. With
    ``torque_at="sample"`` (default) it is the inverse dynamics at ``t_k``: semi-implicit Euler
    at ``dt`` (the simulator's default, a leapfrog scheme) then retraces the line to about
    0.03 mm, while the exact response to the held torque (RK4) lags by up to about 0.6 mm on
    the SR-402DD line. With ``torque_at="midpoint"`` it is taken at ``t_k + dt/2``, the better
    zero-order hold for the continuous arm: RK4 retraces to about 0.01 mm, Euler to 0.6 mm.

    Args:
        arm: The arm.
        p0: Start point, shape ``(m,)`` [m].
        pf: End point, shape ``(m,)`` [m].
        duration: Motion time ``t_f`` [s], a whole multiple of ``dt``.
        dt: Sample (control) period [s].
        q_init: Guess of the start posture, shape ``(n,)``; default ``arm.q_home``. It selects
            the posture branch (θ2 < 0 for the SR-402DD).
        posture_gain: k of the null-space posture task [1/s^2] (redundant arms only).
        tracking_gains: (K_p [1/s^2], K_d [1/s]) of the task-space correction (redundant arms).
        ik_tol: Inverse-kinematics tolerance [m].
        torque_at: ``"sample"`` or ``"midpoint"``, see "Torque timing".

    Raises:
        UnreachableError: A sample is out of reach (the message names it).
        IKConvergenceError: Inverse kinematics failed at a sample.
    """
    torque_at = choice(torque_at, "torque_at", ("sample", "midpoint"))
    p0 = as_vector(p0, "p0", arm.m)
    pf = as_vector(pf, "pf", arm.m)
    duration = real_number(duration, "duration", positive=True)
    dt = real_number(dt, "dt", positive=True)
    posture_gain = real_number(posture_gain, "posture_gain", nonnegative=True)
    ik_tol = real_number(ik_tol, "ik_tol", positive=True)
    if len(tracking_gains) != 2:
        raise InvalidInputError(f"tracking_gains should be (K_p, K_d), got {tracking_gains!r}")
    tracking_gains = (real_number(tracking_gains[0], "K_p", nonnegative=True),
                      real_number(tracking_gains[1], "K_d", nonnegative=True))
    # Solve on a grid of half periods: the samples are the even points, the midpoints of the
    # control intervals the odd ones (used when torque_at == "midpoint").
    _whole_steps(duration, dt)
    t_fine, s, ds, dds = minimum_jerk(duration, dt / 2)
    delta = pf - p0
    p_des = p0 + s[:, None] * delta
    pd_des = ds[:, None] * delta
    pdd_des = dds[:, None] * delta
    q_guess = arm.q_home if q_init is None else arm.check_q(q_init, "q_init")
    t, q, v, a, tau, p, p_dot = follow_path(arm, t_fine, p_des, pd_des, pdd_des, q_guess, torque_at,
                                            posture_gain, tracking_gains, ik_tol)
    return Trajectory(
        t=t, q=q, v=v, a=a, tau=tau, p=p, p_dot=p_dot, dt=dt, source="straight_line",
        target=pf,
        params={"p0": p0.tolist(), "pf": pf.tolist(), "duration": duration, "torque_at": torque_at},
    )


def follow_path(arm: Arm, t_fine: np.ndarray, p_des: np.ndarray, pd_des: np.ndarray, pdd_des: np.ndarray,
                q_guess: np.ndarray, torque_at: str = "sample", posture_gain: float = 10.0,
                tracking_gains: tuple[float, float] = (400.0, 40.0), ik_tol: float = 1e-12,
                ) -> tuple[np.ndarray, ...]:
    """Joint motion and feed-forward torque that make the end point follow a task-space path.

    The path is sampled every half control period (``t_fine``, the samples are the even points,
    the midpoints the odd ones); see `plan_straight_line` for the non-redundant (exact inverse
    kinematics) and redundant (resolved acceleration with a null-space posture task) cases and
    for ``torque_at``.

    Returns:
        ``t (T,), q, v, a, tau (T, n), p, p_dot (T, m)`` at the control period.
    """
    points = t_fine.shape[0]
    q = np.empty((points, arm.n))
    v = np.empty((points, arm.n))
    a = np.empty((points, arm.n))
    if arm.n == arm.m:
        q_k = arm.check_q(q_guess, "q_guess").copy()
        p_des = np.ascontiguousarray(p_des, dtype=float)
        for k in range(points):
            def label(k: int = k) -> str:  # formatted only for an error (a tenth of the time otherwise)
                return f"sample {k / 2:g} (t = {t_fine[k]:.4f} s, p = {p_des[k]})"

            q_k = newton_ik(arm, p_des[k], q_k, ik_tol, 200, 1e-6, label)
            jac = tip_jacobian(arm, q_k)
            if abs(np.linalg.det(jac)) < 1e-9:
                raise UnreachableError(f"the arm is singular at {label()}: J has determinant ~0")
            q[k] = q_k
            v[k] = np.linalg.solve(jac, pd_des[k])
            a[k] = np.linalg.solve(jac, pdd_des[k] - arm._jacobian_dot_v(q_k, v[k]))  # q_k from the IK, checked
    elif arm.n > arm.m:
        follow_redundant(arm, q_guess, t_fine, p_des, pd_des, pdd_des, q, v, a, posture_gain, tracking_gains,
                         ik_tol)
    else:
        raise InvalidInputError(f"the arm has n = {arm.n} joints for m = {arm.m} outputs; "
                                "use fewer output axes")
    # the torque only where it is used (row by row, the same numbers as on the whole fine grid)
    rows = np.r_[1:points:2, points - 1] if torque_at == "midpoint" else np.arange(0, points, 2)
    tau = arm.inverse_dynamics_batch(q[rows], v[rows], a[rows])
    q, v, a, t = q[::2], v[::2], a[::2], t_fine[::2]
    p = arm.position_batch(q)
    p_dot = np.einsum("kmn,kn->km", arm.jacobian_batch(q), v)
    return t, q, v, a, tau, p, p_dot


def retimed_line(
    arm: Arm,
    p0: ArrayLike,
    ball: ArrayLike,
    pass_time: float,
    *,
    stretch: float = 1.5,
    dt: float = 1e-3,
    q_init: ArrayLike | None = None,
) -> Trajectory:
    """The minimum-jerk straight line from ``p0`` through ``ball``, timed to pass it at ``pass_time``.

    The line ends at ``p0 + stretch (ball - p0)`` (the ball at the fraction ``1 / stretch`` of
    the way), and its duration is chosen so that ``s(t_b / t_f) = 1 / stretch`` at
    ``t_b = pass_time``, rounded to a whole number of control periods: the line passes the ball
    within one control period of ``pass_time``. It is the fair straight-line baseline of a
    planned hit: same start, same ball, same moment.

    Args:
        arm: The arm.
        p0: Start point, shape ``(m,)`` [m].
        ball: The ball centre the line passes through, shape ``(m,)`` [m].
        pass_time: When the line should pass the ball [s].
        stretch: How far past the ball the line goes, as a multiple of ``|ball - p0|`` (> 1).
        dt: Control period [s].
        q_init: Guess of the start posture (selects the posture branch).

    Raises:
        InvalidInputError: ``stretch <= 1`` or ``pass_time`` not positive.
        UnreachableError: The line leaves the workspace.
    """
    from scipy.optimize import brentq

    p0 = as_vector(p0, "p0", arm.m)
    ball = as_vector(ball, "ball", arm.m)
    dt = real_number(dt, "dt", positive=True)
    pass_time = bounded_duration(pass_time, "pass_time", dt)
    stretch = real_number(stretch, "stretch", positive=True)
    if not 1.0 < stretch <= MAX_STRETCH:
        raise InvalidInputError(f"stretch should be > 1 (the line goes past the ball) and at most {MAX_STRETCH:g}, "
                                f"got {stretch}")
    fraction = 1.0 / stretch
    tau = brentq(lambda x: 10 * x**3 - 15 * x**4 + 6 * x**5 - fraction, 0.0, 1.0, xtol=1e-14)
    steps = max(1, int(round(pass_time / tau / dt)))
    line = plan_straight_line(arm, p0, p0 + stretch * (ball - p0), steps * dt, dt=dt, q_init=q_init)
    params = dict(line.params, matched_pass_time=pass_time, ball=ball.tolist(), stretch=stretch)
    return line.replace(params=params)


#: The longest follow-through of a retimed line, as a multiple of the distance to the ball: beyond
#: it the ball is passed in the first 10^-5 of the motion.
MAX_STRETCH = 100.0

#: Follow-throughs tried, longest first, when a retimed line would leave the workspace.
SHORTER_STRETCHES = (1.25, 1.1)


def retimed_line_in_reach(arm: Arm, p0: ArrayLike, ball: ArrayLike, pass_time: float, *, stretch: float = 1.5,
                          dt: float = 1e-3, q_init: ArrayLike | None = None) -> Trajectory:
    """`retimed_line`, its follow-through shortened (to `SHORTER_STRETCHES`) while
    the line would leave the workspace; the stretch used is in ``params``.

    Raises:
        UnreachableError: Even the shortest follow-through leaves the workspace.
    """
    candidates = list(dict.fromkeys((stretch, *SHORTER_STRETCHES)))
    for candidate in candidates[:-1]:
        try:
            return retimed_line(arm, p0, ball, pass_time, stretch=candidate, dt=dt, q_init=q_init)
        except UnreachableError:
            continue
    return retimed_line(arm, p0, ball, pass_time, stretch=candidates[-1], dt=dt, q_init=q_init)
