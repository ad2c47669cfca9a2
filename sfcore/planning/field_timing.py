r"""The potential field retimed (`sfcore.planning.potential_field`), so that it can be searched
for its own best hit time like the other planners (`sfcore.planning.best_timed.at_own_best_time`).

The field's hit time is not one of its options: it comes out of its gains and the arm's dynamics.
But the gains set it, through a scaling that is exact for the continuous dynamics. With gravity
compensated the arm moves by ``M(q) q̈ + C(q, q̇) q̇ = Jᵀ f_p - c P(q) q̇``, the Coriolis and
centrifugal terms quadratic in ``q̇``, and

$$
f_p = k_s \lVert p_h - p \rVert \operatorname{sgn}(u_{N1}^T (p_h - p))\, u_{N1}(q) + k_h u_h(p) - k_d \dot p .
$$

If ``q(t)`` is a motion of the gains ``(k_s, k_h, k_d)`` and the null-space damping ``c``, then
``q(√s t)`` is a motion of ``(s k_s, s k_h, √s k_d)`` and ``√s c``: its accelerations, its Coriolis
terms and every force scale by ``s`` alike, and the path is the same. So the field's plan with
its hit at ``t_ref`` becomes one with its hit at ``t`` for ``s = (t_ref / t)²``, the after-hit gains
scaled the same way, the stop speed by ``√s`` and the time limit by ``1 / √s``. The scaling is
exact where ``u_N1`` depends on the posture alone (the paper's open-loop ``N``); the Euler step at
the fixed control period, and a direction from a closed loop, a Gramian's horizon or the
propagated covariance, make it approximate, so the motion's own hit time is the one reported
(within 1 % of the requested on the SR-402DD, tests/test_field_timing.py).
"""

from __future__ import annotations

import math
from typing import Any

from numpy.typing import ArrayLike

from ..arguments import real_number
from ..exceptions import PlanningError
from ..model import Arm
from ..trajectory import Trajectory
from .potential_field import TABLE_I, Gains, PlannerGains, plan_potential_field, require_ok


def retimed_gains(gains: PlannerGains, scale: float) -> PlannerGains:
    """The gains whose field runs the motion of ``gains`` ``sqrt(scale)`` times as fast (the
    module docstring): ``k_s`` and ``k_h`` times ``scale``, ``k_d`` times ``sqrt(scale)``.
    """
    scale = real_number(scale, "scale", positive=True)
    root = math.sqrt(scale)

    def one(g: Gains) -> Gains:
        return Gains(g.k_s * scale, g.k_h * scale, g.k_d * root)

    return PlannerGains(one(gains.before), one(gains.after))


def plan_potential_field_at(arm: Arm, target: ArrayLike, hit_time: float, reference_hit_time: float, *,
                            gains: PlannerGains = TABLE_I, stop_speed: float = 0.005, time_limit: float = 2.0,
                            null_damping: float = 1.0, longest: float | None = None,
                            **options: Any) -> Trajectory:
    """The potential field of ``gains`` retimed to hit near ``hit_time`` [s], its plan of
    ``gains`` hitting at ``reference_hit_time`` [s]: the field of `retimed_gains` with
    ``scale = (reference_hit_time / hit_time)²``, the stop speed times ``sqrt(scale)``, the
    null-space damping too, and the time limit over it (at most ``longest`` [s], if given).
    ``options`` are `plan_potential_field`'s other arguments (the start, the ball's diameter,
    the direction, the controller...).

    Returns:
        The plan (status ``"ok"``), ``params["gain_scale"]`` its ``scale`` and
        ``params["requested_hit_time"]`` the ``hit_time`` asked for; its ``hit_time`` is its own.

    Raises:
        PlanningError: The retimed field did not hit and stop within its time limit (or met a
            joint limit), as `require_ok`.
    """
    hit_time = real_number(hit_time, "hit_time", positive=True)
    reference_hit_time = real_number(reference_hit_time, "reference_hit_time", positive=True)
    scale = (reference_hit_time / hit_time) ** 2
    root = math.sqrt(scale)
    limit = time_limit / root if longest is None else min(time_limit / root, longest)
    if limit <= hit_time:
        raise PlanningError(f"a potential field hitting at {hit_time:.3f} s needs a time limit beyond it, got "
                            f"{limit:.3f} s (the longest motion allowed)")
    motion = require_ok(plan_potential_field(arm, target, gains=retimed_gains(gains, scale),
                                             stop_speed=stop_speed * root, time_limit=limit,
                                             null_damping=null_damping * root, **options))
    return motion.replace(params={**motion.params, "gain_scale": scale, "requested_hit_time": hit_time})
