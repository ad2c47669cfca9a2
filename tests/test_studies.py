"""The studies' figures (sfcore.viz.studies): what each panel draws, from a study's rows."""

import matplotlib

matplotlib.use("Agg")

from sfcore.viz import fig_bandwidth  # noqa: E402


def test_the_bandwidth_figure_draws_the_planner_and_the_line_per_arm():
    rate = [0.4, 0.35, 0.45]
    study = {"frequencies": [2.0, 5.0],
             "arms": {"ur5": [{"controller": c, "line": rate, "best": [0.6, 0.55, 0.65], "best_planner": "windup",
                               "variance": 1.0} for c in ("feedforward", "computed_torque_2Hz", "computed_torque_5Hz")],
                      "panda": [{"controller": "feedforward", "error": "UnreachableError: ..."},
                                {"controller": "computed_torque_2Hz", "line": rate, "best": [0.7, 0.6, 0.8],
                                 "best_planner": "aligned", "variance": 1.0}]}}
    fig = fig_bandwidth(study)
    ur5, panda = fig.axes
    assert [t.get_text() for t in ur5.get_xticklabels()] == ["feed-\nforward", "2 Hz", "5 Hz"]
    best, line = (c for c in ur5.containers)  # errorbar containers: the planner, then the line
    assert list(best.lines[0].get_ydata()) == [60.0, 60.0, 60.0] and list(line.lines[0].get_ydata()) == [40.0] * 3
    assert len(panda.containers[0].lines[0].get_ydata()) == 1  # the failed row is left out
    assert [t.get_text() for t in panda.get_xticklabels()] == ["2 Hz"]
    assert [t.get_text() for t in ur5.texts] == ["windup"] * 3
