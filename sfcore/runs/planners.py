"""The motion kinds a config can name (``[motions.NAME] kind``): a registry of planners, each a
function of one frozen `Task` and its motion's options, a dataclass of the kind's own keys.

The config reads the registry for the kinds it accepts and the keys each takes (its options'
fields; another kind's key set away from its default is refused) and resolves each
``[motions.NAME]`` table into its kind's options; the scenario plans every motion through it
and gives the fair baselines each kind supports. Adding a planner is one options class, one
function and one `register` line, in one file::

    @dataclass(frozen=True, kw_only=True)
    class HoldMotion(Motion):
        seconds: float = key("float", 0.4, must_be_positive, "how long to hold [s]")

    def plan_hold(task: Task, motion: HoldMotion) -> Trajectory:
        ...  # plan from task.arm, task.q0, task.target, ... and motion.seconds

    register(Planner("hold", plan_hold, HoldMotion, hits=False))

and ``kind = "hold"`` (with ``seconds = ...``) then plans in every config, ``sfcore run``
included (tests/test_planners.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..control import Controller
from ..exceptions import InvalidInputError, PlanningError, UnreachableError
from ..model import Arm
from ..noise import NoiseModel
from ..planning import (
    Gains,
    PlannerGains,
    plan_aligned,
    plan_best_motion,
    plan_best_timed_line,
    plan_optimised,
    plan_optimised_windup,
    plan_potential_field,
    plan_straight_line,
    plan_windup,
)
from ..planning.best_motion import GRADIENTS
from ..planning.best_timed import at_own_best_time
from ..planning.field_timing import plan_potential_field_at
from ..planning.potential_field import DIRECTIONS
from ..trajectory import Trajectory
from .registry import Kind, Registry, family, register
from .schema import (
    REQUIRED,
    Key,
    distinct_names_from,
    key,
    must_be_at_least_one,
    must_be_non_negative,
    must_be_positive,
    one_of,
    trial_count,
)


def _a_check_count(x: int) -> str | None:
    """A check: 0 (no sampled check) or a trial count of at least 2 (an r95 needs two trials)."""
    return None if x == 0 or (x >= 2 and trial_count(x) is None) else \
        f"must be 0 (no sampled check) or a trial count of at least 2 ({trial_count(x) or 'got 1'})"


def _a_window(x: tuple[float, ...]) -> str | None:
    """A check: two times ``[t_min, t_max]`` with ``0 < t_min < t_max`` [s]."""
    return None if len(x) == 2 and 0.0 < x[0] < x[1] else "must be [t_min, t_max] with 0 < t_min < t_max [s]"


def _a_speed_range(x: tuple[float, ...]) -> str | None:
    """A check: two speeds ``[v_min, v_max]`` with ``0 <= v_min < v_max`` [m/s]."""
    return None if len(x) == 2 and 0.0 <= x[0] < x[1] else "must be [v_min, v_max] with 0 <= v_min < v_max [m/s]"


#: The hit times a best-timed line searches when its motion gives no ``hit_window`` [s].
DEFAULT_HIT_WINDOW = (0.1, 1.0)

def _hit_window_key() -> Any:
    """``hit_window``, one declaration for the kinds that search their hit time."""
    return key("floats", None, _a_window,
               f"[t_min, t_max]: the hit times searched [s]; default {list(DEFAULT_HIT_WINDOW)}")


def _hit_speed_key() -> Any:
    """``hit_speed``, one declaration for the kinds that can be held to a speed at the ball."""
    return key("floats", None, _a_speed_range, "[v_min, v_max]: the end point's speed the hit needs at the ball "
               "[m/s]; default: any")


def _window(motion: Any) -> tuple[float, float]:
    """A motion's ``hit_window``, else `DEFAULT_HIT_WINDOW` [s]."""
    return DEFAULT_HIT_WINDOW if motion.hit_window is None else (motion.hit_window[0], motion.hit_window[1])


def _speed(motion: Any) -> tuple[float, float] | None:
    """A motion's ``hit_speed`` [m/s], or None."""
    return None if motion.hit_speed is None else (motion.hit_speed[0], motion.hit_speed[1])


#: The baselines a hitting motion can be compared with (``[motions.NAME] baselines``).
BASELINES = ("k_s_zero", "time_matched", "own_start")


