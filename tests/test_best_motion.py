"""The whole motion optimised for the hit (sfcore.planning.best_motion, issue 35): its family of
motions checked by closed forms and finite differences, the predicted r95 against its closed form
and sampling, and the planner against the best-timed line it starts from.
"""

import numpy as np
import pytest

from sfcore import Arm, InvalidInputError, UnreachableError
from sfcore.gaussian_disc import gaussian_radius
from sfcore.noise import SignalDependentNoise
from sfcore.planning import motion_family as mf
from sfcore.planning import plan_best_motion, plan_best_timed_line


def test_the_quintic_meets_its_six_end_conditions():
    rng = np.random.default_rng(0)
    y0, v0, a0, y1, v1, a1 = rng.normal(size=(6, 3))
    p, v, a = mf.hermite5(y0, v0, a0, y1, v1, a1, 0.7, np.array([0.0, 1.0]))
    np.testing.assert_allclose(p, [y0, y1], atol=1e-12)
    np.testing.assert_allclose(v, [v0, v1], atol=1e-12)
    np.testing.assert_allclose(a, [a0, a1], atol=1e-12)


def test_the_bumps_vanish_with_two_derivatives_at_both_ends_and_differentiate_right():
    coefficients = mf.bump_coefficients(4)
    b, db, ddb = mf.bumps(np.array([0.0, 1.0]), coefficients, 0.5)
    np.testing.assert_allclose(np.concatenate([b, db, ddb]), 0.0, atol=1e-12)
    tau = np.linspace(0.1, 0.9, 9)
    h, step = 0.5, 1e-5  # the power basis cancels to ~1e-14: a smaller step is rounding, not truncation
    b, db, ddb = mf.bumps(tau, coefficients, h)
    plus, minus = mf.bumps(tau + step, coefficients, h)[0], mf.bumps(tau - step, coefficients, h)[0]
    np.testing.assert_allclose(db, (plus - minus) / (2 * step * h), rtol=1e-6, atol=1e-8)
    plus, minus = mf.bumps(tau + step, coefficients, h)[1], mf.bumps(tau - step, coefficients, h)[1]
    np.testing.assert_allclose(ddb, (plus - minus) / (2 * step * h), rtol=1e-6, atol=1e-6)


def test_the_joint_motion_starts_at_rest_passes_the_hit_state_and_stops():
    layout = mf.Layout(2, 3)
    rng = np.random.default_rng(1)
    q0 = np.array([0.3, -0.4])
    x = np.concatenate([[0.25], [0.5, 0.2], [2.0, -1.0], [5.0, 3.0], 0.1 * rng.normal(size=6), [0.12]])
    t, q, v, a, hit_time = mf.joint_motion(q0, x, layout, 1e-3)
    k = int(round(hit_time / 1e-3))
    np.testing.assert_allclose(q[0], q0)
    np.testing.assert_allclose(v[0], 0.0, atol=1e-12)
    np.testing.assert_allclose([q[k], v[k], a[k]], [[0.5, 0.2], [2.0, -1.0], [5.0, 3.0]], atol=1e-12)
    np.testing.assert_allclose(v[-1], 0.0, atol=1e-12)  # at rest at the end of the brake
    np.testing.assert_allclose(q[-1], [0.5, 0.2] + np.array([2.0, -1.0]) * 0.12 / 2, atol=1e-12)
    # v and a are the time derivatives of q (central differences every 0.1 ms, on each side of
    # the hit, where the jerk may jump)
    t, q, v, a, _ = mf.joint_motion(q0, x, layout, 1e-4)
    k, step = int(round(hit_time / 1e-4)), 2e-4
    for first, last in ((1, k - 1), (k + 1, q.shape[0] - 2)):
        inner = slice(first, last)
        np.testing.assert_allclose(v[inner], (q[first + 1:last + 1] - q[first - 1:last - 1]) / step, atol=1e-5)
        np.testing.assert_allclose(a[inner], (v[first + 1:last + 1] - v[first - 1:last - 1]) / step, atol=1e-3)



