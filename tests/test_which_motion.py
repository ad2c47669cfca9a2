"""Which motion to run (sfcore.runs.which_motion, issue 35): at physical noise, the best-timed line
against the aligned hit at its own best hit time, by r95 with its interval."""

import numpy as np
import pytest

from sfcore.runs.which_motion import WINDOW, format_which_motion, required_speed, which_motion_config


def test_each_arm_is_an_ordinary_config_at_physical_noise_with_the_motions_free_in_time():
    cfg = which_motion_config("sr402dd", "xy", 100)
    assert cfg.noise.kind == "actuator" and not hasattr(cfg.noise, "variance")  # the floor from the limits
    assert [m.kind for m in cfg.motions] == ["best_timed_line", "aligned", "best_motion"]
    assert all(m.hit_window == WINDOW for m in cfg.motions)
    assert all(getattr(m, "hit_speed", None) is None for m in cfg.motions)
    assert which_motion_config("sr402dd", "xy", 100).digest() == cfg.digest()  # resumable: the same config


def test_the_speed_study_holds_every_motion_to_the_suites_mean_speed_plus_or_minus_20_percent():
    low, high = required_speed("sr402dd", "xy")
    assert high / low == pytest.approx(1.5) and 0.5 * (low + high) == pytest.approx(np.hypot(0.08, 0.20) / 0.149)
    cfg = which_motion_config("sr402dd", "xy", 100, speed=True)
    line, aligned, best = cfg.motions
    assert line.hit_speed == best.hit_speed == pytest.approx((low, high)) and aligned.speed == pytest.approx(
        0.5 * (low + high))
    assert cfg.digest() != which_motion_config("sr402dd", "xy", 100).digest()


def _motion(r95, low, high, t=0.2, status="ok"):
    return {"status": status, "r95_mm": r95, "r95_ci95_mm": [low, high], "hit_time_s": t}


def test_the_table_says_where_the_direction_adds_and_where_the_best_motion_stands():
    rates = {"r50_mm": 1.5, "best_line": [0.5, 0.45, 0.55], "aligned": [0.7, 0.65, 0.75],
             "best_motion": [0.9, 0.88, 0.92], "predicted": {"best_motion": 0.893},
             "predicted_gaussian": {"best_motion": 0.612}}
    rows = [{"arm": "a", "n": 2, "at_r50": rates,
             "motions": {"best_line": _motion(2.0, 1.9, 2.1), "aligned": _motion(1.5, 1.4, 1.6),
                         "best_motion": _motion(1.0, 0.9, 1.1)}},
            {"arm": "b", "n": 6, "motions": {"best_line": _motion(2.0, 1.8, 2.2), "aligned": _motion(2.4, 2.2, 2.6),
                                              "best_motion": _motion(2.0, 1.8, 2.2)}},
            {"arm": "c", "error": "UnreachableError: out of reach"},
            {"arm": "d", "n": 6, "motions": {"best_line": _motion(9.0, 8.0, 10.0, status="over_limits"),
                                              "aligned": _motion(8.0, 7.0, 9.0), "best_motion": _motion(9, 8, 10)}}]
    text = format_which_motion(rows)
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "0.50 (0.43-0.58)" in text  # best over line, its range from the intervals' ends
    assert "0.67 (0.56-0.79)" in text  # best over the better of the others (the aligned hit here)
    assert "90.0 (88.0-92.0)" in text and "1.50" in text  # the batting averages where the line hits 50 %
    assert "89.3     61.2" in text  # the closest approach's prediction there, and the Gaussian's
    flat = " ".join(text.split())
    assert "direction adds on 1 arm" in flat and "no difference seen on 1 arm" in flat and "out of reach" in text
    assert "beats the others on 1 arm" in flat
    assert "the line past the limits at every hit time on 1 arm" in flat  # not the direction's win
    assert "9.00 (8.00-10.0)*" not in text and "9.00*" in text  # the line flagged, the best motion not
    assert "level with the others on 2 arms" in flat  # d held against the aligned hit only, within the limits
    assert "beats the line by 10 points or more, the intervals apart, with an r95 at most 0.8 times the " \
           "line's, on 1 of 1 arms" in flat


def test_the_command_takes_controller_keys_only_and_checks_them_before_work(capsys):
    from sfcore.runs.cli import main

    assert main(["which-motion", "--set", "noise.variance=4", "--out", "/tmp/never_written"]) == 1
    assert "takes controller keys only" in capsys.readouterr().err
    assert main(["which-motion", "--set", "controller.kind=nonsense", "--out", "/tmp/never_written"]) == 1
    assert "controller.kind" in capsys.readouterr().err


def test_a_controller_executes_every_motion():
    cfg = which_motion_config("sr402dd", "xy", 100, {"kind": "computed_torque", "frequency_hz": 5.0})
    assert cfg.controller.kind == "computed_torque" and cfg.controller.frequency_hz == 5.0


def test_the_widest_row_still_fits_100_columns():
    """Ratios of 100 and more, four-digit radii and the longest arm name."""
    rows = [{"arm": "talos_left_arm", "n": 7,
             "motions": {"best_line": _motion(1.0, 0.9, 1.1, t=1.513, status="over_limits"),
                         "aligned": _motion(0.5, 0.45, 0.55), "best_motion": _motion(1234.0, 1100.0, 1400.0)}}]
    text = format_which_motion(rows)
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "1234 (1000-1556)" in text and "2468 (2000-3111)" in text  # no decimals from 100 on
    past = {**rows[0]["motions"]["best_motion"], "status": "over_limits", "hit_time_s": 1.513}
    flagged = format_which_motion([{**rows[0], "motions": {**rows[0]["motions"], "best_motion": past,
                                                           "best_free": past}}])
    assert max(len(line) for line in flagged.splitlines()) <= 100
    assert " 1234 (1100-1400)*" in flagged  # the flag does not run into the hit time's column


def test_the_table_says_where_a_motion_comes_back_closer_than_its_first_pass():
    """The first pass (sfcore.rollouts.closest_approach with the contact radius): a motion whose
    trials pass once is said to, one that circles inside the ball is named with both r95s."""
    once = {**_motion(1.0, 0.9, 1.1), "first_pass_apart_trials": 0, "first_pass_r95_mm": 1.0}
    motions = {"best_line": once, "aligned": once, "best_motion": once}
    text = " ".join(format_which_motion([{"arm": "a", "n": 2, "motions": motions}]).split())
    assert "in all 3 motions each trial's first pass through the contact radius is its closest approach" in text
    lingers = {**_motion(0.04, 0.03, 0.05), "first_pass_apart_trials": 9100, "first_pass_r95_mm": 2.6}
    few = {**_motion(1.0, 0.9, 1.1), "first_pass_apart_trials": 2, "first_pass_r95_mm": 1.0}
    text = format_which_motion([{"arm": "a", "n": 2, "motions": {**motions, "best_motion": lingers}},
                                {"arm": "b", "n": 2, "motions": {**motions, "aligned": few}}])
    assert max(len(line) for line in text.splitlines()) <= 100
    flat = " ".join(text.split())
    assert "a best motion (9100 trials) 2.60 against 0.04 mm by r95" in flat
    assert "; and on 1 other motion a few trials come back closer, the r95 within its interval" in flat
    assert "b aligned" not in flat
    assert "first pass" not in format_which_motion([{"arm": "a", "n": 2, "motions": {  # files before version 4
        name: _motion(1.0, 0.9, 1.1) for name in motions}}])
