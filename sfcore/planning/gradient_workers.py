"""A gradient's points on every core: the best motion's finite differences (`sfcore.planning.best_motion`)
are ``3n + nK + 2`` predictions of as many motions, independent of each other, a few to tens of
milliseconds each. Forked worker processes compute them, each as the parent would (its compiled
kernels on one thread, which give the same numbers as several, `sfcore.threads`); the parent
records them in their order, so a plan does not depend on the number of workers. A search's
candidates (the hit times of `sfcore.planning.best_timed.best_hit_time`) are mapped the same way
(`mapped_in_parallel`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator
from typing import Any

from ..threads import forked

#: The problem a forked worker of `columns_in_parallel` computes points of (its copy, from the fork).
_WORKER_PROBLEM: Any = None
#: The function a forked worker of `mapped_in_parallel` maps (its copy, from the fork).
_WORKER_FUNCTION: Any = None


def compute_in_worker(x: Any) -> dict[str, Any]:
    """``problem.compute(x)`` in a worker of `columns_in_parallel` (its copy of the problem)."""
    assert _WORKER_PROBLEM is not None
    return _WORKER_PROBLEM.compute(x)


def _call_in_worker(item: Any) -> Any:
    """``function(item)`` in a worker of `mapped_in_parallel`."""
    assert _WORKER_FUNCTION is not None
    return _WORKER_FUNCTION(item)


def _quiet_on_stop() -> None:
    """A worker's signals: Ctrl-C is the parent's to handle, SIGTERM (the pool's end) ends it
    quietly; a run's handler inherited from the fork printed a KeyboardInterrupt per worker.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def default_workers() -> int:
    """The processes a plan's gradients use by default: one per core this process may run on,
    one in a forked process (whose parent is already one of several, `sfcore.threads`).
    """
    return 1 if forked() else max(1, len(os.sched_getaffinity(0)))


@contextlib.contextmanager
def columns_in_parallel(problem: Any, workers: int) -> Iterator[None]:
    """``problem``'s points computed on ``workers`` forked processes while inside (nothing with 1).

    ``problem`` has ``compute(x) -> dict`` (what each worker runs, on its copy from the fork) and
    a ``pool`` attribute, set to the workers' pool while inside (None after).
    """
    global _WORKER_PROBLEM
    if workers <= 1:
        yield
        return
    _WORKER_PROBLEM = problem  # kept while the pool lives: a worker the pool restarts forks it again
    try:
        with _forked_pool(workers) as pool:
            problem.pool = pool
            try:
                yield
            finally:
                problem.pool = None
    finally:
        _WORKER_PROBLEM = None


@contextlib.contextmanager
def mapped_in_parallel(function: Callable[[Any], Any], workers: int) -> Iterator[Callable[[list[Any]], list[Any]]]:
    """A ``map(items) -> [function(item) for item in items]`` that runs on ``workers`` forked
    processes while inside (in the caller with 1, or for a single item); results in the items'
    order. ``function`` must return what pickles, and catch what it expects to raise.
    """
    global _WORKER_FUNCTION
    if workers <= 1:
        yield lambda items: [function(item) for item in items]
        return
    _WORKER_FUNCTION = function  # kept while the pool lives: a worker the pool restarts forks it again
    try:
        with _forked_pool(workers) as pool:
            yield lambda items: (pool.map(_call_in_worker, items, chunksize=1) if len(items) > 1
                                 else [function(item) for item in items])
    finally:
        _WORKER_FUNCTION = None


@contextlib.contextmanager
def _forked_pool(workers: int) -> Iterator[Any]:
    """``workers`` forked processes (Ctrl-C left to the parent), ended and joined on the way out."""
    pool = multiprocessing.get_context("fork").Pool(workers, initializer=_quiet_on_stop)
    try:
        yield pool
    finally:
        pool.terminate()
        pool.join()
