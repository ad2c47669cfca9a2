"""What a run measured, as ``results.json`` holds it: `RunResults`, a frozen record that reads,
writes and prints itself, and the schema derived from it (`RESULTS_SCHEMA`, `json_schema`).
"""

from __future__ import annotations

import dataclasses
import json
import textwrap
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..display import cloud_table
from ..exceptions import SfcoreError

#: The keys of each ``motions.NAME`` entry (a dict per motion: the planners and the summary
#: fill it), with their meanings and units.
MOTION_SCHEMA: dict[str, str] = {
    'motions.NAME.kind': "the planner ('potential_field', 'straight_line', 'aligned', 'optimised', 'windup', "
                         "'retimed_line')",
    'motions.NAME.status': "planner status ('ok', 'not_reached', 'not_stopped', 'joint_limit', ...; 'error' when the "
                           'planner raised)',
    'motions.NAME.error': "only for status 'error': the planner's error and message; the motion has no other key",
    'motions.NAME.hit_time_s': "nominal hit time (planner's, or a line's closest approach within the radius) [s]; "
                               'null when the nominal motion does not hit',
    'motions.NAME.stop_time_s': 'duration of the nominal motion [s]',
    'motions.NAME.nominal_miss_mm': 'closest approach of the nominal path to the ball [mm]',
    'motions.NAME.mean_tangent_angle_deg': 'mean angle between u_N1 and the tangent before the hit [deg]',
    'motions.NAME.max_tangent_angle_deg': 'largest such angle [deg]',
    'motions.NAME.hits / trials': 'trials that hit / trials run',
    'motions.NAME.batting_average': 'hits / trials',
    'motions.NAME.batting_average_ci95': '95 % Wilson score interval',
    'motions.NAME.predicted_batting_average': "the linear prediction's hit probability under the same noise and "
                                              'controller (sfcore.prediction); null where it has none',
    'motions.NAME.predicted_closest_approach': "the closest approach's prediction (sfcore.approach): its batting "
                                               'average at the radius, r95_mm with r95_interval_mm, draws, '
                                               'window_samples, edge_share; null where it has none',
    'motions.NAME.predicted_normal_std_mm': "the linear prediction's principal standard deviations across the path at"
                                            ' the ball [mm] (m - 1 of them); absent where it has none',
    'motions.NAME.predicted_r95_mm': 'the radius holding 95 % of that Gaussian (sfcore.gaussian_disc.gaussian_radius)'
                                     ' [mm]',
    'motions.NAME.saturated_fraction': 'share of control periods whose command was clipped; null unless '
                                       'controller.saturate',
    'motions.NAME.batting_average_at': 'for each N of outputs.batting_average_at: hits, trials, batting_average and '
                                       'ci95 of the first N trials',
    'motions.NAME.miss_median_mm / miss_p95_mm': 'median / 95th percentile closest approach [mm] (the path between '
                                                 'samples taken as straight)',
    'motions.NAME.r95_mm / r95_ci95_mm': 'radius within which 95 % of the trials pass the ball, with its 95 % order-'
                                         'statistic interval [mm] (sfcore.batting.HitRadius)',
    'motions.NAME.first_pass_r95_mm / first_pass_r95_ci95_mm': "r95 of each trial's closest approach over its first "
                                                               'pass through the hit radius (from entering it to '
                                                               'leaving it: the ball is struck on entering), with its '
                                                               'interval [mm] (sfcore.rollouts.closest_approach); '
                                                               'r95_mm where every trial passes once',
    'motions.NAME.first_pass_miss_median_mm': "median of those first passes' misses [mm]",
    'motions.NAME.first_pass_apart_trials': 'trials whose first pass misses by more than their closest approach over '
                                            'the whole motion (they circle inside the ball or come back); 0 for a '
                                            'motion that passes once',
    'motions.NAME.diverged_trials': 'trials whose integration diverged; each counts up to its divergence',
    'motions.NAME.baseline': "for a fair comparison: 'k_s_zero' or 'time_matched' (absent for the config's motions)",
    'motions.NAME.matched_to': 'the planned motion a baseline is compared with (same start, ball and noise)',
    'motions.NAME.difference_from_matched / difference_ci95': 'batting average of the matched motion minus the '
                                                              "baseline's, paired over the same trials, and its 95 % "
                                                              'CI',
    'motions.NAME.cloud_angle_to_tangent_deg': "angle of the Monte Carlo error cloud's principal axis to the path "
                                               'tangent at the hit (or the closest approach) [deg]',
    'motions.NAME.normal_std_mm': 'standard deviations of the error normal to the path there (m - 1 values) [mm]',
    'motions.NAME.cloud_mean_angle_to_tangent_deg': 'mean before the hit of the angle between the Monte Carlo error '
                                                    "cloud's principal axis and the tangent [deg]",
    'motions.NAME.error_clouds': 'at outputs.cloud_times: times_s, std_major_mm, std_minor_mm, angle_to_u1_deg '
                                 '(section III-B)',
    'motions.NAME.peak_torque_Nm': 'largest nominal joint torque [N m]',
    'motions.NAME.peak_torque_over_limit': "largest ratio of a joint's peak nominal torque to its URDF effort limit; "
                                           'null when the URDF gives none',
    'motions.NAME.predicted_mean_angle_to_tangent_deg': "mean angle before the hit between the predicted error's "
                                                        'principal axis (under the controller) and the tangent [deg]',
    'motions.NAME.start_m': 'where the nominal motion starts [m]',
    'motions.NAME.peak_speed_over_limit': "largest ratio of a joint's peak nominal speed to its URDF velocity limit; "
                                          'null when the URDF gives none',
    'motions.NAME.joint_over_limit': 'how far the nominal joints go past their URDF position limits at most '
                                     '[rad or m]; 0 within them',
}

