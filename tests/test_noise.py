"""Torque-noise models (sfcore.noise): per-trial streams independent of blocks and chunks, held noise."""

import numpy as np
import pytest

import sfcore


def test_noise_of_a_trial_is_independent_of_blocks_and_chunks():
    noise = sfcore.GaussianNoise(4.0, seed=11)
    everything = noise.sample(np.arange(200), 5, 2)
    pieces = np.concatenate([noise.sample(np.arange(s, min(200, s + 37)), 5, 2) for s in range(0, 200, 37)])
    np.testing.assert_array_equal(everything, pieces)
    np.testing.assert_array_equal(everything[[150, 3, 64]], noise.sample(np.array([150, 3, 64]), 5, 2))
    assert len(np.unique(everything[:, 0, 0])) == 200  # no two trials share a stream


def test_noise_is_held_over_the_period():
    w = sfcore.GaussianNoise([9.0, 4.0], seed=1).sample(np.arange(2000), 3, 2)
    np.testing.assert_allclose(w.reshape(-1, 2).var(0), [9.0, 4.0], rtol=0.08)
    np.testing.assert_allclose(np.corrcoef(w[:, 0, 0], w[:, 0, 1])[0, 1], 0, atol=0.06)


def test_signal_dependent_noise_without_a_fraction_is_the_gaussian_bit_for_bit(sr402dd, plan):
    from sfcore.noise import SignalDependentNoise

    gaussian = sfcore.monte_carlo(sr402dd, plan, 25.0, 150, seed=4)
    quiet = sfcore.monte_carlo(sr402dd, plan, noise=SignalDependentNoise(25.0, 0.0, seed=4), trials=150)
    assert np.array_equal(gaussian.p, quiet.p)


def test_signal_dependent_noise_is_reproducible_per_trial_and_grows_with_the_torque(sr402dd, plan):
    from sfcore.noise import SignalDependentNoise

    noise = SignalDependentNoise(1.0, [0.2, 0.1], seed=2)
    whole = sfcore.monte_carlo(sr402dd, plan, noise=noise, trials=300, chunk_size=300)
    parts = sfcore.monte_carlo(sr402dd, plan, noise=noise, trials=300, chunk_size=70)
    late = sfcore.monte_carlo(sr402dd, plan, noise=noise, trials=100, first_trial=200)
    assert np.array_equal(whole.p, parts.p) and np.array_equal(whole.p[200:], late.p)
    draws = noise.scaled_draws(np.arange(5000), 1, 2)[0]  # c e1: zero mean, standard deviation c
    np.testing.assert_allclose(draws.std(axis=0), [0.2, 0.1], rtol=0.05)
    np.testing.assert_allclose(noise.variance_at(np.array([[10.0, -20.0]])), [[1.0 + 4.0, 1.0 + 4.0]])
    # without a floor the noise is proportional to c: twice c, twice the spread (the errors are small)
    runs = [sfcore.monte_carlo(sr402dd, plan, noise=SignalDependentNoise(0.0, c, seed=2), trials=300)
            for c in (0.05, 0.1)]
    np.testing.assert_allclose(np.std(runs[1].p[:, -1], axis=0) / np.std(runs[0].p[:, -1], axis=0), 2.0, rtol=0.05)


def test_the_prediction_follows_signal_dependent_noise(sr402dd, plan):
    """Feed-forward and under PD: the major variance at three times within 15 % of 3000 trials."""
    from sfcore.noise import SignalDependentNoise
    from sfcore.prediction import propagate_covariance

    noise = SignalDependentNoise(2.0, 0.3, seed=0)
    for controller in (None, sfcore.PD(kp=[150.0, 12.0], kd=[20.0, 2.0])):
        runs = sfcore.monte_carlo(sr402dd, plan, noise=noise, trials=3000, controller=controller)
        predicted = propagate_covariance(sr402dd, plan, 0.0, noise=noise, controller=controller).covariance
        for k in (plan.n_samples // 3, plan.n_samples // 2, plan.n_samples - 1):
            ratio = np.linalg.eigvalsh(predicted[k])[-1] / np.linalg.eigvalsh(np.cov(runs.p[:, k].T))[-1]
            assert abs(ratio - 1) < 0.15, (controller, k, ratio)


def test_bad_signal_dependent_noise_gets_a_named_error(sr402dd, plan):
    import pytest

    from sfcore.noise import SignalDependentNoise
    from sfcore.prediction import propagate_covariance

    for fraction in (-0.1, float("nan"), [[0.1]]):
        with pytest.raises(sfcore.InvalidInputError, match="torque_fraction"):
            SignalDependentNoise(1.0, fraction)
    with pytest.raises(sfcore.InvalidInputError, match="torque_fraction has 3 entries"):
        sfcore.monte_carlo(sr402dd, plan, noise=SignalDependentNoise(1.0, [0.1, 0.2, 0.3]), trials=2)
    with pytest.raises(sfcore.InvalidInputError, match="unscented"):
        propagate_covariance(sr402dd, plan, 1.0, method="unscented", noise=SignalDependentNoise(1.0, 0.1))
    with pytest.raises(sfcore.InvalidInputError, match="noise should be"):
        propagate_covariance(sr402dd, plan, 1.0, noise="loud")


def test_the_matching_signal_dependent_noise_has_the_variance_asked_at_the_torque():
    from sfcore.noise import SignalDependentNoise

    tau = np.array([[3.0, 0.1], [-4.0, 0.2]])
    noise = SignalDependentNoise.matching(10.0, tau, floor_share=0.25)
    assert noise.torque_fraction.shape == (1,)  # one coefficient of variation for every joint
    np.testing.assert_allclose(np.mean(noise.variance_at(tau)), 10.0)
    np.testing.assert_allclose(noise.per_joint(2), [2.5, 2.5])


@pytest.mark.parametrize("trials", [np.arange(64, 128), np.arange(70, 100), np.array([200, 3, 64, 65, 1, 130]),
                                    np.arange(30, 170)])
def test_draws_by_trial_times_std_are_the_samples_bit_for_bit(trials):
    noise = sfcore.GaussianNoise([4.0, 0.25, 1.0], seed=7)
    draws, std = noise.standard_by_trial(trials, 9, 3)
    assert draws.shape == (len(trials), 9, 3)
    assert np.array_equal(draws * std, noise.sample(trials, 9, 3))


def test_the_actuator_noise_is_a_share_of_each_effort_limit_plus_a_share_of_the_command():
    """Issue 35: physical noise from the URDF: sigma0_i = floor_share x effort_i, and c |tau|."""
    from sfcore.noise import ACTUATOR_FLOOR_SHARE, ACTUATOR_TORQUE_FRACTION, SignalDependentNoise

    ur5 = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
    noise = SignalDependentNoise.actuator(ur5, seed=3)
    np.testing.assert_allclose(noise.per_joint(6), (ACTUATOR_FLOOR_SHARE * ur5) ** 2)
    np.testing.assert_allclose(noise.fraction_per_joint(6), ACTUATOR_TORQUE_FRACTION)
    tau = np.array([100.0, 0.0, 0.0, 10.0, 0.0, 0.0])
    np.testing.assert_allclose(noise.variance_at(tau[None])[0], (0.01 * ur5) ** 2 + (0.05 * tau) ** 2)


def test_the_actuator_noise_refuses_an_arm_without_effort_limits():
    from sfcore.exceptions import InvalidInputError
    from sfcore.noise import SignalDependentNoise

    with pytest.raises(InvalidInputError, match="effort limit"):
        SignalDependentNoise.actuator(np.array([10.0, 0.0]))
