"""A config held against its arm before any work (sfcore.runs.validation): the checks a run and
`sfcore validate` share, which plan nothing; a planner's own failure comes later, still before
any Monte Carlo, naming the motion's key."""

import dataclasses

import numpy as np
import pytest

import sfcore
from sfcore.runs import planners
from sfcore.runs.config import load_config
from sfcore.runs.run import prepare, run_experiment
from sfcore.runs.scenario import Scenario
from sfcore.runs.validation import (
    build_arm,
    check_memory,
    memory_estimate,
    resolve_task,
    validate,
)


@pytest.fixture
def planners_that_fail(monkeypatch):
    """Every registered planner replaced by one that raises: whatever plans, fails."""
    def refuse(task, motion):
        raise sfcore.PlanningError(f"planned {motion.name}")

    for kind, planner in list(planners.PLANNERS.items()):
        monkeypatch.setitem(planners.PLANNERS, kind, dataclasses.replace(planner, plan=refuse))


def test_validation_plans_nothing(planners_that_fail):
    cfg = load_config("paper_hitting")
    arm = build_arm(cfg)
    setup = validate(cfg, arm)
    assert setup.q0.shape == (arm.n,) and setup.target.shape == (arm.m,)
    scenario, need = prepare(cfg)  # what `sfcore validate` runs
    assert need > 0 and scenario.motion_names() == cfg.motion_names
    with pytest.raises(sfcore.PlanningError, match="motions.planned: planned planned"):
        scenario.plan("planned")  # planning happens on request, with the motion's key


def test_a_planner_failure_comes_before_any_monte_carlo_and_names_the_key(monkeypatch):
    cfg = load_config("paper_error_direction").with_overrides({"simulation.trials": 10})
    sampled = []
    monkeypatch.setattr(Scenario, "monte_carlo", lambda self, *a, **k: sampled.append(a) or None)

    def singular(task, motion):
        raise sfcore.exceptions.SingularPostureError("the line crosses a singular posture")

    line = planners.PLANNERS["straight_line"]
    monkeypatch.setitem(planners.PLANNERS, "straight_line", dataclasses.replace(line, plan=singular))
    with pytest.raises(sfcore.exceptions.SingularPostureError, match=r"paper_error_direction.*motions\.straight_line: the line"):
        run_experiment(cfg)
    assert sampled == []


def test_a_scenario_built_from_a_validated_setup_does_no_work_again(monkeypatch):
    cfg = load_config("paper_error_direction")
    arm = build_arm(cfg)
    setup = validate(cfg, arm)
    monkeypatch.setattr("sfcore.runs.scenario.validate", lambda *a: pytest.fail("validated twice"))
    monkeypatch.setattr("sfcore.runs.scenario.build_arm", lambda *a: pytest.fail("loaded twice"))
    scenario = Scenario(cfg, arm=arm, setup=setup)
    assert scenario.arm is arm and scenario.q0 is setup.q0 and scenario.controller is setup.controller
    with pytest.raises(sfcore.InvalidInputError, match="arm="):
        Scenario(cfg, setup=setup)


def test_resolving_checks_less_than_validating():
    """A worker rebuilding a scenario resolves the task; only validation checks the target's reach."""
    cfg = load_config("paper_error_direction").with_overrides({"task.target": [0.5, 0.0]})
    arm = build_arm(cfg)
    np.testing.assert_array_equal(resolve_task(cfg, arm).target, [0.5, 0.0])
    with pytest.raises(sfcore.UnreachableError, match="task.target"):
        validate(cfg, arm)


def test_memory_is_estimated_and_too_many_trials_refused():
    cfg = load_config("paper_error_direction")
    assert memory_estimate(cfg, 2, 2) >= 8 * 500 * 401 * 2  # the end points of one motion
    huge = cfg.with_overrides({"simulation.trials": 10_000_000})
    with pytest.raises(sfcore.exceptions.ResourceError, match="fewer trials"):
        check_memory(huge.with_overrides({"motions.straight_line.duration": 400.0}), 2, 2)


