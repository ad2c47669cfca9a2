"""Controllers (sfcore.control): the feedback inside the Monte Carlo loop and in the prediction.

Checked three ways: a closed form (the arm held by computed torque is a linear closed loop at a
fixed posture, whose covariance is the discrete Lyapunov recursion), cross-checks (zero gains give
the feed-forward numbers bit for bit; the prediction against Monte Carlo; the finite-horizon
Riccati gain against scipy's stationary one), and every bad input's named error.
"""

import dataclasses
import warnings

import numpy as np
import pytest
import scipy.linalg

import sfcore
from sfcore.control import LQR, PD, ComputedTorque, FeedForward, holding_trajectory, make_controller
from sfcore.linearization import closed_loop_step, riccati_gains
from sfcore.prediction import propagate_covariance


def lyapunov_recursion(mass, kp, kd, dt, variance, steps):
    """P_{k+1} = A P A^T + B W B^T of the double integrator under PD (semi-implicit Euler)."""
    n = mass.shape[0]
    eye = np.eye(n)
    m_inv = np.linalg.inv(mass)
    a = np.block([[eye - dt**2 * np.diag(kp), dt * eye - dt**2 * np.diag(kd)], [-dt * np.diag(kp), eye - dt * np.diag(kd)]])
    b = np.vstack([dt**2 * m_inv, dt * m_inv])
    cov = np.zeros((2 * n, 2 * n))
    out = [cov]
    for _ in range(steps):
        cov = a @ cov @ a.T + b @ np.diag(variance) @ b.T
        out.append(cov)
    return np.array(out)


def test_held_by_computed_torque_the_covariance_is_the_lyapunov_recursion(ur5):
    q0 = np.array([0.3, -1.2, 1.4, -0.6, 1.1, 0.2])
    hold = holding_trajectory(ur5, q0, 0.4)
    controller = ComputedTorque(frequency_hz=3.0, damping=0.7)
    variance = np.array([1.0, 2.0, 0.5, 0.1, 0.1, 0.05])
    predicted = propagate_covariance(ur5, hold, variance, controller=controller).state_covariance
    omega = 2 * np.pi * 3.0
    expected = lyapunov_recursion(ur5.mass(q0), np.full(6, omega**2), np.full(6, 1.4 * omega), hold.dt, variance,
                                  hold.n_samples - 1)
    assert np.max(np.abs(predicted - expected)) <= 1e-9 * np.max(np.abs(expected))
    # and the Monte Carlo of the same closed loop agrees with it
    rollouts = sfcore.monte_carlo(ur5, hold, variance, 2000, seed=3, controller=controller, record_q=True)
    sampled = np.var(rollouts.q[:, -1], axis=0)
    np.testing.assert_allclose(sampled, np.diag(expected[-1])[:6], rtol=0.15)


@dataclasses.dataclass(frozen=True)
class _GeneralComputedTorque(ComputedTorque):
    """Computed torque predicted as any closed loop (its own structure not used)."""

    def cancelled_error_gains(self, n, dt):
        return None


@pytest.mark.parametrize("period", [None, 0.005])
def test_computed_torques_own_recursion_is_the_general_closed_loops(ur5, period):
    """`computed_torque_covariance` (no ABA derivatives, the error's 2 x 2 step) against the general
    recursion over the ABA derivatives and the law's gains, on a motion with the actuator's
    signal-dependent noise: the same covariance to rounding."""
    from sfcore.runs.scenario import Scenario
    from sfcore.runs.which_motion import which_motion_config

    scenario = Scenario(which_motion_config("ur5", "xyz", 100, {"kind": "computed_torque", "frequency_hz": 5.0}))
    motion = scenario.plan("best_line")
    for noise in (dict(noise=scenario.noise), dict(noise_variance=np.linspace(0.5, 2.0, 6))):
        own = propagate_covariance(ur5, motion, period=period, controller=ComputedTorque(frequency_hz=5.0), **noise)
        general = propagate_covariance(ur5, motion, period=period, controller=_GeneralComputedTorque(frequency_hz=5.0),
                                       **noise)
        scale = np.abs(general.state_covariance).max()
        assert np.abs(own.state_covariance - general.state_covariance).max() <= 1e-12 * scale
        assert np.abs(own.covariance - general.covariance).max() <= 1e-11 * np.abs(general.covariance).max()


