"""Which motion to run (issue 35): on each suite arm at noise it can have (the actuator model:
1 % of each joint's effort limit plus 5 % of the command, saturation on, docs/noise.md), the
best-timed line, the aligned hit at its own best hit time and the best motion (the optimiser,
`sfcore.planning.best_motion`), judged by r95 with its interval and by the batting average at
the radius where the best-timed line hits 50 % (at 8 mm such noise is hit every time). Each arm
is one ordinary experiment config (`run_experiment`), finished arms are kept.

What it answers: with the hit time free (or with the speed the hit needs at the ball, ``speed``),
which motion hits most often, and how much does the error's direction add to timing? The ratio
of the best motion's r95 to the best-timed line's says it arm by arm; where its interval reaches
1, the direction adds nothing that the trials can see.
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..approach import probability_from_quantiles
from ..batting import wilson_interval
from ..exceptions import SfcoreError
from ..gaussian_disc import gaussian_hit_probability
from ..model import Arm
from .arms import reachable_offset
from .config import ExperimentConfig, from_dict
from .folders import check_output_folder, write_atomic
from .progress import stage
from .run import predicted_spread, run_experiment
from .scenario import Scenario
from .suite import PAPER_HIT_TIME, SUITE_ARMS, _paper_task

#: The hit times searched [s]: from faster than any suite arm's limits allow to slower than its
#: slowest (the Kinova's and TALOS's velocity limits do not let them hit within 1 s).
WINDOW = (0.05, 2.0)

#: The suite's hit time on the arms other than the SR-402DD [s]: its mean speed is the ball's
#: distance over it.
SUITE_HIT_TIME = 0.3

#: The motions of each arm's run, in the table's order.
MOTIONS = ("best_line", "aligned", "best_motion")
#: With ``free_start``: the best motion with its start free too (a block of its own).
FREE = "best_free"
#: The motions' names in the tables' notes.
LABELS = {"best_line": "line", "aligned": "aligned", "best_motion": "best motion", FREE: "start free"}


def required_speed(arm: str, axes: str) -> tuple[float, float]:
    """The speed the hit needs at the ball in the ``speed`` study [m/s]: the suite's mean speed
    (the ball's distance from the start over the suite's hit time) plus or minus 20 %.
    """
    if arm == "sr402dd":
        start, ball, _, _ = _paper_task()
        mean = float(np.linalg.norm(np.subtract(ball, start))) / PAPER_HIT_TIME
    else:
        mean = float(np.linalg.norm(reachable_offset(Arm.from_example(arm, axes=axes)))) / SUITE_HIT_TIME
    return 0.8 * mean, 1.2 * mean


def which_motion_config(arm: str, axes: str, trials: int, controller: Mapping[str, Any] | None = None,
                        speed: bool = False, free_start: bool = False) -> ExperimentConfig:
    """The experiment of one arm: its suite task, the actuator noise, the best-timed line, the
    aligned hit at its own best time and the best motion; ``controller``: a ``[controller]``
    table that executes them (default feed-forward); ``speed``: each at the `required_speed`;
    ``free_start``: the best motion with its start free as well (`FREE`).
    """
    return from_dict(which_motion_table(arm, axes, trials, controller, speed, free_start))


def which_motion_table(arm: str, axes: str, trials: int, controller: Mapping[str, Any] | None = None,
                       speed: bool = False, free_start: bool = False) -> dict[str, Any]:
    """`which_motion_config`'s config as the table it is read from (to change before reading)."""
    if arm == "sr402dd":
        start, ball, _, _ = _paper_task()
        task: dict[str, Any] = {"start": start, "target": ball}
    else:
        task = {"target_offset": [float(x) for x in reachable_offset(Arm.from_example(arm, axes=axes))]}
    window = list(WINDOW)
    motions: dict[str, dict[str, Any]] = {
        "best_line": {"kind": "best_timed_line", "hit_window": window},
        "aligned": {"kind": "aligned", "hit_window": window, "baselines": []},
        "best_motion": {"kind": "best_motion", "hit_window": window, "baselines": []}}
    if speed:
        low, high = required_speed(arm, axes)
        motions["best_line"]["hit_speed"] = motions["best_motion"]["hit_speed"] = [low, high]
        motions["aligned"]["speed"] = 0.5 * (low + high)
    if free_start:
        motions[FREE] = {**motions["best_motion"], "free_start": True}
    return {
        "name": f"which_motion_{arm}" + ("_speed" if speed else ""),
        "robot": {"example": arm, "axes": axes},
        "task": task,
        "motions": motions,
        "noise": {"kind": "actuator", "seed": 0},
        "simulation": {"trials": trials},
        "outputs": {"figures": False, "html": False},
        **({"controller": dict(controller)} if controller else {}),
    }


