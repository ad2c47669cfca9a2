"""A run's results (sfcore.runs.results): reading results.json back, what is refused, the printed table."""

import pytest

import sfcore
from sfcore.runs import RunResults


def test_load_results_of_an_unfinished_run(tmp_path):
    with pytest.raises(Exception, match="not a finished sfcore run"):
        RunResults.load(tmp_path)


def test_results_round_trip_and_print(tmp_path):
    from sfcore.runs import load_config, run_experiment

    cfg = load_config("paper_error_direction").with_overrides({"simulation.trials": 50})
    results = run_experiment(cfg, tmp_path / "r", progress=False)
    again = RunResults.load(tmp_path / "r")
    assert again == results.to_dict() and isinstance(again, RunResults)
    text = again.format()
    assert "straight_line" in text and "error clouds against u_N1" in text and "50 trials" in text
    assert all(line == line.rstrip() for line in text.splitlines())  # no trailing blanks after empty columns
    assert max(len(line) for line in text.splitlines()) <= 100  # issue 32: the shipped configs' tables fit
    (tmp_path / "r" / "results.json").write_text("{")
    with pytest.raises(sfcore.SfcoreError, match="corrupt"):
        RunResults.load(tmp_path / "r")


def _motion(**extra):
    m = {"kind": "aligned", "status": "not_stopped", "hit_time_s": 0.505, "stop_time_s": 1.788,
         "mean_tangent_angle_deg": 83.8, "predicted_mean_angle_to_tangent_deg": 3.4,
         "cloud_mean_angle_to_tangent_deg": 3.5, "cloud_angle_to_tangent_deg": 1.0, "normal_std_mm": [3.0, 4.0],
         "batting_average": 0.466, "batting_average_ci95": [0.42, 0.51], "predicted_batting_average": 0.645,
         "peak_torque_over_limit": 1.83, "start_m": [0.1, 0.2, 0.3], "saturated_fraction": 0.031}
    return m | extra


def _results(controller=None, noise_kind="signal_dependent"):
    return RunResults.from_dict({
        "name": "a_long_experiment_name", "robot": {"name": "ur5", "n": 6}, "trials": 2000, "hit_radius_mm": 8.0,
        "noise": {"variance_N2m2": [2.25, 2.25, 0.6, 0.08, 0.08, 0.08], "period_s": 0.001, "kind": noise_kind,
                  "torque_fraction": [0.05] * 6},
        "controller": controller or {"kind": "feedforward"}, "task_start_m": [0.4, 0.2, 0.3],
        "motions": {"a_motion_with_a_long_name": _motion(),
                    "a_motion_with_a_long_name_own_start": _motion(baseline="own_start", matched_to="x",
                                                                   difference_from_matched=0.123,
                                                                   difference_ci95=[0.05, 0.2]),
                    "failed": {"kind": "windup", "status": "error", "error": "UnreachableError: " + "far " * 60}},
    })


def test_the_table_fits_100_columns_and_says_what_the_run_was():
    """Issue 32: the table was 160 columns wide; a controller's run showed the open-loop angle (83.8
    deg for a cloud 3.5 deg off the path); the header of signal-dependent noise read like constant
    noise; a motion's start, its torque against the limits and the prediction were not shown."""
    text = _results({"kind": "pd", "frequency_hz": 2.0, "delay_s": 0.0}).format()
    assert max(len(line) for line in text.splitlines()) <= 100, text
    assert "signal-dependent" in text and "c = [0.05" in text and "controller: pd (frequency_hz = 2.0)" in text
    row = next(line for line in text.splitlines() if line.startswith("a_motion_with_a_long_name "))
    assert "3.4" in row and "83.8" not in row and "183 %!" in row  # the closed loop's angle, the torque flagged
    assert "64.5 %" in text and "46.6 % (42.0-51.0)" in text  # predicted beside sampled
    assert "starts at (0.100, 0.200, 0.300) m" in text and "saturated" in text and "3.1 %" in text
    assert "predicted closed-loop" in text and "far far" in text
    rows = [line for line in text.splitlines() if "not_stopped" in line or "own_start" in line
            or line.startswith("  line, same t_h and start")]
    starts = {line.index("not_stopped") for line in rows if "not_stopped" in line}
    assert len(starts) == 1  # the baseline's longer label does not shift its row


def test_feed_forward_shows_u_n1_s_angle_and_constant_noise_its_variance():
    text = _results(noise_kind="constant").format()
    assert "83.8" in text and "controller: feed-forward" in text and "noise: constant, variance [2.25" in text


def test_a_version_1_results_file_still_reads_and_prints(tmp_path):
    """Issue 31: results.json gained results_version = 2 (the noise per joint, the controller
    without its class's flags); a folder written before (version 1, as 6ab8550 wrote it, keys
    this version does not know kept) reads, prints and writes back unchanged."""
    import json

    old = _results({"kind": "pd", "looks_ahead": False, "delay": 0.0, "kp": 1.0}).to_dict()
    old["noise"]["torque_fraction"] = [0.05]  # as the config gave it
    old["a_key_of_another_version"] = {"x": 1}
    assert "results_version" not in old
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "results.json").write_text(json.dumps(old))
    again = RunResults.load(tmp_path / "r")
    assert again.results_version == 1 and again == old and json.loads(again.to_json()) == old
    assert "c = [0.05]" in again.format()
    with pytest.raises(sfcore.SfcoreError, match="incomplete"):
        RunResults.from_dict({"name": "x"})


def test_the_table_names_a_motion_whose_trials_come_back_closer_than_their_first_pass():
    once = {"r95_mm": 1.0, "r95_ci95_mm": [0.9, 1.1], "first_pass_r95_mm": 1.0, "first_pass_apart_trials": 0}
    back = {"r95_mm": 0.04, "r95_ci95_mm": [0.03, 0.05], "first_pass_r95_mm": 1.17, "first_pass_apart_trials": 9900}
    results = RunResults.from_dict({
        "name": "x", "robot": {"name": "sr402dd", "n": 2}, "trials": 10000, "hit_radius_mm": 8.0,
        "noise": {"variance_N2m2": [1.0, 1.0], "period_s": 0.001, "kind": "constant"},
        "controller": {"kind": "feedforward"}, "motions": {"line": _motion(**once), "field": _motion(**back)}})
    text = " ".join(results.format().split())
    assert "interval (its trials come back closer than where they struck the ball): field 1.17 mm (9900 trials)" in text
    assert "line 1" not in text.split("first pass")[1]
    assert max(len(line) for line in results.format().splitlines()) <= 100
