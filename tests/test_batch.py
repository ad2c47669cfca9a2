"""Batch runs and sweeps: result folders, resuming an interrupted sweep, executors agree."""

import json
from pathlib import Path

import numpy as np
import pytest

import sfcore
from sfcore.batch import load_results, run_case, run_experiment, sweep
from sfcore.cli import main
from sfcore.config import ConfigError, load_config
from sfcore.experiments import hitting_study

CONFIGS = Path(__file__).parent.parent / "configs"
GRID = {"motions.planned.k_s": [0.0, 10.0, 20.0, 35.0], "motions.planned.k_h": [40.0, 60.0, 75.0, 100.0]}


@pytest.fixture(scope="module")
def small_sweep_cfg():
    return load_config(CONFIGS / "sweep_gains.toml").with_overrides({"simulation.trials": 20})


def test_run_writes_a_result_folder(tmp_path):
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides(
        {"simulation.trials": 100, "outputs.figures": False, "outputs.html": False})
    results = run_experiment(cfg, tmp_path / "run", progress=False)
    for name in ("config.json", "results.json", "arrays.npz"):
        assert (tmp_path / "run" / name).is_file()
    assert load_results(tmp_path / "run") == json.loads(json.dumps(results))
    assert json.loads((tmp_path / "run" / "config.json").read_text()) == cfg.raw
    arrays = np.load(tmp_path / "run" / "arrays.npz")
    assert arrays["planned.miss_distance"].shape == (100,)
    # the config-driven run and the hard-wired reference experiment agree exactly
    reference = hitting_study(trials=100, seed=0, progress=False)
    assert results["motions"]["planned"]["hits"] == reference.planned.summary.hit_rate().hits
    assert results["motions"]["straight_line"]["hits"] == reference.straight_line.summary.hit_rate().hits
    assert results["motions"]["planned"]["hit_time_s"] == pytest.approx(reference.planned.summary.hit_time)


def test_load_results_of_an_unfinished_run(tmp_path):
    with pytest.raises(Exception, match="not a finished sfcore run"):
        load_results(tmp_path)


def test_sweep_of_16_cases_with_table_and_heatmap(tmp_path, small_sweep_cfg):
    result = sweep(small_sweep_cfg, GRID, tmp_path / "sweep", workers=2, progress=False)
    assert result.ran == 16 and result.skipped == 0 and len(result.rows) == 16
    text = result.table.read_text().splitlines()
    assert len(text) == 17 and "planned.batting_average" in text[0]
    assert (tmp_path / "sweep" / "heatmap_planned.png").stat().st_size > 1000
    table = {(r["motions.planned.k_s"], r["motions.planned.k_h"]): r["planned.batting_average"] for r in result.rows}
    # a weak pull hits less often; the singular-direction force helps it (fixed seed: deterministic)
    assert table[(0.0, 40.0)] < table[(0.0, 100.0)]
    assert table[(35.0, 40.0)] > table[(0.0, 40.0)]
    again = sweep(small_sweep_cfg, GRID, tmp_path / "sweep", workers=1, progress=False)
    assert again.ran == 0 and again.skipped == 16 and again.rows == result.rows


def test_interrupted_sweep_resumes_only_the_missing_cases(tmp_path, small_sweep_cfg):
    grid = {"motions.planned.k_s": [10.0, 35.0], "motions.planned.k_h": [60.0, 75.0, 100.0]}
    calls = []

    def flaky(raw, case_dir, threads=None):
        if len(calls) == 3:
            raise KeyboardInterrupt  # the user presses Ctrl-C during the fourth case
        calls.append(case_dir)
        return run_case(raw, case_dir, threads)

    with pytest.raises(KeyboardInterrupt):
        sweep(small_sweep_cfg, grid, tmp_path / "s", run=flaky, progress=False)
    finished = {d: Path(d, "results.json").read_text() for d in calls}
    assert len(finished) == 3
    assert len((tmp_path / "s" / "sweep.csv").read_text().splitlines()) == 1 + 3  # rows kept as they finished

    reran = []

    def counting(raw, case_dir, threads=None):
        reran.append(case_dir)
        return run_case(raw, case_dir, threads)

    result = sweep(small_sweep_cfg, grid, tmp_path / "s", run=counting, progress=False)
    assert result.ran == 3 and result.skipped == 3
    assert not set(reran) & set(finished)
    for case_dir, text in finished.items():
        assert Path(case_dir, "results.json").read_text() == text


