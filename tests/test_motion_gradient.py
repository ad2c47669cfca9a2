"""The adjoint gradient of the best motion's predicted r95 (sfcore.planning.motion_gradient)
against central differences of the prediction itself, and its forward pass against the
prediction's own covariance recursion.
"""

import numpy as np
import pytest

from sfcore import Arm, InvalidInputError
from sfcore.control import PD, ComputedTorque
from sfcore.covariance_adjoint import noise_forward
from sfcore.linearization import Linearisation
from sfcore.noise import SignalDependentNoise
from sfcore.planning import plan_best_motion, plan_best_timed_line
from sfcore.planning.motion_family import Layout, fit, joint_positions, joint_positions_at
from sfcore.planning.motion_gradient import gradients, r95_gradient
from sfcore.planning.motion_objective import MotionProblem, onto_ball
from sfcore.prediction import propagate_covariance


def _problem(arm, start, target, signal=True, period=1e-3, free_start=False, controller=None, window=(0.1, 0.8)):
    """A best-motion problem of the task and a decision of it: the best-timed line fitted into
    the family, onto the ball, its hit time moved off its control sample, its bumps bent."""
    noise = SignalDependentNoise.actuator(arm.effort_limits)
    variance = noise.per_joint(arm.n)
    line = plan_best_timed_line(arm, start, target, window, noise_variance=variance,
                                noise=noise if signal else None, period=period)
    layout = Layout(arm.n, 3, free_start=free_start)
    hit_index = int(round(line.params["hit_time"] / line.dt))
    problem = MotionProblem(arm, line.q[0], target, layout, 1e-3, variance, period, controller,
                            noise if signal else None, 0.95, None, 0.1 if free_start else None)
    x = fit(line, hit_index, layout)
    x[0] += 0.37e-3  # between two samples: the interpolation is smooth there
    x[1 + 3 * arm.n:1 + 3 * arm.n + 3 * arm.n] += 0.02  # the bumps away from the line's fit
    return problem, onto_ball(problem, x, target)


def _central_differences(problem, x, relative=1e-6):
    out = np.zeros(x.size)
    for i in range(x.size):
        h = relative * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        out[i] = (problem.compute(up)["r95"] - problem.compute(down)["r95"]) / (2 * h)
    return out


def _matches_differences(problem, x, rel=1e-9):
    """The adjoint's r95 and gradient against the prediction's own value and central differences;
    returns the gradient and the differences' largest entry."""
    r95, gradient = r95_gradient(problem, x)
    assert r95 == pytest.approx(problem.compute(x)["r95"], rel=rel)
    differences = _central_differences(problem, x)
    scale = np.abs(differences).max()
    np.testing.assert_allclose(gradient, differences, rtol=1e-4, atol=1e-6 * scale)
    return gradient, scale


@pytest.fixture(scope="module")
def planar():
    return Arm.from_example("sr402dd", axes="xy"), np.array([0.22, 0.0]), np.array([0.30, 0.20])


@pytest.fixture(scope="module")
def spatial(ur5):
    start = ur5.position(ur5.q_home)
    return ur5, start, start + np.array([0.15, 0.1, -0.05])


@pytest.mark.parametrize("signal, period", [(True, 1e-3), (False, 1e-3), (True, 5e-3)])
def test_the_adjoint_gradient_is_the_predictions_own_on_a_planar_arm(planar, signal, period):
    _matches_differences(*_problem(*planar, signal=signal, period=period), rel=1e-12)


def test_the_adjoint_gradient_is_the_predictions_own_on_a_spatial_arm_with_its_start_free(spatial):
    problem, x = _problem(*spatial, free_start=True)
    assert x.size == problem.layout.size  # the start's own posture among the variables
    gradient, scale = _matches_differences(problem, x)
    assert np.abs(gradient[problem.layout.brake_index + 1:]).max() > 1e-3 * scale  # the start matters


