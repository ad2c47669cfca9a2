"""numba's cache of sfcore's kernels: each one stamped with the digest of all of sfcore's sources,
so that a change to a callee's file recompiles its callers (numba alone checks only the
caller's own file); kernels of other packages keep numba's own stamp."""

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


def test_the_digest_follows_every_source_file(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    monkeypatch.setattr(compiled_cache, "PACKAGE", tmp_path)
    compiled_cache.sources_digest.cache_clear()
    try:
        before = compiled_cache.sources_digest()
        (tmp_path / "sub" / "b.py").write_text("y = 3\n")  # a callee's file, not the caller's
        compiled_cache.sources_digest.cache_clear()
        assert compiled_cache.sources_digest() != before
    finally:
        compiled_cache.sources_digest.cache_clear()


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
