"""Config-driven runs and parameter sweeps, resumable, on local processes or a Dask cluster.

A *run* plans every motion of a config, simulates each ``trials`` times and writes one folder::

    OUT/config.json     the resolved config (every default filled in)
    OUT/results.json    the metrics (schema: RESULTS_SCHEMA below; units in the key names)
    OUT/arrays.npz      nominal trajectories and per-trial miss distances (outputs.arrays)
    OUT/figures/, OUT/scene.html   (outputs.figures / outputs.html)

A *sweep* runs one case per point of a grid of dotted keys (``motions.planned.k_s``). Each case
is keyed by the SHA-256 of its resolved config and lives in ``OUT/cases/<key>/``; a case whose
``results.json`` exists is skipped, so an interrupted sweep loses no finished case. The table
``OUT/sweep.csv`` (one row per case) is rewritten after every finished case.

Every case uses its own config's ``noise.seed``: all cases of a sweep see the same noise (common
random numbers, which sharpens comparisons between gains), and the numbers are identical
whatever the executor and the number of workers.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import os
import shutil
import signal
import tempfile
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from .config import ConfigError, ExperimentConfig, from_dict
from .exceptions import (
    IKConvergenceError,
    OutputFolderError,
    ResourceError,
    SfcoreError,
    SfcoreWarning,
    SweepError,
)
from .ik import solve_ik
from .model import Arm
from .planning import Gains, PlannerGains, plan_hitting, retimed_line_in_reach, straight_line
from .planning.aligned import plan_aligned_hit
from .simulation import monte_carlo
from .statistics import hitting_summary, paired_difference
from .trajectory import Trajectory

RESULTS_SCHEMA: dict[str, str] = {
    "name": "experiment name",
    "config_sha256": "hash of the resolved config (config.json)",
    "sfcore_version": "version that produced the results",
    "elapsed_s": "wall time of the run [s]",
    "robot": "arm name, joints n and outputs m",
    "target": "ball centre [m]",
    "hit_radius_mm": "(D_t + D_b) / 2 [mm]",
    "motions.NAME.status": "planner status ('ok', 'not_reached', 'not_stopped', 'joint_limit')",
    "motions.NAME.hit_time_s": "nominal hit time (planner's, or a line's closest approach within the radius) [s]; "
                               "null when the nominal motion does not hit",
    "motions.NAME.stop_time_s": "duration of the nominal motion [s]",
    "motions.NAME.nominal_miss_mm": "closest approach of the nominal path to the ball [mm]",
    "motions.NAME.mean_tangent_angle_deg": "mean angle between u_N1 and the tangent before the hit [deg]",
    "motions.NAME.max_tangent_angle_deg": "largest such angle [deg]",
    "motions.NAME.hits / trials": "trials that hit / trials run",
    "motions.NAME.batting_average": "hits / trials",
    "motions.NAME.batting_average_ci95": "95 % Wilson score interval",
    "motions.NAME.miss_median_mm / miss_p95_mm": "median / 95th percentile closest approach [mm]",
    "motions.NAME.diverged_trials": "trials whose integration diverged; each counts up to its divergence",
    "motions.NAME.baseline": "for a fair comparison: 'k_s_zero' or 'time_matched' (absent for the config's motions)",
    "motions.NAME.matched_to": "the planned motion a baseline is compared with (same start, ball and noise)",
    "motions.NAME.difference_from_matched / difference_ci95":
        "batting average of the matched motion minus the baseline's, paired over the same trials, and its 95 % CI",
    "motions.NAME.cloud_angle_to_tangent_deg": "angle of the Monte Carlo error cloud's principal axis to the path "
                                               "tangent at the hit (or the closest approach) [deg]",
    "motions.NAME.normal_std_mm": "standard deviations of the error normal to the path there (m - 1 values) [mm]",
    "motions.NAME.cloud_mean_angle_to_tangent_deg": "mean before the hit of the angle between the Monte Carlo "
                                                    "error cloud's principal axis and the tangent [deg]",
    "motions.NAME.peak_torque_Nm": "largest nominal joint torque [N m]",
    "reference": "published numbers to compare with (from the config's [reference])",
}


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write a file so that readers see either the old or the whole new content."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    os.replace(tmp, path)


def _in_context(exc: SfcoreError, where: str) -> SfcoreError:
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
        key = "robot.example" if r.example is not None else "robot.urdf"
        raise _in_context(exc, f"{cfg.path or cfg.name}: {key} = {r.example or r.urdf!s}") from None
    if r.q_init is not None and len(r.q_init) != arm.n:
        raise ConfigError(
            f"{cfg.path}: robot.q_init has {len(r.q_init)} entries; {arm.name} has n = {arm.n} joints"
        )
    return arm


def validate_task(cfg: ExperimentConfig, arm: Arm) -> None:
    """Everything about the task that can fail, checked before any work: the start, the target
    and every line's end within reach, vector lengths against ``n`` and ``m``, the noise period
    and line durations against ``dt``.

    Raises:
        SfcoreError: ``ConfigError``, ``UnreachableError``, ... naming the file and the key.
    """
    from .integration import hold_factor

    where = cfg.path or cfg.name
    if len(cfg.noise.variance) not in (1, arm.n):
        raise ConfigError(f"{where}: noise.variance has {len(cfg.noise.variance)} entries; {arm.name} has "
                          f"n = {arm.n} joints (give 1 or {arm.n})")
    try:
        hold_factor(cfg.simulation.dt, cfg.noise.period)
    except SfcoreError as exc:
        raise _in_context(exc, f"{where}: noise.period") from None
    q0, start, target = task_points(cfg, arm)
    try:
        solve_ik(arm, target, q0, tol=1e-8, label="the target")
    except IKConvergenceError:
        pass  # slow convergence is no proof that the target is out of reach
    except SfcoreError as exc:
        raise _in_context(exc, f"{where}: task.target / task.target_offset") from None
    for motion in cfg.motions:
        if motion.kind != "straight_line":
            continue
        steps = motion.duration / cfg.simulation.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ConfigError(f"{where}: motions.{motion.name}.duration = {motion.duration} s should be a whole "
                              f"multiple of simulation.dt = {cfg.simulation.dt} s")
        end = np.asarray(motion.end) if motion.end is not None else (
            start + np.asarray(motion.end_offset) if motion.end_offset is not None else target)
        if end.shape != (arm.m,):
            raise ConfigError(f"{where}: motions.{motion.name}.end has {end.size} entries; "
                              f"the arm has m = {arm.m} outputs")
        try:
            solve_ik(arm, end, q0, tol=1e-8, label=f"the end of motions.{motion.name}")
        except IKConvergenceError:
            pass
        except SfcoreError as exc:
            raise _in_context(exc, f"{where}: motions.{motion.name}.end / end_offset") from None


def task_points(cfg: ExperimentConfig, arm: Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start posture ``q0`` (n,), start point (m,) and target (m,) of a config [rad, m]."""
    q_guess = np.asarray(cfg.robot.q_init) if cfg.robot.q_init is not None else arm.q_home
    t = cfg.task
    if t.start is not None:
        start = np.asarray(t.start)
    else:
        start = arm.position(q_guess) + (np.asarray(t.start_offset) if t.start_offset else 0.0)
    where = cfg.path or cfg.name
    vectors = (("robot.q_init", cfg.robot.q_init), ("task.start", t.start), ("task.start_offset", t.start_offset),
               ("task.target", t.target), ("task.target_offset", t.target_offset))
    for key, vector in vectors:
        joints = key == "robot.q_init"
        size = arm.n if joints else arm.m
        if vector is not None and len(vector) != size:
            what = f"n = {arm.n} joints" if joints else f"m = {arm.m} output axes ({arm.axes})"
            raise ConfigError(f"{where}: {key} has {len(vector)} entries; {arm.name} has {what}")
    try:
        q0 = solve_ik(arm, start, q_guess, label="the start point")
    except SfcoreError as exc:
        raise _in_context(exc, f"{where}: task.start / task.start_offset") from None
    target = np.asarray(t.target) if t.target is not None else start + np.asarray(t.target_offset)
    return q0, start, target


