"""The arm suite: one hitting task per arm, judged against the time-matched straight line.

Each task starts at the arm's home posture and aims at a ball 0.1-0.2 m from its home end point
(the first of a few offsets that is in reach), to be passed at ``hit_time``. The noise variance
is scaled per arm so that the time-matched straight line (`sfcore.planning.retimed_line`)
hits about 40 % of the time (bisection on the linear prediction, then on a Monte Carlo of other
trials than the run's), so that every arm is judged where there is room to win and to lose.
Each task runs the paper's planner (Table I gains), the aligned, the optimised and the wind-up
hit, each beside its fair baselines, as one ordinary experiment config (`sfcore.runs.run_experiment`); a finished
task with the same config is not run again, so an interrupted suite resumes.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import SfcoreError
from ..model import Arm
from ..prediction import predicted_hit_probability, propagate_covariance
from ..robots import example_urdf_path
from ..simulation import monte_carlo
from .arms import planar_axes, reachable_offset
from .config import ExperimentConfig, from_dict, load_config
from .folders import check_output_folder
from .paper import SECTION_V
from .planners import StraightLineMotion
from .progress import stage
from .run import run_experiment
from .scenario import Scenario

#: The reference arm's hit time: the Table I plan's of section V [s].
PAPER_HIT_TIME = 0.149


def _paper_task() -> tuple[list[float], list[float], list[float], float]:
    """Section V's start and ball [m], its line's end [m] and duration [s], from its config."""
    cfg = load_config(SECTION_V)
    line = cfg.motion("straight_line", StraightLineMotion)
    return list(cfg.task.start or ()), list(cfg.task.target or ()), list(line.end or ()), line.duration

#: The suite's arms: (name, output axes).
SUITE_ARMS: tuple[tuple[str, str], ...] = (
    ("sr402dd", "xy"), ("ur3", "xyz"), ("ur5", "xyz"), ("ur10", "xyz"), ("panda", "xyz"),
    ("kinova", "xyz"), ("xarm7", "xyz"), ("z1", "xyz"), ("talos_left_arm", "xyz"), ("so101", "xyz"),
)


def suite_arms(names: Sequence[str] | None = None) -> list[tuple[str, str]]:
    """The (name, axes) pairs of ``names``: the suite's own arms with their axes, any other arm
    loadable by name (`sfcore.robots`) with the axes it moves in (`planar_axes`); None: `SUITE_ARMS`.

    Raises:
        UnknownRobotError: A name that is no loadable arm (before any work), with the names.
    """
    if not names:
        return list(SUITE_ARMS)
    known = dict(SUITE_ARMS)
    for name in names:
        if name not in known:
            example_urdf_path(name)  # refuses an unknown name, listing the known ones
    return [(name, known[name] if name in known else planar_axes(name)) for name in dict.fromkeys(names)]


@dataclass(frozen=True)
class SuiteTask:
    """One arm's task: ball offset from the home end point [m], noise variance [N^2 m^2]."""

    arm: str
    axes: str
    offset: tuple[float, ...]
    variance: float
    hit_time: float
    controller: tuple[tuple[str, Any], ...] = ()  # the [controller] table's (key, value) pairs
    noise: tuple[tuple[str, Any], ...] = ()  # [noise] keys besides the variance (kind, torque_fraction)
    calibrated_on: str = "line"  # what hits `goal` of the time: the time-matched line, or Table I's plan

    def config(self, trials: int, figures: bool = False) -> ExperimentConfig:
        """The experiment config of the task; ``figures``: write the run's figures, the error along
        the paths of the line, the optimised hit and the wind-up swing among them.
        """
        start, ball, end, duration = _paper_task()
        task = {"start": start, "target": ball} if self.arm == "sr402dd" else {"target_offset": list(self.offset)}
        return from_dict({
            "name": f"suite_{self.arm}",
            "robot": {"example": self.arm, "axes": self.axes},
            "task": task,
            "motions": {"planned": {"kind": "potential_field"},
                        "aligned": {"kind": "aligned", "hit_time": self.hit_time, "baselines": ["time_matched"]},
                        "optimised": {"kind": "optimised", "hit_time": self.hit_time, "baselines": ["time_matched"]},
                        "windup": {"kind": "windup", "hit_time": self.hit_time,
                                   "baselines": ["time_matched", "own_start"]},
                        **({"straight_line": {"kind": "straight_line", "end": end, "duration": duration}}
                           if self.arm == "sr402dd" else {})},  # the paper's line sets the stretch 1.125
            "noise": {"variance": self.variance, "seed": 0, **dict(self.noise)},
            "simulation": {"trials": trials},
            "outputs": {"figures": figures, "path_figure": ["optimised_time_matched", "optimised", "windup"]},
            **({"controller": dict(self.controller)} if self.controller else {}),
        })


#: Trials of each Monte Carlo step of the calibration.
CALIBRATION_TRIALS = 400


