"""The paper's reference experiments on the SR-402DD arm (sections III-B and V).

The set-up the paper leaves open is fixed in ``docs/DESIGN.md``: l1 = l2 = 0.2 m, the θ2 < 0 branch,
noise resampled every 1 ms and held, and a hit when the end point passes within
(D_t + D_b) / 2 = 8 mm of the ball centre.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .controllability import output_controllability_along
from .model import Arm
from .planning import TABLE_I, PlannerGains, plan_hitting, straight_line
from .simulation import HitRate, Rollouts, monte_carlo
from .statistics import ErrorClouds, HittingSummary, error_clouds, hitting_summary
from .trajectory import Trajectory


@dataclass(frozen=True)
class PaperSetup:
    """The numbers of the paper's experiments (SI units)."""

    p0: tuple[float, float] = (0.22, 0.0)  #: start point [m]
    pf: tuple[float, float] = (0.31, 0.225)  #: end of the straight line, section III-B [m]
    ph: tuple[float, float] = (0.30, 0.20)  #: hitting point, section V [m]
    duration: float = 0.4  #: straight-line motion time t_f [s]
    dt: float = 1e-3  #: control period [s]
    noise_var_direction: float = 9.0  #: noise variance of section III-B [N^2 m^2]
    noise_var_hitting: float = 25.0  #: noise variance of section V [N^2 m^2]
    ball_diameter: float = 0.010  #: D_t [m]
    bat_diameter: float = 0.006  #: D_b [m]
    sample_times: tuple[float, ...] = (0.08, 0.16, 0.24, 0.32, 0.40)  #: Fig. 3-4 times [s]
    batting_average_line: float = 0.36  #: the paper's experiment, straight line (18/50)
    batting_average_planned: float = 1.00  #: the paper's experiment, planned motion (50/50)

    @property
    def hit_radius(self) -> float:
        """(D_t + D_b) / 2 [m]: the bat touches the ball."""
        return 0.5 * (self.ball_diameter + self.bat_diameter)


PAPER = PaperSetup()


def reference_line(arm: Arm | None = None, setup: PaperSetup = PAPER) -> Trajectory:
    """The straight line of section III-B on the SR-402DD (θ2 < 0 branch)."""
    arm = arm or Arm.sr402dd()
    return straight_line(arm, setup.p0, setup.pf, setup.duration, dt=setup.dt)


def reference_plan(arm: Arm | None = None, setup: PaperSetup = PAPER,
                   gains: PlannerGains = TABLE_I) -> Trajectory:
    """The potential-field hitting motion of section V-A (Table I gains)."""
    arm = arm or Arm.sr402dd()
    return plan_hitting(arm, setup.ph, start=setup.p0, gains=gains,
                        target_diameter=setup.ball_diameter, dt=setup.dt)


def singular_directions(arm: Arm, trajectory: Trajectory, times: tuple[float, ...]) -> str:
    """A table of ``u_N1`` and the singular values at a few times of a motion."""
    idx = trajectory.index_at(np.asarray(times))
    path = output_controllability_along(arm, trajectory.q[idx])
    lines = [f"{'t [s]':>6}  {'p [m]':>18}  {'q [rad]':>18}  {'u_N1':>18}  singular values"]
    for row, k in enumerate(idx):
        fmt = lambda x: "(" + ", ".join(f"{c:+.4f}" for c in x) + ")"  # noqa: E731
        lines.append(f"{trajectory.t[k]:6.3f}  {fmt(trajectory.p[k]):>18}  {fmt(trajectory.q[k]):>18}  "
                     f"{fmt(path.u1[row]):>18}  {', '.join(f'{s:.4f}' for s in path.S[row])}")
    return "\n".join(lines)


def error_direction_study(trials: int = 500, seed: int = 0, integrator: str = "euler",
                          setup: PaperSetup = PAPER, progress: bool | None = None) -> ErrorClouds:
    """Section III-B: error clouds along the straight line and their alignment with ``u_N1``."""
    arm = Arm.sr402dd()
    line = reference_line(arm, setup)
    rollouts = monte_carlo(arm, line, setup.noise_var_direction, trials, seed=seed,
                           integrator=integrator, progress=progress)
    return error_clouds(arm, rollouts, setup.sample_times)