def test_an_unstable_computed_torque_is_still_refused_by_the_prediction(ur5):
    hold = holding_trajectory(ur5, np.array([0.3, -1.2, 1.4, -0.6, 1.1, 0.2]), 0.05)
    with pytest.raises(sfcore.UnstableControllerError, match="unstable"):  # 2 dt ω > 2 at 1 ms: the step diverges
        propagate_covariance(ur5, hold, 1.0, controller=ComputedTorque(frequency_hz=400.0))


def test_zero_gains_are_the_feed_forward_playback_bit_for_bit(sr402dd, plan):
    reference = sfcore.monte_carlo(sr402dd, plan, 25.0, 300, seed=0)
    assert np.array_equal(sfcore.monte_carlo(sr402dd, plan, 25.0, 300, seed=0, controller=FeedForward()).p,
                          reference.p)
    with pytest.warns(sfcore.ControllerWarning, match="unstable"):  # the arm alone is, at its start
        zero = sfcore.monte_carlo(sr402dd, plan, 25.0, 300, seed=0, controller=PD(kp=0, kd=0, allow_unstable=True))
    assert np.array_equal(zero.p, reference.p)
    open_loop = propagate_covariance(sr402dd, plan, 25.0).covariance
    with pytest.warns(sfcore.ControllerWarning):
        closed = propagate_covariance(sr402dd, plan, 25.0, controller=PD(kp=0, kd=0, allow_unstable=True)).covariance
    assert np.max(np.abs(closed - open_loop)) <= 1e-12 * np.max(np.abs(open_loop))


