"""Result folders that are all-new or all-old, and the checks a run passes before any work.

A run writes into a hidden sibling folder that is renamed into place at the end
(`result_folder`), every file through `write_atomic`; the output folder is checked first
(`check_output_folder`, `check_replaceable`). One writer
at a time holds a folder (`folder_lock`, an advisory lock the system drops when its process
dies, even by SIGKILL); what a killed writer left (a hidden ``.partial`` folder, or the
previous result set aside as ``.old`` mid-swap) is cleaned up, or put back, by the next.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import shutil
import signal
import tempfile
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..exceptions import SfcoreWarning
from .errors import FolderBusyError, OutputFolderError

#: Set by the command line's SIGINT handler (`interrupts_remembered`). Python raises Ctrl-C's
#: KeyboardInterrupt wherever the main thread is, and where that is a callback from C (numba's
#: compiler, LLVM's object cache) the exception is printed and dropped: the run went on and
#: replaced the previous result (found by sending SIGINT to a run while numba compiled).
#: Checking the flag before a result is committed makes such a Ctrl-C count. Where the handler's
#: exception lands in a compiled function's call, numba's dispatcher reports it as a SystemError
#: ("returned a result with an exception set"; a CI run's SIGTERM, session 30): any exception
#: raised once the flag is set is taken for the stop.
_INTERRUPTED = threading.Event()


#: The signals a run stops on as on Ctrl-C: SIGTERM is what schedulers, ``timeout`` and ``kill`` send.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: The last stop signal received within `interrupts_remembered` (for the exit code, 128 + it).
last_signal: list[int] = []


@contextlib.contextmanager
def interrupts_remembered() -> Iterator[None]:
    """Within the block (main thread), Ctrl-C and SIGTERM raise KeyboardInterrupt and set a flag
    that `check_interrupted` reads; `last_signal` says which came.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _INTERRUPTED.clear()
    last_signal.clear()

    def handler(signum: int, frame: Any) -> None:
        _INTERRUPTED.set()
        last_signal[:] = [signum]
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield
    except Exception as exc:
        if _INTERRUPTED.is_set():  # what the stop turned into on its way out (see `_INTERRUPTED`)
            raise KeyboardInterrupt from exc
        raise
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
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
        raise OutputFolderError(f"cannot write the output folder {out}: {parent} is not writable "
                                "(choose another --out)")
    if out.resolve() == Path(out.resolve().anchor):
        raise OutputFolderError(f"the output folder {out} is the file system's root; choose a folder under it")


def check_replaceable(out: Path, digest: str, replace: bool = False) -> None:
    """Refuse, before any work, to replace what ``out`` holds unless it is a result of the same
    config (a rerun) or ``replace`` is set (``--force``): another config's result, or files that
    are no sfcore result at all, are not overwritten without a word.

    Raises:
        OutputFolderError: Naming what is there and how to go on.
    """
    if replace or not out.is_dir() or not any(out.iterdir()):
        return
    results = out / "results.json"
    if not results.is_file():
        raise OutputFolderError(f"the output folder {out} holds files that are not an sfcore result; choose another "
                                "--out, or pass --force to replace them")
    try:
        found = json.loads(results.read_text())
    except (OSError, ValueError):
        found = {}
    if not isinstance(found, dict) or found.get("config_sha256") != digest:
        name = found.get("name", "?") if isinstance(found, dict) else "?"
        raise OutputFolderError(f"the output folder {out} holds the result of another config ({name!r}, sha256 "
                                f"{str(found.get('config_sha256', '?'))[:12] if isinstance(found, dict) else '?'}); "
                                "choose another --out, or pass --force to replace it")


def kept_message(out: Path) -> str:
    """What an interrupted or failed write of ``out`` leaves: the previous result, or nothing."""
    return (f"the previous result in {out} is left as it was" if (out / "results.json").is_file() or
            (out.is_dir() and any(out.iterdir())) else f"no result was written to {out}")


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


