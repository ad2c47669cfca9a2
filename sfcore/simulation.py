"""Batched Monte Carlo simulation of motions under torque noise, feed-forward or under feedback.

Each trial integrates the full nonlinear dynamics (the compiled batched ABA of `sfcore.aba`, or
Pinocchio's ``abaInParallel``) under the commanded torque plus held Gaussian noise: the nominal
torque played back, or a `sfcore.control.Controller`'s feedback law around it, evaluated for every
trial at every control period. Trials are batched: the Python loop runs over time steps only,
never over trials.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from .arguments import (
    as_vector,
    available_memory,
    check_fits_in_memory,
    choice,
    nonnegative_int,
    per_joint,
    positive_int,
    real_number,
)
from .closed_loop_horizon import NO_DRAWS, NoiseBlocks, integrate_closed_loop_horizon, whole_horizon_law
from .control import Controller, FeedForward
from .exceptions import DivergenceWarning, InvalidInputError
from .integration import INTEGRATORS, hold_factor
from .model import Arm
from .noise import GaussianNoise, NoiseModel
from .rollouts import Rollouts, StreamedRollouts, closest_approach
from .stepping import HORIZON_BLOCK, integrate, integrate_closed_loop, integrate_horizon, plays_whole_horizon
from .threads import usable_threads
from .trajectory import Trajectory

#: Largest noise array of one chunk of trials [bytes] when ``chunk_size`` is not given.
NOISE_CHUNK_BYTES = 64 * 2**20
#: The forward-dynamics engines of the Monte Carlo loop.
DYNAMICS = ("compiled", "pinocchio")


def default_chunk_size(periods: int, n: int) -> int:
    """Trials per chunk when ``chunk_size`` is not given: a chunk's noise ``(trials, periods, n)``
    within `NOISE_CHUNK_BYTES`, and at least 1000 trials.
    """
    return max(1000, NOISE_CHUNK_BYTES // (8 * periods * n))


@overload
def monte_carlo(
    arm: Arm,
    trajectory: Trajectory,
    noise_variance: float | np.ndarray | None = None,
    trials: int = 100,
    *,
    seed: int = 0,
    period: float | None = None,
    integrator: str = "euler",
    record_q: bool = False,
    record_v: bool = False,
    p_dtype: type = np.float64,
    noise: NoiseModel | None = None,
    chunk_size: int | None = None,
    first_trial: int = 0,
    progress: bool | None = None,
    substeps: int = 1,
    label: str | None = None,
    dynamics: str = "compiled",
    controller: Controller | None = None,
    keep: Literal["all"] = "all",
    target: ArrayLike | None = None,
    cloud_times: ArrayLike = (),
    contact_radius: float | None = None,
) -> Rollouts: ...


@overload
def monte_carlo(
    arm: Arm,
    trajectory: Trajectory,
    noise_variance: float | np.ndarray | None = None,
    trials: int = 100,
    *,
    seed: int = 0,
    period: float | None = None,
    integrator: str = "euler",
    record_q: bool = False,
    record_v: bool = False,
    p_dtype: type = np.float64,
    noise: NoiseModel | None = None,
    chunk_size: int | None = None,
    first_trial: int = 0,
    progress: bool | None = None,
    substeps: int = 1,
    label: str | None = None,
    dynamics: str = "compiled",
    controller: Controller | None = None,
    keep: Literal["statistics"],
    target: ArrayLike | None = None,
    cloud_times: ArrayLike = (),
    contact_radius: float | None = None,
) -> StreamedRollouts: ...


def monte_carlo(
    arm: Arm,
    trajectory: Trajectory,
    noise_variance: float | np.ndarray | None = None,
    trials: int = 100,
    *,
    seed: int = 0,
    period: float | None = None,
    integrator: str = "euler",
    record_q: bool = False,
    record_v: bool = False,
    p_dtype: type = np.float64,
    noise: NoiseModel | None = None,
    chunk_size: int | None = None,
    first_trial: int = 0,
    progress: bool | None = None,
    substeps: int = 1,
    label: str | None = None,
    dynamics: str = "compiled",
    controller: Controller | None = None,
    keep: str = "all",
    target: ArrayLike | None = None,
    cloud_times: ArrayLike = (),
    contact_radius: float | None = None,
) -> Rollouts | StreamedRollouts:
    """Execute the trajectory many times under torque noise: its torque played back (the default),
    or tracked by a ``controller``.

    Trial ``i`` integrates ``M(q) q̈ + h + g = tau(t) + w_i(t)`` from the nominal initial state,
    with ``tau`` held over each control period and ``w_i`` resampled every noise ``period``
    and held in between. Integration steps at the trajectory's ``dt``: semi-implicit Euler
    (``v += dt a; q += dt v``) or classical RK4 with the torque held over the step.

    Memory: ``p`` takes ``trials * T * m * 8`` bytes (half with ``p_dtype=np.float32``), the noise
    ``chunk_size * T * n * 8`` (twice under signal-dependent noise) where a chunk is stepped from
    Python (feed-forward with joints recorded, RK4, substeps under feedback, a delay, Pinocchio's
    dynamics), else only the blocks in flight, 64 trials per thread; ``record_q``, ``record_v``
    add ``trials * T * n * 8`` each;
    ``keep="statistics"`` keeps ``trials * (K m + 2) * 8`` (a run that does not fit is refused).

    Args:
        arm: The arm.
        trajectory: The nominal motion (its ``tau``, ``q[0]``, ``v[0]`` and ``dt``).
        noise_variance: Torque-noise variance per joint, scalar or shape ``(n,)`` [N^2 m^2].
        trials: Number of trials.
        seed: Seed; trial ``k``'s noise depends on ``(seed, k)`` only (see `GaussianNoise`).
        period: Noise period [s], a whole multiple of ``dt``; default: ``dt`` (1 ms).
        integrator: ``"euler"`` or ``"rk4"``.
        record_q: Keep the joint positions of every trial.
        record_v: Keep the joint velocities of every trial.
        p_dtype: Storage type of the end points: ``np.float64`` or ``np.float32`` (the
            integration always runs in float64).
        noise: A custom `NoiseModel` instead of Gaussian noise (then ``noise_variance`` and
            ``seed`` are ignored); a `sfcore.noise.SignalDependentNoise` adds ``c |tau| ε1`` from
            the torque each trial commands.
        chunk_size: Trials simulated at once, to bound memory; default: as many as keep one
            chunk's noise within 64 MiB (at least 1000), since one large batch per ABA call is
            the fastest.
        first_trial: Index of the first trial, for splitting one experiment across runs.
        progress: Show a progress bar (in trials, with an ETA); None shows one on a terminal.
        substeps: Integration steps per control period (torque and noise held over the period):
            a finer integration for stiff or light arms whose trials diverge at ``dt``. With
            more than one, a noise-free playback no longer retraces a plan exactly (the plan
            was made at ``dt``).
        label: Names the motion on the progress bar (default: the trajectory's source).
        dynamics: ``"compiled"`` (default): the compiled batched ABA of `sfcore.aba`, 1.5-2 times
            faster; ``"pinocchio"``: Pinocchio's ``abaInParallel``. They agree to about 1e-13
            relative (tested); the numbers of a run do not depend on the threads either way.
        controller: The feedback law that executes the motion (`sfcore.control`): at every
            control period ``k`` each trial is commanded ``tau_ff[k] + u(x_{k-d})`` (clipped at
            the effort limits if the controller saturates), plus its noise, held over the period.
            None or `FeedForward` plays the torque back: today's numbers, bit for bit.
        keep: ``"all"``: every end point (`Rollouts`); ``"statistics"``: only each trial's closest
            approach to ``target`` and the end points at ``cloud_times`` [s] and at the nominal's
            hit (`StreamedRollouts`, the same numbers, bit for bit, for any number of trials).
        target: The ball, shape ``(m,)`` [m], for ``keep="statistics"``.
        cloud_times: Times whose end points ``keep="statistics"`` keeps [s].
        contact_radius: With ``keep="statistics"``, also each trial's closest approach over its
            first pass through this radius [m] (the task's hit radius,
            `sfcore.rollouts.closest_approach`); ``keep="all"`` computes it from the end points.

    Returns:
        The `Rollouts`. Trials that diverge (non-finite state, or ``|v| h > π`` for
        the integration step ``h``) are flagged in `Rollouts.diverged` and reported by a
        `DivergenceWarning`.
    """
    substeps = positive_int(substeps, "substeps")
    integrator = choice(integrator, "integrator", INTEGRATORS)
    dynamics = choice(dynamics, "dynamics", DYNAMICS)
    trials = positive_int(trials, "trials")
    first_trial = nonnegative_int(first_trial, "first_trial")
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError(f"trajectory should be a sfcore.Trajectory, got {type(trajectory).__name__}")
    if trajectory.q.shape[1] != arm.n or trajectory.p.shape[1] != arm.m:
        raise InvalidInputError(
            f"the trajectory has n = {trajectory.q.shape[1]}, m = {trajectory.p.shape[1]}; "
            f"the arm has n = {arm.n}, m = {arm.m}"
        )
    if trajectory.n_samples < 2:
        raise InvalidInputError("the trajectory has a single sample: nothing to play back")
    if noise is None:
        if noise_variance is None:
            raise InvalidInputError("give noise_variance (variance per joint [N^2 m^2]) or a noise model")
        variance_name = "noise_variance (torque-noise variance per joint [N^2 m^2])"
        noise = GaussianNoise(per_joint(noise_variance, variance_name, arm.n), nonnegative_int(seed, "seed"))
    elif not isinstance(noise, NoiseModel):
        raise InvalidInputError(f"noise should be a sfcore.NoiseModel, got {type(noise).__name__}")
    dt = trajectory.dt
    period = dt if period is None else real_number(period, "period", positive=True)
    hold = hold_factor(dt, period)
    steps = trajectory.n_samples - 1
    periods = -(-steps // hold)
    signal = noise.depends_on_command
    floor = noise.floor_variance(arm.n)  # its length checked before any work
    variance = np.full(arm.n, np.nan) if floor is None else floor
    if signal:
        noise.command_share(arm.n)
    if progress is not None and not isinstance(progress, (bool, np.bool_)):
        raise InvalidInputError(f"progress should be True, False or None, got {progress!r}")
    if p_dtype not in (np.float64, np.float32):
        raise InvalidInputError(f"p_dtype should be numpy.float64 or numpy.float32, got {p_dtype!r}")
    if controller is not None and not isinstance(controller, Controller):
        raise InvalidInputError(f"controller should be a sfcore.control.Controller, got {type(controller).__name__}")
    law = None if controller is None else controller.law(arm, trajectory)  # checked before any allocation
    if law is None and signal:  # the noise follows each trial's command: the closed loop's path computes it
        law = FeedForward().law(arm, trajectory)
    if law is not None and not (law.has_feedback or law.saturate or signal):
        law = None  # the feed-forward playback: today's loop, bit for bit
    chunk_size = default_chunk_size(periods, arm.n) if chunk_size is None else positive_int(chunk_size, "chunk_size")
    keep = choice(keep, "keep", ("all", "statistics"))
    if contact_radius is not None:
        contact_radius = real_number(contact_radius, "contact_radius", positive=True)
    stream = keep == "statistics"
    ball, kept = np.zeros(arm.m), np.zeros(0, dtype=int)  # the streamed run's ball and kept samples
    if stream:
        if target is None or record_q or record_v:
            raise InvalidInputError("keep='statistics' needs target= (the ball) and keeps no joint history "
                                    "(record_q / record_v need keep='all')")
        ball = as_vector(target, "target", arm.m)
        hit = [] if trajectory.hit_time is None else [trajectory.hit_time]
        kept = np.unique(trajectory.index_at(np.concatenate([np.atleast_1d(np.asarray(cloud_times, float)), hit])))
    samples, itemsize = trajectory.n_samples, np.dtype(p_dtype).itemsize
    blocked = (law is None and not (record_q or record_v) and plays_whole_horizon(integrator, dynamics, None, None)) \
        or (law is not None and whole_horizon_law(law, integrator, substeps, dynamics))
    drawn = min(trials, chunk_size, 2 * usable_threads(arm.num_threads) * HORIZON_BLOCK) if blocked \
        else min(trials, chunk_size)  # the trials whose noise is held at once: the blocks in flight, or the chunk
    stored = (min(trials, chunk_size) if stream else trials) * samples * arm.m * itemsize  # the end points held
    need = (stored + trials * samples * 8 * arm.n * (int(bool(record_q)) + int(bool(record_v)))
            + (2 if signal else 1) * 8 * drawn * periods * arm.n + 24 * trials
            + trials * (kept.size * arm.m + 1 + int(contact_radius is not None)) * itemsize * int(stream))
    fit = int(trials * 0.9 * (available_memory() or 0) / need)
    check_fits_in_memory(need, f"monte_carlo: {trials} trials of {samples} samples (end points"
                         f"{', joint positions' if record_q else ''}{', velocities' if record_v else ''} and noise)",
                         f"use fewer trials (about {fit} fit), p_dtype=np.float32, or split the trials into runs "
                         "with first_trial=")
    saturated = np.zeros(trials, dtype=np.int64) if law is not None else None
    p_all = None if stream else np.empty((trials, trajectory.n_samples, arm.m), dtype=p_dtype)
    miss = np.empty(trials) if stream else None
    first_pass = np.empty(trials) if stream and contact_radius is not None else None
    p_kept = np.empty((trials, kept.size, arm.m), dtype=p_dtype) if stream else None
    diverged = np.full(trials, -1, dtype=np.int64)
    q_all = np.empty((trials, trajectory.n_samples, arm.n)) if record_q else None
    v_all = np.empty((trials, trajectory.n_samples, arm.n)) if record_v else None
    bar = tqdm(total=trials, unit="trial", desc=f"Monte Carlo '{label or trajectory.source}'",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total} trials [{elapsed}<{remaining}]",
               disable=(not progress) if progress is not None else None, leave=False)
    for start in range(0, trials, chunk_size):
        stop = min(trials, start + chunk_size)
        ids = np.arange(first_trial + start, first_trial + stop)
        q_chunk = None if q_all is None else q_all[start:stop]
        v_chunk = None if v_all is None else v_all[start:stop]
        p_chunk = np.empty((stop - start, samples, arm.m), dtype=p_dtype) if p_all is None else p_all[start:stop]
        if law is None and plays_whole_horizon(integrator, dynamics, q_chunk, v_chunk):
            # the default playback: each block of trials draws its noise in its own thread
            integrate_horizon(arm, trajectory, _block_noise(noise, ids, periods, arm.n), hold, substeps, bar,
                              diverged[start:stop], p_chunk, **_blocks(arm, ids))
        elif law is None:
            integrate(arm, trajectory, noise.sample_by_period(ids, periods, arm.n), hold, integrator, substeps, bar,
                      diverged[start:stop], p_chunk, q_chunk, v_chunk, dynamics)
        elif whole_horizon_law(law, integrator, substeps, dynamics):
            assert saturated is not None
            integrate_closed_loop_horizon(arm, trajectory, law, _law_noise(noise, ids, periods, arm.n, signal), signal,
                                          hold, bar, diverged[start:stop], saturated[start:stop], p_chunk, q_chunk,
                                          v_chunk, **_blocks(arm, ids))
        else:
            assert saturated is not None
            # (periods, K, n): each period's noise is one contiguous block
            w = noise.sample_by_period(ids, periods, arm.n)
            scaled = noise.command_draws(ids, periods, arm.n) if signal else None
            integrate_closed_loop(arm, trajectory, law, w, scaled, hold, integrator, substeps, bar,
                                   diverged[start:stop], saturated[start:stop], p_chunk, q_chunk, v_chunk, dynamics)
        if miss is not None and p_kept is not None:  # streamed: reduce the chunk, then let it go
            miss[start:stop] = closest_approach(p_chunk, ball)
            if first_pass is not None:
                first_pass[start:stop] = closest_approach(p_chunk, ball, contact_radius=contact_radius)
            p_kept[start:stop] = p_chunk[:, kept]
    bar.close()
    count = int(np.sum(diverged >= 0))
    if count:
        advice = ("; most did: integrate more finely (substeps=, a smaller dt or integrator='rk4')"
                  if count > 0.1 * trials else "; substeps= or integrator='rk4' integrate more finely")
        first = trajectory.dt * diverged[diverged >= 0].min()
        warnings.warn(
            f"{count} of {trials} trials diverged (the first at t = {first:.3f} s): their state became "
            f"non-finite or a joint turned more than half a revolution per step. Statistics use each "
            f"trial up to its divergence{advice}", DivergenceWarning, stacklevel=2)
    setup = (trajectory, variance, period, int(getattr(noise, "seed", seed)), integrator, first_trial, diverged,
             int(substeps), None if controller is None else controller.to_dict(),
             saturated if law is not None and law.saturate else None)
    if miss is not None and p_kept is not None:
        return StreamedRollouts(miss, ball, kept, p_kept, *setup, contact_radius=contact_radius,
                                first_pass_miss=first_pass)
    assert p_all is not None
    return Rollouts(p_all, q_all, v_all, *setup)


def playback(arm: Arm, trajectory: Trajectory, integrator: str = "euler") -> np.ndarray:
    """Noise-free playback of the trajectory's torque; returns end points ``(T, m)`` [m]. (A
    Monte Carlo under noise is `monte_carlo`.)
    """
    rollouts = monte_carlo(arm, trajectory, noise=GaussianNoise(0.0), trials=1,
                           integrator=integrator, progress=False)
    return rollouts.p[0]


def simulate(arm: Arm, trajectory: Trajectory, integrator: str = "euler") -> np.ndarray:
    """Deprecated name of `playback` (it was easy to take for a Monte Carlo)."""
    warnings.warn("sfcore.simulate is now sfcore.playback (a noise-free playback; sfcore.monte_carlo is the Monte "
                  "Carlo)", DeprecationWarning, stacklevel=2)
    return playback(arm, trajectory, integrator)


def _blocks(arm: Arm, ids: np.ndarray) -> dict[str, int]:
    """The whole-horizon kernels' blocks for a chunk of trials ``ids``: 64 trials each, starting
    at multiples of 64 as the noise's streams do; a chunk too small for two such blocks per thread
    is cut finer, so that no thread idles.
    """
    threads = usable_threads(arm.num_threads)
    if ids.size < 2 * threads * HORIZON_BLOCK:
        return {"first_trial": 0, "block": -(-ids.size // (2 * threads))}
    return {"first_trial": int(ids[0]), "block": HORIZON_BLOCK}


def _law_noise(noise: NoiseModel, ids: np.ndarray, periods: int, n: int, signal: bool) -> NoiseBlocks:
    """`sfcore.closed_loop_horizon.NoiseBlocks` of the chunk's trials ``ids``, drawn in the calling thread:
    the floor's draws and standard deviation, and with ``signal`` the command's draws and share.
    """
    def draw(first: int, last: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        floor, std = noise.standard_draws(ids[first:last], periods, n)
        if not signal:
            return floor, std, NO_DRAWS, np.ones(n)
        command, share = noise.command_standard_draws(ids[first:last], periods, n)
        return floor, std, command, share
    return draw


def _block_noise(noise: NoiseModel, ids: np.ndarray, periods: int,
                 n: int) -> Callable[[int, int], tuple[np.ndarray, np.ndarray]]:
    """``draw(first, last)``: the noise of the chunk's trials ``ids[first:last]`` as
    `sfcore.stepping.integrate_horizon` takes it, ``(draws (K, periods, n), std (n,))``, drawn in
    the calling thread (a trial's noise depends on its id only).
    """
    def draw(first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
        return noise.standard_draws(ids[first:last], periods, n)
    return draw