# ---------------------------------------------------------------------------- the motions' keys
@dataclass(frozen=True, kw_only=True)
class Motion:
    """``[motions.NAME]``: the keys every motion has; each kind's options add its own."""

    name: str = field(default="", metadata={"kind": None})
    kind: str = key("str", REQUIRED, lambda x: None if x in PLANNERS else f"must be one of {list(PLANNERS)}",
                    "the planner (`sfcore.runs.planners.PLANNERS`)")


@dataclass(frozen=True, kw_only=True)
class HitMotion(Motion):
    """A motion that passes the ball, judged against its fair baselines."""

    baselines: tuple[str, ...] = key(
        "strings", ["k_s_zero", "time_matched"], distinct_names_from(*BASELINES),
        "fair comparisons run beside this motion: the same planner with k_s = 0, the straight line from the "
        "task's start through the ball retimed to pass it at this motion's hit time, and (own_start) that line "
        "from this motion's own start, for a motion that chooses its start (windup)")


@dataclass(frozen=True, kw_only=True)
class TimedHitMotion(HitMotion):
    """A hit at a given time (beyond the paper: sfcore.planning.aligned, .optimised, .windup)."""

    hit_time: float | None = key("float", None, must_be_positive,
                                 "when to pass the ball [s]; default: the first potential_field motion's hit "
                                 "time, else 0.3 s")


@dataclass(frozen=True, kw_only=True)
class SampledHitMotion(TimedHitMotion):
    """A hit chosen by the planner's own Monte Carlo trials."""

    planner_trials: int = key("int", 200, trial_count,
                              "Monte Carlo trials per candidate, of seed noise.seed + 1 (not the run's)")


@dataclass(frozen=True, kw_only=True)
class PotentialFieldMotion(HitMotion):
    """``kind = "potential_field"``: the paper's planner, eq. (14)-(18)."""

    k_s: float = key("float", 35.0, must_be_non_negative, "eq. (15) gain before the hit [N/m]")
    k_h: float = key("float", 75.0, must_be_non_negative, "eq. (16) attraction before the hit [N]")
    k_d: float = key("float", 30.0, must_be_non_negative, "eq. (17) damping before the hit [N s/m]")
    k_s_after: float = key("float", 0.0, must_be_non_negative, "k_s after the hit [N/m]")
    k_h_after: float = key("float", 0.0, must_be_non_negative, "k_h after the hit [N]")
    k_d_after: float = key("float", 40.0, must_be_non_negative, "k_d after the hit [N s/m]")
    stop_speed: float = key("float", 0.005, must_be_positive, "end of motion after the hit [m/s]")
    time_limit: float = key("float", 2.0, must_be_positive, "longest motion [s]")
    block_normalized: bool = key("bool", False, doc="u_N1 from the block-normalised N")
    direction: str = key("str", "N", one_of(*DIRECTIONS), "source of the f_s direction")
    gramian_horizon: float = key("float", 0.1, must_be_positive, "horizon of the Gramian direction [s]")
    switch_radius: float | None = key("float", None, must_be_positive,
                                      "the distance from the ball's centre at which the field counts its hit and "
                                      "switches to its after-hit gains [m]; default the ball's radius, the paper's: "
                                      "its motion then passes up to that far off the centre")
    hit_window: tuple[float, ...] | None = key("floats", None, _a_window,
                                               "[t_min, t_max]: search the hit time there (the least predicted "
                                               "error across the path within the limits), the gains scaled to "
                                               "retime the field (sfcore.planning.field_timing), instead of "
                                               "the gains' own timing [s]")


@dataclass(frozen=True, kw_only=True)
class StraightLineMotion(Motion):
    """``kind = "straight_line"``: the paper's minimum-jerk line, eq. (13)."""

    end: tuple[float, ...] | None = key("vector", None, doc="end of the line [m]; default: the target")
    end_offset: tuple[float, ...] | None = key("vector", None, doc="end = start + this [m]")
    duration: float = key("float", 0.4, must_be_positive, "line motion time t_f [s]")


@dataclass(frozen=True, kw_only=True)
class AlignedMotion(TimedHitMotion):
    """``kind = "aligned"``: the predicted error along the path at the ball."""

    speed: float | None = key("float", None, must_be_positive,
                              "end-point speed at the ball [m/s]; default: the approach's mean speed")
    hit_window: tuple[float, ...] | None = key("floats", None, _a_window,
                                               "[t_min, t_max]: search the hit time there (the least predicted "
                                               "error across the path within the limits) instead of hit_time [s]")


