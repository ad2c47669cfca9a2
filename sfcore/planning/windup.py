r"""A swing whose error runs along it all the way, from a wind-up point the planner chooses: beyond
the paper.

The aligned and optimised hits (`sfcore.planning.aligned`, `sfcore.planning.optimised`) start
where the task says and control the error at the ball only; before it, on 3-D arms, the error's
principal axis stays 30-60 deg off the path. Where the error points is set mostly by the posture
the motion passes through, so with the start fixed no bending of the path brings it along (a via
point brought the UR5 from 54 to 30 deg). This planner lets the start move instead, as a batter
chooses his stance: the path is the integral curve of the error direction field, built backwards
from the ball. With ``a(t)`` the principal axis of the predicted end-point covariance
(`sfcore.prediction.propagate_covariance`) at time ``t`` of the current path,

$$
p(t) = p_{ball} - \int_t^{t_h} s(u)\, a(u)\, du,
\qquad s(u) = v_h (3x^2 - 2x^3) + 30 (L / t_h - v_h / 2) x^2 (1 - x)^2,\ x = u / t_h,
$$

so the end point leaves ``p(0)`` at rest and runs a path of length ``L`` into the ball, always
along the error, and passes it at speed ``v_h`` (default the mean ``L / t_h``, the aligned hit's),
with no acceleration there; ``a`` is recomputed on the new path and blended in until it settles (a fixed
point). The motion then brakes along its last direction, as the aligned hit does. The start
posture is solved from the reference posture, which is also the redundant arms' posture task.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, bounded_duration, keyword_only_since, per_joint, positive_int, real_number
from ..control import Controller
from ..exceptions import InvalidInputError, UnreachableError
from ..ik import solve_ik
from ..limits import torque_over_limit
from ..model import Arm
from ..prediction import propagate_covariance
from ..ties import less
from ..trajectory import Trajectory
from .aligned import follow_with_brake, noise_model


def _line_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between lines (the sign of neither counts) along the last axis [deg]."""
    cos = np.abs(np.sum(a * b, axis=-1)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def speed_profile(x: np.ndarray, length: float, hit_time: float, speed: float) -> np.ndarray:
    """Speed [m/s] at ``x = t / hit_time`` of a swing from rest, with no acceleration at either
    end, that covers ``length`` [m] by ``hit_time`` [s] and passes the ball at ``speed`` [m/s]:
    ``speed (3x^2 - 2x^3) + c x^2 (1 - x)^2`` with ``c`` set by the length. It stays positive
    for speeds up to twice the mean ``length / hit_time``.
    """
    bump = 30.0 * (length / hit_time - speed / 2.0)
    return speed * (3 * x**2 - 2 * x**3) + bump * x**2 * (1 - x) ** 2


def _swing(target: np.ndarray, axes: np.ndarray, t_fine: np.ndarray, hit_time: float, length: float,
           speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities and accelerations on ``t_fine`` of the path that runs along ``axes``
    (unit, ``(F, m)``) into ``target`` at ``hit_time`` with `speed_profile` (trapezoidal
    integration backwards from the ball).
    """
    velocity = speed_profile(t_fine / hit_time, length, hit_time, speed)[:, None] * axes
    h = t_fine[1] - t_fine[0]
    steps = 0.5 * h * (velocity[:-1] + velocity[1:])
    position = target - np.vstack([np.cumsum(steps[::-1], axis=0)[::-1], np.zeros((1, target.size))])
    return position, velocity, np.gradient(velocity, h, axis=0)


@keyword_only_since('q0')
def plan_windup(
    arm: Arm,
    target: ArrayLike,
    hit_time: float,
    *,
    q0: ArrayLike,
    noise_variance: float | np.ndarray = 1.0,
    distance: float | None = None,
    speed: float | None = None,
    brake_time: float | None = None,
    dt: float = 1e-3,
    iterations: int = 12,
    blend: float = 0.5,
    tolerance_deg: float = 0.5,
    controller: Controller | None = None,
    torque_fraction: float | np.ndarray = 0.0,
) -> Trajectory:
    """Plan a swing into ``target`` at ``hit_time`` along the predicted error all the way, from a
    start the planner chooses.

    Args:
        arm: The arm.
        target: The ball centre, shape ``(m,)`` [m].
        hit_time: When the end point passes the ball [s]; the swing starts at rest at 0.
        q0: Reference posture, shape ``(n,)``: the first swing starts here, the wind-up posture is
            solved from it.
        noise_variance: Torque-noise variance per joint [N^2 m^2]; only its ratios matter.
        distance: Path length into the ball [m]; default: from ``q0``'s end point to the ball.
        speed: Speed at the ball [m/s], at most twice the mean ``distance / hit_time``; default
            the mean.
        brake_time: Time to rest after the hit [s]; default ``hit_time / 4``, halved while the
            follow-through leaves the workspace.
        dt: Control period [s].
        iterations: Most fixed-point iterations of the direction field.
        blend: Weight of the new field in each iteration (0-1]; smaller is steadier.
        tolerance_deg: Stop when the field's directions move less than this [deg] on average,
            weighted by the speed.
        controller: The feedback that will execute the swing (`sfcore.control`): the field is
            then the closed loop's predicted error; None: feed-forward.
        torque_fraction: Signal-dependent noise's ``c`` (``noise_variance`` its floor); 0: constant.

    Returns:
        The trajectory (``source="windup"``; status ``"ok"``, ``"not_converged"`` when the field
        did not settle (then the best swing tried: within the torque limits first, then the
        smallest predicted angle), ``"torque_limit"`` when a joint needs more than its URDF
        effort limit);
        ``params`` records the start point, the iterations, the predicted mean angle between the
        error's principal axis and the tangent before the hit and the angle at the hit.
    """
    target = as_vector(target, "target", arm.m)
    dt = real_number(dt, "dt", positive=True)
    hit_time = bounded_duration(hit_time, "hit_time", dt)
    iterations = positive_int(iterations, "iterations")
    blend = real_number(blend, "blend", positive=True)
    if blend > 1.0:
        raise InvalidInputError(f"blend should be in (0, 1], got {blend}")
    variance = per_joint(noise_variance, "noise_variance", arm.n)
    noise = noise_model(variance, torque_fraction, arm.n)
    q_reference = arm.check_q(q0, "q0")
    p_reference = arm.position(q_reference)
    length = float(np.linalg.norm(target - p_reference)) if distance is None else real_number(
        distance, "distance", positive=True)
    if length < 1e-6:
        raise InvalidInputError("the ball is at the start point: give distance= (the swing's length [m])")
    mean_speed = length / hit_time
    speed = mean_speed if speed is None else real_number(speed, "speed", positive=True)
    if speed > 2.0 * mean_speed * (1 + 1e-9):
        raise InvalidInputError(f"speed should be at most twice the mean speed, {2 * mean_speed:.4g} m/s (a faster "
                                f"pass would back up on the way), got {speed:.4g}")
    brake_time = hit_time / 4 if brake_time is None else bounded_duration(brake_time, "brake_time", dt)
    hit_index = int(round(hit_time / dt))
    t_fine = np.arange(2 * hit_index + 1) * (dt / 2)
    axes = np.tile((target - p_reference) / np.linalg.norm(target - p_reference), (t_fine.size, 1))
    samples = np.unique(np.linspace(1, hit_index, min(hit_index, 60)).astype(int))
    weight = np.abs(speed_profile(t_fine / hit_time, length, hit_time, speed))
    q_start, status = q_reference, "not_converged"
    best: tuple[tuple[bool, float], Trajectory, np.ndarray, float] | None = None  # rank, swing, angles, moved
    used = 0
    for _ in range(iterations):
        used += 1
        position, velocity, acceleration = _swing(target, axes, t_fine, hit_time, length, speed)
        try:
            q_try = solve_ik(arm, position[0], q_start, label="the wind-up point")
            trajectory, brake_time = follow_with_brake(arm, q_try, (t_fine, position, velocity, acceleration),
                                                       target, hit_time, brake_time, dt, "windup")
        except UnreachableError:
            if best is None:
                raise
            break  # the field leads out of reach: the best swing so far is the answer
        q_start = q_try
        predicted = np.linalg.eigh(propagate_covariance(arm, trajectory, variance, controller=controller,
                                                       noise=noise).covariance[: hit_index + 1])[1]
        field = predicted[:, :, -1]
        field[0] = field[1]  # no error yet at the start: the first step's direction
        # principal axes have no sign: make the field continuous in time, then point it the path's way
        turns = np.sign(np.sum(field[1:] * field[:-1], axis=1))
        field[1:] *= np.cumprod(np.where(turns == 0, 1.0, turns))[:, None]
        if np.sum(field * axes[0::2]) < 0:
            field = -field
        fine = np.empty_like(axes)
        fine[0::2] = field
        fine[1::2] = field[:-1] + field[1:]
        fine /= np.linalg.norm(fine, axis=1, keepdims=True)
        # how far the field moved, weighted by the speed: where the swing is slow it barely
        # shapes the path (and near the start, where the error is still round, its axis wanders)
        moved = float(np.sum(weight * _line_angle(fine, axes)) / np.sum(weight))
        moving = samples[np.linalg.norm(trajectory.p_dot[samples], axis=1) > 1e-3]
        angles = _line_angle(field[moving], trajectory.p_dot[moving])
        rank = (torque_over_limit(arm, trajectory) > 1.0, float(np.mean(angles)))  # within the limits first
        if best is None or less(rank, best[0]):  # a tie within rounding keeps the earlier swing
            best = (rank, trajectory, angles, moved)
        if moved < tolerance_deg:
            status = "ok"
            best = (rank, trajectory, angles, moved)  # the settled swing, whatever came before
            break
        axes = (1.0 - blend) * axes + blend * fine
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    assert best is not None
    _, trajectory, angles, moved = best
    ratio = torque_over_limit(arm, trajectory)
    if ratio > 1.0:
        status = "torque_limit"  # never silent: the plan needs more than the URDF allows
    params = {"start": trajectory.p[0].tolist(), "iterations": used, "field_moved_deg": moved,
              "predicted_mean_angle_before_hit_deg": float(np.mean(angles)) if angles.size else float("nan"),
              "predicted_axis_to_tangent_deg": float(angles[-1]) if angles.size else float("nan"),
              "distance": length, "speed": speed, "brake_time": brake_time, "peak_torque_over_limit": ratio}
    return trajectory.replace(status=status, params=params)
