"""The arm suite (sfcore.runs.suite): the calibration's target, the task's config, the table."""

from pathlib import Path

import pytest

from sfcore.prediction import predicted_hit_probability, propagate_covariance
from sfcore.runs.suite import SuiteResult, calibrate, format_suite


def test_calibration_puts_the_time_matched_line_at_forty_percent():
    """The calibrated noise makes the line hit 40 % of other trials than the calibration's own."""
    import sfcore
    from sfcore.runs import Scenario

    task = calibrate("sr402dd", "xy")
    scenario = Scenario(task.config(100))
    line = scenario.baseline("aligned", "time_matched")
    measured = sfcore.monte_carlo(scenario.arm, line, task.variance, 1000, seed=0).hit_rate(
        scenario.target, scenario.hit_radius)
    assert measured.low <= 0.4 + 0.03 and measured.high >= 0.4 - 0.03
    predicted = predicted_hit_probability(line, propagate_covariance(scenario.arm, line, task.variance),
                                          scenario.target, scenario.hit_radius)
    assert predicted == pytest.approx(0.4, abs=0.05)  # the prediction agrees on this arm
    assert scenario.config.motion("aligned").hit_time == task.hit_time


def test_the_table_names_an_arm_that_failed():
    text = SuiteResult(({"arm": "x", "error": "UnreachableError: no ball"},), folder=Path("r")).format()
    assert "UnreachableError: no ball" in text and "results in r/" in text
    assert format_suite([]).startswith("batting average")


def test_the_calibration_under_signal_dependent_noise_keeps_the_actuators_c():
    from sfcore.runs.suite import calibrate

    task = calibrate("sr402dd", "xy", sampled=False, noise={"kind": "signal_dependent", "torque_fraction": 0.05})
    config = task.config(100)
    assert config.noise.kind == "signal_dependent" and config.noise.torque_fraction == (0.05,)
    constant = calibrate("sr402dd", "xy", sampled=False)
    assert task.variance < constant.variance  # part of the 40 % is the torque's own noise
