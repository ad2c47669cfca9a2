"""Which motion to run (sfcore.runs.which_motion, issue 35): at physical noise, the best-timed line
against the aligned hit at its own best hit time, by r95 with its interval."""

from sfcore.runs.which_motion import WINDOW, format_which_motion, which_motion_config


def test_each_arm_is_an_ordinary_config_at_physical_noise_with_both_motions_free_in_time():
    cfg = which_motion_config("sr402dd", "xy", 100)
    assert cfg.noise.kind == "actuator" and cfg.noise.variance is None
    assert [m.kind for m in cfg.motions] == ["best_timed_line", "aligned"]
    assert all(m.hit_window == WINDOW for m in cfg.motions)
    assert which_motion_config("sr402dd", "xy", 100).digest() == cfg.digest()  # resumable: the same config


def _motion(r95, low, high, t=0.2, over=0.5):
    return {"status": "ok", "r95_mm": r95, "r95_ci95_mm": [low, high], "hit_time_s": t, "peak_speed_over_limit": over}


def test_the_table_says_where_the_direction_adds_and_where_it_does_not():
    rows = [{"arm": "a", "n": 2, "motions": {"best_line": _motion(2.0, 1.9, 2.1), "aligned": _motion(1.0, 0.9, 1.1),
                                              "aligned_time_matched": _motion(2.5, 2.4, 2.6, over=1.2)}},
            {"arm": "b", "n": 6, "motions": {"best_line": _motion(2.0, 1.8, 2.2), "aligned": _motion(2.0, 1.8, 2.2),
                                              "aligned_time_matched": _motion(2.1, 2.0, 2.2)}},
            {"arm": "c", "error": "UnreachableError: out of reach"},
            {"arm": "d", "n": 6, "motions": {"best_line": {**_motion(9.0, 8.0, 10.0), "status": "over_limits"},
                                              "aligned": _motion(8.0, 7.0, 9.0), "aligned_time_matched": _motion(9, 8, 10)}}]
    text = format_which_motion(rows)
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "0.50 (0.43-0.58)" in text and "2.50!" in text  # the ratio's range; a baseline over its limits flagged
    assert "direction adds on 1 arm" in text and "no difference seen on 1 arm" in text and "out of reach" in text
    assert "no motion within the limits in the window on 1 arm" in " ".join(text.split())  # not the direction's win


def test_the_command_takes_controller_keys_only_and_checks_them_before_work(capsys):
    from sfcore.runs.cli import main

    assert main(["which-motion", "--set", "noise.variance=4", "--out", "/tmp/never_written"]) == 1
    assert "takes controller keys only" in capsys.readouterr().err
    assert main(["which-motion", "--set", "controller.kind=nonsense", "--out", "/tmp/never_written"]) == 1
    assert "controller.kind" in capsys.readouterr().err


def test_a_controller_executes_both_motions():
    cfg = which_motion_config("sr402dd", "xy", 100, {"kind": "computed_torque", "frequency_hz": 5.0})
    assert cfg.controller.kind == "computed_torque" and cfg.controller.frequency_hz == 5.0
