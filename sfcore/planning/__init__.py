"""Planners: each turns a task into a `sfcore.Trajectory`."""

from .aligned import plan_aligned_hit
from .optimised import plan_optimised_hit, plan_optimised_windup
from .potential_field import TABLE_I, Gains, PlannerGains, plan_hitting, require_ok, virtual_force
from .straight_line import minimum_jerk, retimed_line, retimed_line_in_reach, straight_line
from .windup import plan_windup_hit

__all__ = ["TABLE_I", "Gains", "PlannerGains", "minimum_jerk", "plan_aligned_hit", "plan_hitting", "plan_optimised_hit",
           "plan_optimised_windup", "plan_windup_hit", "require_ok", "retimed_line", "retimed_line_in_reach",
           "straight_line", "virtual_force"]
