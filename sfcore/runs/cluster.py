"""Work on a Dask cluster: reaching the scheduler, and waiting for tasks without hanging.

Sweeps send each case to a worker (`sfcore.runs.sweep`); a single run sends each motion's
trials in chunks (`sfcore.runs.scenario.Scenario.monte_carlo` with ``client=``). Dask itself
recomputes the tasks of a worker that dies on the workers left; what it does not do is give up
when none is left, so `finished` watches the cluster and stops with a `SweepError` once it has
had no worker for ``worker_timeout`` seconds.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterable, Iterator
from typing import Any

from ..exceptions import SfcoreWarning
from .errors import ConfigError, SweepError

#: How often the waiting loop looks at the cluster's workers [s].
POLL_S = 0.5


def connect(scheduler: str | Any, timeout: float = 10.0) -> tuple[Any, bool]:
    """A ``distributed.Client`` for ``scheduler`` (an address ``"tcp://HOST:PORT"``, or a client).

    Returns:
        The client, and whether it was opened here (the caller closes it then).

    Raises:
        SweepError: The scheduler cannot be reached within ``timeout`` seconds.
        ConfigError: Dask's distributed scheduler is not installed.
    """
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - dask is a dependency of the cluster extra
        raise ConfigError("a Dask scheduler needs `pip install 'dask[distributed]'`") from exc
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler {scheduler!r} within {timeout:g} s "
                         f"({type(exc).__name__}); check the address (tcp://HOST:PORT) and that it runs") from None
    if not client.scheduler_info().get("workers"):
        warnings.warn(f"the Dask scheduler {scheduler!r} has no worker connected yet: the work waits until one "
                      "joins", SfcoreWarning, stacklevel=3)
    return client, True


def finished(client: Any, futures: Iterable[Any], worker_timeout: float = 60.0,
             what: str = "task") -> Iterator[Any]:
    """Yield ``futures`` as they finish, in any order.

    Raises:
        SweepError: The cluster has had no worker for ``worker_timeout`` seconds with some of
            ``futures`` pending (every worker died, or none joined); Dask would wait for ever.
    """
    from distributed import wait

    remaining = set(futures)
    alone_since: float | None = None
    while remaining:
        try:
            done, remaining = wait(remaining, timeout=POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished in this poll
            done = set()
        yield from done
        if not remaining:
            break
        if client.nthreads():
            alone_since = None
        elif alone_since is None:
            alone_since = time.monotonic()
        elif time.monotonic() - alone_since > worker_timeout:
            raise SweepError(f"the Dask cluster has had no worker for {worker_timeout:g} s with {len(remaining)} "
                             f"{what}{'s' if len(remaining) > 1 else ''} pending: every worker has died or none "
                             "joined")