@dataclass(frozen=True, kw_only=True)
class OptimisedMotion(SampledHitMotion):
    """``kind = "optimised"``: arrival direction and speed for the largest sampled batting average."""

    max_speed_ratio: float = key("float", 4.0, must_be_at_least_one,
                                 "fastest speed at the ball, in multiples of the approach's mean speed")
    evaluations: int = key("int", 60, trial_count, "most candidate motions the search tries")
    hit_window: tuple[float, ...] | None = key("floats", None, _a_window,
                                               "[t_min, t_max]: search the hit time there (the least predicted "
                                               "error across the path within the limits, each time's hit "
                                               "optimised by its trials) instead of hit_time [s]")


@dataclass(frozen=True, kw_only=True)
class WindupMotion(SampledHitMotion):
    """``kind = "windup"``: the start chosen so that the error runs along the whole swing."""

    speed: float | None = key("float", None, must_be_positive,
                              "end-point speed at the ball [m/s]; default: the best of 0.5-2 times the "
                              "approach's mean speed by the planner's own trials")
    distance: float | None = key("float", None, must_be_positive,
                                 "length of the swing into the ball [m]; default: from the task's start")
    hit_window: tuple[float, ...] | None = key("floats", None, _a_window,
                                               "[t_min, t_max]: search the hit time there (the least predicted "
                                               "error across the path within the limits) instead of hit_time [s], "
                                               "at the speed given, else the swing's mean speed")


@dataclass(frozen=True, kw_only=True)
class BestTimedLineMotion(Motion):
    """``kind = "best_timed_line"``: the straight line through the ball at its best hit time."""

    hit_window: tuple[float, ...] | None = _hit_window_key()
    candidates: int = key("int", 25, trial_count, "hit times tried evenly over the window, before refining")
    hit_speed: tuple[float, ...] | None = _hit_speed_key()


@dataclass(frozen=True, kw_only=True)
class BestMotion(HitMotion):
    """``kind = "best_motion"``: the whole motion and hit time with the least predicted r95."""

    hit_window: tuple[float, ...] | None = _hit_window_key()
    hit_speed: tuple[float, ...] | None = _hit_speed_key()
    bumps: int = key("int", 3, trial_count, "shape functions per joint on top of the quintic approach")
    iterations: int = key("int", 80, trial_count, "most SLSQP iterations (gradients) from each start")
    free_start: bool = key("bool", False, doc="the start posture chosen too, within the joint limits, with a "
                           "run-up at least the task's start-to-ball distance; the wind-up swing one more start")
    check_trials: int = key("int", 1000, _a_check_count, "Monte Carlo trials of each candidate in the sampled "
                            "final check (seed: the run's + 1); 0: the prediction alone decides")
    gradient: str = key("str", "adjoint", one_of(*GRADIENTS), "the predicted r95's gradient: by the covariance "
                        "recursion's adjoint (feed-forward and computed torque), or 'differences' (a prediction "
                        "per variable, the plans before session 29)")


@dataclass(frozen=True)
class Task:
    """What every planner plans from, resolved from the config once.

    Attributes:
        arm: The arm.
        q0: Start posture, shape ``(n,)`` [rad or m].
        start: Start point, shape ``(m,)`` [m].
        target: Ball centre, shape ``(m,)`` [m].
        hit_time: When to pass the ball [s] (the motion's own, else that of the first motion whose
            kind `Planner.lends_hit_time`, else 0.3 s), for kinds that take one
            (`Planner.uses_hit_time`); else None.
        radius: Hit radius (D_t + D_b) / 2 [m].
        ball_diameter: D_t [m].
        noise: The run's torque noise (`sfcore.NoiseModel`, of the run's seed).
        noise_period: Noise period [s].
        seed: The run's noise seed; planners that sample use ``seed + 1`` (never the run's trials).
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
    noise: NoiseModel
    noise_period: float
    seed: int
    controller: Controller | None
    dt: float
    #: Plans the run's motions share (the best-timed line of a window, planned once), by key.
    shared: dict[Any, Trajectory] = field(default_factory=dict, compare=False, repr=False)

    @property
    def noise_variance(self) -> np.ndarray:
        """The noise's (floor) variance per joint, shape ``(n,)`` [N^2 m^2].

        Raises:
            InvalidInputError: A noise model that gives none (it only samples): a planner that
                predicts cannot plan under it.
        """
        floor = self.noise.floor_variance(self.arm.n)
        if floor is None:
            raise InvalidInputError(f"{type(self.noise).__name__} gives no floor_variance: this planner predicts the "
                                    f"error and needs the noise's variance")
        return floor

    @property
    def torque_fraction(self) -> np.ndarray:
        """The noise's share ``c`` of the command per joint, shape ``(n,)`` (zero: constant noise)."""
        return self.noise.command_share(self.arm.n)

    @property
    def prediction_noise(self) -> NoiseModel | None:
        """The noise for a planner's prediction: the model when it depends on the command, else
        None (the prediction then takes `noise_variance`).
        """
        return self.noise if self.noise.depends_on_command else None