def plan_motion(cfg: ExperimentConfig, motion_name: str, arm: Arm) -> Trajectory:
    """Plan the motion ``motion_name`` of a config."""
    motion = next(m for m in cfg.motions if m.name == motion_name)
    q0, start, target = task_points(cfg, arm)
    dt = cfg.simulation.dt
    if motion.kind == "potential_field":
        gains = PlannerGains(Gains(motion.k_s, motion.k_h, motion.k_d),
                             Gains(motion.k_s_after, motion.k_h_after, motion.k_d_after))
        return plan_hitting(arm, target, q0=q0, gains=gains, target_diameter=cfg.task.ball_diameter,
                            stop_speed=motion.stop_speed, dt=dt, time_limit=motion.time_limit,
                            block_normalized=motion.block_normalized, direction=motion.direction,
                            gramian_horizon=motion.gramian_horizon, noise_var=np.asarray(cfg.noise.variance))
    if motion.kind == "aligned":
        return plan_aligned_hit(arm, target, aligned_hit_time(cfg, motion.name, arm), q0=q0, speed=motion.speed,
                                noise_var=np.asarray(cfg.noise.variance), dt=dt)
    if motion.end is not None:
        end = np.asarray(motion.end)
    elif motion.end_offset is not None:
        end = start + np.asarray(motion.end_offset)
    else:
        end = target
    return straight_line(arm, start, end, motion.duration, dt=dt, q_init=q0)


