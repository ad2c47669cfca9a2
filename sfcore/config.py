"""Experiment configs: TOML files validated into frozen, typed config objects.

A config describes one experiment: the robot, the task (start, ball), one or more motions to
compare, the torque noise, the simulation and the outputs. ``configs/`` holds examples; every
key is documented in :data:`SCHEMA` (type, default, range and meaning).

Loading validates everything: an unknown section or key, a wrong type, a value out of range, a
missing key, a vector of the wrong length or a TOML syntax error each raise their own
:class:`ConfigError` subclass whose message names the file, the key and what is allowed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .exceptions import SfcoreError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class ConfigError(SfcoreError):
    """A config that cannot be used; the message names the file and the key."""


class ConfigSyntaxError(ConfigError):
    """The file is not valid TOML."""


class UnknownConfigKeyError(ConfigError):
    """A section or key that the schema does not have."""


class MissingConfigKeyError(ConfigError):
    """A required key is absent."""


class ConfigTypeError(ConfigError):
    """A value of the wrong type."""


class ConfigValueError(ConfigError):
    """A value of the right type but out of range or not among the allowed choices."""


# ---------------------------------------------------------------------------- the schema
_REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One config key: its type, default (``_REQUIRED`` if none) and an extra check."""

    kind: str  # "str", "int", "float", "bool", "vector", "floats", "table", "strings"
    default: Any = _REQUIRED
    check: Callable[[Any], str | None] | None = None  # returns an error message or None
    doc: str = ""


def _positive(x: float) -> str | None:
    return None if x > 0 else "must be > 0"


def _non_negative(x: float) -> str | None:
    return None if x >= 0 else "must be >= 0"


def _choice(*allowed: str) -> Callable[[Any], str | None]:
    return lambda x: None if x in allowed else f"must be one of {list(allowed)}"


#: The baselines a potential-field motion can be compared with (``[motions.NAME] baselines``).
BASELINES = ("k_s_zero", "time_matched")


def _subset(*allowed: str) -> Callable[[Any], str | None]:
    return lambda x: None if set(x) <= set(allowed) and len(set(x)) == len(x) else \
        f"must be distinct names from {list(allowed)}"


def _axes(x: str) -> str | None:
    ok = x and all(c in "xyz" for c in x) and len(set(x)) == len(x)
    return None if ok else "must be a non-empty subset of 'xyz', e.g. 'xy' or 'xyz'"


def _trials(x: int) -> str | None:
    return None if 1 <= x <= 10_000_000 else "must be between 1 and 10000000"


SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("str", "experiment", doc="name of the experiment (the default output folder)"),
        "description": Key("str", "", doc="free text"),
    },
    "robot": {
        "example": Key("str", None, doc="an arm name from `sfcore robots` (or give urdf)"),
        "urdf": Key("str", None, doc="URDF path, relative to the config file"),
        "tip": Key("str", None, doc="tip frame; default: the robot's default"),
        "axes": Key("str", "xyz", _axes, "output axes"),
        "q_init": Key("vector", None, doc="start posture / IK guess [rad]; default: the robot's home"),
        "locked": Key("table", None, doc="positions of off-chain joints to lock, by name"),
    },
    "task": {
        "start": Key("vector", None, doc="start point p0 [m]; default: the end point at q_init"),
        "start_offset": Key("vector", None, doc="start = home end point + this [m]"),
        "target": Key("vector", None, doc="ball centre p_h [m]"),
        "target_offset": Key("vector", None, doc="target = start + this [m]"),
        "ball_diameter": Key("float", 0.010, _positive, "D_t [m]"),
        "bat_diameter": Key("float", 0.006, _non_negative, "D_b [m]; hit radius (D_t + D_b) / 2"),
    },
    "motion": {
        "kind": Key("str", _REQUIRED, _choice("potential_field", "straight_line", "aligned"), "the planner"),
        # potential_field
        "k_s": Key("float", 35.0, _non_negative, "eq. (15) gain before the hit [N/m]"),
        "k_h": Key("float", 75.0, _non_negative, "eq. (16) attraction before the hit [N]"),
        "k_d": Key("float", 30.0, _non_negative, "eq. (17) damping before the hit [N s/m]"),
        "k_s_after": Key("float", 0.0, _non_negative, "k_s after the hit [N/m]"),
        "k_h_after": Key("float", 0.0, _non_negative, "k_h after the hit [N]"),
        "k_d_after": Key("float", 40.0, _non_negative, "k_d after the hit [N s/m]"),
        "stop_speed": Key("float", 0.005, _positive, "end of motion after the hit [m/s]"),
        "time_limit": Key("float", 2.0, _positive, "longest motion [s]"),
        "block_normalized": Key("bool", False, doc="u_N1 from the block-normalised N"),
        "direction": Key("str", "N", _choice("N", "gramian", "propagated"), "source of the f_s direction"),
        "gramian_horizon": Key("float", 0.1, _positive, "horizon of the Gramian direction [s]"),
        "baselines": Key("strings", ["k_s_zero", "time_matched"], _subset(*BASELINES),
                         "fair comparisons run beside this motion: the same planner with k_s = 0, and the "
                         "straight line through the ball retimed to pass it at this motion's hit time"),
        # aligned (beyond the paper: sfcore.planning.aligned)
        "hit_time": Key("float", None, _positive, "aligned: when to pass the ball [s]; default: the first "
                        "potential_field motion's hit time, else 0.3 s"),
        "speed": Key("float", None, _positive, "aligned: end-point speed at the ball [m/s]; default: the "
                     "approach's mean speed"),
        # straight_line
        "end": Key("vector", None, doc="end of the line [m]; default: the target"),
        "end_offset": Key("vector", None, doc="end = start + this [m]"),
        "duration": Key("float", 0.4, _positive, "line motion time t_f [s]"),
    },
    "noise": {
        "variance": Key("floats", _REQUIRED, doc="torque-noise variance, scalar or per joint [N^2 m^2]"),
        "period": Key("float", 1e-3, _positive, "noise resampling period [s]"),
        "seed": Key("int", 0, _non_negative, "seed; trial k's noise depends on (seed, k) only"),
    },
    "simulation": {
        "trials": Key("int", 1000, _trials, "Monte Carlo trials"),
        "integrator": Key("str", "euler", _choice("euler", "rk4"), "integrator"),
        "dt": Key("float", 1e-3, _positive, "control period [s]"),
    },
    "outputs": {
        "arrays": Key("bool", True, doc="write arrays.npz (trajectories, miss distances)"),
        "figures": Key("bool", False, doc="write PNG/SVG figures"),
        "html": Key("bool", False, doc="write the meshcat scene as HTML"),
    },
    "reference": {
        "batting_average": Key("table", None, doc="published batting averages by motion name"),
        "source": Key("str", "", doc="where the reference numbers come from"),
    },
}


