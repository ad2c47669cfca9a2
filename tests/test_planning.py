"""The potential-field planner (eq. 14-18, Table I) and the section V hitting experiment."""

import numpy as np
import pytest
from conftest import PAPER

import sfcore
from sfcore.planning import Gains, PlannerGains, virtual_force
from sfcore.planning.potential_field import (
    STATUS_JOINT_LIMIT,
    STATUS_NOT_REACHED,
    STATUS_NOT_STOPPED,
)
from sfcore.robots import URDF_DIR


def test_force_terms_follow_eq_15_to_17():
    p, target = np.array([0.22, 0.0]), np.array([0.3, 0.2])
    p_dot = np.array([0.1, -0.2])
    u1 = np.array([0.6, 0.8])
    dist = np.linalg.norm(target - p)
    only_s = virtual_force(p, p_dot, target, u1, Gains(35, 0, 0))
    np.testing.assert_allclose(only_s, 35 * dist * np.sign(u1 @ (target - p)) * u1)
    only_s_flipped = virtual_force(p, p_dot, target, -u1, Gains(35, 0, 0))
    np.testing.assert_allclose(only_s_flipped, only_s)  # sgn makes f_s independent of u1's sign
    only_h = virtual_force(p, p_dot, target, u1, Gains(0, 75, 0))
    np.testing.assert_allclose(only_h, 75 * (target - p) / dist)
    np.testing.assert_allclose(np.linalg.norm(only_h), 75)  # constant magnitude, eq. (16)
    only_d = virtual_force(p, p_dot, target, u1, Gains(0, 0, 30))
    np.testing.assert_allclose(only_d, -30 * p_dot)
    total = virtual_force(p, p_dot, target, u1, Gains(35, 75, 30))
    np.testing.assert_allclose(total, only_s + only_h + only_d)  # eq. (14)


def test_sgn_of_zero_is_plus_one_and_goal_force_vanishes():
    p, target = np.zeros(2), np.array([1.0, 0.0])
    u1 = np.array([0.0, 1.0])  # normal to the goal direction
    np.testing.assert_allclose(virtual_force(p, np.zeros(2), target, u1, Gains(2, 0, 0)), [0, 2])
    np.testing.assert_allclose(virtual_force(target, np.ones(2), target, u1, Gains(2, 3, 4)), [-4, -4])


def test_negative_gain_is_rejected():
    with pytest.raises(sfcore.InvalidInputError, match="k_h"):
        Gains(1.0, -2.0, 3.0)


def test_torque_is_J_transpose_f(sr402dd, plan):
    gains = sfcore.TABLE_I
    hit = int(round(plan.hit_time / plan.dt))
    for k in (0, 50, hit - 1, hit, hit + 1, hit + 100):
        q, v = plan.q[k], plan.v[k]
        jac = sr402dd.jacobian(q)
        phase = gains.before if k < hit else gains.after
        u1 = sfcore.output_controllability(sr402dd, q).u1
        force = virtual_force(sr402dd.position(q), jac @ v, np.array(PAPER.ph), u1, phase)
        np.testing.assert_allclose(plan.tau[k], jac.T @ force, atol=1e-12)


def test_gain_switch_at_hit_time(sr402dd, plan):
    hit = int(round(plan.hit_time / plan.dt))
    assert np.linalg.norm(plan.p[hit] - PAPER.ph) < PAPER.ball_diameter / 2
    assert np.linalg.norm(plan.p[hit - 1] - PAPER.ph) >= PAPER.ball_diameter / 2
    jump = np.abs(plan.tau[hit] - plan.tau[hit - 1]).max()
    step = np.abs(np.diff(plan.tau[:hit], axis=0)).max()
    assert jump > 10 * step  # the visible discontinuity of Fig. 7b
    after = plan.tau[hit:-1]
    expected = np.stack([sr402dd.jacobian(q).T @ (-40.0 * pd) for q, pd in zip(plan.q[hit:-1], plan.p_dot[hit:-1])])
    np.testing.assert_allclose(after, expected, atol=1e-12)


