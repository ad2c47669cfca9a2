"""The planner registry (sfcore.runs.planners): every kind a config names is planned through it,
and a planner added by one `register` line plans from a config, `sfcore run` included."""

import json

import numpy as np
import pytest

import sfcore
from sfcore.control import holding_trajectory
from sfcore.runs import load_config
from sfcore.runs.cli import main
from sfcore.runs.planners import PLANNERS, Planner, Task, register, unregister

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
duration = 0.2

[noise]
variance = 25.0

[simulation]
trials = 50
"""


def plan_hold(task: Task, motion) -> sfcore.Trajectory:
    """A toy planner: the arm held at its start for the motion's ``duration``."""
    return holding_trajectory(task.arm, task.q0, motion.duration, task.dt)


@pytest.fixture
def hold():
    planner = register(Planner("hold", plan_hold, keys=frozenset({"duration"}), hits=False, doc="stay put"))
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
    assert cfg.motion("still").kind == "hold"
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
    path.write_text(TOY.replace("duration = 0.2", "duration = 0.2\nk_s = 3.0"))
    with pytest.raises(sfcore.runs.ConfigValueError, match=r"motions.still.k_s does not apply to kind = 'hold'; its keys "
                                                       r"are \['duration'\]"):
        load_config(path)


def test_once_unregistered_the_kind_is_refused(tmp_path):
    register(Planner("hold", plan_hold, keys=frozenset({"duration"}), hits=False))
    unregister("hold")
    path = tmp_path / "toy.toml"
    path.write_text(TOY)
    with pytest.raises(sfcore.runs.ConfigValueError, match="kind must be one of"):
        load_config(path)
