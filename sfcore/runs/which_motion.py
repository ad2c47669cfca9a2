"""Which motion to run (issue 35): on each suite arm at noise it can have (the actuator model:
1 % of each joint's effort limit plus 5 % of the command, saturation on, docs/noise.md), the
best-timed line against the aligned hit at its own best hit time and the straight line retimed
to that time, judged by r95 with its interval (the batting average at 8 mm saturates at such
noise). Each arm is one ordinary experiment config (`run_experiment`), finished arms are kept.

What it answers: with the hit time free, does the error's direction add anything to speed? The
ratio of the aligned hit's r95 to the best-timed line's says it arm by arm; where its interval
reaches 1, the direction adds nothing that the trials can see.
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..exceptions import SfcoreError
from ..model import Arm
from .arms import reachable_offset
from .config import ExperimentConfig, from_dict
from .folders import check_output_folder
from .progress import stage
from .run import run_experiment
from .suite import SUITE_ARMS, _paper_task

#: The hit times searched [s]: from faster than any suite arm's limits allow to slower than its
#: slowest (the Kinova's and TALOS's velocity limits do not let them hit within 1 s).
WINDOW = (0.05, 2.0)


def which_motion_config(arm: str, axes: str, trials: int,
                        controller: Mapping[str, Any] | None = None) -> ExperimentConfig:
    """The experiment of one arm: its suite task, the actuator noise, the best-timed line and the
    aligned hit at its own best time (with the line retimed to that time); ``controller``: a
    ``[controller]`` table that executes both (default feed-forward).
    """
    if arm == "sr402dd":
        start, ball, _, _ = _paper_task()
        task: dict[str, Any] = {"start": start, "target": ball}
    else:
        task = {"target_offset": [float(x) for x in reachable_offset(Arm.from_example(arm, axes=axes))]}
    return from_dict({
        "name": f"which_motion_{arm}",
        "robot": {"example": arm, "axes": axes},
        "task": task,
        "motions": {"best_line": {"kind": "best_timed_line", "hit_window": list(WINDOW)},
                    "aligned": {"kind": "aligned", "hit_window": list(WINDOW), "baselines": ["time_matched"]}},
        "noise": {"kind": "actuator", "seed": 0},
        "simulation": {"trials": trials},
        "outputs": {"figures": False, "html": False},
        **({"controller": dict(controller)} if controller else {}),
    })


@dataclass(frozen=True)
class WhichMotion:
    """One row per arm: its motions as ``results.json`` holds them, or the error that stopped it."""

    rows: tuple[dict[str, Any], ...]
    folder: Path

    def format(self) -> str:
        """The table (`format_which_motion`) and where the results are."""
        return format_which_motion(self.rows) + f"\n\nresults in {self.folder}/ (one folder per arm; rerun to resume)"


def run_which_motion(out_dir: str | Path, trials: int = 2000, arms: Sequence[tuple[str, str]] = SUITE_ARMS,
                     progress: bool | None = None, controller: Mapping[str, Any] | None = None) -> WhichMotion:
    """Run every arm's experiment (skipping those finished with the same config); one row each;
    ``controller`` executes every motion (e.g. ``{"kind": "computed_torque", "frequency_hz": 5.0}``).
    """
    out = Path(out_dir)
    check_output_folder(out)
    rows: list[dict[str, Any]] = []
    for name, axes in arms:
        try:
            with stage(f"which motion: {name}", enabled=progress is not False):
                cfg = which_motion_config(name, axes, trials, controller)
                folder = out / name
                done = folder / "results.json"
                results = json.loads(done.read_text()) if done.is_file() else None
                if results is None or results.get("config_sha256") != cfg.digest():
                    results = run_experiment(cfg, folder, progress=progress, replace=True)
        except SfcoreError as exc:
            rows.append({"arm": name, "error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append({"arm": name, "n": results["robot"]["n"], "motions": results["motions"]})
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


def format_which_motion(rows: Sequence[dict[str, Any]]) -> str:
    """One line per arm: the best-timed line's and the aligned hit's hit times and r95 [mm] with
    their 95 % intervals, the line at the aligned hit's time, and the ratio aligned / best line
    (its range from the intervals' ends); then what the ratio says.
    """
    lines = [f"{'arm':14}{'line t_h':>9}{'r95 [mm]':>19}{'aligned t_h':>12}{'r95 [mm]':>19}{'line@t':>9}"
             f"{'aligned/line':>17}"]
    verdicts = []
    for row in rows:
        if "error" in row:
            lines.append(f"{row['arm']:14}  {row['error'][:84]}".rstrip())
            continue
        m = row["motions"]
        best, aligned, line = m.get("best_line"), m.get("aligned"), m.get("aligned_time_matched")
        if not best or not aligned or "r95_mm" not in best or "r95_mm" not in aligned:
            lines.append(f"{row['arm']:14}  {'; '.join(v.get('error', '') for v in (best or {}, aligned or {}))[:84]}")
            continue
        ratio = aligned["r95_mm"] / best["r95_mm"]
        (a_low, a_high), (b_low, b_high) = aligned["r95_ci95_mm"], best["r95_ci95_mm"]
        low, high = a_low / b_high, a_high / b_low
        over = line is not None and max(line.get("peak_torque_over_limit") or 0.0,
                                        line.get("peak_speed_over_limit") or 0.0) > 1.0
        at_t = _r95(line).split(" ")[0] + ("!" if over else " ")
        lines.append(f"{row['arm']:14}{_time(best):>9}{_r95(best):>19}{_time(aligned):>12}"
                     f"{_r95(aligned):>19}{at_t:>9}{ratio:6.2f} ({low:.2f}-{high:.2f})")
        if "over_limits" in (best["status"], aligned["status"]):
            verdicts.append("no motion within the limits in the window")
        else:
            verdicts.append("direction adds" if high < 1.0 else "speed wins" if low > 1.0 else "no difference seen")
        if verdicts[-1].startswith("no motion"):  # the arm's name marked, within the 100 columns
            lines[-1] = (f"{row['arm'] + '*':14}" + lines[-1][14:]) if len(row["arm"]) < 14 else lines[-1] + "*"
    counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
    lines += ["", "line: the best-timed line; aligned: the aligned hit at its own best hit time; line@t: the line",
              "retimed to the aligned hit's time (! over the URDF's limits); aligned/line: the aligned hit's r95",
              "over the best-timed line's (range: from the intervals' ends); times in s, r95 [mm] (95 % interval);",
              "*: no hit time in the window keeps that arm's motions within the URDF's limits",
              *textwrap.wrap("verdicts: " + ", ".join(f"{v} on {c} arm{'s' if c != 1 else ''}"
                                                      for v, c in counts.items()), 100)]
    return "\n".join(lines)
