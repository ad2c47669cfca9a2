"""The speed-accuracy study: the batting average against the hit speed, under constant and under
signal-dependent torque noise.

On each arm (the SR-402DD, the UR5 and the Panda, their shipped configs) the hit time ``T`` is the
config's aligned hit's, and the mean speed ``v̄ = |ball - start| / T``. For each speed ratio ``r``
of `SPEED_RATIOS`:

- the aligned hit arrives at the ball at ``r v̄`` at ``T`` (`sfcore.planning.plan_aligned`,
  its direction predicted under the noise at hand): the family the optimised hit searches;
- the time-matched line passes the ball at ``r v̄`` (the min-jerk line through the ball, retimed:
  its speed at the ball is inversely proportional to its pass time).

Two noises: constant, of variance ``V`` (the one that makes the line at ``r = 1`` hit 40 %, by
the linear prediction), and signal-dependent with the same variance on the aligned hit at
``r = 1``, on average over the joints: a floor ``0.2 V`` and one ``c = sqrt(0.8 V / mean τ_rms²)``
(`sfcore.noise.SignalDependentNoise.matching`). Then the
optimised hit (`sfcore.planning.plan_optimised`, speeds up to 4 v̄) under each noise, whose
chosen speed is compared with the best of the grid. Each batting average is a Monte Carlo of the
same trials (seed 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import SfcoreError
from ..noise import SignalDependentNoise
from ..planning import plan_aligned, plan_optimised, retimed_line_in_reach
from ..prediction import predicted_hit_probability, propagate_covariance
from ..simulation import monte_carlo
from .scenario import Scenario

#: The arms and their shipped configs.
SPEED_ARMS = (("sr402dd", "paper_hitting"), ("ur5", "ur5_hitting"), ("panda", "panda_hitting"))
#: Speeds at the ball, in multiples of the mean speed.
SPEED_RATIOS = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)
#: The signal-dependent noise's floor, as a share of the variance at the mean speed.
FLOOR_SHARE = 0.2


def _line_at(scenario: Scenario, hit_time: float, speed: float, dt: float) -> Any:
    """The time-matched line whose speed at the ball is ``speed`` [m/s]."""
    base = scenario.time_matched_line(hit_time)
    k = int(np.argmin(np.linalg.norm(base.p - scenario.target, axis=1)))
    own = float(np.linalg.norm(base.p_dot[k]))
    pass_time = max(round(hit_time * own / speed / dt), 2) * dt
    return retimed_line_in_reach(scenario.arm, scenario.start, scenario.target, pass_time,
                                 stretch=scenario._stretch(), dt=dt, q_init=scenario.q0)


def _calibrated_variance(scenario: Scenario, line: Any, goal: float = 0.4) -> float:
    unit = propagate_covariance(scenario.arm, line, 1.0)
    low, high = -8.0, 8.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        scaled = type(unit)(unit.t, unit.mean, 10.0**middle * unit.covariance, unit.state_covariance, unit.method)
        rate = predicted_hit_probability(line, scaled, scenario.target, scenario.hit_radius)
        low, high = (middle, high) if rate > goal else (low, middle)
    return float(f"{10.0 ** (0.5 * (low + high)):.3g}")


def speed_accuracy(arms: Sequence[tuple[str, str]] = SPEED_ARMS, ratios: Sequence[float] = SPEED_RATIOS,
                   trials: int = 1000, optimised: bool = True, evaluations: int = 40) -> dict[str, Any]:
    """Run the study (see the module's text).

    Returns:
        ``{arm: {"variance", "torque_fraction", "mean_speed", "rows": [{"noise", "ratio", "speed",
        "aligned", "line"}], "optimised": {noise: {"ratio", "rate"}}}}``, each rate as
        ``[rate, low, high]``.
    """
    out: dict[str, Any] = {}
    for arm_name, config in arms:
        scenario = Scenario.load(config)
        arm, target, radius, dt = scenario.arm, scenario.target, scenario.hit_radius, scenario.config.simulation.dt
        hit_time = scenario.aligned_hit_time(scenario.config.motion("aligned"))
        mean_speed = float(np.linalg.norm(target - scenario.start)) / hit_time
        variance = _calibrated_variance(scenario, _line_at(scenario, hit_time, mean_speed, dt))
        reference = plan_aligned(arm, target, hit_time, q0=scenario.q0, speed=mean_speed, noise_variance=variance,
                                     dt=dt)
        # per joint: the same variance as the constant noise on every joint at the mean speed
        fraction = SignalDependentNoise.matching(variance, reference.tau, FLOOR_SHARE, per_joint=True).torque_fraction
        noises: dict[str, tuple[float, Any]] = {"constant": (variance, 0.0),
                                                "signal_dependent": (FLOOR_SHARE * variance, fraction)}
        rows = []
        for noise_name, (floor, c) in noises.items():
            model = None if noise_name == "constant" else SignalDependentNoise(floor, c, seed=0)
            for ratio in ratios:
                speed = ratio * mean_speed
                rates: dict[str, Any] = {}
                for name in ("aligned", "line"):
                    try:  # a fast arrival's follow-through can leave the workspace: that point is left out
                        motion = (plan_aligned(arm, target, hit_time, q0=scenario.q0, speed=speed,
                                                   noise_variance=floor, dt=dt, torque_fraction=c)
                                  if name == "aligned" else _line_at(scenario, hit_time, speed, dt))
                    except SfcoreError as exc:
                        rates[name], rates[f"{name}_error"] = None, f"{type(exc).__name__}: {exc}"
                        continue
                    rate = monte_carlo(arm, motion, floor, trials, seed=0, progress=False, noise=model).hit_rate(
                        target, radius)
                    rates[name] = [rate.rate, rate.low, rate.high]
                rows.append({"noise": noise_name, "ratio": ratio, "speed": speed, **rates})
        chosen = {}
        if optimised:
            for noise_name, (floor, c) in noises.items():
                model = None if noise_name == "constant" else SignalDependentNoise(floor, c, seed=0)
                best = plan_optimised(arm, target, hit_time, radius=radius, q0=scenario.q0, noise_variance=floor, dt=dt,
                                          max_speed_ratio=max(ratios), evaluations=evaluations, torque_fraction=c)
                rate = monte_carlo(arm, best, floor, trials, seed=0, progress=False, noise=model).hit_rate(target,
                                                                                                       radius)
                chosen[noise_name] = {"ratio": float(best.params["speed"]) / mean_speed,
                                      "rate": [rate.rate, rate.low, rate.high], "status": best.status}
        out[arm_name] = {"variance": variance, "torque_fraction": np.atleast_1d(fraction).tolist(),
                         "mean_speed": mean_speed, "hit_time": hit_time, "rows": rows, "optimised": chosen}
    return out


def format_speed_accuracy(study: dict[str, Any]) -> str:
    """One block per arm: each speed's aligned hit and line under both noises; the optimised hit's
    chosen speed against the grid's best.
    """
    lines = []
    for arm, s in study.items():
        lines.append(f"{arm}: mean speed {s['mean_speed']:.3f} m/s at t_h {s['hit_time']:.3f} s, constant variance "
                     f"{s['variance']:.3g} N^2 m^2, signal-dependent c = {np.round(s['torque_fraction'], 4).tolist()}")
        lines.append(f"  {'noise':17}{'x mean':>7}{'speed':>8}  {'aligned hit':22}{'line':22}")
        for r in s["rows"]:
            cells = ["out of reach" if x is None else f"{100 * x[0]:.1f} ({100 * x[1]:.1f}-{100 * x[2]:.1f})"
                     for x in (r["aligned"], r["line"])]
            lines.append(f"  {r['noise']:17}{r['ratio']:7.2f}{r['speed']:8.3f}  {cells[0]:22}{cells[1]:22}")
        for noise, o in s["optimised"].items():
            grid = [r for r in s["rows"] if r["noise"] == noise and r["aligned"] is not None]
            best = max(grid, key=lambda r: r["aligned"][0])
            lines.append(f"  optimised, {noise}: speed {o['ratio']:.2f} x mean, {100 * o['rate'][0]:.1f} % "
                         f"({100 * o['rate'][1]:.1f}-{100 * o['rate'][2]:.1f}); grid's best {best['ratio']:g} x at "
                         f"{100 * best['aligned'][0]:.1f} % ({100 * (o['rate'][0] - best['aligned'][0]):+.1f} points)")
    return "\n".join(lines)
