"""The batting average (sfcore.batting): the Wilson interval against scipy, HitRate from miss distances."""

import numpy as np

import sfcore
from sfcore import HitRate, wilson_interval


def test_wilson_interval_matches_scipy():
    from scipy.stats import binomtest

    for hits, trials in ((18, 50), (50, 50), (0, 7), (391, 1000)):
        ci = binomtest(hits, trials).proportion_ci(method="wilson")
        np.testing.assert_allclose(sfcore.wilson_interval(hits, trials), (ci.low, ci.high), atol=1e-9)


def test_hit_rate_from_miss_distances_and_its_dict():
    miss = np.array([0.001, 0.009, 0.0079, 0.02])
    rate = HitRate.from_misses(miss, 0.008)
    assert (rate.hits, rate.trials, rate.rate) == (2, 4, 0.5)
    assert (rate.low, rate.high) == wilson_interval(2, 4)
    assert rate.to_dict() == {"hits": 2, "trials": 4, "batting_average": 0.5, "ci95": [rate.low, rate.high]}
    assert rate.format() == str(rate) == "50.0 % (2/4, 95 % CI 15.0-85.0 %)"
