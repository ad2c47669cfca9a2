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
import json
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
from tqdm import tqdm

from ..approach import HitPrediction, predict_hit
from ..exceptions import InvalidInputError, SfcoreError
from ..model import Arm
from ..noise import NoiseModel
from ..planning import (
    retimed_line_in_reach,
)
from ..prediction import ErrorPrediction, predicted_hit_probability, propagate_covariance
from ..rollouts import StreamedRollouts, concatenate
from ..simulation import Rollouts, monte_carlo
from ..statistics import summary_times
from ..trajectory import Trajectory
from .cluster import finished
from .config import ExperimentConfig, load_config
from .errors import in_context
from .planners import PLANNERS, Motion, StraightLineMotion, Task, line_end
from .progress import stage
from .validation import ValidTask, build_arm, resolve_task, validate

#: Hit time of an aligned motion when no potential-field motion gives one [s].
DEFAULT_ALIGNED_HIT_TIME = 0.3
#: How far past the ball a time-matched line goes when no line of the config passes the ball.
DEFAULT_STRETCH = 1.5


@dataclasses.dataclass(frozen=True)
class MotionFailure:
    """A motion of the config whose planner raised: its kind and the error (`Scenario.motions`)."""

    kind: str
    error: SfcoreError

    def to_dict(self) -> dict[str, Any]:
        """The motion's cell in ``results.json``: its kind, status ``"error"`` and the message."""
        return {"kind": self.kind, "status": "error", "error": f"{type(self.error).__name__}: {self.error}"}