def test_the_objectives_positions_are_the_joint_motions_to_the_bit():
    layout = mf.Layout(3, 2, free_start=True)
    rng = np.random.default_rng(2)
    x = np.concatenate([[0.31], rng.normal(size=9), 0.1 * rng.normal(size=6), [0.17], rng.normal(size=3)])
    t, q, _, _, hit_time = mf.joint_motion(np.zeros(3), x, layout, 1e-3)
    t_only, q_only, hit_only = mf.joint_positions(np.zeros(3), x, layout, 1e-3)
    assert np.array_equal(t, t_only) and np.array_equal(q, q_only) and hit_time == hit_only

@pytest.fixture(scope="module")
def planar_task():
    arm = Arm.from_example("sr402dd", axes="xy")
    start, target = np.array([0.22, 0.0]), np.array([0.30, 0.20])  # the paper's section V task
    q0 = None
    noise = SignalDependentNoise.actuator(arm.effort_limits)
    return arm, q0, start, target, noise


@pytest.fixture(scope="module")
def planar_plan(planar_task):
    arm, q0, start, target, noise = planar_task
    return plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                            iterations=30)


def test_the_best_motion_passes_the_ball_within_the_limits_and_beats_its_start(planar_task, planar_plan):
    arm, _, start, target, noise = planar_task
    motion = planar_plan
    assert motion.source == "best_motion" and motion.status == "ok"
    k = int(round(motion.hit_time / motion.dt))
    assert abs(k * motion.dt - motion.hit_time) < 1e-12  # the hit on a control sample
    assert np.linalg.norm(motion.p[k] - target) < 1e-6
    assert motion.params["peak_torque_over_limit"] <= 1.0 and motion.params["peak_speed_over_limit"] <= 1.0
    assert np.all(np.abs(motion.v[-1]) < 1e-9)  # it stops
    line = plan_best_timed_line(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise)
    # its start is the line fitted into its family: the same motion to within 1 % in r95
    assert motion.params["predicted_r95_line_m"] == pytest.approx(_r95(arm, line, target, noise), rel=0.01)
    # on this light horizontal arm the direction halves the miss (docs/which-motion.md)
    assert motion.params["predicted_r95_m"] < 0.8 * motion.params["predicted_r95_line_m"]


def _r95(arm, trajectory, target, noise):
    from sfcore.prediction import _normal_offset, propagate_covariance

    prediction = propagate_covariance(arm, trajectory, noise.per_joint(arm.n), noise=noise)
    return gaussian_radius(_normal_offset(trajectory, prediction, target)[1])


def test_the_predicted_r95_is_the_sampled_one(planar_task, planar_plan):
    """The objective is honest: 4000 Monte Carlo trials of the plan (saturation on, as the run
    does) have an r95 within 10 % of the predicted one."""
    from sfcore import monte_carlo
    from sfcore.batting import HitRadius
    from sfcore.control import FeedForward

    arm, _, _, target, noise = planar_task
    rollouts = monte_carlo(arm, planar_plan, trials=4000, noise=noise, controller=FeedForward(saturate=True))
    miss = rollouts.miss_distance(target)
    assert HitRadius.from_misses(miss).radius == pytest.approx(planar_plan.params["predicted_r95_m"], rel=0.1)


def test_the_sampled_check_returns_its_least_sampled_candidate_and_replays_it(planar_task, planar_plan):
    """The trials choose at the end (sfcore.planning.sampled_check): the plan is the candidate
    with the least sampled r95 of those played, the line among them, and its r95 is what the
    check's own trials of the returned motion give again (the same seed, the same motion)."""
    from sfcore import monte_carlo
    from sfcore.batting import HitRadius
    from sfcore.planning.sampled_check import CHECK_TRIALS

    arm, _, _, target, noise = planar_task
    record = planar_plan.params["sampled_check"]
    assert planar_plan.params["check_trials"] == CHECK_TRIALS and len(record) >= 2
    assert record[0]["origin"] == "best-timed line"
    least = min(r["sampled_r95_m"] for r in record)
    rollouts = monte_carlo(arm, planar_plan, trials=CHECK_TRIALS, noise=noise.replaced(seed=1))
    assert HitRadius.from_misses(rollouts.miss_distance(target)).radius == least
    assert least < record[0]["sampled_r95_m"]  # it beat the line, by its trials


