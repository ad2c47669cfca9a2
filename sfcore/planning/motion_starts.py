"""Where the best motion's search starts (`sfcore.planning.best_motion`) besides the best-timed
line and its retimed copies: the planners that point the error along the path, at the line's
hit time or their own, fitted into the best motion's family (`sfcore.planning.motion_family`).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import SfcoreError
from ..trajectory import Trajectory
from .aligned import plan_aligned
from .best_timed import at_own_best_time
from .motion_family import fit, snapped
from .motion_objective import MotionProblem
from .windup import plan_windup


def windup_start(problem: MotionProblem, line: Trajectory, hit_index: int,
                 hit_speed: tuple[float, float] | None) -> list[np.ndarray]:
    """The wind-up swing (`sfcore.planning.windup`) at the line's hit time, the run-up long and at
    the middle of ``hit_speed`` (or its mean speed), fitted into the family: a start of its own,
    chosen so that the error runs along the path (none if it cannot be planned within the limits).
    """
    arm, dt = problem.arm, problem.dt
    share = problem.noise.command_share(arm.n) if problem.noise is not None else 0.0
    try:
        swing = plan_windup(arm, problem.target, hit_index * dt, q0=line.q[0], noise_variance=problem.variance,
                            distance=problem.run_up, speed=None if hit_speed is None else 0.5 * sum(hit_speed),
                            dt=dt, controller=problem.controller, torque_fraction=share)
    except SfcoreError:
        return []
    if swing.status == "torque_limit":
        return []
    x = snapped(fit(swing, hit_index, problem.layout))
    x[0] = hit_index * dt
    return [x]


def aligned_start(problem: MotionProblem, line: Trajectory, window: tuple[float, float],
                  hit_speed: tuple[float, float] | None) -> list[np.ndarray]:
    """The aligned hit (`sfcore.planning.aligned`) at its own best hit time in ``window``
    (`at_own_best_time`, 13 times), at the middle of ``hit_speed`` (or its mean speed), from the
    line's start, fitted into the family: a start where the best-timed line is past a limit at
    every hit time, so that the search does not begin only from motions the arm cannot run (the
    Kinova's line feed-forward, 0.11 rad past a joint limit; none if it cannot be planned).
    """
    arm, dt = problem.arm, problem.dt
    share = problem.noise.command_share(arm.n) if problem.noise is not None else 0.0
    speed = None if hit_speed is None else 0.5 * sum(hit_speed)
    try:
        hit = at_own_best_time(arm, lambda t: plan_aligned(
            arm, problem.target, t, q0=line.q[0], speed=speed, noise_variance=problem.variance, dt=dt,
            controller=problem.controller, torque_fraction=share), problem.target, window,
            noise_variance=problem.variance, dt=dt, period=problem.period, controller=problem.controller,
            noise=problem.noise)
    except SfcoreError:
        return []
    hit_index = int(round(hit.params["hit_time_search"]["hit_time"] / dt))
    x = snapped(fit(hit, hit_index, problem.layout))
    x[0] = hit_index * dt
    return [x]
