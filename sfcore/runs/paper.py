"""The paper's analyses and figures on the SR-402DD, from its two experiments as shipped configs.

``paper_error_direction`` is section III-B (the straight line under 9 N^2m^2, its error clouds
against ``u_N1``) and ``paper_hitting`` section V (the planned hit against the line through the
same ball, 25 N^2m^2). Everything here reads its numbers from those configs through
`Scenario`; nothing of the set-up is written twice. The set-up the
paper leaves open is fixed in ``docs/DESIGN.md``: l1 = l2 = 0.2 m, the θ2 < 0 branch, noise
resampled every 1 ms and held, a hit within (D_t + D_b) / 2 = 8 mm of the ball centre.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..approach import predict_hit
from ..batting import HitRate
from ..controllability import output_controllability_along
from ..display import vector
from ..model import Arm
from ..prediction import predicted_hit_probability, propagate_covariance
from ..statistics import line_angle
from ..trajectory import Trajectory
from .folders import check_output_folder
from .planners import PotentialFieldMotion
from .scenario import Scenario

#: The shipped configs of the paper's two experiments.
SECTION_III_B, SECTION_V = "paper_error_direction", "paper_hitting"


def section_iii_b(**kwargs: Any) -> Scenario:
    """Section III-B: the straight line under 9 N^2m^2 (``Scenario.load`` arguments pass on)."""
    return Scenario.load(SECTION_III_B, **kwargs)


def section_v(**kwargs: Any) -> Scenario:
    """Section V: the planned hit and the straight line under 25 N^2m^2."""
    return Scenario.load(SECTION_V, **kwargs)


def sample_times(scenario: Scenario | None = None) -> tuple[float, ...]:
    """The times of Figs. 3-4 [s] (section III-B's ``outputs.cloud_times``)."""
    return tuple((scenario or section_iii_b()).config.outputs.cloud_times)


# ---------------------------------------------------------------------------- singular directions
@dataclass(frozen=True)
class SingularDirections:
    """``u_N1`` and the singular values of N at a few times of a motion.

    Attributes:
        t: Times, shape ``(k,)`` [s]; p: end points ``(k, m)`` [m]; q: postures ``(k, n)``;
        u1: singular vectors ``(k, m)``; S: singular values ``(k, m)``.
    """

    t: np.ndarray
    p: np.ndarray
    q: np.ndarray
    u1: np.ndarray
    S: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly, units in the key names."""
        return {"t_s": self.t.tolist(), "p_m": self.p.tolist(), "q_rad": self.q.tolist(), "u1": self.u1.tolist(),
                "singular_values": self.S.tolist()}

    def format(self) -> str:
        """One line per time: t, p, q, u_N1, singular values."""
        lines = [f"{'t [s]':>6}  {'p [m]':>18}  {'q [rad]':>18}  {'u_N1':>18}  singular values"]
        for k in range(self.t.size):
            lines.append(f"{self.t[k]:6.3f}  {vector(self.p[k]):>18}  {vector(self.q[k]):>18}  "
                         f"{vector(self.u1[k]):>18}  {', '.join(_value(s) for s in self.S[k])}")
        return "\n".join(lines)


def _value(s: float) -> str:
    """A singular value in four decimals, or in powers of ten when that would hide it (an arm under
    gravity reaches 1e11: eq. (7)'s highest powers of M^-1 G).
    """
    return f"{s:.4f}" if 1e-3 <= abs(s) < 1e3 or s == 0 else f"{s:.4e}"


def singular_directions(arm: Arm, trajectory: Trajectory, times: Sequence[float]) -> SingularDirections:
    """``u_N1`` and the singular values of N at ``times`` [s] of a motion (nearest samples)."""
    idx = trajectory.index_at(np.asarray(times, dtype=float))
    path = output_controllability_along(arm, trajectory.q[idx])
    return SingularDirections(trajectory.t[idx], trajectory.p[idx], trajectory.q[idx], path.u1, path.S)


# ---------------------------------------------------------------------------- predicted against sampled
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


@dataclass(frozen=True)
class PredictionValidation:
    """The predicted (linear, unscented) against the Monte Carlo covariance along two motions."""

    rows: tuple[PredictionRow, ...]
    trials: int
    seed: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: one dict per row (variances [m^2], angles [deg])."""
        return {"trials": self.trials, "seed": self.seed, "rows": [dataclasses.asdict(r) for r in self.rows]}

    def format(self) -> str:
        """The validation table: variance ratios predicted / Monte Carlo and axis angles."""
        lines = [f"Predicted / Monte Carlo error covariance, SR-402DD, {self.trials} trials, seed {self.seed}",
                 "(ratios of variances along the principal axis and across it; angle between principal axes)",
                 f"{'motion':20}{'t [s]':>6}{'MC major std':>14}{'major ratio':>13}{'minor ratio':>13}"
                 f"{'major ratio':>13}{'minor ratio':>13}{'angle':>8}{'angle':>8}",
                 f"{'':20}{'':>6}{'[mm]':>14}{'linear':>13}{'linear':>13}{'unscented':>13}{'unscented':>13}"
                 f"{'lin':>8}{'uns':>8}"]
        for r in self.rows:
            lines.append(f"{r.motion:20}{r.time:6.2f}{1e3 * np.sqrt(r.mc_major):14.2f}"
                         f"{r.linear_major / r.mc_major:13.3f}{r.linear_minor / r.mc_minor:13.3f}"
                         f"{r.unscented_major / r.mc_major:13.3f}{r.unscented_minor / r.mc_minor:13.3f}"
                         f"{r.angle_linear:7.2f}°{r.angle_unscented:7.2f}°")
        return "\n".join(lines)


def prediction_validation(trials: int = 2000, seed: int = 0, progress: bool | None = False) -> PredictionValidation:
    """Predicted (linear and unscented) against Monte Carlo covariance along the section III-B
    line (9 N^2m^2) and the section V planned path (25 N^2m^2), every 0.05 s.
    """
    line, hit = section_iii_b(), section_v()
    rows = []
    cases = ((f"line, {line.noise_variance.max():g} N^2m^2", line, line.plan("straight_line")),
             (f"planned, {hit.noise_variance.max():g} N^2m^2", hit, hit.plan("planned")))
    for name, scenario, trajectory in cases:
        rollouts = scenario.monte_carlo(trajectory, trials=trials, seed=seed, progress=progress, label=name,
                                        keep="all")
        linear = propagate_covariance(scenario.arm, trajectory, scenario.noise_variance, method="linear")
        unscented = propagate_covariance(scenario.arm, trajectory, scenario.noise_variance, method="unscented")
        times = np.round(np.arange(0.05, min(0.4, trajectory.duration) + 1e-9, 0.05), 3)
        for time, k in zip(times, trajectory.index_at(times)):
            mc_val, mc_vec = np.linalg.eigh(np.cov((rollouts.p[:, k] - trajectory.p[k]).T))
            lin_val, lin_vec = np.linalg.eigh(linear.covariance[k])
            uns_val, uns_vec = np.linalg.eigh(unscented.covariance[k])
            rows.append(PredictionRow(name, float(time), mc_val[-1], mc_val[0], lin_val[-1], lin_val[0],
                                      uns_val[-1], uns_val[0], float(line_angle(mc_vec[:, -1], lin_vec[:, -1])),
                                      float(line_angle(mc_vec[:, -1], uns_vec[:, -1]))))
    return PredictionValidation(tuple(rows), trials, seed)


@dataclass(frozen=True)
class BattingPrediction:
    """Predicted against Monte Carlo batting average for one case."""

    case: str
    predicted_linear: float
    predicted_unscented: float
    monte_carlo: HitRate
    predicted_closest: float = float("nan")


@dataclass(frozen=True)
class BattingPredictions:
    """Predicted and Monte Carlo batting averages of several motions of the reference arm."""

    cases: tuple[BattingPrediction, ...]
    trials: int
    radius: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: one dict per case."""
        return {"trials": self.trials, "hit_radius_mm": 1e3 * self.radius,
                "cases": [{"case": c.case, "predicted_linear": c.predicted_linear,
                           "predicted_unscented": c.predicted_unscented, "predicted_closest": c.predicted_closest,
                           "monte_carlo": c.monte_carlo.to_dict()} for c in self.cases]}

    def format(self) -> str:
        """One line per case: predicted (the Gaussian at the hit sample of the linear and the
        unscented covariance, the closest approach) and the Monte Carlo batting average.
        """
        lines = [f"Predicted and Monte Carlo batting averages ({self.trials} trials, hit radius "
                 f"{1e3 * self.radius:g} mm)",
                 f"{'case':34}{'linear':>9}{'unscented':>11}{'closest':>9}  Monte Carlo"]
        for c in self.cases:
            lines.append(f"{c.case:34}{100 * c.predicted_linear:8.1f}%{100 * c.predicted_unscented:10.1f}%"
                         f"{100 * c.predicted_closest:8.1f}%  {c.monte_carlo}")
        return "\n".join(lines)


def batting_prediction_cases(trials: int = 1000, seed: int = 0, progress: bool | None = False) -> BattingPredictions:
    """Predicted and Monte Carlo batting averages: both motions of section V, planned motions
    with other gains (cases of the gain sweep), and other noise levels; predicted by the Gaussian
    at the hit sample (linear and unscented covariance) and by the closest approach.
    """
    hit = section_v()
    planned = hit.config.motion("planned", PotentialFieldMotion)
    cases: list[tuple[str, Trajectory, Any]] = [
        ("section V planned (Table I)", hit.plan("planned"), None),
        ("section V straight line", hit.plan("straight_line"), None),
    ]
    for k_s, k_h in ((0.0, 75.0), (10.0, 60.0), (10.0, 100.0), (20.0, 40.0), (0.0, 40.0)):
        variant = dataclasses.replace(planned, k_s=k_s, k_h=k_h, k_d=30.0)
        cases.append((f"planned k_s={k_s:g} k_h={k_h:g}", hit.plan_motion(variant), None))
    cases.append(("section V planned, 100 N^2m^2", hit.plan("planned"), 100.0))
    cases.append(("straight line, 9 N^2m^2", hit.plan("straight_line"), 9.0))
    out = []
    for name, trajectory, variance in cases:
        variance = hit.noise_variance if variance is None else variance
        rollouts = hit.monte_carlo(trajectory, trials=trials, noise_variance=variance, seed=seed, progress=progress,
                                label=name)
        predicted = [predicted_hit_probability(trajectory, propagate_covariance(hit.arm, trajectory, variance,
                                                                                method=m), hit.target, hit.hit_radius)
                     for m in ("linear", "unscented")]
        closest = predict_hit(hit.arm, trajectory, hit.target, variance, period=hit.config.noise.period, seed=seed)
        out.append(BattingPrediction(name, predicted[0], predicted[1], rollouts.hit_rate(hit.target, hit.hit_radius),
                                     closest.hit_probability(hit.hit_radius)))
    return BattingPredictions(tuple(out), trials, hit.hit_radius)


# ---------------------------------------------------------------------------- figures
def write_paper_figures(out_dir: str | Path, trials: int = 500, seed: int = 0, html: bool = True) -> list[Path]:
    """Write Figs. 3, 4, 6, 7, 8, the batting averages (PNG and SVG) and ``scene.html``.

    Args:
        out_dir: Folder to write into.
        trials: Monte Carlo trials for Figs. 4, 7, 8 and the batting averages.
        seed: Noise seed.
        html: Also export the meshcat scene of the planned motion.

    Returns:
        The files written.
    """
    from ..viz import (
        fig_batting_averages,
        fig_error_clouds,
        fig_loci_and_torque,
        fig_miss_distances,
        fig_singular_vectors,
        save,
        scene_for,
    )

    out = Path(out_dir)
    check_output_folder(out)  # before the Monte Carlo, not when the first figure is saved
    direction, hit = section_iii_b(), section_v()
    arm, line, plan = hit.arm, direction.plan("straight_line"), hit.plan("planned")
    times, radius, target = sample_times(direction), hit.hit_radius, hit.target
    written = []
    written += save(fig_singular_vectors(arm, line, (0.0, *times), "Fig. 3: singular vectors, straight line"),
                    out / "fig3_line_singular_vectors")
    clouds = direction.monte_carlo(line, trials=trials, seed=seed, keep="all")
    written += save(fig_error_clouds(arm, clouds, times, f"Fig. 4: error clouds ({trials} trials, "
                                     f"{direction.noise_variance.max():g} N²m²) and $u_{{N1}}$"),
                    out / "fig4_error_clouds")
    plan_times = np.linspace(0.0, plan.hit_time or plan.duration, 6)
    written += save(fig_singular_vectors(arm, plan, plan_times, "Fig. 6: planned motion and singular vectors"),
                    out / "fig6_planned_singular_vectors")
    runs = {name: hit.monte_carlo(name, trials=trials, seed=seed, keep="all") for name in ("planned", "straight_line")}
    variance = f"{hit.noise_variance.max():g} N²m²"
    written += save(fig_loci_and_torque(arm, runs["planned"], target, radius, f"Fig. 7: planned motion, {variance}"),
                    out / "fig7_planned_loci")
    written += save(fig_loci_and_torque(arm, runs["straight_line"], target, radius,
                                        f"Fig. 8: straight line, {variance}"), out / "fig8_line_loci")
    rates = {name: r.hit_rate(target, radius) for name, r in runs.items()}
    written += save(fig_batting_averages(rates, hit.config.reference.get("batting_average")), out / "batting_averages")
    written += save(fig_miss_distances(runs, target, radius), out / "miss_distances")
    if html:
        scene = scene_for(arm, plan, rollouts=runs["planned"], target=target, radius=radius)
        try:
            written.append(scene.save_html(out / "scene.html"))
        finally:
            scene.close()
    return written


def write_prediction_figures(out_dir: str | Path, trials: int = 2000, seed: int = 0) -> list[Path]:
    """Predicted ellipses over the sampled clouds for the section III-B line and the section V
    plan (PNG, SVG), and the planned motion's scene with the predicted ellipses (HTML).
    """
    from ..viz import fig_predicted_ellipses, save, scene_for

    out = Path(out_dir)
    check_output_folder(out)
    direction, hit = section_iii_b(), section_v()
    written: list[Path] = []
    cases = (("line", direction, direction.plan("straight_line"), sample_times(direction)),
             ("planned", hit, hit.plan("planned"), (0.08, 0.149, 0.2, 0.3, 0.4)))
    for name, scenario, trajectory, times in cases:
        rollouts = scenario.monte_carlo(trajectory, trials=trials, seed=seed, keep="all")
        predictions = {m: propagate_covariance(scenario.arm, trajectory, scenario.noise_variance, method=m)
                       for m in ("linear", "unscented")}
        fig = fig_predicted_ellipses(scenario.arm, rollouts, predictions, times,
                                     f"{name}, {scenario.noise_variance.max():g} N²m², {trials} trials: "
                                     "predicted vs sampled")
        written += save(fig, out / f"prediction_{name}")
        if name == "planned":
            scene = scene_for(scenario.arm, trajectory, target=scenario.target, radius=scenario.hit_radius)
            try:
                scene.add_error_ellipses(trajectory, predictions["unscented"].covariance, times)
                written.append(scene.save_html(out / "prediction_scene.html"))
            finally:
                scene.close()
    return written