def calibrate(name: str, axes: str, hit_time: float = 0.3, goal: float = 0.4, radius: float = 0.008,
              sampled: bool = True, controller: Mapping[str, Any] | None = None,
              noise: Mapping[str, Any] | None = None) -> SuiteTask:
    """The task of arm ``name``, its noise variance set so that the time-matched line hits
    ``goal`` of the time: first predicted (linear prediction, bisection over 1e-6..1e6 N^2 m^2),
    then, with ``sampled``, measured (bisection within a factor of 30 of the prediction on
    `CALIBRATION_TRIALS` Monte Carlo trials of seed 1, common random numbers throughout: the
    linear prediction misjudges some arms' lines by 25 points). Where the line cannot be planned (a
    redundant arm whose joints run away along it), Table I's plan is calibrated instead and the
    task says so (``calibrated_on``). Under a ``controller`` (a
    ``[controller]`` table) the line is predicted and sampled under it, as the run executes it.
    Under signal-dependent ``noise`` (``{"kind": "signal_dependent", "torque_fraction": c}``) the
    actuator's ``c`` is kept and the floor variance is what is calibrated (if ``c`` alone makes
    the line miss more than ``1 - goal``, the floor ends at the bottom of the range).
    """
    table = tuple(sorted((controller or {}).items()))
    noise_table = tuple(sorted((noise or {}).items()))
    if name == "sr402dd":
        start, ball, _, _ = _paper_task()
        hit_time, offset = PAPER_HIT_TIME, np.array(ball) - np.array(start)
    else:
        offset = reachable_offset(Arm.from_example(name, axes=axes))
    # the task's own scenario (any variance: only the line is needed), so that the line calibrated
    # is the run's time-matched baseline, from the same start, ball and stretch
    scenario = Scenario(SuiteTask(name, axes, tuple(float(x) for x in offset), 1.0, hit_time, table,
                                  noise_table).config(1), check=False)
    arm, target = scenario.arm, scenario.target
    try:
        line, calibrated_on = scenario.time_matched_line(hit_time), "line"
    except SfcoreError:  # the line cannot be followed (a redundant arm running away): Table I's plan sets the noise
        line, calibrated_on = scenario.plan("planned"), "Table I"
    control = scenario.controller
    low, high = -6.0, 6.0  # log10 of the variance
    for _ in range(30):
        middle = 0.5 * (low + high)
        prediction = propagate_covariance(arm, line, 10.0**middle, controller=control,
                                          noise=scenario.noise_model(10.0**middle))
        rate = predicted_hit_probability(line, prediction, target, radius)
        low, high = (middle, high) if rate > goal else (low, middle)
    if sampled:  # the run's seed is 0: the calibration's own trials are others
        low, high = 0.5 * (low + high) - 1.5, 0.5 * (low + high) + 1.5
        for _ in range(12):
            middle = 0.5 * (low + high)
            rate = monte_carlo(arm, line, 10.0**middle, CALIBRATION_TRIALS, seed=1, progress=False,
                               controller=control, noise=scenario.noise_model(10.0**middle, seed=1)).hit_rate(
                target, radius).rate
            low, high = (middle, high) if rate > goal else (low, middle)
    variance = float(f"{10.0 ** (0.5 * (low + high)):.3g}")
    return SuiteTask(name, axes, tuple(float(x) for x in offset), variance, hit_time, table, noise_table,
                     calibrated_on)


@dataclass(frozen=True)
class SuiteResult:
    """One row per arm: its name, ``n``, the calibrated variance and the run's motions (as in
    ``results.json``), or the error that stopped it.
    """

    rows: tuple[dict[str, Any], ...]
    folder: Path

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: the folder and the rows."""
        return {"folder": str(self.folder), "rows": list(self.rows)}

    def format(self) -> str:
        """The suite's table (see `format_suite`)."""
        return format_suite(self.rows) + f"\n\nresults in {self.folder}/ (one folder per arm; rerun to resume)"


def run_suite(out_dir: str | Path, trials: int = 1000, arms: Sequence[tuple[str, str]] = SUITE_ARMS,
              progress: bool | None = None, figures: bool = False,
              controller: Mapping[str, Any] | None = None, noise: Mapping[str, Any] | None = None) -> SuiteResult:
    """Calibrate and run every task (skipping those already finished with the same config);
    one row per arm (see `format_suite`); ``figures``: each arm's folder gets its figures;
    ``controller``: a ``[controller]`` table (e.g. ``{"kind": "computed_torque", "frequency_hz":
    2.0}``) that executes every motion, the calibration's line included; ``noise``: ``[noise]``
    keys besides the variance (``kind``, ``torque_fraction``; see `calibrate`).
    """
    out = Path(out_dir)
    check_output_folder(out)  # an unusable folder fails once, before any arm is calibrated
    rows: list[dict[str, Any]] = []
    for name, axes in arms:
        try:
            with stage(f"suite: calibrating {name}'s noise", enabled=progress is not False):
                task = calibrate(name, axes, controller=controller, noise=noise)
            cfg = task.config(trials, figures)
            folder = out / name
            done = folder / "results.json"
            results = json.loads(done.read_text()) if done.is_file() else None
            if results is None or results.get("config_sha256") != cfg.digest():
                results = run_experiment(cfg, folder, progress=progress,
                                         replace=True).to_dict()  # the suite's own folder
        except SfcoreError as exc:  # the table says which arm failed and why; the others run
            rows.append({"arm": name, "error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append({"arm": name, "n": results["robot"]["n"], "variance": task.variance,
                     "calibrated_on": task.calibrated_on, "motions": results["motions"]})
    return SuiteResult(tuple(rows), out)