def test_without_the_check_the_prediction_decides_and_one_trial_is_refused(planar_task, planar_plan):
    arm, q0, start, target, noise = planar_task
    plain = plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                             iterations=30, check_trials=0)
    assert plain.params["sampled_check"] == []
    assert plain.params["predicted_r95_m"] <= planar_plan.params["predicted_r95_m"] * (1 + 1e-12)
    with pytest.raises(InvalidInputError, match="check_trials"):
        plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=1.0, check_trials=1)


def test_a_required_speed_holds_at_the_ball(planar_task):
    arm, q0, start, target, noise = planar_task
    motion = plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                              hit_speed=(1.0, 1.2), iterations=20)
    assert 1.0 - 1e-6 <= motion.params["hit_speed_m_s"] <= 1.2 + 1e-6


def test_every_start_of_slsqp_has_its_hit_posture_on_the_ball(planar_task, monkeypatch):
    """The lines pass the ball between control samples, so the hit sample of a line fitted into
    the family is off the ball; SLSQP from there did not always close the last micrometre (the
    UR3's plan kept the line, docs/which-motion.md). Each start is put onto the ball first."""
    from sfcore.planning import best_motion

    arm, q0, start, target, noise = planar_task
    seen = []
    solve = best_motion._solve

    def spy(problem, x0, *args, **kwargs):
        seen.append(np.linalg.norm(arm.position(x0[1:1 + arm.n]) - target))
        return solve(problem, x0, *args, **kwargs)

    monkeypatch.setattr(best_motion, "_solve", spy)
    line = plan_best_timed_line(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise)
    k = int(round(line.params["hit_time"] / line.dt))
    assert np.linalg.norm(line.p[k] - target) > 1e-6  # the line's own hit sample is off the ball
    plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                     iterations=1)
    assert len(seen) >= 2 and max(seen) < 1e-9  # every start of every stage


def test_every_candidate_slsqp_tries_is_on_the_ball(planar_task, monkeypatch):
    """Each candidate's hit posture is projected onto the ball, not held there by an equality:
    SLSQP's steps along the equality's linearisation left the UR10's and the xArm7's candidates
    0.3 and 15 mm off it (benchmarks/slsqp_stages.py), so none passed and the line was kept."""
    from sfcore.planning.motion_objective import MotionProblem

    arm, q0, start, target, noise = planar_task
    off = []
    record = MotionProblem._record

    def spy(self, x, out):
        off.append(np.abs(out["at_ball"]).max())
        return record(self, x, out)

    monkeypatch.setattr(MotionProblem, "_record", spy)
    plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                     iterations=4)
    assert len(off) > 10 and max(off[1:]) < 1e-9  # the first: the line itself, as it was planned


def test_the_path_length_is_the_closed_form_and_continuous_in_the_hit_time():
    from sfcore.planning.motion_objective import path_length

    t = np.arange(11) * 0.1
    p = np.stack([2.0 * t**2, np.zeros_like(t)], axis=1)  # s(t) = t^2 along x
    assert path_length(p, 0.5, 0.1) == pytest.approx(2.0 * 0.5**2, rel=1e-12)
    assert path_length(p, 0.55, 0.1) == pytest.approx(2.0 * (0.25 + 0.5 * (0.36 - 0.25)), rel=1e-12)


