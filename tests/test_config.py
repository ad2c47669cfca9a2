"""Experiment configs (sfcore.runs.config): the schema declared once, loading, validation errors, overrides."""

from pathlib import Path

import numpy as np
import pytest

import sfcore
from sfcore.runs import (
    ConfigError,
    ConfigSyntaxError,
    ConfigTypeError,
    ConfigValueError,
    MissingConfigKeyError,
    UnknownConfigKeyError,
)
from sfcore.runs.config import SCHEMA, SECTIONS, load_config, packaged_configs, parse_value

CONFIGS = Path(__file__).parent.parent / "configs"
BASE = (CONFIGS / "paper_hitting.toml").read_text()


def write(tmp_path, text):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert cfg.motions and cfg.simulation.trials >= 1
    assert len(cfg.digest()) == 64


def test_defaults_and_values():
    cfg = load_config(CONFIGS / "paper_hitting.toml")
    planned = cfg.motions[0]
    assert (planned.k_s, planned.k_h, planned.k_d, planned.k_d_after) == (35.0, 75.0, 30.0, 40.0)
    assert cfg.task.hit_radius == pytest.approx(0.008)
    assert cfg.noise.variance == (25.0, 25.0)
    assert cfg.reference["batting_average"]["straight_line"] == 0.36


def test_overrides_revalidate_and_change_the_digest():
    cfg = load_config(CONFIGS / "paper_hitting.toml")
    other = cfg.with_overrides({"motions.planned.k_s": 20, "simulation.trials": 10})
    assert other.motions[0].k_s == 20.0 and other.simulation.trials == 10
    assert other.digest() != cfg.digest()
    assert cfg.with_overrides({}).digest() == cfg.digest()
    with pytest.raises(UnknownConfigKeyError, match="k_q"):
        cfg.with_overrides({"motions.planned.k_q": 1})
    with pytest.raises(ConfigValueError, match="k_s must be >= 0"):
        cfg.with_overrides({"motions.planned.k_s": -1})


def test_parse_value():
    assert parse_value("20") == 20 and parse_value("1e-3") == 1e-3
    assert parse_value("true") is True and parse_value("[1, 2]") == [1, 2] and parse_value("rk4") == "rk4"


BAD = [
    ("syntax", BASE.replace("[noise]", "[noise"), ConfigSyntaxError, "not valid TOML"),
    ("unknown section", BASE + "\n[extras]\nx = 1\n", UnknownConfigKeyError, r"\[extras\] is not a known section"),
    ("unknown key", BASE.replace("seed = 0", "seed = 0\nsed = 1"), UnknownConfigKeyError, r"\[noise\] sed"),
    ("wrong type", BASE.replace("trials = 1000", 'trials = "many"'), ConfigTypeError, "simulation.trials should be an integer"),
    ("out of range", BASE.replace("trials = 1000", "trials = 0"), ConfigValueError, "simulation.trials must be between"),
    ("bad choice", BASE.replace('integrator = "euler"', 'integrator = "verlet"'), ConfigValueError, r"one of \['euler', 'rk4'\]"),
    ("missing key", BASE.replace('kind = "straight_line"', ""), MissingConfigKeyError, "motions.straight_line.kind is required"),
    ("missing section", BASE.replace("[noise]", "[noise_]"), UnknownConfigKeyError, "noise_"),
    ("vector length", BASE.replace("target = [0.30, 0.20]", "target = [0.3, 0.2, 0.1]"), ConfigValueError,
     "task.target has 3 entries"),
    ("unknown robot", BASE.replace('example = "sr402dd"', 'example = "sr999"'), ConfigValueError, "not a known arm"),
    ("two robots", BASE.replace('example = "sr402dd"', 'example = "sr402dd"\nurdf = "x.urdf"'), ConfigValueError,
     "exactly one of example"),
    ("negative variance", BASE.replace("variance = [25.0, 25.0]", "variance = [-1.0]"), ConfigValueError, ">= 0"),
    ("bad axes", BASE.replace('axes = "xy"', 'axes = "xq"'), ConfigValueError, "subset of 'xyz'"),
    ("nan", BASE.replace("duration = 0.4 ", "duration = nan "), ConfigValueError, "finite"),
    ("motions not tables", BASE.replace("[motions.planned]", "[motions]\nplanned = 3\n[motions.x]"), ConfigTypeError,
     "one table per motion"),
    # issue 23: what validate passed and run then met
    ("reference of the wrong type", BASE.replace("planned = 1.00,", 'planned = "all",'), ConfigTypeError,
     "reference.batting_average.planned should be a batting average"),
    ("reference out of range", BASE.replace("planned = 1.00,", "planned = 50,"), ConfigValueError,
     "between 0 and 1"),
    ("reference naming no motion", BASE.replace("planned = 1.00,", "planed = 1.00,"), ConfigValueError,
     r"reference.batting_average.planed names no motion of the run; the motions are \['aligned'"),
    ("another kind's key", BASE.replace('kind = "straight_line"', 'kind = "straight_line"\nk_s = 10.0'),
     ConfigValueError, r"motions.straight_line.k_s does not apply to kind = 'straight_line'; its keys are \['duration'"),
]


