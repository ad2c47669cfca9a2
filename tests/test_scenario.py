"""A config made concrete (sfcore.runs.scenario): the task solved once, motions planned by name
and kept, baselines, the checks before any work."""

import dataclasses

import numpy as np
import pytest

import sfcore
from sfcore.runs import Scenario, load_config


def test_the_task_is_the_configs(section_v):
    cfg = section_v.config
    np.testing.assert_array_equal(section_v.start, cfg.task.start)
    np.testing.assert_array_equal(section_v.target, cfg.task.target)
    np.testing.assert_allclose(section_v.arm.position(section_v.q0), cfg.task.start, atol=1e-10)
    assert section_v.q0[1] < 0  # DESIGN.md: the theta2 < 0 branch
    assert section_v.hit_radius == pytest.approx(0.008)


def test_motions_are_planned_once_by_name(section_v):
    plan = section_v.plan("planned")
    assert section_v.plan("planned") is plan and plan.status == "ok"
    with pytest.raises(sfcore.runs.ConfigError, match="the motions are"):
        section_v.plan("nope")


def test_baselines_are_the_fair_comparisons(section_v):
    plan = section_v.plan("planned")
    no_ks = section_v.baseline("planned", "k_s_zero")
    assert no_ks.params["gains"]["before"]["k_s"] == 0.0 and plan.params["gains"]["before"]["k_s"] == 35.0
    variant = dataclasses.replace(section_v.config.motion("planned"), k_s=0.0)
    np.testing.assert_array_equal(section_v.plan_motion(variant).q, no_ks.q)
    line = section_v.baseline("planned", "time_matched")
    closest = np.argmin(np.linalg.norm(line.p - section_v.target, axis=1))
    assert abs(line.t[closest] - plan.hit_time) <= line.dt
    names = [name for name, _, _ in section_v.motions()]
    assert names == ["planned", "planned_k_s_zero", "planned_time_matched", "aligned", "aligned_time_matched",
                     "straight_line"]


def test_an_unreachable_target_is_refused_before_any_work():
    cfg = load_config("paper_error_direction").with_overrides({"task.target": [0.5, 0.0]})
    with pytest.raises(sfcore.UnreachableError, match="task.target"):
        Scenario(cfg)
    Scenario(cfg, check=False)  # loading alone does not check the target


def test_a_scenario_pickles_by_its_config(section_iii_b):
    import pickle

    again = pickle.loads(pickle.dumps(section_iii_b))
    np.testing.assert_array_equal(again.q0, section_iii_b.q0)
    np.testing.assert_array_equal(again.plan("straight_line").q, section_iii_b.plan("straight_line").q)


def test_a_start_beyond_the_joint_limits_is_refused_before_any_work():
    """The SR-402DD reaches its base only folded, theta2 = -pi, just past its limit: the plan
    would stop at its first sample, so validate refuses it and names the key."""
    cfg = load_config("paper_error_direction").with_overrides({"task.start": [0.0, 0.0]})
    with pytest.raises(sfcore.runs.ConfigError, match="task.start.*outside their limits"):
        Scenario(cfg)


def test_a_path_figure_of_a_motion_the_run_lacks_is_refused_before_work():
    cfg = load_config("paper_hitting").with_overrides({"outputs.path_figure": ["planned", "no_such_motion"]})
    with pytest.raises(sfcore.runs.ConfigError, match="no_such_motion.*planned_time_matched"):
        Scenario(cfg)
