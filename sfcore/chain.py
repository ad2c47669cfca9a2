"""The serial chain of a Pinocchio model from its base to a tip frame: finding frames by name
(a link name means the link's body frame), the default tip of an unbranched tree, and the
reduced model in which every joint off the chain is locked.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .arguments import real_number
from .exceptions import (
    BranchingTreeError,
    FloatingBaseError,
    InvalidInputError,
    UnknownFrameError,
    UnsupportedJointError,
)


def find_frame(model: pin.Model, name: str) -> int:
    """Frame id of ``name``, preferring a body frame when a joint shares the name."""
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise UnknownFrameError(name, [f.name for f in model.frames])
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return bodies[0] if bodies else matches[0]


#: Words that mark a chain's last joint as a gripper's (its jaw or finger), not the arm's.
GRIPPER_WORDS = ("gripper", "jaw", "finger")
#: Words that mark a frame as a tool frame, preferred when a gripper offers several.
TOOL_WORDS = ("tool", "tcp", "eef", "end_effector")


def default_tip(model: pin.Model, grippers: bool = True) -> str:
    """The last leaf body frame on the last joint of an unbranched chain, unless that joint
    moves a gripper's jaw or finger (its name says so, `GRIPPER_WORDS`, and the joint before
    it does not, as it would in a robot that is a finger): then the gripper is locked and the
    tip is on the arm before it: the one body there named like a tool (`TOOL_WORDS`), else its
    one leaf body, else the body the gripper joint hangs from. ``grippers=False``: the end of
    the chain, gripper or not.
    """
    children = [0] * model.njoints
    for j in range(1, model.njoints):
        children[model.parents[j]] += 1
    leaf_joints = [j for j in range(1, model.njoints) if children[j] == 0]
    parent_frames = {f.parentFrame for f in model.frames}
    leaf_frames = [
        f.name for i, f in enumerate(model.frames)
        if i not in parent_frames and f.type in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)
    ]
    if len(leaf_joints) > 1:
        raise BranchingTreeError(leaf_frames)
    last_joint = leaf_joints[0] if leaf_joints else 0

    def leaf_bodies(joint: int) -> list[str]:
        return [f.name for i, f in enumerate(model.frames)
                if f.parentJoint == joint and i not in parent_frames and f.type == pin.FrameType.BODY]

    on_last = leaf_bodies(last_joint)
    if not on_last:
        raise BranchingTreeError(leaf_frames)
    def gripper_joint(joint: int) -> bool:
        return any(word in model.names[joint].lower() for word in GRIPPER_WORDS)

    if (grippers and last_joint > 0 and model.parents[last_joint] > 0 and gripper_joint(last_joint)
            and not gripper_joint(model.parents[last_joint])):  # a hand, not a finger robot
        before = model.parents[last_joint]
        bodies = [f.name for f in model.frames if f.parentJoint == before and f.type == pin.FrameType.BODY]
        named = [name for name in bodies if any(w in name.lower() for w in TOOL_WORDS)]
        leaves = leaf_bodies(before)
        if len(named) == 1:
            return named[0]
        if len(leaves) == 1:
            return leaves[0]
        joint_frame = model.frames[model.getFrameId(model.names[last_joint], pin.FrameType.JOINT)]
        return model.frames[joint_frame.parentFrame].name
    return on_last[-1]


@dataclass(frozen=True)
class Chain:
    """The serial chain of a model from its base to a tip frame.

    Attributes:
        model: The reduced model: only the chain's joints move.
        tip: The tip frame's name.
        locked_joints: Ids, in the full model, of the joints locked (off the chain).
        reference_q: The full model's configuration at which they were locked.
        full_model: The full model the chain was cut from: the given one, with joints that share
            a link's name renamed (`joints_named_apart`) and the tip frame added when
            `tip_off_axis` made one.
    """

    model: pin.Model
    tip: str
    locked_joints: list[int]
    reference_q: np.ndarray
    full_model: pin.Model


def joints_named_apart(model: pin.Model) -> pin.Model:
    """A copy of ``model`` in which a joint that shares its name with a link (the SO-100's
    ``gripper``) is renamed ``<name>_joint``: Pinocchio finds frames by name when it locks a
    joint, and refuses two frames of one name. Frames of the links keep their names, so a link
    name always means the link's body frame.
    """
    model = model.copy()
    taken = {f.name for f in model.frames}
    for i, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.JOINT or not any(
                f.name == frame.name and f.type != pin.FrameType.JOINT for f in model.frames):
            continue
        new = f"{frame.name}_joint"
        while new in taken:
            new += "_"
        taken.add(new)
        model.names[frame.parentJoint] = new
        frame.name = new
        model.frames[i] = frame
    return model


def tip_off_axis(model: pin.Model, tip: str) -> str:
    """``tip``, or, when the last joint does not move it and the chain's end point loses a
    direction by that (a link frame on its joint's axis: the continuous double pendulum's last
    link), a frame ``<tip>_com`` added to ``model`` at that link's centre of mass. A wrist roll
    that turns the tip in place (the SO-100's gripper) costs no direction and is kept as it is.
    """
    frame_id = find_frame(model, tip)
    joint = model.frames[frame_id].parentJoint
    if joint == 0 or model.joints[joint].nv != 1 or _moves(model, frame_id, joint):
        return tip
    chain = []
    j = joint
    while j > 0:
        chain.append(j)
        j = model.parents[j]
    if _rank(model, frame_id, chain) >= min(3, len(chain)):
        return tip
    placement = pin.SE3(np.eye(3), model.inertias[joint].lever)
    name = f"{tip}_com"
    added = model.addFrame(pin.Frame(name, joint, frame_id, placement, pin.FrameType.OP_FRAME))
    return name if _moves(model, added, joint) else tip


def _generic(model: pin.Model) -> np.ndarray:
    """A configuration off the neutral one (where chains are often stretched, hence singular)."""
    return pin.integrate(model, pin.neutral(model), 0.3 + 0.1 * np.arange(model.nv))


def _moves(model: pin.Model, frame_id: int, joint: int) -> bool:
    """Whether ``joint`` moves the origin of frame ``frame_id``."""
    jac = pin.computeFrameJacobian(model, model.createData(), _generic(model), frame_id, pin.LOCAL_WORLD_ALIGNED)
    return bool(np.linalg.norm(jac[:3, model.joints[joint].idx_v]) > 1e-9)


def _rank(model: pin.Model, frame_id: int, chain: list[int]) -> int:
    """The rank of the translational Jacobian of the frame over the chain's joints."""
    jac = pin.computeFrameJacobian(model, model.createData(), _generic(model), frame_id, pin.LOCAL_WORLD_ALIGNED)
    return int(np.linalg.matrix_rank(jac[:3, [model.joints[j].idx_v for j in chain]], tol=1e-9))


def reduce_to_chain(full_model: pin.Model, tip: str | None = None, locked: Mapping[str, float] | None = None,
                    mimic: set[str] | frozenset[str] = frozenset()) -> Chain:
    """The chain from the base to ``tip`` (default: the end of an unbranched chain), with every
    other joint locked by ``pinocchio.buildReducedModel`` at ``locked[name]`` [rad or m], or at
    Pinocchio's neutral configuration for joints not named.

    Raises:
        FloatingBaseError: The model has a free flyer.
        UnknownFrameError: ``tip`` is not a frame of the model.
        BranchingTreeError: The tree branches and ``tip`` is None.
        InvalidInputError: A ``locked`` joint that does not exist, is on the chain, or has nq != 1.
        UnsupportedJointError: A joint of ``mimic`` is on the chain, the chain has no joint, or
            Pinocchio cannot lock the joints off it.
    """
    for j in range(1, full_model.njoints):
        if full_model.joints[j].shortname() == "JointModelFreeFlyer":
            raise FloatingBaseError(f"joint {full_model.names[j]!r} is a free flyer; sfcore models fixed-base arms")
    defaulted = tip is None
    tip = default_tip(full_model) if tip is None else tip
    given, full_model = full_model, joints_named_apart(full_model)  # `locked` names the URDF's joints
    if defaulted:
        tip = tip_off_axis(full_model, tip)
    chain = []
    j = full_model.frames[find_frame(full_model, tip)].parentJoint
    while j > 0:
        chain.append(j)
        j = full_model.parents[j]
    on_chain = set(chain)
    reference = pin.neutral(full_model)
    if locked is not None and not isinstance(locked, Mapping):
        raise InvalidInputError(f"locked should map joint names to positions [rad or m], got {locked!r}")
    for joint_name, value in (locked or {}).items():
        if not given.existJointName(joint_name):
            raise InvalidInputError(f"locked joint {joint_name!r} does not exist; the joints are "
                                    f"{list(given.names)[1:]}")
        jid = given.getJointId(joint_name)
        if jid in on_chain:
            raise InvalidInputError(f"joint {joint_name!r} is on the chain to {tip!r}; it cannot be locked")
        if full_model.joints[jid].nq != 1:
            raise InvalidInputError(f"locked joint {joint_name!r} has nq != 1; give it its neutral value")
        value = real_number(value, f"locked[{joint_name!r}]")
        iq = given.joints[jid].idx_q
        low, high = float(given.lowerPositionLimit[iq]), float(given.upperPositionLimit[iq])
        if low < high and not low <= value <= high:  # equal limits (0 0) are URDF's "none given"
            raise InvalidInputError(f"locked joint {joint_name!r} at {value:g} is outside its URDF range "
                                    f"[{low:g}, {high:g}]")
        reference[iq] = value
    mimicking = sorted(mimic & {full_model.names[j] for j in on_chain})
    if mimicking:
        raise UnsupportedJointError(
            f"joint(s) {mimicking} on the chain to {tip!r} mimic other joints; sfcore would treat them as "
            "independent, a wrong model: make them fixed or remove the <mimic> elements")
    locked_joints = [j for j in range(1, full_model.njoints) if j not in on_chain]
    try:
        model = pin.buildReducedModel(full_model, locked_joints, reference) if locked_joints else full_model.copy()
    except ValueError as exc:  # Pinocchio refused to lock a joint for a reason of its own
        end = default_tip(full_model, grippers=False)
        if defaulted and tip != end:  # then keep the gripper on the chain rather than fail
            return reduce_to_chain(full_model, end, locked, mimic)
        raise UnsupportedJointError(
            f"Pinocchio cannot lock the joints off the chain to {tip!r} ({exc})") from exc
    if model.nv == 0:
        raise UnsupportedJointError(f"the chain to {tip!r} has no moving joint")
    return Chain(model, tip, locked_joints, reference, full_model)
