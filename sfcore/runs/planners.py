"""The motion kinds a config can name (``[motions.NAME] kind``): a registry of planners, each a
function of one frozen `Task` and its motion's keys.

The config reads the registry for the kinds it accepts and the keys each reads (another kind's
key set away from its default is refused); the scenario plans every motion through it and gives
the fair baselines each kind supports. Adding a planner is one function and one `register`
line::

    def plan_hold(task: Task, motion: Any) -> Trajectory:
        ...  # plan from task.arm, task.q0, task.target, ... and the motion's keys (motion.duration)

    register(Planner("hold", plan_hold, keys=frozenset({"duration"}), hits=False))

and ``kind = "hold"`` then plans in every config, ``sfcore run`` included (tests/test_planners.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import Controller
from ..model import Arm
from ..planning import (
    Gains,
    PlannerGains,
    plan_aligned_hit,
    plan_hitting,
    plan_optimised_hit,
    plan_optimised_windup,
    plan_windup_hit,
    straight_line,
)
from ..trajectory import Trajectory


@dataclass(frozen=True)
class Task:
    """What every planner plans from, resolved from the config once.

    Attributes:
        arm: The arm.
        q0: Start posture, shape ``(n,)`` [rad or m].
        start: Start point, shape ``(m,)`` [m].
        target: Ball centre, shape ``(m,)`` [m].
        hit_time: When to pass the ball [s] (the motion's own, else the first potential-field
            motion's, else 0.3 s), for kinds that take one (`Planner.uses_hit_time`); else None.
        radius: Hit radius (D_t + D_b) / 2 [m].
        ball_diameter: D_t [m].
        noise_variance: Torque-noise variance, shape ``(1,)`` or ``(n,)`` [N^2 m^2].
        noise_period: Noise period [s].
        seed: The run's noise seed; planners that sample use ``seed + 1`` (never the run's trials).
        torque_fraction: Signal-dependent noise's ``c``, shape ``(1,)`` or ``(n,)`` (zero: constant noise).
        controller: The feedback that executes the motion, or None (feed-forward).
        dt: Control period [s].
    """

    arm: Arm
    q0: np.ndarray
    start: np.ndarray
    target: np.ndarray
    hit_time: float | None
    radius: float
    ball_diameter: float
    noise_variance: np.ndarray
    noise_period: float
    seed: int
    torque_fraction: np.ndarray
    controller: Controller | None
    dt: float


@dataclass(frozen=True)
class Planner:
    """One motion kind.

    Attributes:
        kind: Its name in configs (``kind = "..."``).
        plan: ``(task, motion) -> Trajectory``; ``motion`` is the ``[motions.NAME]`` table as a
            `sfcore.runs.config.MotionConfig` (its keys as attributes).
        keys: The keys of ``[motions.NAME]`` it reads (besides ``kind``).
        hits: It passes a ball at a hit time, so it is judged against the time-matched lines
            (``baselines``); False for a plain motion such as the straight line.
        uses_hit_time: It takes the task's hit time (its ``hit_time`` key, else the first
            potential-field motion's).
        k_s_zero: It has a singular-direction force to switch off (the ``k_s_zero`` baseline).
        doc: One line for the docs and the config's schema.
    """

    kind: str
    plan: Callable[[Task, Any], Trajectory]
    keys: frozenset[str]
    hits: bool = True
    uses_hit_time: bool = False
    k_s_zero: bool = False
    doc: str = ""


#: The registered planners, by kind, in the order they were registered.
PLANNERS: dict[str, Planner] = {}


def register(planner: Planner) -> Planner:
    """Add a planner (or replace the one of the same kind); returns it."""
    if not isinstance(planner, Planner):
        raise TypeError(f"register takes a sfcore.runs.planners.Planner, got {type(planner).__name__}")
    PLANNERS[planner.kind] = planner
    return planner


def unregister(kind: str) -> None:
    """Remove a planner (tests add toy ones)."""
    PLANNERS.pop(kind, None)


def line_end(motion: Any, start: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Where a straight-line motion from ``start`` ends [m]: its ``end``, ``start + end_offset``,
    else the ball ``target``.
    """
    if motion.end is not None:
        return np.asarray(motion.end)
    if motion.end_offset is not None:
        return start + np.asarray(motion.end_offset)
    return target


