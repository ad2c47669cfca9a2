"""The best-timed line (sfcore.planning.best_timed, issue 35): the straight line through the ball
at the hit time in a window with the least predicted error across the path, within the limits."""

import numpy as np
import pytest

import sfcore
from sfcore.limits import speed_over_limit
from sfcore.planning import plan_best_timed_line
from sfcore.prediction import normal_spread, propagate_covariance


def test_the_chosen_hit_time_is_the_least_predicted_spread_within_the_limits(sr402dd):
    """Cross-check: replan the line at every candidate time and confirm none within the limits
    beats the chosen one's predicted normal spread."""
    start, target = np.array([0.22, 0.0]), np.array([0.30, 0.20])
    line = plan_best_timed_line(sr402dd, start, target, (0.1, 0.6), noise_variance=25.0, candidates=11,
                                q_init=sfcore.Arm.sr402dd().q_home)
    chosen = line.params["hit_time"]
    assert 0.1 <= chosen <= 0.6 and line.status == "ok" and line.source == "best_timed_line"
    within = {t: c["normal_spread_m"] for t, c in line.params["candidates"].items() if c["normal_spread_m"] is not None}
    assert min(within.values()) == pytest.approx(within[f"{chosen:.4f}"], abs=1e-15)
    again = propagate_covariance(sr402dd, line, 25.0)
    assert normal_spread(line, again, target) == pytest.approx(within[f"{chosen:.4f}"], rel=1e-9)
    assert speed_over_limit(sr402dd, line) <= 1.0



def test_the_hit_time_search_is_the_same_on_any_number_of_processes(ur5):
    """The candidates are planned on forked workers (`mapped_in_parallel`): the same motion and
    the same record, to the bit, as in one process, on an arm whose line needs inverse kinematics
    and a closed loop's prediction (computed torque)."""
    from sfcore.control import ComputedTorque
    from sfcore.planning.best_timed import best_hit_time
    from sfcore.planning.straight_line import retimed_line_in_reach

    start = ur5.position(ur5.q_home)
    target = start + np.array([0.10, 0.15, -0.05])

    def plan_at(t):
        return retimed_line_in_reach(ur5, start, target, t, q_init=ur5.q_home)

    runs = [best_hit_time(ur5, plan_at, target, (0.1, 0.6), noise_variance=4.0, candidates=7, workers=workers,
                          controller=ComputedTorque(frequency_hz=5.0)) for workers in (1, 2)]
    (one, one_record), (two, two_record) = runs
    assert one_record == two_record and len(one_record["candidates"]) >= 7
    assert np.array_equal(one.q, two.q) and np.array_equal(one.tau, two.tau)

def test_under_constant_noise_the_fastest_line_within_the_limits_wins(ur5):
    """Constant noise does not grow with the command: the error across the path shrinks the less
    time it has to grow, so the best line is the fastest the velocity and effort limits allow."""
    start = ur5.position(ur5.q_home)
    line = plan_best_timed_line(ur5, start, start + np.array([0.1, 0.1, 0.05]), (0.1, 1.0), noise_variance=4.0,
                                q_init=ur5.q_home)
    over = max(line.params["peak_torque_over_limit"], line.params["peak_speed_over_limit"])
    assert 0.9 < over <= 1.0  # at the limit, not beyond it
    faster = [float(t) for t, c in line.params["candidates"].items() if float(t) < line.params["hit_time"]]
    assert all(line.params["candidates"][f"{t:.4f}"]["over_limit"] > 1.0 for t in faster)


@pytest.mark.parametrize("window", [(0.5, 0.5), (0.6, 0.2), (-0.1, 0.3), (0.0, 0.3), (0.1, float("inf"))])
def test_an_empty_or_negative_window_is_refused_before_any_work(sr402dd, window):
    with pytest.raises(sfcore.InvalidInputError, match="hit window"):
        plan_best_timed_line(sr402dd, [0.22, 0.0], [0.30, 0.20], window, noise_variance=25.0)


def test_a_config_window_is_checked_when_the_config_loads():
    from sfcore.runs.config import from_dict
    from sfcore.runs.errors import ConfigError

    raw = {"name": "w", "robot": {"example": "sr402dd"}, "task": {"start": [0.22, 0.0], "target": [0.3, 0.2]},
           "motions": {"best": {"kind": "best_timed_line", "hit_window": [0.4, 0.2]}}, "noise": {"variance": 25.0}}
    with pytest.raises(ConfigError, match="hit_window"):
        from_dict(raw)


@pytest.mark.parametrize("controller", [None, "computed_torque"])
def test_the_line_is_retraced_exactly_without_noise(sr402dd, controller):
    """The best-timed line is sampled with the rates the simulator's Euler step turns back into
    its postures, so a noise-free playback passes the ball exactly, open loop and under
    computed torque (the quintic's own rates left an offset of O(dt): a fair line beside the
    best motion, which is sampled so too)."""
    from sfcore import monte_carlo
    from sfcore.control import ComputedTorque, FeedForward

    start, target = np.array([0.22, 0.0]), np.array([0.30, 0.20])
    ctrl = ComputedTorque(frequency_hz=5.0) if controller else FeedForward()
    line = plan_best_timed_line(sr402dd, start, target, (0.1, 0.6), noise_variance=25.0, candidates=6,
                                controller=ctrl if controller else None)
    played = monte_carlo(sr402dd, line, trials=1, noise_variance=0.0, controller=ctrl)
    assert played.miss_distance(target)[0] < 1e-9