@dataclass(frozen=True)
class Planner(Kind):
    """One motion kind.

    Attributes:
        kind: Its name in configs (``kind = "..."``).
        plan: ``(task, motion) -> Trajectory``; ``motion`` is the ``[motions.NAME]`` table
            resolved into ``options``.
        options: Its `Motion` subclass: the keys of ``[motions.NAME]`` it takes, as fields
            declared with `sfcore.runs.schema.key` (kind, default, check, meaning).
        hits: It passes a ball at a hit time, so it is judged against the time-matched lines
            (``baselines``); False for a plain motion such as the straight line.
        uses_hit_time: It takes the task's hit time (its ``hit_time`` key, else the hit time of
            the first motion whose kind `lends_hit_time`).
        k_s_zero: It has a singular-direction force to switch off (the ``k_s_zero`` baseline):
            its options have a ``k_s`` key, and the baseline is the motion with ``k_s = 0``.
        doc: One line for the docs and the config's schema.
        needs_limits: It holds the motion to every joint's effort and velocity limit, so the run
            refuses, before any work, an arm that gives a joint none (0).
        longest: ``motion -> seconds``: the longest motion it can plan with these options, for
            the memory estimate; None: its ``duration`` key, else 1.25 times its ``hit_time``,
            else 2 s.
        lends_hit_time: Its planned hit time is the one the kinds that `uses_hit_time` take when
            their motion gives none (the paper's potential field).
    """

    base: ClassVar[type] = Motion

    kind: str
    plan: Callable[[Task, Any], Trajectory]
    options: type[Motion]
    hits: bool = True
    uses_hit_time: bool = False
    k_s_zero: bool = False
    doc: str = ""
    needs_limits: bool = False
    longest: Callable[[Any], float] | None = None
    lends_hit_time: bool = False

    def check_entry(self) -> None:
        """A ``k_s_zero`` kind needs a ``k_s`` key (its baseline sets it to 0)."""
        if self.k_s_zero and "k_s" not in self.schema:
            raise TypeError(f"planner {self.kind!r}: k_s_zero=True sets the motion's k_s to 0 for its baseline, but "
                            f"{self.options.__name__} has no k_s key")

    def longest_motion(self, motion: Any) -> float:
        """The longest motion [s] it can plan with ``motion``'s options (`longest`)."""
        if self.longest is not None:
            return float(self.longest(motion))
        if isinstance(getattr(motion, "duration", None), float):
            return float(motion.duration)
        if self.uses_hit_time:
            return 1.25 * (getattr(motion, "hit_time", None) or 2.0)
        return 2.0


#: The registered planners, by kind, in the order they were registered.
PLANNERS: Registry[Planner] = family(Registry("planner", Planner))


def unregister(kind: str) -> None:
    """Remove a planner (tests add toy ones)."""
    PLANNERS.unregister(kind)


def motion_schema() -> dict[str, Key]:
    """Every key a ``[motions.NAME]`` table may hold: ``kind`` and the keys of the registered kinds."""
    return PLANNERS.schema()


