"""Experiment configs: TOML files validated into frozen, typed config objects.

A config describes one experiment: the robot, the task (start, ball), one or more motions to
compare, the torque noise, the simulation and the outputs. Every key is declared once, as a
field of the section's dataclass below, with its type, default, check and meaning in the
field's metadata (`sfcore.runs.schema.key`); `SCHEMA` is derived from those fields, so the
schema and the objects cannot drift apart. The motion kinds and the keys each reads come from
the planner registry (`sfcore.runs.planners`); dotted-key overrides and ``--set`` parsing are in
`sfcore.runs.overrides`. Dataclass metadata rather
than pydantic: the checks reuse the core's own constants and errors, there is no second
dependency, and the frozen dataclasses are what the rest of the wing reads.

Loading validates everything: an unknown section or key, a wrong type, a value out of range, a
missing key, a vector of the wrong length or a TOML syntax error each raise their own
`ConfigError` subclass whose message names the file, the key and what is allowed.

The paper's two experiments and the other examples ship with the package (``configs/``):
``load_config("paper_hitting")`` finds them by name, installed or not.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, overload

from ..integration import INTEGRATORS
from .controllers import CONTROLLERS, ControllerOptions
from .errors import (
    ConfigError,
    ConfigSyntaxError,
    ConfigTypeError,
    ConfigValueError,
    MissingConfigKeyError,
    UnknownConfigKeyError,
)
from .noises import NOISES, NoiseOptions
from .overrides import located, parse_assignments, parse_grid, parse_value, set_dotted
from .planners import BASELINES, PLANNERS, Motion, motion_names, motion_schema
from .plugins import import_plugins, resolved_plugins
from .registry import Registry
from .schema import (
    Key,
    key,
    must_be_non_negative,
    must_be_positive,
    one_of,
    schema_of,
    trial_count,
    trial_counts,
    valid_axes,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "BASELINES", "CONFIG_DIR", "SCHEMA", "ExperimentConfig", "Key", "MotionConfig",
    "from_dict", "load_config", "packaged_configs", "parse_assignments", "parse_grid", "parse_value", "set_dotted",
]

M = TypeVar("M", bound=Motion)

#: The folder of the configs shipped with the package (the paper's experiments and examples).
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
# The kinds a motion can name are sfcore.runs.planners.PLANNERS, read at validation (not copied
# here), so that a planner registered after import is accepted.

# ---------------------------------------------------------------------------- the sections
@dataclass(frozen=True, kw_only=True)
class HeaderConfig:
    """The top-level keys."""

    name: str = key("str", "experiment", doc="name of the experiment (the default output folder)")
    description: str = key("str", "", doc="free text")
    plugins: tuple[str, ...] = key("strings", [], doc="Python files (beside the config) or modules that register "
                                   "their own planner, controller or noise kinds, imported first (sfcore.runs.plugins)")


@dataclass(frozen=True, kw_only=True)
class RobotConfig:
    """``[robot]``: which arm, its tip, output axes and start posture."""

    example: str | None = key("str", None, doc="an arm name from `sfcore robots` (or give urdf)")
    urdf: str | None = key("str", None, doc="URDF path, relative to the config file")
    tip: str | None = key("str", None, doc="tip frame; default: the robot's default")
    axes: str = key("str", "xyz", valid_axes, "output axes")
    q_init: tuple[float, ...] | None = key("vector", None,
                                           doc="start posture / IK guess [rad]; default: the robot's home")
    locked: Mapping[str, float] | None = key("table", None, doc="positions of off-chain joints to lock, by name")
    effort_limits: tuple[float, ...] | None = key(
        "vector", None, lambda x: None if all(v > 0 for v in x) else "must all be > 0 [N m or N]",
        "each joint's effort limit [N m or N], instead of the URDF's (for a URDF that gives none)")
    velocity_limits: tuple[float, ...] | None = key(
        "vector", None, lambda x: None if all(v > 0 for v in x) else "must all be > 0 [rad/s or m/s]",
        "each joint's velocity limit [rad/s or m/s], instead of the URDF's")


@dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """``[task]``: start, ball, diameters [m]."""

    start: tuple[float, ...] | None = key("vector", None, doc="start point [m]; default: the end point at q_init")
    start_offset: tuple[float, ...] | None = key("vector", None, doc="start = home end point + this [m]")
    target: tuple[float, ...] | None = key("vector", None, doc="ball centre [m]")
    target_offset: tuple[float, ...] | None = key("vector", None, doc="target = start + this [m]")
    target_in: str = key("str", "world", one_of("world", "tip"),
                         "the frame of task.target: world, or tip (3 entries in the tip frame at the start "
                         "posture, e.g. [0, 0, 0.1] is 10 cm along the tool's z axis)")
    ball_diameter: float = key("float", 0.010, must_be_positive, "D_t [m]")
    bat_diameter: float = key("float", 0.006, must_be_non_negative, "D_b [m]; hit radius (D_t + D_b) / 2")

    @property
    def hit_radius(self) -> float:
        """(D_t + D_b) / 2 [m]."""
        return 0.5 * (self.ball_diameter + self.bat_diameter)


#: ``[motions.NAME]`` resolved: the table's kind's options (`sfcore.runs.planners.Motion`); the
#: name 0.1.0 gave the one class that held every kind's keys.
MotionConfig = Motion

#: The keys every motion of a resolved config carries, whatever its kind (with their defaults
#: where the kind does not take them): the keys of 0.1.0, whose resolved configs held every key in
#: every motion, so that their digests stay. A key that a planner added since appears only in the
#: motions of its kind.
LEGACY_MOTION_KEYS = frozenset({
    "kind", "k_s", "k_h", "k_d", "k_s_after", "k_h_after", "k_d_after", "stop_speed", "time_limit",
    "block_normalized", "direction", "gramian_horizon", "baselines", "hit_time", "speed", "max_speed_ratio",
    "evaluations", "distance", "planner_trials", "end", "end_offset", "duration"})


#: ``[noise]`` and ``[controller]`` resolved: their kind's options (`sfcore.runs.noises`,
#: `sfcore.runs.controllers`); the names 0.1.0 gave the one class that held every kind's keys.
NoiseConfig = NoiseOptions
ControllerConfig = ControllerOptions

#: The keys of ``[noise]`` and ``[controller]`` that a resolved config holds whatever the kind
#: (with 0.1.0's defaults where the kind does not take them), so that digests stay; a key that a
#: kind added since appears only under its kind.
LEGACY_KIND_KEYS: dict[str, dict[str, Any]] = {
    "noise": {"variance": None, "period": 1e-3, "seed": 0, "kind": "constant", "torque_fraction": (0.0,),
              "floor_share": 0.01},
    "controller": {"kind": "feedforward", "kp": None, "kd": None, "frequency_hz": 2.0, "damping": 1.0,
                   "state_weight": (1e4,), "torque_weight": (1.0,), "delay": 0.0, "saturate": False,
                   "allow_unstable": False},
}
#: The families of the sections whose keys depend on their kind.
KIND_SECTIONS: dict[str, Registry[Any]] = {"noise": NOISES, "controller": CONTROLLERS}


#: Keys left out of a resolved config (and its digest) while they hold their defaults, so that
#: configs written before the keys existed keep their digests; ``with_overrides`` puts them back.
OPTIONAL_KEYS = {"": ("plugins",), "noise": ("kind", "torque_fraction", "floor_share"), "simulation": ("keep",),
                 "robot": ("effort_limits", "velocity_limits"),
                 "task": ("target_in",)}

#: Motion keys added to a kind after configs of it existed: left out of the resolved config while
#: unset (None), as `OPTIONAL_KEYS` are.
OPTIONAL_MOTION_KEYS = frozenset({"hit_window", "hit_speed", "switch_radius"})

@dataclass(frozen=True, kw_only=True)
class SimulationConfig:
    """``[simulation]``: trials, integrator, control period [s], what the Monte Carlo keeps."""

    trials: int = key("int", 1000, trial_count, "Monte Carlo trials")
    integrator: str = key("str", "euler", one_of(*INTEGRATORS), "integrator")
    dt: float = key("float", 1e-3, must_be_positive, "control period [s]")
    keep: str = key("str", "all", one_of("all", "statistics"),
                    "what the Monte Carlo keeps: every end point ('all'), or only what results.json needs "
                    "('statistics': each trial's closest approach and the clouds the summary reads, so memory "
                    "grows with the trials, not trials x samples; no figures or scene)")


@dataclass(frozen=True, kw_only=True)
class OutputsConfig:
    """``[outputs]``: what a run writes and reports besides the batting averages."""

    arrays: bool = key("bool", True, doc="write arrays.npz (trajectories, miss distances)")
    figures: bool = key("bool", False, doc="write PNG/SVG figures")
    html: bool = key("bool", False, doc="write the meshcat scene as HTML")
    cloud_times: tuple[float, ...] = key("times", [], doc="times at which results.json reports each motion's "
                                         "Monte Carlo error cloud against u_N1 (section III-B) [s]")
    path_figure: tuple[str, ...] = key("strings", [], doc="motions drawn in figures/error_along_paths.png, by "
                                       "their names in results.json (e.g. a baseline 'planned_time_matched'); "
                                       "default: every motion")
    batting_average_at: tuple[int, ...] = key("counts", [], trial_counts,
                                              "also report the batting average of the first N trials, for "
                                              "each N (the paper's experiment had 50)")


@dataclass(frozen=True, kw_only=True)
class ReferenceConfig:
    """``[reference]``: published numbers to compare with."""

    batting_average: Mapping[str, float] | None = key("table", None, doc="published batting averages by motion name")
    source: str = key("str", "", doc="where the reference numbers come from")


#: The sections: TOML table name -> the dataclass that declares its keys ("" is the top level,
#: "motion" the schema of each ``[motions.NAME]`` table).
SECTIONS: dict[str, type] = {
    "": HeaderConfig, "robot": RobotConfig, "task": TaskConfig,
    "noise": NoiseOptions, "simulation": SimulationConfig, "outputs": OutputsConfig,
    "reference": ReferenceConfig, "controller": ControllerOptions,
}
_REQUIRED_TABLES = ("robot", "task", "motions", "noise")
_TABLES = ("robot", "task", "motions", "noise", "simulation", "outputs", "reference", "controller")


#: Every key of every section, derived from the dataclasses above; ``"motion"``, ``"noise"`` and
#: ``"controller"``: the keys of every kind registered (`sfcore.runs.registry`), read when asked.
class _Schema(dict):  # type: ignore[type-arg]
    """The sections' keys; ``motion``, ``noise`` and ``controller`` read from their registries
    each time, so that a kind registered since is in them.
    """

    def __getitem__(self, name: str) -> dict[str, Key]:
        live = {"motion": motion_schema, "noise": NOISES.schema, "controller": CONTROLLERS.schema}
        return live[name]() if name in live else super().__getitem__(name)


SCHEMA: dict[str, dict[str, Key]] = _Schema({name: schema_of(cls) for name, cls in SECTIONS.items()})
SCHEMA.update(motion=motion_schema(), noise=NOISES.schema(), controller=CONTROLLERS.schema())  # for items()


# ---------------------------------------------------------------------------- the config
@dataclass(frozen=True)
class ExperimentConfig:
    """A validated experiment config.

    Attributes:
        raw: The resolved config as a plain dict (defaults filled in), as written to a run's
            ``config.json``; `digest` hashes it.
        path: The file it came from (None for a config built in code).
    """

    name: str
    description: str
    robot: RobotConfig
    task: TaskConfig
    motions: tuple[Motion, ...]
    noise: NoiseOptions
    simulation: SimulationConfig
    outputs: OutputsConfig
    reference: Mapping[str, Any]
    raw: Mapping[str, Any]
    path: Path | None
    controller: ControllerOptions = ControllerOptions()

    @property
    def where(self) -> str:
        """How errors name this config: its file, else its name."""
        return str(self.path) if self.path is not None else self.name

    @overload
    def motion(self, name: str) -> Motion: ...

    @overload
    def motion(self, name: str, options: type[M]) -> M: ...

    def motion(self, name: str, options: type[Motion] = Motion) -> Motion:
        """The motion called ``name``, resolved into its kind's options (`sfcore.runs.planners`);
        with ``options`` (e.g. ``PotentialFieldMotion``), checked to be of that kind.

        Raises:
            ConfigError: No such motion (the message lists the motions), or not of that kind.
        """
        for motion in self.motions:
            if motion.name == name:
                if not isinstance(motion, options):
                    raise ConfigError(f"{self.where}: motions.{name} is kind = {motion.kind!r}, not the "
                                      f"{options.__name__} asked for")
                return motion
        raise ConfigError(f"{self.where}: no motion {name!r}; the motions are {[m.name for m in self.motions]}")

    @property
    def motion_names(self) -> list[str]:
        """The names a run gives its motions (each planned motion, then its baselines)."""
        return motion_names(self.motions)

    def digest(self) -> str:
        """SHA-256 of the resolved config (canonical JSON), the key of a sweep case."""
        text = json.dumps(self.raw, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def with_overrides(self, overrides: Mapping[str, Any]) -> ExperimentConfig:
        """A new validated config with dotted keys replaced, e.g. ``{"motions.planned.k_s": 20}``."""
        data = copy.deepcopy(dict(self.raw))
        if any(dotted.split(".")[0] == "controller" for dotted in overrides) and "controller" not in data:
            data["controller"] = _jsonable(dict(LEGACY_KIND_KEYS["controller"]))
        for table, names in OPTIONAL_KEYS.items():
            for name in names:
                default = LEGACY_KIND_KEYS[table][name] if table in LEGACY_KIND_KEYS else SCHEMA[table][name].default
                data[table].setdefault(name, _jsonable({"v": default})["v"])
        for table, registry in KIND_SECTIONS.items():  # another kind: the old kind's own keys go
            old, new = data.get(table, {}).get("kind"), overrides.get(f"{table}.kind")
            if table in data and new in registry and old in registry and new != old:
                for name in set(registry[str(old)].keys) - set(registry[str(new)].keys):
                    if name in LEGACY_KIND_KEYS[table]:
                        data[table][name] = _jsonable({"v": LEGACY_KIND_KEYS[table][name]})["v"]
                    else:
                        data[table].pop(name, None)
            kind = new if new in registry else old
            if table in data and kind in registry:  # the kind's own keys can be set
                for name, spec in registry[str(kind)].schema.items():
                    if not spec.required:
                        data[table].setdefault(name, _jsonable({"v": spec.default})["v"])
        for motion in data["motions"].values():
            for name in OPTIONAL_MOTION_KEYS & set(PLANNERS[motion["kind"]].schema):
                motion.setdefault(name, None)
        for dotted, value in overrides.items():
            set_dotted(data, dotted, value, self.path)
        return from_dict(data, self.path)


# ---------------------------------------------------------------------------- validation
def _numbers(items: Any) -> bool:
    return isinstance(items, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items)


def _coerce(value: Any, spec: Key, where: str) -> Any:
    kind = spec.kind
    if value is None and spec.default is None and not spec.required:
        return None
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigTypeError(f"{where} should be a string, got {value!r}")
    elif kind == "bool":
        if not isinstance(value, bool):
            raise ConfigTypeError(f"{where} should be true or false, got {value!r}")
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigTypeError(f"{where} should be an integer, got {value!r}")
    elif kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigTypeError(f"{where} should be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigValueError(f"{where} should be finite, got {value}")
    elif kind in ("vector", "floats", "times"):
        items = [value] if kind == "floats" and isinstance(value, (int, float)) else value
        if isinstance(items, bool) or not _numbers(items) or (not items and kind != "times"):
            what = "a list of numbers" if kind == "times" else "a non-empty list of numbers"
            raise ConfigTypeError(f"{where} should be {what}, got {value!r}")
        value = tuple(float(x) for x in items)
        if not all(math.isfinite(x) for x in value):
            raise ConfigValueError(f"{where} should be finite, got {value}")
        if kind in ("floats", "times") and any(x < 0 for x in value):
            raise ConfigValueError(f"{where} must be >= 0, got {value}")
    elif kind == "counts":
        if not isinstance(value, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in value):
            raise ConfigTypeError(f"{where} should be a list of integers, got {value!r}")
        value = tuple(value)
    elif kind == "table":
        if not isinstance(value, dict):
            raise ConfigTypeError(f"{where} should be a table, got {value!r}")
    elif kind == "strings":
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise ConfigTypeError(f"{where} should be a list of names, got {value!r}")
        value = tuple(value)
    if spec.check is not None:
        problem = spec.check(value)
        if problem:
            raise ConfigValueError(f"{where} {problem}, got {value!r}")
    return value


def _section(data: Mapping[str, Any], name: str, schema: Mapping[str, Key], path: Path | None) -> dict[str, Any]:
    """The section's values, coerced and checked, defaults filled in."""
    unknown = sorted(set(data) - set(schema))
    if unknown:
        label = f"[{name}] " if name else ""
        raise UnknownConfigKeyError(
            f"{located(path, label + unknown[0])} is not a known key; the keys are {sorted(schema)}"
        )
    out = {}
    for key_name, spec in schema.items():
        dotted = f"{name}.{key_name}" if name else key_name
        if key_name in data:
            out[key_name] = _coerce(data[key_name], spec, located(path, dotted))
        elif spec.required:
            raise MissingConfigKeyError(f"{located(path, dotted)} is required ({spec.doc})")
        else:
            out[key_name] = tuple(spec.default) if isinstance(spec.default, list) else spec.default
    return out


