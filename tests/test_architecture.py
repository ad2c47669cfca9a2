"""The house plan of docs/architecture.md, held against the code: every import of a sfcore
module points to a lower layer, the core never imports the application wing, and only the
modules named for them import Pinocchio's URDF parsers, matplotlib and meshcat."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).parent.parent / "sfcore"

#: Layers from the ground up; a module may import modules of lower layers only.
LAYERS = [
    {"exceptions", "display"},
    {"inputs", "urdf", "kinematics", "robots", "noise", "trajectory"},
    {"model"},
    {"linearization", "integration", "ik"},
    {"controllability", "simulation", "prediction"},
    {"planning", "statistics"},
    {"__init__"},  # the public API of the core
    # the application wing
    {"experiments", "config"},
    {"viz"},
    {"batch"},
    {"tuning", "suite"},
    {"cli"},
    {"__main__"},
]
CORE = set().union(*LAYERS[:7])
LAYER = {name: level for level, names in enumerate(LAYERS) for name in names}


def top_module(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return parts[0]


def imports(path: Path) -> set[str]:
    """The sfcore modules (top level: ``planning``, ``viz``, ...) that ``path`` imports."""
    here = path.relative_to(PACKAGE).parts
    package = list(here[:-1])  # the package the file is in, below sfcore
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if node.module and node.module.split(".")[0] == "sfcore":
                    found.add(node.module.split(".")[1] if "." in node.module else "__init__")
                continue
            base = package[: len(package) - (node.level - 1)]
            target = base + (node.module.split(".") if node.module else [])
            found.add(target[0] if target else "__init__")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "sfcore":
                    found.add(alias.name.split(".")[1] if "." in alias.name else "__init__")
    return found


def modules():
    return sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_layer():
    assert {top_module(p) if p.parent == PACKAGE else p.parent.name for p in modules()} <= set(LAYER)


def test_imports_point_down():
    wrong = []
    for path in modules():
        mine = top_module(path) if path.parent == PACKAGE else path.parent.name
        for other in imports(path) - {mine}:
            if LAYER[other] >= LAYER[mine]:
                wrong.append(f"{path.relative_to(PACKAGE)} imports {other} (layer {LAYER[other]} >= {LAYER[mine]})")
    assert not wrong, "\n".join(wrong)


def test_the_core_never_imports_the_application_wing():
    for path in modules():
        mine = top_module(path) if path.parent == PACKAGE else path.parent.name
        if mine in CORE:
            assert imports(path) <= CORE, f"{path.relative_to(PACKAGE)} imports {imports(path) - CORE}"


def third_party(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_only_named_modules_touch_parsers_and_plotting():
    for path in modules():
        name = str(path.relative_to(PACKAGE))
        if {"matplotlib", "meshcat"} & third_party(path):
            assert name.startswith("viz/"), f"{name} imports matplotlib or meshcat"
        if "buildModelFromUrdf" in path.read_text():
            assert name == "urdf.py", f"{name} calls Pinocchio's URDF model parser"
        if "buildGeomFromUrdf" in path.read_text():
            assert name == "viz/scene.py", f"{name} reads URDF geometry"