def test_the_windup_searches_its_own_best_hit_time_in_a_window():
    """Every planner at its own best time (issue 35): with ``hit_window`` the wind-up swing is
    planned at the time in the window with the least predicted error across the path within the
    limits, as the aligned hit is; its search is in its params."""
    from sfcore.runs import Scenario
    from sfcore.runs.config import from_dict
    from sfcore.runs.errors import ConfigError

    raw = {"name": "w", "robot": {"example": "sr402dd", "axes": "xy"},
           "task": {"start": [0.22, 0.0], "target": [0.3, 0.2]}, "motions": {"swing": {"kind": "windup", "hit_window": [0.05, 0.45], "baselines": []}},
           "noise": {"variance": 25.0}, "simulation": {"trials": 10}}
    swing = Scenario(from_dict(raw)).plan("swing")
    record = swing.params["hit_time_search"]
    assert swing.source == "windup" and swing.status == "ok" and 0.05 < swing.hit_time <= 0.45
    within = {float(t): c["normal_spread_m"] for t, c in record["candidates"].items()
              if c["normal_spread_m"] is not None and c["over_limit"] <= 1.0}
    assert len(within) > 3 and min(within.values()) == pytest.approx(within[round(record["hit_time"], 4)], abs=1e-15)
    # under constant noise the fastest swing within the limits wins: a faster one was over them
    assert any(c["over_limit"] > 1.0 for t, c in record["candidates"].items() if float(t) < swing.hit_time)
    with pytest.raises(ConfigError, match="hit_window"):
        from_dict({**raw, "motions": {"swing": {"kind": "windup", "hit_window": [0.4, 0.2]}}})



def test_the_optimised_hit_searches_its_own_best_hit_time_in_a_window():
    """The optimised hit (its arrival direction and speed chosen by its trials) at its own best
    time too: each hit time's hit planned, then ranked by the predicted error across the path
    within the limits, as the aligned hit and the wind-up swing are."""
    from sfcore.runs import Scenario
    from sfcore.runs.config import from_dict

    raw = {"name": "o", "robot": {"example": "sr402dd", "axes": "xy"},
           "task": {"start": [0.22, 0.0], "target": [0.3, 0.2]},
           "motions": {"hit": {"kind": "optimised", "hit_window": [0.1, 0.5], "evaluations": 8, "planner_trials": 20,
                               "baselines": []}},
           "noise": {"variance": 25.0}, "simulation": {"trials": 10}}
    hit = Scenario(from_dict(raw)).plan("hit")
    record = hit.params["hit_time_search"]
    assert hit.source == "optimised" and 0.1 <= hit.hit_time <= 0.5
    within = {float(t): c["normal_spread_m"] for t, c in record["candidates"].items()
              if c["normal_spread_m"] is not None and c["over_limit"] <= 1.0}
    assert len(within) > 3 and min(within.values()) == pytest.approx(within[round(record["hit_time"], 4)], abs=1e-15)
    assert len({round(c["normal_spread_m"], 12) for c in record["candidates"].values()
                if c["normal_spread_m"] is not None}) > 3  # the times differ: a search, not one plan

def test_a_line_past_a_joint_limit_at_every_hit_time_is_flagged_not_ok():
    """A straight line's joint path is the same at every hit time: with a joint limit moved inside
    it, no hit time keeps the joints within their limits, and the line says so (session 21: the
    Kinova's and TALOS's best-timed lines went 0.11 and 0.69 rad past theirs, reported ok)."""
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    start, target = np.array([0.22, 0.0]), np.array([0.30, 0.20])
    line = plan_best_timed_line(arm, start, target, (0.1, 0.6), noise_variance=25.0, candidates=5, q_init=arm.q_home)
    assert line.status == "ok" and line.params["joint_over_limit"] == 0.0
    q = line.q[:, 0]
    upper = arm.model.upperPositionLimit.copy()
    upper[0] = q[0] + 0.5 * (q.max() - q[0]) if q.max() - q[0] > abs(q.min() - q[0]) else upper[0]
    lower = arm.model.lowerPositionLimit.copy()
    lower[0] = q[0] - 0.5 * (q[0] - q.min()) if upper[0] == arm.model.upperPositionLimit[0] else lower[0]
    arm.model.upperPositionLimit, arm.model.lowerPositionLimit = upper, lower
    flagged = plan_best_timed_line(arm, start, target, (0.1, 0.6), noise_variance=25.0, candidates=5,
                                   q_init=arm.q_home)
    assert flagged.status == "over_limits" and flagged.params["over_limits"]
    assert flagged.params["joint_over_limit"] == pytest.approx(0.5 * abs(q - q[0]).max(), rel=1e-6)
    assert all(c["past_joint_limits"] for c in flagged.params["candidates"].values())