def test_the_adjoint_forward_pass_is_the_predictions_recursion(spatial):
    arm, *_ = spatial
    problem, x = _problem(*spatial, period=3e-3)
    t, q, v, a, tau, _ = problem.played(x)
    k = int(np.floor(x[0] / problem.dt))
    window = problem._motion(t, q, v, a, tau, x[0], 0, k + 2)
    expected = propagate_covariance(arm, window, problem.variance, period=3e-3, noise=problem.noise).state_covariance
    lin = Linearisation.along(arm, q[:k + 1], v[:k + 1], tau[:k + 1], problem.dt)
    noise_variance, fraction = problem.noise.floor_variance(arm.n), problem.noise.command_share(arm.n)
    gains = np.zeros((k + 1, arm.n, 2 * arm.n))
    _, hat, last, _ = noise_forward(lin.A, lin.B, gains, np.sqrt(noise_variance), fraction, tau[:k + 1], True, 3)
    found = np.concatenate([hat[:, :2 * arm.n, :2 * arm.n], last[None, :2 * arm.n, :2 * arm.n]])
    np.testing.assert_allclose(found, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("signal", [True, False])
def test_the_adjoint_gradient_under_computed_torque_is_the_predictions_own(spatial, signal):
    """Computed torque cancels the arm (`computed_torque_covariance`): its noise's command share
    follows the feedback torque's predicted variance, which the adjoint carries back too."""
    _matches_differences(*_problem(*spatial, signal=signal, period=5e-3, controller=ComputedTorque(frequency_hz=5.0)))


def test_the_adjoint_gradient_of_a_slow_hit_under_computed_torque_starts_where_the_loop_forgets(planar):
    problem, x = _problem(*planar, controller=ComputedTorque(frequency_hz=5.0), window=(1.2, 1.6))
    assert problem.window_start(int(x[0] / problem.dt)) > 0  # the objective's window starts late
    _matches_differences(problem, x)


def test_the_gradient_under_a_feedback_that_does_not_cancel_the_arm_is_left_to_the_differences(planar):
    arm, start, target = planar
    problem, x = _problem(arm, start, target, controller=PD(kp=50.0, kd=5.0))
    assert r95_gradient(problem, x) is None
    assert problem.gradient(x) is None and problem.differenced_gradients == 1


def test_the_plans_check_refuses_a_gradient_off_by_a_percent_along_it(planar, monkeypatch):
    """The check along one direction (`MotionProblem.gradient`) passes the adjoint's gradient and
    refuses one scaled by 1.01: its tolerance, 1e-3 of the terms' sizes along the direction, is
    what an error of a percent in the gradient exceeds."""
    from sfcore.planning import motion_objective

    problem, x = _problem(*planar)
    assert problem.gradient(x) is not None and problem.adjoint_gradients == 1
    exact = motion_objective.gradients
    monkeypatch.setattr(motion_objective, "gradients",
                        lambda *args: (lambda r95, grad, jac: (r95, 1.01 * grad, jac))(*exact(*args)))
    problem, x = _problem(*planar)
    assert problem.gradient(x) is None and problem.differenced_gradients == 1


def test_the_plan_checks_its_adjoint_gradients_and_counts_them(planar):
    arm, start, target = planar
    noise = SignalDependentNoise.actuator(arm.effort_limits)
    plan = plan_best_motion(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise,
                            iterations=6, check_trials=0)
    assert plan.params["gradients"]["adjoint"] > 0 and plan.params["gradients"]["differences"] == 0
    by_differences = plan_best_motion(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise,
                                      iterations=6, check_trials=0, gradient="differences")
    assert by_differences.params["gradients"] == {"adjoint": 0, "differences": 0}
    # the two descents differ in their last digits, not in where they get to
    assert plan.params["predicted_r95_m"] == pytest.approx(by_differences.params["predicted_r95_m"], rel=0.05)
    with pytest.raises(InvalidInputError, match="gradient should be one of"):
        plan_best_motion(arm, start, target, (0.1, 0.8), noise_variance=noise.per_joint(2), noise=noise,
                         gradient="adjoints")


def test_the_positions_at_some_samples_are_the_whole_motions_there(spatial):
    problem, x = _problem(*spatial)
    whole = joint_positions(problem.q0, x, problem.layout, problem.dt)[1]
    k = int(x[0] / problem.dt)
    for samples in (np.arange(k + 2), np.array([0, 3, k, k + 1, k + 5]), np.arange(k + 1, whole.shape[0])):
        np.testing.assert_allclose(joint_positions_at(problem.q0, x, problem.layout, problem.dt, samples),
                                   whole[samples], rtol=0, atol=1e-15)


@pytest.mark.parametrize("controller", [None, ComputedTorque(frequency_hz=5.0)])
def test_the_margins_jacobian_is_their_own_differences(spatial, controller):
    """Every constraint: the torque, speed and joint-limit peaks, the hit speed, the run-up."""
    problem, x = _problem(*spatial, free_start=True, controller=controller)
    problem.hit_speed = (0.1, 5.0)
    r95, by_r95, by_margins = gradients(problem, x)
    assert by_margins.shape == (problem.compute(x)["margins"].size, x.size)
    forward, backward = np.zeros_like(by_margins), np.zeros_like(by_margins)
    base = problem.compute(x)["margins"]
    for i in range(x.size):
        h = 1e-6 * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        forward[:, i] = (problem.compute(up)["margins"] - base) / h
        backward[:, i] = (base - problem.compute(down)["margins"]) / h
    differences = 0.5 * (forward + backward)
    scale = np.abs(differences).max(axis=1, keepdims=True) + 1e-12
    # where a peak is tied between two samples (a joint that barely moves) the margin has a kink,
    # its one-sided differences apart: no single slope to compare there
    smooth = np.abs(forward - backward) <= 1e-3 * (np.abs(differences) + 1e-3 * scale)
    assert smooth.mean() > 0.9
    # the reference differences second differences of the positions too: 1e-5 of a row is their rounding
    error = np.abs(by_margins - differences) / (1e-4 * np.abs(differences) + 1e-5 * scale)
    assert error[smooth].max() <= 1.0

    np.testing.assert_allclose(by_r95, r95_gradient(problem, x)[1], rtol=1e-12, atol=1e-15)