#: The suite's motions and baselines, by their names in results.json, with the table's titles.
_RATES = (("planned", "Table I"), ("planned_k_s_zero", "k_s = 0"), ("aligned", "aligned"),
          ("optimised", "optimised"), ("windup", "windup"), ("optimised_time_matched", "line"),
          ("windup_own_start", "line, windup start"))
_DIFFERENCES = (("aligned_time_matched", "aligned - line"), ("optimised_time_matched", "optimised - line"),
                ("windup_time_matched", "windup - line"), ("windup_own_start", "windup - its line"))
_ANGLES = (("planned", "Table I"), ("aligned", "aligned"), ("optimised", "optimised"), ("windup", "windup"),
           ("optimised_time_matched", "line"))


def format_suite(rows: Sequence[dict[str, Any]]) -> str:
    """Three tables, one row per arm: the batting averages (each with its 95 % interval) of
    Table I's plan, its k_s = 0, the aligned, optimised and wind-up hits and the time-matched
    lines (from the task's start, and from the wind-up's); the paired differences from the line
    (with their intervals); and the angles of the Monte Carlo cloud's principal axis to the
    tangent, at the hit and their mean before it. "line" is the line from the task's start.
    """
    def rate(m: dict[str, Any] | None) -> str:
        if m is None:
            return "-"
        if "error" in m:
            return "error"
        lo, hi = m["batting_average_ci95"]
        flag = "" if m["status"] == "ok" else f" [{m['status']}]"
        return f"{100 * m['batting_average']:.1f} ({100 * lo:.1f}-{100 * hi:.1f}){flag}"

    def versus(baseline: dict[str, Any] | None) -> str:
        if baseline is None or "difference_from_matched" not in baseline:
            return "-"
        d, (lo, hi) = baseline["difference_from_matched"], baseline["difference_ci95"]
        return f"{100 * d:+.1f} ({100 * lo:+.1f}, {100 * hi:+.1f})"

    def angles(entry: dict[str, Any] | None) -> str:
        if entry is None or "error" in entry:
            return "-"
        return f"{entry['cloud_angle_to_tangent_deg']:.1f} / {entry['cloud_mean_angle_to_tangent_deg']:.1f}"

    def table(title: str, columns: Sequence[tuple[str, str]], cell: Any, width: int) -> list[str]:
        # every column as wide as its widest cell plus two, so that a status flag never runs into
        # the next column
        cells = {row["arm"]: [cell(row["motions"].get(name)) for name, _ in columns] for row in rows
                 if "error" not in row}
        widths = [max([width, len(c) + 2] + [len(v[i]) + 2 for v in cells.values()])
                  for i, (_, c) in enumerate(columns)]
        out = [title, f"{'arm':15}{'n':>2}{'var':>9}{'t_h':>7}"
               + "".join(f"{c:>{w}}" for (_, c), w in zip(columns, widths))]
        for row in rows:
            if "error" in row:
                out.append(f"{row['arm']:15}  {row['error'][:150]}")
                continue
            m = row["motions"]
            hit = next((m[k].get("hit_time_s") for k in ("windup", "aligned") if k in m and "error" not in m[k]), None)
            out.append(f"{row['arm']:15}{row['n']:2d}{row['variance']:9.3g}{'-' if hit is None else f'{hit:.3f}':>7}"
                       + "".join(f"{v:>{w}}" for v, w in zip(cells[row["arm"]], widths)))
        return out

    lines = table("batting average [%] (95 % interval)", _RATES, rate, 24)
    lines += [""] + table("minus the line, same trials [points] (95 % interval)", _DIFFERENCES, versus, 24)
    lines += [""] + table("cloud's principal axis to the tangent [deg]: at the hit / mean before it", _ANGLES,
                          angles, 15)
    failed = [f"  {row['arm']} {name}: {m['error'][:200]}" for row in rows if "error" not in row
              for name, m in row["motions"].items() if "error" in m]
    if failed:
        lines += ["", "motions whose planner failed (the arm's others ran):", *failed]
    other = [f"  {row['arm']}: {row['calibrated_on']}" for row in rows
             if row.get("calibrated_on", "line") != "line"]
    if other:
        lines += ["", "noise calibrated on another motion than the time-matched line (which cannot be planned):",
                  *other]
    return "\n".join(lines)