@dataclass(frozen=True)
class MotionReport:
    """What the hitting experiment measured for one motion.

    Attributes:
        name: ``"planned"`` or ``"straight_line"``.
        summary: Hit time, stop time, tangent angles and miss distances.
        hit_rates: Batting average at each trial count (the first N trials of one run).
        rollouts: The Monte Carlo run.
    """

    name: str
    summary: HittingSummary
    hit_rates: dict[int, HitRate]
    rollouts: Rollouts | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (units in the key names)."""
        out = self.summary.to_dict()
        out["batting_average_by_trials"] = {
            str(n): {"hits": r.hits, "trials": r.trials, "rate": r.rate, "ci95": [r.low, r.high]}
            for n, r in self.hit_rates.items()
        }
        return out


def _report(name: str, arm: Arm, rollouts: Rollouts, counts: tuple[int, ...],
            setup: PaperSetup) -> MotionReport:
    summary = hitting_summary(arm, rollouts, setup.ph, setup.hit_radius)
    return MotionReport(name, summary, {n: summary.hit_rate(n) for n in counts}, rollouts)


@dataclass(frozen=True)
class HittingReport:
    """Section V: the planned motion against the straight line."""

    planned: MotionReport
    straight_line: MotionReport
    seed: int
    integrator: str
    setup: PaperSetup = PAPER

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "experiment": "section V hitting, SR-402DD",
            "noise_variance_N2m2": self.setup.noise_var_hitting, "noise_period_s": self.setup.dt,
            "hit_radius_mm": 1e3 * self.setup.hit_radius, "seed": self.seed,
            "integrator": self.integrator,
            "planned": self.planned.to_dict(), "straight_line": self.straight_line.to_dict(),
            "paper": {"planned": self.setup.batting_average_planned,
                      "straight_line": self.setup.batting_average_line},
        }

    def format(self) -> str:
        """A plain-text report with the paper's numbers beside ours."""
        s = self.setup
        p, line = self.planned.summary, self.straight_line.summary
        lines = [
            "Section V hitting experiment, SR-402DD "
            f"(noise variance {s.noise_var_hitting:g} N^2m^2 per joint every {1e3 * s.dt:g} ms, "
            f"hit within {1e3 * s.hit_radius:g} mm, seed {self.seed}, {self.integrator})",
            "",
            f"{'':28}{'planned':>14}{'straight line':>16}",
            f"{'hit time t_h [s]':28}{p.hit_time:14.3f}{line.hit_time:16.3f}",
            f"{'stop time [s]':28}{p.stop_time:14.3f}{line.stop_time:16.3f}",
            f"{'mean angle u_N1/tangent':28}{p.mean_angle:13.1f}°{line.mean_angle:15.1f}°",
            f"{'max angle u_N1/tangent':28}{p.max_angle:13.1f}°{line.max_angle:15.1f}°",
            f"{'median miss distance [mm]':28}{1e3 * np.median(p.miss):14.2f}"
            f"{1e3 * np.median(line.miss):16.2f}",
            "",
            "Batting average (95 % Wilson interval):",
        ]
        for count in self.planned.hit_rates:
            lines.append(f"  {count:>5} trials  planned {self.planned.hit_rates[count]}")
            lines.append(f"  {'':>12}  straight line {self.straight_line.hit_rates[count]}")
        lines.append(f"  paper (experiment, 50 trials): planned {100 * s.batting_average_planned:.0f} %, "
                     f"straight line {100 * s.batting_average_line:.0f} %")
        return "\n".join(lines)


def hitting_study(trials: int = 1000, counts: tuple[int, ...] = (50,), seed: int = 0,
                  integrator: str = "euler", setup: PaperSetup = PAPER,
                  progress: bool | None = None) -> HittingReport:
    """Section V: plan the hit, simulate both motions ``trials`` times, report batting averages.

    The batting average is reported for the first ``N`` trials for each ``N`` in ``counts``
    and for all ``trials``; trial ``k`` has the same noise in every count.
    """
    arm = Arm.sr402dd()
    counts = tuple(sorted({c for c in counts if c < trials} | {trials}))
    reports = []
    for name, trajectory in (("planned", reference_plan(arm, setup)),
                             ("straight_line", reference_line(arm, setup))):
        rollouts = monte_carlo(arm, trajectory, setup.noise_var_hitting, trials, seed=seed,
                               integrator=integrator, progress=progress)
        reports.append(_report(name, arm, rollouts, counts, setup))
    return HittingReport(reports[0], reports[1], seed, integrator, setup)


@dataclass(frozen=True)
class PredictionRow:
    """Predicted against Monte Carlo error at one time of one motion (variances in m^2)."""

    motion: str
    time: float
    mc_major: float
    mc_minor: float
    linear_major: float
    linear_minor: float
    unscented_major: float
    unscented_minor: float
    angle_linear: float  # [deg] between the principal axes
    angle_unscented: float


