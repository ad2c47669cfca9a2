"""A config made concrete: the arm loaded once, the task solved once, motions planned by name.

`Scenario` is the one path from an experiment config to trajectories, used by runs,
sweeps, tuning, the arm suite, the paper's analyses and the command line::

    scenario = Scenario.load("paper_hitting")          # a shipped config, or a file
    plan = scenario.plan("planned")                      # Trajectory, planned once and kept
    line = scenario.baseline("planned", "time_matched")  # the fair comparison
    rollouts = scenario.monte_carlo("planned")           # Monte Carlo with the config's noise
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..control import PD, Controller, FeedForward, make_controller
from ..exceptions import (
    BranchingTreeError,
    ConfigError,
    IKConvergenceError,
    InvalidInputError,
    SfcoreError,
    UnknownFrameError,
)
from ..ik import solve_ik
from ..integration import hold_factor
from ..model import Arm
from ..noise import SignalDependentNoise
from ..planning import (
    retimed_line_in_reach,
)
from ..prediction import predicted_hit_probability, propagate_covariance
from ..simulation import Rollouts, monte_carlo
from ..trajectory import Trajectory
from .config import ExperimentConfig, MotionConfig, load_config
from .planners import PLANNERS, Task, line_end

#: Hit time of an aligned motion when no potential-field motion gives one [s].
DEFAULT_ALIGNED_HIT_TIME = 0.3
#: How far past the ball a time-matched line goes when no line of the config passes the ball.
DEFAULT_STRETCH = 1.5


def in_context(exc: SfcoreError, where: str) -> SfcoreError:
    """The same error (same type, for callers that catch it) with the config file and key first."""
    exc.args = (f"{where}: {exc}", *exc.args[1:])
    return exc


def build_arm(cfg: ExperimentConfig, num_threads: int | None = None) -> Arm:
    """The arm of a config's ``[robot]`` section.

    Raises:
        SfcoreError: The loader's own error (``UrdfNotFoundError``, ``UnknownRobotError``, ...),
            its message prefixed with the config file and the ``[robot]`` key.
    """
    r = cfg.robot
    kwargs: dict[str, Any] = {"tip": r.tip, "axes": r.axes, "locked": r.locked, "num_threads": num_threads}
    try:
        if r.example is not None:
            arm = Arm.from_example(r.example, **kwargs)
        else:
            arm = Arm.from_urdf(r.urdf, **kwargs)  # type: ignore[arg-type]
    except SfcoreError as exc:
        source = f"robot.example = {r.example}" if r.example is not None else f"robot.urdf = {r.urdf!s}"
        if isinstance(exc, (UnknownFrameError, BranchingTreeError)):
            key = f"robot.tip = {r.tip} ({source})" if r.tip is not None else f"robot.tip ({source})"
        elif "locked" in str(exc):
            key = f"robot.locked ({source})"
        else:
            key = source
        raise in_context(exc, f"{cfg.where}: {key}") from None
    if r.q_init is not None and len(r.q_init) != arm.n:
        raise ConfigError(f"{cfg.where}: robot.q_init has {len(r.q_init)} entries; {arm.name} has n = {arm.n} joints")
    return arm


class Scenario:
    """One experiment config with its arm and task: the start posture ``q0`` (n,) [rad], the
    start point and the ball centre (m,) [m], and every motion planned on request and kept.

    Args:
        config: The validated config.
        num_threads: Threads for the batched dynamics (None: all cores).
        check: Check the whole task before any work (`check`); on by default.

    Raises:
        SfcoreError: The arm does not load, or (``check``) the task cannot be done: the message
            names the config file and the key.
    """

    def __init__(self, config: ExperimentConfig, num_threads: int | None = None, check: bool = True):
        self.config = config
        self.num_threads = num_threads
        self.arm = build_arm(config, num_threads)
        self.q0, self.start, self.target = self._task_points()
        self._plans: dict[tuple[str, str], Trajectory | None] = {}
        if check:
            self.check()

    @classmethod
    def load(cls, path: str | Path, overrides: Mapping[str, Any] | None = None, **kwargs: Any) -> Scenario:
        """The scenario of a config file, or of a shipped config by name, with dotted-key overrides."""
        config = load_config(path)
        return cls(config.with_overrides(overrides) if overrides else config, **kwargs)

    def __reduce__(self) -> tuple[Any, ...]:  # worker processes rebuild the arm from the config
        return (type(self), (self.config, self.num_threads, False))

    def __repr__(self) -> str:
        return (f"Scenario({self.config.name!r}: {self.arm.name}, start {np.round(self.start, 4).tolist()}, "
                f"ball {np.round(self.target, 4).tolist()}, motions {[m.name for m in self.config.motions]})")

    @property
    def hit_radius(self) -> float:
        """(D_t + D_b) / 2 [m]."""
        return self.config.task.hit_radius

    @property
    def noise_variance(self) -> np.ndarray:
        """Torque-noise variance, shape ``(1,)`` or ``(n,)`` [N^2 m^2]."""
        return np.asarray(self.config.noise.variance)

    @property
    def torque_fraction(self) -> np.ndarray:
        """Signal-dependent noise's ``c``, shape ``(1,)`` or ``(n,)``; zero for constant noise."""
        return np.asarray(self.config.noise.torque_fraction if self.config.noise.kind == "signal_dependent" else (0.0,))

    def noise_model(self, noise_variance: Any = None, seed: int | None = None) -> SignalDependentNoise | None:
        """The ``[noise]`` model when it is signal-dependent (None for constant noise, which
        `monte_carlo` builds from the variance and seed), its floor ``noise_variance`` and ``seed``
        overriding the config's.
        """
        if self.config.noise.kind == "constant":
            return None
        return SignalDependentNoise(self.noise_variance if noise_variance is None else noise_variance,
                                    self.torque_fraction, self.config.noise.seed if seed is None else seed)

    @functools.cached_property
    def controller(self) -> Controller | None:
        """The ``[controller]`` that executes every motion and its baselines; None for the feed-forward
        playback (the default). A pd without kp and kd gets `PD.from_bandwidth` at the start posture.

        Raises:
            SfcoreError: A gain of the wrong length, naming the config key.
        """
        c = self.config.controller
        options: dict[str, Any] = {"delay": c.delay, "saturate": c.saturate, "allow_unstable": c.allow_unstable}
        try:
            if c.kind == "feedforward":
                return FeedForward(**options) if c.saturate else None
            if c.kind == "pd" and c.kp is None:
                return PD.from_bandwidth(self.arm, self.q0, c.frequency_hz, c.damping, **options)
            by_kind: dict[str, dict[str, Any]] = {
                "pd": {"kp": c.kp, "kd": c.kd},
                "computed_torque": {"frequency_hz": c.frequency_hz, "damping": c.damping},
                "lqr": {"state_weight": c.state_weight, "torque_weight": c.torque_weight}}
            gains = by_kind[c.kind]
            return make_controller(c.kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()},
                                   **options)
        except SfcoreError as exc:
            raise in_context(exc, f"{self.config.where}: controller") from None

    # ------------------------------------------------------------------------ the task
    def _task_points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cfg, arm = self.config, self.arm
        t = cfg.task
        vectors = (("robot.q_init", cfg.robot.q_init), ("task.start", t.start), ("task.start_offset", t.start_offset),
                   ("task.target", t.target), ("task.target_offset", t.target_offset))
        for name, vector in vectors:
            joints = name == "robot.q_init"
            if vector is not None and len(vector) != (arm.n if joints else arm.m):
                what = f"n = {arm.n} joints" if joints else f"m = {arm.m} output axes ({arm.axes})"
                raise ConfigError(f"{cfg.where}: {name} has {len(vector)} entries; {arm.name} has {what}")
        q_guess = np.asarray(cfg.robot.q_init) if cfg.robot.q_init is not None else arm.q_home
        if t.start is not None:
            start = np.asarray(t.start)
        else:
            start = arm.position(q_guess) + (np.asarray(t.start_offset) if t.start_offset else 0.0)
        try:
            q0 = solve_ik(arm, start, q_guess, label="the start point")
        except SfcoreError as exc:
            raise in_context(exc, f"{cfg.where}: task.start / task.start_offset") from None
        target = np.asarray(t.target) if t.target is not None else start + np.asarray(t.target_offset)
        return q0, start, target

    def line_end(self, motion: MotionConfig) -> np.ndarray:
        """Where a straight-line motion ends [m]: its ``end``, ``start + end_offset``, else the ball."""
        return line_end(self.task(), motion)

    def check(self) -> None:
        """Everything about the task that can fail, checked before any work: the start posture
        within the joint limits, the target and every line's end within reach, every straight line
        planned (it takes milliseconds; a singular one fails here), vector lengths against ``n``
        and ``m``, the noise period and line durations against ``dt``.

        Raises:
            SfcoreError: ``ConfigError``, ``UnreachableError``, ... naming the file and the key.
        """
        cfg, arm = self.config, self.arm
        if len(self.torque_fraction) not in (1, arm.n):
            raise ConfigError(f"{cfg.where}: noise.torque_fraction has {len(self.torque_fraction)} entries; {arm.name} "
                              f"has n = {arm.n} joints (give 1 or {arm.n})")
        if len(cfg.noise.variance) not in (1, arm.n):
            raise ConfigError(f"{cfg.where}: noise.variance has {len(cfg.noise.variance)} entries; {arm.name} has "
                              f"n = {arm.n} joints (give 1 or {arm.n})")
        try:
            hold_factor(cfg.simulation.dt, cfg.noise.period)
        except SfcoreError as exc:
            raise in_context(exc, f"{cfg.where}: noise.period") from None
        lower, upper = arm.lower_limits, arm.upper_limits
        outside = [arm.joint_names[i] for i in range(arm.n) if not lower[i] <= self.q0[i] <= upper[i]]
        if outside:
            raise ConfigError(f"{cfg.where}: task.start / task.start_offset: the arm reaches the start "
                              f"{np.round(self.start, 4).tolist()} only with joint(s) {outside} outside their "
                              f"limits (q0 = {np.round(self.q0, 4).tolist()}); choose another start or robot.q_init")
        self._check_reach(self.target, "the target", "task.target / task.target_offset")
        if self.controller is not None:  # gains' lengths, the delay, stability while holding the start
            try:
                self.controller.check_at_rest(arm, self.q0, cfg.simulation.dt)
            except SfcoreError as exc:
                raise in_context(exc, f"{cfg.where}: controller ({cfg.controller.kind})") from None
        unknown = sorted(set(cfg.outputs.path_figure) - set(self.motion_names()))
        if unknown:
            raise ConfigError(f"{cfg.where}: outputs.path_figure names {unknown}, which this run does not have; its "
                              f"motions are {self.motion_names()}")
        for motion in cfg.motions:
            if motion.kind != "straight_line":
                continue
            steps = motion.duration / cfg.simulation.dt
            if abs(steps - round(steps)) > 1e-6 * steps:
                raise ConfigError(f"{cfg.where}: motions.{motion.name}.duration = {motion.duration} s should be a "
                                  f"whole multiple of simulation.dt = {cfg.simulation.dt} s")
            end = self.line_end(motion)
            if end.shape != (arm.m,):
                raise ConfigError(f"{cfg.where}: motions.{motion.name}.end has {end.size} entries; "
                                  f"the arm has m = {arm.m} outputs")
            self._check_reach(end, f"the end of motions.{motion.name}", f"motions.{motion.name}.end / end_offset")
            try:  # a line is planned in milliseconds: plan it now (kept), so that a singular one fails here
                self.plan(motion.name)
            except SfcoreError as exc:
                raise in_context(exc, f"{cfg.where}: motions.{motion.name}") from None

    def _check_reach(self, point: np.ndarray, label: str, keys: str) -> None:
        try:
            solve_ik(self.arm, point, self.q0, tol=1e-8, label=label)
        except IKConvergenceError:
            pass  # slow convergence is no proof that the point is out of reach
        except SfcoreError as exc:
            raise in_context(exc, f"{self.config.where}: {keys}") from None

    # ------------------------------------------------------------------------ planning
    def plan(self, name: str) -> Trajectory:
        """The nominal motion ``name`` of the config, planned once and kept.

        Raises:
            ConfigError: No such motion.
        """
        key = (name, "")
        if key not in self._plans:
            self._plans[key] = self.plan_motion(self.config.motion(name))
        planned = self._plans[key]
        assert planned is not None
        return planned

    def plan_motion(self, motion: MotionConfig) -> Trajectory:
        """Plan a motion described like the config's ``[motions.NAME]`` (e.g. with other gains,
        ``dataclasses.replace(scenario.config.motion("planned"), k_s=0.0)``), from this task, by
        its kind's planner (`sfcore.runs.planners.PLANNERS`).
        """
        return PLANNERS[motion.kind].plan(self.task(motion), motion)

    def task(self, motion: MotionConfig | None = None) -> Task:
        """The frozen task every planner plans from (`sfcore.runs.planners.Task`); with
        ``motion``, its hit time resolved for a kind that takes one.
        """
        cfg = self.config
        hit_time = (self.aligned_hit_time(motion) if motion is not None and PLANNERS[motion.kind].uses_hit_time
                    else None)
        return Task(arm=self.arm, q0=self.q0, start=self.start, target=self.target, hit_time=hit_time,
                    radius=self.hit_radius, ball_diameter=cfg.task.ball_diameter, noise_variance=self.noise_variance,
                    noise_period=cfg.noise.period, seed=cfg.noise.seed, torque_fraction=self.torque_fraction,
                    controller=self.controller, dt=cfg.simulation.dt)

    def aligned_hit_time(self, motion: MotionConfig) -> float:
        """An aligned or optimised motion's hit time [s]: its own, else the first potential-field motion's (so
        that the two are compared at the same moment), else `DEFAULT_ALIGNED_HIT_TIME`.
        """
        if motion.hit_time is not None:
            return motion.hit_time
        for other in self.config.motions:
            if other.kind == "potential_field":
                hit_time = self.plan(other.name).hit_time
                if hit_time is not None:
                    return hit_time
        return DEFAULT_ALIGNED_HIT_TIME

    def baseline(self, name: str, baseline: str) -> Trajectory | None:
        """The fair comparison ``baseline`` of the planned motion ``name``, planned once and kept.

        ``"k_s_zero"``: the same planner and gains with ``k_s = 0`` (no singular-direction force).
        ``"time_matched"``: the minimum-jerk straight line from the same start through the same
        ball, retimed to pass it at the planned hit time (`sfcore.planning.retimed_line`);
        it goes as far past the ball as the config's own line through the ball does, else
        `DEFAULT_STRETCH` times the distance. ``"own_start"``: that line from the planned
        motion's own start (for a motion that chooses it, a wind-up). None when the planned
        motion has no hit time.
        """
        key = (name, baseline)
        if key not in self._plans:
            if baseline == "k_s_zero":
                self._plans[key] = self.plan_motion(dataclasses.replace(self.config.motion(name), k_s=0.0))
            else:
                planned = self.plan(name)
                own = baseline == "own_start"
                self._plans[key] = None if planned.hit_time is None else self.time_matched_line(
                    planned.hit_time, planned.q[0] if own else None)
        return self._plans[key]

    def time_matched_line(self, hit_time: float, q_start: np.ndarray | None = None) -> Trajectory:
        """The minimum-jerk straight line from the start (or from posture ``q_start``) through the
        ball, retimed to pass it at ``hit_time`` [s], as far past it as the config's own line
        through the ball goes (else `DEFAULT_STRETCH` times the distance): the ``"time_matched"``
        baseline (with ``q_start``, ``"own_start"``).
        """
        q_from = self.q0 if q_start is None else q_start
        start = self.start if q_start is None else self.arm.position(q_start)
        return retimed_line_in_reach(self.arm, start, self.target, hit_time, stretch=self._stretch(),
                                     dt=self.config.simulation.dt, q_init=q_from)

    def _stretch(self) -> float:
        """How far past the ball the config's own line through the ball goes (as a multiple)."""
        to_ball = self.target - self.start
        for motion in self.config.motions:
            if motion.kind != "straight_line" or (motion.end is None and motion.end_offset is None):
                continue
            to_end = self.line_end(motion) - self.start
            ratio = float(to_end @ to_ball / (to_ball @ to_ball))
            if ratio > 1.0 and np.linalg.norm(to_end - ratio * to_ball) < 1e-6:  # the line passes the ball
                return ratio
        return DEFAULT_STRETCH

    def motion_names(self) -> list[str]:
        """The names `motions` gives (each planned motion, then its baselines), without planning."""
        names = []
        for motion in self.config.motions:
            names.append(motion.name)
            planner = PLANNERS[motion.kind]
            if planner.hits:
                names += [f"{motion.name}_{kind_of}" for kind_of in motion.baselines
                          if planner.k_s_zero or kind_of != "k_s_zero"]
        return names

    def motions(self) -> list[tuple[str, Trajectory, tuple[str, str] | None]]:
        """Every motion the config asks for, in order, each planned motion followed by its
        baselines: ``(name, trajectory, (baseline, matched motion) or None)``.
        """
        out: list[tuple[str, Trajectory, tuple[str, str] | None]] = []
        for motion in self.config.motions:
            out.append((motion.name, self.plan(motion.name), None))
            planner = PLANNERS[motion.kind]
            if not planner.hits:
                continue
            for kind_of in motion.baselines:
                if not planner.k_s_zero and kind_of == "k_s_zero":
                    continue  # no singular-direction force to switch off
                planned = self.baseline(motion.name, kind_of)
                if planned is not None:
                    out.append((f"{motion.name}_{kind_of}", planned, (kind_of, motion.name)))
        return out

    def predicted_batting_average(self, trajectory: Trajectory) -> float | None:
        """The linear prediction's hit probability of a motion under the config's noise, period and
        controller (`sfcore.prediction`), in milliseconds instead of a Monte Carlo; None for a
        nominal path at rest where it passes the ball.
        """
        cfg = self.config
        try:
            prediction = propagate_covariance(self.arm, trajectory, self.noise_variance, period=cfg.noise.period,
                                              controller=self.controller, noise=self.noise_model())
            return predicted_hit_probability(trajectory, prediction, self.target, self.hit_radius)
        except InvalidInputError:  # the nominal passes the ball at rest: no tangent to cross
            return None

    # ------------------------------------------------------------------------ simulation
    def simulate(self, *args: Any, **kwargs: Any) -> Rollouts:
        """Deprecated name of `monte_carlo` (``sfcore.simulate`` was a noise-free playback)."""
        warnings.warn("Scenario.simulate is now Scenario.monte_carlo", DeprecationWarning, stacklevel=2)
        return self.monte_carlo(*args, **kwargs)

    def monte_carlo(self, motion: str | Trajectory, trials: int | None = None, noise_variance: Any = None,
                 seed: int | None = None, progress: bool | None = False, label: str | None = None) -> Rollouts:
        """Monte Carlo of a motion (a name of the config, or a trajectory) with the config's noise,
        seed, period, integrator and controller; ``trials``, ``noise_variance`` [N^2 m^2] and ``seed`` override
        the config's.
        """
        cfg = self.config
        trajectory = self.plan(motion) if isinstance(motion, str) else motion
        return monte_carlo(self.arm, trajectory, self.noise_variance if noise_variance is None else noise_variance,
                           cfg.simulation.trials if trials is None else trials,
                           seed=cfg.noise.seed if seed is None else seed,
                           period=cfg.noise.period, integrator=cfg.simulation.integrator, progress=progress,
                           label=label or (motion if isinstance(motion, str) else None), controller=self.controller,
                           noise=self.noise_model(noise_variance, seed))
