"""The speed-accuracy study (sfcore.runs.speed_accuracy): a small run's rows, its table and figure."""

import numpy as np

from sfcore.runs.speed_accuracy import format_speed_accuracy, speed_accuracy


def test_a_small_speed_accuracy_run_on_the_reference_arm(tmp_path):
    from sfcore.viz import fig_speed_accuracy

    study = speed_accuracy((("sr402dd", "paper_hitting"),), ratios=(0.5, 1.0, 4.0), trials=300, optimised=False)
    s = study["sr402dd"]
    assert [(r["noise"], r["ratio"]) for r in s["rows"]] == [(n, x) for n in ("constant", "signal_dependent")
                                                             for x in (0.5, 1.0, 4.0)]
    line = {(r["noise"], r["ratio"]): r["line"][0] for r in s["rows"]}
    assert abs(line["constant", 1.0] - 0.4) < 0.1  # the variance calibrated on it (linear prediction)
    # the same variance at the mean speed: the aligned hit at 1 x hits about as often under both noises
    aligned = {(r["noise"], r["ratio"]): r["aligned"][0] for r in s["rows"] if r["aligned"] is not None}
    assert abs(aligned["constant", 1.0] - aligned["signal_dependent", 1.0]) < 0.1
    # the constant noise rewards the line's speed; the signal-dependent noise punishes four times the speed
    assert line["constant", 4.0] > line["constant", 1.0] + 0.3
    assert line["signal_dependent", 4.0] < line["signal_dependent", 1.0]
    assert "signal_dependent" in format_speed_accuracy(study)
    fig = fig_speed_accuracy(study)
    assert len(fig.axes[0].containers) == 4 and np.isclose(s["mean_speed"], 1.446, atol=0.01)
