"""numba's on-disk cache of sfcore's compiled kernels, kept whole: a change to any compiled
module recompiles every kernel.

numba checks a cached kernel against the stamp (modification time and size) of the file that
defines it, and no other. A kernel that calls a kernel of another file (`sfcore.stepping`'s
horizon loop inlines `sfcore.aba`'s ABA) therefore kept the old callee after only the callee's
file changed: the whole-horizon Monte Carlo ran the previous ABA, silently, until its own file
changed too (found when an edited ABA agreed with the closed loop to 3e-16 m instead of bit for
bit; a stale cache is also the likeliest cause of an earlier one-off failure of the threads test).
Here every sfcore kernel is stamped with one digest of the sources of every compiled module (a
file that imports numba) instead: what a kernel can call, and the constants it reads, live there
(``tests/test_compiled_cache.py`` holds the modules to that). The cache stays where numba keeps it
(``__pycache__`` beside the source, else the user's cache folder); a kernel of another package is
left to numba's own locators.

numba also rewrites a kernel's index (which compiled overload is in which data file) without a
lock: two processes compiling at once (a sweep's workers on a new install) each read the index,
pick the first free data file and write their own view back, so an overload is lost, or, when
the writes interleave, one overload's key names the other's code. sfcore's index files are read
and written under a file lock (`SfcoreIndexDataCacheFile`).
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from numba.core import caching

PACKAGE = Path(__file__).resolve().parent


def compiled_modules() -> list[Path]:
    """The package's files that import numba, in path order."""
    return [path for path in sorted(PACKAGE.rglob("*.py")) if _imports_numba(path.read_text(encoding="utf-8"))]


def _imports_numba(source: str) -> bool:
    return any(line.startswith(("import numba", "from numba")) for line in source.splitlines())


@functools.cache
def sources_digest() -> str:
    """SHA-256 of the sources of `compiled_modules`."""
    digest = hashlib.sha256()
    for path in compiled_modules():
        digest.update(str(path.relative_to(PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _ours(py_file: str) -> bool:
    return Path(py_file).resolve().is_relative_to(PACKAGE)


def _stamped(locator: Any) -> type:
    """``locator`` for sfcore's files only, each stamped with `sources_digest`."""

    class Stamped(locator):  # type: ignore[misc, valid-type]
        def get_source_stamp(self) -> tuple[str, str]:
            return ("sfcore", sources_digest())

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            return super().from_function(py_func, py_file) if _ours(py_file) else None

    Stamped.__name__ = Stamped.__qualname__ = f"Sfcore{locator.__name__}"
    return Stamped


def _numba(name: str) -> Any:
    """A class of numba's caching module by its name, public since numba 0.60, private before."""
    return getattr(caching, name, None) or getattr(caching, f"_{name}", None)


#: numba's own locators, in numba's order: a user's NUMBA_CACHE_DIR, ``__pycache__`` beside the
#: source, the user's cache folder (a read-only install).
_NUMBAS = [_numba(name) for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")]
_LOCATORS = [_stamped(locator) for locator in _NUMBAS if locator is not None]


@contextlib.contextmanager
def _locked(index_path: str, exclusive: bool) -> Iterator[None]:
    """Hold ``index_path``'s lock file (shared to read, exclusive to write); without one (a cache
    folder that cannot be written, so no process writes it either) go on unlocked.
    """
    try:
        handle = open(index_path + ".lock", "a")  # noqa: SIM115 - held for the block
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield


_INDEX_FILE = _numba("IndexDataCacheFile")


class SfcoreIndexDataCacheFile(_INDEX_FILE):  # type: ignore[misc, valid-type]
    """numba's index and data files of one kernel; for sfcore's kernels (the stamp of
    `_stamped`), a save (read the index, pick a data file, write both) is one step under an
    exclusive lock and a load reads under a shared one, so that concurrent processes neither drop
    each other's overloads nor pair a key with another overload's code.
    """

    def _ours(self) -> bool:
        return isinstance(self._source_stamp, tuple) and self._source_stamp[:1] == ("sfcore",)

    def save(self, key: Any, data: Any) -> None:
        """Save one overload as numba does, in one step under the index's exclusive lock; the
        first save of a process says, once, that the kernels are being compiled (a first run is
        otherwise silent for half a minute, issue 32).
        """
        if not self._ours():
            return super().save(key, data)
        _say_compiling()
        with _locked(self._index_path, exclusive=True):
            super().save(key, data)

    def load(self, key: Any) -> Any:
        """Load one overload as numba does (None if absent), under the index's shared lock."""
        if not self._ours():
            return super().load(key)
        with _locked(self._index_path, exclusive=False):
            return super().load(key)


@functools.cache
def _say_compiling() -> None:
    print("sfcore: compiling its kernels with numba, once per install or update (about 30-40 s on 2 cores); "
          "later runs load them from the cache", file=sys.stderr, flush=True)


def install() -> None:
    """Put the stamped locators first in numba's list and the locked index files in numba's
    cache (once); kernels defined after this use them. A numba without the list keeps its own
    locators (and numba's own check of each file alone).
    """
    impl = _numba("CacheImpl")
    locators = getattr(impl, "_locator_classes", None)
    if isinstance(locators, list) and len(_LOCATORS) == 3 and _LOCATORS[0] not in locators:
        locators[0:0] = _LOCATORS
    setattr(caching, _INDEX_FILE.__name__, SfcoreIndexDataCacheFile)  # Cache.__init__ builds one by this name


install()
