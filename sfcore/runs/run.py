"""One run of an experiment config: plan every motion (with its fair baselines), simulate each
``trials`` times, summarise, and write one result folder::

    OUT/config.json     the resolved config (every default filled in)
    OUT/results.json    the metrics (keys: sfcore.runs.results.RESULTS_SCHEMA; units in the names)
    OUT/arrays.npz      nominal trajectories and per-trial miss distances (outputs.arrays)
    OUT/figures/, OUT/scene.html   (outputs.figures / outputs.html)

The folder is written whole (`sfcore.runs.folders.result_folder`): an interrupted run
leaves the previous result as it was.
"""

from __future__ import annotations

import io
import json
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..approach import HitPrediction
from ..exceptions import InvalidInputError
from ..gaussian_disc import gaussian_radius
from ..limits import joint_over_limit, speed_over_limit, torque_over_limit
from ..prediction import ErrorPrediction, normal_covariance, predicted_mean_angle
from ..rollouts import StreamedRollouts
from ..simulation import Rollouts
from ..statistics import error_clouds, hitting_summary, paired_difference
from ..trajectory import Trajectory
from .cluster import connect
from .config import ExperimentConfig
from .folders import (
    check_interrupted,
    check_output_folder,
    check_replaceable,
    folder_lock,
    kept_message,
    result_folder,
    write_atomic,
)
from .noises import NOISES
from .progress import stage
from .results import RESULTS_VERSION, RunResults
from .scenario import MotionFailure, Scenario
from .validation import build_arm, check_memory, validate


def prepare(cfg: ExperimentConfig, out_dir: str | Path | None = None,
            num_threads: int | None = None, *, replace: bool = False) -> tuple[Scenario, int]:
    """Everything a run checks before any work, in the order it checks it: the output folder (when
    there is one), the arm, the memory the trials need, and the task against the arm
    (`sfcore.runs.validation.validate`, which plans nothing). `sfcore validate` is this call, so
    it rejects what a run would reject before working; a run then plans every motion before its
    first Monte Carlo, so a planner's failure (a singular line) also comes before any sampling.

    Returns:
        The scenario (nothing planned yet) and the memory estimate of one motion [bytes].

    Raises:
        SfcoreError: The first problem found, naming the config file and the key.
    """
    if out_dir is not None:
        check_output_folder(Path(out_dir))
        check_replaceable(Path(out_dir), cfg.digest(), replace)
    arm = build_arm(cfg, num_threads)
    need = check_memory(cfg, arm.m, arm.n)
    setup = validate(cfg, arm)
    return Scenario(cfg, num_threads, arm=arm, setup=setup), need


def run_experiment(cfg: ExperimentConfig, out_dir: str | Path | None = None, progress: bool | None = None,
                   num_threads: int | None = None, *, replace: bool = False, scheduler: str | Any = None,
                   scheduler_timeout: float = 10.0, worker_timeout: float = 60.0) -> RunResults:
    """Plan, simulate and summarise every motion of a config; write its result folder.

    Everything that can fail is checked first (`prepare`). While it runs, the folder is held
    (`sfcore.runs.folders.folder_lock`): a second run or sweep writing it is refused at once.

    Args:
        cfg: The validated config.
        out_dir: Result folder; None writes nothing.
        progress: Progress bars (None: on a terminal).
        num_threads: Threads for the batched dynamics (None: all cores).
        replace: Replace ``out_dir`` even if it holds another config's result, or files that
            are no sfcore result (``--force``); a result of the same config is always rerun.
        scheduler: A Dask scheduler address (``"tcp://HOST:PORT"``) or a ``distributed.Client``:
            each motion's trials run there in chunks (`Scenario.monte_carlo` with ``client=``),
            with the numbers of a local run; the result folder is written here.
        scheduler_timeout: How long to try to reach ``scheduler`` [s].
        worker_timeout: How long the cluster may have no worker, chunks pending, before the run
            stops [s].

    Returns:
        The content of ``results.json``.

    Raises:
        SweepError: ``scheduler`` cannot be reached, or has had no worker for ``worker_timeout``.
        OutputFolderError: ``out_dir`` holds something else and ``replace`` is not set.
        FolderBusyError: Another process is writing ``out_dir``.
        KeyboardInterrupt: Ctrl-C or SIGTERM; its message says what is left in ``out_dir``.
    """
    cluster = (scheduler, scheduler_timeout, worker_timeout)
    if out_dir is None:
        return _run(cfg, None, progress, num_threads, False, cluster)
    out = Path(out_dir)
    with folder_lock(out):
        try:
            return _run(cfg, out, progress, num_threads, replace, cluster)
        except KeyboardInterrupt as exc:
            raise KeyboardInterrupt(str(exc) or kept_message(out)) from None