def _with_predictions(cfg: ExperimentConfig, folder: Path, results: dict[str, Any]) -> dict[str, Any]:
    """``results`` with each motion's predictions (``predicted_r95_mm``, ``predicted_normal_std_mm``
    and ``predicted_closest_approach``), for a folder written before ``results.json`` held them:
    the motions planned again and predicted, the file rewritten whole. A motion planned again
    that is not the one the folder ran (its hit time, duration or peak torque differ) gets none.
    """
    missing = [name for name, m in results["motions"].items()
               if "r95_mm" in m and ("predicted_normal_std_mm" not in m or "predicted_closest_approach" not in m)]
    if not missing:
        return results
    scenario = Scenario(cfg)
    for name in missing:
        motion, entry = scenario.plan(name), results["motions"][name]
        same = (np.isclose(motion.duration, entry["stop_time_s"], rtol=0, atol=1e-9)
                and np.isclose(float(np.abs(motion.tau).max()), entry["peak_torque_Nm"], rtol=1e-9, atol=0))
        if not same:
            continue
        entry.update(predicted_spread(motion, scenario.prediction(motion), scenario.target))
        hit = scenario.predicted_hit(motion)
        entry["predicted_closest_approach"] = None if hit is None else hit.to_dict(cfg.task.hit_radius)
    write_atomic(folder / "results.json", json.dumps(results, indent=2))
    return results


def rates_at_line_median(folder: Path, results: Mapping[str, Any] | None = None,
                         motions: Sequence[str] = (*MOTIONS, FREE)) -> dict[str, Any]:
    """The batting average of each motion at ``r50``, the radius where the best-timed line hits
    50 % (its median closest approach), with Wilson intervals, from the run's ``arrays.npz``;
    with ``results`` (its ``results.json``'s motions), also the predictions there, by name: the
    closest approach's (``predicted``, `sfcore.approach`) and the Gaussian across the path's
    (``predicted_gaussian``).
    """
    with np.load(folder / "arrays.npz") as arrays:
        misses = {name: arrays[f"{name}.miss_distance"] for name in motions if f"{name}.miss_distance" in arrays}
    if "best_line" not in misses:
        return {}
    r50 = float(np.median(misses["best_line"]))
    out: dict[str, Any] = {"r50_mm": 1e3 * r50}
    out["predicted"], out["predicted_gaussian"] = {}, {}
    for name, miss in misses.items():
        hits = int(np.sum(miss < r50))
        out[name] = [hits / miss.size, *wilson_interval(hits, miss.size)]
        entry = (results or {}).get(name, {})
        if entry.get("predicted_normal_std_mm"):
            std = 1e-3 * np.asarray(entry["predicted_normal_std_mm"])
            out["predicted_gaussian"][name] = gaussian_hit_probability(np.diag(std**2), r50)
        if (entry.get("predicted_closest_approach") or {}).get("miss_quantiles_mm"):
            quantiles = entry["predicted_closest_approach"]["miss_quantiles_mm"]
            out["predicted"][name] = probability_from_quantiles(quantiles, 1e3 * r50)
    return out


