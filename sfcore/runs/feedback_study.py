"""Feedback studies: the closed-loop prediction held against Monte Carlo, and the batting average
against the feedback bandwidth.

`prediction_agreement` runs, on the SR-402DD, the UR5 and the Panda (their shipped configs), each
config's straight line and its planned (SR-402DD) or aligned (UR5, Panda) motion under every
controller at a low and a high gain (`study_controllers`), and compares at the hit the linear
prediction (`sfcore.prediction.propagate_covariance` with the controller) with Monte Carlo
trials: the principal axis, the major variance and the batting average, predicted by the closest
approach (`sfcore.approach.predict_hit`) and, beside it, by the Gaussian at the hit sample
(`sfcore.prediction.predicted_hit_probability`).

Two modes. ``"physical"`` (the default) keeps the noise an arm can have: a floor whose standard
deviation is 1 % of each joint's effort limit and, for signal-dependent noise, 5 % of the command
(`sfcore.noise.ACTUATOR_FLOOR_SHARE`, `ACTUATOR_TORQUE_FRACTION`), and scales the ball's radius
until the closest-approach prediction says `AGREEMENT_GOAL`. ``"calibrated"`` keeps the ball and
scales the noise until the Gaussian at the hit sample says `AGREEMENT_GOAL` (the study before the
closest approach; at the configs' own noise every closed loop hits every time): it reaches noise
no actuator has (`AgreementRow.physical` says which cases keep within the effort limits).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..approach import predict_hit
from ..arguments import choice
from ..batting import HitRate
from ..control import LQR, PD, ComputedTorque, Controller
from ..noise import (
    ACTUATOR_FLOOR_SHARE,
    ACTUATOR_TORQUE_FRACTION,
    GaussianNoise,
    NoiseModel,
    SignalDependentNoise,
    noise_terms,
)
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
#: The predicted batting average each case's radius (physical) or noise (calibrated) is scaled to.
AGREEMENT_GOAL = 0.9
#: Signal-dependent noise's floor in the calibrated mode, as a share of its variance at the
#: motion's RMS torque.
FLOOR_SHARE = 0.2
#: The study's modes.
MODES = ("physical", "calibrated")
#: Physical, for the calibrated mode: no noise floor's standard deviation above the joint's
#: effort limit, and no signal-dependent share of the command above this.
PHYSICAL_COMMAND_LIMIT = 0.5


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
    """One case: the predicted and sampled error at the hit, and the batting averages.

    Attributes:
        floor_share: The largest noise floor's standard deviation over the joint's effort limit.
        command_share: The largest signal-dependent share of the command ``c`` (0: constant noise).
        radius: The ball's radius [m].
        std_ratio, axis_angle_deg, major_variance_ratio: The sampled covariance at the hit
            sample against the linear prediction's.
        predicted: The closest approach's predicted batting average (`sfcore.approach`).
        at_sample: The Gaussian at the hit sample's (`sfcore.prediction.predicted_hit_probability`).
        sampled: The Monte Carlo's.
        diverged: More than a tenth of the trials diverged (no statistics).
    """

    arm: str
    motion: str
    controller: str
    floor_share: float
    command_share: float
    radius: float
    std_ratio: float
    axis_angle_deg: float
    major_variance_ratio: float
    predicted: float
    at_sample: float
    sampled: HitRate
    diverged: bool = False

    @property
    def axes_distinct(self) -> bool:
        """The two largest sampled standard deviations differ by more than `DISTINCT_AXES`."""
        return self.std_ratio > DISTINCT_AXES

    @property
    def physical(self) -> bool:
        """The noise an actuator can have: no floor above the effort limit, ``c`` at most 0.5."""
        return self.floor_share <= 1.0 and self.command_share <= PHYSICAL_COMMAND_LIMIT

    @property
    def within(self) -> bool:
        """Every tolerance met (the axis only where it is defined)."""
        axis_ok = not self.axes_distinct or self.axis_angle_deg <= AXIS_TOLERANCE_DEG
        return (not self.diverged and axis_ok and abs(self.major_variance_ratio - 1) <= VARIANCE_TOLERANCE
                and abs(self.predicted - self.sampled.rate) <= BATTING_TOLERANCE)


@dataclass(frozen=True)
class AgreementTable:
    """`prediction_agreement`'s rows."""

    rows: tuple[AgreementRow, ...]
    trials: int
    noise: str = "constant"
    mode: str = "physical"

    def format(self) -> str:
        """One line per case, and how many meet every tolerance."""
        scaled = ("the radius scaled to a predicted 90 %" if self.mode == "physical"
                  else "the noise scaled to 90 % at the hit sample")
        lines = [f"{self.noise} noise, {self.mode} ({scaled}); {self.trials} Monte Carlo trials per case",
                 f"sigma: largest noise floor std over its effort limit [%]; c: share of the command; "
                 f"axis [deg] where s1/s2 > {DISTINCT_AXES}",
                 f"closest: the closest approach's prediction; at t_h: the Gaussian at the hit sample; "
                 f"tolerances {AXIS_TOLERANCE_DEG:g} deg, {100 * VARIANCE_TOLERANCE:g} %, "
                 f"{100 * BATTING_TOLERANCE:g} points",
                 f"{'arm':8}{'motion':14}{'controller':21}{'sigma':>6}{'c':>5}{'r [mm]':>8}{'s1/s2':>6}{'axis':>5}"
                 f"{'var p/s':>8}{'closest':>8}{'at t_h':>7} {'MC (95 % CI)':20}ok"]
        for r in self.rows:
            axis = f"{r.axis_angle_deg:.1f}" if r.axes_distinct else "-"
            sampled = f"{100 * r.sampled.rate:.1f} ({100 * r.sampled.low:.1f}-{100 * r.sampled.high:.1f})"
            ok = "div" if r.diverged else ("yes" if r.within else "NO")
            lines.append(f"{r.arm:8}{r.motion:14}{r.controller:21}{_short(100 * r.floor_share):>6}"
                         f"{_short(r.command_share):>5}"
                         f"{1e3 * r.radius:8.4g}{r.std_ratio:6.2f}{axis:>5}{r.major_variance_ratio:8.3f}"
                         f"{100 * r.predicted:8.1f}{100 * r.at_sample:7.1f} {sampled:20}{ok}")
        met = sum(r.within for r in self.rows)
        lines.append(f"{met} of {len(self.rows)} cases within every tolerance")
        if self.mode == "calibrated":
            physical = [r for r in self.rows if r.physical]
            close = sum(abs(r.predicted - r.sampled.rate) <= BATTING_TOLERANCE and not r.diverged for r in physical)
            lines.append(f"{len(physical)} cases at physical noise (sigma <= 100 %, c <= {PHYSICAL_COMMAND_LIMIT:g}), "
                         f"{close} of them within {100 * BATTING_TOLERANCE:g} points")
        return "\n".join(lines)


