"""Reading a URDF before Pinocchio does, and finding frames in the model it builds.

Pinocchio's URDF parser reports a malformed file only as "cannot build a model"; these checks
run first so that the error names the link or joint at fault.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import (
    BranchingTreeError,
    FloatingBaseError,
    InvalidInertiaError,
    UnknownFrameError,
    UrdfNotFoundError,
    UrdfParseError,
)


def check_urdf(path: Path) -> None:
    """Validate the URDF file before Pinocchio sees it, so errors name the problem."""
    if not path.is_file():
        raise UrdfNotFoundError(f"URDF file {str(path)!r} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfParseError(f"{path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise UrdfParseError(f"{path}: the root element is <{root.tag}>, a URDF needs <robot>")
    for joint in root.iter("joint"):
        kind = joint.get("type")
        if kind == "floating":
            raise FloatingBaseError(
                f"{path}: joint {joint.get('name')!r} is floating; sfcore models fixed-base arms, "
                "so fix the base (type='fixed') or remove the joint"
            )
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        mass_el = inertial.find("mass")
        mass = float(mass_el.get("value", "nan")) if mass_el is not None else 0.0
        if not math.isfinite(mass) or mass < 0.0:
            raise InvalidInertiaError(f"{path}: link {name!r} has mass {mass}; a mass must be >= 0 kg")
        el = inertial.find("inertia")
        if el is None:
            continue
        try:
            c = {k: float(el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        except ValueError as exc:
            raise UrdfParseError(f"{path}: link {name!r} has a non-numeric inertia: {exc}") from exc
        inertia = np.array([[c["ixx"], c["ixy"], c["ixz"]],
                            [c["ixy"], c["iyy"], c["iyz"]],
                            [c["ixz"], c["iyz"], c["izz"]]])
        eig = np.linalg.eigvalsh(inertia) if np.all(np.isfinite(inertia)) else np.array([np.nan])
        tol = 1e-12 * max(1.0, float(np.abs(eig).max(initial=0.0)))
        # Principal moments of a real body satisfy the triangle inequality I1 + I2 >= I3.
        physical = np.all(eig >= -tol) and (eig.size < 3 or eig[0] + eig[1] >= eig[2] - tol)
        if not physical:
            raise InvalidInertiaError(
                f"{path}: link {name!r} has an inertia tensor with principal moments {eig}, which "
                "is not positive (semi-)definite or breaks the triangle inequality I1 + I2 >= I3"
            )


def find_frame(model: pin.Model, name: str) -> int:
    """Frame id of ``name``, preferring a body frame when a joint shares the name."""
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise UnknownFrameError(name, [f.name for f in model.frames])
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return bodies[0] if bodies else matches[0]


def default_tip(model: pin.Model) -> str:
    """The last leaf body frame on the last joint of an unbranched chain."""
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
    on_last = [
        f.name for i, f in enumerate(model.frames)
        if f.parentJoint == last_joint and i not in parent_frames and f.type == pin.FrameType.BODY
    ]
    if not on_last:
        raise BranchingTreeError(leaf_frames)
    return on_last[-1]
