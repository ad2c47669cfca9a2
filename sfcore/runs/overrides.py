"""Changing a config from outside it: dotted keys (``motions.planned.k_s``), ``--set KEY=VALUE``
and a sweep's ``--set KEY=V1,V2,...``, values parsed as TOML.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .errors import ConfigError, UnknownConfigKeyError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


def located(path: Path | None, name: str) -> str:
    """Where a key is, for messages: ``FILE: KEY`` (``<config>`` for one built in code)."""
    return f"{path if path is not None else '<config>'}: {name}"


def set_dotted(data: dict[str, Any], dotted: str, value: Any, path: Path | None = None) -> None:
    """Set ``a.b.c`` in a nested dict; top-level keys live under the ``""`` section."""
    parts = dotted.split(".")
    if len(parts) == 1:
        parts = ["", *parts]
    node = data
    for part in parts[:-1]:
        if not isinstance(node, dict) or part not in node:
            raise UnknownConfigKeyError(f"{located(path, dotted)}: there is no {part!r} to set")
        node = node[part]
    if not isinstance(node, dict) or parts[-1] not in node:
        allowed = sorted(node) if isinstance(node, dict) else []
        raise UnknownConfigKeyError(f"{located(path, dotted)} is not a key of the config; the keys there are {allowed}")
    node[parts[-1]] = value


def parse_value(text: str) -> Any:
    """Parse one ``--set`` value as TOML (``20``, ``1e-3``, ``true``, ``[1, 2]``, ``"rk4"``);
    a bare word that is not TOML is taken as a string.
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignments(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as overrides ``{KEY: value}`` (values parsed as TOML).

    Raises:
        ConfigError: An item that is not ``KEY=VALUE``.
    """
    overrides = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set {item!r} should look like KEY=VALUE, e.g. noise.variance=[100,100]")
        overrides[name.strip()] = parse_value(value.strip())
    return overrides


def parse_grid(items: list[str]) -> dict[str, list[Any]]:
    """``--set KEY=V1,V2,...`` items as a sweep grid ``{KEY: [v1, v2, ...]}`` (values parsed as TOML;
    commas inside brackets belong to a vector).

    Raises:
        ConfigError: An item that is not ``KEY=V1,V2,...``.
    """
    grid: dict[str, list[Any]] = {}
    for item in items:
        name, sep, values = item.partition("=")
        if not sep or not name or not values:
            raise ConfigError(f"--set {item!r} should look like KEY=V1,V2,... e.g. motions.planned.k_s=10,35")
        grid[name.strip()] = [parse_value(v.strip()) for v in _split_values(values)]
    return grid


def _split_values(text: str) -> list[str]:
    """Split on commas that are not inside brackets, so that vectors can be swept."""
    parts, depth, current = [], 0, ""
    for char in text:
        depth += char == "["
        depth -= char == "]"
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    return [*parts, current]
