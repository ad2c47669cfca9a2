"""The application wing's errors (sfcore.runs.errors), and where 0.1.0's names for them went."""



def test_the_application_errors_live_in_the_wing_and_the_old_names_still_resolve():
    """Issue 22: the config, sweep and folder errors are the wing's (sfcore.runs.errors); the core
    never raises them. 0.1.0's names (sfcore.ConfigError, sfcore.exceptions.ConfigError, and the
    exceptions the top level no longer exports) resolve to the same classes, with a warning."""
    import warnings

    import pytest

    import sfcore.runs
    import sfcore.runs.errors as errors

    for name in ("ConfigSyntaxError", "UnknownConfigKeyError", "MissingConfigKeyError", "ConfigTypeError",
                 "ConfigValueError"):
        assert issubclass(getattr(errors, name), errors.ConfigError) and getattr(sfcore.runs, name) is getattr(
            errors, name)
    for name in ("ConfigError", "SweepError", "OutputFolderError", "FolderBusyError"):
        cls = getattr(errors, name)
        assert issubclass(cls, sfcore.SfcoreError) and name not in sfcore.__all__
        with pytest.warns(DeprecationWarning, match=f"sfcore.runs.{name}"):
            assert getattr(sfcore, name) is cls
        with pytest.warns(DeprecationWarning, match=f"sfcore.runs.{name}"):
            assert getattr(sfcore.exceptions, name) is cls
    with pytest.warns(DeprecationWarning, match="sfcore.exceptions.UrdfNotFoundError"):
        assert sfcore.UrdfNotFoundError is sfcore.exceptions.UrdfNotFoundError
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sfcore.SfcoreError is sfcore.exceptions.SfcoreError  # what users catch: no warning
    with pytest.raises(AttributeError, match="no_such_name"):
        sfcore.no_such_name  # noqa: B018
