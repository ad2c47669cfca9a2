"""The arm suite (sfcore.runs.suite): the calibration's target, the task's config, the table."""

from pathlib import Path

import pytest

import sfcore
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


def test_the_suites_tables_keep_their_columns_apart():
    """A status flag makes a cell wider than its column: the column widens, the next one stays apart."""
    cell = {"status": "not_stopped", "batting_average": 0.459, "batting_average_ci95": [0.428, 0.49],
            "difference_from_matched": 0.1, "difference_ci95": [0.0, 0.2], "cloud_angle_to_tangent_deg": 1.0,
            "cloud_mean_angle_to_tangent_deg": 2.0, "hit_time_s": 0.3}
    motions = {name: dict(cell) for name in ("planned", "planned_k_s_zero", "aligned", "optimised", "windup",
                                             "optimised_time_matched", "windup_own_start", "aligned_time_matched",
                                             "windup_time_matched")}
    text = format_suite([{"arm": "ur10", "n": 6, "variance": 4.85, "motions": motions}])
    row = text.splitlines()[2]
    assert "0.300 " in row and "[not_stopped]  45.9" in row  # t_h, then every cell two spaces apart


def test_the_suite_takes_any_loadable_arm_and_refuses_an_unknown_name_before_work():
    from sfcore.runs.suite import SUITE_ARMS, suite_arms

    assert suite_arms(None) == list(SUITE_ARMS)
    assert suite_arms(["ur5", "finger_edu"]) == [("ur5", "xyz"), ("finger_edu", "xyz")]
    assert suite_arms(["double_pendulum_simple"])[0][1] in ("xy", "xz", "yz")
    with pytest.raises(sfcore.exceptions.UnknownRobotError, match="nosuch"):
        suite_arms(["ur5", "nosuch"])


def test_a_motion_that_failed_is_one_cell_of_the_arms_row():
    """Issue 30: the arm's other motions keep their numbers; the failed one reads "error" and its
    message follows the tables."""
    from sfcore.runs.suite import format_suite

    ok = {"status": "ok", "batting_average": 0.5, "batting_average_ci95": [0.4, 0.6], "hit_time_s": 0.3,
          "cloud_angle_to_tangent_deg": 10.0, "cloud_mean_angle_to_tangent_deg": 12.0}
    line = dict(ok, difference_from_matched=0.1, difference_ci95=[0.0, 0.2])
    rows = [{"arm": "ur5_robot", "n": 6, "variance": 1.0,
             "motions": {"planned": ok, "windup": {"kind": "windup", "status": "error",
                                                   "error": "UnreachableError: its joints run away at t = 0.3145 s"},
                         "optimised": ok, "optimised_time_matched": line}}]
    text = format_suite(rows)
    assert "50.0 (40.0-60.0)" in text and "error" in text.splitlines()[1 + 1]
    assert "ur5_robot windup: UnreachableError: its joints run away" in text
