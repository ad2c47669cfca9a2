"""Gain tuning (sfcore.runs.tuning): the search's answer, its parallel evaluation, its bad input."""

from pathlib import Path

import pytest

import sfcore
from sfcore.runs import load_config, tune_gains

CONFIG = Path(__file__).parent.parent / "configs" / "paper_hitting.toml"


def test_the_answer_does_not_depend_on_the_number_of_worker_processes():
    cfg = load_config(CONFIG).with_overrides({"noise.variance": [100.0, 100.0]})
    serial = tune_gains(cfg, generations=1, population=2, method="linear", trials=50, workers=1)
    parallel = tune_gains(cfg, generations=1, population=2, method="linear", trials=50, workers=2)
    assert serial.tuned == parallel.tuned
    assert serial.evaluations == parallel.evaluations == 2 * 8  # Sobol rounds a population of 6 up to 8
    assert serial.predicted_tuned >= serial.predicted_baseline


@pytest.mark.parametrize("bad", [{"workers": 0}, {"workers": True}, {"generations": 0}, {"population": -1}])
def test_bad_search_settings_are_refused_before_any_work(bad):
    with pytest.raises(sfcore.InvalidInputError):
        tune_gains(load_config(CONFIG), **bad)


def test_tuning_improves_the_predicted_batting_average(tmp_path):
    from pathlib import Path

    from sfcore.runs import load_config, tune_gains

    cfg = load_config(Path(__file__).parent.parent / "configs" / "paper_hitting.toml").with_overrides(
        {"noise.variance": [100.0, 100.0]})
    result = tune_gains(cfg, generations=2, population=3, method="linear", trials=300)
    assert result.predicted_tuned >= result.predicted_baseline
    assert result.confirmed_tuned.rate >= result.confirmed_baseline.rate - 0.02
    assert "tuned" in result.format()
