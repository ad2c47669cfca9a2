"""Beyond the paper, a fair baseline for timing: the best-timed line (issue 35). The minimum-jerk
straight line from the start through the ball, with its hit time searched within a window: the
best line a user free to choose the speed could have run. A planner that beats only the line at
its own hit time may win by timing alone; one that beats this line wins by its path.

The hit time is chosen by the linear prediction (`sfcore.prediction`), not by sampling: among the
candidates within the URDF's effort, velocity and joint position limits, the one whose predicted error across the
path at the ball is smallest (its root-mean-square normal spread, which r95 scales with in the
linear regime); a tie within rounding goes to the earlier time (`sfcore.ties`). Candidates over a
limit count only if all are, and then the least over wins, with status ``"over_limits"``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import as_vector, bounded_duration, positive_int
from ..control import Controller
from ..exceptions import InvalidInputError, SfcoreError, UnreachableError
from ..integration import euler_rates
from ..inverse_dynamics import rnea_batch
from ..limits import earliest_hit, joint_over_limit, speed_over_limit, torque_over_limit
from ..model import Arm
from ..noise import NoiseModel
from ..prediction import normal_spread, propagate_covariance
from ..ties import first_least
from ..trajectory import Trajectory
from .gradient_workers import default_workers, mapped_in_parallel
from .straight_line import retimed_line_in_reach


def checked_window(window: tuple[float, float], dt: float) -> tuple[float, float]:
    """``(t_min, t_max)`` [s] as floats, checked: finite, ``0 < t_min < t_max``, ``t_max`` a motion
    of at most the longest duration at ``dt``.

    Raises:
        InvalidInputError: Otherwise.
    """
    t_min, t_max = (float(x) for x in window)
    if not (np.isfinite(t_min) and np.isfinite(t_max) and 0.0 < t_min < t_max):
        raise InvalidInputError(f"the hit window should be [t_min, t_max] with 0 < t_min < t_max [s], got {window}")
    bounded_duration(t_max, "the hit window's end", dt)
    return t_min, t_max


def checked_speed_range(hit_speed: tuple[float, float]) -> tuple[float, float]:
    """``(v_min, v_max)`` [m/s] as floats, checked: finite, ``0 <= v_min < v_max``.

    Raises:
        InvalidInputError: Otherwise.
    """
    v_min, v_max = (float(x) for x in hit_speed)
    if not (np.isfinite(v_min) and np.isfinite(v_max) and 0.0 <= v_min < v_max):
        raise InvalidInputError(f"hit_speed should be [v_min, v_max] with 0 <= v_min < v_max [m/s], got {hit_speed}")
    return v_min, v_max


def speed_at_ball(trajectory: Trajectory, target: np.ndarray) -> float:
    """The end point's speed where the nominal path comes closest to ``target`` [m/s]."""
    k = int(np.argmin(np.linalg.norm(trajectory.p - target, axis=1)))
    return float(np.linalg.norm(trajectory.p_dot[k]))