_REQUIRED = ("name", "robot", "trials", "noise", "motions", "hit_radius_mm")
_BASELINE_LABELS = {"k_s_zero": "  k_s = 0", "time_matched": "  line, same t_h",
                    "own_start": "  line, same t_h and start"}


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _degrees(value: float | None) -> str:
    return "-" if value is None or value != value else f"{value:.1f}"


def _status(m: dict[str, Any]) -> str:
    """The planner's status, except that a plan the URDF's limits do not allow is never shown "ok"."""
    if m["status"] != "ok":
        return m["status"]
    if (m.get("peak_torque_over_limit") or 0.0) > 1.0:
        return "over_torque"
    if (m.get("peak_speed_over_limit") or 0.0) > 1.0:
        return "over_speed"
    if (m.get("joint_over_limit") or 0.0) > 0.0:
        return "over_joint"
    return "ok"


def _rounded(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"


def _normal(stds: list[float] | None) -> str:
    """The error across the path: its one standard deviation in 2-D, both axes' root-sum-square in 3-D."""
    return "-" if not stds else f"{float(np.sqrt(np.sum(np.square(stds)))):.1f}"


def _comes_back(m: dict[str, Any]) -> bool:
    """Whether a motion's first pass through the hit radius has an r95 beyond its whole motion's
    interval (results.json since version 4).
    """
    first, interval = m.get("first_pass_r95_mm"), m.get("r95_ci95_mm")
    return first is not None and interval is not None and first > interval[1]


def _percent(rate: float, low: float, high: float) -> str:
    return f"{100 * rate:.1f} % ({100 * low:.1f}-{100 * high:.1f})"


#: What changed in ``results.json``, by ``results_version`` (a file without one is version 1).
RESULTS_VERSIONS = {
    1: "sfcore 0.1-0.4",
    2: "noise.variance_N2m2 and noise.torque_fraction per joint (were as the config gave them); controller without "
       "its class's flags (looks_ahead); a registered noise kind's own keys under noise",
    3: "motions.NAME.predicted_closest_approach: the closest approach's prediction (sfcore.approach) beside the "
       "Gaussian at the hit sample's predicted_batting_average",
    4: "motions.NAME.first_pass_r95_mm, first_pass_r95_ci95_mm, first_pass_miss_median_mm and "
       "first_pass_apart_trials: the miss over each trial's first pass through the hit radius beside the closest "
       "approach over the whole motion; arrays.npz's NAME.first_pass_miss",
}
RESULTS_VERSION = max(RESULTS_VERSIONS)


def _entry(doc: str, optional: bool = False) -> Any:
    """A field of `RunResults`: its meaning and unit (``results.json``'s documentation) and
    whether older files may lack it.
    """
    return dataclasses.field(default=None, metadata={"doc": doc, "optional": True}) if optional else \
        dataclasses.field(metadata={"doc": doc, "optional": False})


@dataclasses.dataclass(frozen=True, eq=False)
class RunResults(Mapping[str, Any]):
    """What a run measured, as its ``results.json`` holds it: frozen, read like a mapping
    (``results["motions"]["planned"]["batting_average"]``), and printed as a table (`format`).

    Each field is a top-level key of ``results.json``; `RESULTS_SCHEMA` and `json_schema` are
    derived from the fields, `MOTION_SCHEMA` documents each motion's entry. `from_dict` reads
    any version (`RESULTS_VERSIONS`); keys it does not know are kept in ``extra``.
    """

    name: str = _entry("experiment name")
    robot: Mapping[str, Any] = _entry("arm name, joints n and outputs m (and its tip and axes)")
    hit_radius_mm: float = _entry("(D_t + D_b) / 2 [mm]")
    noise: Mapping[str, Any] = _entry(
        "variance_N2m2 (per joint [N^2 m^2]; the floor of signal-dependent noise), period_s, seed, kind "
        "('constant', 'signal_dependent', 'actuator' or a registered kind), torque_fraction (c) per joint and the "
        "kind's other keys (floor_share)")
    trials: int = _entry("Monte Carlo trials per motion")
    motions: Mapping[str, Mapping[str, Any]] = _entry("one entry per motion, by name (keys: MOTION_SCHEMA)")
    config_sha256: str | None = _entry("hash of the resolved config (config.json)", optional=True)
    sfcore_version: str | None = _entry("version that produced the results", optional=True)
    elapsed_s: float | None = _entry("wall time of the run [s]", optional=True)
    target: list[float] | None = _entry("ball centre [m]", optional=True)
    task_start_m: list[float] | None = _entry("the task's start point [m]", optional=True)
    controller: Mapping[str, Any] | None = _entry(
        "the feedback that executed every motion: its kind and options ([controller]; default feedforward)",
        optional=True)
    reference: Mapping[str, Any] | None = _entry("published numbers to compare with (from the config's "
                                                 "[reference])", optional=True)
    results_version: int = dataclasses.field(default=1, metadata={
        "doc": "what the file's keys mean (sfcore.runs.results.RESULTS_VERSIONS; absent: 1)", "optional": True})
    extra: Mapping[str, Any] = dataclasses.field(default_factory=dict, metadata={"doc": "", "optional": True})

    # ------------------------------------------------------------------------ a mapping
    def _present(self, key: str) -> bool:
        """A field results.json holds: set, and results_version only from version 2 on."""
        return getattr(self, key) is not None and not (key == "results_version" and self.results_version == 1)

    def _keys(self) -> list[str]:
        return [k for k in _JSON_ORDER if self._present(k)] + list(self.extra)

    def __getitem__(self, key: str) -> Any:
        if key in self.extra:
            return self.extra[key]
        if key in _JSON_ORDER and self._present(key):
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and dict(self.items()) == dict(other.items())

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------------ as data
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunResults:
        """Results from ``results.json``'s content, of any version (missing keys are None).

        Raises:
            SfcoreError: A required key (name, robot, trials, noise, motions, hit_radius_mm) missing.
        """
        missing = [key for key in _REQUIRED if key not in data]
        if missing:
            raise SfcoreError(f"results are incomplete (no {', '.join(missing)})")
        known = {k: v for k, v in data.items() if k in _FIELD_NAMES and k != "extra"}
        return cls(**known, extra={k: v for k, v in data.items() if k not in _FIELD_NAMES})

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-ready copy."""
        return json.loads(json.dumps(dict(self.items())))

    def to_json(self) -> str:
        """``results.json``'s text."""
        return json.dumps(dict(self.items()), indent=2)

    def replace(self, **changes: Any) -> RunResults:
        """A copy with some fields replaced."""
        return dataclasses.replace(self, **changes)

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
        if not isinstance(data, dict):
            raise SfcoreError(f"{path} is incomplete (no {', '.join(_REQUIRED)}); rerun the experiment")
        try:
            return cls.from_dict(data)
        except SfcoreError as exc:  # the required keys, checked in one place
            raise SfcoreError(f"{path}: {exc}; rerun the experiment") from None

    def format(self) -> str:
        """A plain-text summary in two blocks of at most 100 columns, each column explained below.

        The first block is the motions (status, times, angles, the error across the path, the peak
        torque against its limit); the second their batting averages, the prediction's beside the
        sampled one, and for a baseline the matched motion minus it (paired over the same trials)
        with its 95 % interval. Baselines follow the motion they are matched to, indented. Then
        where motions start, saturation, failed planners, reference numbers, the batting averages
        of the first trials and the error clouds, where there are any.
        """
        motions = self["motions"]
        labels = {name: (_BASELINE_LABELS.get(m.get("baseline", ""), name) if "baseline" in m else name)
                  for name, m in motions.items()}
        width = max([24, *(len(label) + 2 for label in labels.values())])
        closed_loop = (self.get("controller") or {}).get("kind", "feedforward") != "feedforward"
        lines = [*self._header(), "",
                 f"{'motion':{width}}{'status':>13}{'t_h [s]':>9}{'stop [s]':>10}{'angle':>7}{'cloud':>7}"
                 f"{'at hit':>8}{'normal':>8}{'torque':>8}"]
        failed = []
        for name, m in motions.items():
            if "error" in m:  # its planner raised: the row says so, the message follows the table
                lines.append(f"{labels[name]:{width}}{m['status']:>13}   (not planned: see below)")
                failed.append(f"{name}: {m['error']}")
                continue
            angle = m.get("predicted_mean_angle_to_tangent_deg") if closed_loop else m["mean_tangent_angle_deg"]
            over = m.get("peak_torque_over_limit")
            torque = "-" if over is None else f"{100 * over:.0f} %" + ("!" if over > 1.0 else " ")
            status = _status(m)
            lines.append(f"{labels[name]:{width}}{status:>13}{_seconds(m['hit_time_s']):>9}"
                         f"{m['stop_time_s']:10.3f}{_degrees(angle):>7}"
                         f"{_degrees(m.get('cloud_mean_angle_to_tangent_deg')):>7}"
                         f"{_degrees(m.get('cloud_angle_to_tangent_deg')):>8}{_normal(m.get('normal_std_mm')):>8}"
                         f"{torque:>9}")
        reference = (self.get("reference") or {}).get("batting_average") or {}
        lines += ["", f"{'motion':{width}}{'batting average (95 % CI)':>26}{'r95 [mm]':>10}{'predicted':>11}"
                      f"{'minus (95 % CI)':>22}{'paper' if reference else '':>7}"]
        for name, m in motions.items():
            if "error" in m:
                continue
            ref = reference.get(name)
            predicted = m.get("predicted_batting_average")
            versus = ""
            if "difference_from_matched" in m:
                d, (dlo, dhi) = m["difference_from_matched"], m["difference_ci95"]
                versus = f"{100 * d:+.1f} ({100 * dlo:+.1f}, {100 * dhi:+.1f})"
            r95 = m.get("r95_mm")
            lines.append(f"{labels[name]:{width}}{_percent(m['batting_average'], *m['batting_average_ci95']):>26}"
                         f"{'-' if r95 is None else f'{r95:.1f}':>10}"
                         f"{'-' if predicted is None else f'{100 * predicted:.1f} %':>11}{versus:>22}"
                         f"{'' if ref is None else f'{100 * ref:.0f} %':>7}")
        lines += ["", *self._legend(closed_loop, any("baseline" in m for m in motions.values()))]
        lines += self._notes(failed)
        lines += self._first_trials()
        for name, m in motions.items():
            clouds = m.get("error_clouds")
            if clouds:
                lines += ["", f"{name}: Monte Carlo error clouds against u_N1",
                          cloud_table(clouds["times_s"], clouds["std_major_mm"], clouds["std_minor_mm"],
                                      clouds["angle_to_u1_deg"])]
        # rows whose last columns are empty end without blanks
        return "\n".join(line.rstrip() for line in "\n".join(lines).splitlines())

    def _header(self) -> list[str]:
        """The run, the noise and the controller, each on a line of its own."""
        noise, robot = self["noise"], self["robot"]
        every = f"every {1e3 * noise['period_s']:g} ms"
        if noise.get("kind") == "actuator":
            fraction = _rounded(noise.get("torque_fraction") or [0.0])
            text = (f"noise: actuator, a floor of {100 * noise['floor_share']:g} % of each effort limit (variance "
                    f"{_rounded(noise['variance_N2m2'])} N^2m^2) plus c = {fraction} of the torque, {every}; "
                    f"commands clipped at the effort limits")
        elif noise.get("kind", "constant") == "signal_dependent":
            text = (f"noise: signal-dependent, floor variance {noise['variance_N2m2']} N^2m^2 plus "
                    f"c = {_rounded(noise.get('torque_fraction') or [0.0])} of the torque, {every}")
        elif noise.get("kind", "constant") == "constant":
            text = f"noise: constant, variance {noise['variance_N2m2']} N^2m^2 {every}"
        else:  # a registered kind: its keys
            own = ", ".join(f"{k} = {v}" for k, v in noise.items() if k not in ("kind", "period_s", "seed"))
            text = f"noise: {noise['kind']} ({own}) {every}"
        controller = dict(self.get("controller") or {"kind": "feedforward"})
        kind = controller.pop("kind", "feedforward")
        options = ", ".join(f"{k} = {v}" for k, v in controller.items() if v not in (None, False, 0, 0.0, [], ""))
        lines = [f"{self['name']}: {robot['name']} (n = {robot['n']}), {self['trials']} trials, "
                 f"hit within {self['hit_radius_mm']:g} mm",
                 text, "controller: " + ("feed-forward (the planned torque played back)" if kind == "feedforward"
                                         else f"{kind}" + (f" ({options})" if options else ""))]
        if kind == "feedforward" and controller.get("saturate"):
            lines[-1] = "controller: feed-forward (the planned torque played back), clipped at the effort limits"
        return [wrapped for line in lines for wrapped in textwrap.wrap(line, 100, subsequent_indent="  ")]

    @staticmethod
    def _legend(closed_loop: bool, baselines: bool) -> list[str]:
        angle = ("the predicted closed-loop error axis's mean angle to the path before the hit [deg]" if closed_loop
                 else "u_N1's mean angle to the path before the hit [deg]")
        lines = ["  status     the planner's; over_torque / over_speed / over_joint: past the URDF's limits",
                 "  t_h, stop  the nominal's hit time and its end [s]",
                 f"  angle      {angle}",
                 "  cloud      the Monte Carlo error cloud's principal axis to the path, mean before the hit [deg]",
                 "  at hit     the same at the hit (or the closest approach) [deg]",
                 "  normal     the error's standard deviation across the path at the hit [mm] (both axes in 3-D)",
                 "  torque     the peak joint torque over that joint's URDF effort limit (! above it)",
                 "  r95        the radius within which 95 % of the trials pass the ball [mm] (interval: results.json)",
                 "  predicted  the linear prediction's batting average (sfcore.prediction), from no trials"]
        if baselines:
            lines += ["  minus      the matched motion's batting average minus this baseline's, trial by trial",
                      "  k_s = 0    the same planner without the singular-direction force",
                      "  line, same t_h   the straight line through the ball, retimed to pass it at the planned",
                      "                   hit time (same start, ball and noise); 'and start': from its start"]
        return lines

    def _notes(self, failed: list[str]) -> list[str]:
        lines: list[str] = []
        start = self.get("task_start_m")
        if start is not None:
            moved = [(name, m["start_m"]) for name, m in self["motions"].items() if m.get("start_m") is not None
                     and np.linalg.norm(np.subtract(m["start_m"], start)) > 1e-3]
            for name, p in moved:
                distance = float(np.linalg.norm(np.subtract(p, start)))
                lines.append(f"{name} starts at ({', '.join(f'{x:.3f}' for x in p)}) m, {1e3 * distance:.0f} mm "
                             f"from the task's start")
        fast = [f"{name} {100 * m['peak_speed_over_limit']:.0f} %" for name, m in self["motions"].items()
                if (m.get("peak_speed_over_limit") or 0.0) > 1.0]
        if fast:
            lines.append("peak joint speed over the URDF velocity limit: " + ", ".join(fast))
        past = [f"{name} {m['joint_over_limit']:.3g}" for name, m in self["motions"].items()
                if (m.get("joint_over_limit") or 0.0) > 0.0]
        if past:
            lines.append("joints past their URDF position limits [rad or m]: " + ", ".join(past))
        saturated = [f"{name} {100 * m['saturated_fraction']:.1f} %" for name, m in self["motions"].items()
                     if m.get("saturated_fraction")]
        if saturated:
            lines.append("saturated (share of control periods clipped): " + ", ".join(saturated))
        back = [f"{name} {m['first_pass_r95_mm']:.3g} mm ({m['first_pass_apart_trials']} trials)"
                for name, m in self["motions"].items() if _comes_back(m)]
        if back:
            lines.append("r95 over each trial's first pass through the hit radius, beyond the whole motion's "
                         "interval (its trials come back closer than where they struck the ball): " + ", ".join(back))
        lines = [wrapped for line in lines for wrapped in textwrap.wrap(line, 100, subsequent_indent="  ")]
        if failed:
            lines += ["motions whose planner failed:",
                      *(wrapped for line in failed for wrapped in textwrap.wrap(line, 98, initial_indent="  ",
                                                                                subsequent_indent="    "))]
        source = (self.get("reference") or {}).get("source")
        if source:
            lines += textwrap.wrap(f"paper: {source}", 100, subsequent_indent="  ")
        return [""] + lines if lines else []

    def _first_trials(self) -> list[str]:
        lines: list[str] = []
        for name, m in self["motions"].items():
            for count, r in (m.get("batting_average_at") or {}).items():
                if not lines:
                    lines = ["", "Batting average of the first trials (95 % Wilson interval):"]
                lines.append(f"  {name:24} first {count:>5}: {r['hits']}/{r['trials']} = "
                             f"{_percent(r['batting_average'], *r['ci95'])}")
        return lines


_FIELDS = [f for f in dataclasses.fields(RunResults) if f.name != "extra"]
_FIELD_NAMES = frozenset(f.name for f in dataclasses.fields(RunResults))
#: The order of results.json's keys (the order runs have written them in).
_JSON_ORDER = ("name", "config_sha256", "sfcore_version", "elapsed_s", "robot", "target", "task_start_m",
               "hit_radius_mm", "noise", "controller", "trials", "motions", "reference", "results_version")
assert set(_JSON_ORDER) == {f.name for f in _FIELDS}, "every field of RunResults has its place in results.json"

#: Every key of ``results.json`` with its meaning and unit: `RunResults`'s fields, then
#: `MOTION_SCHEMA` (derived, not written twice).
RESULTS_SCHEMA: dict[str, str] = {**{f.name: f.metadata["doc"] for f in _FIELDS}, **MOTION_SCHEMA}

_JSON_TYPES = {"str": "string", "float": "number", "int": "integer"}


def json_schema() -> dict[str, Any]:
    """``results.json``'s JSON Schema (draft 2020-12), from `RunResults`'s fields and `MOTION_SCHEMA`."""
    def of(annotation: str) -> dict[str, Any]:
        base = annotation.replace(" | None", "")
        if base in _JSON_TYPES:
            kind: dict[str, Any] = {"type": _JSON_TYPES[base]}
        elif base.startswith("list"):
            kind = {"type": "array", "items": {"type": "number"}}
        else:
            kind = {"type": "object"}
        return {"anyOf": [kind, {"type": "null"}]} if "None" in annotation else kind

    properties = {f.name: {**of(str(f.type)), "description": f.metadata["doc"]} for f in _FIELDS}
    motion = {key.split(".", 2)[2]: {"description": doc} for key, doc in MOTION_SCHEMA.items()}
    properties["motions"]["additionalProperties"] = {"type": "object", "properties": motion}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "sfcore results.json",
            "type": "object", "required": list(_REQUIRED), "properties": properties}
