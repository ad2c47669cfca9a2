"""Parameter sweeps: one run per point of a grid of dotted keys, resumable, on local processes
or a Dask cluster.

Each case is keyed by the SHA-256 of its resolved config and lives in ``OUT/cases/<key>/``; a
case whose ``results.json`` exists is skipped, so an interrupted sweep loses no finished case.
The table ``OUT/sweep.csv`` (one row per case) is rewritten after every finished case.

Every case uses its own config's ``noise.seed``: all cases of a sweep see the same noise (common
random numbers, which sharpens comparisons between gains), and the numbers are identical
whatever the executor and the number of workers.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..arguments import positive_int
from .cluster import connect
from .cluster import finished as cluster_finished
from .config import ExperimentConfig
from .errors import SweepError
from .folders import folder_lock, write_atomic
from .run import run_case


def expand_grid(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """All combinations of the swept values, in a stable order (last key fastest)."""
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes:
        table: Path of ``sweep.csv``.
        rows: One dict per case (swept values and metrics).
        ran: Number of cases run now.
        skipped: Number of cases found already done.
        keys: The swept keys.
    """

    table: Path
    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    keys: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: the table's path, the counts and the rows."""
        return {"table": str(self.table), "ran": self.ran, "skipped": self.skipped, "keys": list(self.keys),
                "rows": self.rows}

    def format(self) -> str:
        """The swept values and every motion's batting average, one line per case."""
        metrics = [k for k in self.rows[0] if k.endswith(".batting_average")] if self.rows else []
        lines = ["  ".join(f"{k:>22}" for k in [*self.keys, *metrics])]
        for row in self.rows:
            cells = [f"{row[k]!s:>22}" for k in self.keys] + [f"{100 * row[k]:21.1f}%" for k in metrics]
            lines.append("  ".join(cells))
        lines.append(f"\n{self.ran} cases run, {self.skipped} already done; table {self.table}")
        return "\n".join(lines)


def _row(case_key: str, overrides: Mapping[str, Any], results: Mapping[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"case": case_key[:12]}
    row.update({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in overrides.items()})
    for name, m in results["motions"].items():
        row[f"{name}.status"] = m["status"]
        nan = float("nan")  # a motion whose planner failed has its error and no numbers
        row[f"{name}.batting_average"] = m.get("batting_average", nan)
        row[f"{name}.ci95_low"], row[f"{name}.ci95_high"] = m.get("batting_average_ci95", (nan, nan))
        row[f"{name}.hit_time_s"] = m.get("hit_time_s")
        row[f"{name}.mean_tangent_angle_deg"] = m.get("mean_tangent_angle_deg", nan)
        row[f"{name}.miss_median_mm"] = m.get("miss_median_mm", nan)
    return row


def _write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    fields: list[str] = []
    for row in rows:
        fields += [k for k in row if k not in fields]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields)
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, buffer.getvalue())


def sweep(
    cfg: ExperimentConfig,
    grid: Mapping[str, Sequence[Any]],
    out_dir: str | Path,
    workers: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | None = None,
    heatmap: bool = True,
    run: Callable[..., dict[str, Any]] = run_case,
    scheduler_timeout: float = 10.0,
    worker_timeout: float = 60.0,
) -> SweepResult:
    """Run a config over a grid of overrides, resumably.

    Args:
        cfg: The base config.
        grid: Dotted key -> values, e.g. ``{"motions.planned.k_s": [10, 35]}``.
        out_dir: Sweep folder.
        workers: Local worker processes (1: run in this process).
        scheduler: A Dask scheduler address (``"tcp://host:8786"``) or a ``distributed.Client``;
            overrides ``workers``.
        progress: Progress bar over cases (None: on a terminal).
        heatmap: Draw ``heatmap_<motion>.png`` of the batting average when two keys are swept.
        run: The case runner (tests replace it).
        scheduler_timeout: How long to try to reach the Dask scheduler before a
            `SweepError` [s] (default 10).
        worker_timeout: How long a Dask cluster may have no worker at all, cases pending,
            before a `SweepError` [s] (default 60): when every worker has died the sweep stops
            (finished cases kept) instead of waiting for ever.

    Raises:
        ConfigError: A swept key or value is not valid (checked for every case before any runs).
        FolderBusyError: Another sweep or run is writing ``out_dir``.
        SweepError: The Dask scheduler cannot be reached, or has had no worker for ``worker_timeout``.
    """
    workers = positive_int(workers, "workers")
    out = Path(out_dir)
    cases = []
    for overrides in expand_grid(grid):
        case_cfg = cfg.with_overrides(overrides)
        cases.append((case_cfg.digest(), overrides, case_cfg))
    with folder_lock(out):  # one sweep writes a folder at a time
        return _sweep(cfg, grid, out, cases, workers, scheduler, progress, heatmap, run, scheduler_timeout,
                      worker_timeout)


