"""Reading a URDF before Pinocchio does, finding frames in the model it builds, and cutting
that model down to the serial chain from the base to the tip (the other joints locked).

Pinocchio's URDF parser reports a malformed file only as "cannot build a model"; these checks
run first so that the error names the link or joint at fault.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import (
    BranchingTreeError,
    FloatingBaseError,
    InvalidInertiaError,
    InvalidInputError,
    UnknownFrameError,
    UnsupportedJointError,
    UrdfNotFoundError,
    UrdfParseError,
    UrdfWarning,
)
from .inputs import real_number


def _number(element: ET.Element, attribute: str, default: str, where: str, problems: list[str]) -> float:
    text = element.get(attribute, default)
    try:
        return float(text)
    except ValueError:
        problems.append(f"{where} has a non-numeric {attribute}={text!r} (a xacro expression? run xacro first)")
        return math.nan


def _fixed_to_base(root: ET.Element) -> set[str]:
    """Links joined to the root link by fixed joints only: nothing can move them."""
    children: dict[str, list[tuple[str, str]]] = {}
    child_links = set()
    for joint in root.findall("joint"):
        parent_el, child_el = joint.find("parent"), joint.find("child")
        if parent_el is not None and child_el is not None:
            child_name = child_el.get("link", "")
            children.setdefault(parent_el.get("link", ""), []).append((child_name, joint.get("type", "")))
            child_links.add(child_name)
    roots = [link.get("name", "") for link in root.findall("link") if link.get("name") not in child_links]
    fixed, stack = set(roots), list(roots)
    while stack:
        for child_name, kind in children.get(stack.pop(), []):
            if kind == "fixed" and child_name not in fixed:
                fixed.add(child_name)
                stack.append(child_name)
    return fixed


def check_urdf(path: Path, strict: bool = True) -> set[str]:
    """Check the URDF file before Pinocchio sees it, so that errors name the link or joint.

    Every problem is collected and reported at once. Structural ones (no robot name, a joint
    whose parent or child link does not exist, duplicate names, a link with two parents, a
    kinematic loop, a zero joint axis, lower > upper limits, a revolute or prismatic joint without
    limits, a mimic joint, a floating joint) raise; a physically impossible inertia raises unless
    ``strict=False`` or the link cannot move (fixed to the base), when it only warns.

    Returns:
        The names of the mimic joints (the caller refuses those on its chain: modelled as
        independent joints they would make a wrong model).

    Raises:
        UrdfNotFoundError, UrdfParseError, FloatingBaseError, InvalidInertiaError.
    """
    if path.is_dir():
        raise UrdfNotFoundError(f"{str(path)!r} is a folder, not a URDF file")
    if not path.is_file():
        raise UrdfNotFoundError(f"URDF file {str(path)!r} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfParseError(f"{path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise UrdfParseError(f"{path}: the root element is <{root.tag}>, a URDF needs <robot>")
    problems: list[str] = []
    if not root.get("name"):
        problems.append("the <robot> element has no name attribute")
    links = [link.get("name") for link in root.findall("link")]
    for name in {n for n in links if links.count(n) > 1}:
        problems.append(f"link {name!r} is defined {links.count(name)} times")
    joints = root.findall("joint")  # direct children: <transmission> has <joint> elements too
    mimic = {str(j.get("name")) for j in joints if j.find("mimic") is not None}
    names = [j.get("name") for j in joints]
    for name in {n for n in names if names.count(n) > 1}:
        problems.append(f"joint {name!r} is defined {names.count(name)} times")
    parent_of: dict[str, str] = {}
    for joint in joints:
        name, kind = joint.get("name"), joint.get("type")
        where = f"joint {name!r}"
        if kind == "floating":
            raise FloatingBaseError(
                f"{path}: joint {name!r} is floating; sfcore models fixed-base arms, "
                "so fix the base (type='fixed') or remove the joint"
            )
        parent_el, child_el = joint.find("parent"), joint.find("child")
        for tag, element in (("parent", parent_el), ("child", child_el)):
            link_name = None if element is None else element.get("link")
            if link_name not in links:
                problems.append(f"{where} names {tag} link {link_name!r}, which does not exist")
        if child_el is not None and parent_el is not None:
            child_link, parent_link = child_el.get("link", ""), parent_el.get("link", "")
            if child_link in parent_of:
                problems.append(f"link {child_link!r} has two parents ({parent_of[child_link]!r} and {parent_link!r})")
            parent_of[child_link] = parent_link
        axis = joint.find("axis")
        if kind in ("revolute", "continuous", "prismatic") and axis is not None:
            values = axis.get("xyz", "1 0 0").split()
            try:
                vector = np.array([float(x) for x in values])
            except ValueError:
                problems.append(f"{where} has a non-numeric axis {axis.get('xyz')!r}")
            else:
                if vector.shape != (3,) or not np.linalg.norm(vector) > 0:
                    problems.append(f"{where} has the axis {axis.get('xyz')!r}; an axis needs three numbers, not all 0")
        if kind in ("revolute", "prismatic"):
            limit = joint.find("limit")
            if limit is None:
                problems.append(f"{where} is {kind} without a <limit> (use type='continuous' for no limits)")
            else:
                lower = _number(limit, "lower", "0", where, problems)
                upper = _number(limit, "upper", "0", where, problems)
                if lower > upper:
                    problems.append(f"{where} has lower limit {lower} > upper limit {upper}")
    for start in parent_of:  # a loop: following parents comes back
        seen, current = set(), start
        while current in parent_of and current not in seen:
            seen.add(current)
            current = parent_of[current]
        if current in seen and current == start:
            problems.append(f"link {start!r} is on a kinematic loop (its parents lead back to it)")
            break
    if problems:
        raise UrdfParseError(f"{path}: " + "; ".join(problems))

    immovable = _fixed_to_base(root)
    bad_inertia: list[str] = []
    for link_el in root.findall("link"):
        inertial = link_el.find("inertial")
        if inertial is None:
            continue
        name = link_el.get("name")
        where = f"link {name!r}"
        mass_el = inertial.find("mass")
        mass = _number(mass_el, "value", "nan", where, problems) if mass_el is not None else 0.0
        el = inertial.find("inertia")
        moments = np.full(3, np.nan)
        if el is not None:
            c = {k: _number(el, k, "0", where, problems) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            inertia = np.array([[c["ixx"], c["ixy"], c["ixz"]],
                                [c["ixy"], c["iyy"], c["iyz"]],
                                [c["ixz"], c["iyz"], c["izz"]]])
            if np.all(np.isfinite(inertia)):
                moments = np.linalg.eigvalsh(inertia)
        if problems:
            continue
        reasons = []
        if not math.isfinite(mass) or mass < 0.0:
            reasons.append(f"mass {mass} (a mass must be >= 0 kg)")
        if el is not None:
            tol = 1e-12 * max(1.0, float(np.abs(moments).max(initial=0.0))) if np.all(np.isfinite(moments)) else 0
            # Principal moments of a real body satisfy the triangle inequality I1 + I2 >= I3.
            physical = np.all(np.isfinite(moments)) and np.all(moments >= -tol) and \
                moments[0] + moments[1] >= moments[2] - tol
            if not physical:
                reasons.append(f"principal moments {moments} (not positive semi-definite, or I1 + I2 < I3)")
        if reasons:
            bad_inertia.append(f"{where}{' (fixed to the base)' if name in immovable else ''}: {', '.join(reasons)}")
    if problems:
        raise UrdfParseError(f"{path}: " + "; ".join(problems))
    movable_bad = [b for b in bad_inertia if "(fixed to the base)" not in b]
    if movable_bad and strict:
        raise InvalidInertiaError(
            f"{path}: physically impossible inertia on {len(bad_inertia)} link(s): " + "; ".join(bad_inertia)
            + ". Fix the file, or load it anyway with strict=False"
        )
    if bad_inertia:
        warnings.warn(f"{path}: physically impossible inertia on {len(bad_inertia)} link(s), loaded anyway: "
                      + "; ".join(bad_inertia), UrdfWarning, stacklevel=3)
    return mimic


def build_model(path: Path) -> pin.Model:
    """Pinocchio's model of a checked URDF; the parser's own reason in the error if it fails.

    urdfdom reports why it refuses a file on the process's stderr, so that stream is captured
    while Pinocchio parses and its text joins the `UrdfParseError`.
    """
    with tempfile.TemporaryFile(mode="w+b") as captured:
        saved = os.dup(2)
        try:
            os.dup2(captured.fileno(), 2)
            try:
                return pin.buildModelFromUrdf(str(path))
            except (RuntimeError, ValueError) as exc:
                error: Exception = exc
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        reason = " ".join(captured.read().decode(errors="replace").split())
    raise UrdfParseError(f"Pinocchio cannot build a model from {path}: {error}"
                         + (f" (the URDF parser said: {reason[:500]})" if reason else "")) from error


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
    """

    model: pin.Model
    tip: str
    locked_joints: list[int]
    reference_q: np.ndarray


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
    chain = []
    j = full_model.frames[find_frame(full_model, tip)].parentJoint
    while j > 0:
        chain.append(j)
        j = full_model.parents[j]
    on_chain = set(chain)
    reference = pin.neutral(full_model)
    for joint_name, value in (locked or {}).items():
        if not full_model.existJointName(joint_name):
            raise InvalidInputError(f"locked joint {joint_name!r} does not exist; the joints are "
                                    f"{list(full_model.names)[1:]}")
        jid = full_model.getJointId(joint_name)
        if jid in on_chain:
            raise InvalidInputError(f"joint {joint_name!r} is on the chain to {tip!r}; it cannot be locked")
        if full_model.joints[jid].nq != 1:
            raise InvalidInputError(f"locked joint {joint_name!r} has nq != 1; give it its neutral value")
        reference[full_model.joints[jid].idx_q] = real_number(value, f"locked[{joint_name!r}]")
    mimicking = sorted(mimic & {full_model.names[j] for j in on_chain})
    if mimicking:
        raise UnsupportedJointError(
            f"joint(s) {mimicking} on the chain to {tip!r} mimic other joints; sfcore would treat them as "
            "independent, a wrong model: make them fixed or remove the <mimic> elements")
    locked_joints = [j for j in range(1, full_model.njoints) if j not in on_chain]
    try:
        model = pin.buildReducedModel(full_model, locked_joints, reference) if locked_joints else full_model.copy()
    except ValueError as exc:  # Pinocchio could not tell a locked joint's frame from a link's
        end = default_tip(full_model, grippers=False)
        if defaulted and tip != end:  # then keep the gripper on the chain rather than fail
            return reduce_to_chain(full_model, end, locked, mimic)
        raise UnsupportedJointError(
            f"Pinocchio cannot lock the joints off the chain to {tip!r} ({exc}); the usual cause is a joint "
            "with the same name as a link: rename one of them in the URDF") from exc
    if model.nv == 0:
        raise UnsupportedJointError(f"the chain to {tip!r} has no moving joint")
    return Chain(model, tip, locked_joints, reference)