def _short(x: float) -> str:
    """At most four characters for a share up to 9999: 0.05, 1.4, 24, 1360."""
    return f"{x:.0f}" if x >= 99.5 else f"{x:.2f}" if x < 1 else f"{x:.1f}"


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


def physical_noise(scenario: Scenario, kind: str, seed: int = 0) -> NoiseModel:
    """The physical mode's noise: a floor of 1 % of each joint's effort limit (its standard
    deviation), plus 5 % of the command for ``kind="signal_dependent"``.
    """
    floor = (ACTUATOR_FLOOR_SHARE * scenario.arm.effort_limits) ** 2
    if kind == "constant":
        return GaussianNoise(floor, seed)
    return SignalDependentNoise(floor, ACTUATOR_TORQUE_FRACTION, seed)


def _calibrated_noise(scenario: Scenario, trajectory: Any, controller: Controller | None, kind: str,
                      seed: int) -> tuple[NoiseModel, ErrorPrediction]:
    """The calibrated mode's noise (`_scale_for`) as a model, and its linear prediction."""
    scale, prediction = _scale_for(scenario, trajectory, controller, kind)
    variance, model = _noise_for(kind, trajectory, scale)
    if model is None:
        return GaussianNoise(variance, seed), prediction
    return SignalDependentNoise(model.per_joint(scenario.arm.n), model.torque_fraction, seed), prediction