def motion_names(motions: tuple[Motion, ...]) -> list[str]:
    """The names a run of these motions gives them (each planned motion, then its baselines)."""
    names = []
    for motion in motions:
        names.append(motion.name)
        planner = PLANNERS[motion.kind]
        if planner.hits:
            names += [f"{motion.name}_{kind_of}" for kind_of in getattr(motion, "baselines", ())
                      if planner.k_s_zero or kind_of != "k_s_zero"]
    return names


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
    switch_diameter = task.ball_diameter if motion.switch_radius is None else 2.0 * motion.switch_radius
    options = {"q0": task.q0, "ball_diameter": switch_diameter, "dt": task.dt,
               "block_normalized": motion.block_normalized, "direction": motion.direction,
               "gramian_horizon": motion.gramian_horizon, "noise_variance": task.noise_variance,
               "noise_period": task.noise_period, "controller": task.controller}  # the controller: the direction only
    reference = plan_potential_field(task.arm, task.target, gains=gains, stop_speed=motion.stop_speed,
                                     time_limit=motion.time_limit, **options)
    if motion.hit_window is None:
        return reference
    if reference.hit_time is None:
        why = ("meets a joint limit before the ball" if reference.status == "joint_limit" else
               f"does not reach the ball within time_limit = {motion.time_limit} s (raise time_limit or k_h)")
        raise PlanningError(f"the potential field of these gains {why}, status {reference.status!r}: no hit "
                            "time to retime it from")
    reference_hit_time = reference.hit_time
    try:
        return _at_own_best_time(task, motion, lambda t: plan_potential_field_at(
            task.arm, task.target, t, reference_hit_time, gains=gains, stop_speed=motion.stop_speed,
            time_limit=motion.time_limit, longest=_window_end(motion), **options))
    except UnreachableError:  # every retimed field failed `require_ok`: say why the gains' own did not settle
        raise PlanningError(f"no retiming of the potential field within hit_window = {list(motion.hit_window)} s "
                            f"hits and stops within its time limit (the gains' own plan: status "
                            f"{reference.status!r}, its hit at {reference_hit_time:.3f} s)") from None


def _field_longest(motion: Any) -> float:
    """The potential field's longest motion: its time limit, or with a hit window the retimed
    fields' (at most `_window_end`).
    """
    return motion.time_limit if motion.hit_window is None else max(motion.time_limit, _window_end(motion))


def _at_own_best_time(task: Task, motion: Any, plan_at: Callable[[float], Trajectory]) -> Trajectory:
    """``plan_at`` at its own best hit time in ``motion.hit_window`` (`at_own_best_time`, 13 times)."""
    return at_own_best_time(task.arm, plan_at, task.target, tuple(motion.hit_window),
                            noise_variance=task.noise_variance, candidates=13, dt=task.dt, period=task.noise_period,
                            controller=task.controller, noise=task.prediction_noise)


