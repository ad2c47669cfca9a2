"""The feedback studies (sfcore.runs.feedback_study): the closed-loop prediction against Monte Carlo
re-run on the SR-402DD, and the bandwidth study's table and figure from a small run."""

import numpy as np
import pytest

from sfcore.runs.feedback_study import (
    VARIANCE_TOLERANCE,
    AgreementRow,
    bandwidth_study,
    format_bandwidth,
    prediction_agreement,
)


@pytest.fixture(scope="module")
def sr402dd_agreement():
    return prediction_agreement((("sr402dd", "paper_hitting", "planned"),), trials=1000, bandwidths=(2.0, 8.0))


def test_the_closed_loop_prediction_agrees_with_monte_carlo_on_the_line(sr402dd_agreement):
    rows = [r for r in sr402dd_agreement.rows if r.motion == "straight_line"]
    assert {r.controller.split()[0] for r in rows} == {"feedforward", "pd", "computed_torque", "lqr"}
    assert all(r.within for r in rows), sr402dd_agreement.format()


def test_the_covariance_on_the_planned_motion(sr402dd_agreement):
    """On the Table I plan the noise that a 90 % batting average takes bends the cloud: the linear
    prediction overestimates the major variance by 2-22 % (1000 trials; most under PD, as at 2000,
    see docs/results.md); the axis stays within a degree.
    """
    rows = [r for r in sr402dd_agreement.rows if r.motion == "planned"]
    assert all(abs(r.major_variance_ratio - 1) <= VARIANCE_TOLERANCE + 0.1 for r in rows), sr402dd_agreement.format()
    assert all(r.axis_angle_deg < 1.0 for r in rows)
    text = sr402dd_agreement.format()
    assert "cases within every tolerance" in text and text.count("\n") == len(sr402dd_agreement.rows) + 2


def test_a_row_without_distinct_axes_is_judged_without_its_axis():
    from sfcore.batting import HitRate

    rate = HitRate.from_misses(np.array([0.0] * 90 + [1.0] * 10), 0.5)
    row = AgreementRow("a", "m", "c", 1.0, 1.1, 40.0, 1.0, 0.9, rate)
    assert not row.axes_distinct and row.within
    assert not AgreementRow("a", "m", "c", 1.0, 2.0, 40.0, 1.0, 0.9, rate).within


def test_bandwidth_study_table_and_figure(tmp_path):
    from sfcore.viz import fig_bandwidth

    study = bandwidth_study(tmp_path, trials=100, arms=("sr402dd",), frequencies=(5.0,), progress=False)
    rows = study["arms"]["sr402dd"]
    assert [r["controller"] for r in rows] == ["feedforward", "computed_torque_5Hz"]
    assert all(0.3 <= r["line"][0] <= 0.5 for r in rows), rows  # each recalibrated to 40 % for its line
    assert (tmp_path / "computed_torque_5Hz" / "sr402dd" / "results.json").is_file()
    assert "computed_torque_5Hz" in format_bandwidth(study)
    fig = fig_bandwidth(study)
    assert len(fig.axes) == 1 and len(fig.axes[0].lines) >= 2


def test_the_prediction_agrees_under_signal_dependent_noise_on_the_line():
    table = prediction_agreement((("sr402dd", "paper_hitting", "planned"),), trials=1000, bandwidths=(2.0,),
                                 noise="signal_dependent")
    rows = [r for r in table.rows if r.motion == "straight_line"]
    assert len(rows) == 4 and all(r.within for r in rows), table.format()
    assert "signal_dependent noise" in table.format()
