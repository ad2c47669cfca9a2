"""Argument checking at the API boundary: turn users' arguments into checked values, or raise a named error.

Every public function converts its arguments through these helpers, so that a wrong shape, a
NaN, a string where a number belongs, a complex number, a bool where a count belongs or an
unknown option is an `InvalidInputError` that names the argument,
what was expected and what was received, before any work is done.
"""

from __future__ import annotations

import functools
import numbers
import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import InvalidAxesError, InvalidInputError, ResourceError


def _describe(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 80 else text[:77] + "..."


def as_real_array(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as a float array of real numbers (any shape); refuse strings, ragged lists, objects,
    complex numbers and bools with an `InvalidInputError` naming ``name``.
    """
    if isinstance(x, (str, bytes, dict)):
        raise InvalidInputError(f"{name} should be an array of real numbers, got {_describe(x)}")
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as exc:  # ragged nested sequences
        raise InvalidInputError(f"{name} should be an array of real numbers, got {_describe(x)} ({exc})") from None
    if arr.dtype.kind not in "iuf":
        kind = {"c": "complex", "b": "boolean", "U": "text", "S": "bytes", "O": "non-numeric"}.get(arr.dtype.kind,
                                                                                                 str(arr.dtype))
        raise InvalidInputError(f"{name} should be an array of real numbers, got {kind} values: {_describe(x)}")
    return arr.astype(float, copy=False)


def as_vector(x: ArrayLike, name: str, size: int) -> np.ndarray:
    """``x`` as a finite float vector of shape ``(size,)``, or `InvalidInputError`."""
    arr = as_real_array(x, name)
    if arr.shape != (size,):
        raise InvalidInputError(f"{name} should have shape ({size},), its shape is {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} has NaN or infinite entries: {arr}")
    return arr


def as_points(x: ArrayLike, name: str, size: int) -> np.ndarray:
    """``x`` as a float array of shape ``(..., size)`` (NaN allowed: a sample that diverged), or
    `InvalidInputError`.
    """
    arr = as_real_array(x, name)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise InvalidInputError(f"{name} should have shape (..., {size}), its shape is {arr.shape}")
    return arr


def as_batch(x: ArrayLike, name: str, size: int) -> np.ndarray:
    """``x`` as a finite float array of shape ``(K, size)``, ``K >= 1``, or `InvalidInputError`."""
    arr = as_real_array(x, name)
    if arr.ndim != 2 or arr.shape[1] != size or arr.shape[0] < 1:
        raise InvalidInputError(f"{name} should have shape (K, {size}) with K >= 1, its shape is {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} has NaN or infinite entries")
    return arr


def per_joint(x: ArrayLike, name: str, n: int, nonnegative: bool = True) -> np.ndarray:
    """A scalar or an ``(n,)`` vector as an ``(n,)`` finite float vector (e.g. a noise variance)."""
    arr = as_real_array(x, name)
    if arr.ndim > 1 or arr.size not in (1, n):
        raise InvalidInputError(f"{name} should be a scalar or have {n} entries (one per joint), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or (nonnegative and np.any(arr < 0)):
        raise InvalidInputError(f"{name} should be finite{' and >= 0' if nonnegative else ''}, got {arr}")
    return np.broadcast_to(arr.ravel(), (n,)).copy()


def _is_integer(x: Any) -> bool:
    return isinstance(x, (numbers.Integral, np.integer)) and not isinstance(x, (bool, np.bool_))


def positive_int(x: Any, name: str) -> int:
    """``x`` as an int >= 1 (bools refused), or `InvalidInputError`."""
    if not _is_integer(x) or int(x) < 1:  # type: ignore[call-overload]
        raise InvalidInputError(f"{name} should be a positive integer, got {_describe(x)}")
    return int(x)  # type: ignore[call-overload]


def nonnegative_int(x: Any, name: str) -> int:
    """``x`` as an int >= 0 (bools refused), or `InvalidInputError`."""
    if not _is_integer(x) or int(x) < 0:  # type: ignore[call-overload]
        raise InvalidInputError(f"{name} should be a non-negative integer, got {_describe(x)}")
    return int(x)  # type: ignore[call-overload]


def real_number(x: Any, name: str, positive: bool = False, nonnegative: bool = False) -> float:
    """``x`` as a finite float (optionally > 0 or >= 0); bools, strings and complex refused."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.floating, np.integer)):
        raise InvalidInputError(f"{name} should be a real number, got {_describe(x)}")
    value = float(x)  # type: ignore[arg-type]
    if not np.isfinite(value) or (positive and value <= 0) or (nonnegative and value < 0):
        bound = " > 0" if positive else (" >= 0" if nonnegative else "")
        raise InvalidInputError(f"{name} should be a finite number{bound}, got {_describe(x)}")
    return value


#: The most control periods one motion may last (10^7: 2.8 hours at 1 ms; one joint's samples
#: alone would take 80 MB).
MAX_STEPS = 10**7


def bounded_duration(x: Any, name: str, dt: float) -> float:
    """``x`` as a duration [s] of at least one and at most `MAX_STEPS` control periods ``dt`` [s]
    (checked already), else `InvalidInputError` (a hit time of 1e-264 s was zero samples, and an
    index error deep in a planner).
    """
    value = real_number(x, name, positive=True)
    if value / dt < 0.5:
        raise InvalidInputError(f"{name} = {value:g} s is shorter than one control period, dt = {dt:g} s")
    if value / dt > MAX_STEPS:
        raise InvalidInputError(f"{name} = {value:g} s is {value / dt:.3g} control periods of {dt:g} s; "
                                f"at most {MAX_STEPS:.0e}")
    return value


def choice(x: Any, name: str, options: Sequence[str]) -> str:
    """``x`` if it is one of ``options``, else `InvalidInputError` listing them."""
    if not isinstance(x, str) or x not in options:
        raise InvalidInputError(f"{name} should be one of {tuple(options)}, got {_describe(x)}")
    return x


def optional_name(x: Any, name: str) -> str | None:
    """``x`` if it is None or a string (a frame's or a joint's name), else `InvalidInputError`."""
    if x is not None and not isinstance(x, str):
        raise InvalidInputError(f"{name} should be a name (a string) or None, got {_describe(x)}")
    return x


def as_path(x: Any, name: str) -> Path:
    """``x`` as a `pathlib.Path` if it is a ``str`` or an ``os.PathLike``, else `InvalidInputError`."""
    if not isinstance(x, (str, os.PathLike)):
        raise InvalidInputError(f"{name} should be a file path (str or pathlib.Path), got {_describe(x)}")
    return Path(x)


def parse_axes(axes: str) -> tuple[int, ...]:
    """Indices of the output axes ``axes`` (a non-empty subset of ``"xyz"``)."""
    if not isinstance(axes, str) or not axes:
        raise InvalidAxesError(f"axes should be a non-empty string over 'xyz', got {axes!r}")
    if any(c not in "xyz" for c in axes) or len(set(axes)) != len(axes):
        raise InvalidAxesError(
            f"axes {axes!r} is not a subset of 'xyz' without repeats; use e.g. 'xyz', 'xy' or 'xz'"
        )
    return tuple("xyz".index(c) for c in axes)


#: How long [s] `available_memory` answers from its last read.
MEMORY_REREAD = 1.0
_MEMORY_READ: list[Any] = []  # [when (time.monotonic), what] of the last read


def available_memory() -> int | None:
    """MemAvailable from ``/proc/meminfo`` [bytes], or None where there is no such file; read at
    most every `MEMORY_REREAD` seconds (a read cost 1 ms, 3 % of a prediction inside the best
    motion's optimiser, which asks thousands of times).
    """
    now = time.monotonic()
    if _MEMORY_READ and now - _MEMORY_READ[0] < MEMORY_REREAD:
        return _MEMORY_READ[1]
    have = None
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    have = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        have = None
    _MEMORY_READ[:] = [now, have]
    return have


def check_fits_in_memory(need: int, what: str, advice: str) -> None:
    """Refuse, before allocating, arrays of ``need`` bytes that would not fit in 90 % of the
    memory available, rather than let numpy raise a bare MemoryError or the system swap.

    Raises:
        ResourceError: With ``what`` needs it, what is available, and ``advice``.
    """
    have = available_memory()
    if have is not None and need > 0.9 * have:
        raise ResourceError(f"{what} would need about {need / 2**30:.1f} GiB, but {have / 2**30:.1f} GiB are "
                            f"available; {advice}")


F = TypeVar("F", bound=Callable[..., Any])


def keyword_only_since(*names: str, head: int = 3) -> Callable[[F], F]:
    """Accept, with a DeprecationWarning, the arguments ``names`` given positionally after the
    ``head`` positional ones, for a function whose signature made them keyword-only (the
    planners' shared head ``(arm, target, hit_time, *, q0, ...)``).
    """
    def decorate(function: F) -> F:
        @functools.wraps(function)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if len(args) > head:
                extra = args[head:]
                if len(extra) > len(names):
                    raise TypeError(f"{function.__name__} takes {head} positional arguments, got {len(args)}")
                given = dict(zip(names, extra))
                warnings.warn(f"{function.__module__.rsplit('.', 1)[0]}.{function.__name__}: give "
                              f"{', '.join(f'{n}=' for n in given)} by name (they are "
                              f"keyword-only, after (arm, target, hit_time))", DeprecationWarning, stacklevel=2)
                clash = sorted(set(given) & set(kwargs))
                if clash:
                    raise TypeError(f"{function.__name__} got {clash} both by position and by name")
                args, kwargs = args[:head], {**given, **kwargs}
            return function(*args, **kwargs)
        return wrapper  # type: ignore[return-value]
    return decorate
