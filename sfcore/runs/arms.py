"""Named arms without a config: which ones load, the plane a planar arm moves in, a ball in
reach near the home end point, and a potential-field hit planned and reported in one call
(``sfcore robots``, ``sfcore hit``, the arm suite).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..arguments import as_vector, real_number
from ..exceptions import InvalidInputError, PlanningError, SfcoreError, UnreachableError
from ..ik import solve_ik
from ..model import Arm
from ..planning import TABLE_I, Gains, PlannerGains, plan_potential_field
from ..robots import EXAMPLE_ARMS, shipped_urdfs
from ..statistics import mean_tangent_angle
from ..trajectory import Trajectory
from .paper import SingularDirections, singular_directions

#: The first try of a ball offset from the home end point [m] (x, y, z; planar arms take x, y).
BALL_OFFSET = (0.1, 0.15, -0.05)


def planar_axes(name: str) -> str:
    """``"xyz"``, or the two world axes an arm moves in when all its joints turn about one
    world axis (the SR-402DD about z: ``"xy"``).
    """
    arm = Arm.from_example(name)
    pin.computeJointJacobians(arm.model, arm.data, arm.pin_q(arm.q_home))
    axes = []
    for j in range(1, arm.model.njoints):
        motion = np.asarray(pin.getJointJacobian(arm.model, arm.data, j, pin.WORLD)[:, arm.model.joints[j].idx_v])
        axes.append(motion[3:] / max(np.linalg.norm(motion[3:]), 1e-12))
    common = axes[0]
    if all(np.linalg.norm(np.cross(common, a)) < 1e-9 for a in axes):
        k = int(np.argmax(np.abs(common)))
        if abs(abs(common[k]) - 1.0) < 1e-9:
            return "".join(c for i, c in enumerate("xyz") if i != k)
    return "xyz"


def reachable_offset(arm: Arm) -> np.ndarray:
    """A ball offset from the home end point that the arm can reach within its joint limits [m],
    shape ``(m,)``: the first of `BALL_OFFSET`, its opposite, their halves, the same rotated one
    axis, then all of these at a quarter (small arms: a finger, a flying arm's 0.3 m link pair).

    Raises:
        UnreachableError: None of them is in reach.
    """
    start = arm.position(arm.q_home)
    base = np.array(BALL_OFFSET)[: arm.m]
    tries = [sign * scale * turned for scale in (1.0, 0.5, 0.25) for turned in (base, np.roll(base, 1))
             for sign in (1, -1)]
    for offset in tries:
        try:
            q = solve_ik(arm, start + offset, arm.q_home, tol=1e-8)
        except UnreachableError:
            continue
        if np.all(q >= arm.lower_limits) and np.all(q <= arm.upper_limits):
            return offset
    raise UnreachableError(f"{arm.name}: no ball tried near the home end point {np.round(start, 4)} is in reach; "
                           "give one with --offset")


@dataclass(frozen=True)
class QuickHit:
    """A potential-field hit from an arm's home posture, and how well it aligns the error."""

    arm: Arm
    start: np.ndarray
    target: np.ndarray
    direction: str
    plan: Trajectory
    angles: tuple[float, float] | None
    singular: SingularDirections | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: the task, the plan's status and times [s], the angles [deg]."""
        return {"robot": self.arm.name, "start_m": self.start.tolist(), "target_m": self.target.tolist(),
                "direction": self.direction, "status": self.plan.status, "hit_time_s": self.plan.hit_time,
                "stop_time_s": self.plan.duration,
                "mean_tangent_angle_deg": None if self.angles is None else self.angles[0],
                "max_tangent_angle_deg": None if self.angles is None else self.angles[1],
                "singular_directions": None if self.singular is None else self.singular.to_dict()}

    def format(self) -> str:
        """The task, the status, the angles and the singular directions up to the hit."""
        hit = "none" if self.plan.hit_time is None else f"{self.plan.hit_time:.3f} s"
        lines = [f"{self.arm}: potential-field hit from {np.round(self.start, 4)} to {np.round(self.target, 4)} m "
                 f"(Table I gains, gravity compensated, direction {self.direction})",
                 f"status {self.plan.status}, hit time {hit}, stop time {self.plan.duration:.3f} s"]
        if self.angles is not None:
            lines.append(f"angle error direction / tangent before the hit: mean {self.angles[0]:.1f} deg, "
                         f"max {self.angles[1]:.1f} deg")
        if self.singular is not None:
            lines.append(self.singular.format())
        return "\n".join(lines)

    def require_ok(self) -> None:
        """Raise unless the plan hit and stopped.

        Raises:
            PlanningError: With the status and when the plan ended.
        """
        if self.plan.status != "ok":
            raise PlanningError(f"the plan ended with status {self.plan.status!r} at t = {self.plan.duration:.3f} s "
                                "(see `sfcore hit --help` for the statuses)")


#: What ``sfcore hit --set`` may change: Table I's gains before and after the hit, and these
#: keywords of `sfcore.plan_potential_field`.
HIT_OPTIONS = ("k_s", "k_h", "k_d", "k_s_after", "k_h_after", "k_d_after", "stop_speed", "time_limit",
               "ball_diameter", "gramian_horizon", "null_damping")


def hit_near_home(robot: str, axes: str | None = None, offset: Any = None, direction: str = "N",
                  block_normalized: bool = False, overrides: dict[str, Any] | None = None) -> QuickHit:
    """Plan a potential-field hit (Table I gains) for a named arm from its home posture to a ball
    ``offset`` [m] from its home end point (default: `reachable_offset`); ``overrides`` change
    the gains or the planner's options (`HIT_OPTIONS`), e.g. ``{"k_s": 10.0, "time_limit": 3.0}``.

    Raises:
        InvalidInputError: An override that is not one of `HIT_OPTIONS`, or not a number.
    """
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(HIT_OPTIONS))
    if unknown:
        raise InvalidInputError(f"--set {unknown[0]}: not a planner option; the options are {list(HIT_OPTIONS)}")
    values = {name: real_number(value, f"--set {name}", nonnegative=True) for name, value in overrides.items()}
    before = Gains(*(values.pop(k, getattr(TABLE_I.before, k)) for k in ("k_s", "k_h", "k_d")))
    after = Gains(*(values.pop(f"{k}_after", getattr(TABLE_I.after, k)) for k in ("k_s", "k_h", "k_d")))
    arm = Arm.from_example(robot, axes=axes or planar_axes(robot), num_threads=1)
    start = arm.position(arm.q_home)
    if offset is not None:
        if len(offset) != arm.m:
            raise UnreachableError(f"--offset needs {arm.m} numbers for the axes {arm.axes!r}, got {len(offset)}")
        offset = as_vector(offset, "--offset", arm.m)
    target = start + (reachable_offset(arm) if offset is None else offset)
    plan = plan_potential_field(arm, target, q0=arm.q_home, gains=PlannerGains(before, after),
                        block_normalized=block_normalized, direction=direction, **values)  # type: ignore[arg-type]
    angles = singular = None
    if plan.hit_time is not None:
        angles = mean_tangent_angle(arm, plan, direction="gramian" if direction == "gramian" else "N")
        singular = singular_directions(arm, plan, tuple(np.linspace(0.0, plan.hit_time, 5)))
    return QuickHit(arm, start, target, direction, plan, angles, singular)


def robot_catalog(try_all: bool = False) -> str:
    """The arms loadable by name, one line each; with ``try_all`` every other URDF of
    example-robot-data is tried and its verdict given.
    """
    lines = [f"{arm.name:16} tip {arm.tip:24} {arm.description}" for arm in EXAMPLE_ARMS.values()]
    if not try_all:
        lines.append("\n(`sfcore robots --all` tries every other URDF of example-robot-data by its file name)")
        return "\n".join(lines)
    lines.append("\nother URDF files of example-robot-data, by name:")
    for name in shipped_urdfs():
        if name in EXAMPLE_ARMS:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                loaded = Arm.from_example(name)
                verdict = f"serial arm, n = {loaded.n}, tip {loaded.tip}"
            except SfcoreError as exc:
                verdict = f"not loadable as is: {type(exc).__name__}: {str(exc).split(';')[0][:90]}"
        lines.append(f"  {name:32} {verdict}")
    return "\n".join(lines)
