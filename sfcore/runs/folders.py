"""Result folders that are all-new or all-old, and the checks a run passes before any work.

A run writes into a hidden sibling folder that is renamed into place at the end
(`result_folder`), every file through `write_atomic`; the output folder and the
memory a run needs are checked first (`check_output_folder`, `check_memory`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..exceptions import OutputFolderError, ResourceError
from ..simulation import NOISE_CHUNK_BYTES
from .config import ExperimentConfig

#: Set by the command line's SIGINT handler (`interrupts_remembered`). Python raises Ctrl-C's
#: KeyboardInterrupt wherever the main thread is, and where that is a callback from C (numba's
#: compiler, LLVM's object cache) the exception is printed and dropped: the run went on and
#: replaced the previous result (found by sending SIGINT to a run while numba compiled).
#: Checking the flag before a result is committed makes such a Ctrl-C count.
_INTERRUPTED = threading.Event()


@contextlib.contextmanager
def interrupts_remembered() -> Iterator[None]:
    """Within the block (main thread), a Ctrl-C also sets a flag that `check_interrupted` reads."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _INTERRUPTED.clear()

    def handler(signum: int, frame: Any) -> None:
        _INTERRUPTED.set()
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _INTERRUPTED.clear()


def check_interrupted() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C came and its exception was lost on the way."""
    if _INTERRUPTED.is_set():
        raise KeyboardInterrupt


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write a file so that readers see either the old or the whole new content."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    os.replace(tmp, path)


def memory_estimate(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Upper bound [bytes] of the memory a run of ``cfg`` needs for one motion's Monte Carlo: the
    end points ``8 trials T m`` with ``T`` the longest motion's samples (a potential-field motion
    may run to its time limit), one chunk of noise (at most 64 MiB), and the miss distances.
    """
    seconds = max(mo.time_limit if mo.kind == "potential_field" else
                  1.25 * (mo.hit_time or 2.0) if mo.kind in ("aligned", "optimised", "windup") else mo.duration
                  for mo in cfg.motions)
    samples = int(round(seconds / cfg.simulation.dt)) + 1
    trials = cfg.simulation.trials
    noise = min(NOISE_CHUNK_BYTES, 8 * max(1000, trials) * samples * n) if trials else 0
    return 8 * trials * samples * m + noise + 16 * trials


def available_memory() -> int | None:
    """MemAvailable from ``/proc/meminfo`` [bytes], or None where there is no such file."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_memory(cfg: ExperimentConfig, m: int, n: int) -> int:
    """Refuse, before any work, a run that would not fit in the available memory.

    Raises:
        ResourceError: With the estimate and what is available.
    """
    need = memory_estimate(cfg, m, n)
    have = available_memory()
    if have is not None and need > 0.9 * have:
        raise ResourceError(
            f"{cfg.where}: simulation.trials = {cfg.simulation.trials} would need about "
            f"{need / 2**30:.1f} GiB for one motion's end points and noise, but {have / 2**30:.1f} GiB "
            f"are available; use fewer trials (about {int(cfg.simulation.trials * 0.9 * have / need)} fit)")
    return need


def check_output_folder(out: Path) -> None:
    """Fail before any work if ``out`` cannot become a result folder (a file is in the way, a
    parent is a file, or its parent is not writable).

    Raises:
        OutputFolderError: With what is in the way.
    """
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"the output folder {out} is a file; remove it or choose another --out")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputFolderError(f"the output folder {out} would be inside {parent}, which is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFolderError(f"cannot write the output folder {out}: {parent} is not writable")


@contextlib.contextmanager
def result_folder(out: Path) -> Iterator[Path]:
    """Write a result folder all at once: into a hidden sibling, renamed into place at the end.

    An interrupted or failed run leaves the previous folder untouched (or no folder), never old
    and new files side by side. The swap itself runs with Ctrl-C deferred.
    """
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        yield staging
        check_interrupted()  # a Ctrl-C lost in a C callback must not let the new result replace the old
        with _interrupts_deferred():
            backup = None
            if out.exists():
                backup = out.with_name(f".{out.name}.{os.getpid()}.old")
                os.rename(out, backup)
            os.rename(staging, out)
            if backup is not None:
                shutil.rmtree(backup, ignore_errors=True)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT until the block is done (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *args: received.append(args))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            _INTERRUPTED.set()
            raise KeyboardInterrupt
