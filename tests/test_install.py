"""Issue 30: a tested dependency set. constraints.txt pins every package a fresh install gets, the
pins satisfy pyproject.toml's ranges (whose lower bounds are the tested versions), and every
install of the Makefile takes it."""

import re
from pathlib import Path

import tomllib
from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).parent.parent


def pins() -> dict[str, Version]:
    out = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            out[re.sub(r"[-_.]+", "-", name).lower()] = Version(version)
    return out


def requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    listed = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    return [r for r in map(Requirement, listed) if r.marker is None or r.marker.evaluate()]


def test_every_dependency_is_pinned_and_its_pin_is_in_its_range():
    pinned = pins()
    for requirement in requirements():
        name = re.sub(r"[-_.]+", "-", requirement.name).lower()
        assert name in pinned, f"{requirement.name} is not in constraints.txt (make lock)"
        assert requirement.specifier.contains(pinned[name]), f"{requirement} but constraints.txt pins {pinned[name]}"


def test_the_lower_bounds_are_the_tested_versions():
    """A range that starts below the pinned minor version claims versions nobody tested."""
    pinned = pins()
    for requirement in requirements():
        for spec in requirement.specifier:
            if spec.operator == ">=":
                low, tested = Version(spec.version), pinned[re.sub(r"[-_.]+", "-", requirement.name).lower()]
                assert (low.major, low.minor) == (tested.major, tested.minor), f"{requirement}: tested {tested}"


def test_every_install_of_the_makefile_takes_the_constraints():
    installs = [line for line in (ROOT / "Makefile").read_text().splitlines()
                if "pip install" in line and "-e " in line and "venv-latest" not in line]
    assert installs and all("-c $(LOCK)" in line for line in installs), installs
