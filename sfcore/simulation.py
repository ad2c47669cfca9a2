"""Batched Monte Carlo simulation of motions under torque noise, feed-forward or under feedback.

Each trial integrates the full nonlinear dynamics (the compiled batched ABA of `sfcore.aba`, or
Pinocchio's ``abaInParallel``) under the commanded torque plus held Gaussian noise: the nominal
torque played back, or a `sfcore.control.Controller`'s feedback law around it, evaluated for every
trial at every control period. Trials are batched: the Python loop runs over time steps only,
never over trials.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin
from tqdm import tqdm

from .aba import aba_batch
from .arguments import (
    available_memory,
    check_fits_in_memory,
    choice,
    nonnegative_int,
    per_joint,
    positive_int,
    real_number,
)
from .batched import ThreadChoice
from .control import Controller, FeedForward
from .exceptions import DivergenceWarning, InvalidInputError
from .feedback import COMPUTED_TORQUE, FeedbackLaw
from .integration import (
    INTEGRATORS,
    euler_advance,
    euler_flag_tips,
    euler_step_inplace,
    flag_divergence,
    hold_factor,
    rk4_step,
)
from .kinematics import tip_positions
from .model import Arm
from .noise import GaussianNoise, NoiseModel, SignalDependentNoise
from .rollouts import Rollouts
from .trajectory import Trajectory

#: Largest noise array of one chunk of trials [bytes] when ``chunk_size`` is not given.
NOISE_CHUNK_BYTES = 64 * 2**20
#: The forward-dynamics engines of the Monte Carlo loop.
DYNAMICS = ("compiled", "pinocchio")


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
) -> Rollouts:
    """Execute the trajectory many times under torque noise: its torque played back (the default),
    or tracked by a ``controller``.

    Trial ``i`` integrates ``M(q) q̈ + h + g = tau(t) + w_i(t)`` from the nominal initial state,
    with ``tau`` held over each control period and ``w_i`` resampled every noise ``period``
    and held in between. Integration steps at the trajectory's ``dt``: semi-implicit Euler
    (``v += dt a; q += dt v``) or classical RK4 with the torque held over the step.

    Memory: ``p`` takes ``trials * T * m * 8`` bytes (6.4 MB per 1000 trials of the 0.4 s
    SR-402DD line; half with ``p_dtype=np.float32``, whose 7 digits resolve 0.1 µm on a metre-sized
    arm) and the noise of one chunk ``chunk_size * T * n * 8`` bytes; ``record_q`` and ``record_v``
    add ``trials * T * n * 8`` each.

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
    signal = isinstance(noise, SignalDependentNoise)
    variance = noise.per_joint(arm.n) if isinstance(noise, (GaussianNoise, SignalDependentNoise)) \
        else np.full(arm.n, np.nan)
    if isinstance(noise, SignalDependentNoise):
        noise.fraction_per_joint(arm.n)  # its length checked before any work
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
    chunk_size = (max(1000, NOISE_CHUNK_BYTES // (8 * periods * arm.n)) if chunk_size is None
                  else positive_int(chunk_size, "chunk_size"))
    samples, itemsize = trajectory.n_samples, np.dtype(p_dtype).itemsize
    need = (trials * samples * (arm.m * itemsize + 8 * arm.n * (int(bool(record_q)) + int(bool(record_v))))
            + (2 if signal else 1) * 8 * min(trials, chunk_size) * periods * arm.n + 24 * trials)
    fit = int(trials * 0.9 * (available_memory() or 0) / need)
    check_fits_in_memory(need, f"monte_carlo: {trials} trials of {samples} samples (end points"
                         f"{', joint positions' if record_q else ''}{', velocities' if record_v else ''} and noise)",
                         f"use fewer trials (about {fit} fit), p_dtype=np.float32, or split the trials into runs "
                         "with first_trial=")
    saturated = np.zeros(trials, dtype=np.int64) if law is not None else None
    p_all = np.empty((trials, trajectory.n_samples, arm.m), dtype=p_dtype)
    diverged = np.full(trials, -1, dtype=np.int64)
    q_all = np.empty((trials, trajectory.n_samples, arm.n)) if record_q else None
    v_all = np.empty((trials, trajectory.n_samples, arm.n)) if record_v else None
    bar = tqdm(total=trials, unit="trial", desc=f"Monte Carlo '{label or trajectory.source}'",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total} trials [{elapsed}<{remaining}]",
               disable=(not progress) if progress is not None else None, leave=False)
    for start in range(0, trials, chunk_size):
        stop = min(trials, start + chunk_size)
        ids = np.arange(first_trial + start, first_trial + stop)
        # (periods, K, n): each period's noise is one contiguous block
        w = noise.sample_by_period(ids, periods, arm.n)
        scaled = noise.scaled_draws(ids, periods, arm.n) if isinstance(noise, SignalDependentNoise) else None
        q_chunk = None if q_all is None else q_all[start:stop]
        v_chunk = None if v_all is None else v_all[start:stop]
        if law is None:
            _integrate(arm, trajectory, w, hold, integrator, substeps, bar, diverged[start:stop], p_all[start:stop],
                       q_chunk, v_chunk, dynamics)
        else:
            assert saturated is not None
            _integrate_closed_loop(arm, trajectory, law, w, scaled, hold, integrator, substeps, bar,
                                   diverged[start:stop], saturated[start:stop], p_all[start:stop], q_chunk, v_chunk,
                                   dynamics)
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
    return Rollouts(p_all, q_all, v_all, trajectory, variance, period, int(getattr(noise, "seed", seed)),
                    integrator, first_trial, diverged, int(substeps),
                    None if controller is None else controller.to_dict(),
                    saturated if law is not None and law.saturate else None)