@pytest.mark.parametrize(("name", "text", "error", "match"), BAD, ids=[b[0] for b in BAD])
def test_bad_configs(tmp_path, name, text, error, match):
    path = write(tmp_path, text)
    with pytest.raises(error, match=match) as info:
        load_config(path)
    assert str(path) in str(info.value)  # every message names the file


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")


def test_urdf_path_is_relative_to_the_config(tmp_path):
    import shutil

    from sfcore.robots import URDF_DIR
    from sfcore.runs.scenario import build_arm

    (tmp_path / "robots").mkdir()
    shutil.copy(URDF_DIR / "sr402dd.urdf", tmp_path / "robots" / "mine.urdf")
    text = BASE.replace('example = "sr402dd"', 'urdf = "robots/mine.urdf"\ntip = "bat"')
    cfg = load_config(write(tmp_path, text))
    arm = build_arm(cfg)
    assert arm.n == 2 and arm.tip == "bat" and Path(cfg.robot.urdf).is_absolute()
    bad = load_config(write(tmp_path, text.replace("robots/mine.urdf", "robots/none.urdf")))
    from sfcore.exceptions import UrdfNotFoundError

    with pytest.raises(UrdfNotFoundError, match="none.urdf"):
        build_arm(bad)


def test_a_config_that_is_not_utf8_is_a_syntax_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b'name = "\xff\xfe"\n')
    with pytest.raises(ConfigSyntaxError, match="not UTF-8"):
        load_config(path)


def test_the_schema_is_the_dataclass_fields():
    """Every key is declared once: SCHEMA is read from the section dataclasses, and a resolved
    config has exactly those keys with the declared defaults."""
    import dataclasses

    from sfcore.runs.config import KIND_SECTIONS

    for section, cls in SECTIONS.items():
        classes = [entry.options for entry in KIND_SECTIONS[section].values()] if section in KIND_SECTIONS else [cls]
        declared = {f.name for c in classes for f in dataclasses.fields(c) if f.metadata.get("kind")}
        assert set(SCHEMA[section]) == declared
    from sfcore.runs.config import OPTIONAL_KEYS

    raw = load_config("paper_error_direction").raw  # the keys added since 0.1.0 only when set
    assert set(raw["simulation"]) | set(OPTIONAL_KEYS["simulation"]) == set(SCHEMA["simulation"])
    assert raw["simulation"]["integrator"] == SCHEMA["simulation"]["integrator"].default == "euler"
    assert SCHEMA["task"]["target"].default is None and not SCHEMA["noise"]["seed"].required
    # noise.variance: required by the kinds that take it; the actuator's floor comes from the limits
    from sfcore.runs.noises import NOISES

    assert NOISES["constant"].schema["variance"].required and "variance" not in NOISES["actuator"].schema


def test_the_config_reuses_the_cores_rules(tmp_path):
    from sfcore.integration import INTEGRATORS
    from sfcore.planning.potential_field import DIRECTIONS

    for integrator in INTEGRATORS:
        load_config("paper_error_direction").with_overrides({"simulation.integrator": integrator})
    for direction in DIRECTIONS:
        load_config("paper_hitting").with_overrides({"motions.planned.direction": direction})
    with pytest.raises(ConfigValueError, match="subset of 'xyz'"):
        load_config("paper_hitting").with_overrides({"robot.axes": "xx"})


def test_shipped_configs_load_by_name_and_are_package_data():
    assert {"paper_hitting", "paper_error_direction"} <= set(packaged_configs())
    assert load_config("paper_hitting").path == load_config("paper_hitting.toml").path
    with pytest.raises(ConfigError, match="shipped configs are"):
        load_config("no_such_experiment")
    assert issubclass(sfcore.runs.ConfigError, sfcore.SfcoreError)


def test_the_controller_section():
    """[controller]: feed-forward by default (the digest, and config.json, of a run without it
    unchanged), every key checked, keys of another kind refused, --set seeds the section."""
    from sfcore.runs.config import from_dict, load_config

    base = load_config("paper_hitting")
    assert base.controller.kind == "feedforward" and "controller" not in base.raw
    assert base.with_overrides({"noise.seed": 0}).digest() == base.digest()
    pd = base.with_overrides({"controller.kind": "pd", "controller.kp": [100.0, 10.0], "controller.kd": 5})
    assert pd.controller.kp == (100.0, 10.0) and pd.controller.kd == (5.0,) and pd.raw["controller"]["kind"] == "pd"
    assert from_dict(dict(pd.raw)).digest() == pd.digest()  # config.json reads back to the same config
    bad = [({"controller.kind": "mpc"}, "controller.kind"),
           ({"controller.kind": "pd", "controller.kp": 1.0}, "both kp and kd"),
           ({"controller.kind": "lqr", "controller.kp": 1.0}, "controller.kp does not apply"),
           ({"controller.kind": "lqr", "controller.torque_weight": 0}, "torque_weight"),
           ({"controller.delay": -0.001}, "controller.delay"),
           ({"controller.saturate": "yes"}, "controller.saturate"),
           ({"controller.frequency_hz": float("nan")}, "controller.frequency_hz"),
           ({"controller.gain": 3}, "controller.gain")]
    for overrides, message in bad:
        with pytest.raises(sfcore.runs.ConfigError, match=message):
            base.with_overrides(overrides)


