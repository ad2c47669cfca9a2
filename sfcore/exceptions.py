"""Exceptions and warnings raised by sfcore.

Every error sfcore raises on purpose derives from `SfcoreError`, so callers can catch
the whole family at once; each subclass names one kind of mistake and its message says what
was wrong and what would be right.
"""

from __future__ import annotations

from collections.abc import Iterable


class SfcoreError(Exception):
    """Root of every error raised by sfcore."""


class UrdfError(SfcoreError):
    """A URDF that cannot be turned into an arm model."""


class UrdfNotFoundError(UrdfError, FileNotFoundError):
    """The URDF file does not exist."""


class UrdfParseError(UrdfError):
    """The URDF is not well-formed XML, or Pinocchio cannot parse it."""


class InvalidInertiaError(UrdfError):
    """A link has a non-positive mass or an inertia tensor that is not positive definite."""


class UnsupportedJointError(UrdfError):
    """A joint type sfcore cannot handle on the kinematic chain (spherical, planar, ...)."""


class FloatingBaseError(UnsupportedJointError):
    """The model has a floating base; sfcore handles fixed-base serial arms."""


class BranchingTreeError(UrdfError):
    """The kinematic tree branches and no tip frame was given to choose a chain."""

    def __init__(self, leaves: Iterable[str]):
        self.leaves = list(leaves)
        super().__init__(
            "the kinematic tree branches, so the end of the chain is ambiguous; pass tip= one of "
            f"the leaf frames {self.leaves}"
        )


class UnknownFrameError(SfcoreError, KeyError):
    """A frame name that the model does not have."""

    def __init__(self, name: str, available: Iterable[str]):
        self.name = name
        self.available = list(available)
        super().__init__(f"unknown frame {name!r}; the model has the frames {self.available}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnknownRobotError(SfcoreError, KeyError):
    """A robot name that sfcore cannot find among example-robot-data's arms."""

    def __init__(self, name: str, available: Iterable[str]):
        import difflib

        self.name = name
        self.available = sorted(set(available))
        close = difflib.get_close_matches(str(name), self.available, n=3, cutoff=0.75)
        hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
        super().__init__(f"unknown robot {name!r}; {hint}`sfcore robots` lists the curated arms and `sfcore robots "
                         f"--all` every URDF of example-robot-data ({len(self.available)} names)")

    def __str__(self) -> str:
        return str(self.args[0])


class InvalidAxesError(SfcoreError, ValueError):
    """An output-axes spec that is not a non-empty subset of 'xyz'."""


class InvalidInputError(SfcoreError, ValueError):
    """An array of the wrong shape, or with NaN or infinite entries, or a value out of range."""


class UnstableControllerError(InvalidInputError):
    """A feedback controller whose closed loop, linearised at the start posture, is unstable (an
    eigenvalue of the discrete closed loop outside the unit circle); the message gives it.
    """


class SingularPostureError(SfcoreError):
    """The output controllability matrix lost rank (a kinematic singularity)."""


class UnreachableError(SfcoreError):
    """A task-space point the arm cannot reach."""


class PlanningError(SfcoreError):
    """A planner ended without doing what it was asked (see the trajectory's status)."""


class IKConvergenceError(SfcoreError):
    """Inverse kinematics did not converge at a sample."""





class ResourceError(SfcoreError, MemoryError):
    """A run would need more memory than the machine has."""








class SfcoreWarning(UserWarning):
    """Root of every warning issued by sfcore."""


class UrdfWarning(SfcoreWarning):
    """A URDF loaded despite a problem that does not affect the arm's dynamics (or strict=False)."""


class DivergenceWarning(SfcoreWarning):
    """Some Monte Carlo trials diverged (their state became non-finite or too fast to resolve)."""


class SingularPostureWarning(SfcoreWarning):
    """The output controllability matrix lost rank at a posture."""


class ControllerWarning(SfcoreWarning):
    """A controller runs where it is unstable (allowed by the user), or saturated the torque."""


#: The application wing's errors, defined in `sfcore.runs.errors` since 0.2; here they resolve
#: there on first use, with a DeprecationWarning (0.1.0 defined them in this module).
_MOVED_TO_RUNS = ("ConfigError", "ConfigSyntaxError", "UnknownConfigKeyError", "MissingConfigKeyError",
                  "ConfigTypeError", "ConfigValueError", "SweepError", "OutputFolderError", "FolderBusyError")


def __getattr__(name: str) -> type:
    if name in _MOVED_TO_RUNS:
        import importlib
        import warnings

        warnings.warn(f"sfcore.exceptions.{name} is now sfcore.runs.{name}", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module("sfcore.runs.errors"), name)  # the wing, lazily: see the page
    raise AttributeError(f"module 'sfcore.exceptions' has no attribute {name!r}")

