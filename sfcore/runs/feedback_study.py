"""Feedback studies: the closed-loop prediction held against Monte Carlo, and the batting average
against the feedback bandwidth.

`prediction_agreement` runs, on the SR-402DD, the UR5 and the Panda (their shipped configs), each
config's straight line and its planned (SR-402DD) or aligned (UR5, Panda) motion under every
controller at a low and a high gain (`study_controllers`), and compares at the hit the linear
prediction (`sfcore.prediction.propagate_covariance` with the controller) with 2000 Monte Carlo
trials: the principal axis, the major variance and the batting average. The noise of each case is
scaled so that the *predicted* batting average is `AGREEMENT_GOAL` (the linear model's covariance
is proportional to the variance): at the configs' own noise every closed loop hits every time,
which would make the comparison empty; at 50 % the SR-402DD's errors are large enough to bend
(its Monte Carlo variance then departs from the linear one by up to 2x, open loop too).

`bandwidth_study` runs the arm suite's tasks under feed-forward and computed torque at several
bandwidths, each recalibrated so that its time-matched line hits 40 %, and draws the best
planner's and the line's batting averages against the bandwidth.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..batting import HitRate
from ..control import LQR, PD, ComputedTorque, Controller
from ..noise import SignalDependentNoise
from ..prediction import ErrorPrediction, predicted_hit_probability, propagate_covariance
from ..simulation import monte_carlo
from .folders import check_output_folder
from .scenario import Scenario
from .suite import SUITE_ARMS, SuiteResult, run_suite

#: The study's arms: (arm, shipped config, the planned motion besides the straight line).
STUDY_ARMS = (("sr402dd", "paper_hitting", "planned"), ("ur5", "ur5_hitting", "aligned"),
              ("panda", "panda_hitting", "aligned"))
#: The low and high bandwidth of every controller kind [Hz].
STUDY_BANDWIDTHS = (2.0, 8.0)
#: Tolerances of the issue that asked for the study: axis [deg] (where the two largest standard
#: deviations differ by more than `DISTINCT_AXES`), major variance (relative), batting average.
AXIS_TOLERANCE_DEG, VARIANCE_TOLERANCE, BATTING_TOLERANCE, DISTINCT_AXES = 3.0, 0.15, 0.05, 1.2
#: The predicted batting average each case's noise is scaled to.
AGREEMENT_GOAL = 0.9
#: Signal-dependent noise's floor, as a share of its variance at the motion's RMS torque.
FLOOR_SHARE = 0.2


def study_controllers(scenario: Scenario,
                      bandwidths: Sequence[float] = STUDY_BANDWIDTHS) -> list[tuple[str, Controller | None]]:
    """``(label, controller)``: feed-forward (None), then PD, computed torque and LQR at each
    bandwidth, PD and LQR from the inertia at the start (`PD.from_bandwidth`,
    `LQR.from_bandwidth`), so that a bandwidth means about the same on every arm.
    """
    controllers: list[tuple[str, Controller | None]] = [("feedforward", None)]
    for f in bandwidths:
        controllers += [(f"pd {f:g} Hz", PD.from_bandwidth(scenario.arm, scenario.q0, f)),
                        (f"computed_torque {f:g} Hz", ComputedTorque(frequency_hz=f)),
                        (f"lqr {f:g} Hz", LQR.from_bandwidth(scenario.arm, scenario.q0, f))]
    return controllers


@dataclass(frozen=True)
class AgreementRow:
    """One case: the predicted and sampled error at the hit, and the batting averages."""

    arm: str
    motion: str
    controller: str
    variance: float
    std_ratio: float
    axis_angle_deg: float
    major_variance_ratio: float
    predicted: float
    sampled: HitRate

    @property
    def axes_distinct(self) -> bool:
        """The two largest sampled standard deviations differ by more than `DISTINCT_AXES`."""
        return self.std_ratio > DISTINCT_AXES

    @property
    def within(self) -> bool:
        """Every tolerance met (the axis only where it is defined)."""
        axis_ok = not self.axes_distinct or self.axis_angle_deg <= AXIS_TOLERANCE_DEG
        return (axis_ok and abs(self.major_variance_ratio - 1) <= VARIANCE_TOLERANCE
                and abs(self.predicted - self.sampled.rate) <= BATTING_TOLERANCE)


@dataclass(frozen=True)
class AgreementTable:
    """`prediction_agreement`'s rows."""

    rows: tuple[AgreementRow, ...]
    trials: int
    noise: str = "constant"

    def format(self) -> str:
        """One line per case, and how many meet every tolerance."""
        # the widest label, "computed_torque 8 Hz (diverged)", and a variance of 1e+06 keep their gaps
        head = (f"{'arm':8}{'motion':15}{'controller':33}{'var':>10}{'s1/s2':>7}{'axis':>7}{'var p/s':>9}"
                f"{'predicted':>11}  {'Monte Carlo (95 % CI)':24}ok")
        lines = [f"closed-loop prediction against {self.trials} Monte Carlo trials at the hit, {self.noise} noise "
                 f"(var: its variance, or at the RMS torque; axis [deg] where "
                 f"s1/s2 > {DISTINCT_AXES}; tolerances {AXIS_TOLERANCE_DEG:g} deg, "
                 f"{100 * VARIANCE_TOLERANCE:g} %, {100 * BATTING_TOLERANCE:g} points)", head]
        for r in self.rows:
            axis = f"{r.axis_angle_deg:.1f}" if r.axes_distinct else "-"
            sampled = f"{100 * r.sampled.rate:.1f} ({100 * r.sampled.low:.1f}-{100 * r.sampled.high:.1f})"
            lines.append(f"{r.arm:8}{r.motion:15}{r.controller:33}{r.variance:10.3g}{r.std_ratio:7.2f}{axis:>7}"
                         f"{r.major_variance_ratio:9.3f}{100 * r.predicted:10.1f}%  {sampled:24}"
                         f"{'yes' if r.within else 'NO'}")
        met = sum(r.within for r in self.rows)
        lines.append(f"{met} of {len(self.rows)} cases within every tolerance")
        return "\n".join(lines)