def agreement_case(scenario: Scenario, trajectory: Any, controller: Controller | None, noise: str = "constant",
                   mode: str = "physical", trials: int = 10_000, seed: int = 0,
                   labels: tuple[str, str, str] = ("", "", "")) -> AgreementRow:
    """One case of `prediction_agreement`: ``labels`` are its arm, motion and controller."""
    arm, target, period = scenario.arm, scenario.target, scenario.config.noise.period
    if mode == "physical":
        model = physical_noise(scenario, noise, seed)
        prediction = propagate_covariance(arm, trajectory, period=period, controller=controller, noise=model)
        hit = predict_hit(arm, trajectory, target, noise=model, period=period, controller=controller)
        radius = float(np.quantile(hit.miss, AGREEMENT_GOAL))
    else:
        model, prediction = _calibrated_noise(scenario, trajectory, controller, noise, seed)
        hit = predict_hit(arm, trajectory, target, noise=model, period=period, controller=controller)
        radius = scenario.hit_radius
    floor, share = noise_terms(arm.n, None, model)
    floor_share = float(np.max(np.sqrt(floor) / arm.effort_limits))
    command_share = 0.0 if share is None else float(np.max(share))
    rollouts = monte_carlo(arm, trajectory, None, trials, seed=seed, progress=False, period=period,
                           controller=controller, noise=model)
    at_sample = predicted_hit_probability(trajectory, prediction, target, radius)
    head = (*labels, floor_share, command_share, radius)
    sampled_rate = rollouts.hit_rate(target, radius)
    if rollouts.diverged_count > trials // 10:  # the noise made the closed loop blow up: no statistics
        return AgreementRow(*head, float("nan"), float("nan"), float("nan"), hit.hit_probability(radius), at_sample,
                            sampled_rate, diverged=True)
    k = int(np.argmin(np.linalg.norm(trajectory.p - target, axis=1)))
    at_hit = rollouts.p[:, k]
    at_hit = at_hit[np.all(np.isfinite(at_hit), axis=1)]  # a trial that diverged before the hit has no end point
    s_val, s_vec = np.linalg.eigh(np.cov(at_hit.T))
    p_val, p_vec = np.linalg.eigh(prediction.covariance[k])
    cos = min(1.0, abs(float(s_vec[:, -1] @ p_vec[:, -1])))
    return AgreementRow(*head, float(np.sqrt(s_val[-1] / max(s_val[-2], 1e-300))), float(np.degrees(np.arccos(cos))),
                        float(p_val[-1] / s_val[-1]), hit.hit_probability(radius), at_sample, sampled_rate)


def prediction_agreement(arms: Sequence[tuple[str, str, str]] = STUDY_ARMS, trials: int = 10_000, seed: int = 0,
                         bandwidths: Sequence[float] = STUDY_BANDWIDTHS, noise: str = "constant",
                         mode: str = "physical") -> AgreementTable:
    """The closed-loop prediction against Monte Carlo (see the module's text); ``noise``:
    ``"constant"`` or ``"signal_dependent"``; ``mode``: ``"physical"`` or ``"calibrated"``.
    """
    mode, noise = choice(mode, "mode", MODES), choice(noise, "noise", ("constant", "signal_dependent"))
    rows = []
    for arm_name, config, planned in arms:
        scenario = Scenario.load(config)
        for motion in ("straight_line", planned):
            trajectory = scenario.plan(motion)
            for label, controller in study_controllers(scenario, bandwidths):
                rows.append(agreement_case(scenario, trajectory, controller, noise, mode, trials, seed,
                                           (arm_name, motion, label)))
    return AgreementTable(tuple(rows), trials, noise, mode)


def closest_approach_figure(hit: Scenario, trials: int = 2000, seed: int = 0) -> Any:
    """The Table I plan's batting average against the radius where its cloud bends: feed-forward
    and under LQR at 2 Hz, the noise scaled so that the Gaussian at the hit sample says 90 % at the
    8 mm ball (cases of ``sfcore feedback agreement --mode calibrated``): the trials, the closest
    approach's prediction and the Gaussian at the hit sample.
    """
    from ..viz import fig_batting_against_radius

    plan, target, period = hit.plan("planned"), hit.target, hit.config.noise.period
    radii = np.linspace(0.0, 2.5 * hit.hit_radius, 101)[1:]
    panels = {}
    for label, controller in (("feed-forward", None), ("LQR 2 Hz", LQR.from_bandwidth(hit.arm, hit.q0, 2.0))):
        variance, prediction = _scale_for(hit, plan, controller, "constant")
        miss = monte_carlo(hit.arm, plan, variance, trials, seed=seed, period=period, controller=controller,
                           progress=False).miss_distance(target)
        closest = predict_hit(hit.arm, plan, target, variance, period=period, controller=controller)
        panels[f"Table I plan, {label}, {variance:.3g} N²m²"] = {
            "Monte Carlo": (radii, np.array([np.mean(miss < r) for r in radii])),
            "closest approach": (radii, np.array([closest.hit_probability(r) for r in radii])),
            "Gaussian at the hit sample": (radii, np.array([predicted_hit_probability(plan, prediction, target, r)
                                                            for r in radii]))}
    return fig_batting_against_radius(panels, hit.hit_radius, f"the batting average against the radius, {trials} "
                                      "trials: where the cloud bends")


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
