"""How results show themselves (sfcore.display): a few lines in a terminal, a small table in Jupyter."""

import numpy as np

import sfcore


def test_results_print_in_a_few_lines(sr402dd, plan):
    from sfcore.prediction import propagate_covariance

    rollouts = sfcore.monte_carlo(sr402dd, plan, 25.0, 20, seed=0, record_q=True)
    clouds = sfcore.error_clouds(sr402dd, rollouts, [0.05, 0.1])
    for thing in (plan, rollouts, clouds, propagate_covariance(sr402dd, plan, 25.0),
                  sfcore.output_controllability(sr402dd, plan.q[0]), rollouts.hit_rate(plan.target, 0.008)):
        text = repr(thing)
        assert len(text.splitlines()) < 15 and len(text) < 1200, text
    assert "status 'ok'" in repr(plan) and "hit at 0.149 s" in repr(plan)
    assert "(20, 475, 2) float64 [m]" in repr(rollouts) and "np.float64" not in repr(rollouts.hit_rate(plan.target, 0.008))
    assert plan._repr_html_().startswith("<div><b>Trajectory")


def test_summary_text_and_escaped_html():
    from sfcore.display import shape, summary, vector

    table = summary("Thing <1>", [("a", "1"), ("longer label", "x & y")])
    assert table.text().splitlines() == ["Thing <1>", "  a             1", "  longer label  x & y"]
    assert "&lt;1&gt;" in table.html() and "x &amp; y" in table.html()
    assert vector([0.22, -0.0]) == "(+0.2200, -0.0000)"
    assert shape(np.zeros((3, 2)), "m") == "(3, 2) float64 [m]" and shape(None) == "not recorded"


def test_cloud_table_rows_and_ratio():
    from sfcore.display import cloud_table

    text = cloud_table([0.08, 0.4], [3.107, 33.753], [0.214, 5.024], [0.12, 0.38])
    lines = text.splitlines()
    assert len(lines) == 3 and "angle to u_N1 [deg]" in lines[0]
    assert lines[1].split() == ["0.080", "3.107", "0.214", "14.5", "0.12"]  # 3.107 / 0.214 = 14.52
    assert cloud_table([0.1], [1.0], [0.0], [0.0]).splitlines()[1].split()[3] == "inf"


def test_every_result_type_has_to_dict_and_format(sr402dd, plan, section_iii_b):
    """Results own their presentation: each prints itself (format) and gives a JSON-ready dict."""
    import json

    import sfcore
    from sfcore.prediction import propagate_covariance
    from sfcore.runs.paper import singular_directions
    from sfcore.statistics import hitting_summary

    rollouts = sfcore.monte_carlo(sr402dd, plan, 25.0, 20, seed=0)
    results = [plan, rollouts, sfcore.error_clouds(sr402dd, rollouts, [0.05, 0.1]),
               propagate_covariance(sr402dd, plan, 25.0), sfcore.output_controllability(sr402dd, plan.q[0]),
               sfcore.output_controllability_along(sr402dd, plan.q[:5]), rollouts.hit_rate(plan.target, 0.008),
               hitting_summary(sr402dd, rollouts, plan.target, 0.008),
               singular_directions(sr402dd, section_iii_b.plan("straight_line"), (0.0, 0.2))]
    for result in results:
        text = result.format()
        assert isinstance(text, str) and 0 < len(text) < 2000, type(result).__name__
        json.dumps(result.to_dict(), allow_nan=True)
