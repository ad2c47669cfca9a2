"""Sweeps (sfcore.runs.sweep): tables and heat maps, resuming an interrupted sweep, executors agree."""

from pathlib import Path

import matplotlib.image
import pytest

from sfcore.runs import ConfigError, load_config, sweep
from sfcore.runs.run import run_case

CONFIGS = Path(__file__).parent.parent / "configs"
GRID = {"motions.planned.k_s": [0.0, 10.0, 20.0, 35.0], "motions.planned.k_h": [40.0, 60.0, 75.0, 100.0]}


@pytest.fixture(scope="module")
def small_sweep_cfg():
    return load_config(CONFIGS / "sweep_gains.toml").with_overrides({"simulation.trials": 20})


def test_sweep_of_16_cases_with_table_and_heatmap(tmp_path, small_sweep_cfg):
    result = sweep(small_sweep_cfg, GRID, tmp_path / "sweep", workers=2, progress=False)
    assert result.ran == 16 and result.skipped == 0 and len(result.rows) == 16
    text = result.table.read_text().splitlines()
    assert len(text) == 17 and "planned.batting_average" in text[0]
    heatmap = matplotlib.image.imread(tmp_path / "sweep" / "heatmap_planned.png")
    assert min(heatmap.shape[:2]) >= 200 and heatmap[..., :3].std() > 0.05  # a drawn map, not a blank canvas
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


def test_a_dask_cluster_without_workers_stops_the_sweep_with_a_named_error(tmp_path, small_sweep_cfg):
    """Every worker gone (here: none ever joined): the sweep stops within its worker timeout with
    a SweepError, not a hang."""
    import time
    import warnings

    distributed = pytest.importorskip("distributed")
    from sfcore.runs import SweepError

    grid = {"motions.planned.k_s": [10.0, 35.0]}
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        started = time.monotonic()
        with warnings.catch_warnings(), pytest.raises(SweepError, match="no worker for 2 s"):
            warnings.simplefilter("ignore")
            sweep(small_sweep_cfg, grid, tmp_path / "s", scheduler=client, progress=False, worker_timeout=2.0)
        assert time.monotonic() - started < 30


def test_two_sweeps_of_one_folder_the_second_is_refused(tmp_path, small_sweep_cfg):
    from sfcore.runs import FolderBusyError
    from sfcore.runs.folders import folder_lock

    with folder_lock(tmp_path / "s"), pytest.raises(FolderBusyError, match="being written by"):
        sweep(small_sweep_cfg, {"motions.planned.k_s": [10.0]}, tmp_path / "s", progress=False)
    assert not (tmp_path / "s" / "cases").exists()