def best_hit_time(arm: Arm, plan_at: Callable[[float], Trajectory], target: np.ndarray, window: tuple[float, float],
                  *, noise_variance: ArrayLike, candidates: int = 25, dt: float = 1e-3, period: float = 1e-3,
                  controller: Controller | None = None, noise: NoiseModel | None = None,
                  refinements: int = 4, hit_speed: tuple[float, float] | None = None,
                  workers: int | None = None) -> tuple[Trajectory, dict[str, Any]]:
    """The motion ``plan_at(hit_time)`` whose hit time in ``window`` gives the least predicted
    error across the path at ``target``, within the URDF's limits (the module docstring's rule):
    ``candidates`` times evenly over the window, then ``refinements`` halvings around the best.
    With ``hit_speed = (v_min, v_max)`` [m/s], only motions whose speed at the ball is within it
    are candidates. The times are planned on ``workers`` processes (`mapped_in_parallel`; default
    `default_workers`), the same plan for any number.

    Returns:
        The motion and a record: the hit time, the window, the limit ratios of the chosen motion,
        every candidate's predicted spread [m] (None when over a limit) and limit ratio, and
        ``over_limits`` (True when no candidate is within them: effort, velocity and joint
        position limits; within the effort and velocity limits ranks first, then within the
        joints', then the spread).

    Raises:
        InvalidInputError: An empty or negative window, or fewer than 2 candidates.
        UnreachableError: No hit time in the window gives a motion the arm can follow.
    """
    t_min, t_max = checked_window(window, dt)
    candidates = positive_int(candidates, "candidates")
    if candidates < 2:
        raise InvalidInputError(f"candidates should be at least 2, got {candidates}")
    variance = np.asarray(noise_variance, dtype=float)
    workers = default_workers() if workers is None else positive_int(workers, "workers")
    tried: dict[float, tuple[tuple[bool, bool, float], Trajectory, float, float]] = {}

    def candidate(hit_time: float) -> tuple[tuple[bool, bool, float], Trajectory, float, float] | None:
        try:
            motion = plan_at(hit_time)
            prediction = propagate_covariance(arm, motion, variance, period=period, controller=controller,
                                              noise=noise)
            spread = normal_spread(motion, prediction, target)
        except SfcoreError:  # out of reach, or at rest at the ball: not a candidate
            return None
        if hit_speed is not None and not hit_speed[0] <= speed_at_ball(motion, target) <= hit_speed[1]:
            return None
        torque, speed = torque_over_limit(arm, motion), speed_over_limit(arm, motion)
        over = max(torque, speed)
        # past a joint's position limit ranks after within them, but by the spread: a line's
        # joint path is the same at every hit time, so its excursion would tie them all
        return ((over > 1.0, joint_over_limit(arm, motion) > 0.0, spread if over <= 1.0 else over), motion,
                torque, speed)

    with mapped_in_parallel(candidate, workers) as mapped:  # each time planned on its own, the same anywhere

        def attempt(times: list[float]) -> None:
            times = list(dict.fromkeys(round(round(t / dt) * dt, 12) for t in times))
            times = [t for t in times if t not in tried and t_min - 1e-12 <= t <= t_max + 1e-12]
            for hit_time, entry in zip(times, mapped(times)):
                if entry is not None:
                    tried[hit_time] = entry

        attempt([float(t) for t in np.linspace(t_min, t_max, candidates)])
        if not tried:
            at_speed = "" if hit_speed is None else f" at a speed in [{hit_speed[0]}, {hit_speed[1]}] m/s"
            raise UnreachableError(f"no motion through the ball at a hit time in [{t_min}, {t_max}] s{at_speed} can "
                                   f"be followed by {arm.name}")
        step = (t_max - t_min) / (candidates - 1)
        for _ in range(refinements):  # halve the grid around the best so far
            step /= 2.0
            best = first_least(sorted(tried), key=lambda t: tried[t][0])
            attempt([best - step, best + step])
    best = first_least(sorted(tried), key=lambda t: tried[t][0])  # a tie: the earlier hit time
    (over_effort, past_joints, _), motion, torque, speed = tried[best]
    over_limits = over_effort or past_joints
    record = {"hit_time": best, "window": [t_min, t_max], "peak_torque_over_limit": torque,
              "peak_speed_over_limit": speed, "joint_over_limit": joint_over_limit(arm, motion),
              "over_limits": over_limits,
              "candidates": {f"{t:.4f}": {"normal_spread_m": None if score[0] else score[2],
                                          "over_limit": max(torque_t, speed_t), "past_joint_limits": score[1]}
                             for t, (score, _, torque_t, speed_t) in sorted(tried.items())}}
    return motion, record


def at_own_best_time(arm: Arm, plan_at: Callable[[float], Trajectory], target: np.ndarray,
                     window: tuple[float, float], *, noise_variance: ArrayLike, candidates: int = 13, dt: float = 1e-3,
                     period: float = 1e-3, controller: Controller | None = None,
                     noise: NoiseModel | None = None) -> Trajectory:
    """``plan_at(hit_time)`` (a planner at a given hit time: the aligned hit, the wind-up swing) at
    the hit time in ``window`` with the least predicted error across the path within the limits
    (`best_hit_time`, ``candidates`` times then 4 refinements), its search in
    ``params["hit_time_search"]``; status ``"over_limits"`` when no time keeps it within them.

    Raises:
        UnreachableError: No hit time in the window gives a motion the arm can follow.
    """
    hit, record = best_hit_time(arm, plan_at, target, window, noise_variance=noise_variance, candidates=candidates,
                                dt=dt, period=period, controller=controller, noise=noise)
    return hit.replace(params={**hit.params, "hit_time_search": record},
                       status="over_limits" if record["over_limits"] else hit.status)


def played_by_euler(arm: Arm, motion: Trajectory) -> Trajectory:
    """``motion`` with the rates the simulator's Euler step turns back into its postures
    (`sfcore.integration.euler_rates`) and their RNEA torques: retraced exactly without noise.
    A fair line beside the best motion, which is sampled so too.
    """
    v, a, tau, p_dot = euler_played(arm, motion.q, motion.dt)
    return motion.replace(v=v, a=a, tau=tau, p_dot=p_dot)


