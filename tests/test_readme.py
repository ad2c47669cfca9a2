"""The README is a front door: short, its Python block runs as written, the table it quotes is
what `make run` prints today; the numbers moved to the docs pages are re-run against those pages."""

import re
from pathlib import Path

import matplotlib

ROOT = Path(__file__).parent.parent


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_python_blocks_run_in_order(monkeypatch, tmp_path):
    matplotlib.use("Agg")
    blocks = python_blocks((ROOT / "README.md").read_text())
    assert len(blocks) >= 1
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    for number, block in enumerate(blocks, 1):
        code = block.replace('scene.save_html("scene.html")', f'scene.save_html({str(tmp_path / "scene.html")!r})')
        exec(compile(code, f"README.md python block {number}", "exec"), namespace)  # noqa: S102
    assert namespace["plan"].status == "ok"
    assert (tmp_path / "scene.html").is_file()


README = (ROOT / "README.md").read_text()
PAPER_PAGE = (ROOT / "docs" / "paper.md").read_text()
PREDICTION_PAGE = (ROOT / "docs" / "prediction.md").read_text()


def test_the_readme_is_a_front_door():
    """At most 200 lines; the long tables, the suite, performance and history live in docs/."""
    assert len(README.splitlines()) <= 200
    for page in ("docs/paper.md", "docs/suite.md", "docs/prediction.md", "docs/performance.md", "docs/results.md"):
        assert f"]({page})" in README, page
        assert (ROOT / page).is_file()
    for name in ("LICENSE", "CHANGELOG.md", "CITATION.cff"):
        assert (ROOT / name).is_file()


def _table_rows(text: str) -> list[str]:
    """The rows of a printed table that carry numbers (not its header or notes)."""
    return [line.rstrip() for line in text.splitlines() if any(c.isdigit() for c in line) and "%" in line]


def test_the_readme_quotes_what_make_run_prints():
    """`make run`'s table in the README is what `sfcore run paper_hitting` prints today."""
    from sfcore.runs import load_config, run_experiment

    cfg = load_config("paper_hitting").with_overrides({"outputs.figures": False, "outputs.html": False})
    main_table, first_trials = run_experiment(cfg, progress=False).format().split("Batting average of the first")
    rows = _table_rows(main_table)
    assert len(rows) >= 12  # the motions and their batting averages, two blocks
    assert max(len(line) for line in main_table.splitlines()) <= 100  # issue 32: no wrap in a terminal
    stale = [row for row in rows if row not in README]
    assert not stale, stale
    stale = [row for row in _table_rows(main_table + first_trials) if row not in PAPER_PAGE]  # the whole table
    assert not stale, stale


def test_the_paper_page_quotes_the_section_iii_b_tables(capsys):
    from sfcore.runs.cli import main

    assert main(["error-direction"]) == 0
    clouds = [line for line in capsys.readouterr().out.splitlines() if line[:7].strip().startswith("0.")]
    assert len(clouds) == 5 and all(line in PAPER_PAGE for line in clouds), clouds
    assert main(["singular"]) == 0
    first = next(line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("0.000"))
    assert first in PAPER_PAGE


def test_the_prediction_page_quotes_the_ur5_batting_averages():
    from sfcore.runs import load_config, run_experiment

    results = run_experiment(load_config("ur5_hitting"), progress=False)
    motions = results["motions"]
    beyond = _rows_of(results.format(), ("optimised", "windup"))
    assert len(beyond) == 10 and all(row in PAPER_PAGE for row in beyond), beyond  # both blocks
    assert max(len(line) for line in results.format().splitlines()) <= 100  # issue 32: it fits
    windup = motions["windup"]
    assert windup["cloud_mean_angle_to_tangent_deg"] < 10.0  # issue 22: the shipped 3-D configs show the effect
    assert motions["windup_time_matched"]["difference_from_matched"] >= 0.15
    quoted = ", ".join(f"{100 * motions[name]['batting_average']:.1f}"
                       for name in ("planned", "planned_gramian", "planned_tuned")) + " and " + \
        f"{100 * motions['straight_line']['batting_average']:.1f} %"
    assert f"prints {quoted}" in PREDICTION_PAGE.replace("\n", " ")


def _rows_of(text: str, names: tuple[str, ...]) -> list[str]:
    """The rows of a printed run table that belong to motions ``names`` (with their baselines)."""
    rows, keep = [], False
    for line in text.splitlines():
        if line and not line.startswith(" "):
            keep = line.split()[0] in names
        if keep and "%" in line:
            rows.append(line.rstrip())
    return rows


