"""The house plan of docs/architecture.md, held against the code: every import of a sfcore
module points to a lower layer, the core never imports the application wing (sfcore.runs), no
module of the core is over 400 lines, every module has its test file and a line on the page,
and only the modules named for them import Pinocchio's URDF parsers, matplotlib and meshcat."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).parent.parent / "sfcore"
TESTS = Path(__file__).parent

#: The core's layers from the ground up; a module may import modules of lower layers only.
#: Packages (planning, viz) count as one module.
CORE_LAYERS = [
    {"exceptions", "display", "lanes", "draws", "special"},
    {"arguments", "threads", "compiled_cache", "sign_convention", "ties", "fixed_order"},
    {"urdf", "kinematics", "robots", "noise", "trajectory", "batting", "posture", "chain", "gaussian_disc",
     "coordinates"},
    {"aba", "batched", "rollouts", "passing"},
    {"model", "aba_derivatives", "aba_lanes"},
    {"linearization", "integration", "ik", "inverse_dynamics", "limits"},
    {"feedback"},
    {"controller", "covariance", "covariance_adjoint", "stepping", "gramian"},
    {"control", "closed_loop_horizon"},
    {"controllability", "simulation", "prediction", "approach"},
    {"planning", "statistics"},
    {"viz"},
    {"__init__"},  # the public API of the core
]
#: The application wing (sfcore.runs), on top of the whole core, in its own layers.
WING_LAYERS = [
    {"runs.errors", "runs.schema", "runs.progress"},
    {"runs.registry", "runs.overrides", "runs.folders", "runs.results", "runs.cluster"},
    {"runs.planners", "runs.controllers", "runs.noises", "runs.plugins"},
    {"runs.config"},
    {"runs.validation"},
    {"runs.scenario"},
    {"runs.run", "runs.paper"},
    {"runs.sweep", "runs.tuning", "runs.arms"},
    {"runs.suite"},
    {"runs.feedback_study", "runs.speed_accuracy", "runs.which_motion"},
    {"runs.cli", "runs.__init__"},
]
LAYERS = [*CORE_LAYERS, *WING_LAYERS, {"__main__"}]  # python -m sfcore runs the wing's CLI
CORE = set().union(*CORE_LAYERS)
LAYER = {name: level for level, names in enumerate(LAYERS) for name in names}


def unit(path: Path) -> str:
    """The architectural unit of a file: a core module or package, or ``runs.<module>``."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    if parts[0] == "runs":
        return f"runs.{parts[1]}" if len(parts) > 1 else "runs.__init__"
    return parts[0]


def _unit_of(dotted: list[str]) -> str:
    if not dotted:
        return "__init__"
    if dotted[0] == "runs":
        return f"runs.{dotted[1]}" if len(dotted) > 1 else "runs.__init__"
    return dotted[0]


def imports(path: Path) -> set[str]:
    """The sfcore units (``planning``, ``viz``, ``runs.config``, ...) that ``path`` imports."""
    package = list(path.relative_to(PACKAGE).parts[:-1])  # the package the file is in, below sfcore
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if node.module and node.module.split(".")[0] == "sfcore":
                    found.add(_unit_of(node.module.split(".")[1:]))
                continue
            base = package[: len(package) - (node.level - 1)]
            target = base + (node.module.split(".") if node.module else [])
            if not node.module:  # from . import x, y: each name may be a module
                found |= {_unit_of(target + [alias.name]) for alias in node.names}
            else:
                found.add(_unit_of(target))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "sfcore":
                    found.add(_unit_of(alias.name.split(".")[1:]))
    return {name for name in found if name in LAYER or not name.startswith("runs.")} - {"runs.__version__"}


def modules():
    return sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_layer():
    assert {unit(p) for p in modules()} <= set(LAYER), {unit(p) for p in modules()} - set(LAYER)


def test_imports_point_down():
    wrong = []
    for path in modules():
        mine = unit(path)
        for other in imports(path) - {mine}:
            if other not in LAYER:
                continue  # a name imported from a package's __init__ (``from .. import __version__``)
            if LAYER[other] >= LAYER[mine]:
                wrong.append(f"{path.relative_to(PACKAGE)} imports {other} (layer {LAYER[other]} >= {LAYER[mine]})")
    assert not wrong, "\n".join(wrong)


def test_the_core_never_imports_the_application_wing():
    for path in modules():
        mine = unit(path)
        if mine in CORE:
            assert {i for i in imports(path) if i.startswith("runs")} == set(), f"{path.relative_to(PACKAGE)}"


def test_no_module_of_the_core_is_over_400_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in modules() if unit(p) in CORE
            and (n := len(p.read_text().splitlines())) > 400}
    assert not long, long


def test_every_module_of_the_core_and_the_cli_has_its_test_file():
    units = {unit(p) for p in modules()} - {"__init__", "__main__", "runs.__init__"}
    missing = sorted(u for u in units if not (TESTS / f"test_{u.split('.')[-1]}.py").is_file())
    assert not missing, missing