def _scaled(prediction: ErrorPrediction, scale: float) -> ErrorPrediction:
    return ErrorPrediction(prediction.t, prediction.mean, scale * prediction.covariance,
                           scale * prediction.state_covariance, prediction.method, prediction.controller)


def _variance_for(trajectory: Any, unit: ErrorPrediction, target: np.ndarray, radius: float,
                  goal: float = AGREEMENT_GOAL) -> float:
    """The noise variance at which the predicted batting average is ``goal`` (bisection in log)."""
    low, high = -8.0, 8.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        rate = predicted_hit_probability(trajectory, _scaled(unit, 10.0**middle), target, radius)
        low, high = (middle, high) if rate > goal else (low, middle)
    return float(10.0 ** (0.5 * (low + high)))


def _noise_for(kind: str, trajectory: Any, scale: float) -> tuple[float, SignalDependentNoise | None]:
    """``(variance, model)``: constant noise of variance ``scale``, or signal-dependent noise with
    that variance at the motion's RMS torque, on average over the joints: a floor
    ``FLOOR_SHARE scale`` and one ``c`` for every joint (`SignalDependentNoise.matching`).
    """
    if kind == "constant":
        return scale, None
    return FLOOR_SHARE * scale, SignalDependentNoise.matching(scale, trajectory.tau, FLOOR_SHARE)


def _scale_for(scenario: Scenario, trajectory: Any, controller: Controller | None, kind: str,
               goal: float = AGREEMENT_GOAL) -> tuple[float, ErrorPrediction]:
    """The noise scale at which the predicted batting average is ``goal`` (bisection in log; the
    prediction is re-run at each step, since under feedback a signal-dependent noise's variance
    depends on the covariance it drives), and the prediction there.
    """
    period = scenario.config.noise.period
    if kind == "constant":  # the covariance is proportional to the variance: one prediction
        unit = propagate_covariance(scenario.arm, trajectory, 1.0, period=period, controller=controller)
        variance = _variance_for(trajectory, unit, scenario.target, scenario.hit_radius, goal)
        return variance, _scaled(unit, variance)

    def predict(scale: float) -> ErrorPrediction:
        variance, noise = _noise_for(kind, trajectory, scale)
        return propagate_covariance(scenario.arm, trajectory, variance, period=period, controller=controller,
                                    noise=noise)

    low, high = -8.0, 8.0
    for _ in range(30):
        middle = 0.5 * (low + high)
        rate = predicted_hit_probability(trajectory, predict(10.0**middle), scenario.target, scenario.hit_radius)
        low, high = (middle, high) if rate > goal else (low, middle)
    scale = float(10.0 ** (0.5 * (low + high)))
    return scale, predict(scale)


