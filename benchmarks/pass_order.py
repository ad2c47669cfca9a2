"""The pass to first and to second order beside the trials, on a finished which-motion study's plans.

For each arm's best motion (and the one with its start free, if the study ran it): the predicted
r95 of the Gaussian across the path at the hit (`sfcore.gaussian_disc`, the first order, the best
motion's objective until session 18), of the pass to second order (`sfcore.passing.Pass`, its
objective since), the closest approach's (`sfcore.approach`, stored by the run) and the 10^4
trials', the speed at the ball [m/s], and the distance the pass would take to stop at its
deceleration over the spread along the path (``stop/along``: the second order does not see a pass
that stops short of a trial behind it, so a value under about 3 says its prediction is not to be
trusted). The hit state is read off the stored samples (central differences at the hit sample).

    python benchmarks/pass_order.py --study DIR [--speed] \\
        [--set controller.kind=computed_torque --set controller.frequency_hz=5]

The study's controller must be given again with ``--set``, as it was run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sfcore.gaussian_disc import across_path_basis, gaussian_radius
from sfcore.passing import Pass
from sfcore.planning.best_timed import euler_played
from sfcore.prediction import propagate_covariance
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import FREE, which_motion_config
from sfcore.trajectory import Trajectory


def _controller(pairs: list[str]) -> dict[str, object] | None:
    out: dict[str, object] = {}
    for pair in pairs:
        key, value = pair.split("=", 1)
        try:
            out[key.removeprefix("controller.")] = float(value)
        except ValueError:
            out[key.removeprefix("controller.")] = value
    return out or None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", required=True, type=Path)
    parser.add_argument("--speed", action="store_true", help="the study ran with --speed")
    parser.add_argument("--set", action="append", default=[], metavar="controller.KEY=VALUE")
    args = parser.parse_args()
    controller = _controller(args.set)
    print(f"{'arm':15s} {'motion':12s} {'first':>9s} {'second':>9s} {'closest':>9s} {'trials':>9s} {'speed':>7s} "
          f"{'stop/along':>10s}")
    for arm_name, axes in SUITE_ARMS:
        folder = args.study / arm_name
        if not (folder / "results.json").exists():
            continue
        scenario = Scenario(which_motion_config(arm_name, axes, 100, controller, speed=args.speed))
        arm = scenario.arm
        results = json.loads((folder / "results.json").read_text())["motions"]
        with np.load(folder / "arrays.npz") as arrays:
            stored = {name: (arrays[f"{name}.t"], arrays[f"{name}.q"]) for name in ("best_motion", FREE)
                      if f"{name}.q" in arrays}
        for name, (t, q) in stored.items():
            entry = results[name]
            dt, hit_time = float(t[1] - t[0]), float(entry["hit_time_s"])
            v, a, tau, p_dot = euler_played(arm, q, dt)
            trajectory = Trajectory(t=t, q=q, v=v, a=a, tau=tau, p=arm.position_batch(q), p_dot=p_dot, dt=dt,
                                    source=name, hit_time=hit_time, target=scenario.target)
            prediction = propagate_covariance(arm, trajectory, None, period=scenario.config.noise.period,
                                              controller=scenario.controller, noise=scenario.noise_model())
            k = min(int(np.floor(hit_time / dt + 1e-9)), len(t) - 2)
            q_h, v_h = q[k], (q[k + 1] - q[k - 1]) / (2 * dt)
            a_h = (q[k + 1] - 2 * q[k] + q[k - 1]) / dt**2
            jac = arm.jacobian(q_h)
            rates = np.block([[jac, np.zeros_like(jac)], [arm.velocity_jacobian(q_h, v_h), jac]])
            w = rates @ prediction.state_covariance[k] @ rates.T
            velocity = jac @ v_h
            basis = across_path_basis(velocity)
            first = gaussian_radius(basis.T @ w[:arm.m, :arm.m] @ basis)
            second = Pass(w, velocity, jac @ a_h + arm.jacobian_dot_v(q_h, v_h)).radius()
            closest = (entry.get("predicted_closest_approach") or {}).get("r95_mm", float("nan"))
            speed = float(np.linalg.norm(velocity))
            tangent = velocity / speed
            slowing = -float(tangent @ (jac @ a_h + arm.jacobian_dot_v(q_h, v_h)))
            along = float(np.sqrt(tangent @ w[:arm.m, :arm.m] @ tangent))
            stop = speed**2 / (2 * slowing) / along if slowing > 0 else float("inf")
            print(f"{arm_name:15s} {name:12s} {1e3 * first:9.3f} {1e3 * second:9.3f} {closest:9.3f} "
                  f"{entry['r95_mm']:9.3f} {speed:7.3f} {stop:10.3g}", flush=True)


if __name__ == "__main__":
    main()