def test_with_the_start_free_the_run_up_is_the_tasks_and_the_swing_is_a_start(planar_task, monkeypatch):
    from sfcore.planning import best_motion
    from sfcore.planning.motion_objective import path_length

    arm, q0, start, target, noise = planar_task
    counts = {}
    promising = best_motion._most_promising

    def spy(problem, starts, *args, **kwargs):
        counts[problem.layout.free_start] = len(starts)
        return promising(problem, starts, *args, **kwargs)

    monkeypatch.setattr(best_motion, "_most_promising", spy)
    kwargs = dict(q0=q0, noise_variance=noise.per_joint(2), noise=noise, iterations=10)
    fixed = plan_best_motion(arm, start, target, (0.1, 0.8), **kwargs)
    free = plan_best_motion(arm, start, target, (0.1, 0.8), free_start=True, **kwargs)
    assert counts[True] == counts[False] + 1  # the wind-up swing
    np.testing.assert_allclose(fixed.p[0], start, atol=1e-6)  # from the task's start
    run_up = path_length(free.p, free.params["hit_time"], free.dt)
    assert run_up >= np.linalg.norm(target - start) * (1 - 1e-3)
    assert free.status == "ok" and np.all(free.q >= arm.lower_limits) and np.all(free.q <= arm.upper_limits)
    assert np.linalg.norm(free.p[int(round(free.params["hit_time"] / free.dt))] - target) < 1e-6


def test_where_every_line_is_past_a_limit_the_aligned_hit_at_its_own_time_is_a_start(planar_task, monkeypatch):
    """The Kinova's line feed-forward is 0.11 rad past a joint limit at every hit time, and the
    search began only from motions the arm cannot run (session 22). Here the line is marked so,
    and the search gains one start: the aligned hit at its own best time, fitted into the family."""
    from sfcore.planning import best_motion
    from sfcore.planning.aligned import plan_aligned
    from sfcore.planning.best_timed import at_own_best_time

    arm, q0, start, target, noise = planar_task
    seen = {}
    promising = best_motion._most_promising

    def spy(problem, starts, *args, **kwargs):
        seen[len(seen)] = (len(starts), starts[-1])
        return promising(problem, starts, *args, **kwargs)

    monkeypatch.setattr(best_motion, "_most_promising", spy)
    kwargs = dict(q0=q0, noise_variance=noise.per_joint(2), noise=noise, iterations=5, check_trials=0)
    line = plan_best_timed_line(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise)
    plan_best_motion(arm, start, target, (0.1, 0.8), line=line, **kwargs)
    plan_best_motion(arm, start, target, (0.1, 0.8), line=line.replace(status="over_limits"), **kwargs)
    assert seen[1][0] == seen[0][0] + 1
    aligned = at_own_best_time(arm, lambda t: plan_aligned(arm, target, t, q0=line.q[0], noise_variance=noise.per_joint(2),
                                                           torque_fraction=noise.command_share(2)),
                               target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise)
    decision = seen[1][1]
    assert decision[0] == pytest.approx(aligned.params["hit_time_search"]["hit_time"], abs=1e-12)
    assert np.linalg.norm(arm.position(decision[1:3]) - target) < 1e-6  # its hit posture on the ball