def aligned_hit_time(cfg: ExperimentConfig, motion_name: str, arm: Arm) -> float:
    """An aligned motion's hit time: its own, else the first potential-field motion's (so that
    the two are compared at the same moment), else 0.3 s.
    """
    motion = next(m for m in cfg.motions if m.name == motion_name)
    if motion.hit_time is not None:
        return motion.hit_time
    for other in cfg.motions:
        if other.kind == "potential_field":
            planned = plan_motion(cfg, other.name, arm)
            if planned.hit_time is not None:
                return planned.hit_time
    return 0.3


def plan_baseline(cfg: ExperimentConfig, motion_name: str, baseline: str, planned: Trajectory,
                  arm: Arm) -> Trajectory | None:
    """The fair comparison ``baseline`` of a planned potential-field motion.

    ``"k_s_zero"``: the same planner and gains with ``k_s = 0`` (no singular-direction force).
    ``"time_matched"``: the minimum-jerk straight line from the same start through the same
    ball, retimed to pass it at the planned hit time (:func:`sfcore.planning.retimed_line`); it
    goes as far past the ball as the config's own line through the ball does, else 1.5 times
    the distance. None when the planned motion has no hit time to match.
    """
    if baseline == "k_s_zero":
        return plan_motion(cfg.with_overrides({f"motions.{motion_name}.k_s": 0.0}), motion_name, arm)
    if planned.hit_time is None:
        return None
    q0, start, target = task_points(cfg, arm)
    stretch = 1.5
    for motion in cfg.motions:
        if motion.kind != "straight_line" or (motion.end is None and motion.end_offset is None):
            continue
        end = np.asarray(motion.end) if motion.end is not None else start + np.asarray(motion.end_offset)
        to_ball, to_end = target - start, end - start
        ratio = float(to_end @ to_ball / (to_ball @ to_ball))
        if ratio > 1.0 and np.linalg.norm(to_end - ratio * to_ball) < 1e-6:  # the line passes the ball
            stretch = ratio
            break
    return retimed_line_in_reach(arm, start, target, planned.hit_time, stretch=stretch, dt=cfg.simulation.dt,
                                 q_init=q0)


