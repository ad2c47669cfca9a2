"""What a long run prints while it works: one line when a stage starts, one when it ends with its
time, and a line at least every `HEARTBEAT` seconds in between, on standard error. A piped or
logged run is then never silent (issue 32: a UR5 run printed nothing for 2 min 27 s through a
pipe), and on a terminal the Monte Carlo's own bars show the trials as before.

    with stage("planning windup (windup)", enabled=progress is not False):
        ...
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

#: The longest a running stage stays silent [s].
HEARTBEAT = 5.0


@contextmanager
def stage(label: str, enabled: bool = True, stream: TextIO | None = None,
          heartbeat: float = HEARTBEAT) -> Iterator[None]:
    """Say that ``label`` runs, every ``heartbeat`` seconds that it still does, and how long it took.

    Args:
        label: What the stage does, e.g. ``"planning windup (windup)"``.
        enabled: False prints nothing (``progress=False`` of the API).
        stream: Where the lines go (default: standard error, read when the stage starts).
        heartbeat: Seconds between the "still running" lines.
    """
    if not enabled:
        yield
        return
    out = sys.stderr if stream is None else stream
    started = time.perf_counter()
    done = threading.Event()

    def beat() -> None:
        while not done.wait(heartbeat):
            _say(out, f"  {label}: still running, {time.perf_counter() - started:.0f} s")

    _say(out, f"{label} ...")
    thread = threading.Thread(target=beat, name="sfcore-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        _say(out, f"{label}: {time.perf_counter() - started:.1f} s")


def _say(out: TextIO, line: str) -> None:
    print(line, file=out, flush=True)
