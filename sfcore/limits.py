"""An arm's URDF limits held against a motion, planning nothing: each joint's velocity limit,
how far a trajectory's peak torque and speed go past the limits and its joints past their
position limits, and the earliest time any
motion within the velocity limits can reach a point (a bound from the chain's geometry).

Validation asks these before any work, the planners while they plan and a run when it reports.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .model import Arm
from .trajectory import Trajectory


def velocity_limits(arm: Arm) -> np.ndarray:
    """Each joint's URDF velocity limit, shape ``(n,)`` [rad/s or m/s] (0 where the URDF gives none)."""
    return np.asarray(arm.model.velocityLimit, dtype=float)[: arm.n]


def torque_over_limit(arm: Arm, trajectory: Trajectory) -> float:
    """The largest ratio of a joint's peak feed-forward torque to its URDF effort limit (joints
    without a limit do not count); above 1 the plan needs more than the URDF allows.
    """
    limits = np.where(arm.effort_limits > 0, arm.effort_limits, np.inf)
    return float(np.max(np.abs(trajectory.tau).max(axis=0) / limits))


def speed_over_limit(arm: Arm, trajectory: Trajectory) -> float:
    """The largest ratio of a joint's peak speed to its URDF velocity limit (joints without one,
    0, do not count); above 1 the plan is faster than the URDF allows.
    """
    limits = velocity_limits(arm)
    limits = np.where(limits > 0, limits, np.inf)
    return float(np.max(np.abs(trajectory.v).max(axis=0) / limits))


def joint_over_limit(arm: Arm, trajectory: Trajectory) -> float:
    """How far the trajectory's joints go past their URDF position limits at most [rad or m]:
    0 within them or within `JOINT_ROUNDING` of them (an optimiser's plan that ends on a limit
    is on it, whatever its last bit); joints without limits do not count. Session 21 found the
    best-timed line, the aligned hit and the wind-up swing up to 2.1 rad past them on TALOS's
    arm, reported ok.
    """
    q = np.asarray(trajectory.q)
    below = np.where(np.isfinite(arm.lower_limits), arm.lower_limits - q.min(axis=0), -np.inf)
    above = np.where(np.isfinite(arm.upper_limits), q.max(axis=0) - arm.upper_limits, -np.inf)
    past = float(np.max(np.maximum(below, above)))
    return past if past > JOINT_ROUNDING else 0.0


#: How far past a joint limit counts as on it [rad or m] (`joint_over_limit`).
JOINT_ROUNDING = 1e-9


def earliest_hit(arm: Arm, start: ArrayLike, target: ArrayLike) -> float:
    """A lower bound on the time [s] any motion from rest at ``start`` needs to reach ``target``
    within the URDF's velocity limits, from the chain's geometry alone (planning nothing): the end
    point moves at most ``Σ_j v_j R_j`` (``R_j`` the longest the chain beyond joint ``j`` can
    reach: its links' lengths plus its sliders' strokes) or ``v_j`` for a slider. 0 when a limit
    is missing or a stroke unbounded (no bound).
    """
    speeds = velocity_limits(arm)
    if not np.all(np.isfinite(speeds) & (speeds > 0)):
        return 0.0
    chain = arm.chain
    order = np.asarray(chain.index)  # chain joint j moves q[order[j]]
    revolute = np.asarray(chain.revolute, dtype=bool)
    lengths = np.linalg.norm(chain.translations, axis=1)
    strokes = np.where(revolute, 0.0, np.maximum(np.abs(arm.lower_limits), np.abs(arm.upper_limits))[order])
    if not np.all(np.isfinite(strokes)):
        return 0.0
    fastest = 0.0
    for j in range(len(order)):
        beyond = float(np.sum(lengths[j + 1:]) + np.linalg.norm(chain.tip_offset) + np.sum(strokes[j + 1:]))
        fastest += speeds[order[j]] * (beyond if revolute[j] else 1.0)
    return float(np.linalg.norm(np.subtract(target, start))) / fastest