def run_experiment(cfg: ExperimentConfig, out_dir: str | Path | None = None, progress: bool | None = None,
                   num_threads: int | None = None) -> dict[str, Any]:
    """Plan, simulate and summarise every motion of a config; write its result folder.

    Args:
        cfg: The validated config.
        out_dir: Result folder; None writes nothing.
        progress: Progress bars (None: on a terminal).
        num_threads: Threads for the batched dynamics (None: all cores).

    Returns:
        The content of ``results.json``.
    """
    from . import __version__

    started = time.perf_counter()
    if out_dir is not None:
        check_output_folder(Path(out_dir))
    arm = build_arm(cfg, num_threads)
    check_memory(cfg, arm.m, arm.n)
    validate_task(cfg, arm)
    _, _, target = task_points(cfg, arm)
    radius = cfg.task.hit_radius
    motions: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    trajectories: dict[str, Trajectory] = {}
    rollouts_by_motion = {}
    plans: list[tuple[str, str, Trajectory, tuple[str, str] | None]] = []
    for motion in cfg.motions:
        trajectory = plan_motion(cfg, motion.name, arm)
        plans.append((motion.name, motion.kind, trajectory, None))
        if motion.kind in ("potential_field", "aligned"):
            for kind_of in motion.baselines:
                if motion.kind == "aligned" and kind_of == "k_s_zero":
                    continue  # no singular-direction force to switch off
                planned = plan_baseline(cfg, motion.name, kind_of, trajectory, arm)
                if planned is not None:
                    plans.append((f"{motion.name}_{kind_of}", planned.source, planned, (kind_of, motion.name)))
    misses: dict[str, np.ndarray] = {}
    for name, kind, trajectory, baseline in plans:
        rollouts = monte_carlo(arm, trajectory, np.asarray(cfg.noise.variance), cfg.simulation.trials,
                               seed=cfg.noise.seed, period=cfg.noise.period,
                               integrator=cfg.simulation.integrator, progress=progress, label=name)
        summary = hitting_summary(arm, rollouts, target, radius)
        entry = {"kind": kind, "status": trajectory.status, **summary.to_dict(),
                 "peak_torque_Nm": float(np.abs(trajectory.tau).max())}
        if baseline is not None:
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
    results = {
        "name": cfg.name,
        "config_sha256": cfg.digest(),
        "sfcore_version": __version__,
        "elapsed_s": time.perf_counter() - started,
        "robot": {"name": arm.name, "n": arm.n, "m": arm.m, "axes": arm.axes, "tip": arm.tip},
        "target": target.tolist(),
        "hit_radius_mm": 1e3 * radius,
        "noise": {"variance_N2m2": list(cfg.noise.variance), "period_s": cfg.noise.period, "seed": cfg.noise.seed},
        "trials": cfg.simulation.trials,
        "motions": motions,
        "reference": dict(cfg.reference),
    }
    if out_dir is not None:
        with result_folder(Path(out_dir)) as out:
            write_atomic(out / "config.json", json.dumps(cfg.raw, indent=2))
            if cfg.outputs.arrays:
                buffer = io.BytesIO()
                np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
                write_atomic(out / "arrays.npz", buffer.getvalue())
            if cfg.outputs.figures or cfg.outputs.html:
                _write_views(cfg, arm, trajectories, rollouts_by_motion, target, out)
            results["elapsed_s"] = time.perf_counter() - started
            write_atomic(out / "results.json", json.dumps(results, indent=2))
    return results