def test_the_paper_page_quotes_the_panda_beyond_the_paper():
    from sfcore.runs import load_config, run_experiment

    results = run_experiment(load_config("panda_hitting"), progress=False)
    beyond = _rows_of(results.format(), ("optimised", "windup"))
    assert len(beyond) == 10 and all(row in PAPER_PAGE for row in beyond), beyond  # both blocks
    assert max(len(line) for line in results.format().splitlines()) <= 100
    assert results["motions"]["windup"]["cloud_mean_angle_to_tangent_deg"] < 10.0
    assert results["motions"]["windup_time_matched"]["difference_from_matched"] >= 0.15


def test_the_readmes_speed_against_mujoco_is_the_performance_pages_latest_table():
    """The README quotes the range of the 'x MuJoCo' column of the first table of
    docs/performance.md (the latest `bench_monte_carlo.py` run), rounded to one decimal."""
    page = (ROOT / "docs" / "performance.md").read_text()
    table = page[page.index("```\nthe machine's practical peak"):]
    table = table[:table.index("\n```", 4)]
    # a row: arm, trials, sfcore, spread, ceiling, of ceil., pin ceil., x pin, MuJoCo, x MuJoCo, ...
    ratios = [float(line.split()[9]) for line in table.splitlines()
              if line.split() and line.split()[0] in ("sr402dd", "ur5", "panda")]
    readme = (ROOT / "README.md").read_text()
    low, high = re.search(r"Monte Carlo runs at ([\d.]+)-([\d.]+) times MuJoCo", readme).groups()
    assert (float(low), float(high)) == (round(min(ratios), 1), round(max(ratios), 1))


def test_the_noise_page_quotes_the_ur5_at_physical_noise():
    """docs/noise.md: the actuator model on the UR5 (configs/ur5_physical.toml), r95 beside the
    batting averages; the aligned hit's r95 is under 0.9 times the time-matched line's."""
    from sfcore.runs import load_config, run_experiment

    results = run_experiment(load_config("ur5_physical"), progress=False)
    page = (ROOT / "docs" / "noise.md").read_text()
    block = [row for row in _table_rows(results.format()) if "% (" in row]  # the batting averages' block
    assert block and all(row in page for row in block), block
    m = results["motions"]
    assert m["aligned"]["r95_ci95_mm"][1] < m["aligned_time_matched"]["r95_ci95_mm"][0]  # the intervals apart
    assert m["aligned"]["r95_mm"] < 0.9 * m["aligned_time_matched"]["r95_mm"]
    assert m["best_line"]["r95_ci95_mm"][1] < m["aligned"]["r95_ci95_mm"][0]  # timing free: the fast line wins
    assert m["best_motion"]["r95_ci95_mm"][1] < m["best_line"]["r95_ci95_mm"][0]  # and the best motion beats it
    assert m["best_motion"]["status"] == "ok" and m["best_motion"]["peak_torque_over_limit"] <= 1.0
    assert m["best_line"]["peak_speed_over_limit"] <= 1.0 and m["best_line"]["status"] == "ok"
    assert max(len(line) for line in results.format().splitlines()) <= 100


def test_the_which_motion_page_quotes_the_panda_at_physical_noise():
    """docs/which-motion.md: configs/panda_physical.toml, the best motion against the best-timed
    line with the hit time free; the best motion's r95 interval below the line's, within the limits."""
    from sfcore.runs import load_config, run_experiment

    results = run_experiment(load_config("panda_physical"), progress=False)
    page = (ROOT / "docs" / "which-motion.md").read_text()
    block = [row for row in _table_rows(results.format()) if "% (" in row]
    assert len(block) == 2 and all(row in page for row in block), block
    m = results["motions"]
    assert m["best_motion"]["r95_ci95_mm"][1] < m["best_line"]["r95_ci95_mm"][0]
    assert m["best_motion"]["status"] == "ok" and max(m["best_motion"]["peak_torque_over_limit"],
                                                      m["best_motion"]["peak_speed_over_limit"]) <= 1.0
    # the prediction that chose it is honest: within 10 % of the trials' r95
    assert abs(m["best_motion"]["predicted_r95_mm"] / m["best_motion"]["r95_mm"] - 1) < 0.1
