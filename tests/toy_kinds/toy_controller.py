"""A toy controller kind: joint damping alone, ``u = -d (v - v_ref)``: one file, one `register` line."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sfcore.controller import LinearFeedback
from sfcore.runs.controllers import ControllerKind, ControllerOptions, common
from sfcore.runs.registry import register
from sfcore.runs.schema import key, must_be_non_negative


@dataclass(frozen=True)
class JointDamping(LinearFeedback):
    """``K = [0, d I]`` at every step."""

    kind: ClassVar[str] = "joint_damping"
    damping: float = 0.0

    def feedback_gains(self, arm, trajectory, lin):
        steps = max(trajectory.n_samples - 1, 1)
        gain = np.hstack([np.zeros((arm.n, arm.n)), self.damping * np.eye(arm.n)])
        return np.broadcast_to(gain, (steps, arm.n, 2 * arm.n)).copy()


@dataclass(frozen=True, kw_only=True)
class JointDampingOptions(ControllerOptions):
    joint_damping: float = key("float", 1.0, must_be_non_negative, "every joint's damping [N m s/rad]")


register(ControllerKind("joint_damping", lambda o, arm, q0: JointDamping(damping=o.joint_damping, **common(o)),
                        JointDampingOptions, doc="joint damping alone"))
