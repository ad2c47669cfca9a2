"""How many threads a compiled parallel region may use in this process, and `run_rows`, which
runs a compiled per-row kernel over them.

numba's parallel regions run on OpenMP (GNU libgomp here), as Pinocchio's ``abaInParallel``
does, and OpenMP's worker threads do not survive ``fork``: a child forked from a process that
has already run a parallel region waits forever in its first one (found when ``sfcore tune``'s
worker processes, forked after the parent's threaded prediction, hung). So in a forked child
every region runs on the calling thread; a process started fresh (``spawn``) imports sfcore
again and keeps its threads.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numba

#: The process that imported sfcore; a fork inherits this value with another pid.
_IMPORTED_IN = os.getpid()


def forked() -> bool:
    """True in a process forked from the one that imported sfcore."""
    return os.getpid() != _IMPORTED_IN


def usable_threads(threads: int) -> int:
    """``threads``, or 1 in a forked process."""
    return 1 if forked() else threads


def run_rows(rows: Callable[..., None], parallel: Callable[..., None], states: tuple, count: int,
             arrays: tuple, threads: int) -> None:
    """Run a compiled per-row kernel over ``count`` rows: ``rows(*states, first, last, *arrays)`` in
    the calling thread, or ``parallel(*states, blocks, *arrays)`` over numba's threads when there
    are ``threads`` > 1 (one in a forked process, `sfcore.threads`) and rows enough for them.
    """
    threads = usable_threads(threads)
    if threads > 1 and count >= 2 * threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        parallel(*states, threads, *arrays)
    else:
        rows(*states, 0, count, *arrays)