@dataclass(frozen=True)
class WhichMotion:
    """One row per arm: its motions as ``results.json`` holds them, or the error that stopped it."""

    rows: tuple[dict[str, Any], ...]
    folder: Path

    def format(self) -> str:
        """The table (`format_which_motion`) and where the results are."""
        return format_which_motion(self.rows) + f"\n\nresults in {self.folder}/ (one folder per arm; rerun to resume)"


def run_which_motion(out_dir: str | Path, trials: int = 2000, arms: Sequence[tuple[str, str]] = SUITE_ARMS,
                     progress: bool | None = None, controller: Mapping[str, Any] | None = None,
                     speed: bool = False, free_start: bool = False) -> WhichMotion:
    """Run every arm's experiment (skipping those finished with the same config); one row each;
    ``controller`` executes every motion (e.g. ``{"kind": "computed_torque", "frequency_hz": 5.0}``);
    ``speed``: at the `required_speed`; ``free_start``: the best motion with its start free too.
    """
    out = Path(out_dir)
    check_output_folder(out)
    rows: list[dict[str, Any]] = []
    for name, axes in arms:
        try:
            with stage(f"which motion: {name}", enabled=progress is not False):
                cfg = which_motion_config(name, axes, trials, controller, speed, free_start)
                folder = out / name
                done = folder / "results.json"
                results = json.loads(done.read_text()) if done.is_file() else None
                if results is None or results.get("config_sha256") != cfg.digest():
                    results = run_experiment(cfg, folder, progress=progress, replace=True).to_dict()
                else:
                    results = _with_predictions(cfg, folder, results)
                rates = rates_at_line_median(folder, results["motions"])
        except SfcoreError as exc:
            rows.append({"arm": name, "error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append({"arm": name, "n": results["robot"]["n"], "motions": results["motions"], "at_r50": rates})
    return WhichMotion(tuple(rows), out)


def _time(m: dict[str, Any]) -> str:
    """A motion's hit time [s], or "-" when its nominal does not hit (not 0.000)."""
    return "-" if m.get("hit_time_s") is None else f"{m['hit_time_s']:.3f}"


def _mm(x: float) -> str:
    return f"{x:.2f}" if x < 10 else f"{x:.1f}" if x < 100 else f"{x:.0f}"


def _r95(m: dict[str, Any] | None) -> str:
    if m is None or "r95_mm" not in m:
        return "-"
    low, high = m["r95_ci95_mm"]
    return f"{_mm(m['r95_mm'])} ({_mm(low)}-{_mm(high)})"


def _ratio(a: dict[str, Any], b: dict[str, Any]) -> tuple[float, float, float]:
    """``a``'s r95 over ``b``'s, and its range from the intervals' ends."""
    (a_low, a_high), (b_low, b_high) = a["r95_ci95_mm"], b["r95_ci95_mm"]
    return a["r95_mm"] / b["r95_mm"], a_low / b_high, a_high / b_low


def _ratio_text(ratio: tuple[float, float, float]) -> str:
    """A ratio and its range, two decimals below 10, one below 100, none above: it fits 16 columns."""
    digits = 2 if max(ratio) < 10 else 1 if max(ratio) < 100 else 0
    value, low, high = (f"{x:.{digits}f}" for x in ratio)
    return f"{value} ({low}-{high})"


def _past(m: dict[str, Any]) -> str:
    """``"*"`` for a motion past the URDF's limits at every hit time it tried, else ``""``."""
    return "*" if m.get("status") == "over_limits" else ""


def _rate(x: Sequence[float] | None) -> str:
    return "-" if not x else f"{100 * x[0]:.1f} ({100 * x[1]:.1f}-{100 * x[2]:.1f})"


def format_which_motion(rows: Sequence[dict[str, Any]]) -> str:
    """Two blocks, one line per arm. First the hit times and r95 [mm] of the best-timed line, the
    aligned hit and the best motion (with its 95 % interval), and the best motion's r95 over the
    line's and over the better of the other two (ranges from the intervals' ends); then each
    motion's batting average at r50, the radius where the line hits 50 %. Then what they say.
    """
    lines = [f"{'arm':14}{'line':>13}{'aligned':>14}{'best motion':>25}{'best/line':>17}{'best/others':>17}",
             f"{'':14}{'t_h':>6}{'r95':>7}{'t_h':>7}{'r95':>7}{'t_h':>7}{'r95 (95 % CI)':>18}"]
    block = [f"{'arm':14}{'r50 [mm]':>8}{'line':>20}{'aligned':>20}{'best motion':>20}{'closest':>9}"
             f"{'gaussian':>9}"]
    verdicts, beats, clear = [], [], []
    for row in rows:
        if "error" in row:
            lines.append(f"{row['arm']:14}  {row['error'][:84]}".rstrip())
            continue
        m = row["motions"]
        got = [m.get(name) for name in MOTIONS]
        if any(x is None or "r95_mm" not in x for x in got):
            errors = "; ".join(x.get("error", "") for x in got if x is not None and "r95_mm" not in x)
            lines.append(f"{row['arm']:14}  {errors[:84]}")
            continue
        line, aligned, best = got
        to_line, to_others = _ratio(best, line), _ratio(best, min(line, aligned, key=lambda x: x["r95_mm"]))
        lines.append(f"{row['arm']:14}{_time(line):>6}{_mm(line['r95_mm']) + _past(line):>7}{_time(aligned):>7}"
                     f"{_mm(aligned['r95_mm']) + _past(aligned):>7}{_time(best):>7}{_r95(best) + _past(best):>18}"
                     f"{_ratio_text(to_line):>17}{_ratio_text(to_others):>17}")
        rates = row.get("at_r50") or {}
        if rates.get("best_motion") and rates.get("best_line"):  # 10 points or more, intervals apart, r95 <= 0.8
            gain = rates["best_motion"][0] - rates["best_line"][0]
            clear.append(gain >= 0.10 and rates["best_motion"][1] > rates["best_line"][2] and to_line[0] <= 0.8)
        if rates:
            predicted = [(rates.get(key) or {}).get("best_motion") for key in ("predicted", "predicted_gaussian")]
            block.append(f"{row['arm']:14}{rates['r50_mm']:8.2f}" + "".join(f"{_rate(rates.get(name)):>20}"
                                                                           for name in MOTIONS)
                         + "".join("-".rjust(9) if p is None else f"{100 * p:9.1f}" for p in predicted))
        within = [x for x in (line, aligned) if not _past(x)]  # the others a user could run
        if _past(best):
            verdicts.append("no motion within the limits in the window")
        elif _past(line):
            verdicts.append("the line past the limits at every hit time")
        else:
            verdicts.append("direction adds" if to_line[2] < 1.0 else "the line better" if to_line[1] > 1.0
                            else "no difference seen")
        if not _past(best) and not within:
            beats.append("the only motion within the limits")
        elif not _past(best):
            to_within = _ratio(best, min(within, key=lambda x: x["r95_mm"]))
            beats.append("beats the others" if to_within[2] < 1.0 else "behind the others" if to_within[1] > 1.0
                         else "level with the others")
    counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
    others = {v: beats.count(v) for v in dict.fromkeys(beats)}
    lines += ["", *block, "",
              *textwrap.wrap(
                  "line: the best-timed line; aligned: the aligned hit at its own best hit time; best motion: the "
                  "optimiser (sfcore.planning.best_motion); times in s, r95 [mm]; best/line, best/others: the best "
                  "motion's r95 over the line's and over the better of the line and the aligned hit (range: from "
                  "the intervals' ends); r50: the radius where the line hits 50 %, the batting averages there [%] "
                  "(95 % interval), and the best motion's predicted by the closest approach (closest, "
                  "sfcore.approach) and by the Gaussian across the path at the hit sample (gaussian); *: no hit "
                  "time in the window keeps that motion within the URDF's effort, velocity and joint limits "
                  "(then it is not among the others the best motion is held against)", 100),
              *textwrap.wrap("the direction, once timing is free: " + ", ".join(
                  f"{v} on {c} arm{'s' if c != 1 else ''}" for v, c in counts.items()), 100),
              *textwrap.wrap("the best motion: " + ", ".join(f"{v} on {c} arm{'s' if c != 1 else ''}"
                                                             for v, c in others.items()), 100),
              *textwrap.wrap(f"at r50 the best motion beats the line by 10 points or more, the intervals "
                             f"apart, with an r95 at most 0.8 times the line's, on {sum(clear)} of {len(clear)} arms",
                             100)]
    lines += _first_pass_note(rows)
    free = _free_start_block(rows)
    return "\n".join(lines + (["", *free] if free else []))


def _first_pass_note(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Where a motion's trials come back closer than their first pass through the contact radius
    (`sfcore.rollouts.closest_approach`; the ball is struck on entering it): the motions whose
    first pass's r95 is beyond the table's interval, with both r95s, and how many others have a
    few such trials; one line if every trial of every motion passes once.
    """
    apart, minor, measured = [], 0, 0
    for row in rows:
        for name, m in (row.get("motions") or {}).items():
            if m.get("first_pass_apart_trials") is None:
                continue
            measured += 1
            if m["first_pass_r95_mm"] > m["r95_ci95_mm"][1]:
                apart.append(f"{row['arm']} {LABELS.get(name, name)} ({m['first_pass_apart_trials']} trials) "
                             f"{_mm(m['first_pass_r95_mm'])} against {_mm(m['r95_mm'])}")
            elif m["first_pass_apart_trials"]:
                minor += 1
    if not measured:
        return []
    if not apart and not minor:
        return textwrap.wrap(f"first pass: in all {measured} motions each trial's first pass through the contact "
                             "radius is its closest approach (none comes back closer)", 100)
    parts = ["; ".join(apart) + " mm by r95, the first pass against the whole motion"] if apart else []
    if minor:
        parts.append(f"on {minor} {'other ' if apart else ''}motion{'s' if minor != 1 else ''} a few trials come "
                     "back closer, the r95 within its interval")
    return textwrap.wrap("first pass (each trial's miss over its first pass through the contact radius, where the "
                         "ball is struck): " + "; and ".join(parts), 100)


def _free_start_block(rows: Sequence[dict[str, Any]]) -> list[str]:
    """With the start free too (`FREE`), one line per arm: its hit time, r95 (95 % CI), the ratio
    to the best motion from the task's start and to the line, its batting average at r50 and its
    predicted one; empty when no row has it.
    """
    lines = [f"{'start free':14}{'t_h':>6}{'r95 (95 % CI)':>18}{'free/best':>17}{'free/line':>17}"
             f"{'at r50':>20}{'closest':>8}"]
    for row in rows:
        m = row.get("motions") or {}
        free, best, line = m.get(FREE), m.get("best_motion"), m.get("best_line")
        if free is None or "r95_mm" not in free or best is None or line is None or "r95_mm" not in best:
            continue
        rates = row.get("at_r50") or {}
        predicted = (rates.get("predicted") or {}).get(FREE)
        lines.append(f"{row['arm']:14}{_time(free):>6}"
                     f"{_r95(free) + _past(free):>18}{_ratio_text(_ratio(free, best)):>17}"
                     f"{_ratio_text(_ratio(free, line)):>17}"
                     f"{_rate(rates.get(FREE)):>20}"
                     + ("-".rjust(8) if predicted is None else f"{100 * predicted:8.1f}"))
    if len(lines) == 1:
        return []
    return lines + textwrap.wrap(
        "start free: the best motion with its start posture chosen too, within the joint limits, its end point "
        "running at least the task's start-to-ball distance into the ball (the wind-up swing one of its starts); "
        "free/best, free/line: its r95 over the best motion's from the task's start and over the line's", 100)
