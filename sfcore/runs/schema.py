"""How a config key is declared: once, as a dataclass field with its kind, default, check and
meaning (`key`), read back as a `Key`; and the checks the keys share. `sfcore.runs.config`
declares its sections with these, `SCHEMA` is derived from them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..arguments import parse_axes
from ..exceptions import InvalidAxesError

MAX_TRIALS = 10_000_000

REQUIRED: Any = dataclasses.MISSING


# ---------------------------------------------------------------------------- checks
def must_be_positive(x: float) -> str | None:
    """A check: the value is > 0."""
    return None if x > 0 else "must be > 0"


def must_be_non_negative(x: float) -> str | None:
    """A check: the value is >= 0."""
    return None if x >= 0 else "must be >= 0"


def must_be_at_least_one(x: float) -> str | None:
    """A check: the value is >= 1."""
    return None if x >= 1 else "must be >= 1"


def one_of(*allowed: str) -> Callable[[Any], str | None]:
    """A check: the value is one of ``allowed``."""
    return lambda x: None if x in allowed else f"must be one of {list(allowed)}"


def distinct_names_from(*allowed: str) -> Callable[[Any], str | None]:
    """A check: the names are distinct and among ``allowed``."""
    return lambda x: None if set(x) <= set(allowed) and len(set(x)) == len(x) else \
        f"must be distinct names from {list(allowed)}"


def valid_axes(x: str) -> str | None:
    """A check: the output axes are a non-empty subset of ``xyz``."""
    try:
        parse_axes(x)
    except InvalidAxesError:
        return "must be a non-empty subset of 'xyz' without repeats, e.g. 'xy' or 'xyz'"
    return None


def trial_count(x: int) -> str | None:
    """A check: a trial count between 1 and `MAX_TRIALS`."""
    return None if 1 <= x <= MAX_TRIALS else f"must be between 1 and {MAX_TRIALS}"


def trial_counts(x: tuple[int, ...]) -> str | None:
    """A check: every entry is a trial count between 1 and `MAX_TRIALS`."""
    return None if all(1 <= c <= MAX_TRIALS for c in x) else f"must be trial counts between 1 and {MAX_TRIALS}"


def key(kind: str, default: Any = REQUIRED, check: Callable[[Any], str | None] | None = None,
        doc: str = "") -> Any:
    """A config key as a dataclass field: ``kind`` is one of ``str, int, float, bool, vector``
    (a list of numbers), ``floats`` (a number or a list of non-negative numbers), ``times`` (a
    list of non-negative numbers, may be empty), ``counts`` (a list of integers), ``table``,
    ``strings``; ``check`` returns an error message or None; ``doc`` gives the meaning and unit.
    """
    metadata = {"kind": kind, "check": check, "doc": doc}
    if isinstance(default, (list, tuple)):
        frozen = tuple(default)
        return field(default_factory=lambda: frozen, metadata=metadata)
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class Key:
    """One key of `SCHEMA`: its kind, default (``None`` when required and ``required``
    set), check and meaning, read from the field that declares it.
    """

    kind: str
    default: Any
    required: bool
    check: Callable[[Any], str | None] | None
    doc: str


def schema_of(cls: type) -> dict[str, Key]:
    """The `Key` of every field of a section's dataclass, by name."""
    keys = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get("kind") is None:
            continue
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        default = None if required else (f.default if f.default is not dataclasses.MISSING
                                         else list(f.default_factory()))  # type: ignore[misc,operator]
        keys[f.name] = Key(f.metadata["kind"], default, required, f.metadata["check"], f.metadata["doc"])
    return keys