def test_the_architecture_page_names_every_module_at_its_layer():
    """docs/architecture.md has one table row per module, ``| layer | `file` | ...``, and its
    layer is the one the import check above holds the code to."""
    page = (PACKAGE.parent / "docs" / "architecture.md").read_text()
    rows = {}
    for line in page.splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) >= 3 and cells[0].isdigit() and cells[1].startswith("`") and cells[1].endswith(".py`"):
            rows[cells[1].strip("`")] = int(cells[0])
    files = {str(p.relative_to(PACKAGE)): unit(p) for p in modules()}
    assert sorted(rows) == sorted(files)
    wrong = {f: (rows[f], LAYER[u]) for f, u in files.items() if rows[f] != LAYER[u]}
    assert not wrong, wrong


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


def test_every_declared_dependency_is_used():
    """`yourdfpy` was declared, never imported, and pulled in trimesh (about 105 MB)."""
    import re

    import tomllib

    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]
    imported = set()
    for path in modules():
        imported |= third_party(path)
    text = "\n".join(p.read_text() for p in modules())
    module_of = {"pin": "pinocchio", "example-robot-data": None, "tomli": "tomli"}
    for requirement in project["dependencies"]:
        name = re.split(r"[<>=;\[ ]", requirement, maxsplit=1)[0]
        module = module_of.get(name, name.replace("-", "_"))
        if module is None:  # found through its installed files, not imported
            assert '"example-robot-data"' in text
            continue
        assert module in imported or f"import {module}" in text, f"{name} is declared but never imported"


def test_a_run_flows_one_way_validation_first_and_never_again():
    """Issue 31: a run validates before it plans (no function of sfcore/planning runs before
    `validate` returns), and after validation never calls into runs/validation.py again (it reads
    the validated task and the config). Held with `sys.setprofile` on a 20-trial run of the paper's
    hitting config and of the UR5's physical one (the actuator noise, saturation, the best-timed
    line; its best motion left out, which plans for a minute). It fails on 6ab8550's
    `Scenario.torque_fraction`, which called back into validation.
    """
    from sfcore.runs import load_config
    from sfcore.runs.config import from_dict

    for name in ("paper_hitting", "ur5_physical"):
        raw = dict(load_config(name).raw)
        raw["motions"] = {k: v for k, v in raw["motions"].items() if v["kind"] != "best_motion"}
        wrong = _calls_out_of_order(from_dict(raw).with_overrides({"simulation.trials": 20}))
        assert not wrong, (name, wrong)


def _calls_out_of_order(cfg):
    """The calls of a run of ``cfg`` into sfcore/planning before validation is over, and into
    runs/validation.py after it."""
    import sys

    import sfcore.runs.run as run
    import sfcore.runs.validation as validation

    validation_file, planning = validation.__file__, str(PACKAGE / "planning")
    state, wrong = {"validated": False}, set()
    original = run.validate

    def validated(*args, **kwargs):
        task = original(*args, **kwargs)
        state["validated"] = True
        return task

    def watch(frame, event, arg):
        if event != "call":
            return
        file = frame.f_code.co_filename
        if state["validated"] and file == validation_file:
            wrong.add(f"after validation: runs/validation.py:{frame.f_code.co_name}")
        elif not state["validated"] and file.startswith(planning):
            wrong.add(f"before validation is over: planning {frame.f_code.co_name}")

    run.validate = validated
    sys.setprofile(watch)
    try:
        run.run_experiment(cfg, progress=False)
    finally:
        sys.setprofile(None)
        run.validate = original
    assert state["validated"]
    return sorted(wrong)


def test_postures_are_checked_once_per_public_call():
    """Issue 31: the checked API (`Arm.check_q`) stays at the boundary; the core's inner loops use
    unchecked internals. On `make run`'s config (20 trials), the posture checks are at most the
    calls from the wing into the core's public functions (10,177 checks before, from the path
    follower, the batched RNEA and N along the path)."""
    import sys

    import sfcore.model as model
    from sfcore.runs import load_config
    from sfcore.runs.run import run_experiment

    core, wing = str(PACKAGE) + "/", str(PACKAGE / "runs") + "/"
    counts = {"check_q": 0, "public": 0}

    def in_core(file: str) -> bool:
        return file.startswith(core) and not file.startswith(wing)

    def watch(frame, event, arg):
        if event != "call":
            return
        code = frame.f_code
        if code is model.Arm.check_q.__code__:
            counts["check_q"] += 1
        elif in_core(code.co_filename) and not code.co_name.startswith("_") and frame.f_back is not None \
                and not in_core(frame.f_back.f_code.co_filename):
            counts["public"] += 1

    cfg = load_config("paper_hitting").with_overrides({"simulation.trials": 20})
    run_experiment(cfg, progress=False)  # compiled and cached first
    sys.setprofile(watch)
    try:
        run_experiment(cfg, progress=False)
    finally:
        sys.setprofile(None)
    assert 0 < counts["check_q"] <= counts["public"], counts