def prediction_validation(trials: int = 2000, seed: int = 0, setup: PaperSetup = PAPER) -> list[PredictionRow]:
    """Predicted (linear and unscented) against Monte Carlo covariance along the section III-B
    line (9 N^2m^2) and the section V planned path (25 N^2m^2).
    """
    from .prediction import propagate_covariance
    from .statistics import line_angle

    arm = Arm.sr402dd()
    rows = []
    cases = (("line, 9 N^2m^2", reference_line(arm, setup), setup.noise_var_direction),
             ("planned, 25 N^2m^2", reference_plan(arm, setup), setup.noise_var_hitting))
    for name, trajectory, variance in cases:
        rollouts = monte_carlo(arm, trajectory, variance, trials, seed=seed, progress=False)
        linear = propagate_covariance(arm, trajectory, variance, method="linear")
        unscented = propagate_covariance(arm, trajectory, variance, method="unscented")
        times = np.round(np.arange(0.05, min(0.4, trajectory.duration) + 1e-9, 0.05), 3)
        for time, k in zip(times, trajectory.index_at(times)):
            mc_val, mc_vec = np.linalg.eigh(np.cov((rollouts.p[:, k] - trajectory.p[k]).T))
            lin_val, lin_vec = np.linalg.eigh(linear.covariance[k])
            uns_val, uns_vec = np.linalg.eigh(unscented.covariance[k])
            rows.append(PredictionRow(name, float(time), mc_val[-1], mc_val[0], lin_val[-1], lin_val[0],
                                      uns_val[-1], uns_val[0], float(line_angle(mc_vec[:, -1], lin_vec[:, -1])),
                                      float(line_angle(mc_vec[:, -1], uns_vec[:, -1]))))
    return rows


def format_prediction_rows(rows: list[PredictionRow]) -> str:
    """The validation table: variance ratios predicted / Monte Carlo and axis angles."""
    lines = [f"{'motion':20}{'t [s]':>6}{'MC major std':>14}{'major ratio':>13}{'minor ratio':>13}"
             f"{'major ratio':>13}{'minor ratio':>13}{'angle':>8}{'angle':>8}",
             f"{'':20}{'':>6}{'[mm]':>14}{'linear':>13}{'linear':>13}{'unscented':>13}{'unscented':>13}"
             f"{'lin':>8}{'uns':>8}"]
    for r in rows:
        lines.append(f"{r.motion:20}{r.time:6.2f}{1e3 * np.sqrt(r.mc_major):14.2f}{r.linear_major / r.mc_major:13.3f}"
                     f"{r.linear_minor / r.mc_minor:13.3f}{r.unscented_major / r.mc_major:13.3f}"
                     f"{r.unscented_minor / r.mc_minor:13.3f}{r.angle_linear:7.2f}°{r.angle_unscented:7.2f}°")
    return "\n".join(lines)


@dataclass(frozen=True)
class BattingPrediction:
    """Predicted against Monte Carlo batting average for one case."""

    case: str
    predicted_linear: float
    predicted_unscented: float
    monte_carlo: HitRate


def batting_prediction_cases(trials: int = 1000, seed: int = 0,
                             setup: PaperSetup = PAPER) -> list[BattingPrediction]:
    """Predicted and Monte Carlo batting averages: both motions of section V, and planned
    motions with other gains (cases of the gain sweep) and other noise levels.
    """
    from .planning import Gains
    from .prediction import predicted_hit_probability, propagate_covariance

    arm = Arm.sr402dd()
    after = TABLE_I.after
    cases: list[tuple[str, Trajectory, float]] = [
        ("section V planned (Table I)", reference_plan(arm, setup), setup.noise_var_hitting),
        ("section V straight line", reference_line(arm, setup), setup.noise_var_hitting),
    ]
    for k_s, k_h in ((0.0, 75.0), (10.0, 60.0), (10.0, 100.0), (20.0, 40.0), (0.0, 40.0)):
        gains = PlannerGains(Gains(k_s, k_h, 30.0), after)
        cases.append((f"planned k_s={k_s:g} k_h={k_h:g}", reference_plan(arm, setup, gains), setup.noise_var_hitting))
    cases.append(("section V planned, 100 N^2m^2", reference_plan(arm, setup), 100.0))
    cases.append(("straight line, 9 N^2m^2", reference_line(arm, setup), 9.0))
    out = []
    for name, trajectory, variance in cases:
        rollouts = monte_carlo(arm, trajectory, variance, trials, seed=seed, progress=False)
        predicted = [predicted_hit_probability(trajectory, propagate_covariance(arm, trajectory, variance, method=m),
                                               setup.ph, setup.hit_radius) for m in ("linear", "unscented")]
        out.append(BattingPrediction(name, predicted[0], predicted[1], rollouts.hit_rate(setup.ph, setup.hit_radius)))
    return out