def memory_estimate(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Upper bound [bytes] of the memory a run of ``cfg`` needs for one motion's Monte Carlo: the
    end points ``8 trials T m`` with ``T`` the longest motion's samples (a potential-field motion
    may run to its time limit), one chunk of noise (at most 64 MiB), and the miss distances.
    """
    from .simulation import NOISE_CHUNK_BYTES

    seconds = max(mo.time_limit if mo.kind == "potential_field" else
                  1.25 * (mo.hit_time or 2.0) if mo.kind == "aligned" else mo.duration for mo in cfg.motions)
    samples = int(round(seconds / cfg.simulation.dt)) + 1
    trials = cfg.simulation.trials
    noise = min(NOISE_CHUNK_BYTES, 8 * max(1000, trials) * samples * n) if trials else 0
    return 8 * trials * samples * m + noise + 16 * trials


def available_memory() -> int | None:
    """MemAvailable from ``/proc/meminfo`` [bytes], or None where there is no such file."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_memory(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Refuse, before any work, a run that would not fit in the available memory.

    Raises:
        ResourceError: With the estimate and what is available.
    """
    need = memory_estimate(cfg, m, n)
    have = available_memory()
    if have is not None and need > 0.9 * have:
        raise ResourceError(
            f"{cfg.path or cfg.name}: simulation.trials = {cfg.simulation.trials} would need about "
            f"{need / 2**30:.1f} GiB for one motion's end points and noise, but {have / 2**30:.1f} GiB "
            f"are available; use fewer trials (about {int(cfg.simulation.trials * 0.9 * have / need)} fit)")
    return need


def check_output_folder(out: Path) -> None:
    """Fail before any work if ``out`` cannot become a result folder (a file is in the way, a
    parent is a file, or its parent is not writable).

    Raises:
        OutputFolderError: With what is in the way.
    """
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"the output folder {out} is a file; remove it or choose another --out")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputFolderError(f"the output folder {out} would be inside {parent}, which is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFolderError(f"cannot write the output folder {out}: {parent} is not writable")


@contextlib.contextmanager
def result_folder(out: Path) -> Iterator[Path]:
    """Write a result folder all at once: into a hidden sibling, renamed into place at the end.

    An interrupted or failed run leaves the previous folder untouched (or no folder), never old
    and new files side by side. The swap itself runs with Ctrl-C deferred.
    """
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        yield staging
        with _interrupts_deferred():
            backup = None
            if out.exists():
                backup = out.with_name(f".{out.name}.{os.getpid()}.old")
                os.rename(out, backup)
            os.rename(staging, out)
            if backup is not None:
                shutil.rmtree(backup, ignore_errors=True)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT until the block is done (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *args: received.append(args))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            raise KeyboardInterrupt


def _write_views(cfg: ExperimentConfig, arm: Arm, trajectories: Mapping[str, Trajectory],
                 rollouts: Mapping[str, Any], target: np.ndarray, out: Path) -> None:
    from . import viz

    if cfg.outputs.figures:
        viz.write_run_figures(arm, trajectories, rollouts, target, cfg.task.hit_radius, out / "figures")
    if cfg.outputs.html:
        name = next(iter(trajectories))
        scene = viz.scene_for(arm, trajectories[name], rollouts=rollouts[name], target=target,
                              radius=cfg.task.hit_radius)
        write_atomic(out / "scene.html", scene.static_html())


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def format_results(results: Mapping[str, Any]) -> str:
    """A plain-text summary table of a run's results, with reference numbers if any.

    Baselines follow the motion they are matched to, indented, with the difference of batting
    averages (planned minus baseline, paired over the same trials) and its 95 % interval.
    """
    reference = (results.get("reference") or {}).get("batting_average") or {}
    lines = [f"{results['name']}: {results['robot']['name']} (n = {results['robot']['n']}), "
             f"{results['trials']} trials, noise variance {results['noise']['variance_N2m2']} N^2m^2 "
             f"every {1e3 * results['noise']['period_s']:g} ms, hit within {results['hit_radius_mm']:g} mm",
             "",
             f"{'motion':24}{'status':>12}{'hit t [s]':>10}{'stop [s]':>9}{'angle [deg]':>12}{'cloud mean':>11}"
             f"{'at hit':>7}"
             f"{'normal std [mm]':>16}{'batting average (95 % CI)':>30}{'planned minus':>22}{'paper':>7}"]
    labels = {"k_s_zero": "  k_s = 0", "time_matched": "  line, same t_h"}
    for name, m in results["motions"].items():
        lo, hi = m["batting_average_ci95"]
        ref = reference.get(name)
        average = f"{100 * m['batting_average']:.1f} % ({100 * lo:.1f}-{100 * hi:.1f})"
        paper = f"{100 * ref:.0f} %" if ref is not None else ""
        label = labels.get(m.get("baseline", ""), name) if "baseline" in m else name
        if "difference_from_matched" in m:
            d, (dlo, dhi) = m["difference_from_matched"], m["difference_ci95"]
            versus = f"{100 * d:+.1f} ({100 * dlo:+.1f}, {100 * dhi:+.1f})"
        else:
            versus = ""
        normal = "/".join(f"{s:.1f}" for s in m.get("normal_std_mm", [])) or "-"
        def degrees(value: float | None) -> str:
            return "-" if value is None or value != value else f"{value:.1f}"
        lines.append(
            f"{label:24}{m['status']:>12}{_seconds(m['hit_time_s']):>10}{m['stop_time_s']:9.3f}"
            f"{m['mean_tangent_angle_deg']:12.1f}{degrees(m.get('cloud_mean_angle_to_tangent_deg')):>11}"
            f"{degrees(m.get('cloud_angle_to_tangent_deg')):>7}{normal:>16}{average:>30}{versus:>22}{paper:>7}"
        )
    source = (results.get("reference") or {}).get("source")
    if source:
        lines.append(f"\npaper: {source}")
    if any("baseline" in m for m in results["motions"].values()):
        lines.append("k_s = 0: the same planner without the singular-direction force; line, same t_h: the straight "
                     "line through the ball retimed to pass it at the planned hit time (same start, ball and noise)")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- sweeps
def expand_grid(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """All combinations of the swept values, in a stable order (last key fastest)."""
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def run_case(raw: Mapping[str, Any], case_dir: str, num_threads: int | None = None) -> dict[str, Any]:
    """Run one sweep case from its resolved config; a top-level function so that it pickles."""
    cfg = from_dict(dict(raw))
    return run_experiment(cfg, case_dir, progress=False, num_threads=num_threads)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes:
        table: Path of ``sweep.csv``.
        rows: One dict per case (swept values and metrics).
        ran: Number of cases run now.
        skipped: Number of cases found already done.
    """

    table: Path
    rows: list[dict[str, Any]]
    ran: int
    skipped: int


