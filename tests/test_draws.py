"""The noise's compiled draws (sfcore.draws) are numpy's stream to the bit, for every way the
noise models read them (issue 33: every published number stays)."""

import numpy as np
import pytest

import sfcore
from sfcore.draws import block_draws
from sfcore.noise import SignalDependentNoise


def numpy_block(key, periods, n):
    return np.random.default_rng(key).standard_normal((64, periods, n))


@pytest.mark.parametrize("key", [[0, 0], [7, 3], [11, 2, 1], [2**31 + 5, 12345]])
def test_a_compiled_block_is_numpys_block_bit_for_bit(key):
    np.testing.assert_array_equal(block_draws(key, 399, 6), numpy_block(key, 399, 6))


def test_a_block_cut_short_is_the_start_of_the_whole_block():
    whole = numpy_block([5, 1], 17, 3)
    for rows in (1, 9, 63):
        np.testing.assert_array_equal(block_draws([5, 1], 17, 3, rows), whole[:rows])
    assert block_draws([5, 1], 17, 3, 0).shape == (0, 17, 3)


# four trial sets: one whole stream, part of one, scattered over three, and a run across two streams
TRIAL_SETS = [np.arange(64, 128), np.arange(70, 100), np.array([200, 3, 64, 65, 1, 130]), np.arange(30, 170)]


def numpy_by_trial(key, trials, periods, n):
    return np.stack([numpy_block([*key[:1], k // 64, *key[1:]], periods, n)[k % 64] for k in trials])


@pytest.mark.parametrize("trials", TRIAL_SETS)
def test_every_noise_model_reads_numpys_streams(trials):
    gaussian = sfcore.GaussianNoise([4.0, 0.25, 1.0], seed=7)
    std = np.sqrt([4.0, 0.25, 1.0])
    reference = numpy_by_trial([7], trials, 9, 3)
    draws, drawn_std = gaussian.standard_by_trial(trials, 9, 3)
    np.testing.assert_array_equal(draws, reference)
    np.testing.assert_array_equal(drawn_std, std)
    np.testing.assert_array_equal(gaussian.sample_by_period(trials, 9, 3), (reference * std).transpose(1, 0, 2))
    np.testing.assert_array_equal(gaussian.sample_by_period(trials, 9, 3, threads=1),
                                  (reference * std).transpose(1, 0, 2))

    signal = SignalDependentNoise(2.0, [0.1, 0.2, 0.3], seed=7)
    command = numpy_by_trial([7, 1], trials, 9, 3)
    np.testing.assert_array_equal(signal.command_standard_draws(trials, 9, 3)[0], command)
    np.testing.assert_array_equal(signal.scaled_draws(trials, 9, 3),
                                  (command * np.array([0.1, 0.2, 0.3])).transpose(1, 0, 2))
    np.testing.assert_array_equal(signal.standard_draws(trials, 9, 3)[0], numpy_by_trial([7], trials, 9, 3))
