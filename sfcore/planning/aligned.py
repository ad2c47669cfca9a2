r"""A hit whose predicted error runs along the path at the ball: beyond the paper.

Table I's potential field bends the path with a force along ``u_N1``; on arms other than the
SR-402DD its gains do not transfer and, under gravity, ``u_N1`` is not where the error goes (the
README's fair-comparison tables). This planner asks for the effect directly. The end point
follows a task-space path that leaves ``p_0`` at rest, passes the ball at ``t_h`` with speed
``v_h`` along a unit direction ``d`` and brakes along ``d`` after it (two quintic segments,
zero acceleration at the joins). ``d`` is then chosen as the fixed point of

$$
d \leftarrow \text{principal axis of } \Sigma_p(t_h; d),
$$

the end-point error covariance that `sfcore.prediction.propagate_covariance` predicts
at the hit for the motion that arrives along ``d``: when it converges, the physical error
direction at the hit is the tangent, whatever the arm. Only the direction of the error matters,
so the noise variance enters through its ratios between joints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, bounded_duration, per_joint, positive_int, real_number
from ..control import Controller
from ..exceptions import InvalidInputError, UnreachableError
from ..fixed_order import power
from ..ik import solve_ik
from ..limits import torque_over_limit
from ..model import Arm
from ..noise import NoiseModel, SignalDependentNoise
from ..prediction import propagate_covariance
from ..trajectory import Trajectory
from .straight_line import follow_path


def _quintic(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, duration: float,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from (p0, v0, 0) to (p1, v1, 0) over ``duration``, evaluated at ``t`` (from 0)."""
    tau = (t / duration)[:, None]
    h = duration
    # Hermite basis of the quintic with zero end accelerations; its powers by libm's pow (numpy's
    # is SVML's on AVX-512, a last bit apart between CPUs)
    tau3, tau4, tau5 = (power(tau, k) for k in (3, 4, 5))
    h00 = 1 - 10 * tau3 + 15 * tau4 - 6 * tau5
    h10 = tau - 6 * tau3 + 8 * tau4 - 3 * tau5
    h01 = 10 * tau3 - 15 * tau4 + 6 * tau5
    h11 = -4 * tau3 + 7 * tau4 - 3 * tau5
    d00 = (-30 * tau**2 + 60 * tau3 - 30 * tau4) / h
    d10 = (1 - 18 * tau**2 + 32 * tau3 - 15 * tau4) / h
    d01 = -d00
    d11 = (-12 * tau**2 + 28 * tau3 - 15 * tau4) / h
    a00 = (-60 * tau + 180 * tau**2 - 120 * tau3) / h**2
    a10 = (-36 * tau + 96 * tau**2 - 60 * tau3) / h**2
    a01 = -a00
    a11 = (-24 * tau + 84 * tau**2 - 60 * tau3) / h**2
    p = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
    v = d00 * p0 + d10 * h * v0 + d01 * p1 + d11 * h * v1
    a = a00 * p0 + a10 * h * v0 + a01 * p1 + a11 * h * v1
    return p, v, a


