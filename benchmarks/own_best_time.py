"""An existing planner at its own best hit time beside a finished which-motion study (issue 35:
the best motion against every existing planner at its own best time). On each arm of the study,
the planner (``--planner``: the wind-up swing, `kind = "windup"` at its mean speed, the
optimised hit, `kind = "optimised"`, its arrival direction and speed chosen by its own trials, or
the paper's potential field, `kind = "potential_field"` with Table I's gains retimed,
`sfcore.planning.field_timing`; each with the study's `hit_window`) is planned on the arm's
which-motion task and run at the same noise, controller and trial count; the table gives its
r95 beside the best motion's and the best-timed line's from the study's folder, the ratio with its
range, and the batting averages at the study's r50 (where its best-timed line hits 50 %).

    python benchmarks/own_best_time.py --study results/which_motion --out results/windup_ff
    python benchmarks/own_best_time.py --planner optimised --study DIR --out DIR2 \\
        --set controller.kind=computed_torque --set controller.frequency_hz=5
    python benchmarks/own_best_time.py --planner potential_field --switch-radius 1e-5 --study DIR --out DIR3 ...

The study's controller must be given again with ``--set`` (its folders hold it; the script
checks that they agree). For the studies with the hit time free (not ``--speed``). The swing
chooses its own start (a wind-up posture), the other motions start at the task's. Finished arms
in ``--out`` are kept (rerun to resume).
"""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from sfcore.batting import wilson_interval
from sfcore.exceptions import SfcoreError
from sfcore.runs import run_experiment
from sfcore.runs.config import from_dict
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import WINDOW, which_motion_table