def _run(cfg: ExperimentConfig, out_dir: Path | None, progress: bool | None, num_threads: int | None,
         replace: bool, cluster: tuple[Any, float, float]) -> RunResults:
    started = time.perf_counter()
    scenario, _ = prepare(cfg, out_dir, num_threads, replace=replace)
    scheduler, scheduler_timeout, worker_timeout = cluster
    if scheduler is None:
        return _simulate(cfg, scenario, out_dir, progress, started)
    client, owned = connect(scheduler, scheduler_timeout)
    try:
        return _simulate(cfg, scenario, out_dir, progress, started, client, worker_timeout)
    finally:
        if owned:
            client.close()


def _simulate(cfg: ExperimentConfig, scenario: Scenario, out_dir: Path | None, progress: bool | None,
              started: float, client: Any = None, worker_timeout: float = 60.0) -> RunResults:
    from .. import __version__

    arm = scenario.arm
    radius = cfg.task.hit_radius
    motions: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    trajectories: dict[str, Trajectory] = {}
    rollouts_by_motion: dict[str, Rollouts | StreamedRollouts] = {}
    misses: dict[str, np.ndarray] = {}
    # through a pipe the Monte Carlo's bars are off: a line per motion instead (a terminal has the bars)
    lines = progress is None and not sys.stderr.isatty()
    for name, trajectory, baseline in scenario.motions(progress=progress):
        check_interrupted()  # a Ctrl-C dropped inside a compiled callback stops the run here
        if isinstance(trajectory, MotionFailure):  # its own cell, with its error; the others run
            motions[name] = trajectory.to_dict()
            continue
        with stage(f"Monte Carlo {name}: {cfg.simulation.trials} trials", enabled=lines):
            rollouts = scenario.monte_carlo(trajectory, progress=progress, label=name, client=client,
                                            worker_timeout=worker_timeout)
        summary = hitting_summary(arm, rollouts, scenario.target, radius)
        prediction = scenario.prediction(trajectory)
        until = summary.hit_time if summary.hit_time is not None else trajectory.duration
        over = torque_over_limit(arm, trajectory)
        too_fast = speed_over_limit(arm, trajectory)
        entry = {"kind": trajectory.source, "status": trajectory.status, **summary.to_dict(),
                 "predicted_batting_average": scenario.predicted_batting_average(trajectory, prediction),
                 "predicted_closest_approach": _closest_approach_entry(scenario.predicted_hit(trajectory), radius),
                 "predicted_mean_angle_to_tangent_deg": _finite_or_none(predicted_mean_angle(trajectory, prediction,
                                                                                             until)),
                 **predicted_spread(trajectory, prediction, scenario.target),
                 "peak_torque_Nm": float(np.abs(trajectory.tau).max()),
                 "peak_torque_over_limit": over if np.isfinite(over) and over > 0 else None,
                 "peak_speed_over_limit": too_fast if np.isfinite(too_fast) and too_fast > 0 else None,
                 "joint_over_limit": joint_over_limit(arm, trajectory),
                 "start_m": trajectory.p[0].tolist(),
                 "saturated_fraction": None if rollouts.saturated is None else rollouts.saturated_fraction}
        if cfg.outputs.batting_average_at:
            entry["batting_average_at"] = {}
            for count in cfg.outputs.batting_average_at:
                rate = summary.batting_average(count)
                entry["batting_average_at"][str(count)] = {"hits": rate.hits, "trials": rate.trials,
                                                           "batting_average": rate.rate, "ci95": [rate.low, rate.high]}
        if cfg.outputs.cloud_times:
            times = [t for t in cfg.outputs.cloud_times if t <= trajectory.duration + 1e-9]
            entry["error_clouds"] = error_clouds(arm, rollouts, times).to_dict() if times else None
        if baseline is not None and baseline[1] in misses:
            baseline_kind, matched = baseline
            difference, low, high = paired_difference(misses[matched], summary.miss, radius)
            entry.update({"baseline": baseline_kind, "matched_to": matched,
                          "difference_from_matched": difference, "difference_ci95": [low, high]})
        motions[name] = entry
        misses[name] = summary.miss
        trajectories[name] = trajectory
        rollouts_by_motion[name] = rollouts
        for field in ("t", "q", "tau", "p"):
            arrays[f"{name}.{field}"] = getattr(trajectory, field)
        arrays[f"{name}.miss_distance"] = summary.miss
        if summary.first_pass_miss is not None:
            arrays[f"{name}.first_pass_miss"] = summary.first_pass_miss
    results = RunResults(
        name=cfg.name, config_sha256=cfg.digest(), sfcore_version=__version__,
        elapsed_s=time.perf_counter() - started,
        robot={"name": arm.name, "n": arm.n, "m": arm.m, "axes": arm.axes, "tip": arm.tip},
        target=scenario.target.tolist(), task_start_m=scenario.start.tolist(), hit_radius_mm=1e3 * radius,
        noise=noise_entry(scenario),
        controller={"kind": "feedforward"} if scenario.controller is None else scenario.controller.to_dict(),
        trials=cfg.simulation.trials, motions=motions, reference=dict(cfg.reference), results_version=RESULTS_VERSION)
    if out_dir is not None:
        with result_folder(Path(out_dir)) as out:
            write_atomic(out / "config.json", json.dumps(cfg.raw, indent=2))
            if cfg.outputs.arrays:
                buffer = io.BytesIO()
                np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
                write_atomic(out / "arrays.npz", buffer.getvalue())
            if cfg.outputs.figures or cfg.outputs.html:
                with stage("figures and the 3-D scene", enabled=progress is not False):
                    _write_views(scenario, trajectories, rollouts_by_motion, out)
            results = results.replace(elapsed_s=time.perf_counter() - started)
            write_atomic(out / "results.json", results.to_json())
    return results


