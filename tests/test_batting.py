"""The batting average (sfcore.batting): the Wilson interval against scipy, HitRate from miss distances."""

import warnings

import numpy as np
import pytest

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


def test_the_hit_radius_is_the_quantile_of_the_misses_with_an_interval_that_covers_it():
    """r95: 95 % of the trials pass within it. Its order-statistic interval covers the true
    quantile of exponential misses (-ln 0.05) in 95 % of 2000 repetitions, within sampling error."""
    from sfcore.batting import HitRadius

    rng = np.random.default_rng(1)
    true = -np.log(0.05)
    covered = [r.low <= true <= r.high for r in (HitRadius.from_misses(rng.exponential(size=400)) for _ in range(2000))]
    assert abs(np.mean(covered) - 0.95) < 0.015
    r = HitRadius.from_misses(np.arange(1.0, 101.0) * 1e-3)
    assert r.low <= r.radius <= r.high and abs(r.radius - np.quantile(np.arange(1.0, 101.0) * 1e-3, 0.95)) < 1e-15
    assert r.to_dict()["r95_mm"] == 1e3 * r.radius and len(r.to_dict()["r95_ci95_mm"]) == 2


def test_the_hit_radius_refuses_too_few_trials_and_a_share_outside_0_1():
    from sfcore.batting import HitRadius
    from sfcore.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match="at least 2 trials"):
        HitRadius.from_misses(np.array([0.1]))
    with pytest.raises(InvalidInputError, match="share"):
        HitRadius.from_misses(np.ones(10), share=1.0)


def test_a_hit_radius_among_diverged_trials_is_infinite_without_a_warning():
    """Trials that diverged count as infinite misses (`sampled_check.sampled_r95`): with more than
    5 % of them r95 is inf, not numpy's inf - inf = nan, which no candidate could be ranked below."""
    from sfcore.batting import HitRadius

    miss = np.concatenate([np.linspace(0.0, 1.0, 90), np.full(10, np.inf)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert HitRadius.from_misses(miss).radius == np.inf
    assert np.isfinite(HitRadius.from_misses(np.concatenate([np.linspace(0.0, 1.0, 99), [np.inf]])).radius)
