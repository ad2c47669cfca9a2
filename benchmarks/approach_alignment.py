"""How far can the approach itself be aligned? An experiment for issue 11, not a feature.

The aligned hit (`sfcore.planning.aligned`) puts the predicted error's principal axis along the
path at the ball; before the ball the angle stays 30-55 deg. Here the approach of that motion
gets one via point, half-way in time (position free, velocity the mean chord velocity), chosen
by Nelder-Mead (120 evaluations) to minimise the mean angle between the predicted principal axis
(linear propagation) and the tangent before the hit, plus twice the angle at the hit. It prints
both angles before and after, per arm.

Run: ``python benchmarks/approach_alignment.py`` (about 35 s per arm).
"""

import time

import numpy as np
from scipy.optimize import minimize

import sfcore
from sfcore.planning.aligned import _quintic, plan_aligned
from sfcore.planning.straight_line import follow_path
from sfcore.prediction import propagate_covariance
from sfcore.runs.arms import reachable_offset
from sfcore.statistics import line_angle


def path_with_via(p0, ball, direction, speed, hit_time, brake_time, dt, via):
    """Rest at p0, through ``via`` at half the hit time, ``speed * direction`` at the ball, rest."""
    zero = np.zeros_like(p0)
    n_hit = int(round(hit_time / dt))
    n1 = n_hit // 2
    n2, n_brake = n_hit - n1, int(round(brake_time / dt))
    v_via = (ball - p0) / hit_time
    t1 = np.arange(2 * n1 + 1) * dt / 2
    t2 = np.arange(1, 2 * n2 + 1) * dt / 2
    t3 = np.arange(1, 2 * n_brake + 1) * dt / 2
    pa, va, aa = _quintic(p0, zero, via, v_via, n1 * dt, t1)
    pb, vb, ab = _quintic(via, v_via, ball, speed * direction, n2 * dt, t2)
    stop = ball + speed * direction * n_brake * dt / 2
    pc, vc, ac = _quintic(ball, speed * direction, stop, zero, n_brake * dt, t3)
    t = np.concatenate([t1, n1 * dt + t2, n_hit * dt + t3])
    return t, np.vstack([pa, pb, pc]), np.vstack([va, vb, vc]), np.vstack([aa, ab, ac])


def angles(arm, q0, p0, ball, direction, speed, hit_time, brake_time, dt, via):
    """Mean predicted axis-to-tangent angle before the hit, and the angle at the hit [deg]."""
    t_fine, p, pd, pdd = path_with_via(p0, ball, direction, speed, hit_time, brake_time, dt, via)
    t, q, v, a, tau, ps, p_dot = follow_path(arm, t_fine, p, pd, pdd, q0)
    hit = int(round(hit_time / dt))
    motion = sfcore.Trajectory(t=t, q=q, v=v, a=a, tau=tau, p=ps, p_dot=p_dot, dt=dt, source="aligned",
                               status="ok", hit_time=hit * dt, target=ball)
    covariance = propagate_covariance(arm, motion, 1.0).covariance
    samples = np.arange(5, hit + 1)
    samples = samples[np.linalg.norm(p_dot[samples], axis=1) > 1e-3]
    angle = line_angle(np.linalg.eigh(covariance[samples])[1][:, :, -1], p_dot[samples])
    return float(np.mean(angle)), float(angle[-1])


def main() -> None:
    for name in ("ur5", "panda"):
        arm = sfcore.Arm.from_example(name)
        q0 = arm.q_home
        p0 = arm.position(q0)
        ball = p0 + reachable_offset(arm)
        hit_time, dt = 0.3, 1e-3
        base = plan_aligned(arm, ball, hit_time, q0=q0)
        direction, speed = np.array(base.params["direction"]), base.params["speed"]
        brake = base.params["brake_time"]
        middle = 0.5 * (p0 + ball)
        before, at_hit = angles(arm, q0, p0, ball, direction, speed, hit_time, brake, dt, middle)
        print(f"{name}: via at the midpoint: mean before the hit {before:.1f} deg, at the hit {at_hit:.1f} deg")

        def objective(x):
            try:
                mean, end = angles(arm, q0, p0, ball, direction, speed, hit_time, brake, dt, middle + x)
            except sfcore.SfcoreError:
                return 1e3
            return mean + 2 * end

        start = time.perf_counter()
        simplex = np.vstack([np.zeros(3), 0.08 * np.eye(3)])
        result = minimize(objective, np.zeros(3), method="Nelder-Mead",
                          options={"maxfev": 120, "initial_simplex": simplex})
        before, at_hit = angles(arm, q0, p0, ball, direction, speed, hit_time, brake, dt, middle + result.x)
        print(f"{name}: via moved by {np.round(result.x, 3)} m: mean before the hit {before:.1f} deg, at the hit "
              f"{at_hit:.1f} deg ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
