"""The error and warning families (sfcore.exceptions): every error an SfcoreError, every warning an SfcoreWarning."""

import sfcore
from sfcore import (
    SfcoreError,
)


def test_every_error_is_an_sfcore_error():
    for name in sfcore.__all__:
        obj = getattr(sfcore, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and not issubclass(obj, Warning):
            assert issubclass(obj, SfcoreError), name


def test_warnings_are_sfcore_warnings():
    assert issubclass(sfcore.SingularPostureWarning, sfcore.SfcoreWarning)
    assert issubclass(sfcore.SfcoreWarning, UserWarning)


def test_the_config_errors_are_one_family_exported_by_the_core():
    import sfcore.exceptions as exceptions

    for name in ("ConfigSyntaxError", "UnknownConfigKeyError", "MissingConfigKeyError", "ConfigTypeError",
                 "ConfigValueError"):
        cls = getattr(sfcore, name)
        assert cls is getattr(exceptions, name) and issubclass(cls, sfcore.ConfigError)
    assert issubclass(sfcore.ConfigError, sfcore.SfcoreError)