def noise_entry(scenario: Scenario) -> dict[str, Any]:
    """``results.json``'s noise: the model's variance and share of the command per joint, the
    period, seed and kind, and the kind's other keys (the actuator's ``floor_share``).
    """
    cfg = scenario.config
    floor = scenario.noise.floor_variance(scenario.arm.n)
    own = {name: getattr(cfg.noise, name) for name in NOISES[cfg.noise.kind].keys
           if name not in ("variance", "torque_fraction", "period", "seed")}
    return {"variance_N2m2": None if floor is None else floor.tolist(), "period_s": cfg.noise.period,
            "seed": cfg.noise.seed, "kind": cfg.noise.kind, "torque_fraction": scenario.torque_fraction.tolist(),
            **{name: list(v) if isinstance(v, tuple) else v for name, v in own.items()}}


def _closest_approach_entry(hit: HitPrediction | None, radius: float) -> dict[str, Any] | None:
    """results.json's ``predicted_closest_approach`` of a motion (`sfcore.approach.HitPrediction.to_dict`)."""
    return None if hit is None else hit.to_dict(radius)


def predicted_spread(trajectory: Trajectory, prediction: ErrorPrediction, target: np.ndarray) -> dict[str, Any]:
    """The linear prediction's error across the path at the ball: its principal standard
    deviations [mm] and the r95 of that Gaussian [mm] (empty for a nominal at rest there).
    """
    try:
        cov = normal_covariance(trajectory, prediction, target)
    except InvalidInputError:
        return {}
    std = np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[::-1], 0.0))
    return {"predicted_normal_std_mm": (1e3 * std).tolist(), "predicted_r95_mm": 1e3 * gaussian_radius(cov)}


def _finite_or_none(value: float) -> float | None:
    return value if np.isfinite(value) else None


def _write_views(scenario: Scenario, trajectories: Mapping[str, Trajectory],
                 streamed_or_not: Mapping[str, Rollouts | StreamedRollouts], out: Path) -> None:
    from .. import viz

    # the config refuses figures and the scene with simulation.keep = "statistics"
    rollouts = {name: r for name, r in streamed_or_not.items() if isinstance(r, Rollouts)}
    cfg, radius = scenario.config, scenario.hit_radius
    if cfg.outputs.figures:
        viz.write_run_figures(scenario.arm, trajectories, rollouts, scenario.target, radius, out / "figures",
                              paths=cfg.outputs.path_figure or None)
    if cfg.outputs.html:
        name = next(iter(trajectories))
        scene = viz.scene_for(scenario.arm, trajectories[name], rollouts=rollouts[name], target=scenario.target,
                              radius=radius)
        write_atomic(out / "scene.html", scene.static_html())


def run_case(raw: Mapping[str, Any], case_dir: str, num_threads: int | None = None) -> dict[str, Any]:
    """Run one sweep case from its resolved config; a top-level function so that it pickles."""
    from .config import from_dict

    return run_experiment(from_dict(dict(raw)), case_dir, progress=False, num_threads=num_threads).to_dict()
