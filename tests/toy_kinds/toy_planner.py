"""A toy planner kind with a singular-direction gain to switch off (``k_s_zero``) and a hit time
that other kinds take (``lends_hit_time``): the line through the ball, passing it at
``0.25 s + k_s ms`` (0.29 s by default). One file, one `register` line.
"""

from dataclasses import dataclass

from sfcore.planning import retimed_line_in_reach
from sfcore.runs.planners import HitMotion, Planner
from sfcore.runs.registry import register
from sfcore.runs.schema import key, must_be_non_negative


@dataclass(frozen=True, kw_only=True)
class NudgeMotion(HitMotion):
    k_s: float = key("float", 35.0, must_be_non_negative, "the hit comes k_s ms after 0.25 s")


def plan_nudge(task, motion):
    hit_time = 0.25 + 1e-3 * motion.k_s
    line = retimed_line_in_reach(task.arm, task.start, task.target, hit_time, dt=task.dt, q_init=task.q0)
    return line.replace(hit_time=hit_time, source="nudge")


register(Planner("nudge", plan_nudge, NudgeMotion, k_s_zero=True, lends_hit_time=True, doc="a toy hit"))