def prediction_agreement(arms: Sequence[tuple[str, str, str]] = STUDY_ARMS, trials: int = 2000, seed: int = 0,
                         bandwidths: Sequence[float] = STUDY_BANDWIDTHS, noise: str = "constant") -> AgreementTable:
    """The closed-loop prediction against Monte Carlo (see the module's text); ``noise``:
    ``"constant"`` or ``"signal_dependent"`` (`_noise_for`: the scale is then the variance at the
    motion's RMS torque).
    """
    rows = []
    for arm_name, config, planned in arms:
        scenario = Scenario.load(config)
        target, radius = scenario.target, scenario.hit_radius
        for motion in ("straight_line", planned):
            trajectory = scenario.plan(motion)
            k = int(np.argmin(np.linalg.norm(trajectory.p - target, axis=1)))
            for label, controller in study_controllers(scenario, bandwidths):
                scale, prediction = _scale_for(scenario, trajectory, controller, noise)
                variance, model = _noise_for(noise, trajectory, scale)
                rollouts = monte_carlo(scenario.arm, trajectory, variance, trials, seed=seed, progress=False,
                                       period=scenario.config.noise.period, controller=controller,
                                       noise=None if model is None else SignalDependentNoise(
                                           model.per_joint(scenario.arm.n), model.torque_fraction, seed))
                if rollouts.diverged_count > trials // 10:  # the noise made the closed loop blow up: no statistics
                    rows.append(AgreementRow(arm_name, motion, label + " (diverged)", scale, float("nan"), float("nan"),
                                             float("nan"), predicted_hit_probability(trajectory, prediction, target,
                                                                                     radius),
                                             rollouts.hit_rate(target, radius)))
                    continue
                s_val, s_vec = np.linalg.eigh(np.cov(rollouts.p[:, k].T))
                p_val, p_vec = np.linalg.eigh(prediction.covariance[k])
                cos = min(1.0, abs(float(s_vec[:, -1] @ p_vec[:, -1])))
                rows.append(AgreementRow(
                    arm_name, motion, label, scale,
                    float(np.sqrt(s_val[-1] / max(s_val[-2], 1e-300))), float(np.degrees(np.arccos(cos))),
                    float(p_val[-1] / s_val[-1]), predicted_hit_probability(trajectory, prediction, target, radius),
                    rollouts.hit_rate(target, radius)))
    return AgreementTable(tuple(rows), trials, noise)


#: The bandwidth study's arms and computed torque's bandwidths [Hz] (feed-forward first).
BANDWIDTH_ARMS = ("sr402dd", "ur5", "panda")
BANDWIDTH_FREQUENCIES = (1.0, 2.0, 5.0, 10.0)
#: The planners the study takes the best of.
PLANNERS = ("aligned", "optimised", "windup")


def bandwidth_study(out_dir: str | Path, trials: int = 1000, arms: Sequence[str] = BANDWIDTH_ARMS,
                    frequencies: Sequence[float] = BANDWIDTH_FREQUENCIES,
                    progress: bool | None = None) -> dict[str, Any]:
    """The suite's tasks of ``arms`` under feed-forward, then computed torque at ``frequencies``:
    each a suite run (resumable) in ``out_dir/feedforward`` and ``out_dir/computed_torque_F``.

    Returns:
        ``{"frequencies": [...], "arms": {arm: [{"controller", "line", "best", "best_planner"}]}}``
        with each batting average as ``[rate, low, high]``.
    """
    out = Path(out_dir)
    check_output_folder(out)
    suite_arms = [a for a in SUITE_ARMS if a[0] in arms]
    table: dict[str, list[dict[str, Any]]] = {a: [] for a, _ in suite_arms}
    settings: list[tuple[str, dict[str, Any]]] = [("feedforward", {})]
    settings += [(f"computed_torque_{f:g}Hz", {"kind": "computed_torque", "frequency_hz": float(f)})
                 for f in frequencies]
    for label, controller in settings:
        result: SuiteResult = run_suite(out / label, trials=trials, arms=suite_arms, progress=progress,
                                        controller=controller or None)
        for row in result.rows:
            if "error" in row:
                table[row["arm"]].append({"controller": label, "error": row["error"]})
                continue
            m = row["motions"]
            best = max(PLANNERS, key=lambda name: m[name]["batting_average"])

            def rate(entry: dict[str, Any]) -> list[float]:
                return [entry["batting_average"], *entry["batting_average_ci95"]]

            table[row["arm"]].append({"controller": label, "variance": row["variance"],
                                      "line": rate(m["optimised_time_matched"]), "best": rate(m[best]),
                                      "best_planner": best})
    return {"frequencies": [float(f) for f in frequencies], "arms": table}


def format_bandwidth(study: dict[str, Any]) -> str:
    """One line per arm and controller: the line's and the best planner's batting averages."""
    lines = [f"{'arm':9}{'controller':24}{'variance':>10}  {'line':20}{'best planner':30}{'gain':>8}"]
    for arm, rows in study["arms"].items():
        for r in rows:
            if "error" in r:
                lines.append(f"{arm:9}{r['controller']:24}  {r['error'][:90]}")
                continue
            line, best = r["line"], r["best"]
            cell = f"{100 * best[0]:.1f} ({100 * best[1]:.1f}-{100 * best[2]:.1f}) {r['best_planner']}"
            lines.append(f"{arm:9}{r['controller']:24}{r['variance']:10.3g}  "
                         f"{f'{100 * line[0]:.1f} ({100 * line[1]:.1f}-{100 * line[2]:.1f})':20}{cell:30}"
                         f"{100 * (best[0] - line[0]):+8.1f}")
    return "\n".join(lines)
