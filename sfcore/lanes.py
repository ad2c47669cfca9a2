"""Arithmetic on eight trials at once, for compiled kernels that put trials in the vector lanes.

A *lane tuple* holds one quantity of ``LANES`` = 8 trials: a numba ``UniTuple(float64, 8)``, an
SSA value that lives in registers. Each helper below does one operation on all eight lanes,
written out, so that a kernel made of them is straight-line code whose every statement loads,
computes and stores eight independent numbers. LLVM's SLP vectoriser packs such statements into
packed instructions (two ymm registers of four doubles under AVX2, one zmm under AVX-512), and
because a statement's eight loads come before its stores no aliasing question stops it. numba
leaves the SLP vectoriser off by default; `packed` turns it on for a kernel's compilations.

Every helper does, lane by lane, exactly the IEEE operation its name says, and nothing is fused
or reordered (no fast-math flags), so a lane's result depends on neither the lane, the kernel
that inlines the code, nor what numba had compiled or cached before.
Lane arrays are 2-D ``(rows, 8)``, C-contiguous: row ``i`` holds one quantity of the eight trials.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numba
from numba.core.compiler_lock import global_compiler_lock

#: Trials per lane group.
LANES = 8

_FLAGS = dict(cache=True, inline="always", error_model="numpy", boundscheck=False,
              fastmath=False)


@contextlib.contextmanager
def compiled_with_slp() -> Iterator[None]:
    """Numba's SLP vectoriser on for what is compiled inside (its default is off).

    The global compiler lock is held throughout, so no other thread compiles with the setting.
    A kernel compiled once is cached on disk with its packed code; code loaded from the cache is
    the same whatever the setting.
    """
    with global_compiler_lock:
        before = numba.config.SLP_VECTORIZE
        numba.config.SLP_VECTORIZE = 1
        try:
            yield
        finally:
            numba.config.SLP_VECTORIZE = before


def packed(kernel: numba.core.registry.CPUDispatcher) -> numba.core.registry.CPUDispatcher:
    """Make every compilation of ``kernel`` run with the SLP vectoriser on (`compiled_with_slp`):
    the ones its calls trigger and the ones a kernel calling it triggers (numba compiles through
    the dispatcher's ``compile`` in both cases). Decorate each kernel that holds lane code or
    calls one that does; a dispatch then costs what numba's does (a check per call cost 120 us).
    """
    unpacked = kernel.compile

    def compile(signature):  # type: ignore[no-untyped-def]
        with compiled_with_slp():
            return unpacked(signature)

    kernel.compile = compile
    return kernel


@numba.njit(**_FLAGS)
def load(a, i):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Row ``i`` of the lane array ``a``."""
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6], a[i, 7])


@numba.njit(**_FLAGS)
def store(a, i, x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``x`` into row ``i`` of the lane array ``a``."""
    a[i, 0] = x[0]
    a[i, 1] = x[1]
    a[i, 2] = x[2]
    a[i, 3] = x[3]
    a[i, 4] = x[4]
    a[i, 5] = x[5]
    a[i, 6] = x[6]
    a[i, 7] = x[7]


@numba.njit(**_FLAGS)
def splat(s):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The scalar ``s`` in every lane."""
    return (s, s, s, s, s, s, s, s)


@numba.njit(**_FLAGS)
def add(x, y):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``x + y``."""
    return (x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5], x[6] + y[6],
            x[7] + y[7])


@numba.njit(**_FLAGS)
def sub(x, y):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``x - y``."""
    return (x[0] - y[0], x[1] - y[1], x[2] - y[2], x[3] - y[3], x[4] - y[4], x[5] - y[5], x[6] - y[6],
            x[7] - y[7])


@numba.njit(**_FLAGS)
def mul(x, y):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``x * y``."""
    return (x[0] * y[0], x[1] * y[1], x[2] * y[2], x[3] * y[3], x[4] * y[4], x[5] * y[5], x[6] * y[6],
            x[7] * y[7])


@numba.njit(**_FLAGS)
def scale(s, x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``s * x`` for a scalar ``s``."""
    return (s * x[0], s * x[1], s * x[2], s * x[3], s * x[4], s * x[5], s * x[6], s * x[7])


@numba.njit(**_FLAGS)
def div(x, y):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``x / y``."""
    return (x[0] / y[0], x[1] / y[1], x[2] / y[2], x[3] / y[3], x[4] / y[4], x[5] / y[5], x[6] / y[6],
            x[7] / y[7])


@numba.njit(**_FLAGS)
def neg(x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``-x``."""
    return (-x[0], -x[1], -x[2], -x[3], -x[4], -x[5], -x[6], -x[7])