def _check_robot(robot: dict[str, Any], path: Path | None) -> None:
    if (robot["example"] is None) == (robot["urdf"] is None):
        raise ConfigValueError(f"{located(path, 'robot')}: give exactly one of example = NAME or urdf = PATH")
    if robot["example"] is not None:
        from ..robots import EXAMPLE_ARMS, shipped_urdfs

        if robot["example"] not in EXAMPLE_ARMS and robot["example"] not in shipped_urdfs():
            raise ConfigValueError(
                f"{located(path, 'robot.example')} = {robot['example']!r} is not a known arm; "
                f"the curated arms are {sorted(EXAMPLE_ARMS)} (`sfcore robots --all` lists the others)"
            )
    if robot["urdf"] is not None and path is not None and not Path(robot["urdf"]).is_absolute():
        robot["urdf"] = str((path.parent / robot["urdf"]).resolve())


def _check_lengths(raw: dict[str, Any], path: Path | None) -> None:
    axes = raw["robot"]["axes"]
    m = len(axes)
    task = raw["task"]
    for name in ("start", "start_offset", "target", "target_offset"):
        if task[name] is not None and len(task[name]) != m:
            raise ConfigValueError(
                f"{located(path, 'task.' + name)} has {len(task[name])} entries; the output axes {axes!r} need {m}"
            )
    if (task["target"] is None) == (task["target_offset"] is None):
        raise ConfigValueError(f"{located(path, 'task')}: give exactly one of target or target_offset")
    if task["start"] is not None and task["start_offset"] is not None:
        raise ConfigValueError(f"{located(path, 'task')}: give start or start_offset, not both")
    for motion_name, motion in raw["motions"].items():
        for name in ("end", "end_offset"):
            if motion[name] is not None and len(motion[name]) != m:
                raise ConfigValueError(
                    f"{located(path, f'motions.{motion_name}.{name}')} has {len(motion[name])} entries; need {m}"
                )