# ---------------------------------------------------------------------------- the built-in kinds
def _potential_field(task: Task, motion: Any) -> Trajectory:
    gains = PlannerGains(Gains(motion.k_s, motion.k_h, motion.k_d),
                         Gains(motion.k_s_after, motion.k_h_after, motion.k_d_after))
    return plan_hitting(task.arm, task.target, q0=task.q0, gains=gains, ball_diameter=task.ball_diameter,
                        stop_speed=motion.stop_speed, dt=task.dt, time_limit=motion.time_limit,
                        block_normalized=motion.block_normalized, direction=motion.direction,
                        gramian_horizon=motion.gramian_horizon, noise_variance=task.noise_variance,
                        noise_period=task.noise_period, controller=task.controller)  # the direction only


def _aligned(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None
    return plan_aligned_hit(task.arm, task.target, task.hit_time, q0=task.q0, speed=motion.speed,
                            noise_variance=task.noise_variance, dt=task.dt, controller=task.controller,
                            torque_fraction=task.torque_fraction)


def _windup(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None
    if motion.speed is not None:
        return plan_windup_hit(task.arm, task.target, task.hit_time, task.q0, noise_variance=task.noise_variance,
                               distance=motion.distance, speed=motion.speed, dt=task.dt, controller=task.controller,
                               torque_fraction=task.torque_fraction)
    # the speed at the ball: the best of a few, by the planner's own trials (seed + 1)
    return plan_optimised_windup(task.arm, task.target, task.hit_time, task.radius, task.q0, task.noise_variance,
                                 period=task.noise_period, dt=task.dt, distance=motion.distance,
                                 trials=motion.planner_trials, seed=task.seed + 1, controller=task.controller,
                                 torque_fraction=task.torque_fraction)


def _optimised(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None
    return plan_optimised_hit(task.arm, task.target, task.hit_time, task.radius, task.q0, task.noise_variance,
                              period=task.noise_period, dt=task.dt, max_speed_ratio=motion.max_speed_ratio,
                              evaluations=motion.evaluations, trials=motion.planner_trials, seed=task.seed + 1,
                              controller=task.controller, torque_fraction=task.torque_fraction)


def _straight_line(task: Task, motion: Any) -> Trajectory:
    end = line_end(motion, task.start, task.target)
    return straight_line(task.arm, task.start, end, motion.duration, dt=task.dt, q_init=task.q0)


_BASELINES = frozenset({"baselines"})
register(Planner("potential_field", _potential_field, frozenset({
    "k_s", "k_h", "k_d", "k_s_after", "k_h_after", "k_d_after", "stop_speed", "time_limit", "block_normalized",
    "direction", "gramian_horizon"}) | _BASELINES, k_s_zero=True,
    doc="the paper's potential field, eq. (14)-(18) (sfcore.plan_hitting)"))
register(Planner("straight_line", _straight_line, frozenset({"end", "end_offset", "duration"}), hits=False,
                 doc="the paper's minimum-jerk straight line, eq. (13) (sfcore.straight_line)"))
register(Planner("aligned", _aligned, frozenset({"hit_time", "speed"}) | _BASELINES, uses_hit_time=True,
                 doc="the predicted error along the path at the ball (sfcore.planning.aligned)"))
register(Planner("optimised", _optimised,
                 frozenset({"hit_time", "max_speed_ratio", "evaluations", "planner_trials"}) | _BASELINES,
                 uses_hit_time=True, doc="direction and speed at the ball for the largest sampled batting average"))
register(Planner("windup", _windup, frozenset({"hit_time", "speed", "distance", "planner_trials"}) | _BASELINES,
                 uses_hit_time=True, doc="the start chosen so that the error runs along the whole swing"))
