"""What a run measured, as ``results.json`` holds it: `RESULTS_SCHEMA`, and
`RunResults`, which reads, writes and prints itself.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..display import cloud_table
from ..exceptions import SfcoreError

RESULTS_SCHEMA: dict[str, str] = {
    "name": "experiment name",
    "config_sha256": "hash of the resolved config (config.json)",
    "sfcore_version": "version that produced the results",
    "elapsed_s": "wall time of the run [s]",
    "robot": "arm name, joints n and outputs m",
    "target": "ball centre [m]",
    "hit_radius_mm": "(D_t + D_b) / 2 [mm]",
    "noise": "variance_N2m2 (per joint [N^2 m^2]; the floor of signal-dependent noise), period_s, seed, kind "
             "('constant' or 'signal_dependent') and torque_fraction (c) of the torque noise",
    "trials": "Monte Carlo trials per motion",
    "controller": "the feedback that executed every motion: its kind and options ([controller]; default feedforward)",
    "motions.NAME.kind": "the planner ('potential_field', 'straight_line', 'aligned', 'optimised', 'windup', "
                         "'retimed_line')",
    "motions.NAME.status": "planner status ('ok', 'not_reached', 'not_stopped', 'joint_limit', ...; 'error' when "
                           "the planner raised)",
    "motions.NAME.error": "only for status 'error': the planner's error and message; the motion has no other key",
    "motions.NAME.hit_time_s": "nominal hit time (planner's, or a line's closest approach within the radius) [s]; "
                               "null when the nominal motion does not hit",
    "motions.NAME.stop_time_s": "duration of the nominal motion [s]",
    "motions.NAME.nominal_miss_mm": "closest approach of the nominal path to the ball [mm]",
    "motions.NAME.mean_tangent_angle_deg": "mean angle between u_N1 and the tangent before the hit [deg]",
    "motions.NAME.max_tangent_angle_deg": "largest such angle [deg]",
    "motions.NAME.hits / trials": "trials that hit / trials run",
    "motions.NAME.batting_average": "hits / trials",
    "motions.NAME.batting_average_ci95": "95 % Wilson score interval",
    "motions.NAME.predicted_batting_average": "the linear prediction's hit probability under the same noise and "
                                              "controller (sfcore.prediction); null where it has none",
    "motions.NAME.saturated_fraction": "share of control periods whose command was clipped; null unless "
                                       "controller.saturate",
    "motions.NAME.batting_average_at": "for each N of outputs.batting_average_at: hits, trials, batting_average "
                                       "and ci95 of the first N trials",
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
    "motions.NAME.error_clouds": "at outputs.cloud_times: times_s, std_major_mm, std_minor_mm, angle_to_u1_deg "
                                 "(section III-B)",
    "motions.NAME.peak_torque_Nm": "largest nominal joint torque [N m]",
    "reference": "published numbers to compare with (from the config's [reference])",
}

_REQUIRED = ("name", "robot", "trials", "noise", "motions", "hit_radius_mm")
_BASELINE_LABELS = {"k_s_zero": "  k_s = 0", "time_matched": "  line, same t_h",
                    "own_start": "  line, same t_h and start"}


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _degrees(value: float | None) -> str:
    return "-" if value is None or value != value else f"{value:.1f}"


def _percent(rate: float, low: float, high: float) -> str:
    return f"{100 * rate:.1f} % ({100 * low:.1f}-{100 * high:.1f})"


class RunResults(dict):  # type: ignore[type-arg]
    """The content of a run's ``results.json`` (a dict; keys in `RESULTS_SCHEMA`), which
    prints itself as a table (`format`).
    """

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-ready copy."""
        return json.loads(json.dumps(self))

    def to_json(self) -> str:
        """``results.json``'s text."""
        return json.dumps(self, indent=2)

    @classmethod
    def load(cls, result_dir: str | Path) -> RunResults:
        """Read a run's ``results.json``.

        Raises:
            SfcoreError: The folder does not exist or holds no finished run.
        """
        folder = Path(result_dir)
        if not folder.is_dir():
            raise SfcoreError(f"{result_dir} does not exist" if not folder.exists()
                              else f"{result_dir} is not a folder")
        path = folder / "results.json"
        if not path.is_file():
            raise SfcoreError(f"{result_dir} holds no results.json: not a finished sfcore run")
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SfcoreError(f"{path} is corrupt ({exc}); rerun the experiment") from None
        missing = [key for key in _REQUIRED if not isinstance(data, dict) or key not in data]
        if missing:
            raise SfcoreError(f"{path} is incomplete (no {', '.join(missing)}); rerun the experiment")
        return cls(data)

    def format(self) -> str:
        """A plain-text summary table, with reference numbers if any.

        Baselines follow the motion they are matched to, indented, with the difference of batting
        averages (planned minus baseline, paired over the same trials) and its 95 % interval;
        then the batting averages of the first trials and the error clouds, where the config
        asked for them.
        """
        reference = (self.get("reference") or {}).get("batting_average") or {}
        lines = [f"{self['name']}: {self['robot']['name']} (n = {self['robot']['n']}), "
                 f"{self['trials']} trials, noise variance {self['noise']['variance_N2m2']} N^2m^2 "
                 f"every {1e3 * self['noise']['period_s']:g} ms, hit within {self['hit_radius_mm']:g} mm",
                 "",
                 f"{'motion':24}{'status':>12}{'hit t [s]':>10}{'stop [s]':>9}{'angle [deg]':>12}{'cloud mean':>11}"
                 f"{'at hit':>7}"
                 f"{'normal std [mm]':>16}{'batting average (95 % CI)':>30}{'planned minus':>22}{'paper':>7}"]
        failed = []
        for name, m in self["motions"].items():
            ref = reference.get(name)
            paper = f"{100 * ref:.0f} %" if ref is not None else ""
            label = _BASELINE_LABELS.get(m.get("baseline", ""), name) if "baseline" in m else name
            if "error" in m:  # its planner raised: the row says so, the message follows the table
                lines.append(f"{label:24}{m['status']:>12}   (not planned: see below)")
                failed.append(f"{name}: {m['error']}")
                continue
            if "difference_from_matched" in m:
                d, (dlo, dhi) = m["difference_from_matched"], m["difference_ci95"]
                versus = f"{100 * d:+.1f} ({100 * dlo:+.1f}, {100 * dhi:+.1f})"
            else:
                versus = ""
            normal = "/".join(f"{s:.1f}" for s in m.get("normal_std_mm", [])) or "-"
            lines.append(
                f"{label:24}{m['status']:>12}{_seconds(m['hit_time_s']):>10}{m['stop_time_s']:9.3f}"
                f"{m['mean_tangent_angle_deg']:12.1f}{_degrees(m.get('cloud_mean_angle_to_tangent_deg')):>11}"
                f"{_degrees(m.get('cloud_angle_to_tangent_deg')):>7}{normal:>16}"
                f"{_percent(m['batting_average'], *m['batting_average_ci95']):>30}{versus:>22}{paper:>7}"
            )
        if failed:
            lines += ["", "motions whose planner failed:", *(f"  {line}" for line in failed)]
        source = (self.get("reference") or {}).get("source")
        if source:
            lines.append(f"\npaper: {source}")
        if any("baseline" in m for m in self["motions"].values()):
            lines.append("k_s = 0: the same planner without the singular-direction force; line, same t_h: the "
                         "straight line through the ball retimed to pass it at the planned hit time (same start, "
                         "ball and noise)")
        lines += self._first_trials()
        for name, m in self["motions"].items():
            clouds = m.get("error_clouds")
            if clouds:
                lines += ["", f"{name}: Monte Carlo error clouds against u_N1",
                          cloud_table(clouds["times_s"], clouds["std_major_mm"], clouds["std_minor_mm"],
                                      clouds["angle_to_u1_deg"])]
        # rows whose last columns are empty end without blanks
        return "\n".join(line.rstrip() for line in "\n".join(lines).splitlines())

    def _first_trials(self) -> list[str]:
        lines: list[str] = []
        for name, m in self["motions"].items():
            for count, r in (m.get("batting_average_at") or {}).items():
                if not lines:
                    lines = ["", "Batting average of the first trials (95 % Wilson interval):"]
                lines.append(f"  {name:24} first {count:>5}: {r['hits']}/{r['trials']} = "
                             f"{_percent(r['batting_average'], *r['ci95'])}")
        return lines