def _computed_torque_loop(arm: Arm, trajectory: Trajectory, law: FeedbackLaw, w: np.ndarray, hold: int,
                          choice: ThreadChoice, bar: tqdm, diverged: np.ndarray, p_out: np.ndarray,
                          q_out: np.ndarray | None, v_out: np.ndarray | None, q: np.ndarray, v: np.ndarray) -> None:
    """Computed torque without delay or saturation, one Euler step per period, at the cost of one ABA:
    with ``τ = RNEA(q, v, a*) + δ`` the arm's acceleration is exactly ``a* + M(q)⁻¹ δ``, and
    ``M⁻¹ δ`` is the ABA at zero velocity without gravity. ``a* = a_ref + K_p e + K_d ė``,
    ``δ = τ_ff - RNEA(q_ref, v_ref, a_ref) + w``. The same closed loop as the RNEA-then-ABA
    path (tested to 1e-12 m), in half the work.
    """
    chain, axes = arm.chain.arrays, np.array(arm.axes_index, dtype=np.int64)
    inertial = dataclasses.replace(arm.dynamics, base_acceleration=np.zeros(6))
    still = np.zeros_like(v)
    wanted, delta, response = np.empty_like(q), np.empty_like(q), np.empty_like(q)
    steps = trajectory.n_samples - 1
    for k in range(steps):
        _computed_torque_terms(q, v, law.kp, law.kd, trajectory.q[k], trajectory.v[k], trajectory.a[k],
                               trajectory.tau[k], law.tau_id[k], w[k // hold], wanted, delta)
        threads = choice.next()
        start = time.perf_counter()
        aba_batch(inertial, q, still, delta, response, threads)
        choice.record(threads, time.perf_counter() - start)
        response += wanted
        euler_flag_tips(q, v, response, trajectory.dt, chain, axes, p_out[:, k + 1], k + 1, diverged)
        _record(q_out, v_out, k + 1, q, v)
        bar.update(q.shape[0] / steps)


@numba.njit(cache=True, nogil=True)
def _computed_torque_terms(q: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray,
                           v_ref: np.ndarray, a_ref: np.ndarray, tau_ff: np.ndarray, tau_id: np.ndarray,
                           noise: np.ndarray, wanted: np.ndarray, delta: np.ndarray) -> None:  # pragma: no cover
    """``a* = a_ref + K_p (q_ref - q) + K_d (v_ref - v)`` and ``δ = τ_ff - τ_id + w`` per row."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            wanted[k, i] = a_ref[i] + kp[i] * (q_ref[i] - q[k, i]) + kd[i] * (v_ref[i] - v[k, i])
            delta[k, i] = tau_ff[i] - tau_id[i] + noise[k, i]


def _integrate(arm: Arm, trajectory: Trajectory, w: np.ndarray, hold: int, integrator: str, substeps: int,
               bar: tqdm, diverged: np.ndarray, p_out: np.ndarray, q_out: np.ndarray | None,
               v_out: np.ndarray | None, dynamics: str = "compiled") -> None:
    """Integrate one chunk of trials, writing end points ``(K, T, m)`` (and joints) in place.

    Per control period this is one ``abaInParallel`` call (four for RK4) and one compiled call
    for everything else (Euler update, tip positions, next torque): the loop stays close to the
    bare ABA even for 100 trials.
    """
    batch = w.shape[1]
    dt = trajectory.dt
    axes = np.array(arm.axes_index, dtype=np.int64)
    chain = arm.chain.arrays
    q = np.repeat(trajectory.q[:1], batch, axis=0)
    v = np.repeat(trajectory.v[:1], batch, axis=0)
    tau = w[0] + trajectory.tau[0]
    choice = ThreadChoice(arm.num_threads)
    steps = trajectory.n_samples - 1
    tau_nominal = trajectory.tau
    aba = _forward_dynamics(arm, tau, choice, dynamics)
    tip_positions(q, *chain, axes, p_out[:, 0])
    _record(q_out, v_out, 0, q, v)
    h = dt / substeps
    for k in range(steps):
        if integrator == "euler":
            for _ in range(substeps - 1):
                euler_step_inplace(q, v, aba(q, v), h)
            after = min(k + 1, steps - 1)  # the torque of the next step (none after the last)
            euler_advance(q, v, aba(q, v), h, chain, axes, p_out[:, k + 1], w[after // hold],
                           tau_nominal[after], tau, k + 1, diverged)
        else:
            np.add(w[k // hold], tau_nominal[k], out=tau)
            for _ in range(substeps):
                q, v = rk4_step(q, v, h, lambda _, qq, vv: aba(qq, vv).copy())
            flag_divergence(q, v, h, k + 1, diverged)
            tip_positions(q, *chain, axes, p_out[:, k + 1])
        _record(q_out, v_out, k + 1, q, v)
        bar.update(batch / steps)


def _record(q_out: np.ndarray | None, v_out: np.ndarray | None, sample: int, q: np.ndarray, v: np.ndarray) -> None:
    """Keep the batch's joints at ``sample`` where the caller asked for them (``record_q``, ``record_v``)."""
    if q_out is not None:
        q_out[:, sample] = q
    if v_out is not None:
        v_out[:, sample] = v


def _forward_dynamics(arm: Arm, tau: np.ndarray, choice: ThreadChoice,
                      dynamics: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``aba(q, v)``: the batch's accelerations under the torque ``tau`` ``(K, n)`` as it is at the
    call (the loops update it in place), on the threads ``choice`` picks.
    """
    batch = tau.shape[0]
    if dynamics == "compiled":
        out = np.empty((batch, arm.n))

        def aba(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
            threads = choice.next()
            start = time.perf_counter()
            aba_batch(arm.dynamics, qq, vv, tau, out, threads)
            choice.record(threads, time.perf_counter() - start)
            return out
        return aba
    acc = np.empty((arm.n, batch), order="F")  # abaInParallel's layout: one column per trial
    pool, continuous = arm.pool, arm.model.nq != arm.n

    def aba_pinocchio(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        # (K, n) C-ordered arrays are (n, K) Fortran-ordered once transposed: no copies
        threads = choice.next()
        start = time.perf_counter()
        pin.abaInParallel(threads, pool, (arm.pin_q(qq) if continuous else qq).T, vv.T, tau.T, acc)
        choice.record(threads, time.perf_counter() - start)
        return acc.T
    return aba_pinocchio


def _integrate_closed_loop(arm: Arm, trajectory: Trajectory, law: FeedbackLaw, w: np.ndarray,
                           scaled: np.ndarray | None, hold: int,
                           integrator: str, substeps: int, bar: tqdm, diverged: np.ndarray, saturated: np.ndarray,
                           p_out: np.ndarray, q_out: np.ndarray | None, v_out: np.ndarray | None,
                           dynamics: str) -> None:
    """`_integrate` under a feedback law: at the start of every control period the law commands
    each trial's torque from its state measured ``law.delay_steps`` periods before (a ring of
    past states), held over the period like the noise.
    """
    batch = w.shape[1]
    dt = trajectory.dt
    axes = np.array(arm.axes_index, dtype=np.int64)
    chain = arm.chain.arrays
    q = np.repeat(trajectory.q[:1], batch, axis=0)
    v = np.repeat(trajectory.v[:1], batch, axis=0)
    ring = law.delay_steps + 1
    seen_q = np.repeat(q[None], ring, axis=0)  # slot k % ring holds x_k; before the start, x_0
    seen_v = np.repeat(v[None], ring, axis=0)
    tau = np.empty((batch, arm.n))
    work = np.empty((batch, arm.n))
    choice = ThreadChoice(arm.num_threads)
    aba = _forward_dynamics(arm, tau, choice, dynamics)
    steps = trajectory.n_samples - 1
    tip_positions(q, *chain, axes, p_out[:, 0])
    _record(q_out, v_out, 0, q, v)
    h = dt / substeps
    if law.kind_code == COMPUTED_TORQUE and ring == 1 and not law.saturate and integrator == "euler" \
            and substeps == 1 and dynamics == "compiled" and scaled is None:
        _computed_torque_loop(arm, trajectory, law, w, hold, choice, bar, diverged, p_out, q_out, v_out, q, v)
        return
    for k in range(steps):
        seen = (k - law.delay_steps) % ring
        law.command(arm, trajectory, k, seen_q[seen] if ring > 1 else q, seen_v[seen] if ring > 1 else v,
                    w[k // hold], tau, saturated, work, choice.best, None if scaled is None else scaled[k // hold])
        if integrator == "euler":
            for _ in range(substeps - 1):
                euler_step_inplace(q, v, aba(q, v), h)
            euler_flag_tips(q, v, aba(q, v), h, chain, axes, p_out[:, k + 1], k + 1, diverged)
        else:
            for _ in range(substeps):
                q, v = rk4_step(q, v, h, lambda _, qq, vv: aba(qq, vv).copy())
            flag_divergence(q, v, h, k + 1, diverged)
            tip_positions(q, *chain, axes, p_out[:, k + 1])
        if ring > 1:  # the delayed measurements: slot k % ring holds x_k
            seen_q[(k + 1) % ring] = q
            seen_v[(k + 1) % ring] = v
        _record(q_out, v_out, k + 1, q, v)
        bar.update(batch / steps)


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
