"""The paper's analyses (sfcore.runs.paper): predicted against sampled error, the singular-direction table."""

from pathlib import Path

from sfcore.runs.paper import batting_prediction_cases, prediction_validation


def test_validation_against_2000_trials():
    """Issue 7: principal axes within 3 deg, major variance within 15 % after 0.05 s; the
    unscented option brings the minor variance within 30 %."""
    validation = prediction_validation(trials=2000, seed=0)
    rows = validation.rows
    readme = (Path(__file__).parent.parent / "docs" / "prediction.md").read_text()
    printed = [line for line in validation.format().splitlines() if line.startswith(("line,", "planned,"))]
    assert printed and all(line in readme for line in printed), "docs/prediction.md's prediction table is stale"
    assert len(rows) >= 14
    for r in rows:
        if r.time < 0.05:
            continue
        assert r.angle_linear <= 3.0 and r.angle_unscented <= 3.0
        assert abs(r.linear_major / r.mc_major - 1) <= 0.15
        assert abs(r.unscented_major / r.mc_major - 1) <= 0.15
        assert abs(r.unscented_minor / r.mc_minor - 1) <= 0.30
    # and first order really does miss the spread across the axis once the error is large
    assert min(r.linear_minor / r.mc_minor for r in rows) < 0.1


def test_predicted_batting_averages_within_5_points():
    predictions = batting_prediction_cases(trials=1000, seed=0)
    cases = predictions.cases
    readme = (Path(__file__).parent.parent / "docs" / "prediction.md").read_text()
    quoted = [line for line in predictions.format().splitlines()[2:] if line.split("  ")[0] in readme]
    assert all(line in readme for line in quoted) and len(quoted) >= 4, "docs/prediction.md's batting table is stale"
    by_name = {c.case: c for c in cases}
    for name in ("section V planned (Table I)", "section V straight line"):
        assert abs(by_name[name].predicted_unscented - by_name[name].monte_carlo.rate) <= 0.05
    others = [c for c in cases if not c.case.startswith("section V")]
    close = [c for c in others if abs(c.predicted_unscented - c.monte_carlo.rate) <= 0.05]
    assert len(close) >= 4
    # the closest approach on every case, the k_s = 0, k_h = 40 plan's bent cloud included
    assert all(abs(c.predicted_closest - c.monte_carlo.rate) <= 0.03 for c in cases), predictions.format()