def from_dict(data: Mapping[str, Any], path: Path | None = None) -> ExperimentConfig:
    """Validate a config given as a dict (as parsed from TOML, or a run's ``config.json``)."""
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    top.update(data.get("", {}))  # a resolved config keeps its top-level keys under ""
    tables = {k: v for k, v in data.items() if isinstance(v, dict) and k != ""}
    unknown = sorted(set(tables) - set(_TABLES))
    if unknown:
        raise UnknownConfigKeyError(
            f"{located(path, '[' + unknown[0] + ']')} is not a known section; the sections are {list(_TABLES)}"
        )
    for required in _REQUIRED_TABLES:
        if required not in tables:
            raise MissingConfigKeyError(f"{located(path, '[' + required + ']')} section is required")
    raw: dict[str, Any] = {"": _section(top, "", SCHEMA[""], path)}
    raw[""]["plugins"] = resolved_plugins(raw[""]["plugins"], path)
    import_plugins(raw[""]["plugins"], path)  # their kinds registered before the kinds are read
    for name in ("robot", "task", "simulation", "outputs", "reference"):
        raw[name] = _section(tables.get(name, {}), name, SCHEMA[name], path)
    raw["noise"], noise = _kind_table(tables["noise"], "noise", path)
    motions_raw = tables["motions"]
    if not motions_raw or not all(isinstance(v, dict) for v in motions_raw.values()):
        raise ConfigTypeError(
            f"{located(path, '[motions]')} should hold one table per motion, e.g. [motions.planned] "
            "with kind = 'potential_field'"
        )
    union = motion_schema()
    raw["motions"] = {name: _section(table, f"motions.{name}", union, path) for name, table in motions_raw.items()}
    _check_motion_keys(raw["motions"], union, path)
    motions = tuple(PLANNERS[m["kind"]].options(name=name, **{k: m[k] for k in PLANNERS[m["kind"]].schema})
                    for name, m in raw["motions"].items())
    for motion in raw["motions"].values():  # the resolved form: 0.1.0's keys, and the kind's own
        own = PLANNERS[motion["kind"]].schema
        for name in [k for k in motion if k not in LEGACY_MOTION_KEYS and k not in own]:
            del motion[name]
        # a key added to a kind after its configs were written appears only when it is set, so
        # that their digests (and result folders) stay
        for name in [k for k in motion if k in OPTIONAL_MOTION_KEYS and motion[k] is None]:
            del motion[name]
    _check_reference(raw["reference"], raw["motions"], path)
    _check_robot(raw["robot"], path)
    _check_lengths(raw, path)
    resolved, controller = _kind_table(tables.get("controller", {}), "controller", path)
    if resolved != LEGACY_KIND_KEYS["controller"]:
        raw["controller"] = resolved  # a feed-forward run keeps the digest (and config.json) it had
    if raw["simulation"]["keep"] == "statistics" and (raw["outputs"]["figures"] or raw["outputs"]["html"]):
        drawn = [f"outputs.{k} = true" for k in ("figures", "html") if raw["outputs"][k]]
        raise ConfigValueError(f"{located(path, 'simulation.keep')} = 'statistics' keeps no end points to draw, but "
                               f"{' and '.join(drawn)}; set keep = 'all' or turn them off")
    for table, names in OPTIONAL_KEYS.items():
        for name in names:
            default = LEGACY_KIND_KEYS[table][name] if table in LEGACY_KIND_KEYS else _default(SCHEMA[table][name])
            if raw[table][name] == default:
                del raw[table][name]
    return ExperimentConfig(
        name=raw[""]["name"],
        description=raw[""]["description"],
        robot=RobotConfig(**raw["robot"]),
        task=TaskConfig(**raw["task"]),
        motions=motions,
        noise=noise,
        simulation=SimulationConfig(**raw["simulation"]),
        outputs=OutputsConfig(**raw["outputs"]),
        reference={k: v for k, v in raw["reference"].items()},
        raw=_jsonable(raw),
        path=path,
        controller=controller,
    )


