"""A config held against its arm before any work: a pure function that plans nothing.

`validate` is what `sfcore run` and `sfcore validate` both check, in the order they check it,
after the config's own keys (`sfcore.runs.config`) and before anything is planned or sampled::

    arm = build_arm(cfg)
    setup = validate(cfg, arm)        # ValidTask: q0, start, ball, controller, noise; or a named error
    scenario = Scenario(cfg, arm=arm, setup=setup)   # plans lazily, on request

It solves the start's inverse kinematics (the start posture is part of the task) and the
reach of the target and of every line's end, builds the controller and checks it holding the
start, and bounds the memory; it plans no motion. A planner that fails later (a singular
line) fails in `Scenario.plan`, with the motion's key, before any Monte Carlo of the run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..arguments import available_memory
from ..control import Controller
from ..exceptions import BranchingTreeError, IKConvergenceError, ResourceError, SfcoreError, UnknownFrameError
from ..ik import solve_ik
from ..integration import hold_factor
from ..limits import earliest_hit, velocity_limits
from ..model import Arm
from ..noise import NoiseModel
from ..simulation import NOISE_CHUNK_BYTES, default_chunk_size
from .config import ExperimentConfig
from .controllers import CONTROLLERS
from .errors import ConfigError, in_context
from .noises import NOISES
from .planners import DEFAULT_HIT_WINDOW, PLANNERS, StraightLineMotion, line_end


@dataclass(frozen=True)
class ValidTask:
    """What validation resolves from a config and its arm, and every planner starts from.

    Attributes:
        q0: Start posture, shape ``(n,)`` [rad or m], inside the joint limits.
        start: Start point, shape ``(m,)`` [m].
        target: Ball centre, shape ``(m,)`` [m].
        controller: The ``[controller]``, checked holding ``q0``; None for feed-forward playback.
        noise: The ``[noise]`` model (`sfcore.NoiseModel`), of the config's seed.
    """

    q0: np.ndarray
    start: np.ndarray
    target: np.ndarray
    controller: Controller | None
    noise: NoiseModel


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
    for name, field in (("effort_limits", "effortLimit"), ("velocity_limits", "velocityLimit")):
        given = getattr(r, name)
        if given is None:
            continue
        if len(given) != arm.n or arm.model.nv != arm.n:
            raise ConfigError(f"{cfg.where}: robot.{name} has {len(given)} entries; {arm.name} has n = {arm.n} "
                              f"joints (give one per joint, in the order {arm.joint_names})")
        getattr(arm.model, field)[:] = np.asarray(given, dtype=float)  # the model's own limits, not a new attribute
    return arm


def build_noise(cfg: ExperimentConfig, arm: Arm) -> NoiseModel:
    """The ``[noise]`` model of its kind (`sfcore.runs.noises.NOISES`), seeded with ``noise.seed``,
    its lengths checked against the arm's joints.

    Raises:
        ConfigError: A model the arm cannot have (the actuator's without effort limits), or a
            per-joint value of the wrong length, naming the key.
    """
    entry = NOISES[cfg.noise.kind]
    for key, spec in entry.schema.items():  # every per-joint key: one value, or one per joint
        given = getattr(cfg.noise, key)
        if spec.kind == "floats" and given is not None and len(given) not in (1, arm.n):
            raise ConfigError(f"{cfg.where}: noise.{key} has {len(given)} entries; {arm.name} has n = {arm.n} "
                              f"joints (give 1 or {arm.n})")
    try:
        model = entry.build(cfg.noise, arm)
    except SfcoreError as exc:
        raise in_context(exc, cfg.where) from None
    try:  # the per-joint values against the arm's joints
        model.floor_variance(arm.n)
        model.command_share(arm.n)
    except SfcoreError as exc:
        raise ConfigError(f"{cfg.where}: noise ({cfg.noise.kind}): {exc}") from None
    return model


def resolve_task(cfg: ExperimentConfig, arm: Arm) -> ValidTask:
    """The start posture, start point, ball and controller of a config, checked only as far as
    resolving them needs (vector lengths, the start's IK, the gains' lengths): what a scenario
    rebuilt in a worker process needs. `validate` checks the rest.

    Raises:
        SfcoreError: ``ConfigError``, ``UnreachableError``, ... naming the file and the key.
    """
    t = cfg.task
    in_tip = t.target_in == "tip"
    if in_tip and (t.target is None or len(t.target) != 3):
        raise ConfigError(f"{cfg.where}: task.target_in = 'tip' takes task.target as the 3 coordinates of the ball "
                          f"in the tip frame ({arm.tip}) at the start posture [m], e.g. [0.0, 0.0, 0.1]"
                          + ("" if t.target is None else f"; it has {len(t.target)}"))
    vectors = (("robot.q_init", cfg.robot.q_init), ("task.start", t.start), ("task.start_offset", t.start_offset),
               ("task.target", None if in_tip else t.target), ("task.target_offset", t.target_offset))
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
    if in_tip:
        target = tip_frame_point(arm, q0, np.asarray(t.target, dtype=float))
    else:
        target = np.asarray(t.target) if t.target is not None else start + np.asarray(t.target_offset)
    return ValidTask(q0=q0, start=start, target=target, controller=build_controller(cfg, arm, q0),
                     noise=build_noise(cfg, arm))


def tip_frame_point(arm: Arm, q: np.ndarray, point: np.ndarray) -> np.ndarray:
    """A point given in the tip frame at posture ``q``, shape ``(3,)`` [m], in the arm's output
    axes, shape ``(m,)`` [m] (``task.target_in = "tip"``: "10 cm in front of the tool").
    """
    pin.forwardKinematics(arm.model, arm.data, arm.pin_q(q))
    placement = pin.updateFramePlacement(arm.model, arm.data, arm.tip_id)
    return np.asarray(placement.act(point))[list(arm.axes_index)]


def build_controller(cfg: ExperimentConfig, arm: Arm, q0: np.ndarray) -> Controller | None:
    """The ``[controller]`` that executes every motion and its baselines; None for the
    feed-forward playback (the default). A pd without kp and kd gets `PD.from_bandwidth` at ``q0``.

    Raises:
        SfcoreError: A gain of the wrong length, naming the config key.
    """
    options = cfg.controller
    if NOISES[cfg.noise.kind].saturates:  # a model of real actuators: their commands clip at the effort limits
        options = dataclasses.replace(options, saturate=True)
    try:
        return CONTROLLERS[options.kind].build(options, arm, q0)
    except SfcoreError as exc:
        raise in_context(exc, f"{cfg.where}: controller") from None


def validate(cfg: ExperimentConfig, arm: Arm) -> ValidTask:
    """Everything about a config's task that can fail, checked against its arm before any work,
    planning nothing: vector lengths against ``n`` and ``m``, the noise period against ``dt``, the
    start posture inside the joint limits, the target and every line's end within reach, the
    controller holding the start, the figure's motion names, line durations against ``dt``.

    Returns:
        The resolved task (`resolve_task`).

    Raises:
        SfcoreError: ``ConfigError``, ``UnreachableError``, ... naming the file and the key.
    """
    task = resolve_task(cfg, arm)
    limited = [m.name for m in cfg.motions if PLANNERS[m.kind].needs_limits]
    for what, limits, key_name in (("effort", arm.effort_limits, "effort_limits"),
                                   ("velocity", velocity_limits(arm),
                                    "velocity_limits")):
        missing = [arm.joint_names[i] for i in range(arm.n) if not (np.isfinite(limits[i]) and limits[i] > 0)]
        if limited and missing:
            raise ConfigError(f"{cfg.where}: motions {limited} hold every joint to its {what} limit, and the URDF "
                              f"gives joint(s) {missing} none (0); add <limit {what}=...> to the URDF, or give "
                              f"robot.{key_name} (one per joint, in the order {arm.joint_names})")
    for motion in cfg.motions:  # a ball no motion can reach within the window (a bound, planning nothing)
        if motion.name not in limited:
            continue
        window = getattr(motion, "hit_window", None) or DEFAULT_HIT_WINDOW  # the kinds held to the limits have one
        if (earliest := earliest_hit(arm, task.start, task.target)) > window[1]:
            raise ConfigError(f"{cfg.where}: motions.{motion.name}.hit_window = {list(window)} s: within the URDF's "
                              f"velocity limits no motion reaches the ball before {earliest:.3g} s; widen the window "
                              f"(its end at least {earliest:.3g} s)")
    try:
        hold_factor(cfg.simulation.dt, cfg.noise.period)
    except SfcoreError as exc:
        raise in_context(exc, f"{cfg.where}: noise.period") from None
    outside = [arm.joint_names[i] for i in range(arm.n)
               if not arm.lower_limits[i] <= task.q0[i] <= arm.upper_limits[i]]
    if outside:
        raise ConfigError(f"{cfg.where}: task.start / task.start_offset: the arm reaches the start "
                          f"{np.round(task.start, 4).tolist()} only with joint(s) {outside} outside their "
                          f"limits (q0 = {np.round(task.q0, 4).tolist()}); choose another start or robot.q_init")
    _check_reach(cfg, arm, task, task.target, "the target", "task.target / task.target_offset")
    if task.controller is not None:  # gains' lengths, the delay, stability while holding the start
        try:
            task.controller.check_at_rest(arm, task.q0, cfg.simulation.dt)
        except SfcoreError as exc:
            raise in_context(exc, f"{cfg.where}: controller ({cfg.controller.kind})") from None
    names = cfg.motion_names
    unknown = sorted(set(cfg.outputs.path_figure) - set(names))
    if unknown:
        raise ConfigError(f"{cfg.where}: outputs.path_figure names {unknown}, which this run does not have; its "
                          f"motions are {names}")
    for motion in cfg.motions:
        if not isinstance(motion, StraightLineMotion):
            continue
        steps = motion.duration / cfg.simulation.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ConfigError(f"{cfg.where}: motions.{motion.name}.duration = {motion.duration} s should be a "
                              f"whole multiple of simulation.dt = {cfg.simulation.dt} s")
        end = line_end(motion, task.start, task.target)
        if end.shape != (arm.m,):
            raise ConfigError(f"{cfg.where}: motions.{motion.name}.end has {end.size} entries; "
                              f"the arm has m = {arm.m} outputs")
        _check_reach(cfg, arm, task, end, f"the end of motions.{motion.name}",
                     f"motions.{motion.name}.end / end_offset")
    return task


def _check_reach(cfg: ExperimentConfig, arm: Arm, task: ValidTask, point: np.ndarray, label: str, keys: str) -> None:
    try:
        solve_ik(arm, point, task.q0, tol=1e-8, label=label)
    except IKConvergenceError:
        pass  # slow convergence is no proof that the point is out of reach
    except SfcoreError as exc:
        raise in_context(exc, f"{cfg.where}: {keys}") from None


def memory_estimate(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Upper bound [bytes] of the memory a run of ``cfg`` needs for one motion's Monte Carlo: the
    end points ``8 trials T m`` with ``T`` the longest motion's samples (a potential-field motion
    may run to its time limit, a hit to 1.25 times its hit time), one chunk of noise (at most
    64 MiB), and the miss distances. Streamed (``simulation.keep = "statistics"``), one chunk's
    end points and each trial's kept clouds (at most 61 samples and ``outputs.cloud_times``).
    """
    samples = int(round(max(PLANNERS[mo.kind].longest_motion(mo) for mo in cfg.motions) / cfg.simulation.dt)) + 1
    trials = cfg.simulation.trials
    chunk = default_chunk_size(samples, n)  # monte_carlo's (samples bound the noise periods)
    noise = min(NOISE_CHUNK_BYTES, 8 * max(1000, trials) * samples * n) if trials else 0
    if cfg.simulation.keep == "statistics":
        kept = min(samples, 61 + len(cfg.outputs.cloud_times))
        return 8 * min(trials, chunk) * samples * m + noise + 8 * trials * (kept * m + 2)
    return 8 * trials * samples * m + noise + 16 * trials


def check_memory(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Refuse, before any work, a run that would not fit in the available memory; returns the
    estimate [bytes] (`memory_estimate`).

    Raises:
        ResourceError: With the estimate and what is available.
    """
    need = memory_estimate(cfg, m, n)
    have = available_memory()
    if have is not None and need > 0.9 * have:
        raise ResourceError(
            f"{cfg.where}: simulation.trials = {cfg.simulation.trials} would need about "
            f"{need / 2**30:.1f} GiB for one motion's end points and noise, but {have / 2**30:.1f} GiB "
            f"are available; use fewer trials (about {int(cfg.simulation.trials * 0.9 * have / need)} fit)")
    return need
