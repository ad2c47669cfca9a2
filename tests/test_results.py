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
    (tmp_path / "r" / "results.json").write_text("{")
    with pytest.raises(sfcore.SfcoreError, match="corrupt"):
        RunResults.load(tmp_path / "r")