def _sweep(cfg: ExperimentConfig, grid: Mapping[str, Sequence[Any]], out: Path,
           cases: list[tuple[str, dict[str, Any], ExperimentConfig]], workers: int, scheduler: str | Any | None,
           progress: bool | None, heatmap: bool, run: Callable[..., dict[str, Any]], scheduler_timeout: float,
           worker_timeout: float) -> SweepResult:
    rows: dict[str, dict[str, Any]] = {}
    pending = []
    for key, overrides, case_cfg in cases:
        done = out / "cases" / key[:16] / "results.json"
        if done.is_file():
            rows[key] = _row(key, overrides, json.loads(done.read_text()))
        else:
            pending.append((key, overrides, case_cfg))
    skipped = len(rows)
    write_atomic(out / "sweep.json", json.dumps({"base": cfg.raw, "grid": grid}, indent=2, default=str))
    table = out / "sweep.csv"
    order = [key for key, _, _ in cases]

    raws = {key: case_cfg.raw for key, _, case_cfg in cases}

    def finished(key: str, overrides: Mapping[str, Any], results: Mapping[str, Any]) -> None:
        case_dir = out / "cases" / key[:16]
        if not (case_dir / "results.json").is_file():  # a cluster worker without our filesystem
            write_atomic(case_dir / "config.json", json.dumps(raws[key], indent=2))
            write_atomic(case_dir / "results.json", json.dumps(results, indent=2))
        rows[key] = _row(key, overrides, results)
        _write_table(table, [rows[k] for k in order if k in rows])

    bar = tqdm(total=len(cases), initial=skipped, unit="case", desc="sweep",
               disable=(not progress) if progress is not None else None)
    if not bar.disable:
        where = "a Dask cluster" if scheduler is not None else f"{workers} local process{'es' if workers > 1 else ''}"
        bar.write(f"sweep: {len(pending)} of {len(cases)} cases to run on {where}, {skipped} already done in {out}/")
    try:
        if scheduler is not None:
            _run_dask(pending, out, scheduler, run, finished, bar, scheduler_timeout, worker_timeout)
        elif workers > 1:
            threads = max(1, (os.cpu_count() or 1) // workers)
            with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
                futures = {pool.submit(run, c.raw, str(out / "cases" / k[:16]), threads): (k, o)
                           for k, o, c in pending}
                for future in as_completed(futures):
                    key, overrides = futures[future]
                    finished(key, overrides, future.result())
                    bar.update()
        else:
            for key, overrides, case_cfg in pending:
                finished(key, overrides, run(case_cfg.raw, str(out / "cases" / key[:16])))
                bar.update()
    finally:
        bar.close()
    ordered = [rows[k] for k in order if k in rows]
    _write_table(table, ordered)
    if heatmap and len(grid) == 2:
        from ..viz.figures import sweep_heatmaps

        sweep_heatmaps(ordered, list(grid), [m.name for m in cfg.motions], out)
    return SweepResult(table, ordered, len(pending), skipped, tuple(grid))


def _run_dask(pending: Iterable[tuple[str, Mapping[str, Any], ExperimentConfig]], out: Path,
              scheduler: str | Any, run: Callable[..., dict[str, Any]],
              finished: Callable[[str, Mapping[str, Any], Mapping[str, Any]], None], bar: tqdm,
              timeout: float = 10.0, worker_timeout: float = 60.0) -> None:
    client, owned = connect(scheduler, timeout)
    try:
        futures = {}
        for key, overrides, case_cfg in pending:
            future = client.submit(run, case_cfg.raw, str(out / "cases" / key[:16]), 1, key=f"sfcore-{key}",
                                   pure=False)
            futures[future] = (key, overrides)
        try:
            for future in cluster_finished(client, futures, worker_timeout, what="case"):
                key, overrides = futures[future]
                finished(key, overrides, future.result())
                bar.update()
        except SweepError as exc:
            raise SweepError(f"{exc}; finished cases are kept, rerun to resume once workers run") from None
    finally:
        if owned:
            client.close()