def test_with_the_start_free_the_aligned_start_is_the_task_start_plans_to_the_bit(planar_task, monkeypatch):
    """The aligned hit's 13-time search cost 6.6 s of the Kinova's 41 s free plan, and the plan
    from the task's start had just run it with the same arguments (session 27). Given that plan,
    the free plan takes its aligned start from it: the same starts as searching again, bit for bit,
    and the search is not run."""
    from sfcore.planning import best_motion

    arm, q0, start, target, noise = planar_task
    seen, searched = {}, []
    promising, aligned_start = best_motion._most_promising, best_motion.aligned_start

    def spy(problem, starts, *args, **kwargs):
        seen[len(seen)] = [x.copy() for x in starts]
        return promising(problem, starts, *args, **kwargs)

    def counted(*args, **kwargs):
        searched.append(1)
        return aligned_start(*args, **kwargs)

    monkeypatch.setattr(best_motion, "_most_promising", spy)
    monkeypatch.setattr(best_motion, "aligned_start", counted)
    kwargs = dict(q0=q0, noise_variance=noise.per_joint(2), noise=noise, iterations=5, check_trials=0)
    line = plan_best_timed_line(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2),
                                noise=noise).replace(status="over_limits")
    fixed = plan_best_motion(arm, start, target, (0.1, 0.8), line=line, **kwargs)
    assert len(searched) == 1 and len(fixed.params["aligned_start"]) == 1
    plan_best_motion(arm, start, target, (0.1, 0.8), line=line, free_start=True, from_task_start=fixed, **kwargs)
    assert len(searched) == 1  # not searched again
    plan_best_motion(arm, start, target, (0.1, 0.8), line=line, free_start=True, **kwargs)  # searched
    assert len(searched) == 2
    reused, own = seen[1], seen[2]
    assert len(reused) == len(own) + 1  # the plan from the task's start, given only to the first
    for x, y in zip(reused, own):  # the line's, the earlier line's, the aligned hit's, the swing's
        np.testing.assert_array_equal(x, y)


def test_with_the_start_free_the_plan_from_the_tasks_start_is_a_start_and_never_beaten(planar_task, monkeypatch):
    """Under computed torque the free start was 1.19 and 1.90 times worse than the task's start
    on the UR3 and the Kinova (session 18): its starts did not include that plan. Given it, the
    free plan starts from it too, evaluated to the same r95, and ends no worse."""
    from sfcore.planning import best_motion

    arm, q0, start, target, noise = planar_task
    seen = {}
    promising = best_motion._most_promising

    def spy(problem, starts, *args, **kwargs):
        seen[problem.layout.free_start] = (len(starts), problem.evaluate(starts[-1])["r95"])
        return promising(problem, starts, *args, **kwargs)

    monkeypatch.setattr(best_motion, "_most_promising", spy)
    kwargs = dict(q0=q0, noise_variance=noise.per_joint(2), noise=noise, iterations=10)
    fixed = plan_best_motion(arm, start, target, (0.1, 0.8), **kwargs)
    free = plan_best_motion(arm, start, target, (0.1, 0.8), free_start=True, from_task_start=fixed, **kwargs)
    assert seen[True][0] == seen[False][0] + 2  # the wind-up swing and the plan from the task's start
    assert seen[True][1] == fixed.params["predicted_r95_m"]  # the same motion, to the bit
    assert free.params["predicted_r95_m"] <= fixed.params["predicted_r95_m"]
    assert len(free.params["decision"]) == len(fixed.params["decision"]) + arm.n
    with pytest.raises(InvalidInputError, match="from_task_start"):  # before any work
        plan_best_motion(arm, start, target, (0.1, 0.8), from_task_start=fixed, **kwargs)
    with pytest.raises(InvalidInputError, match="from_task_start"):
        plan_best_motion(arm, start, target, (0.1, 0.8), free_start=True, from_task_start=free, **kwargs)


def test_a_free_start_at_the_ball_is_refused_before_any_work(planar_task):
    arm, q0, _, target, _ = planar_task
    with pytest.raises(InvalidInputError, match="free_start"):
        plan_best_motion(arm, target, target, (0.1, 0.8), q0=q0, noise_variance=1.0, free_start=True)


@pytest.mark.parametrize("window", [(0.5, 0.2), (-0.1, 0.3), (0.0, 0.3), (0.2, float("nan"))])
def test_an_empty_or_negative_window_is_refused_before_any_work(planar_task, window):
    arm, q0, start, target, noise = planar_task
    with pytest.raises(InvalidInputError, match="hit window"):
        plan_best_motion(arm, start, target, window, q0=q0, noise_variance=1.0)


@pytest.mark.parametrize("workers", [0, -1, 1.5])
def test_a_bad_worker_count_is_refused_before_any_work(planar_task, workers):
    arm, q0, start, target, _ = planar_task
    with pytest.raises(InvalidInputError, match="workers"):
        plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=1.0, workers=workers)


