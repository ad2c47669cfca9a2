"""The noise kinds a config can name (``[noise] kind``): a registry of torque-noise models, each
an options class of its own keys and a function that builds the `sfcore.NoiseModel` for the arm.

The simulator and the prediction ask the model what they need (`sfcore.NoiseModel`'s
``floor_variance``, ``command_share``, ``command_draws``), never its class. Adding a noise model
is one options class, one `sfcore.NoiseModel` subclass and one `register` line, in one file::

    @dataclass(frozen=True, kw_only=True)
    class UniformOptions(NoiseOptions):
        half_width: float = key("float", 1.0, must_be_positive, "[N m]")

    register(NoiseKind("uniform", lambda o, arm: Uniform(o.half_width, o.seed), UniformOptions))

Keys may default differently in different kinds (the actuator's ``torque_fraction`` is 0.05):
a ``[noise]`` table is read against its own kind's keys.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..model import Arm
from ..noise import ACTUATOR_FLOOR_SHARE, ACTUATOR_TORQUE_FRACTION, GaussianNoise, NoiseModel, SignalDependentNoise
from .errors import ConfigError
from .registry import Kind, Registry, family, register
from .schema import REQUIRED, key, must_be_non_negative, must_be_positive


@dataclass(frozen=True, kw_only=True)
class NoiseOptions:
    """``[noise]``: the keys every kind has; each kind's options add its own."""

    kind: str = key("str", "constant", lambda x: NOISES.kind_check(x),
                    "constant; signal_dependent: w = sqrt(variance) e0 + torque_fraction |tau| e1, tau the commanded "
                    "torque; actuator: the same with sqrt(variance) = floor_share x the joint's URDF effort limit, "
                    "saturation on; or a registered kind (sfcore.runs.noises.NOISES)")
    period: float = key("float", 1e-3, must_be_positive, "noise resampling period [s]")
    seed: int = key("int", 0, must_be_non_negative, "seed; trial k's noise depends on (seed, k) only")


def _variance_key() -> Any:
    return key("floats", REQUIRED, doc="torque-noise variance, scalar or per joint [N^2 m^2] (the floor of "
               "signal_dependent)")


@dataclass(frozen=True, kw_only=True)
class ConstantNoiseOptions(NoiseOptions):
    """``kind = "constant"``: Gaussian, independent per joint and period (the paper's)."""

    variance: tuple[float, ...] = _variance_key()


@dataclass(frozen=True, kw_only=True)
class SignalDependentNoiseOptions(NoiseOptions):
    """``kind = "signal_dependent"``: a floor plus a share of the command."""

    variance: tuple[float, ...] = _variance_key()
    torque_fraction: tuple[float, ...] = key("floats", [0.0], doc="c, scalar or per joint (dimensionless, >= 0)")


@dataclass(frozen=True, kw_only=True)
class ActuatorNoiseOptions(NoiseOptions):
    """``kind = "actuator"``: the floor a share of each joint's effort limit (docs/noise.md)."""

    torque_fraction: tuple[float, ...] = key("floats", [ACTUATOR_TORQUE_FRACTION],
                                             doc="c, scalar or per joint (dimensionless, >= 0)")
    floor_share: float = key("float", ACTUATOR_FLOOR_SHARE, must_be_non_negative,
                             "the floor's standard deviation as a share of each joint's effort limit")


@dataclass(frozen=True)
class NoiseKind(Kind):
    """One noise kind.

    Attributes:
        kind: Its name in configs (``[noise] kind = "..."``).
        build: ``(options, arm) -> NoiseModel``, seeded with ``options.seed``; a `ConfigError`
            for an arm it cannot model (the actuator's without effort limits).
        options: Its `NoiseOptions` subclass: the keys it takes, declared with `key`.
        doc: One line for the docs and the config's schema.
        saturates: It models real actuators, whose commands clip at the effort limits: the
            controller saturates under it.
    """

    base: ClassVar[type] = NoiseOptions

    kind: str
    build: Callable[[Any, Arm], NoiseModel]
    options: type[NoiseOptions]
    doc: str = ""
    saturates: bool = False


#: The registered noise models, by kind. Unlike the planners', a key may default differently
#: in different kinds: each ``[noise]`` table is read against its own kind's keys.
NOISES: Registry[NoiseKind] = family(Registry("noise", NoiseKind, one_default=False))


def _actuator(options: ActuatorNoiseOptions, arm: Arm) -> NoiseModel:
    limits = arm.effort_limits
    missing = [arm.joint_names[i] for i in range(arm.n) if not (np.isfinite(limits[i]) and limits[i] > 0)]
    if missing:
        raise ConfigError(f"noise.kind = 'actuator' sets the noise from each joint's effort limit, and the URDF gives "
                          f"joint(s) {missing} none (0); add <limit effort=...> to the URDF, give robot.effort_limits, "
                          f"or use kind = 'signal_dependent' with noise.variance")
    return SignalDependentNoise.actuator(limits, options.floor_share, np.asarray(options.torque_fraction),
                                        options.seed)


register(NoiseKind("constant", lambda o, arm: GaussianNoise(np.asarray(o.variance), o.seed), ConstantNoiseOptions,
                   doc="Gaussian torque noise of a given variance (the paper's)"))
register(NoiseKind("signal_dependent", lambda o, arm: SignalDependentNoise(np.asarray(o.variance),
                                                                           np.asarray(o.torque_fraction), o.seed),
                   SignalDependentNoiseOptions, doc="a floor plus a share of the command (Harris and Wolpert)"))
register(NoiseKind("actuator", _actuator, ActuatorNoiseOptions, saturates=True,
                   doc="a floor of a share of each joint's effort limit plus a share of the command"))
