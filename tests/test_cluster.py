"""One experiment across a Dask cluster (sfcore.runs.cluster, `run --scheduler`): each motion's
trials in chunks on the workers, the numbers of a local run; a lost worker's chunk recomputed;
no worker at all, a named error instead of a hang."""

import os
import signal
import threading
import time
import warnings

import pytest

from sfcore.runs import SweepError, load_config, run_experiment

distributed = pytest.importorskip("distributed")


def _config(trials):
    return load_config("paper_error_direction").with_overrides({"simulation.trials": trials})


def _numbers(results):
    return {name: {k: v for k, v in entry.items()} for name, entry in results["motions"].items()}


def test_a_run_on_two_workers_gives_the_local_numbers(tmp_path):
    cfg = _config(3000)
    local = run_experiment(cfg, progress=False).to_dict()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = run_experiment(cfg, tmp_path / "run", progress=False, scheduler=client).to_dict()
    assert _numbers(remote) == _numbers(local) and remote["trials"] == 3000
    assert (tmp_path / "run" / "results.json").is_file()


def test_a_worker_killed_mid_run_is_replaced_and_the_numbers_stay(tmp_path):
    """SIGKILL one worker process while it holds a chunk: Dask's nanny restarts it, the scheduler
    gives the chunk to a live worker, and results.json carries the local run's numbers."""
    cfg = _config(24_000).with_overrides({"outputs.arrays": False})
    local = run_experiment(cfg, progress=False).to_dict()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        killed = []

        def kill_one_busy_worker():
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not killed:
                for address, keys in client.processing().items():
                    if any("monte_carlo_chunk" in str(key) for key in keys) and address in pids:
                        os.kill(pids[address], signal.SIGKILL)
                        killed.append(address)
                        return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one_busy_worker, daemon=True)
        killer.start()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # distributed's own warnings about the lost worker
            remote = run_experiment(cfg, tmp_path / "run", progress=False, scheduler=client).to_dict()
        killer.join(timeout=5)
    assert killed, "no worker was killed while it held a chunk"
    assert _numbers(remote) == _numbers(local)


def test_a_cluster_without_workers_stops_the_run_with_a_named_error(tmp_path):
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        started = time.monotonic()
        with warnings.catch_warnings(), pytest.raises(SweepError, match="no worker for 2 s.*chunk"):
            warnings.simplefilter("ignore")
            run_experiment(_config(500), tmp_path / "run", progress=False, scheduler=client, worker_timeout=2.0)
        assert time.monotonic() - started < 30
    assert not (tmp_path / "run" / "results.json").exists()


def test_an_unreachable_scheduler_is_refused_before_any_work(tmp_path):
    started = time.monotonic()
    with pytest.raises(SweepError, match="cannot reach the Dask scheduler"):
        run_experiment(_config(500), tmp_path / "run", progress=False, scheduler="tcp://127.0.0.1:1",
                       scheduler_timeout=1.0)
    assert time.monotonic() - started < 30 and not (tmp_path / "run").exists()