# ---------------------------------------------------------------------------- config objects
@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: which arm, its tip, output axes and start posture."""

    example: str | None
    urdf: str | None
    tip: str | None
    axes: str
    q_init: tuple[float, ...] | None
    locked: Mapping[str, float] | None


@dataclass(frozen=True)
class TaskConfig:
    """``[task]``: start, ball, diameters [m]."""

    start: tuple[float, ...] | None
    start_offset: tuple[float, ...] | None
    target: tuple[float, ...] | None
    target_offset: tuple[float, ...] | None
    ball_diameter: float
    bat_diameter: float

    @property
    def hit_radius(self) -> float:
        """(D_t + D_b) / 2 [m]."""
        return 0.5 * (self.ball_diameter + self.bat_diameter)


@dataclass(frozen=True)
class MotionConfig:
    """``[motions.NAME]``: one motion to plan and simulate."""

    name: str
    kind: str
    k_s: float
    k_h: float
    k_d: float
    k_s_after: float
    k_h_after: float
    k_d_after: float
    stop_speed: float
    time_limit: float
    block_normalized: bool
    direction: str
    gramian_horizon: float
    baselines: tuple[str, ...]
    hit_time: float | None
    speed: float | None
    end: tuple[float, ...] | None
    end_offset: tuple[float, ...] | None
    duration: float


@dataclass(frozen=True)
class NoiseConfig:
    """``[noise]``: variance [N^2 m^2], period [s], seed."""

    variance: tuple[float, ...]
    period: float
    seed: int


@dataclass(frozen=True)
class SimulationConfig:
    """``[simulation]``: trials, integrator, control period [s]."""

    trials: int
    integrator: str
    dt: float


@dataclass(frozen=True)
class OutputsConfig:
    """``[outputs]``: what a run writes besides results.json."""

    arrays: bool
    figures: bool
    html: bool


@dataclass(frozen=True)
class ExperimentConfig:
    """A validated experiment config.

    Attributes:
        raw: The resolved config as a plain dict (defaults filled in), as written to a run's
            ``config.json``; :meth:`digest` hashes it.
        path: The file it came from (None for a config built in code).
    """

    name: str
    description: str
    robot: RobotConfig
    task: TaskConfig
    motions: tuple[MotionConfig, ...]
    noise: NoiseConfig
    simulation: SimulationConfig
    outputs: OutputsConfig
    reference: Mapping[str, Any]
    raw: Mapping[str, Any]
    path: Path | None

    def digest(self) -> str:
        """SHA-256 of the resolved config (canonical JSON), the key of a sweep case."""
        text = json.dumps(self.raw, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def with_overrides(self, overrides: Mapping[str, Any]) -> ExperimentConfig:
        """A new validated config with dotted keys replaced, e.g. ``{"motions.planned.k_s": 20}``."""
        data = copy.deepcopy(dict(self.raw))
        for dotted, value in overrides.items():
            set_dotted(data, dotted, value, self.path)
        return from_dict(data, self.path)


# ---------------------------------------------------------------------------- validation
def _where(path: Path | None, key: str) -> str:
    return f"{path if path is not None else '<config>'}: {key}"


def _coerce(value: Any, key: Key, where: str) -> Any:
    kind = key.kind
    if value is None and key.default is None:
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
    elif kind in ("vector", "floats"):
        items = [value] if kind == "floats" and isinstance(value, (int, float)) else value
        if isinstance(items, bool) or not isinstance(items, list) or not items or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in items
        ):
            raise ConfigTypeError(f"{where} should be a non-empty list of numbers, got {value!r}")
        value = tuple(float(x) for x in items)
        if not all(math.isfinite(x) for x in value):
            raise ConfigValueError(f"{where} should be finite, got {value}")
        if kind == "floats" and any(x < 0 for x in value):
            raise ConfigValueError(f"{where} must be >= 0, got {value}")
    elif kind == "table":
        if not isinstance(value, dict):
            raise ConfigTypeError(f"{where} should be a table, got {value!r}")
    elif kind == "strings":
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise ConfigTypeError(f"{where} should be a list of names, got {value!r}")
        value = list(value)
    if key.check is not None:
        problem = key.check(value)
        if problem:
            raise ConfigValueError(f"{where} {problem}, got {value!r}")
    return value


def _section(data: Mapping[str, Any], name: str, schema: Mapping[str, Key], path: Path | None) -> dict[str, Any]:
    unknown = sorted(set(data) - set(schema))
    if unknown:
        label = f"[{name}] " if name else ""
        raise UnknownConfigKeyError(
            f"{_where(path, label + unknown[0])} is not a known key; the keys are {sorted(schema)}"
        )
    out = {}
    for key_name, key in schema.items():
        dotted = f"{name}.{key_name}" if name else key_name
        if key_name in data:
            out[key_name] = _coerce(data[key_name], key, _where(path, dotted))
        elif key.default is _REQUIRED:
            raise MissingConfigKeyError(f"{_where(path, dotted)} is required ({key.doc})")
        else:
            out[key_name] = key.default
    return out


_SECTIONS = ("robot", "task", "motions", "noise", "simulation", "outputs", "reference")


def from_dict(data: Mapping[str, Any], path: Path | None = None) -> ExperimentConfig:
    """Validate a config given as a dict (as parsed from TOML)."""
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    top.update(data.get("", {}))  # a resolved config keeps its top-level keys under ""
    tables = {k: v for k, v in data.items() if isinstance(v, dict) and k != ""}
    unknown = sorted(set(tables) - set(_SECTIONS))
    if unknown:
        raise UnknownConfigKeyError(
            f"{_where(path, '[' + unknown[0] + ']')} is not a known section; the sections are {list(_SECTIONS)}"
        )
    for required in ("robot", "task", "motions", "noise"):
        if required not in tables:
            raise MissingConfigKeyError(f"{_where(path, '[' + required + ']')} section is required")
    raw: dict[str, Any] = {"": _section(top, "", SCHEMA[""], path)}
    for name in ("robot", "task", "noise", "simulation", "outputs", "reference"):
        raw[name] = _section(tables.get(name, {}), name, SCHEMA[name], path)
    motions_raw = tables["motions"]
    if not motions_raw or not all(isinstance(v, dict) for v in motions_raw.values()):
        raise ConfigTypeError(
            f"{_where(path, '[motions]')} should hold one table per motion, e.g. [motions.planned] "
            "with kind = 'potential_field'"
        )
    raw["motions"] = {name: _section(table, f"motions.{name}", SCHEMA["motion"], path)
                      for name, table in motions_raw.items()}

    robot = raw["robot"]
    if (robot["example"] is None) == (robot["urdf"] is None):
        raise ConfigValueError(f"{_where(path, 'robot')}: give exactly one of example = NAME or urdf = PATH")
    if robot["example"] is not None:
        from .robots import EXAMPLE_ARMS, shipped_urdfs

        if robot["example"] not in EXAMPLE_ARMS and robot["example"] not in shipped_urdfs():
            raise ConfigValueError(
                f"{_where(path, 'robot.example')} = {robot['example']!r} is not a known arm; "
                f"the curated arms are {sorted(EXAMPLE_ARMS)} (`sfcore robots --all` lists the others)"
            )
    if robot["urdf"] is not None and path is not None and not Path(robot["urdf"]).is_absolute():
        robot["urdf"] = str((path.parent / robot["urdf"]).resolve())
    m = len(robot["axes"])
    task = raw["task"]
    for key in ("start", "start_offset", "target", "target_offset"):
        if task[key] is not None and len(task[key]) != m:
            raise ConfigValueError(
                f"{_where(path, 'task.' + key)} has {len(task[key])} entries; the output axes "
                f"{robot['axes']!r} need {m}"
            )
    if (task["target"] is None) == (task["target_offset"] is None):
        raise ConfigValueError(f"{_where(path, 'task')}: give exactly one of target or target_offset")
    if task["start"] is not None and task["start_offset"] is not None:
        raise ConfigValueError(f"{_where(path, 'task')}: give start or start_offset, not both")
    for name, motion in raw["motions"].items():
        for key in ("end", "end_offset"):
            if motion[key] is not None and len(motion[key]) != m:
                raise ConfigValueError(
                    f"{_where(path, f'motions.{name}.{key}')} has {len(motion[key])} entries; need {m}"
                )

    def tup(x: Any) -> Any:
        return None if x is None else tuple(x)

    return ExperimentConfig(
        name=raw[""]["name"],
        description=raw[""]["description"],
        robot=RobotConfig(robot["example"], robot["urdf"], robot["tip"], robot["axes"],
                          tup(robot["q_init"]), robot["locked"]),
        task=TaskConfig(tup(task["start"]), tup(task["start_offset"]), tup(task["target"]),
                        tup(task["target_offset"]), task["ball_diameter"], task["bat_diameter"]),
        motions=tuple(
            MotionConfig(name=name, **{k: (tup(v) if k in ("end", "end_offset", "baselines") else v)
                                       for k, v in motion.items()})
            for name, motion in raw["motions"].items()
        ),
        noise=NoiseConfig(tuple(raw["noise"]["variance"]), raw["noise"]["period"], raw["noise"]["seed"]),
        simulation=SimulationConfig(**raw["simulation"]),
        outputs=OutputsConfig(**raw["outputs"]),
        reference=raw["reference"],
        raw=_jsonable(raw),
        path=path,
    )


def _jsonable(raw: Mapping[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(raw, allow_nan=False))
    except (TypeError, ValueError) as exc:  # a value TOML cannot hold, from a config built in code
        raise ConfigTypeError(f"the config holds a value that is not a TOML number, string, list or "
                              f"table: {exc}") from None


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate a TOML experiment config.

    Raises:
        ConfigError: (a subclass of) for anything wrong, naming the file and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist"
                          + (" (it is a folder)" if path.is_dir() else ""))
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


def set_dotted(data: dict[str, Any], dotted: str, value: Any, path: Path | None = None) -> None:
    """Set ``a.b.c`` in a nested dict; top-level keys live under the ``""`` section."""
    parts = dotted.split(".")
    if len(parts) == 1:
        parts = ["", *parts]
    node = data
    for part in parts[:-1]:
        if not isinstance(node, dict) or part not in node:
            raise UnknownConfigKeyError(f"{_where(path, dotted)}: there is no {part!r} to set")
        node = node[part]
    if not isinstance(node, dict) or parts[-1] not in node:
        allowed = sorted(node) if isinstance(node, dict) else []
        raise UnknownConfigKeyError(f"{_where(path, dotted)} is not a key of the config; the keys there are {allowed}")
    node[parts[-1]] = value


def parse_value(text: str) -> Any:
    """Parse one ``--set`` value as TOML (``20``, ``1e-3``, ``true``, ``[1, 2]``, ``"rk4"``);
    a bare word that is not TOML is taken as a string.
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