def _row(case_key: str, overrides: Mapping[str, Any], results: Mapping[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"case": case_key[:12]}
    row.update({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in overrides.items()})
    for name, m in results["motions"].items():
        row[f"{name}.status"] = m["status"]
        row[f"{name}.batting_average"] = m["batting_average"]
        row[f"{name}.ci95_low"], row[f"{name}.ci95_high"] = m["batting_average_ci95"]
        row[f"{name}.hit_time_s"] = m["hit_time_s"]
        row[f"{name}.mean_tangent_angle_deg"] = m["mean_tangent_angle_deg"]
        row[f"{name}.miss_median_mm"] = m["miss_median_mm"]
    return row


def _write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    fields: list[str] = []
    for row in rows:
        fields += [k for k in row if k not in fields]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields)
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, buffer.getvalue())


def sweep(
    cfg: ExperimentConfig,
    grid: Mapping[str, Sequence[Any]],
    out_dir: str | Path,
    workers: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | None = None,
    heatmap: bool = True,
    run: Callable[..., dict[str, Any]] = run_case,
    scheduler_timeout: float = 10.0,
) -> SweepResult:
    """Run a config over a grid of overrides, resumably.

    Args:
        cfg: The base config.
        grid: Dotted key -> values, e.g. ``{"motions.planned.k_s": [10, 35]}``.
        out_dir: Sweep folder.
        workers: Local worker processes (1: run in this process).
        scheduler: A Dask scheduler address (``"tcp://host:8786"``) or a ``distributed.Client``;
            overrides ``workers``.
        progress: Progress bar over cases (None: on a terminal).
        heatmap: Draw ``heatmap_<motion>.png`` of the batting average when two keys are swept.
        run: The case runner (tests replace it).
        scheduler_timeout: How long to try to reach the Dask scheduler before a
            :class:`~sfcore.SweepError` [s] (default 10).

    Raises:
        ConfigError: A swept key or value is not valid (checked for every case before any runs).
    """
    out = Path(out_dir)
    cases = []
    for overrides in expand_grid(grid):
        case_cfg = cfg.with_overrides(overrides)
        cases.append((case_cfg.digest(), overrides, case_cfg))
    rows: dict[str, dict[str, Any]] = {}
    pending = []
    for key, overrides, case_cfg in cases:
        done = out / "cases" / key[:16] / "results.json"
        if done.is_file():
            rows[key] = _row(key, overrides, json.loads(done.read_text()))
        else:
            pending.append((key, overrides, case_cfg))
    skipped = len(rows)
    write_atomic(out / "sweep.json", json.dumps({"base": cfg.raw, "grid": grid}, indent=2, default=str))
    table = out / "sweep.csv"
    order = [key for key, _, _ in cases]

    raws = {key: case_cfg.raw for key, _, case_cfg in cases}

    def finished(key: str, overrides: Mapping[str, Any], results: Mapping[str, Any]) -> None:
        case_dir = out / "cases" / key[:16]
        if not (case_dir / "results.json").is_file():  # a cluster worker without our filesystem
            write_atomic(case_dir / "config.json", json.dumps(raws[key], indent=2))
            write_atomic(case_dir / "results.json", json.dumps(results, indent=2))
        rows[key] = _row(key, overrides, results)
        _write_table(table, [rows[k] for k in order if k in rows])

    bar = tqdm(total=len(cases), initial=skipped, unit="case", desc="sweep",
               disable=(not progress) if progress is not None else None)
    try:
        if scheduler is not None:
            _run_dask(pending, out, scheduler, run, finished, bar, scheduler_timeout)
        elif workers > 1:
            threads = max(1, (os.cpu_count() or 1) // workers)
            with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
                futures = {pool.submit(run, c.raw, str(out / "cases" / k[:16]), threads): (k, o)
                           for k, o, c in pending}
                for future in as_completed(futures):
                    key, overrides = futures[future]
                    finished(key, overrides, future.result())
                    bar.update()
        else:
            for key, overrides, case_cfg in pending:
                finished(key, overrides, run(case_cfg.raw, str(out / "cases" / key[:16])))
                bar.update()
    finally:
        bar.close()
    ordered = [rows[k] for k in order if k in rows]
    _write_table(table, ordered)
    if heatmap and len(grid) == 2:
        from .viz.figures import sweep_heatmaps

        sweep_heatmaps(ordered, list(grid), [m.name for m in cfg.motions], out)
    return SweepResult(table, ordered, len(pending), skipped)


def _run_dask(pending: Iterable[tuple[str, Mapping[str, Any], ExperimentConfig]], out: Path,
              scheduler: str | Any, run: Callable[..., dict[str, Any]],
              finished: Callable[[str, Mapping[str, Any], Mapping[str, Any]], None], bar: tqdm,
              timeout: float = 10.0) -> None:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency of the cluster extra
        raise ConfigError("a Dask scheduler needs `pip install 'dask[distributed]'`") from exc
    if isinstance(scheduler, Client):
        client = scheduler
    else:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler {scheduler!r} within {timeout:g} s "
                             f"({type(exc).__name__}); check the address (tcp://HOST:PORT) and that it runs") from None
        if not client.scheduler_info().get("workers"):
            warnings.warn(f"the Dask scheduler {scheduler!r} has no worker connected yet: cases wait until one "
                          "joins", SfcoreWarning, stacklevel=3)
    try:
        futures = {}
        for key, overrides, case_cfg in pending:
            future = client.submit(run, case_cfg.raw, str(out / "cases" / key[:16]), 1, key=f"sfcore-{key}",
                                   pure=False)
            futures[future] = (key, overrides)
        for future in dask_completed(list(futures)):
            key, overrides = futures[future]
            finished(key, overrides, future.result())
            bar.update()
    finally:
        if client is not scheduler:
            client.close()


def load_results(result_dir: str | Path) -> dict[str, Any]:
    """Read a run's ``results.json``.

    Raises:
        SfcoreError: The folder holds no finished run.
    """
    folder = Path(result_dir)
    if not folder.is_dir():
        raise SfcoreError(f"{result_dir} does not exist" if not folder.exists() else f"{result_dir} is not a folder")
    path = folder / "results.json"
    if not path.is_file():
        raise SfcoreError(f"{result_dir} holds no results.json: not a finished sfcore run")
    try:
        results = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SfcoreError(f"{path} is corrupt ({exc}); rerun the experiment") from None
    missing = [key for key in ("name", "robot", "trials", "noise", "motions", "hit_radius_mm")
               if not isinstance(results, dict) or key not in results]
    if missing:
        raise SfcoreError(f"{path} is incomplete (no {', '.join(missing)}); rerun the experiment")
    return results
