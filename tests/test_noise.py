"""Torque-noise models (sfcore.noise): per-trial streams independent of blocks and chunks, held noise."""

import numpy as np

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