def _check_reference(reference: Mapping[str, Any], motions: Mapping[str, dict[str, Any]], path: Path | None) -> None:
    """``[reference] batting_average``: each a number in [0, 1], each naming a motion of the run
    or one of its baselines (``NAME_time_matched``, ...).
    """
    table = reference["batting_average"] or {}
    names = set()
    for name, motion in motions.items():
        names.add(name)
        planner = PLANNERS[motion["kind"]]
        if planner.hits:
            names |= {f"{name}_{b}" for b in motion["baselines"] if planner.k_s_zero or b != "k_s_zero"}
    for name, value in table.items():
        where = located(path, f"reference.batting_average.{name}")
        if name not in names:
            raise ConfigValueError(f"{where} names no motion of the run; the motions are {sorted(names)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigTypeError(f"{where} should be a batting average between 0 and 1, got {value!r}")
        if not 0.0 <= value <= 1.0:
            raise ConfigValueError(f"{where} should be between 0 and 1 (a fraction of the trials), got {value!r}")


def _check_motion_keys(motions: Mapping[str, dict[str, Any]], union: Mapping[str, Key], path: Path | None) -> None:
    """A key of another motion kind set away from its default (potential-field gains on a straight
    line) is refused: the planner would silently ignore it.
    """
    defaults = {name: tuple(spec.default) if isinstance(spec.default, list) else spec.default
                for name, spec in union.items() if not spec.required}
    for name, motion in motions.items():
        kind = motion["kind"]
        keys = PLANNERS[kind].keys
        foreign = sorted(k for k, v in motion.items() if k not in keys and k != "kind" and v != defaults[k])
        if foreign:
            raise ConfigValueError(f"{located(path, f'motions.{name}.{foreign[0]}')} does not apply to kind = "
                                   f"{kind!r}; its keys are {sorted(keys)}")


def _default(spec: Key) -> Any:
    """A key's default as a resolved config holds it (a list default as a tuple)."""
    return tuple(spec.default) if isinstance(spec.default, list) else spec.default


def _kind_table(data: Mapping[str, Any], name: str, path: Path | None) -> tuple[dict[str, Any], Any]:
    """A ``[noise]`` or ``[controller]`` table read against its kind's own keys (`KIND_SECTIONS`):
    coerced, checked, the kind's defaults filled in. A key of another kind is refused unless it
    holds a default (the resolved form of a config keeps 0.1.0's keys).

    Returns:
        The resolved table (0.1.0's keys, `LEGACY_KIND_KEYS`, with their defaults where the kind
        has none, then the kind's own) and the kind's options.
    """
    registry = KIND_SECTIONS[name]
    union = registry.schema()
    unknown = sorted(set(data) - set(union))
    if unknown:
        raise UnknownConfigKeyError(f"{located(path, f'[{name}] ' + unknown[0])} is not a known key; the keys are "
                                    f"{sorted(union)}")
    kind = _coerce(data.get("kind", union["kind"].default), union["kind"], located(path, f"{name}.kind"))
    entry = registry[kind]
    own, legacy = entry.schema, LEGACY_KIND_KEYS[name]
    for key_name in sorted(set(data) - set(own)):
        where = located(path, f"{name}.{key_name}")
        if data[key_name] is None and legacy.get(key_name, 0) is None:
            continue  # the resolved form's placeholder of a key this kind does not take
        value = _coerce(data[key_name], union[key_name], where)
        holders = [other for other in registry.values() if key_name in other.schema]
        if value not in [_default(other.schema[key_name]) for other in holders] + [legacy.get(key_name)]:
            raise ConfigValueError(f"{where} does not apply to kind = {kind!r} (it applies to kind = "
                                   f"{' or '.join(repr(other.kind) for other in holders)}); its keys are "
                                   f"{sorted(entry.keys)}: set {name}.kind or drop {name}.{key_name}")
    values: dict[str, Any] = {}
    for key_name, spec in own.items():
        where = located(path, f"{name}.{key_name}")
        if data.get(key_name) is not None or (key_name in data and not spec.required):
            values[key_name] = _coerce(data[key_name], spec, where)
        elif spec.required:
            raise MissingConfigKeyError(f"{where} is required for kind = {kind!r} ({spec.doc})")
        else:
            values[key_name] = _default(spec)
    options = entry.options(**values)
    problem = entry.check(options) if entry.check is not None else None
    if problem:
        raise ConfigValueError(f"{located(path, name)}: {problem}")
    resolved = {k: values.get(k, default) for k, default in legacy.items()}
    resolved.update({k: v for k, v in values.items() if k not in legacy})
    return resolved, options


def _jsonable(raw: Mapping[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(raw, allow_nan=False))
    except (TypeError, ValueError) as exc:  # a value TOML cannot hold, from a config built in code
        raise ConfigTypeError(f"the config holds a value that is not a TOML number, string, list or "
                              f"table: {exc}") from None


def packaged_configs() -> list[str]:
    """The names of the configs shipped with the package (``load_config(name)`` reads them)."""
    return sorted(p.stem for p in CONFIG_DIR.glob("*.toml"))


def _resolve(path: str | Path) -> Path:
    """A file path as given, else a shipped config named ``path`` (with or without ``.toml``)."""
    given = Path(path)
    if given.exists() or given.parent != Path("."):
        return given
    packaged = CONFIG_DIR / (given.name if given.suffix == ".toml" else f"{given.name}.toml")
    return packaged if packaged.is_file() else given


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate a TOML experiment config: a file, or the name of a shipped config
    (``"paper_hitting"``; `packaged_configs` lists them).

    Raises:
        ConfigError: (a subclass of) for anything wrong, naming the file and the key.
    """
    path = _resolve(path)
    if not path.is_file():
        hint = "" if path.parent != Path(".") else f"; the shipped configs are {packaged_configs()}"
        raise ConfigError(f"config file {str(path)!r} does not exist"
                          + (" (it is a folder)" if path.is_dir() else hint))
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigSyntaxError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason}); "
                                "TOML files are UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigSyntaxError(f"{path}: not valid TOML: {exc}") from exc
    return from_dict(data, path)