def test_dask_and_local_processes_agree(tmp_path, small_sweep_cfg):
    distributed = pytest.importorskip("distributed")
    grid = {"motions.planned.k_s": [10.0, 35.0], "motions.planned.k_h": [75.0]}
    local = sweep(small_sweep_cfg, grid, tmp_path / "local", workers=2, progress=False, heatmap=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(small_sweep_cfg, grid, tmp_path / "dask", scheduler=client, progress=False, heatmap=False)
    assert remote.ran == 2
    assert local.rows == remote.rows


def test_bad_sweep_key_fails_before_running(tmp_path, small_sweep_cfg):
    with pytest.raises(ConfigError, match="k_z"):
        sweep(small_sweep_cfg, {"motions.planned.k_z": [1, 2]}, tmp_path / "x", progress=False)
    assert not (tmp_path / "x" / "cases").exists()


def test_cli_run_validate_show_sweep(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(CONFIGS / "paper_error_direction.toml"), "--out", str(out), "--trials", "30", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert results["trials"] == 30 and "straight_line" in results["motions"]
    assert main(["show", str(out)]) == 0
    assert "straight_line" in capsys.readouterr().out
    assert main(["validate", str(CONFIGS / "panda_hitting.toml")]) == 0
    assert "valid" in capsys.readouterr().out
    assert main(["sweep", str(CONFIGS / "sweep_gains.toml"), "--set", "motions.planned.k_s=10,35",
                 "--trials", "10", "--out", str(tmp_path / "sw")]) == 0
    assert "2 cases run" in capsys.readouterr().out
    assert main(["sweep", str(CONFIGS / "sweep_gains.toml"), "--set", "k_s"]) == 1
    assert "KEY=V1,V2" in capsys.readouterr().err
    assert main(["show", str(tmp_path)]) == 1


def test_every_planned_motion_gets_its_fair_baselines(tmp_path):
    from sfcore.batch import run_experiment
    from sfcore.config import load_config

    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides({"simulation.trials": 200})
    results = run_experiment(cfg, tmp_path / "r", progress=False)
    motions = results["motions"]
    assert list(motions) == ["planned", "planned_k_s_zero", "planned_time_matched", "aligned",
                             "aligned_time_matched", "straight_line"]
    matched = motions["planned_time_matched"]
    assert matched["baseline"] == "time_matched" and matched["matched_to"] == "planned"
    # the retimed line passes the ball at the planned hit time, within one control period
    assert abs(matched["hit_time_s"] - motions["planned"]["hit_time_s"]) <= cfg.simulation.dt
    assert motions["planned_k_s_zero"]["baseline"] == "k_s_zero"
    d = matched["difference_from_matched"]
    assert matched["difference_ci95"][0] <= d <= matched["difference_ci95"][1]
    assert d == pytest.approx(motions["planned"]["batting_average"] - matched["batting_average"])
    for m in motions.values():
        assert 0 <= m["cloud_angle_to_tangent_deg"] <= 90 and len(m["normal_std_mm"]) == 1
        assert 0 <= m["cloud_mean_angle_to_tangent_deg"] <= 90
    assert "straight_line" not in {m.get("baseline") for m in motions.values()}  # the paper's line is the config's


def test_retimed_line_passes_the_ball_when_asked(sr402dd):
    from sfcore.planning import retimed_line

    for pass_time in (0.1, 0.149, 0.2371):
        line = retimed_line(sr402dd, [0.22, 0.0], [0.30, 0.20], pass_time, stretch=1.125)
        closest = np.argmin(np.linalg.norm(line.p - [0.30, 0.20], axis=1))
        assert abs(line.t[closest] - pass_time) <= line.dt
        assert np.linalg.norm(line.p[closest] - [0.30, 0.20]) < 2e-3
    with pytest.raises(sfcore.InvalidInputError, match="stretch"):
        retimed_line(sr402dd, [0.22, 0.0], [0.30, 0.20], 0.1, stretch=0.9)
