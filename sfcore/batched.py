"""An arm's methods over many states at once: Pinocchio's ``abaInParallel`` on a ``ModelPool``
(one data per thread) and the compiled chain kinematics of `sfcore.kinematics`.

`BatchedMethods` is a base of `sfcore.Arm`: it reads the arm's model, chain,
coordinate map and thread count, and adds the ``*_batch`` methods and `pool`. The single-
posture methods and the coordinate map stay in `sfcore.model`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .arguments import as_batch, as_real_array
from .exceptions import InvalidInputError
from .threads import usable_threads


class BatchedMethods:
    """The batched half of `sfcore.Arm` (shapes ``(K, n)`` in, ``(K, ...)`` out)."""

    # set by Arm.__init__
    model: pin.Model
    n: int
    num_threads: int
    axes_index: tuple[int, ...]
    chain: Any
    _pool: pin.ModelPool | None

    pin_q: Callable[[np.ndarray], np.ndarray]
    inverse_dynamics: Callable[..., np.ndarray]
    _inverse_dynamics: Callable[..., np.ndarray]

    def check_batch(self, q: ArrayLike, name: str = "q") -> np.ndarray:
        """Validate a batch of postures (or velocities, torques): finite, shape ``(K, n)``."""
        return as_batch(q, name, self.n)

    def _check_rows(self, **batches: ArrayLike) -> list[np.ndarray]:
        """Validate several batches ``(K, n)`` by name, with the same number of rows ``K``."""
        checked = [self.check_batch(x, name) for name, x in batches.items()]
        if len({x.shape[0] for x in checked}) > 1:
            def listed(items: list[str]) -> str:
                return ", ".join(items[:-1]) + " and " + items[-1]

            raise InvalidInputError(f"{listed(list(batches))} should have the same number of rows, got "
                                    f"{listed([str(x.shape[0]) for x in checked])}")
        return checked

    @property
    def pool(self) -> pin.ModelPool:
        """A Pinocchio ``ModelPool`` with one data per thread, for the batched dynamics."""
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, self.num_threads)
        return self._pool

    def forward_dynamics_batch(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                               check: bool = True, threads: int | None = None) -> np.ndarray:
        """ABA over a batch with ``pinocchio.abaInParallel``.

        Args:
            q: Postures, shape ``(K, n)`` [rad or m].
            v: Velocities, shape ``(K, n)`` [rad/s or m/s].
            tau: Torques, shape ``(K, n)`` [N m or N].
            check: Validate shapes and finiteness (the simulator turns it off in its loop).
            threads: Threads, at most `num_threads`; default all of them. A few dozen rows
                are faster on one: an OpenMP region costs tens of microseconds.

        Returns:
            Accelerations, shape ``(K, n)`` [rad/s^2 or m/s^2].
        """
        if check:
            q, v, tau = self._check_rows(q=q, v=v, tau=tau)
        out = np.empty((self.n, q.shape[0]), order="F")
        pin.abaInParallel(
            self.num_threads if threads is None else max(1, min(threads, self.num_threads)),
            self.pool,
            np.asfortranarray(self.pin_q(q).T),
            np.asfortranarray(v.T),
            np.asfortranarray(tau.T),
            out,
        )
        return out.T

    def world_position_batch(self, q: np.ndarray) -> np.ndarray:
        """World tip positions for a batch of postures (compiled: `sfcore.kinematics`).

        Pinocchio has no batched forward kinematics; tests check this one against
        ``pinocchio.framesForwardKinematics``.

        Args:
            q: Postures, shape ``(K, n)`` [rad or m] (any leading shape ``(..., n)`` works).

        Returns:
            Tip positions, shape ``(K, 3)`` [m].
        """
        q = as_real_array(q, "q")
        if q.ndim == 0 or q.shape[-1] != self.n:
            raise InvalidInputError(f"q should have shape (..., {self.n}), its shape is {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InvalidInputError("q has NaN or infinite entries")
        return self.chain.world_positions(q)

    def position_batch(self, q: np.ndarray) -> np.ndarray:
        """End-point positions for a batch of postures, shape ``(K, m)`` [m]; see
        `world_position_batch`.
        """
        return self.world_position_batch(q)[..., list(self.axes_index)]

    def jacobian_batch(self, q: np.ndarray) -> np.ndarray:
        """Tip Jacobians along a path of postures ``(K, n)``; shape ``(K, m, n)`` [m/rad]."""
        return self.chain.jacobians(self.check_batch(q), self.axes_index)

    def inverse_dynamics_batch(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """RNEA along a path, shapes ``(K, n)`` in and out [N m]."""
        q, v, a = self._check_rows(q=q, v=v, a=a)
        return np.stack([self._inverse_dynamics(*row) for row in zip(q, v, a)])  # checked above, once


class ThreadChoice:
    """Choose, as the run goes, between all of the arm's threads and one for the batched ABA.

    On a quiet machine the threads win; on a shared one, where another process holds a core,
    the thread that shares it holds up every step's barrier and one thread can be as fast. So
    from time to time each option runs `PROBE` steps, interleaved, and the threads are used until
    the next probe if their median step time is below `MARGIN` times one thread's, else one
    thread. The median, not the quickest step: under contention a threaded step is sometimes as
    quick as a single-threaded one and usually much slower (UR5, 1000 trials, one core busy:
    quickest 1.14 against 1.13 ms, median 1.84 against 1.18 ms). Probes start every `PERIOD`
    steps; each time the choice stands, the gap doubles, up to `LONGEST` (a probe of the slower
    option costs as much as a dozen steps on a contended machine). The numbers do not depend on
    the choice: each trial is integrated alone whatever the thread that does it.
    """

    PERIOD = 256
    LONGEST = 4096
    PROBE = 4
    MARGIN = 0.9

    def __init__(self, threads: int):
        threads = usable_threads(threads)  # one in a forked process: OpenMP does not survive fork
        self.options = [threads, 1] if threads > 1 else [1]
        self.best = self.options[0]
        self.step = 0
        self.probe_at = 0  # the step at which the next probe starts
        self.gap = self.PERIOD
        self.probes: dict[int, list[float]] = {option: [] for option in self.options}

    def _phase(self, step: int) -> int:
        """Position of ``step`` in the current probe (``-1`` outside it)."""
        phase = step - self.probe_at
        return phase if 0 <= phase < self.PROBE * len(self.options) else -1

    def next(self) -> int:
        """Threads for the next ABA call."""
        phase = self._phase(self.step)
        self.step += 1
        return self.options[phase % len(self.options)] if phase >= 0 else self.best  # interleaved

    def record(self, threads: int, seconds: float) -> None:
        """Note how long a call with ``threads`` took; settle the choice after each probe."""
        phase = self._phase(self.step - 1)
        if phase < 0 or len(self.options) == 1:
            return
        if phase < len(self.options):
            self.probes[threads] = []
        self.probes[threads].append(seconds)
        if phase == self.PROBE * len(self.options) - 1:
            medians = {option: float(np.median(self.probes[option])) for option in self.options}
            threaded = self.options[0]
            # the threads must win clearly: when they only tie, one thread is the safer bet (it
            # holds no barrier that a busy core can stall)
            best = threaded if medians[threaded] < self.MARGIN * medians[1] else 1
            self.gap = min(2 * self.gap, self.LONGEST) if best == self.best else self.PERIOD
            self.best = best
            self.probe_at += self.gap