def test_stop_rule(plan):
    speed = np.linalg.norm(plan.p_dot, axis=1)
    hit = int(round(plan.hit_time / plan.dt))
    assert speed[-1] < 0.005
    assert np.all(speed[hit + 1:-1] >= 0.005)


def test_reference_plan_hits_before_0_4_s_and_stops(plan):
    assert plan.status == "ok"
    assert plan.hit_time < 0.4
    assert plan.duration < 2.0
    assert plan.source == "potential_field"


def test_noise_free_playback_is_exact(sr402dd, plan):
    np.testing.assert_allclose(sfcore.playback(sr402dd, plan), plan.p, atol=1e-12)


def test_tangent_alignment(sr402dd, plan, line):
    planned_mean, _ = sfcore.mean_tangent_angle(sr402dd, plan)
    hit_line = line.t[np.argmin(np.linalg.norm(line.p - PAPER.ph, axis=1))]
    line_mean, _ = sfcore.mean_tangent_angle(sr402dd, line, until=hit_line)
    assert planned_mean <= 10.0
    assert line_mean >= 20.0


def test_batting_averages_reproduce_the_paper(section_v):
    planned, line = (section_v.monte_carlo(name, trials=1000) for name in ("planned", "straight_line"))
    target, radius = section_v.target, section_v.hit_radius
    assert planned.hit_rate(target, radius).rate >= 0.95
    assert line.hit_rate(target, radius).rate <= 0.50
    assert np.median(planned.miss_distance(target)) < np.median(line.miss_distance(target))


def test_status_not_reached(sr402dd):
    plan = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, time_limit=0.05)
    assert plan.status == STATUS_NOT_REACHED and plan.hit_time is None
    with pytest.raises(sfcore.PlanningError, match="not_reached"):
        sfcore.require_ok(plan)


def test_status_not_stopped(sr402dd):
    plan = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, time_limit=0.2)
    assert plan.status == STATUS_NOT_STOPPED and plan.hit_time is not None


def test_status_joint_limit(tmp_path):
    text = (URDF_DIR / "sr402dd.urdf").read_text().replace(
        '<limit lower="-3.14159" upper="3.14159" effort="50"', '<limit lower="-2.5" upper="-1.5" effort="50"')
    path = tmp_path / "tight.urdf"
    path.write_text(text)
    arm = sfcore.Arm.from_urdf(path, axes="xy", q_home=[0.988, -1.977])
    plan = sfcore.plan_potential_field(arm, PAPER.ph, start=PAPER.p0)
    assert plan.status == STATUS_JOINT_LIMIT
    assert plan.q[-1, 1] > -1.5


def test_unreachable_target(sr402dd):
    with pytest.raises(sfcore.UnreachableError, match="out of reach"):
        sfcore.plan_potential_field(sr402dd, [0.5, 0.0], start=PAPER.p0)


def test_bad_planner_inputs(sr402dd):
    with pytest.raises(sfcore.InvalidInputError, match="start"):
        sfcore.plan_potential_field(sr402dd, PAPER.ph)
    with pytest.raises(sfcore.InvalidInputError, match="target"):
        sfcore.plan_potential_field(sr402dd, [0.3, np.nan], start=PAPER.p0)
    with pytest.raises(sfcore.InvalidInputError, match="time_limit"):
        sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, time_limit=-1)


