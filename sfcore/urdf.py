"""Reading a URDF before Pinocchio does (`sfcore.chain` cuts the model it builds down to the
serial chain from the base to the tip).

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
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import (
    FloatingBaseError,
    InvalidInertiaError,
    UrdfNotFoundError,
    UrdfParseError,
    UrdfWarning,
)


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
        origin = inertial.find("origin")
        for attribute in ("xyz", "rpy"):
            text = "0 0 0" if origin is None else origin.get(attribute, "0 0 0")
            try:
                finite = all(math.isfinite(float(x)) for x in text.split())
            except ValueError:
                finite = False
            if not finite:
                what = "centre of mass" if attribute == "xyz" else "orientation of the inertia"
                reasons.append(f"{what} <origin {attribute}=\"{text}\"> (three finite numbers are needed)")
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
