"""sfcore: plan arm motions whose disturbance-induced end-point error runs along the path.

The flat public API of the core; see the README and the docs for a tour. The application wing (configs,
runs, sweeps, tuning, the arm suite, the paper's analyses, the command line) is
`sfcore.runs`, built on this API; the core never imports it.
"""

import os as _os

# Pinocchio's batched dynamics open one OpenMP region per time step. With the default (active)
# wait policy the idle threads spin between regions, which is free on a quiet machine but makes
# a shared one collapse (a 2-thread run fell 40 % below a 1-thread run with one core busy).
# Passive waiting costs nothing measurable here (benchmarks/bench_monte_carlo.py). OpenMP reads
# the variable when Pinocchio's library loads, so it must be set before the first import of
# pinocchio; a value the user set is kept.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# before the first kernel is defined: every kernel's cache stamped with all of sfcore's sources
from . import compiled_cache as _compiled_cache  # noqa: F401  (installs itself)
from .batting import HitRate, wilson_interval
from .control import LQR, PD, ComputedTorque, Controller, FeedForward, holding_trajectory, make_controller
from .controllability import (
    ControllabilityPath,
    OutputControllability,
    output_controllability,
    output_controllability_along,
    output_controllability_matrix,
)
from .exceptions import (
    ControllerWarning,
    DivergenceWarning,
    InvalidInputError,
    PlanningError,
    SfcoreError,
    SfcoreWarning,
    UnreachableError,
    UnstableControllerError,
    UrdfError,
)
from .ik import solve_ik
from .linearization import LinearModel, linearize
from .model import Arm
from .noise import GaussianNoise, NoiseModel
from .planning import TABLE_I, Gains, PlannerGains, plan_potential_field, plan_straight_line, require_ok
from .robots import EXAMPLE_ARMS
from .rollouts import Rollouts
from .simulation import monte_carlo, playback, simulate  # noqa: F401  (simulate: deprecated, not in __all__)
from .statistics import ErrorClouds, error_clouds, line_angle, mean_tangent_angle, tangent_angles
from .trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "EXAMPLE_ARMS",
    "TABLE_I",
    "Arm",
    "LQR",
    "PD",
    "ComputedTorque",
    "Controller",
    "ControllerWarning",
    "FeedForward",
    "UnstableControllerError",
    "holding_trajectory",
    "make_controller",
    "DivergenceWarning",
    "ControllabilityPath",
    "ErrorClouds",
    "Gains",
    "GaussianNoise",
    "HitRate",
    "InvalidInputError",
    "LinearModel",
    "NoiseModel",
    "OutputControllability",
    "PlannerGains",
    "PlanningError",
    "Rollouts",
    "SfcoreError",
    "SfcoreWarning",
    "Trajectory",
    "UnreachableError",
    "UrdfError",
    "error_clouds",
    "line_angle",
    "linearize",
    "mean_tangent_angle",
    "monte_carlo",
    "output_controllability",
    "output_controllability_along",
    "output_controllability_matrix",
    "plan_potential_field",
    "require_ok",
    "playback",
    "solve_ik",
    "plan_straight_line",
    "tangent_angles",
    "wilson_interval",
]


#: Names 0.1.0 exported here that live elsewhere now: the exceptions users rarely catch one by
#: one in `sfcore.exceptions`, the configs', sweeps' and result folders' in `sfcore.runs`.
_MOVED = {name: "sfcore.exceptions" for name in (
    "BranchingTreeError", "FloatingBaseError", "IKConvergenceError", "InvalidAxesError", "InvalidInertiaError",
    "ResourceError", "SingularPostureError", "SingularPostureWarning", "UnknownFrameError", "UnknownRobotError",
    "UnsupportedJointError", "UrdfNotFoundError", "UrdfParseError", "UrdfWarning")}
_MOVED.update({name: "sfcore.runs" for name in (
    "ConfigError", "ConfigSyntaxError", "ConfigTypeError", "ConfigValueError", "MissingConfigKeyError",
    "UnknownConfigKeyError", "SweepError", "OutputFolderError", "FolderBusyError")})


#: 0.1.0's names of the planners, before they took their config kinds' names (``plan_<kind>``).
_RENAMED = {"plan_hitting": "plan_potential_field", "straight_line": "plan_straight_line"}


def __getattr__(name: str) -> object:
    """The 0.1.0 names of `_MOVED` and `_RENAMED`, with a DeprecationWarning that says where
    they are now.
    """
    if name in _RENAMED:
        import warnings

        warnings.warn(f"sfcore.{name} is now sfcore.{_RENAMED[name]}", DeprecationWarning, stacklevel=2)
        return globals()[_RENAMED[name]]
    if name in _MOVED:
        import importlib
        import warnings

        where = _MOVED[name]
        warnings.warn(f"sfcore.{name} is deprecated: use {where}.{name}", DeprecationWarning, stacklevel=2)
        module = "sfcore.runs.errors" if where == "sfcore.runs" else where  # the wing, lazily: see the page
        return getattr(importlib.import_module(module), name)
    raise AttributeError(f"module 'sfcore' has no attribute {name!r}")