class Scenario:
    """One experiment config with its arm and its validated task: the start posture ``q0`` (n,)
    [rad], the start point and the ball centre (m,) [m], the controller; every motion is planned
    on request (`plan`), once, and kept. Building a scenario plans nothing.

    Args:
        config: The validated config.
        num_threads: Threads for the batched dynamics (None: all cores).
        check: Validate the task against the arm (`sfcore.runs.validation.validate`) before any
            work; on by default. Without it, only what resolving the task needs is checked.
        arm: The config's arm, when the caller has built it (`build_arm`).
        setup: The task `validate` (or `resolve_task`) returned for this config and ``arm``.

    Raises:
        SfcoreError: The arm does not load, or (``check``) the task cannot be done: the message
            names the config file and the key.
    """

    def __init__(self, config: ExperimentConfig, num_threads: int | None = None, check: bool = True, *,
                 arm: Arm | None = None, setup: ValidTask | None = None):
        if setup is not None and arm is None:
            raise InvalidInputError("Scenario(setup=) needs the arm it was validated on (arm=)")
        self.config = config
        self.num_threads = num_threads
        self.arm = build_arm(config, num_threads) if arm is None else arm
        if setup is None:
            setup = validate(config, self.arm) if check else resolve_task(config, self.arm)
        self.setup = setup
        self.q0, self.start, self.target, self.controller = setup.q0, setup.start, setup.target, setup.controller
        self._plans: dict[tuple[str, str], Trajectory | None] = {}
        self._shared: dict[Any, Trajectory] = {}  # what the motions' plans share (`Task.shared`)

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

    def check(self) -> None:
        """Validate the task against the arm (`sfcore.runs.validation.validate`); plans nothing."""
        validate(self.config, self.arm)

    @property
    def hit_radius(self) -> float:
        """(D_t + D_b) / 2 [m]."""
        return self.config.task.hit_radius

    @property
    def noise(self) -> NoiseModel:
        """The ``[noise]`` model (`sfcore.NoiseModel`), built once at validation."""
        return self.setup.noise

    @property
    def noise_variance(self) -> np.ndarray:
        """The noise's variance, shape ``(n,)`` [N^2 m^2] (the floor of signal-dependent noise; of
        the actuator model, ``(floor_share x effort limit)^2``); NaN for a model that gives none.
        """
        floor = self.noise.floor_variance(self.arm.n)
        return np.full(self.arm.n, np.nan) if floor is None else floor

    @property
    def torque_fraction(self) -> np.ndarray:
        """The noise's share ``c`` of the command per joint, shape ``(n,)``; zero for constant noise."""
        return self.noise.command_share(self.arm.n)

    def noise_model(self, noise_variance: Any = None, seed: int | None = None) -> NoiseModel:
        """The ``[noise]`` model, its floor ``noise_variance`` [N^2 m^2] and ``seed`` overriding the
        config's (`sfcore.NoiseModel.replaced`).
        """
        return self.noise.replaced(noise_variance, seed)

    def line_end(self, motion: Motion) -> np.ndarray:
        """Where a straight-line motion ends [m]: its ``end``, ``start + end_offset``, else the ball."""
        return line_end(motion, self.start, self.target)

    # ------------------------------------------------------------------------ planning
    def plan(self, name: str) -> Trajectory:
        """The nominal motion ``name`` of the config, planned once and kept.

        Raises:
            ConfigError: No such motion.
            SfcoreError: The planner's own error (a singular line, ...), naming the config file
                and ``motions.NAME``.
        """
        key = (name, "")
        if key not in self._plans:
            motion = self.config.motion(name)
            try:
                self._plans[key] = self.plan_motion(motion)
            except SfcoreError as exc:
                raise in_context(exc, f"{self.config.where}: motions.{name}") from None
        planned = self._plans[key]
        assert planned is not None
        return planned

    def plan_motion(self, motion: Motion) -> Trajectory:
        """Plan a motion described like the config's ``[motions.NAME]`` (e.g. with other gains,
        ``dataclasses.replace(scenario.config.motion("planned"), k_s=0.0)``), from this task, by
        its kind's planner (`sfcore.runs.planners.PLANNERS`).
        """
        return PLANNERS[motion.kind].plan(self.task(motion), motion)

    def task(self, motion: Motion | None = None) -> Task:
        """The frozen task every planner plans from (`sfcore.runs.planners.Task`); with
        ``motion``, its hit time resolved for a kind that takes one.
        """
        cfg = self.config
        hit_time = (self.aligned_hit_time(motion) if motion is not None and PLANNERS[motion.kind].uses_hit_time
                    else None)
        return Task(arm=self.arm, q0=self.q0, start=self.start, target=self.target, hit_time=hit_time,
                    radius=self.hit_radius, ball_diameter=cfg.task.ball_diameter, noise=self.noise,
                    noise_period=cfg.noise.period, seed=cfg.noise.seed, controller=self.controller,
                    dt=cfg.simulation.dt, shared=self._shared)

    def aligned_hit_time(self, motion: Motion) -> float:
        """An aligned or optimised motion's hit time [s]: its own, else that of the first motion whose
        kind lends its hit time (the paper's potential field: so that the two are compared at the
        same moment), else `DEFAULT_ALIGNED_HIT_TIME`.
        """
        own = getattr(motion, "hit_time", None)  # the kinds that use a hit time take the key
        if own is not None:
            return float(own)
        for other in self.config.motions:
            if PLANNERS[other.kind].lends_hit_time:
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
                # a kind registered with k_s_zero has a k_s key (sfcore.runs.planners.Planner)
                without: Any = self.config.motion(name)
                self._plans[key] = self.plan_motion(dataclasses.replace(without, k_s=0.0))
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
            if not isinstance(motion, StraightLineMotion) or (motion.end is None and motion.end_offset is None):
                continue
            to_end = self.line_end(motion) - self.start
            ratio = float(to_end @ to_ball / (to_ball @ to_ball))
            if ratio > 1.0 and np.linalg.norm(to_end - ratio * to_ball) < 1e-6:  # the line passes the ball
                return ratio
        return DEFAULT_STRETCH

    def motion_names(self) -> list[str]:
        """The names `motions` gives (each planned motion, then its baselines), without planning."""
        return self.config.motion_names

    def motions(self, progress: bool | None = False) -> list[tuple[str, Trajectory | MotionFailure,
                                                                  tuple[str, str] | None]]:
        """Every motion the config asks for, in order, each planned motion followed by its
        baselines: ``(name, trajectory, (baseline, matched motion) or None)``; ``progress`` (not
        False) says on standard error what is being planned (`sfcore.runs.progress`).

        A motion whose planner raises (an arm that cannot follow its path, a line through a
        singularity) is a `MotionFailure` in its place, with the error, and its baselines are
        left out; the other motions are still planned. Every motion failing raises the first error.
        """
        out: list[tuple[str, Trajectory | MotionFailure, tuple[str, str] | None]] = []
        first_error: SfcoreError | None = None
        for motion in self.config.motions:
            try:
                with stage(f"planning {motion.name} ({motion.kind})", enabled=progress is not False):
                    out.append((motion.name, self.plan(motion.name), None))
            except SfcoreError as exc:
                first_error = first_error or exc
                out.append((motion.name, MotionFailure(motion.kind, exc), None))
                continue
            planner = PLANNERS[motion.kind]
            if not planner.hits:
                continue
            for kind_of in getattr(motion, "baselines", ()):
                if not planner.k_s_zero and kind_of == "k_s_zero":
                    continue  # no singular-direction force to switch off
                name = f"{motion.name}_{kind_of}"
                try:
                    with stage(f"planning {name} (baseline)", enabled=progress is not False):
                        planned = self.baseline(motion.name, kind_of)
                except SfcoreError as exc:
                    out.append((name, MotionFailure(kind_of, in_context(exc, f"{self.config.where}: motions.{name}")),
                                (kind_of, motion.name)))
                    continue
                if planned is not None:
                    out.append((name, planned, (kind_of, motion.name)))
        if first_error is not None and all(isinstance(t, MotionFailure) for _, t, _ in out):
            raise first_error
        return out

    def prediction(self, trajectory: Trajectory) -> ErrorPrediction:
        """The linear prediction of a motion's error under the config's noise, period and
        controller (`sfcore.prediction.propagate_covariance`), in milliseconds instead of a Monte Carlo.
        """
        return propagate_covariance(self.arm, trajectory, period=self.config.noise.period, controller=self.controller,
                                    noise=self.noise)

    def predicted_batting_average(self, trajectory: Trajectory,
                                  prediction: ErrorPrediction | None = None) -> float | None:
        """The linear prediction's hit probability of a motion (`prediction`, or the one given);
        None for a nominal path at rest where it passes the ball.
        """
        try:
            prediction = self.prediction(trajectory) if prediction is None else prediction
            return predicted_hit_probability(trajectory, prediction, self.target, self.hit_radius)
        except InvalidInputError:  # the nominal passes the ball at rest: no tangent to cross
            return None

    def predicted_hit(self, trajectory: Trajectory) -> HitPrediction | None:
        """The closest-approach prediction of a motion's trials under the config's noise, period
        and controller (`sfcore.approach.predict_hit`); None for a nominal at rest where it passes
        the ball.
        """
        try:
            return predict_hit(self.arm, trajectory, self.target, noise=self.noise, period=self.config.noise.period,
                               controller=self.controller)
        except InvalidInputError:  # the nominal passes the ball at rest: no closest approach
            return None

    # ------------------------------------------------------------------------ simulation
    def simulate(self, *args: Any, **kwargs: Any) -> Rollouts | StreamedRollouts:
        """Deprecated name of `monte_carlo` (``sfcore.simulate`` was a noise-free playback)."""
        warnings.warn("Scenario.simulate is now Scenario.monte_carlo", DeprecationWarning, stacklevel=2)
        return self.monte_carlo(*args, **kwargs)

    @overload
    def monte_carlo(self, motion: str | Trajectory, trials: int | None = None, noise_variance: Any = None,
                    seed: int | None = None, progress: bool | None = False, label: str | None = None, *,
                    keep: Literal["all"], first_trial: int = 0, client: Any = None,
                    worker_timeout: float = 60.0) -> Rollouts: ...

    @overload
    def monte_carlo(self, motion: str | Trajectory, trials: int | None = None, noise_variance: Any = None,
                    seed: int | None = None, progress: bool | None = False, label: str | None = None, *,
                    keep: Literal["statistics"], first_trial: int = 0, client: Any = None,
                    worker_timeout: float = 60.0) -> StreamedRollouts: ...

    @overload
    def monte_carlo(self, motion: str | Trajectory, trials: int | None = None, noise_variance: Any = None,
                    seed: int | None = None, progress: bool | None = False, label: str | None = None, *,
                    keep: None = None, first_trial: int = 0, client: Any = None,
                    worker_timeout: float = 60.0) -> Rollouts | StreamedRollouts: ...

    def monte_carlo(self, motion: str | Trajectory, trials: int | None = None, noise_variance: Any = None,
                    seed: int | None = None, progress: bool | None = False, label: str | None = None, *,
                    keep: str | None = None, first_trial: int = 0, client: Any = None,
                    worker_timeout: float = 60.0) -> Rollouts | StreamedRollouts:
        """Monte Carlo of a motion (a name of the config, or a trajectory) with the config's noise,
        seed, period, integrator and controller; ``trials``, ``noise_variance`` [N^2 m^2] and ``seed`` override
        the config's. ``keep`` (default: ``simulation.keep``): ``"all"`` keeps every end point
        (`Rollouts`); ``"statistics"`` streams (`StreamedRollouts`): each trial's closest approach
        to the ball (over the whole motion, and over its first pass through the task's hit
        radius), and the end points at the times the summary (`sfcore.statistics.summary_times`)
        and ``outputs.cloud_times`` read. ``first_trial`` numbers the trials (trial ``i`` draws the
        same noise in any split of a run).

        With a ``distributed.Client`` (``client=``), the trials run on its workers in chunks
        (`CLUSTER_CHUNKS` per worker), each worker rebuilding the arm from the config once; the
        chunks are joined in order (`sfcore.rollouts.concatenate`), so the numbers are a local
        run's, bit for bit. Dask recomputes a lost worker's chunks on the others.

        Raises:
            SweepError: The cluster has had no worker for ``worker_timeout`` seconds.
        """
        cfg = self.config
        trajectory = self.plan(motion) if isinstance(motion, str) else motion
        kept: Literal["all", "statistics"] = "statistics" if (keep or cfg.simulation.keep) == "statistics" else "all"
        streamed: dict[str, Any] = {}
        if kept == "statistics":
            clouds = [t for t in cfg.outputs.cloud_times if t <= trajectory.duration + 1e-9]
            times = np.concatenate([summary_times(trajectory, self.target, self.hit_radius), clouds])
            streamed = {"keep": "statistics", "target": self.target, "cloud_times": times,
                        "contact_radius": self.hit_radius}
        trials = cfg.simulation.trials if trials is None else trials
        if client is not None:
            return self._on_cluster(client, trajectory, trials, noise_variance, seed, first_trial, kept,
                                    worker_timeout, progress, label)
        return monte_carlo(self.arm, trajectory, None, trials, seed=cfg.noise.seed if seed is None else seed,
                           first_trial=first_trial,
                           period=cfg.noise.period, integrator=cfg.simulation.integrator, progress=progress,
                           label=label or (motion if isinstance(motion, str) else None), controller=self.controller,
                           noise=self.noise_model(noise_variance, seed), **streamed)

    def _on_cluster(self, client: Any, trajectory: Trajectory, trials: int, noise_variance: Any, seed: int | None,
                    first_trial: int, keep: Literal["all", "statistics"], worker_timeout: float,
                    progress: bool | None, label: str | None) -> Rollouts | StreamedRollouts:
        workers = max(1, len(client.nthreads()))
        chunks = min(trials, CLUSTER_CHUNKS * workers)
        edges = [trials * i // chunks for i in range(chunks + 1)]
        raw = json.dumps(self.config.raw, sort_keys=True)
        futures = {client.submit(_monte_carlo_chunk, raw, trajectory, first_trial + lo, hi - lo, noise_variance,
                                 seed, keep, pure=False): i for i, (lo, hi) in enumerate(zip(edges, edges[1:]))}
        parts: dict[int, Rollouts | StreamedRollouts] = {}
        with tqdm(total=trials, unit="trial", desc=f"Monte Carlo '{label or trajectory.source}' on Dask",
                  disable=(not progress) if progress is not None else None) as bar:
            for future in finished(client, futures, worker_timeout, what="chunk"):
                part = future.result()
                parts[futures[future]] = part
                bar.update(part.trials)
        return concatenate([parts[i] for i in range(chunks)])


#: Chunks of trials per Dask worker in a run on a cluster: a few, so that a slow or lost worker's
#: share is taken up by the others.
CLUSTER_CHUNKS = 4


@functools.lru_cache(maxsize=4)
def _worker_scenario(raw: str) -> Scenario:
    """The scenario of a resolved config on a Dask worker, built once per worker process; one
    thread, since the worker processes share the machine's cores.
    """
    from .config import from_dict

    return Scenario(from_dict(json.loads(raw)), num_threads=1, check=False)


def _monte_carlo_chunk(raw: str, trajectory: Trajectory, first_trial: int, trials: int, noise_variance: Any,
                       seed: int | None, keep: Literal["all", "statistics"]) -> Rollouts | StreamedRollouts:
    """One chunk of a run's trials on a Dask worker (`Scenario.monte_carlo` with ``client=``): the
    worker's own scenario of the same config, from trial ``first_trial``.
    """
    return _worker_scenario(raw).monte_carlo(trajectory, trials, noise_variance, seed, keep=keep,
                                             first_trial=first_trial)
