"""A config's ``plugins``: the Python files (or modules) that register a user's own planner,
controller or noise kinds (`sfcore.runs.registry.register`), imported before the config's kinds
are read, so that ``sfcore run``, sweeps and Dask workers all know them::

    plugins = ["my_controller.py"]        # beside the config, or an importable module name

    [controller]
    kind = "my_controller"

A file is imported once per process (by its resolved path); running it again would register
the same kinds again, which changes nothing.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from hashlib import sha1
from pathlib import Path

from .errors import ConfigError
from .overrides import located


def resolved_plugins(entries: tuple[str, ...], path: Path | None) -> tuple[str, ...]:
    """The entries with each ``.py`` file made absolute against the config's folder."""
    base = Path.cwd() if path is None else path.parent
    return tuple(str((base / entry).resolve()) if entry.endswith(".py") else entry for entry in entries)


def import_plugins(entries: tuple[str, ...], path: Path | None) -> None:
    """Import every plugin (`resolved_plugins` first).

    Raises:
        ConfigError: A file that does not exist, a module that cannot be found, or a plugin that
            raised on import (its error in the message), naming ``plugins``.
    """
    for entry in entries:
        where = located(path, f"plugins ({entry})")
        try:
            if entry.endswith(".py"):
                _import_file(Path(entry), where)
            else:
                importlib.import_module(entry)
        except ConfigError:
            raise
        except ModuleNotFoundError as exc:
            raise ConfigError(f"{where}: no module {exc.name!r}; give a .py file beside the config, or a module "
                              f"on the Python path") from None
        except Exception as exc:  # noqa: BLE001 - a user's file: report whatever it raised
            raise ConfigError(f"{where}: importing it raised {type(exc).__name__}: {exc}") from exc


def _import_file(file: Path, where: str) -> None:
    if not file.is_file():
        raise ConfigError(f"{where}: no such file")
    name = f"sfcore_plugin_{file.stem}_{sha1(str(file).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]  # a failed import is tried again next time
        raise