def _approach(p0: np.ndarray, ball: np.ndarray, direction: np.ndarray, speed: float, hit_time: float,
              dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rest at ``p0`` to ``speed * direction`` at ``ball`` at ``hit_time``, every ``dt / 2``."""
    steps_hit = int(round(hit_time / dt))
    t1 = np.arange(2 * steps_hit + 1) * (dt / 2)
    p1, v1, a1 = _quintic(p0, np.zeros_like(p0), ball, speed * direction, steps_hit * dt, t1)
    return t1, p1, v1, a1


def _brake(ball: np.ndarray, v_hit: np.ndarray, brake_time: float,
           dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """From ``v_hit`` at ``ball`` to rest ``brake_time`` later, ``|v_hit| brake_time / 2`` on,
    every ``dt / 2`` from ``dt / 2`` (times from the hit).
    """
    steps_brake = int(round(brake_time / dt))
    t2 = np.arange(1, 2 * steps_brake + 1) * (dt / 2)
    stop = ball + v_hit * steps_brake * dt / 2
    p2, v2, a2 = _quintic(ball, v_hit, stop, np.zeros_like(ball), steps_brake * dt, t2)
    return t2, p2, v2, a2


def hit_path(p0: np.ndarray, ball: np.ndarray, direction: np.ndarray, speed: float, hit_time: float,
             brake_time: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The task-space path: rest at ``p0``, ``speed * direction`` at ``ball`` at ``hit_time``,
    rest again ``brake_time`` later, ``speed * brake_time / 2`` past the ball; sampled every
    ``dt / 2``. Returns ``t, p, p_dot, p_ddot``.
    """
    t1, p1, v1, a1 = _approach(p0, ball, direction, speed, hit_time, dt)
    t2, p2, v2, a2 = _brake(ball, speed * direction, brake_time, dt)
    return (np.concatenate([t1, int(round(hit_time / dt)) * dt + t2]), np.vstack([p1, p2]), np.vstack([v1, v2]),
            np.vstack([a1, a2]))


def follow_with_brake(arm: Arm, q_start: np.ndarray, approach: tuple[np.ndarray, ...], target: np.ndarray,
                      hit_time: float, brake_time: float, dt: float, source: str,
                      v_hit: np.ndarray | None = None) -> tuple[Trajectory, float]:
    """Track ``approach`` (``t, p, p_dot, p_ddot`` every ``dt / 2`` up to the hit, from rest at
    ``q_start``) and then brake to rest from ``v_hit`` (default: the approach's last velocity;
    `_brake`); a follow-through that leaves the workspace is halved until it fits.

    Returns:
        The trajectory (``status="ok"``) and the brake time used [s].

    Raises:
        UnreachableError: Even a follow-through of 8 control periods leaves the workspace, or
            the approach does.
    """
    t1, p1, v1, a1 = approach
    v_hit = v1[-1] if v_hit is None else v_hit
    while True:
        t2, p2, v2, a2 = _brake(target, v_hit, brake_time, dt)
        try:
            t, q, v, a, tau, p_s, p_dot = follow_path(
                arm, np.concatenate([t1, int(round(hit_time / dt)) * dt + t2]), np.vstack([p1, p2]),
                np.vstack([v1, v2]), np.vstack([a1, a2]), q_start)
            break
        except UnreachableError:
            if brake_time < 8 * dt:
                raise
            brake_time /= 2
    trajectory = Trajectory(t=t, q=q, v=v, a=a, tau=tau, p=p_s, p_dot=p_dot, dt=dt, source=source, status="ok",
                            hit_time=int(round(hit_time / dt)) * dt, target=target)
    return trajectory, brake_time


def arrival(arm: Arm, q_start: np.ndarray, target: np.ndarray, direction: np.ndarray, speed: float,
            hit_time: float, brake_time: float, dt: float) -> tuple[Trajectory, float]:
    """The motion along `hit_path` from rest at ``q_start``: ``speed * direction`` at ``target``
    at ``hit_time`` (`follow_with_brake`; ``source="aligned"``); returns it and the brake time used.
    """
    approach = _approach(arm.position(q_start), target, direction, speed, hit_time, dt)
    return follow_with_brake(arm, q_start, approach, target, hit_time, brake_time, dt, "aligned", speed * direction)


def plan_aligned(
    arm: Arm,
    target: ArrayLike,
    hit_time: float,
    *,
    start: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    speed: float | None = None,
    brake_time: float | None = None,
    noise_variance: float | np.ndarray = 1.0,
    dt: float = 1e-3,
    iterations: int = 8,
    tolerance_deg: float = 0.5,
    controller: Controller | None = None,
    torque_fraction: float | np.ndarray = 0.0,
) -> Trajectory:
    """Plan a hit that passes ``target`` at ``hit_time`` with the predicted error along the path.

    Args:
        arm: The arm.
        target: The ball centre, shape ``(m,)`` [m].
        hit_time: When the end point passes the ball [s].
        start: Start point, shape ``(m,)`` [m] (or give ``q0``).
        q0: Start posture, shape ``(n,)``; default: inverse kinematics of ``start``.
        speed: End-point speed at the ball [m/s]; default: the mean speed of the approach,
            ``|target - start| / hit_time``.
        brake_time: Time to rest after the hit [s]; default ``hit_time / 4``, halved while the
            follow-through leaves the workspace.
        noise_variance: Torque-noise variance per joint [N^2 m^2]; only its ratios matter.
        dt: Control period [s].
        iterations: Most fixed-point iterations of the arrival direction.
        tolerance_deg: Stop when the direction moves less than this [deg].
        controller: The feedback that will execute the hit (`sfcore.control`): the error's axis
            is then the closed loop's (`propagate_covariance` with it); None: feed-forward.
        torque_fraction: Signal-dependent noise's ``c`` (`sfcore.noise.SignalDependentNoise`,
            ``noise_variance`` its floor); 0: constant noise.

    Returns:
        The trajectory (``source="aligned"``, ``status="ok"``; ``"not_converged"`` when the
        direction did not settle, ``"torque_limit"`` when a joint needs more torque than its URDF
        effort limit); ``params`` records the direction, its history and the
        predicted angle between the error's principal axis and the tangent at the hit.
    """
    target = as_vector(target, "target", arm.m)
    dt = real_number(dt, "dt", positive=True)
    hit_time = bounded_duration(hit_time, "hit_time", dt)
    iterations = positive_int(iterations, "iterations")
    variance = per_joint(noise_variance, "noise_variance", arm.n)
    noise = noise_model(variance, torque_fraction, arm.n)
    if q0 is None:
        if start is None:
            raise InvalidInputError("give the start point (start=) or the start posture (q0=)")
        q_start = solve_ik(arm, as_vector(start, "start", arm.m), arm.q_home, label="the start point")
    else:
        q_start = arm.check_q(q0, "q0")
    p0 = arm.position(q_start)
    distance = float(np.linalg.norm(target - p0))
    if distance < 1e-6:
        raise InvalidInputError("the ball is at the start point: there is no path to plan")
    speed = distance / hit_time if speed is None else real_number(speed, "speed", positive=True)
    brake_time = hit_time / 4 if brake_time is None else bounded_duration(brake_time, "brake_time", dt)
    direction = (target - p0) / distance
    history = [direction.tolist()]
    hit_index = int(round(hit_time / dt))
    status, angle, trajectory = "not_converged", float("nan"), None
    for _ in range(iterations):
        trajectory, brake_time = arrival(arm, q_start, target, direction, speed, hit_time, brake_time, dt)
        covariance = propagate_covariance(arm, trajectory, variance, controller=controller,
                                          noise=noise).covariance[hit_index]
        axis = np.linalg.eigh(covariance)[1][:, -1]
        axis = axis if axis @ direction >= 0 else -axis
        angle = float(np.degrees(np.arccos(min(1.0, abs(float(axis @ direction))))))
        if angle < tolerance_deg:
            status = "ok"
            break
        direction = axis
        history.append(direction.tolist())
    assert trajectory is not None
    torque_ratio = torque_over_limit(arm, trajectory)
    if torque_ratio > 1.0:
        status = "torque_limit"  # never silent: the plan needs more than the URDF allows
    params = {"peak_torque_over_limit": torque_ratio, "direction": direction.tolist(),
              "direction_history": history, "speed": speed, "brake_time": brake_time,
              "predicted_axis_to_tangent_deg": angle}
    return trajectory.replace(status=status, params=params)


def noise_model(variance: np.ndarray, torque_fraction: float | np.ndarray, n: int,
                seed: int = 0) -> NoiseModel | None:
    """The planners' noise: None for constant noise (``torque_fraction`` 0, the variance alone),
    else `SignalDependentNoise` with the floor ``variance`` and ``torque_fraction`` checked for ``n``.
    """
    fraction = per_joint(torque_fraction, "torque_fraction (signal-dependent noise's c, dimensionless)", n)
    return None if not np.any(fraction) else SignalDependentNoise(variance, fraction, seed)