def _aligned(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None
    if motion.hit_window is not None:  # the aligned hit at its own best time
        return _at_own_best_time(task, motion, lambda t: plan_aligned(
            task.arm, task.target, t, q0=task.q0, speed=motion.speed, noise_variance=task.noise_variance, dt=task.dt,
            controller=task.controller, torque_fraction=task.torque_fraction))
    return plan_aligned(task.arm, task.target, task.hit_time, q0=task.q0, speed=motion.speed,
                            noise_variance=task.noise_variance, dt=task.dt, controller=task.controller,
                            torque_fraction=task.torque_fraction)


def _windup(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None
    if motion.hit_window is not None:  # the swing at its own best time, at the speed given or its mean speed
        return _at_own_best_time(task, motion, lambda t: plan_windup(
            task.arm, task.target, t, q0=task.q0, noise_variance=task.noise_variance, distance=motion.distance,
            speed=motion.speed, dt=task.dt, controller=task.controller, torque_fraction=task.torque_fraction))
    if motion.speed is not None:
        return plan_windup(task.arm, task.target, task.hit_time, q0=task.q0, noise_variance=task.noise_variance,
                               distance=motion.distance, speed=motion.speed, dt=task.dt, controller=task.controller,
                               torque_fraction=task.torque_fraction)
    # the speed at the ball: the best of a few, by the planner's own trials (seed + 1)
    return plan_optimised_windup(task.arm, task.target, task.hit_time, radius=task.radius, q0=task.q0,
                                 noise_variance=task.noise_variance,
                                 period=task.noise_period, dt=task.dt, distance=motion.distance,
                                 trials=motion.planner_trials, seed=task.seed + 1, controller=task.controller,
                                 torque_fraction=task.torque_fraction)


def _optimised(task: Task, motion: Any) -> Trajectory:
    assert task.hit_time is not None

    def plan_at(hit_time: float) -> Trajectory:
        return plan_optimised(task.arm, task.target, hit_time, radius=task.radius, q0=task.q0,
                              noise_variance=task.noise_variance, period=task.noise_period, dt=task.dt,
                              max_speed_ratio=motion.max_speed_ratio, evaluations=motion.evaluations,
                              trials=motion.planner_trials, seed=task.seed + 1, controller=task.controller,
                              torque_fraction=task.torque_fraction)

    if motion.hit_window is not None:  # the optimised hit at its own best time
        return _at_own_best_time(task, motion, plan_at)
    return plan_at(task.hit_time)


def _best_timed_line(task: Task, motion: Any) -> Trajectory:
    return _shared_best_line(task, _window(motion), _speed(motion), motion.candidates)


def _shared_best_line(task: Task, window: tuple[float, float], hit_speed: tuple[float, float] | None,
                      candidates: int) -> Trajectory:
    """The best-timed line of ``window`` and ``hit_speed``, planned once per run: the best
    motion starts from the same line the run shows beside it (its search under computed torque
    took 38 % of the UR5's best motion).
    """
    key = ("best_timed_line", window, hit_speed, candidates)
    if key not in task.shared:
        task.shared[key] = plan_best_timed_line(
            task.arm, task.start, task.target, window, noise_variance=task.noise_variance, candidates=candidates,
            dt=task.dt, q_init=task.q0, period=task.noise_period, controller=task.controller,
            noise=task.prediction_noise, hit_speed=hit_speed)
    return task.shared[key]


def _best_motion(task: Task, motion: Any) -> Trajectory:
    window, hit_speed = _window(motion), _speed(motion)
    from_task_start = _shared_best_motion(task, motion, window, hit_speed)
    if not motion.free_start:
        return from_task_start
    return plan_best_motion(task.arm, task.start, task.target, window, q0=task.q0,
                            noise_variance=task.noise_variance, noise=task.prediction_noise, period=task.noise_period,
                            controller=task.controller, hit_speed=hit_speed, bumps=motion.bumps,
                            iterations=motion.iterations, dt=task.dt, free_start=True,
                            line=_shared_best_line(task, window, hit_speed, 25), from_task_start=from_task_start,
                            check_trials=motion.check_trials, seed=task.seed + 1, gradient=motion.gradient)


def _shared_best_motion(task: Task, motion: Any, window: tuple[float, float],
                        hit_speed: tuple[float, float] | None) -> Trajectory:
    """The best motion from the task's start, planned once per run: a motion with its start free
    starts from it too, so that it is never predicted worse (`plan_best_motion`'s ``from_task_start``).
    """
    key = ("best_motion", window, hit_speed, motion.bumps, motion.iterations, motion.check_trials, motion.gradient)
    if key not in task.shared:
        task.shared[key] = plan_best_motion(
            task.arm, task.start, task.target, window, q0=task.q0, noise_variance=task.noise_variance,
            noise=task.prediction_noise, period=task.noise_period, controller=task.controller, hit_speed=hit_speed,
            bumps=motion.bumps, iterations=motion.iterations, dt=task.dt,
            line=_shared_best_line(task, window, hit_speed, 25), check_trials=motion.check_trials, seed=task.seed + 1,
            gradient=motion.gradient)
    return task.shared[key]


def _straight_line(task: Task, motion: Any) -> Trajectory:
    end = line_end(motion, task.start, task.target)
    return plan_straight_line(task.arm, task.start, end, motion.duration, dt=task.dt, q_init=task.q0)


register(Planner("potential_field", _potential_field, PotentialFieldMotion, k_s_zero=True, lends_hit_time=True,
                 longest=_field_longest,
                 doc="the paper's potential field, eq. (14)-(18) (sfcore.plan_potential_field)"))
register(Planner("straight_line", _straight_line, StraightLineMotion, hits=False,
                 doc="the paper's minimum-jerk straight line, eq. (13) (sfcore.plan_straight_line)"))
register(Planner("aligned", _aligned, AlignedMotion, uses_hit_time=True,
                 doc="the predicted error along the path at the ball (sfcore.planning.aligned)"))
register(Planner("optimised", _optimised, OptimisedMotion, uses_hit_time=True,
                 doc="direction and speed at the ball for the largest sampled batting average"))
register(Planner("windup", _windup, WindupMotion, uses_hit_time=True,
                 doc="the start chosen so that the error runs along the whole swing"))
def _window_end(motion: Any) -> float:
    """A motion whose hit time is searched ends within 2.5 times the window's end: the line's
    follow-through (1.8 times its hit time at the longest stretch), the best motion's brake.
    """
    return 2.5 * _window(motion)[1]


register(Planner("best_timed_line", _best_timed_line, BestTimedLineMotion, needs_limits=True, longest=_window_end,
                 doc="the straight line through the ball at the hit time in hit_window with the least predicted "
                     "error across the path, within the URDF's limits: the fair baseline for timing"))
register(Planner("best_motion", _best_motion, BestMotion, needs_limits=True, longest=_window_end,
                 doc="the joint trajectory and hit time in hit_window with the least predicted r95, within the "
                     "URDF's limits, under the run's controller and noise (sfcore.planning.best_motion)"))
