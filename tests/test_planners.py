"""The planner registry (sfcore.runs.planners): every kind a config names is planned through it,
and a planner added by one `register` line plans from a config, `sfcore run` included."""

import json
from dataclasses import dataclass

import numpy as np
import pytest

import sfcore
from sfcore.control import holding_trajectory
from sfcore.runs import load_config
from sfcore.runs.cli import main
from sfcore.runs.planners import PLANNERS, Motion, Planner, Task, register, unregister
from sfcore.runs.schema import key, must_be_positive

TOY = """
name = "toy"

[robot]
example = "sr402dd"
axes = "xy"

[task]
start = [0.22, 0.0]
target = [0.30, 0.20]

[motions.still]
kind = "hold"
seconds = 0.2

[noise]
variance = 25.0

[simulation]
trials = 50
"""


@dataclass(frozen=True, kw_only=True)
class HoldMotion(Motion):
    """A toy kind with a key no other kind has."""

    seconds: float = key("float", 0.3, must_be_positive, "how long to hold [s]")


def plan_hold(task: Task, motion: HoldMotion) -> sfcore.Trajectory:
    """A toy planner: the arm held at its start for the motion's ``seconds``."""
    return holding_trajectory(task.arm, task.q0, motion.seconds, task.dt)


@pytest.fixture
def hold():
    planner = register(Planner("hold", plan_hold, HoldMotion, hits=False, doc="stay put"))
    yield planner
    unregister("hold")


def test_the_built_in_kinds_are_registered():
    assert list(PLANNERS)[:5] == ["potential_field", "straight_line", "aligned", "optimised", "windup"]
    assert PLANNERS["potential_field"].k_s_zero and not PLANNERS["straight_line"].hits
    assert all(PLANNERS[k].uses_hit_time for k in ("aligned", "optimised", "windup"))


def test_a_planner_added_by_one_register_line_plans_from_a_config_and_sfcore_run(tmp_path, hold, capsys):
    path = tmp_path / "toy.toml"
    path.write_text(TOY)
    cfg = load_config(path)
    assert cfg.motion("still", HoldMotion).seconds == 0.2  # its own key, declared in its own class
    assert cfg.raw["motions"]["still"]["seconds"] == 0.2
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "still" in printed
    results = json.loads((out / "results.json").read_text())
    still = results["motions"]["still"]
    assert still["kind"] == "hold" and still["status"] == "ok"  # the toy planner's trajectory
    assert still["trials"] == 50 and list(results["motions"]) == ["still"]  # no baselines: it does not hit
    arrays = np.load(out / "arrays.npz")
    assert np.allclose(arrays["still.q"], arrays["still.q"][0])  # it held still


def test_the_config_refuses_a_kind_nobody_registered_and_another_kinds_keys(tmp_path, hold):
    path = tmp_path / "toy.toml"
    path.write_text(TOY.replace('kind = "hold"', 'kind = "nosuch"'))
    with pytest.raises(sfcore.runs.ConfigValueError, match=r"motions.still.kind must be one of \[.*'hold'"):
        load_config(path)
    path.write_text(TOY.replace("seconds = 0.2", "seconds = 0.2\nk_s = 3.0"))
    with pytest.raises(sfcore.runs.ConfigValueError, match=r"motions.still.k_s does not apply to kind = 'hold'; its keys "
                                                       r"are \['seconds'\]"):
        load_config(path)


def test_once_unregistered_the_kind_and_its_keys_are_refused(tmp_path):
    register(Planner("hold", plan_hold, HoldMotion, hits=False))
    unregister("hold")
    path = tmp_path / "toy.toml"
    path.write_text(TOY)
    with pytest.raises(sfcore.runs.UnknownConfigKeyError, match="seconds is not a known key"):
        load_config(path)
    path.write_text(TOY.replace("seconds = 0.2", ""))
    with pytest.raises(sfcore.runs.ConfigValueError, match="kind must be one of"):
        load_config(path)


def test_a_planner_declares_its_keys_in_a_motion_class_with_one_default_per_key():
    with pytest.raises(TypeError, match="subclass of sfcore.runs.planners.Motion"):
        register(Planner("bad", plan_hold, dict, hits=False))  # type: ignore[arg-type]

    @dataclass(frozen=True, kw_only=True)
    class Clash(Motion):
        duration: float = key("float", 9.0, must_be_positive, "the line's key with another default")

    with pytest.raises(ValueError, match="'duration' defaults to 9.0, but 'straight_line' gives it 0.4"):
        register(Planner("clash", plan_hold, Clash, hits=False))
    assert "bad" not in PLANNERS and "clash" not in PLANNERS
    assert PLANNERS["windup"].keys == {"baselines", "hit_time", "planner_trials", "speed", "distance", "hit_window"}


def test_the_resolved_form_of_the_shipped_configs_keeps_its_digests():
    """The per-kind options changed the Python objects, not the resolved config: a result folder
    written before is still the same config (digests of 2026-12-16, before the change)."""
    assert load_config("paper_hitting").digest() == "f067c3bef88118b8e7a3d68fcad638440fb108fd0b47c59c6796a6d3407038db"
    assert load_config("paper_error_direction").digest() == (
        "8be393c020d51a8ec00207b51d3c24b79e884d03a1401ca401265e9f6800db75")
    assert load_config("ur5_hitting").digest() == "0338e6b28df9d78cb9394506f19ef4f813a7c4f5bc367032c259ea7ad802f6fa"


def test_the_best_motion_starts_from_the_line_the_run_planned_and_searches_it_once(monkeypatch):
    """A run with the best-timed line and the best motion over the same window plans the line's
    hit-time search once: the best motion starts from the very line the run shows beside it."""
    import sfcore.runs.planners as planners
    from sfcore.runs.scenario import Scenario
    from sfcore.runs.which_motion import which_motion_config

    calls = []
    plan = planners.plan_best_timed_line
    monkeypatch.setattr(planners, "plan_best_timed_line", lambda *a, **k: calls.append(1) or plan(*a, **k))
    scenario = Scenario(which_motion_config("sr402dd", "xy", 100))
    line = scenario.plan("best_line")
    motion = scenario.plan("best_motion")
    assert len(calls) == 1
    assert motion.params["line_hit_time"] == pytest.approx(line.params["hit_time"], abs=1e-12)