@contextlib.contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Hold ``out`` for one writer: another ``sfcore run`` or ``sweep`` of the same folder is
    refused at once, naming this process. The lock (``fcntl.flock`` on ``.<name>.lock`` beside
    the folder) goes when the process ends, however it ends: a killed writer never leaves the
    folder held.

    Raises:
        FolderBusyError: Another process holds the folder (its pid and command are given).
    """
    out = Path(out)
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    path = _lock_path(out)
    try:
        handle = open(path, "a+")  # noqa: SIM115 - held for the whole block
    except OSError as exc:
        raise OutputFolderError(f"cannot write beside the output folder {out}: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise FolderBusyError(f"{out} is being written by {holder}; wait for it to finish or choose another "
                                  "--out") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"process {os.getpid()} ({' '.join(_command_line())})")
        handle.flush()
        try:
            yield
        finally:
            handle.truncate(0)
            fcntl.flock(handle, fcntl.LOCK_UN)
    finally:
        handle.close()


def _command_line() -> list[str]:
    try:
        return Path("/proc/self/cmdline").read_bytes().decode(errors="replace").split("\0")[:-1][:6]
    except OSError:
        return ["sfcore"]


def clean_stale(out: Path) -> list[str]:
    """Remove what a killed writer of ``out`` left beside it, and put back a previous result it
    had set aside mid-swap; call with `folder_lock` held. Returns what was done, one line each.
    """
    done: list[str] = []
    if not out.parent.is_dir():
        return done
    partial = re.compile(rf"^\.{re.escape(out.name)}\.[A-Za-z0-9_]{{8}}\.partial$")
    old = re.compile(rf"^\.{re.escape(out.name)}\.\d+\.old$")
    for entry in sorted(out.parent.iterdir()):
        if partial.match(entry.name) and entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
            done.append(f"removed {entry.name}, a partial result of an interrupted run")
        elif old.match(entry.name) and entry.is_dir():
            if not out.exists():
                os.rename(entry, out)
                done.append(f"put back the previous result of {out} from {entry.name} (a run was killed mid-swap)")
            else:
                shutil.rmtree(entry, ignore_errors=True)
                done.append(f"removed {entry.name}, a previous result already replaced")
    return done


@contextlib.contextmanager
def result_folder(out: Path) -> Iterator[Path]:
    """Write a result folder all at once: into a hidden sibling, renamed into place at the end.

    An interrupted or failed run leaves the previous folder untouched (or no folder), never old
    and new files side by side. The swap itself runs with Ctrl-C deferred.
    """
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for line in clean_stale(out):
        warnings.warn(line, SfcoreWarning, stacklevel=3)
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    except OSError as exc:
        raise OutputFolderError(f"cannot write the output folder {out}: {exc.strerror}; {kept_message(out)}") from None
    umask = os.umask(0)
    os.umask(umask)
    staging.chmod(0o777 & ~umask)  # mkdtemp's 0700 would keep the result from the user's group
    try:
        try:
            yield staging
            check_interrupted()  # a Ctrl-C lost in a C callback must not let the new result replace the old
        except KeyboardInterrupt:
            raise KeyboardInterrupt(kept_message(out)) from None
        except Exception as exc:
            if _INTERRUPTED.is_set():  # the stop, turned into another exception by the code it hit
                raise KeyboardInterrupt(kept_message(out)) from None
            if not isinstance(exc, OSError) or isinstance(exc, OutputFolderError) or exc.errno not in _WRITE_ERRORS:
                raise
            raise OutputFolderError(f"writing the result into {out} failed ({exc.strerror}); "
                                    f"{kept_message(out)}") from exc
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


#: The errors of a write that failed for want of room or access (a full disk, a quota, a
#: read-only or vanished file system), said in one line with what was kept.
_WRITE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO, errno.ENOENT,
                 errno.EFBIG}


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT until the block is done (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[Any] = []
    previous = {sig: signal.signal(sig, lambda *args: received.append(args)) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        if received:
            _INTERRUPTED.set()
            last_signal[:] = [received[-1][0]]
            raise KeyboardInterrupt
