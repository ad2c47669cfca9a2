"""SLSQP on forward differences whose every step is in a fixed order of operations, so that the
point it ends at does not depend on the BLAS kernel or the thread count.

An optimiser amplifies a last bit: scipy's SLSQP calls BLAS for its own steps, and on the
SR-402DD's best motion it ended 2 % apart in the predicted r95 under
``OPENBLAS_CORETYPE=Sandybridge`` (0.498 against 0.510 mm, different hit times). NLopt's SLSQP
is the same algorithm (Kraft's, translated to C) with its own arithmetic; the differences are
taken here as scipy's were (a relative step of sqrt(eps), turned back into the bounds). The
function it descends must be in a fixed order too (`sfcore.fixed_order`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

#: The finite differences' relative step, as scipy's: the square root of the machine epsilon.
STEP = float(np.sqrt(np.finfo(float).eps))

#: ``values(y) -> (objective (1,), equalities (e,), inequalities (i,))``: the equalities held at
#: 0, the inequalities at >= 0.
Values = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]

#: ``gradients(y, points, steps) -> (objective (1, k), equalities (e, k), inequalities (i, k)) | None``.
Gradients = Callable[[np.ndarray, list[np.ndarray], list[float]], "tuple[np.ndarray, np.ndarray, np.ndarray] | None"]


def minimise(values: Values, y0: np.ndarray, lower: np.ndarray, upper: np.ndarray, iterations: int,
             ftol: float = 1e-7, values_many: Callable[[list[np.ndarray]], list[tuple[np.ndarray, ...]]]
             | None = None, gradients: Gradients | None = None) -> np.ndarray:
    """SLSQP from ``y0 (k,)`` within the bounds ``lower``, ``upper (k,)``, at most ``iterations``
    gradients (one per iterate; the line search's trial points need none), until the objective
    changes by less than ``ftol``; returns the last iterate. ``values`` is called once per point
    and once per variable at each iterate; cache it if it is dear. ``values_many(points)``, if
    given, returns ``[values(p) for p in points]`` for the ``k`` points of a gradient at once (so
    that it can evaluate them in parallel); it must give the same numbers.

    ``gradients(y, points, steps)``, if given, returns the Jacobians of ``values`` at an iterate
    ``y`` by other means, ``(objective (1, k), equalities (e, k), inequalities (i, k))`` (``points``
    and ``steps`` are the differences' own, for a caller that needs them), or None to difference
    them.
    """
    import nlopt

    y0 = np.clip(np.asarray(y0, dtype=float), lower, upper)
    last: dict[str, Any] = {"y": y0, "gradients": 0}
    cache: dict[bytes, tuple[np.ndarray, ...]] = {}

    def jacobians(y: np.ndarray) -> tuple[np.ndarray, ...]:
        key = y.tobytes()
        if key not in cache:
            cache.clear()
            base = values(y)
            points, steps = [], []
            for i in range(y.size):
                h = STEP * max(1.0, abs(y[i])) * (1.0 if y[i] >= 0 else -1.0)
                if not lower[i] <= y[i] + h <= upper[i]:
                    h = -h
                moved = y.copy()
                moved[i] += h
                points.append(moved)
                steps.append(moved[i] - y[i])  # the step the arithmetic took
            found = None if gradients is None else gradients(y, points, steps)
            if found is not None:
                cache[key] = tuple(np.asarray(j, dtype=float).reshape(b.size, y.size) for j, b in zip(found, base))
                return cache[key]
            moved_values = values_many(points) if values_many is not None else [values(p) for p in points]
            columns: list[list[np.ndarray]] = [[] for _ in base]
            for h, at in zip(steps, moved_values):
                for column, now, then in zip(columns, at, base):
                    column.append((now - then) / h)
            cache[key] = tuple(np.stack(c, axis=1) for c in columns)
        return cache[key]

    def objective(y: np.ndarray, grad: np.ndarray) -> float:
        if grad.size:  # a new iterate
            last["gradients"] += 1
            if last["gradients"] > iterations:
                raise nlopt.ForcedStop
            last["y"] = y.copy()
            grad[:] = jacobians(y)[0][0]
        return float(values(y)[0][0])

    def equalities(result: np.ndarray, y: np.ndarray, grad: np.ndarray) -> None:
        result[:] = values(y)[1]
        if grad.size:
            grad[:] = jacobians(y)[1]

    def inequalities(result: np.ndarray, y: np.ndarray, grad: np.ndarray) -> None:  # NLopt holds c(y) <= 0
        result[:] = -values(y)[2]
        if grad.size:
            grad[:] = -jacobians(y)[2]

    _, eq, ineq = values(y0)
    opt = nlopt.opt(nlopt.LD_SLSQP, y0.size)
    opt.set_lower_bounds(lower)
    opt.set_upper_bounds(upper)
    opt.set_min_objective(objective)
    if eq.size:
        opt.add_equality_mconstraint(equalities, [1e-9] * eq.size)
    if ineq.size:
        opt.add_inequality_mconstraint(inequalities, [0.0] * ineq.size)
    opt.set_ftol_abs(ftol)
    try:
        return np.asarray(opt.optimize(y0))
    except (nlopt.ForcedStop, nlopt.RoundoffLimited):  # stopped: its last iterate
        return np.asarray(last["y"])