def _controller(pairs: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for pair in pairs:
        key, value = pair.split("=", 1)
        name = key.removeprefix("controller.")
        try:
            out[name] = float(value)
        except ValueError:  # a kind, not a number
            out[name] = value
    return out


def _rate(miss: np.ndarray, radius: float) -> str:
    hits = int(np.sum(miss < radius))
    low, high = wilson_interval(hits, miss.size)
    return f"{100 * hits / miss.size:5.1f} ({100 * low:.1f}-{100 * high:.1f})"


def _interval(value: float, low: float, high: float, ratio: bool = False) -> str:
    def text(x: float) -> str:
        return (f"{x:.2f}" if x < 10 else f"{x:.1f}") if ratio else f"{x:.3g}"

    return f"{text(value)} ({text(low)}-{text(high)})"


def _over(a: dict[str, Any], b: dict[str, Any]) -> str:
    """``a``'s r95 over ``b``'s, with its range from the intervals' ends."""
    (a_low, a_high), (b_low, b_high) = a["r95_ci95_mm"], b["r95_ci95_mm"]
    return _interval(a["r95_mm"] / b["r95_mm"], a_low / b_high, a_high / b_low, ratio=True)


def _first_pass(m: dict[str, Any]) -> str:
    """A motion's r95 over each trial's first pass through the contact radius, with its interval
    (results.json since version 4), or "-"."""
    if "first_pass_r95_mm" not in m:
        return "-"
    return _interval(m["first_pass_r95_mm"], *m["first_pass_r95_ci95_mm"])


def _first_pass_over(a: dict[str, Any], b: dict[str, Any]) -> str:
    """`_over` by the first passes' r95, or "-" where a study lacks them."""
    if "first_pass_r95_mm" not in a or "first_pass_r95_mm" not in b:
        return "-"
    return _over({"r95_mm": a["first_pass_r95_mm"], "r95_ci95_mm": a["first_pass_r95_ci95_mm"]},
                 {"r95_mm": b["first_pass_r95_mm"], "r95_ci95_mm": b["first_pass_r95_ci95_mm"]})


def _first_entry(scenario: Scenario, t: np.ndarray, p: np.ndarray) -> float | None:
    """When the noise-free end point ``p (T, m)`` first comes within the contact radius (the ball's
    and the bat's) [s], or None: a motion that enters long before its hit (``t_h``) moves inside
    the ball first, and its r95 (closest approaches over the whole motion) counts the best of
    several passes.
    """
    inside = np.linalg.norm(p - scenario.target, axis=1) < scenario.hit_radius
    return float(t[int(np.argmax(inside))]) if inside.any() else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", required=True, help="a which-motion study's folder (one folder per arm)")
    parser.add_argument("--out", required=True, help="where the swings' runs go (one folder per arm)")
    parser.add_argument("--set", action="append", default=[], metavar="controller.KEY=VALUE")
    parser.add_argument("--arms", nargs="*", default=[name for name, _ in SUITE_ARMS])
    parser.add_argument("--planner", choices=["windup", "optimised", "potential_field"], default="windup")
    parser.add_argument("--switch-radius", type=float, default=None,
                        help="the potential field's switch_radius [m], where it counts its hit (default the ball's)")
    args = parser.parse_args()
    if args.switch_radius is not None and args.planner != "potential_field":
        parser.error("--switch-radius is the potential field's option")
    kind = args.planner
    axes, controller = dict(SUITE_ARMS), _controller(args.set)
    rows, missing = [], []
    entered: dict[str, float | None] = {}
    first_pass: dict[str, np.ndarray | None] = {}
    for arm in args.arms:
        study = Path(args.study) / arm
        if not (study / "results.json").exists():
            print(f"{arm}: no finished study folder in {args.study}; skipped", flush=True)
            continue
        theirs = json.loads((study / "results.json").read_text())
        if theirs["controller"]["kind"] != controller.get("kind", "feedforward"):
            raise SystemExit(f"{study}: its controller is {theirs['controller']['kind']!r}; give it with --set")
        table = which_motion_table(arm, axes[arm], int(theirs["trials"]), controller or None)
        table["name"] = f"{kind}_own_time_{arm}"
        table["motions"] = {kind: {"kind": kind, "hit_window": list(WINDOW), "baselines": []}}
        if args.switch_radius is not None:
            table["motions"][kind]["switch_radius"] = args.switch_radius
        folder = Path(args.out) / arm
        if (folder / "results.json").exists():
            ours = json.loads((folder / "results.json").read_text())
        else:
            try:
                ours = run_experiment(from_dict(table), folder, replace=True).to_dict()
            except SfcoreError as exc:  # the planner has no motion on this arm (the field meets a joint limit)
                print(f"{arm}: no {kind} motion: {exc}", flush=True)
                missing.append(arm)
                continue
        with np.load(study / "arrays.npz") as arrays:
            line_miss, best_miss = arrays["best_line.miss_distance"], arrays["best_motion.miss_distance"]
        with np.load(folder / "arrays.npz") as arrays:
            swing_miss = arrays[f"{kind}.miss_distance"]
            first_pass[arm] = arrays[f"{kind}.first_pass_miss"] if f"{kind}.first_pass_miss" in arrays else None
            entered[arm] = _first_entry(Scenario(from_dict(table), check=False), arrays[f"{kind}.t"],
                                        arrays[f"{kind}.p"])
        rows.append((arm, ours["motions"][kind], theirs["motions"]["best_motion"], theirs["motions"]["best_line"],
                     float(np.median(line_miss)), swing_miss, best_miss, theirs["motions"].get("best_free")))
    label = {"potential_field": "field"}.get(kind, kind)  # the tables' headers
    print(f"{'arm':15}{label + ' t_h':>14}{'r95 (95 % CI)':>24}{'median':>9}{'best motion r95':>24}{'line r95':>10}")
    for arm, swing, best, line, _, _, _, _ in rows:
        # "!": past the URDF's limits at every hit time (a joint's, in practice); "*": the field did not settle
        mark = "!" if swing["status"] == "over_limits" else "*" if swing["status"] != "ok" else " "
        s_low, s_high = swing["r95_ci95_mm"]
        print(f"{arm:15}{swing['hit_time_s']:13.3f}{mark}{_interval(swing['r95_mm'], s_low, s_high):>24}"
              f"{swing['miss_median_mm']:9.3g}{_interval(best['r95_mm'], *best['r95_ci95_mm']):>24}"
              f"{line['r95_mm']:10.3g}")
    print(f"\n{'arm':15}{'best/' + label:>17}{'free/' + label:>17}{'enters at':>11}{'first pass r95':>22}"
          f"{'best/' + label:>17}")
    print(f"{'':15}{'':>17}{'':>17}{'':>11}{'(95 % CI)':>22}{'first pass':>17}")
    for arm, swing, best, _, _, _, _, free in rows:
        first = entered[arm]
        print(f"{arm:15}{_over(best, swing):>17}{'-' if free is None else _over(free, swing):>17}"
              f"{'-' if first is None else f'{first:.3f}':>11}{_first_pass(swing):>22}"
              f"{_first_pass_over(best, swing):>17}")
    print(f"\n{'arm':15}{'r50 [mm]':>9}{label + ' at r50':>20}{'best motion at r50':>22}{label + ', first pass':>20}")
    for arm, _, _, _, r50, swing_miss, best_miss, _ in rows:
        passes = first_pass[arm]
        print(f"{arm:15}{1e3 * r50:9.3g}{_rate(swing_miss, r50):>20}{_rate(best_miss, r50):>22}"
              f"{'-' if passes is None else _rate(passes, r50):>20}")
    what = {"windup": "the wind-up swing at its own best hit time in the study's window (its mean speed, its own "
                      "start)",
            "optimised": "the optimised hit (arrival direction and speed by its own trials) at its own best hit "
                         "time in the study's window",
            "potential_field": "the paper's potential field (Table I's gains, retimed by scaling them) at its own "
                               "best hit time in the study's window"}[kind]
    if missing:
        print(f"\nno {kind} motion (the reasons above): {', '.join(missing)}")
    print("\n" + textwrap.fill(
        f"{label}: {what}; r95 [mm] with its interval; median: its trials' median miss [mm] (near the r95 "
        f"where the motion's own offset from the ball's centre sets it, not the noise); best/{label}: the best "
        f"motion's r95 over its (range from the "
        f"intervals' ends); free/{label}: the same for the best motion with its start free (which-motion "
        "--free-start), if the study ran it; enters at: when its noise-free end point first comes within the "
        "contact radius [s] (long before t_h, its hit: it moves inside the ball before it, and its r95 "
        "counts the best of several passes); first pass r95: the r95 of each trial's closest approach over its "
        "first pass through the contact radius, where the ball is struck (the r95 where every trial passes "
        f"once), and the best motion's over it; {label}, first pass: its batting average at r50 by the "
        "first pass; r50: the radius where the study's best-timed line hits 50 %, "
        "batting averages there [%] (95 % interval); *: its status not ok, within the limits (the swing's field "
        "did not settle, a hit over its torque); !: no hit time keeps it within the URDF's limits (not a "
        "motion the arm can run)", 100))

if __name__ == "__main__":
    main()