@pytest.mark.parametrize("controller", [
    PD(kp=[150.0, 12.0], kd=[20.0, 2.0]),
    ComputedTorque(frequency_hz=4.0, delay=0.003),
    LQR(state_weight=[1e4, 1e2], torque_weight=0.5),
])
def test_prediction_agrees_with_monte_carlo_under_feedback(sr402dd, plan, controller):
    rollouts = sfcore.monte_carlo(sr402dd, plan, 25.0, 3000, seed=0, controller=controller)
    predicted = propagate_covariance(sr402dd, plan, 25.0, controller=controller).covariance
    for k in (plan.n_samples // 3, plan.n_samples // 2, plan.n_samples - 1):
        sampled = np.cov(rollouts.p[:, k].T)
        major_s, major_p = np.linalg.eigvalsh(sampled)[-1], np.linalg.eigvalsh(predicted[k])[-1]
        assert abs(major_p / major_s - 1) < 0.15, (k, major_p, major_s)


def test_feedback_shrinks_the_error_and_is_deterministic(sr402dd, plan):
    controller = ComputedTorque(frequency_hz=5.0, delay=0.002)
    whole = sfcore.monte_carlo(sr402dd, plan, 25.0, 400, seed=0, controller=controller)
    chunked = sfcore.monte_carlo(sr402dd, plan, 25.0, 400, seed=0, controller=controller, chunk_size=150)
    assert np.array_equal(whole.p, chunked.p)
    split = sfcore.monte_carlo(sr402dd, plan, 25.0, 250, seed=0, controller=controller, first_trial=150)
    assert np.array_equal(split.p, whole.p[150:])
    one_thread = sfcore.monte_carlo(sfcore.Arm.sr402dd(num_threads=1), plan, 25.0, 400, seed=0, controller=controller)
    assert np.array_equal(one_thread.p, whole.p)
    open_loop = sfcore.monte_carlo(sr402dd, plan, 25.0, 400, seed=0)
    assert np.std(whole.p[:, -1], axis=0).max() < 0.2 * np.std(open_loop.p[:, -1], axis=0).max()
    assert whole.to_dict()["controller"]["kind"] == "computed_torque"


def test_rk4_and_pinocchio_under_feedback(sr402dd, plan):
    controller = LQR()
    compiled = sfcore.monte_carlo(sr402dd, plan, 25.0, 100, seed=0, controller=controller)
    reference = sfcore.monte_carlo(sr402dd, plan, 25.0, 100, seed=0, controller=controller, dynamics="pinocchio")
    assert np.max(np.abs(compiled.p - reference.p)) < 1e-12
    rk4 = sfcore.monte_carlo(sr402dd, plan, 25.0, 100, seed=0, controller=controller, integrator="rk4")
    # the same closed loop, another integrator: the same spread (the plan itself was made with Euler)
    np.testing.assert_allclose(np.std(rk4.p[:, -1], axis=0), np.std(compiled.p[:, -1], axis=0), rtol=0.1)


def test_saturation_is_counted_and_off_by_default(sr402dd, plan):
    controller = PD(kp=[150.0, 12.0], kd=[20.0, 2.0])
    free = sfcore.monte_carlo(sr402dd, plan, 25.0, 100, seed=0, controller=controller)
    assert free.saturated is None and free.saturated_fraction == 0.0
    wide = sfcore.monte_carlo(sr402dd, plan, 25.0, 100, seed=0, controller=PD(kp=[150.0, 12.0], kd=[20.0, 2.0],
                                                                               saturate=True))
    limits = sr402dd.effort_limits
    peak = np.abs(plan.tau).max(axis=0)
    if np.all(peak < limits):
        assert np.array_equal(wide.p, free.p) or wide.saturated.sum() > 0
    tight = sfcore.Arm.sr402dd()
    tight.model.effortLimit = 0.5 * peak  # the nominal itself needs more than this
    clipped = sfcore.monte_carlo(tight, plan, 25.0, 50, seed=0, controller=PD(kp=[150.0, 12.0], kd=[20.0, 2.0],
                                                                               saturate=True))
    assert clipped.saturated_fraction > 0.05
    assert "saturated" in repr(clipped)


def test_riccati_gain_converges_to_the_stationary_lqr():
    a = np.array([[1.0, 0.01], [0.02, 1.0]])
    b = np.array([[0.0], [0.01]])
    q, r = np.diag([10.0, 1.0]), np.array([[0.1]])
    gains = riccati_gains(np.repeat(a[None], 2000, axis=0), np.repeat(b[None], 2000, axis=0), q, r)
    cost = scipy.linalg.solve_discrete_are(a, b, q, r)
    stationary = np.linalg.solve(r + b.T @ cost @ b, b.T @ cost @ a)
    np.testing.assert_allclose(gains[0], stationary, rtol=1e-9)


def test_delayed_closed_loop_step_stacks_the_past():
    a, b, k = np.array([[1.0]]), np.array([[1.0]]), np.array([[0.5]])
    step = closed_loop_step(a, b, k, 2)
    np.testing.assert_array_equal(step, [[1.0, 0.0, -0.5], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def test_bad_controller_input_gets_a_named_error_before_work(sr402dd, plan):
    with pytest.raises(sfcore.InvalidInputError, match="pd kp"):
        PD(kp=-1.0, kd=1.0)
    with pytest.raises(sfcore.InvalidInputError, match="pd kd"):
        PD(kp=1.0, kd=float("nan"))
    with pytest.raises(sfcore.InvalidInputError, match="one per joint"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=PD(kp=[1.0, 2.0, 3.0], kd=1.0))
    with pytest.raises(sfcore.InvalidInputError, match="whole number of control periods"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=ComputedTorque(delay=0.0015))
    for long in (3.7, 1e308):  # 3.7 s: a stability check of 7400 stacked states ran for minutes; 1e308 overflowed
        with pytest.raises(sfcore.InvalidInputError, match="at most 100"):
            sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=PD(kp=1.0, kd=1.0, delay=long))
    with pytest.raises(sfcore.InvalidInputError, match="frequency_hz"):
        ComputedTorque(frequency_hz=float("inf"))
    with pytest.raises(sfcore.InvalidInputError, match="torque_weight"):
        LQR(torque_weight=0.0)
    with pytest.raises(sfcore.InvalidInputError, match="state_weight"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=LQR(state_weight=[1.0, 2.0, 3.0]))
    with pytest.raises(sfcore.InvalidInputError, match="no feedback to delay"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=FeedForward(delay=0.001))
    with pytest.raises(sfcore.InvalidInputError, match="controller kind"):
        make_controller("mpc")
    with pytest.raises(sfcore.InvalidInputError, match="takes"):
        make_controller("pd", frequency=3)
    with pytest.raises(sfcore.InvalidInputError, match="controller should be"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller="pd")
    with pytest.raises(sfcore.InvalidInputError, match="unscented"):
        propagate_covariance(sr402dd, plan, 25.0, method="unscented", controller=LQR())


def test_an_unstable_closed_loop_is_refused_with_its_eigenvalue_or_runs_with_a_warning(sr402dd, plan):
    stiff = PD(kp=[150.0, 12.0], kd=[3000.0, 200.0])  # kd dt / M >> 2: the Euler step blows up
    with pytest.raises(sfcore.UnstableControllerError, match=r"eigenvalue .*\|λ\| = "):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 10, controller=stiff)
    with pytest.raises(sfcore.UnstableControllerError):
        propagate_covariance(sr402dd, plan, 25.0, controller=stiff)
    with pytest.raises(sfcore.UnstableControllerError, match="delay"):  # a long delay destabilises a stiff loop
        ComputedTorque(frequency_hz=20.0, delay=0.03).check_at_rest(sr402dd, plan.q[0], plan.dt)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sfcore.monte_carlo(sr402dd, plan, 25.0, 4, controller=PD(kp=[150.0, 12.0], kd=[3000.0, 200.0],
                                                                  allow_unstable=True))
    assert any(issubclass(w.category, sfcore.ControllerWarning) for w in caught)


def test_pd_from_bandwidth_and_the_record(sr402dd, plan):
    pd = PD.from_bandwidth(sr402dd, plan.q[0], 2.0, damping=0.5)
    mass = np.diag(sr402dd.mass(plan.q[0]))
    np.testing.assert_allclose(pd.kp, mass * (4 * np.pi) ** 2)
    np.testing.assert_allclose(pd.kd, mass * 2 * 0.5 * 4 * np.pi)
    record = pd.to_dict()
    assert record["kind"] == "pd" and len(record["kp"]) == 2 and record["saturate"] is False
    assert ComputedTorque(frequency_hz=5).describe() == "computed_torque (5 Hz, damping 1)"


def test_the_closed_loop_at_rest_under_computed_torque_is_a_double_integrator_with_pd(ur5):
    from sfcore.controllability import output_controllability, output_gramian
    from sfcore.linearization import closed_loop, linearize

    q = np.array([0.3, -1.2, 1.4, -0.6, 1.1, 0.2])
    ct = ComputedTorque(frequency_hz=3.0, damping=0.8)
    lin = closed_loop(linearize(ur5, q), ct.rest_gain(ur5, q))
    omega, eye = 6 * np.pi, np.eye(6)
    expected = np.block([[np.zeros((6, 6)), eye], [-omega**2 * eye, -1.6 * omega * eye]])
    np.testing.assert_allclose(lin.A, expected, atol=1e-9 * omega**2)
    # every block C A_cl^k B is a multiple of J M^-1: u_N1 is J M^-1's top left singular vector
    u_jm = np.linalg.svd(ur5.jacobian(q) @ np.linalg.inv(ur5.mass(q)))[0][:, 0]
    assert abs(output_controllability(ur5, q, controller=ct).u1 @ u_jm) == pytest.approx(1.0, abs=1e-9)
    # a stable closed loop's Gramian tends to the continuous Lyapunov solution
    state = scipy.linalg.solve_continuous_lyapunov(lin.A, -lin.B @ lin.B.T)
    np.testing.assert_allclose(output_gramian(lin, 0.7), lin.C @ state @ lin.C.T, rtol=1e-6)  # tail e^-21


def test_rest_gains_of_pd_and_lqr(sr402dd):
    from sfcore.linearization import closed_loop, linearize

    q = np.array([0.988, -1.977])
    pd = PD(kp=[100.0, 10.0], kd=[10.0, 1.0])
    np.testing.assert_array_equal(pd.rest_gain(sr402dd, q), [[100, 0, 10, 0], [0, 10, 0, 1]])
    lqr = LQR.from_bandwidth(sr402dd, q, 3.0)
    loop = closed_loop(linearize(sr402dd, q), lqr.rest_gain(sr402dd, q))
    assert np.all(np.linalg.eigvals(loop.A).real < 0)  # LQR stabilises what gravity tips over
    assert np.all(FeedForward().rest_gain(sr402dd, q) == 0)


def test_computed_torque_in_one_aba_is_the_rnea_then_aba_loop(sr402dd, plan):
    """Without delay or saturation the loop computes a* + M^-1 delta (one ABA); with saturation on
    but never reached it commands the RNEA's torque and integrates it: the same closed loop.
    """
    fast = sfcore.monte_carlo(sr402dd, plan, 25.0, 200, seed=0, controller=ComputedTorque(frequency_hz=4.0))
    wide = sfcore.Arm.sr402dd()
    wide.model.effortLimit = np.full(2, 1e9)
    general = sfcore.monte_carlo(wide, plan, 25.0, 200, seed=0,
                                 controller=ComputedTorque(frequency_hz=4.0, saturate=True))
    assert general.saturated.sum() == 0
    assert np.max(np.abs(fast.p - general.p)) < 1e-12
    reference = sfcore.monte_carlo(sr402dd, plan, 25.0, 200, seed=0, controller=ComputedTorque(frequency_hz=4.0),
                                   dynamics="pinocchio")
    assert np.max(np.abs(fast.p - reference.p)) < 1e-12


def test_computed_torque_forgets_an_error_after_its_memory_on_a_moving_arm(ur5):
    """`ComputedTorque.memory_steps` is computed from the designed 2 x 2 error step alone; along
    a real UR5 motion the linearised closed loop's transition (the product of ``A_k - B_k K_k``,
    the arm's own terms cancelled), in the loop's units ``(e, ė / ω)``, falls below `FORGOTTEN`
    within that many steps, and not much sooner (the count is the least one for the designed
    step)."""
    from sfcore.controller import FORGOTTEN
    from sfcore.linearization import Linearisation
    from sfcore.planning import plan_straight_line

    ct = ComputedTorque(frequency_hz=5.0)
    memory = ct.memory_steps(1e-3)
    assert 700 < memory < 800  # (1 + ω t) e^{-ω t} ~ 1e-8 at ω t ~ 23, ω = 10 π
    start = ur5.position(ur5.q_home)
    line = plan_straight_line(ur5, start, start + np.array([0.2, 0.1, -0.1]), duration=1.2, q_init=ur5.q_home)
    steps = line.n_samples - 1
    lin = Linearisation.along(ur5, line.q[:steps], line.v[:steps], line.tau[:steps], line.dt)
    gains = ct.law(ur5, line, lin).gains
    units = np.diag(np.r_[np.ones(6), np.full(6, 10 * np.pi)])  # (e, ė / ω)
    transition = np.eye(12)
    norms = []
    for k in range(steps - 1, steps - 1 - memory, -1):  # back from the end: Φ(end, k)
        transition = transition @ (lin.A[k] - lin.B[k] @ gains[k])
        # every joint's block alike: the 2 x 2's 2-norm, at most its Frobenius norm
        norms.append(np.linalg.norm(np.linalg.solve(units, transition @ units), 2))
    assert norms[-1] < FORGOTTEN < norms[-60]
    assert ComputedTorque(frequency_hz=5.0, delay=2e-3).memory_steps(1e-3) is None  # the arm's terms stay
    for other in (PD(kp=10.0, kd=1.0), LQR(), FeedForward()):
        assert other.memory_steps(1e-3) is None