@pytest.mark.parametrize("speed", [(1.2, 1.0), (-1.0, 1.0)])
def test_a_bad_speed_range_is_refused(planar_task, speed):
    arm, q0, start, target, _ = planar_task
    with pytest.raises(InvalidInputError, match="hit_speed"):
        plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=1.0, hit_speed=speed)


def test_a_speed_no_line_in_the_window_reaches_is_a_named_error(planar_task):
    arm, q0, start, target, _ = planar_task
    with pytest.raises(UnreachableError, match="m/s"):
        plan_best_motion(arm, start, target, (0.5, 0.8), q0=q0, noise_variance=1.0, hit_speed=(50.0, 60.0))


_PLAN_DIGEST = """
import hashlib, sys, numpy as np
from sfcore import Arm
from sfcore.control import ComputedTorque
from sfcore.noise import SignalDependentNoise
from sfcore.planning.best_motion import plan_best_motion
arm = Arm.from_example("sr402dd", axes="xy")
noise = SignalDependentNoise.actuator(arm.effort_limits)
controller = ComputedTorque(frequency_hz=5.0) if sys.argv[1] == "ct" else None
motion = plan_best_motion(arm, [0.22, 0.0], [0.30, 0.20], (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise,
                          controller=controller, iterations=4, workers=int(sys.argv[2]),
                          free_start=sys.argv[1] == "ff_free")
print(hashlib.sha1(motion.q.tobytes() + motion.tau.tobytes()).hexdigest(), motion.params["kept_the_line"])
"""


