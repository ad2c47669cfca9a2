"""numba's cache of sfcore's kernels: each one stamped with the digest of all of sfcore's sources,
so that a change to a callee's file recompiles its callers (numba alone checks only the
caller's own file); kernels of other packages keep numba's own stamp."""

import ast
import os
import subprocess
import sys

import numba
import pytest

import sfcore
from sfcore import compiled_cache
from sfcore.aba import _aba_rows
from sfcore.stepping import horizon_rows


@pytest.mark.parametrize("kernel", [_aba_rows, horizon_rows])
def test_sfcore_kernels_carry_the_digest_of_all_sources(kernel):
    locator = kernel._cache._impl.locator
    assert type(locator).__name__.startswith("Sfcore")
    assert locator.get_source_stamp() == ("sfcore", compiled_cache.sources_digest())


def test_the_digest_follows_every_compiled_module(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("import numba\nx = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("from numba import njit\ny = 2\n")
    (tmp_path / "c.py").write_text("z = 3  # no kernel here\n")
    monkeypatch.setattr(compiled_cache, "PACKAGE", tmp_path)
    compiled_cache.sources_digest.cache_clear()
    try:
        assert [p.name for p in compiled_cache.compiled_modules()] == ["a.py", "b.py"]
        before = compiled_cache.sources_digest()
        (tmp_path / "c.py").write_text("z = 4\n")
        compiled_cache.sources_digest.cache_clear()
        assert compiled_cache.sources_digest() == before
        (tmp_path / "sub" / "b.py").write_text("from numba import njit\ny = 3\n")  # a callee's file
        compiled_cache.sources_digest.cache_clear()
        assert compiled_cache.sources_digest() != before
    finally:
        compiled_cache.sources_digest.cache_clear()


def test_kernels_read_constants_of_compiled_modules_only():
    """numba freezes the globals a kernel reads: a constant imported from a module outside the
    digest could change without recompiling it, so compiled modules import constants
    (UPPER_CASE names) only from compiled modules."""
    compiled = {p.relative_to(compiled_cache.PACKAGE).with_suffix("").as_posix().replace("/", ".")
                for p in compiled_cache.compiled_modules()}
    offending = []
    for path in compiled_cache.compiled_modules():
        package = path.relative_to(compiled_cache.PACKAGE).parent.parts
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom) or not node.level:
                continue
            base = list(package[: len(package) - (node.level - 1)])
            module = ".".join(base + (node.module.split(".") if node.module else []))
            constants = [a.name for a in node.names if a.name.lstrip("_").isupper()]
            if constants and module not in compiled:
                offending.append((path.name, module, constants))
    assert not offending, offending


def test_kernels_of_other_packages_keep_numbas_stamp():
    @numba.njit(cache=True)
    def elsewhere(x):  # pragma: no cover - compiled
        return x + 1

    assert elsewhere(1) == 2
    locator = elsewhere._cache._impl.locator
    assert not type(locator).__name__.startswith("Sfcore")
    assert locator.get_source_stamp() != ("sfcore", compiled_cache.sources_digest())


def test_installing_twice_adds_the_locators_once():
    before = list(numba.core.caching.CacheImpl._locator_classes)
    sfcore.compiled_cache.install()
    assert numba.core.caching.CacheImpl._locator_classes == before
    assert sum(c.__name__.startswith("Sfcore") for c in before) == 3


_LOAD_ORDER = """
import hashlib, sys
import numpy as np
import sfcore
from sfcore.aba_lanes import aba_batch
from sfcore.aba_derivatives import aba_derivatives_batch
from sfcore.inverse_dynamics import rnea_batch
arm = sfcore.Arm.from_example("ur5")
rng = np.random.default_rng(0)
q, v, tau = rng.uniform(-3, 3, (50, 6)), rng.normal(0, 2, (50, 6)), rng.normal(0, 5, (50, 6))
kernels = {"aba": lambda threads: aba_batch(arm.dynamics, q, v, tau, np.empty_like(q), threads=threads),
           "rnea": lambda threads: rnea_batch(arm.dynamics, q, v, tau, np.empty_like(q), threads=threads),
           "aba_derivatives": lambda threads: np.concatenate(
               [x.ravel() for x in aba_derivatives_batch(arm.dynamics, q, v, tau, threads=threads)])}
for name, kernel in kernels.items():
    parallel = kernel(2)  # the threaded kernel loaded before the one-thread kernel
    print(name, np.array_equal(parallel, kernel(1)))
"""


@pytest.mark.slow
def test_threaded_and_one_thread_kernels_agree_bit_for_bit_whatever_loads_first():
    """With reassociation allowed, the threaded ABA loaded from the cache before the one-thread
    one ran its own re-optimised copy of the per-row kernel: results differed in the last bits
    (1e-14) from one thread's, depending on which kernel a process happened to load first."""
    import subprocess
    import sys

    for _ in range(2):  # the first run may compile (and then agree trivially); the second loads from the cache
        out = subprocess.run([sys.executable, "-c", _LOAD_ORDER], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["aba", "True", "rnea", "True", "aba_derivatives", "True"], out.stdout


def _save_and_load(args):
    path, worker, rounds = args
    index = compiled_cache.SfcoreIndexDataCacheFile(cache_path=path, filename_base="kernel-1.py311",
                                                    source_stamp=("sfcore", "digest"))
    wrong = missing = 0
    for r in range(rounds):
        key = ("overload", worker, r % 3)
        index.save(key, ("code of", key))
        got = index.load(key)
        missing += got is None
        wrong += got is not None and got != ("code of", key)
    return wrong, missing


def test_processes_compiling_at_once_neither_lose_nor_swap_overloads(tmp_path):
    """numba rewrites a kernel's index unlocked: eight processes saving overloads of one kernel at
    once lost 7-12 entries and once loaded another overload's data for a key in this loop (numba's
    own `IndexDataCacheFile`); under the lock, none."""
    import multiprocessing

    from sfcore.aba import _aba_rows

    assert isinstance(_aba_rows._cache._cache_file, compiled_cache.SfcoreIndexDataCacheFile)
    with multiprocessing.get_context("fork").Pool(8) as pool:
        counts = pool.map(_save_and_load, [(str(tmp_path), worker, 400) for worker in range(8)])
    assert counts == [(0, 0)] * 8
    assert {p.name for p in tmp_path.iterdir() if p.suffix == ".nbc"} == {
        f"kernel-1.py311.{i}.nbc" for i in range(1, 25)}  # one data file for each of the 24 overloads


@pytest.mark.slow
def test_a_first_compile_says_so_once_and_a_cached_run_is_quiet(tmp_path):
    """Issue 32: a first run was silent for half a minute while numba compiled."""
    code = "import numpy as np; from sfcore.sign_convention import positive_first; positive_first(np.ones(2))"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))

    def stderr() -> str:
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stderr

    first = stderr()
    assert first.count("sfcore: compiling its kernels with numba") == 1, first
    assert "compiling" not in stderr()