def test_custom_gains_change_the_path(sr402dd, plan):
    weak = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0,
                               gains=PlannerGains(Gains(0.0, 75.0, 30.0), Gains(0.0, 0.0, 40.0)))
    assert weak.status == "ok"
    assert sfcore.mean_tangent_angle(sr402dd, weak)[0] > sfcore.mean_tangent_angle(sr402dd, plan)[0]


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_3d_arm_hits_under_gravity(name):
    arm = sfcore.Arm.from_example(name)
    start = arm.position(arm.q_home)
    target = start + np.array([0.1, 0.15, -0.05])
    plan = sfcore.plan_potential_field(arm, target, q0=arm.q_home)
    assert plan.status == "ok"
    hit = int(round(plan.hit_time / plan.dt))
    assert np.linalg.norm(plan.p[hit] - target) < 0.005
    assert np.abs(arm.gravity(arm.q_home)).max() > 1.0  # gravity really acts
    # eq. (18) plus gravity compensation: tau = J^T f_p + g(q) at the start (at rest)
    q0 = plan.q[0]
    u1 = sfcore.output_controllability(arm, q0).u1
    force = virtual_force(arm.position(q0), np.zeros(3), target, u1, sfcore.TABLE_I.before)
    np.testing.assert_allclose(plan.tau[0], arm.jacobian(q0).T @ force + arm.gravity(q0), atol=1e-9)
    np.testing.assert_allclose(sfcore.playback(arm, plan), plan.p, atol=1e-9)


def test_retimed_line_passes_the_ball_when_asked(sr402dd):
    from sfcore.planning import retimed_line

    for pass_time in (0.1, 0.149, 0.2371):
        line = retimed_line(sr402dd, [0.22, 0.0], [0.30, 0.20], pass_time, stretch=1.125)
        closest = np.argmin(np.linalg.norm(line.p - [0.30, 0.20], axis=1))
        assert abs(line.t[closest] - pass_time) <= line.dt
        assert np.linalg.norm(line.p[closest] - [0.30, 0.20]) < 2e-3
    with pytest.raises(sfcore.InvalidInputError, match="stretch"):
        retimed_line(sr402dd, [0.22, 0.0], [0.30, 0.20], 0.1, stretch=0.9)


def test_the_propagated_direction_holds_the_noise_over_its_period(sr402dd):
    """The "propagated" direction models the noise as the simulator draws it: held for its
    period (here 5 ms), not a new sample every 1 ms control period."""
    every_step = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, direction="propagated")
    held = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, direction="propagated", noise_period=5e-3)
    assert held.params["noise_period"] == pytest.approx(5e-3) and every_step.params["noise_period"] == pytest.approx(1e-3)
    assert np.max(np.abs(held.q - every_step.q)) > 1e-9  # the period changes the direction, so the path
    with pytest.raises(sfcore.InvalidInputError, match="whole multiple"):
        sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, direction="propagated", noise_period=2.5e-3)


def test_under_computed_torque_the_field_follows_the_closed_loop(ur5):
    """Under computed torque every block of the closed loop's N, and its Gramian, is a multiple of
    J M^-1: the 'N' and 'gramian' fields coincide, and differ from the open loop's."""
    q0 = ur5.q_home
    target = ur5.position(q0) + np.array([0.10, 0.15, -0.05])
    ct = sfcore.ComputedTorque(frequency_hz=2.0)
    by_n = sfcore.plan_potential_field(ur5, target, q0=q0, direction="N", controller=ct, time_limit=0.3)
    by_gramian = sfcore.plan_potential_field(ur5, target, q0=q0, direction="gramian", controller=ct, time_limit=0.3)
    np.testing.assert_allclose(by_n.p, by_gramian.p, atol=1e-9)
    open_loop = sfcore.plan_potential_field(ur5, target, q0=q0, direction="N", time_limit=0.3)
    assert np.max(np.abs(open_loop.p - by_n.p)) > 1e-3


def test_the_compiled_path_follower_is_the_python_reference(monkeypatch):
    """The redundant arms' follower (sfcore.planning.follower) runs compiled; at a singular
    posture it hands the path to the same law in Python on Pinocchio with the SVD's pseudo-inverse.
    Both give the same line on the UR5 and the Panda, to 1e-12 rad."""
    from sfcore.planning import follower

    for name in ("ur5", "panda"):
        arm = sfcore.Arm.from_example(name)
        start = arm.position(arm.q_home)
        compiled = sfcore.plan_straight_line(arm, start, start + np.array([0.1, -0.08, 0.05]), 0.3, q_init=arm.q_home)
        with monkeypatch.context() as patched:
            patched.setattr(follower, "_follow", lambda *args: follower.SINGULAR)  # as at a singular posture
            reference = sfcore.plan_straight_line(arm, start, start + np.array([0.1, -0.08, 0.05]), 0.3,
                                             q_init=arm.q_home)
        assert np.abs(compiled.q - reference.q).max() < 1e-12 and np.abs(compiled.tau - reference.tau).max() < 1e-9


