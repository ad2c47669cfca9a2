"""The feedback studies (sfcore.runs.feedback_study): the closed-loop prediction against Monte Carlo
re-run on the SR-402DD, and the bandwidth study's table and figure from a small run."""

import numpy as np
import pytest

from sfcore.runs.feedback_study import (
    AgreementRow,
    AgreementTable,
    bandwidth_study,
    format_bandwidth,
    prediction_agreement,
)


@pytest.fixture(scope="module")
def sr402dd_agreement():
    return prediction_agreement((("sr402dd", "paper_hitting", "planned"),), trials=2000, bandwidths=(2.0, 8.0))


def test_at_physical_noise_the_closest_approach_agrees_with_monte_carlo(sr402dd_agreement):
    """Noise 1 % of the effort limits, the radius scaled to a predicted 90 %: every case within
    every tolerance, while the Gaussian at the hit sample is 8-10 points off on the Table I plan
    under the stiff loops and says 100 % on the line (docs/results.md).
    """
    rows = sr402dd_agreement.rows
    assert {r.controller.split()[0] for r in rows} == {"feedforward", "pd", "computed_torque", "lqr"}
    assert all(r.within and r.physical for r in rows), sr402dd_agreement.format()
    stiff = [r for r in rows if r.controller in ("pd 8 Hz", "computed_torque 8 Hz")]
    assert all(abs(r.at_sample - r.sampled.rate) > 0.05 for r in stiff), sr402dd_agreement.format()
    text = sr402dd_agreement.format()
    assert "14 of 14 cases within every tolerance" in text and max(len(line) for line in text.splitlines()) <= 120


def test_calibrated_the_bent_cloud_is_predicted_by_the_closest_approach():
    """Today's calibration (the noise scaled to 90 % at the hit sample) on the Table I plan: the
    cloud bends, the trials hit 76-84 % under feed-forward and LQR at 2 Hz, and the closest
    approach says so within 5 points where the Gaussian at the sample is 6-14 points off.
    """
    table = prediction_agreement((("sr402dd", "paper_hitting", "planned"),), trials=2000, bandwidths=(2.0,),
                                 mode="calibrated")
    bent = [r for r in table.rows if r.motion == "planned" and r.controller in ("feedforward", "lqr 2 Hz")]
    assert len(bent) == 2 and all(abs(r.at_sample - r.sampled.rate) > 0.05 for r in bent), table.format()
    assert all(abs(r.predicted - r.sampled.rate) <= 0.05 for r in table.rows), table.format()
    assert "at physical noise" in table.format()


def test_a_row_without_distinct_axes_is_judged_without_its_axis():
    from sfcore.batting import HitRate

    rate = HitRate.from_misses(np.array([0.0] * 90 + [1.0] * 10), 0.5)
    head = ("a", "m", "c", 0.01, 0.0, 0.5)
    row = AgreementRow(*head, 1.1, 40.0, 1.0, 0.9, 0.5, rate)
    assert not row.axes_distinct and row.within and row.physical
    assert not AgreementRow(*head, 2.0, 40.0, 1.0, 0.9, 0.9, rate).within
    assert not AgreementRow("a", "m", "c", 1.5, 0.0, 0.5, 1.1, 0.0, 1.0, 0.9, 0.9, rate).physical
    # the widest row: the longest controller, a floor of 1360 %, every trial a hit (the interval 100.0-100.0)
    every = HitRate.from_misses(np.zeros(10_000), 0.5)
    wide = AgreementRow("sr402dd", "straight_line", "computed_torque 8 Hz", 13.6, 6.0, 0.09159, 13.86, 40.0,
                        61.592, 1.0, 1.0, every)
    line = AgreementTable((wide,), 10_000).format().splitlines()[4]
    assert len(line) <= 120 and "100.0 (100.0-100.0) NO" in line and "1360" in line, line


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


def test_the_prediction_agrees_under_signal_dependent_noise():
    table = prediction_agreement((("sr402dd", "paper_hitting", "planned"),), trials=1000, bandwidths=(2.0,),
                                 noise="signal_dependent")
    assert len(table.rows) == 8 and all(r.within and r.command_share == 0.05 for r in table.rows), table.format()
    assert "signal_dependent noise" in table.format()


def test_the_study_refuses_an_unknown_mode():
    from sfcore.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match="mode"):
        prediction_agreement((), mode="loud")


def test_the_closest_approach_figure_has_the_trials_and_both_predictions():
    import matplotlib

    matplotlib.use("Agg")
    from sfcore.runs import Scenario
    from sfcore.runs.feedback_study import closest_approach_figure

    fig = closest_approach_figure(Scenario.load("paper_hitting"), trials=200)
    assert len(fig.axes) == 2 and all(len(ax.lines) == 4 for ax in fig.axes)  # three curves and the ball
    assert {t.get_text() for t in fig.legends[0].get_texts()} == {"Monte Carlo", "closest approach",
                                                                  "Gaussian at the hit sample"}