def test_streamed_statistics_bound_the_estimate():
    cfg = load_config("paper_error_direction").with_overrides({"simulation.trials": 1_000_000})
    full = memory_estimate(cfg, 2, 2)
    streamed = memory_estimate(cfg.with_overrides({"simulation.keep": "statistics"}), 2, 2)
    assert full > 8 * 1_000_000 * 401 * 2 and streamed < full / 5


def test_a_ball_given_in_the_tip_frame_is_placed_in_front_of_the_tool():
    """Issue 32: a user needed Pinocchio's oMf to put the ball "in front of the tool". With
    task.target_in = "tip", task.target is 3 coordinates in the tip frame at the start posture."""
    import pinocchio as pin

    from sfcore.runs.config import from_dict

    raw = {"name": "tool", "robot": {"example": "ur5"}, "task": {"target": [0.0, 0.0, 0.1], "target_in": "tip"},
           "motions": {"line": {"kind": "straight_line", "end_offset": [0.0, 0.0, 0.05], "duration": 0.5}},
           "noise": {"variance": 1.0}}
    cfg = from_dict(raw)
    arm = sfcore.Arm.from_example("ur5")
    task = resolve_task(cfg, arm)
    pin.forwardKinematics(arm.model, arm.data, arm.pin_q(task.q0))
    tool = pin.updateFramePlacement(arm.model, arm.data, arm.tip_id)
    np.testing.assert_allclose(task.target, tool.translation + 0.1 * tool.rotation[:, 2], atol=1e-12)
    assert abs(np.linalg.norm(task.target - task.start) - 0.1) < 1e-9
    assert "target_in" not in load_config("ur5_hitting").raw["task"]  # absent by default: digests stay
    with pytest.raises(sfcore.runs.ConfigError, match=r"target_in = 'tip' takes task.target as the 3 coordinates"):
        resolve_task(from_dict({**raw, "task": {"target_offset": [0.0, 0.0, 0.1], "target_in": "tip"}}), arm)
    with pytest.raises(sfcore.runs.ConfigError, match="target_in"):
        from_dict({**raw, "task": {"target": [0.0, 0.0, 0.1], "target_in": "tool"}})


def test_the_actuator_noise_from_a_config_needs_no_variance_saturates_and_refuses_missing_limits():
    """Issue 35: kind = 'actuator' takes the floor from the URDF's effort limits (1 % by default)
    and c = 0.05, clips commands at the limits, and refuses an arm whose URDF has none."""
    from sfcore.runs.config import from_dict

    raw = {"name": "physical", "robot": {"example": "ur5"}, "task": {"target_offset": [0.1, 0.1, 0.05]},
           "motions": {"line": {"kind": "straight_line", "duration": 0.4}}, "noise": {"kind": "actuator"}}
    scenario = Scenario(from_dict(raw))
    np.testing.assert_allclose(scenario.noise_variance, (0.01 * scenario.arm.effort_limits) ** 2)
    assert scenario.torque_fraction.tolist() == [0.05] * scenario.arm.n
    assert scenario.controller is not None and scenario.controller.saturate
    with pytest.raises(sfcore.runs.ConfigError, match="drop noise.variance"):
        from_dict({**raw, "noise": {"kind": "actuator", "variance": 4.0}})
    with pytest.raises(sfcore.runs.ConfigError, match=r"noise.variance is required for kind = 'constant'"):
        from_dict({**raw, "noise": {}})
    limitless = {**raw, "robot": {"example": "double_pendulum"}, "task": {"target_offset": [0.05, 0.0, 0.0]}}
    with pytest.raises(sfcore.runs.ConfigError, match=r"effort limit.*none"):
        validate(from_dict(limitless), sfcore.Arm.from_example("double_pendulum"))


