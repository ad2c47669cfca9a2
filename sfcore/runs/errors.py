"""The application wing's errors: a config that cannot be used, a sweep that cannot run where it
was asked to, a result folder that cannot be written. All are `sfcore.SfcoreError`, so one
``except sfcore.SfcoreError`` still catches everything sfcore raises; the core never raises them.
"""

from __future__ import annotations

from ..exceptions import SfcoreError


class ConfigError(SfcoreError):
    """An experiment config that cannot be used; the message names the file and the key."""


class ConfigSyntaxError(ConfigError):
    """The config file is not valid TOML (or not UTF-8 text)."""


class UnknownConfigKeyError(ConfigError):
    """A section or key that the config schema does not have."""


class MissingConfigKeyError(ConfigError):
    """A required config key is absent."""


class ConfigTypeError(ConfigError):
    """A config value of the wrong type."""


class ConfigValueError(ConfigError):
    """A config value of the right type but out of range or not among the allowed choices."""


class SweepError(SfcoreError):
    """A sweep (or a run on a Dask cluster) cannot run its cases where it was asked to: no
    scheduler there, or no worker left.
    """


class OutputFolderError(SfcoreError, OSError):
    """A result folder cannot be written where it was asked for."""


class FolderBusyError(OutputFolderError):
    """Another process is writing the same result folder."""



def in_context(exc: SfcoreError, where: str) -> SfcoreError:
    """The same error (same type, for callers that catch it) with the config file and key first."""
    exc.args = (f"{where}: {exc}", *exc.args[1:])
    return exc