def test_the_compiled_law_refuses_a_singular_jacobian(sr402dd):
    """Stretched out (theta2 = 0) the planar arm's J has rank 1: J J^T is not positive definite."""
    from sfcore.planning.follower import _acceleration

    axes = np.array(sr402dd.axes_index, dtype=np.int64)
    out = np.empty(2)
    for q, regular in ((np.zeros(2), False), (np.array([0.0, 1.0]), True)):
        path = np.tile(sr402dd.position(q), (2, 1))
        assert _acceleration(0, 0.0, q, np.zeros(2), q, path, 0 * path, 0 * path, 10.0, 400.0, 40.0,
                             sr402dd.chain.arrays, axes, out) == regular
    assert np.linalg.matrix_rank(sr402dd.jacobian(np.zeros(2))) == 1


def test_the_planners_are_named_after_their_config_kinds_and_the_old_names_warn():
    """Issue 22: one pattern, plan_<kind> (`kind = "aligned"` plans with plan_aligned); 0.1.0's
    names still resolve, with a DeprecationWarning naming the new one."""
    from sfcore import planning
    from sfcore.runs.planners import PLANNERS

    for kind in PLANNERS:
        assert callable(getattr(planning, f"plan_{kind}")), kind
    for old, new in (("plan_hitting", "plan_potential_field"), ("plan_aligned_hit", "plan_aligned"),
                     ("plan_optimised_hit", "plan_optimised"), ("plan_windup_hit", "plan_windup")):
        with pytest.warns(DeprecationWarning, match=f"sfcore.planning.{new}"):
            assert getattr(planning, old) is getattr(planning, new)
    for old, new in (("plan_hitting", "plan_potential_field"), ("straight_line", "plan_straight_line")):
        with pytest.warns(DeprecationWarning, match=f"sfcore.{new}"):
            assert getattr(sfcore, old) is getattr(sfcore, new)


def test_the_compiled_covariance_step_is_the_step_jacobians(ur5, rng):
    """`_propagated` against `step_jacobian_from_derivatives` and numpy's products, feed-forward
    and closed by a gain: to rounding."""
    from sfcore.integration import step_jacobian_from_derivatives
    from sfcore.planning.potential_field import _propagated

    n, dt = ur5.n, 1e-3
    derivatives = ur5._forward_dynamics_derivatives(ur5.q_home, rng.normal(size=n), rng.normal(size=n))
    x = rng.normal(size=(3 * n, 3 * n))
    cov = x @ x.T
    gain = rng.normal(size=(n, 2 * n)) * 50
    for closing in (None, gain):
        step = step_jacobian_from_derivatives(*derivatives, dt)
        if closing is not None:
            step[:2 * n, :2 * n] -= step[:2 * n, 2 * n:] @ closing
        expected = step @ cov @ step.T
        got = _propagated(cov, *derivatives, dt, np.zeros((0, 2 * n)) if closing is None else closing)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_the_null_space_projector_is_the_pseudo_inverses(rng):
    """``I - Jᵀ (J Jᵀ)^-1 J`` by Cholesky against ``I - Jᵀ J^{+T}``, and at a singular ``J``."""
    from sfcore.planning.potential_field import _null_space_projector

    for _ in range(50):
        jac = rng.normal(size=(3, 7)) * 10 ** rng.uniform(-2, 1)
        np.testing.assert_allclose(_null_space_projector(jac), np.eye(7) - jac.T @ np.linalg.pinv(jac).T,
                                   rtol=0, atol=1e-12)
    jac[2] = jac[1]  # rank 2
    np.testing.assert_allclose(_null_space_projector(jac), np.eye(7) - jac.T @ np.linalg.pinv(jac).T,
                               rtol=0, atol=1e-12)