def test_the_motions_held_to_the_limits_refuse_an_arm_without_them_before_any_work(planners_that_fail):
    """Issue 35: best_motion and best_timed_line hold every joint to its effort and velocity
    limits; an arm that gives a joint none is refused before planning, and the config can give
    the limits itself (robot.effort_limits / velocity_limits, one per joint)."""
    from sfcore.runs.config import from_dict
    from sfcore.runs.validation import build_arm

    robot = {"example": "double_pendulum", "axes": "yz"}
    raw = {"name": "limits", "robot": robot, "task": {"target_offset": [-0.1, -0.15]},
           "motions": {"best": {"kind": "best_motion", "hit_window": [0.1, 1.0]}}, "noise": {"variance": 1.0}}
    cfg = from_dict(raw)
    with pytest.raises(sfcore.runs.ConfigError, match=r"motions \['best'\] hold every joint to its effort limit"):
        validate(cfg, build_arm(cfg))
    arm = sfcore.Arm.from_example("double_pendulum")
    given = from_dict({**raw, "robot": {**robot, "effort_limits": [5.0] * arm.n,
                                        "velocity_limits": [3.0] * arm.n}})
    limited = build_arm(given)
    np.testing.assert_allclose(limited.effort_limits, 5.0)
    np.testing.assert_allclose(np.asarray(limited.model.velocityLimit)[: arm.n], 3.0)
    validate(given, limited)  # now it passes, and plans nothing (planners_that_fail)
    with pytest.raises(sfcore.runs.ConfigError, match="robot.effort_limits must all be > 0"):
        from_dict({**raw, "robot": {**robot, "effort_limits": [0.0] * arm.n}})
    with pytest.raises(sfcore.runs.ConfigError, match=r"robot.velocity_limits has 1 entries"):
        build_arm(from_dict({**raw, "robot": {**robot, "velocity_limits": [3.0]}}))
    # the digest of a config without the keys is the one it had before they existed
    assert "effort_limits" not in from_dict(raw).raw["robot"]


def test_a_ball_no_motion_reaches_within_the_window_is_refused_before_any_work(planners_that_fail):
    """Issue 35: the end point moves at most sum_j v_j R_j within the velocity limits (R_j the
    reach of the chain beyond joint j), so a ball farther than that times the window's end is
    refused before planning, by the config (naming the key) and by the planner's own API."""
    from sfcore.limits import earliest_hit
    from sfcore.planning import plan_best_timed_line
    from sfcore.runs.config import from_dict
    from sfcore.runs.validation import build_arm

    raw = {"name": "w", "robot": {"example": "sr402dd", "axes": "xy"}, "task": {"start": [0.22, 0.0],
           "target": [0.3, 0.2]}, "noise": {"kind": "actuator"},
           "motions": {"b": {"kind": "best_motion", "hit_window": [0.005, 0.01]}}}
    cfg = from_dict(raw)
    arm = build_arm(cfg)
    earliest = earliest_hit(arm, [0.22, 0.0], [0.3, 0.2])
    assert 0.01 < earliest < 0.1  # the paper's task, 0.22 m, at the SR-402DD's limits
    with pytest.raises(sfcore.runs.ConfigError, match=r"motions.b.hit_window.*before 0.0\d+ s"):
        validate(cfg, arm)
    validate(from_dict({**raw, "motions": {"b": {"kind": "best_motion", "hit_window": [0.01, 0.5]}}}), arm)
    with pytest.raises(sfcore.UnreachableError, match="widen the window"):
        plan_best_timed_line(arm, [0.22, 0.0], [0.3, 0.2], (0.005, 0.01), noise_variance=1.0)
    # the bound is sound: the best-timed line the planner finds is slower than it
    line = plan_best_timed_line(arm, [0.22, 0.0], [0.3, 0.2], (0.01, 0.5), noise_variance=1.0, candidates=6)
    assert line.params["hit_time"] > earliest


def test_a_searched_hit_time_bounds_the_memory_estimate_by_its_window():
    from sfcore.runs.config import from_dict
    from sfcore.runs.validation import memory_estimate

    raw = {"name": "w", "robot": {"example": "sr402dd", "axes": "xy"}, "task": {"start": [0.22, 0.0],
           "target": [0.3, 0.2]}, "noise": {"variance": 1.0}, "simulation": {"trials": 1000}}
    short = from_dict({**raw, "motions": {"b": {"kind": "best_motion", "hit_window": [0.1, 0.4]}}})
    long = from_dict({**raw, "motions": {"b": {"kind": "best_motion", "hit_window": [0.1, 2.0]}}})
    # the end points alone: 1000 trials x 2.5 x the window's end / dt samples x m = 2 outputs x 8 bytes
    assert memory_estimate(long, 2, 2) - memory_estimate(short, 2, 2) >= 8 * 1000 * 2 * 2.5 * (2.0 - 0.4) / 1e-3
