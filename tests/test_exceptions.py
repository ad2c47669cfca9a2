"""The error and warning families (sfcore.exceptions): every error an SfcoreError, every warning an SfcoreWarning."""

import sfcore
from sfcore import SfcoreError


def test_every_error_is_an_sfcore_error():
    for name in sfcore.__all__:
        obj = getattr(sfcore, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and not issubclass(obj, Warning):
            assert issubclass(obj, SfcoreError), name


def test_warnings_are_sfcore_warnings():
    assert issubclass(sfcore.exceptions.SingularPostureWarning, sfcore.SfcoreWarning)
    assert issubclass(sfcore.SfcoreWarning, UserWarning)


def test_the_top_level_exports_a_few_errors_to_catch():
    exported = [name for name in sfcore.__all__ if name.endswith(("Error", "Warning"))]
    assert len(exported) <= 10 and "SfcoreError" in exported and "UrdfError" in exported
