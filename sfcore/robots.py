"""Where the arms live: the bundled SR-402DD and the arms that example-robot-data ships.

example-robot-data 6.x on PyPI installs its URDF files (under ``cmeel.prefix/share``) but no
Python module, so the files are found through the installed distribution's file list.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from .exceptions import SfcoreError, UnknownRobotError

#: The folder holding sfcore's own URDF files (the SR-402DD reference arm).
URDF_DIR = Path(__file__).resolve().parent / "urdf"


@dataclass(frozen=True)
class ExampleArm:
    """An arm sfcore knows how to load by name.

    Attributes:
        name: Short name, e.g. ``"ur5"``.
        path: URDF path relative to example-robot-data's ``robots`` folder, or absolute.
        tip: Default tip frame (the bat, tool or flange).
        description: One line for ``sfcore robots``.
        q_home: A comfortable posture of the chain's joints [rad or m], or None for
            `sfcore.posture.well_conditioned_posture`.
    """

    name: str
    path: str
    tip: str
    description: str
    q_home: tuple[float, ...] | None = field(default=None)


EXAMPLE_ARMS: dict[str, ExampleArm] = {
    arm.name: arm
    for arm in (
        ExampleArm("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", "Universal Robots UR3, 6 DOF",
                   (0.0, -1.2, 1.6, -1.9, -1.57, 0.0)),
        ExampleArm("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", "Universal Robots UR5, 6 DOF",
                   (0.0, -1.2, 1.6, -1.9, -1.57, 0.0)),
        ExampleArm("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0",
                   "Universal Robots UR10, 6 DOF", (0.0, -1.2, 1.6, -1.9, -1.57, 0.0)),
        ExampleArm("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp",
                   "Franka Emika Panda, 7 DOF (fingers locked)",
                   (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)),
        ExampleArm("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector",
                   "Kinova Jaco 2 (j2s6s200), 6 DOF, three continuous joints",
                   (0.0, 3.6, 1.2, 0.0, 1.0, 0.0)),
        ExampleArm("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", "UFactory xArm7, 7 DOF",
                   (0.0, 0.3, 0.0, 1.0, 0.0, 0.7, 0.0)),
        ExampleArm("z1", "z1_description/urdf/z1.urdf", "link06",
                   "Unitree Z1, 6 DOF (gripper locked)", (0.0, 1.0, -1.0, 0.3, 0.0, 0.0)),
        ExampleArm("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", "wrist_left_ft_tool_link",
                   "PAL TALOS humanoid's left arm, 6 DOF (gripper locked)", (0.4, 0.0, -1.2, 0.0, 0.0, 0.0)),
        ExampleArm("so101", "so_arm_description/urdf/so101.urdf", "gripper_frame_link",
                   "SO-ARM101 (LeRobot), 5 DOF (gripper locked)"),
        ExampleArm("double_pendulum", "double_pendulum_description/urdf/double_pendulum_simple.urdf",
                   "link3", "Vertical double pendulum, 2 DOF", (0.3, 0.4)),
        ExampleArm("sr402dd", str(URDF_DIR / "sr402dd.urdf"), "bat",
                   "SR-402DD horizontal direct-drive arm of the paper, 2 DOF (bundled)",
                   (0.988, -1.977)),
    )
}


@cache
def example_robot_data_dir() -> Path:
    """Return the ``robots`` folder of the installed example-robot-data package.

    Raises:
        SfcoreError: example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise SfcoreError(
            "example-robot-data is not installed; `pip install example-robot-data` provides the "
            "URDF files of ur5, panda and the other example arms"
        ) from exc
    for file in dist.files or ():
        parts = Path(file).parts
        if "example-robot-data" in parts and "robots" in parts:
            full = Path(str(dist.locate_file(file)))
            while full.name != "robots":
                full = full.parent
            return full
    raise SfcoreError("example-robot-data is installed but ships no 'robots' folder")


@cache
def shipped_urdfs() -> dict[str, Path]:
    """Every URDF file example-robot-data ships, by file name without ``.urdf`` (e.g.
    ``"talos_left_arm"``); names found twice are left out (ambiguous). Empty if the package is
    not installed.
    """
    try:
        robots = example_robot_data_dir()
    except SfcoreError:
        return {}
    found: dict[str, list[Path]] = {}
    for path in sorted(robots.rglob("*.urdf")):
        found.setdefault(path.stem, []).append(path)
    return {name: paths[0] for name, paths in found.items() if len(paths) == 1}


def example_urdf_path(name: str) -> Path:
    """Return the URDF path of the arm ``name``: one of `EXAMPLE_ARMS` (with its tip and
    home posture), or any URDF file that example-robot-data ships, by its file name
    (`shipped_urdfs`; its off-chain joints are locked, the tip is the end of the chain).

    Raises:
        UnknownRobotError: Neither; the message lists the curated arms and says where the rest are.
    """
    if not isinstance(name, str):
        raise UnknownRobotError(repr(name), sorted(EXAMPLE_ARMS))
    if name in EXAMPLE_ARMS:
        path = Path(EXAMPLE_ARMS[name].path)
        return path if path.is_absolute() else example_robot_data_dir() / path
    if name in shipped_urdfs():
        return shipped_urdfs()[name]
    raise UnknownRobotError(name, sorted(EXAMPLE_ARMS) + sorted(shipped_urdfs()))


def package_dirs(urdf_path: Path | str | None = None) -> list[Path]:
    """Folders in which ``package://NAME/...`` mesh URIs are resolved (of a URDF at
    ``urdf_path``: also the three folders above it).
    """
    dirs = [URDF_DIR]
    try:
        robots = example_robot_data_dir()
        # URIs read package://example-robot-data/robots/..., so the package root is two up
        dirs += [robots, robots.parent.parent]
    except SfcoreError:
        pass
    return dirs + ([] if urdf_path is None else list(Path(urdf_path).resolve().parents)[:3])


def resolve_uri(uri: str, urdf_path: Path | None = None) -> Path:
    """Turn a mesh URI from a URDF (``package://``, ``file://`` or relative) into a path.

    Args:
        uri: The ``filename`` attribute of a URDF ``<mesh>``.
        urdf_path: The URDF the URI came from; relative paths are taken from its folder.

    Raises:
        SfcoreError: No package folder holds the file.
    """
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        candidates = [base / rest for base in package_dirs()]
        if urdf_path is not None:
            # A package is often the folder above the URDF's own folder.
            candidates += [parent.parent / rest for parent in Path(urdf_path).resolve().parents]
        for candidate in candidates:
            if candidate.exists():
                return candidate
        raise SfcoreError(f"cannot resolve {uri!r}: none of {[str(c) for c in candidates[:4]]} exists")
    base = Path(urdf_path).parent if urdf_path is not None else Path.cwd()
    return base / uri
