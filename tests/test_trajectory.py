"""Straight line (eq. 13), inverse kinematics, feed-forward torque, the Trajectory container."""

import numpy as np
import pytest

import sfcore
from sfcore.planning import minimum_jerk


def test_minimum_jerk_boundary_conditions():
    t, s, ds, dds = minimum_jerk(0.4, 1e-3)
    assert t.shape == (401,) and t[-1] == pytest.approx(0.4)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0)
    for d in (ds, dds):
        assert d[0] == pytest.approx(0, abs=1e-12) and d[-1] == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(np.gradient(s, t)[1:-1], ds[1:-1], atol=2e-3)
    assert np.all(np.diff(s) >= 0)


def test_line_is_straight_and_keeps_the_branch(line, sr402dd):
    p0, pf = np.array([0.22, 0.0]), np.array([0.31, 0.225])
    direction = (pf - p0) / np.linalg.norm(pf - p0)
    offsets = line.p - p0
    normal = offsets - np.outer(offsets @ direction, direction)
    assert np.abs(normal).max() < 1e-9
    np.testing.assert_allclose(line.p[-1], pf, atol=1e-9)
    assert np.all(line.q[:, 1] < 0)  # the theta2 < 0 branch of DESIGN.md
    np.testing.assert_allclose(line.q[0], [0.988, -1.977], atol=1e-3)


def test_line_velocity_and_acceleration_are_exact(line, sr402dd):
    t, s, ds, dds = minimum_jerk(0.4, 1e-3)
    delta = np.array([0.09, 0.225])
    for k in range(0, 401, 25):
        q, v, a = line.q[k], line.v[k], line.a[k]
        np.testing.assert_allclose(sr402dd.jacobian(q) @ v, ds[k] * delta, atol=1e-12)
        np.testing.assert_allclose(sr402dd.jacobian(q) @ a + sr402dd.jacobian_dot_v(q, v),
                                   dds[k] * delta, atol=1e-10)
    # and consistent with the sampled postures: the Hermite (corrected trapezoid) rule
    # q[k+1] - q[k] = dt (v[k] + v[k+1]) / 2 + dt^2 (a[k] - a[k+1]) / 12 + O(dt^5)
    dt = line.dt
    steps = 0.5 * dt * (line.v[1:] + line.v[:-1]) + dt**2 / 12 * (line.a[:-1] - line.a[1:])
    np.testing.assert_allclose(np.diff(line.q, axis=0), steps, atol=1e-10)


def test_torque_is_inverse_dynamics(line, sr402dd):
    for k in range(0, 401, 40):
        q, v, a = line.q[k], line.v[k], line.a[k]
        np.testing.assert_allclose(line.tau[k], sr402dd.mass(q) @ a + sr402dd.bias(q, v), atol=1e-10)


def test_midpoint_torque_option(sr402dd):
    mid = sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.31, 0.225], 0.4, torque_at="midpoint")
    at = sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.31, 0.225], 0.4)
    np.testing.assert_allclose(mid.tau[10], 0.5 * (at.tau[10] + at.tau[11]), atol=5e-3)
    with pytest.raises(sfcore.InvalidInputError, match="torque_at"):
        sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.31, 0.225], 0.4, torque_at="end")


def test_ik_residual_and_branch(sr402dd):
    q = sfcore.solve_ik(sr402dd, [0.25, 0.1], [1.0, -1.5])
    assert np.linalg.norm(sr402dd.position(q) - [0.25, 0.1]) < 1e-10
    assert q[1] < 0
    q_up = sfcore.solve_ik(sr402dd, [0.25, 0.1], [0.0, 1.5])
    assert q_up[1] > 0
    np.testing.assert_allclose(abs(q_up[1]), abs(q[1]), atol=1e-8)


def test_unreachable_sample_is_named(sr402dd):
    with pytest.raises(sfcore.UnreachableError, match="sample .* out of reach"):
        sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.5, 0.0], 0.4)


def test_ik_convergence_error(sr402dd):
    with pytest.raises(sfcore.exceptions.IKConvergenceError, match="residual"):
        sfcore.solve_ik(sr402dd, [0.1, 0.3], [1.0, -1.5], max_iter=2)


def test_bad_line_inputs(sr402dd):
    with pytest.raises(sfcore.InvalidInputError, match="whole multiple"):
        sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.31, 0.225], 0.4005)
    with pytest.raises(sfcore.InvalidInputError, match="p0"):
        sfcore.plan_straight_line(sr402dd, [0.22, np.nan], [0.31, 0.225], 0.4)
    with pytest.raises(sfcore.InvalidInputError, match="pf"):
        sfcore.plan_straight_line(sr402dd, [0.22, 0], [0.31, 0.225, 0.0], 0.4)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_redundant_line(name):
    arm = sfcore.Arm.from_example(name)
    p0 = arm.position(arm.q_home)
    pf = p0 + np.array([0.1, -0.1, 0.05])
    tr = sfcore.plan_straight_line(arm, p0, pf, 0.5, q_init=arm.q_home)
    s = minimum_jerk(0.5, 1e-3)[1]
    np.testing.assert_allclose(tr.p, p0 + np.outer(s, pf - p0), atol=1e-5)
    # q, v and a are mutually consistent (q is the integral of v)
    integral = np.cumsum(0.5 * tr.dt * (tr.v[1:] + tr.v[:-1]), axis=0)
    np.testing.assert_allclose(tr.q[1:] - tr.q[0], integral, atol=1e-5)
    np.testing.assert_allclose(tr.tau[100], arm.inverse_dynamics(tr.q[100], tr.v[100], tr.a[100]))


def test_save_and_load_roundtrip(line, tmp_path):
    path = line.save(tmp_path / "line.npz")
    back = sfcore.Trajectory.load(path)
    for name in ("t", "q", "v", "a", "tau", "p", "p_dot"):
        np.testing.assert_array_equal(getattr(back, name), getattr(line, name))
    assert back.dt == line.dt and back.source == "straight_line" and back.params == line.params
    np.testing.assert_array_equal(back.target, line.target)


def test_trajectory_validates_shapes(line):
    with pytest.raises(sfcore.InvalidInputError, match="tau"):
        line.replace(tau=line.tau[:-1])
    with pytest.raises(sfcore.InvalidInputError, match="outside"):
        line.index_at(0.5)




def test_a_line_says_it_passes_its_end_point_not_that_it_missed(sr402dd):
    """Issue 32: a straight line printed "no hit": its target is its end point, and it reaches it."""
    import sfcore

    line = sfcore.plan_straight_line(sr402dd, [0.22, 0.0], [0.31, 0.225], 0.4)
    assert "passes its end point at 0.400 s" in repr(line) and "no hit" not in repr(line)
