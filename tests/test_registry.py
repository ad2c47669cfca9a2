"""One registry pattern for the three families (sfcore.runs.registry): a toy controller, a toy
noise model and a toy planner (``k_s_zero``, ``lends_hit_time``), each one file under
tests/toy_kinds/ with one `register` line, run from a TOML config by ``sfcore run`` in a fresh
process (the config's ``plugins`` imports them)."""

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sfcore.runs.controllers import CONTROLLERS, ControllerOptions
from sfcore.runs.noises import NOISES
from sfcore.runs.planners import PLANNERS, Motion, Planner
from sfcore.runs.registry import Kind, Registry, register
from sfcore.runs.schema import key

TOYS = Path(__file__).parent / "toy_kinds"
CONFIG = """
name = "toys"
plugins = ["toy_controller.py", "toy_noise.py", "toy_planner.py"]

[robot]
example = "sr402dd"
axes = "xy"

[task]
start = [0.22, 0.0]
target = [0.30, 0.20]

[motions.nudged]
kind = "nudge"
k_s = 70.0

[motions.aligned]
kind = "aligned"

[noise]
kind = "uniform"
half_width = 3.0

[controller]
kind = "joint_damping"
joint_damping = 2.0

[simulation]
trials = 20
"""


@pytest.fixture
def toy_config(tmp_path):
    for file in TOYS.glob("*.py"):
        (tmp_path / file.name).write_text(file.read_text())
    path = tmp_path / "toys.toml"
    path.write_text(CONFIG)
    yield path
    for registry, kind in ((PLANNERS, "nudge"), (CONTROLLERS, "joint_damping"), (NOISES, "uniform")):
        registry.unregister(kind)


def test_three_toy_kinds_each_one_file_run_from_a_config_by_sfcore_run(toy_config, tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "sfcore", "run", str(toy_config), "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    results = json.loads((out / "results.json").read_text())
    motions = results["motions"]
    # the toy planner's k_s = 0 baseline (k_s_zero) and the aligned hit at its hit time (lends_hit_time)
    assert list(motions) == ["nudged", "nudged_k_s_zero", "nudged_time_matched", "aligned", "aligned_time_matched"]
    assert motions["nudged"]["hit_time_s"] == pytest.approx(0.32, abs=1.5e-3)
    assert motions["nudged_k_s_zero"]["hit_time_s"] == pytest.approx(0.25, abs=1.5e-3)
    assert motions["aligned"]["hit_time_s"] == pytest.approx(0.32, abs=1.5e-3)  # not the default 0.3 s
    assert all(m["status"] == "ok" and m["trials"] == 20 for m in motions.values())
    assert results["controller"]["kind"] == "joint_damping" and results["controller"]["damping"] == 2.0
    assert results["noise"]["kind"] == "uniform" and results["noise"]["half_width"] == 3.0
    np.testing.assert_allclose(results["noise"]["variance_N2m2"], [3.0, 3.0])  # h^2 / 3, predicted with
    assert motions["nudged"]["predicted_batting_average"] is not None
    assert "uniform" in done.stdout and "joint_damping" in done.stdout


def test_the_toy_kinds_work_in_process_too_and_a_rerun_registers_nothing_twice(toy_config):
    from sfcore.runs import Scenario, load_config

    cfg = load_config(toy_config)
    assert load_config(toy_config).digest() == cfg.digest()  # imported once
    scenario = Scenario(cfg)
    assert type(scenario.noise).__name__ == "UniformNoise" and scenario.controller.kind == "joint_damping"
    rollouts = scenario.monte_carlo("nudged", trials=4)
    again = scenario.monte_carlo("nudged", trials=4)
    np.testing.assert_array_equal(rollouts.p, again.p)  # trial k's noise from (seed, k)


def test_a_kind_that_contradicts_its_options_or_another_family_is_refused():
    @dataclass(frozen=True, kw_only=True)
    class NoGain(Motion):
        pass

    with pytest.raises(TypeError, match="k_s_zero=True .* no k_s key"):
        register(Planner("no_gain", lambda task, motion: None, NoGain, k_s_zero=True))
    with pytest.raises(TypeError, match="options must be a subclass of sfcore.runs.controllers.ControllerOptions"):
        CONTROLLERS.register(CONTROLLERS["pd"].__class__("bad", lambda o, a, q: None, NoGain))
    with pytest.raises(TypeError, match="register takes"):
        register(object())
    assert "no_gain" not in PLANNERS and "bad" not in CONTROLLERS


def test_a_registry_is_a_dict_of_entries_with_the_union_of_their_keys():
    @dataclass(frozen=True)
    class Toy(Kind):
        base = ControllerOptions
        kind: str
        options: type
        doc: str = ""

    @dataclass(frozen=True, kw_only=True)
    class Wide(ControllerOptions):
        width: float = key("float", 1.0, doc="[m]")

    registry: Registry[Toy] = Registry("toy", Toy)
    registry.register(Toy("a", ControllerOptions))
    registry.register(Toy("b", Wide))
    assert list(registry) == ["a", "b"] and registry["b"].keys == {"delay", "saturate", "allow_unstable", "width"}
    assert set(registry.schema()) == {"kind", "delay", "saturate", "allow_unstable", "width"}
    assert registry.kind_check("c") == "must be one of ['a', 'b']"
