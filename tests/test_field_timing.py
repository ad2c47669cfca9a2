"""The potential field retimed (sfcore.planning.field_timing): the gains' scaling retimes the
field's motion, the same path at another pace (exactly as the control period shrinks), and the
field at its own best hit time in a run."""

import numpy as np
import pytest
from conftest import PAPER

import sfcore
from sfcore import PlanningError
from sfcore.planning import TABLE_I
from sfcore.planning.field_timing import plan_potential_field_at, retimed_gains
from sfcore.runs.config import from_dict
from sfcore.runs.scenario import Scenario
from sfcore.runs.which_motion import which_motion_table


def test_the_gains_scale_as_the_dynamics_do():
    gains = retimed_gains(TABLE_I, 4.0)
    assert (gains.before.k_s, gains.before.k_h, gains.before.k_d) == (140.0, 300.0, 60.0)
    assert (gains.after.k_s, gains.after.k_h, gains.after.k_d) == (0.0, 0.0, 80.0)
    with pytest.raises(sfcore.InvalidInputError, match="scale"):
        retimed_gains(TABLE_I, 0.0)


@pytest.mark.parametrize("factor", [0.6, 1.5])
def test_a_retimed_field_runs_the_same_path_at_the_pace_asked(sr402dd, factor):
    """The SR-402DD's Table I plan retimed by ``factor``: its hit within 1 % of the time asked, its
    end point on the reference's path along the way (to a sample's travel, about 1 mm)."""
    reference = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0)
    t_ref = reference.hit_time
    retimed = plan_potential_field_at(sr402dd, PAPER.ph, factor * t_ref, t_ref, start=PAPER.p0)
    assert retimed.status == "ok"
    assert retimed.hit_time == pytest.approx(factor * t_ref, rel=0.01)
    assert retimed.params["gain_scale"] == pytest.approx(factor**-2)
    hit_ref, hit_new = round(t_ref / reference.dt), round(retimed.hit_time / retimed.dt)
    for share in (0.25, 0.5, 0.75, 1.0):  # the same end point at the same share of the approach
        a, b = reference.p[round(share * hit_ref)], retimed.p[round(share * hit_new)]
        assert np.linalg.norm(a - b) < 2e-3
    gap = min(np.linalg.norm(reference.p[:hit_ref + 1] - point, axis=1).min() for point in retimed.p[:hit_new + 1])
    assert gap < 1e-3  # off the reference's path nowhere by more than a millimetre


def test_the_retiming_is_exact_as_the_control_period_shrinks(sr402dd):
    """The scaling is exact for the continuous dynamics: the retimed end point at ``1.7 t`` departs
    from the reference's at ``t`` by less and less as the control period shrinks."""

    def at(motion, t):  # the end point at time t, linear between samples
        return np.array([np.interp(t, motion.t, motion.p[:, i]) for i in range(motion.p.shape[1])])

    departures = []
    for dt in (2e-3, 5e-4):
        reference = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, dt=dt)
        retimed = plan_potential_field_at(sr402dd, PAPER.ph, 1.7 * reference.hit_time, reference.hit_time,
                                          start=PAPER.p0, dt=dt)
        times = np.linspace(0.05, 0.95, 10) * reference.hit_time
        departures.append(max(np.linalg.norm(at(retimed, 1.7 * t) - at(reference, t)) for t in times))
    assert departures[1] < 0.5 * departures[0]


def test_a_retimed_field_that_cannot_finish_is_refused(sr402dd):
    reference = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0)
    with pytest.raises(PlanningError, match="time limit"):
        plan_potential_field_at(sr402dd, PAPER.ph, 0.5, reference.hit_time, start=PAPER.p0, longest=0.4)
    with pytest.raises(PlanningError, match="status"):  # too short to stop after the hit
        plan_potential_field_at(sr402dd, PAPER.ph, 0.5, reference.hit_time, start=PAPER.p0, longest=0.55)


def _field_config(window, time_limit=2.0):
    """The SR-402DD's which-motion task (the paper's, at the actuator noise) with one field motion."""
    table = which_motion_table("sr402dd", "xy", 100)
    table["motions"] = {"field": {"kind": "potential_field", "hit_window": window, "time_limit": time_limit,
                                  "baselines": []}}
    return from_dict(table)


def test_the_field_at_its_own_best_time_is_the_least_predicted_spread_of_its_retimings():
    plan = Scenario(_field_config([0.15, 0.8])).plan("field")
    search = plan.params["hit_time_search"]
    spreads = {float(t): c["normal_spread_m"] for t, c in search["candidates"].items() if c["normal_spread_m"]}
    assert len(spreads) >= 10
    assert search["hit_time"] == min(spreads, key=spreads.get)
    assert plan.status == "ok" and 0.15 <= plan.hit_time <= 0.8
    assert plan.params["requested_hit_time"] == pytest.approx(search["hit_time"])


def test_a_field_that_never_hits_has_no_time_to_retime_from():
    with pytest.raises(PlanningError, match="does not reach the ball within time_limit = 0.05 s"):
        Scenario(_field_config([0.15, 0.8], time_limit=0.05)).plan("field")


def test_a_field_whose_retimings_never_settle_is_refused_with_the_reason():
    """Table I's field on the SR-402DD with a 0.2 s time limit hits but does not stop: no retiming
    (its time limit scaled alike) does either."""
    with pytest.raises(PlanningError, match="hits and stops within its time limit.*'not_stopped'"):
        Scenario(_field_config([0.15, 0.8], time_limit=0.2)).plan("field")


def test_a_switch_radius_of_its_own_brings_the_fields_pass_to_the_ball_centre():
    """The paper's field counts its hit on entering the ball and then brakes, so its motion passes
    the centre up to the ball's radius off: under computed torque, where the noise spreads the pass
    by tenths of a millimetre, that offset was the field's whole r95 (session 27). With a switch
    radius of its own the field keeps its attraction until it is that close."""
    table = which_motion_table("sr402dd", "xy", 100)
    table["motions"] = {"paper": {"kind": "potential_field", "baselines": []},
                        "own": {"kind": "potential_field", "switch_radius": 2e-4, "baselines": []}}
    scenario = Scenario(from_dict(table))
    paper, own = scenario.plan("paper"), scenario.plan("own")
    passes = {name: float(np.min(np.linalg.norm(plan.p - scenario.target, axis=1)))
              for name, plan in (("paper", paper), ("own", own))}
    assert paper.status == own.status == "ok"
    assert passes["own"] < 2e-4 < 1e-3 < passes["paper"] < scenario.hit_radius