def euler_played(arm: Arm, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For postures ``q (T, n)`` every ``dt``: the Euler step's own rates (`euler_rates`), their
    RNEA torques and the end point's velocity, ``v, a, tau (T, n)`` and ``p_dot (T, m)``.
    """
    v, a, tau = euler_torques(arm, q, dt)
    return v, a, tau, tip_velocities(arm, q, v)


def euler_torques(arm: Arm, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`euler_played` without the end point: ``v, a, tau (T, n)``."""
    v, a = euler_rates(q, dt)
    tau = rnea_batch(arm.dynamics, q, v, a, np.empty_like(q))  # compiled: the best motion calls it per evaluation
    return v, a, tau


def tip_velocities(arm: Arm, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The end point's velocity at the states ``q, v (T, n)``, shape ``(T, m)`` [m/s]."""
    return np.einsum("kmn,kn->km", arm.jacobian_batch(q), v)


def plan_best_timed_line(arm: Arm, start: ArrayLike, target: ArrayLike, window: tuple[float, float], *,
                         noise_variance: ArrayLike, candidates: int = 25, stretch: float = 1.5, dt: float = 1e-3,
                         q_init: ArrayLike | None = None, period: float = 1e-3, controller: Controller | None = None,
                         noise: NoiseModel | None = None, hit_speed: tuple[float, float] | None = None) -> Trajectory:
    """The straight line through the ball whose hit time in ``window`` gives the smallest
    predicted error across the path at the ball, within the limits (`best_hit_time`).

    Args:
        arm: The arm.
        start: Start point, shape ``(m,)`` [m].
        target: Ball centre, shape ``(m,)`` [m].
        window: ``(t_min, t_max)``, the hit times searched [s], ``0 < t_min < t_max``.
        noise_variance: Torque-noise variance, scalar or shape ``(n,)`` [N^2 m^2] (the floor of
            ``noise``).
        candidates: Hit times tried, evenly spaced over the window (then the best's neighbours halved).
        stretch: How far past the ball the line goes, in multiples of the distance to it.
        dt: Control period [s].
        q_init: Posture to start the IK from, shape ``(n,)`` [rad or m].
        period: Noise period [s].
        controller: The feedback that executes the line (None: feed-forward).
        noise: A signal-dependent model, if any (its variance then depends on the torque).
        hit_speed: ``(v_min, v_max)``: the end point's speed the hit needs at the ball [m/s]; the
            window is first narrowed to the hit times whose line passes at such a speed (a line's
            speed at the ball goes as one over its hit time).

    Returns:
        The line (``source="best_timed_line"``), ``params`` holding `best_hit_time`'s record.
        Status ``"ok"``, or ``"over_limits"`` when no hit time keeps it within the limits.

    Raises:
        InvalidInputError: An empty or negative window or speed range, or fewer than 2 candidates.
        UnreachableError: No hit time in the window gives a line the arm can follow (at the speed).
    """
    start, target = as_vector(start, "start", arm.m), as_vector(target, "target", arm.m)
    window = checked_window(window, dt)
    if (earliest := earliest_hit(arm, start, target)) > window[1]:
        raise UnreachableError(f"the ball is {np.linalg.norm(target - start):.3g} m from the start: within "
                               f"{arm.name}'s velocity limits no motion reaches it before {earliest:.3g} s, after the "
                               f"hit window's end, {window[1]} s; widen the window")

    reach = [stretch]  # the longest follow-through that stayed in the workspace: the path is the same at every time

    def plan_at(t: float) -> Trajectory:
        line = retimed_line_in_reach(arm, start, target, t, stretch=reach[0], dt=dt, q_init=q_init)
        reach[0] = line.params["stretch"]
        return played_by_euler(arm, line)

    if hit_speed is not None:
        v_min, v_max = hit_speed = checked_speed_range(hit_speed)
        middle = round(0.5 * (window[0] + window[1]) / dt) * dt
        distance = speed_at_ball(plan_at(middle), target) * middle  # speed x hit time, the same for every line
        narrowed = (max(window[0], distance / v_max), min(window[1], distance / v_min if v_min > 0 else np.inf))
        if not narrowed[0] < narrowed[1]:
            raise UnreachableError(f"no line through the ball within the hit window {list(window)} s passes it at "
                                   f"{v_min}-{v_max} m/s (its speed there is {distance / window[1]:.3g}-"
                                   f"{distance / window[0]:.3g} m/s)")
        window = narrowed
    line, record = best_hit_time(arm, plan_at, target, window, noise_variance=noise_variance, candidates=candidates,
                                 dt=dt, period=period, controller=controller, noise=noise, hit_speed=hit_speed)
    return line.replace(source="best_timed_line", status="over_limits" if record["over_limits"] else "ok",
                        params={**line.params, **record})