def test_a_controller_is_checked_against_the_arm_before_work():
    from sfcore.runs import Scenario
    from sfcore.runs.config import load_config

    base = load_config("paper_hitting")
    for overrides, error, message in [
        ({"controller.kind": "pd", "controller.kp": [1.0, 2.0, 3.0], "controller.kd": 1.0}, sfcore.InvalidInputError,
         "controller .*one per joint"),
        ({"controller.kind": "computed_torque", "controller.delay": 0.0015}, sfcore.InvalidInputError,
         "whole number of control periods"),
        ({"controller.kind": "pd", "controller.kp": 100.0, "controller.kd": 3000.0}, sfcore.UnstableControllerError,
         "controller .*eigenvalue"),
    ]:
        with pytest.raises(error, match=message):
            Scenario(base.with_overrides(overrides))
    allowed = base.with_overrides({"controller.kind": "pd", "controller.kp": 100.0, "controller.kd": 3000.0,
                                   "controller.allow_unstable": True})
    with pytest.warns(sfcore.ControllerWarning):
        Scenario(allowed)
    scenario = Scenario(base.with_overrides({"controller.kind": "pd"}))  # gains from the 2 Hz default
    np.testing.assert_allclose(scenario.controller.kp, np.diag(scenario.arm.mass(scenario.q0)) * (4 * np.pi) ** 2)


def test_the_noise_kind_keys():
    from sfcore.runs import Scenario
    from sfcore.runs.config import load_config

    base = load_config("paper_hitting")
    assert "kind" not in base.raw["noise"] and base.noise.kind == "constant"  # the digest of old configs kept
    loud = base.with_overrides({"noise.kind": "signal_dependent", "noise.torque_fraction": [0.1, 0.2]})
    assert loud.raw["noise"]["kind"] == "signal_dependent" and loud.noise.torque_fraction == (0.1, 0.2)
    for overrides, message in [({"noise.kind": "multiplicative"}, "noise.kind"),
                               ({"noise.torque_fraction": 0.1}, "applies to kind = 'signal_dependent'"),
                               ({"noise.kind": "signal_dependent", "noise.torque_fraction": -1}, "torque_fraction")]:
        with pytest.raises(sfcore.runs.ConfigError, match=message):
            base.with_overrides(overrides)
    with pytest.raises(sfcore.runs.ConfigError, match="torque_fraction has 3 entries"):
        Scenario(base.with_overrides({"noise.kind": "signal_dependent", "noise.torque_fraction": [0.1, 0.2, 0.3]}))


def test_a_baseline_may_carry_a_reference_and_a_default_valued_foreign_key_is_no_error(tmp_path):
    """A resolved config (config.json) holds every key at its default: that is no foreign key."""
    cfg = load_config(write(tmp_path, BASE.replace("planned = 1.00,", "planned = 1.00, planned_time_matched = 0.8,")))
    assert cfg.reference["batting_average"]["planned_time_matched"] == 0.8
    again = sfcore.runs.config.from_dict(cfg.raw)
    assert again.digest() == cfg.digest()


def test_errors_while_the_arm_is_built_name_the_config_key(tmp_path):
    from sfcore.runs.scenario import build_arm

    so100 = (BASE.replace('example = "sr402dd"', 'example = "so100"\ntip = "gripper"\nlocked = { gripper = 9.0 }')
             .replace('axes = "xy"', 'axes = "xyz"').replace("start = [0.22, 0.0]", "start = [0.2, 0.0, 0.1]")
             .replace("target = [0.30, 0.20]", "target = [0.2, 0.1, 0.1]").replace("end = [0.31, 0.225]",
                                                                                  "end = [0.2, 0.1, 0.2]"))
    cases = [(BASE.replace('example = "sr402dd"', 'example = "sr402dd"\ntip = "nosuch"'), sfcore.exceptions.UnknownFrameError,
              r"robot.tip = nosuch \(robot.example = sr402dd\)"),
             (so100, sfcore.InvalidInputError,
              r"robot.locked \(robot.example = so100\).*gripper.* at 9 is outside its URDF range")]
    for text, error, match in cases:
        path = write(tmp_path, text)
        with pytest.raises(error, match=match) as info:
            build_arm(load_config(path))
        assert str(path) in str(info.value)
