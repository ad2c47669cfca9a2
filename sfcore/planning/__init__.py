"""Planners: each turns a task into a `sfcore.Trajectory`; each is named ``plan_<kind>`` after
the config kind that plans with it (`sfcore.runs.planners`).
"""

from .aligned import plan_aligned
from .best_motion import plan_best_motion
from .best_timed import plan_best_timed_line
from .optimised import plan_optimised, plan_optimised_windup
from .potential_field import TABLE_I, Gains, PlannerGains, plan_potential_field, require_ok, virtual_force
from .straight_line import minimum_jerk, plan_straight_line, retimed_line, retimed_line_in_reach
from .windup import plan_windup

__all__ = ["TABLE_I", "Gains", "PlannerGains", "minimum_jerk", "plan_aligned", "plan_best_motion",
           "plan_best_timed_line", "plan_optimised", "plan_optimised_windup", "plan_potential_field",
           "plan_straight_line", "plan_windup", "require_ok",
           "retimed_line", "retimed_line_in_reach", "virtual_force"]

#: 0.1.0's names of the planners, before they took their config kinds' names (``plan_<kind>``).
RENAMED = {"plan_hitting": "plan_potential_field", "plan_aligned_hit": "plan_aligned",
           "plan_optimised_hit": "plan_optimised", "plan_windup_hit": "plan_windup"}


def __getattr__(name: str) -> object:
    """0.1.0's planner names, with a DeprecationWarning that gives the new one."""
    if name in RENAMED:
        import warnings

        warnings.warn(f"sfcore.planning.{name} is now sfcore.planning.{RENAMED[name]}", DeprecationWarning,
                      stacklevel=2)
        return globals()[RENAMED[name]]
    raise AttributeError(f"module 'sfcore.planning' has no attribute {name!r}")
