"""The controller kinds a config can name (``[controller] kind``): a registry of feedback laws,
each an options class of its own keys and a function that builds the law for the arm.

Adding a controller is one options class, one `sfcore.controller.Controller` subclass (a
`sfcore.controller.LinearFeedback` for a linear law) and one `register` line, in one file::

    @dataclass(frozen=True, kw_only=True)
    class DampingOptions(ControllerOptions):
        joint_damping: float = key("float", 1.0, must_be_non_negative, "K_d [N m s/rad]")

    register(ControllerKind("damping", lambda o, arm, q0: Damping(o.joint_damping, **common(o)),
                            DampingOptions, doc="joint damping only"))

and ``[controller] kind = "damping"`` then executes every motion of a config (tests/test_open_kinds.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..control import LQR, PD, ComputedTorque, Controller, FeedForward
from ..model import Arm
from .registry import Kind, Registry, family, register
from .schema import key, must_be_non_negative


def _all_positive(x: tuple[float, ...]) -> str | None:
    return None if all(w > 0 for w in x) else "must be > 0"


@dataclass(frozen=True, kw_only=True)
class ControllerOptions:
    """``[controller]``: the keys every kind has; each kind's options add its own."""

    kind: str = key("str", "feedforward", lambda x: CONTROLLERS.kind_check(x),
                    "feedforward (the torque played back), pd, computed_torque, lqr, or a registered kind "
                    "(sfcore.runs.controllers.CONTROLLERS)")
    delay: float = key("float", 0.0, must_be_non_negative, "feedback delay, a whole number of simulation.dt [s]")
    saturate: bool = key("bool", False, doc="clip the command at the URDF effort limits (counted in results.json)")
    allow_unstable: bool = key("bool", False, doc="run a closed loop that is unstable at the start, with a warning")


def _frequency_key() -> Any:
    return key("float", 2.0, must_be_non_negative, "computed_torque (and pd without kp, kd): natural frequency of "
               "each joint's error [Hz]")


def _damping_key() -> Any:
    return key("float", 1.0, must_be_non_negative, "computed_torque (and pd without kp, kd): damping ratio")


@dataclass(frozen=True, kw_only=True)
class PDOptions(ControllerOptions):
    """``kind = "pd"``: joint PD around the nominal."""

    kp: tuple[float, ...] | None = key("floats", None, doc="pd: stiffness, scalar or per joint [N m/rad]; with kd "
                                       "unset too, both come from frequency_hz and damping (K_p = M_ii w^2)")
    kd: tuple[float, ...] | None = key("floats", None, doc="pd: damping, scalar or per joint [N m s/rad]")
    frequency_hz: float = _frequency_key()
    damping: float = _damping_key()


@dataclass(frozen=True, kw_only=True)
class ComputedTorqueOptions(ControllerOptions):
    """``kind = "computed_torque"``: every joint's error rings like the same second-order system."""

    frequency_hz: float = _frequency_key()
    damping: float = _damping_key()


@dataclass(frozen=True, kw_only=True)
class LQROptions(ControllerOptions):
    """``kind = "lqr"``: time-varying LQR along the nominal."""

    state_weight: tuple[float, ...] = key("floats", [1e4], doc="lqr: Q's diagonal, scalar, (w_q, w_v) or per state")
    torque_weight: tuple[float, ...] = key("floats", [1.0], _all_positive,
                                           "lqr: R's diagonal (> 0), scalar or per joint")


@dataclass(frozen=True)
class ControllerKind(Kind):
    """One controller kind.

    Attributes:
        kind: Its name in configs (``[controller] kind = "..."``).
        build: ``(options, arm, q0) -> Controller or None``: the law for ``arm``, whose motions
            start at posture ``q0`` (n,) [rad] (None: the feed-forward playback).
        options: Its `ControllerOptions` subclass: the keys it takes, declared with `key`.
        doc: One line for the docs and the config's schema.
        check: ``options -> message or None``: a rule between its keys that no one key's check
            can hold (pd's kp and kd both or neither).
    """

    base: ClassVar[type] = ControllerOptions

    kind: str
    build: Callable[[Any, Arm, np.ndarray], Controller | None]
    options: type[ControllerOptions]
    doc: str = ""
    check: Callable[[Any], str | None] | None = None


#: The registered controllers, by kind, in the order they were registered.
CONTROLLERS: Registry[ControllerKind] = family(Registry("controller", ControllerKind))


def common(options: ControllerOptions) -> dict[str, Any]:
    """The keys every law takes: ``delay``, ``saturate``, ``allow_unstable``."""
    return {"delay": options.delay, "saturate": options.saturate, "allow_unstable": options.allow_unstable}


def _pd(options: PDOptions, arm: Arm, q0: np.ndarray) -> Controller:
    if options.kp is None:
        return PD.from_bandwidth(arm, q0, options.frequency_hz, options.damping, **common(options))
    assert options.kd is not None
    return PD(kp=list(options.kp), kd=list(options.kd), **common(options))


def _pd_gains_together(options: PDOptions) -> str | None:
    return None if (options.kp is None) == (options.kd is None) else \
        "give both kp and kd, or neither (then they come from frequency_hz and damping)"


register(ControllerKind("feedforward", lambda o, arm, q0: FeedForward(**common(o)) if o.saturate else None,
                        ControllerOptions, doc="no feedback: the torque played back (the paper's execution)"))
register(ControllerKind("pd", _pd, PDOptions, check=_pd_gains_together,
                        doc="joint PD around the nominal (sfcore.PD)"))
register(ControllerKind("computed_torque", lambda o, arm, q0: ComputedTorque(frequency_hz=o.frequency_hz,
                                                                             damping=o.damping, **common(o)),
                        ComputedTorqueOptions, doc="computed torque, an RNEA at the measured state "
                                                   "(sfcore.ComputedTorque)"))
register(ControllerKind("lqr", lambda o, arm, q0: LQR(state_weight=list(o.state_weight),
                                                      torque_weight=list(o.torque_weight), **common(o)),
                        LQROptions, doc="time-varying LQR along the nominal (sfcore.LQR)"))