@pytest.mark.parametrize("controller", ["ff", "ct", "ff_free"])
def test_the_plan_is_the_same_to_the_bit_on_another_cpu_blas_kernel_and_thread_count(controller):
    """An optimiser amplifies a last bit into the plan (scipy's SLSQP ended 2 % apart in r95 on
    this task): the best motion's every step is in a fixed order, so another BLAS kernel and one
    thread give the same plan, bit for bit (feed-forward, with the start free too, and under
    computed torque); so does one process against two computing its gradients. The kernels are
    compiled there for a CPU without FMA or AVX2 (numba's Sandybridge target), and numpy's own
    SIMD kernels (its exp, einsum's sums) run at the baseline width (X86_V3 and V4 switched off):
    with FMA contraction allowed in the ABA and its derivatives, the plan with the start free
    differed there from the host's (session 18)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1",
           "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4", "NUMBA_CPU_NAME": "sandybridge", "NUMBA_CPU_FEATURES": ""}
    runs = [subprocess.run([sys.executable, "-c", _PLAN_DIGEST, controller, workers], env=e, capture_output=True,
                           text=True, check=True).stdout.split() for e, workers in ((env, "1"), (None, "2"))]
    assert runs[0] == runs[1]
    assert runs[0][1] == "False"  # it moved off its start, so the optimiser's own steps are compared too


def test_the_plan_is_retraced_exactly_without_noise_under_computed_torque(planar_task):
    """Sampled with the Euler step's own rates (`sfcore.integration.euler_rates`), the best motion
    passes the ball exactly in a noise-free playback under computed torque. With the quintic's
    rates the Panda's best motion missed by 0.26 mm beside an r95 of 0.1 mm, which the zero-mean
    prediction could not see."""
    from sfcore import monte_carlo
    from sfcore.control import ComputedTorque

    arm, q0, start, target, noise = planar_task
    controller = ComputedTorque(frequency_hz=5.0)
    motion = plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=noise.per_joint(2), noise=noise,
                              controller=controller, iterations=3)
    assert monte_carlo(arm, motion, trials=1, noise_variance=0.0, controller=controller).miss_distance(target)[0] < 1e-9


def test_slsqp_finds_a_constrained_minimum():
    """The fixed-order SLSQP on a closed form: the point of the unit disc on the line y = x / 2
    nearest to (2, 1) is (2, 1) / sqrt(5)."""
    from sfcore.planning.slsqp import minimise

    def values(y):
        return np.array([(y[0] - 2) ** 2 + (y[1] - 1) ** 2]), np.array([y[1] - y[0] / 2]), np.array([1 - y @ y])

    y = minimise(values, np.zeros(2), np.full(2, -5.0), np.full(2, 5.0), iterations=50)
    np.testing.assert_allclose(y, np.array([2.0, 1.0]) / np.sqrt(5.0), atol=1e-6)


def test_a_line_that_is_not_the_windows_best_timed_line_is_refused(planar_task, planar_plan):
    arm, q0, start, target, _ = planar_task
    with pytest.raises(InvalidInputError, match="best-timed line"):
        plan_best_motion(arm, start, target, (0.1, 0.8), q0=q0, noise_variance=1.0, line=planar_plan)


def test_the_gradient_workers_end_quietly_inside_a_run():
    """A run turns SIGTERM into KeyboardInterrupt (`interrupts_remembered`); the workers forked
    from it must not inherit that, or the pool's end prints a traceback per worker."""
    import subprocess
    import sys

    script = """
from sfcore.planning.gradient_workers import columns_in_parallel, compute_in_worker
from sfcore.runs.folders import interrupts_remembered

class Problem:
    pool = None
    def compute(self, x):
        return {"x": x}

problem = Problem()
with interrupts_remembered():
    for _ in range(3):
        with columns_in_parallel(problem, 2):
            assert [out["x"] for out in problem.pool.map(compute_in_worker, [1, 2, 3])] == [1, 2, 3]
print("done")
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "done", out.stderr
    assert "KeyboardInterrupt" not in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_under_computed_torque_the_objective_predicts_from_what_the_loop_remembers(planar_task):
    """A slow hit under computed torque at 5 Hz is predicted from `Controller.memory_steps`
    before it (0.76 s), not from the start: the same r95 as from the start, to rounding, for a
    hit at 1.5 s and for one before the memory runs out (then nothing is cut)."""
    from sfcore.control import ComputedTorque
    from sfcore.planning.motion_objective import MotionProblem
    from sfcore.planning.straight_line import retimed_line_in_reach

    arm, q0, start, target, noise = planar_task
    controller = ComputedTorque(frequency_hz=5.0)
    layout = mf.Layout(arm.n, 3)
    for hit_time in (1.5, 0.6):
        line = retimed_line_in_reach(arm, start, target, hit_time, dt=1e-3)
        x = mf.fit(line, int(round(hit_time / 1e-3)), layout)
        x[0] = hit_time
        problem = MotionProblem(arm, line.q[0], target, layout, 1e-3, noise.per_joint(2), 1e-3, controller, noise,
                                0.95, None)
        cut = problem.window_start(int(round(hit_time / 1e-3)))
        assert cut == (int(round(hit_time / 1e-3)) - controller.memory_steps(1e-3) if hit_time > 1 else 0)
        part = problem.compute(x)["r95"]
        problem.window_start = lambda k: 0  # the whole motion
        whole = problem.compute(x)["r95"]
        assert part == pytest.approx(whole, rel=1e-12)


@pytest.mark.parametrize("count", [1, -5])
def test_a_config_check_count_of_one_or_less_than_zero_is_refused_when_it_loads(count):
    from sfcore.runs.config import from_dict
    from sfcore.runs.errors import ConfigError

    raw = {"name": "c", "robot": {"example": "sr402dd", "axes": "xy"}, "task": {"start": [0.22, 0.0], "target": [0.3, 0.2]},
           "motions": {"best": {"kind": "best_motion", "check_trials": count}}, "noise": {"kind": "actuator"}}
    with pytest.raises(ConfigError, match="check_trials"):
        from_dict(raw)
    assert from_dict({**raw, "motions": {"best": {"kind": "best_motion", "check_trials": 0}}})
