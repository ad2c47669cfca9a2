"""The step loops of the Monte Carlo: one chunk of trials integrated over the whole horizon,
the torque played back (`integrate`) or commanded by a feedback law every control period
(`integrate_closed_loop`), recording end points and flagging diverged trials as they go.
`sfcore.simulation.monte_carlo` draws the noise and hands each chunk to one of them.

The default playback (Euler, the compiled ABA) runs the whole horizon in one compiled call per
block of trials (`horizon_rows`): no Python per step, and threads take blocks from a queue, so
no thread waits for another at any step (a per-step barrier is what a busy core stalls). Each
trial is integrated alone by the same compiled code whatever the block or thread that runs it:
the numbers do not depend on the thread count or the block size.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import time
from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin
from tqdm import tqdm

from .aba_lanes import aba_batch, aba_lanes_turned
from .batched import ThreadChoice
from .feedback import COMPUTED_TORQUE, FeedbackLaw, command_rows
from .integration import euler_advance, euler_flag_tips, euler_step_inplace, flag_divergence, rk4_step
from .kinematics import joint_sincos, tip_positions, tip_positions_turned
from .lanes import packed
from .model import Arm
from .threads import usable_threads
from .trajectory import Trajectory

#: Trials in one block of the whole-horizon playback: enough to amortise a call (~20 us), few
#: enough that every thread gets several blocks of a 1000-trial chunk (UR5: ~25 ms a block).
HORIZON_BLOCK = 64


#: ``draw(first, last)``: the noise of a chunk's trials ``first .. last - 1``, trial-major, as
#: ``(floor draws (K, periods, n), floor std (n,), command draws (K, periods, n), command share
#: (n,))``: the noise is ``std * floor draws`` plus, for a signal-dependent model, ``|command| *
#: share * command draws``; each block of trials draws its own in the thread that integrates it.
NoiseBlocks = Callable[[int, int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]

NO_DRAWS = np.zeros((1, 1, 1))  # the kernels' placeholder for "no signal-dependent noise"


def chunk_draws(w: np.ndarray, scaled: np.ndarray | None = None) -> NoiseBlocks:
    """`NoiseBlocks` over a chunk's noise already drawn, ``w`` and ``scaled`` ``(periods, K, n)``."""
    ones = np.ones(w.shape[2])

    def draw(first: int, last: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        command = NO_DRAWS if scaled is None else np.ascontiguousarray(scaled[:, first:last].transpose(1, 0, 2))
        return np.ascontiguousarray(w[:, first:last].transpose(1, 0, 2)), ones, command, ones
    return draw


def whole_horizon_law(law: FeedbackLaw, integrator: str, substeps: int, dynamics: str) -> bool:
    """Whether a closed-loop chunk takes `integrate_closed_loop_horizon` (no delay, one Euler step
    per control period on the compiled ABA) rather than the per-step loop of `integrate_closed_loop`.
    """
    return law.delay_steps == 0 and integrator == "euler" and substeps == 1 and dynamics == "compiled"


def integrate_closed_loop_horizon(arm: Arm, trajectory: Trajectory, law: FeedbackLaw, draws: NoiseBlocks,
                                  signal: bool, hold: int, bar: tqdm, diverged: np.ndarray, saturated: np.ndarray,
                                  p_out: np.ndarray, q_out: np.ndarray | None, v_out: np.ndarray | None,
                                  block: int = HORIZON_BLOCK, first_trial: int = 0) -> None:
    """`integrate_closed_loop` for a law without delay (`whole_horizon_law`), the whole horizon in
    one compiled call per block of ``block`` trials, blocks from a queue on the arm's threads, each
    drawing its own noise (`NoiseBlocks`): no chunk-wide noise array, no Python per step, and the
    per-step loop's numbers to the bit (the same command and dynamics kernels; tested).
    Computed torque without saturation or signal-dependent noise takes `_computed_torque_rows`
    (one ABA a step instead of an RNEA and an ABA); every other law `_law_rows`. Blocks start at
    trials (``first_trial`` + row) that are multiples of ``block``, as the noise's streams do.
    """
    constants = (trajectory.q[0].copy(), trajectory.v[0].copy())
    nothing = np.empty((0, 0, 0))  # no joint history asked for
    chain, axes = arm.chain.arrays, np.array(arm.axes_index, dtype=np.int64)
    if law.kind_code == COMPUTED_TORQUE and not law.saturate and not signal:
        inertial = dataclasses.replace(arm.dynamics, base_acceleration=np.zeros(6))
        rest: tuple = (hold, law.kp, law.kd, trajectory.q, trajectory.v, trajectory.a, trajectory.tau, law.tau_id,
                       trajectory.dt, inertial.arrays, chain, axes)

        def run(first: int, last: int) -> None:
            floor, std, _, _ = draws(first, last)
            _computed_torque_rows(*constants, floor, std, *rest, p_out[first:last], diverged[first:last],
                                  nothing if q_out is None else q_out[first:last],
                                  nothing if v_out is None else v_out[first:last])
    else:
        tau_id = law.tau_id if law.tau_id.shape[0] else np.zeros((1, arm.n))
        terms = (hold, law.kind_code, law.gains, law.kp, law.kd, trajectory.q, trajectory.v, trajectory.a, tau_id,
                 trajectory.tau, law.limits, bool(law.saturate), trajectory.dt, arm.dynamics.arrays, chain, axes)

        def run(first: int, last: int) -> None:
            floor, std, command, share = draws(first, last)
            _law_rows(*constants, floor, std, command, share, signal, *terms, p_out[first:last], diverged[first:last],
                      saturated[first:last], nothing if q_out is None else q_out[first:last],
                      nothing if v_out is None else v_out[first:last])

    _run_blocks(run, p_out.shape[0], block, usable_threads(arm.num_threads), bar, first_trial)


@packed  # the lane ABA and RNEA inside
@numba.njit(cache=True, nogil=True)
def _law_rows(q0: np.ndarray, v0: np.ndarray, floor: np.ndarray, std: np.ndarray, command: np.ndarray,
              share: np.ndarray, signal: bool, hold: int, kind_code: int, gains: np.ndarray, kp: np.ndarray,
              kd: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray, tau_id: np.ndarray,
              tau_ff: np.ndarray, limits: np.ndarray, saturate: bool, h: float, dynamics: tuple, chain: tuple,
              axes: np.ndarray, p_out: np.ndarray, diverged: np.ndarray, saturated: np.ndarray, q_out: np.ndarray,
              v_out: np.ndarray) -> None:  # pragma: no cover - compiled
    """`integrate_closed_loop_horizon`'s whole horizon for one block of trials: per step the
    noise ``std * floor`` (and ``share * command``) of its period, the law's command
    (`sfcore.feedback.command_rows`: clipped at ``limits`` with ``saturate``, the clipped periods
    counted), the ABA eight trials at a time, the Euler step, divergence and end points; the
    joints' sines and cosines computed once a state for the end point and the next ABA.
    """
    count, n = floor.shape[0], q0.shape[0]
    q, v = np.empty((count, n)), np.empty((count, n))
    tau, acc, work = np.empty((count, n)), np.empty((count, n)), np.empty((count, n))
    noise, scaled = np.empty((count, n)), np.zeros((count, n))
    for r in range(count):
        for i in range(n):
            q[r, i], v[r, i] = q0[i], v0[i]
    rotations, translations, revolute, index, tip = chain
    rot, trans, rev, idx, inertias, armature, base = dynamics
    sines, cosines = np.empty((rotations.shape[0], count)), np.empty((rotations.shape[0], count))
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, 0])
    _record_rows(q_out, v_out, 0, q, v)
    for k in range(q_ref.shape[0] - 1):
        period = k // hold
        for r in range(count):
            for i in range(n):
                noise[r, i] = floor[r, period, i] * std[i]
                if signal:
                    scaled[r, i] = command[r, period, i] * share[i]
        row = k if kind_code == COMPUTED_TORQUE else 0
        command_rows(kind_code, q, v, gains[k], kp, kd, q_ref[k], v_ref[k], a_ref[k], tau_id[row], tau_ff[k], noise,
                     limits, saturate, tau, saturated, work, scaled, signal, rot, trans, rev, idx, inertias,
                     armature, base)
        aba_lanes_turned(q, v, tau, acc, 0, count, sines, cosines, rot, trans, rev, idx, inertias, armature, base)
        euler_step_inplace(q, v, acc, h)
        flag_divergence(q, v, h, k + 1, diverged)
        joint_sincos(q, index, sines, cosines)
        tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, k + 1])
        _record_rows(q_out, v_out, k + 1, q, v)


@packed
@numba.njit(cache=True, nogil=True)
def _computed_torque_rows(q0: np.ndarray, v0: np.ndarray, floor: np.ndarray, std: np.ndarray, hold: int,
                          kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray,
                          tau_ff: np.ndarray, tau_id: np.ndarray, h: float, inertial: tuple, chain: tuple,
                          axes: np.ndarray, p_out: np.ndarray, diverged: np.ndarray, q_out: np.ndarray,
                          v_out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Computed torque without delay or saturation for one block of trials, one Euler step per
    period at the cost of one ABA: with ``τ = RNEA(q, v, a*) + δ`` the arm's acceleration is
    exactly ``a* + M(q)⁻¹ δ``, and ``M⁻¹ δ`` is the ABA at zero velocity without gravity
    (``inertial``). ``a* = a_ref + K_p e + K_d ė``, ``δ = τ_ff - RNEA(q_ref, v_ref, a_ref) + w``,
    ``w = std * floor`` (trial-major draws, ``(K, periods, n)``). The same closed loop as the
    RNEA-then-ABA path (tested to 1e-12 m), in half the work. Per step `_computed_torque_terms`,
    the ABA eight trials at a time, the Euler step, divergence and end points, the joints' sines
    and cosines computed once a state; the joints into ``q_out`` and ``v_out`` ``(K, T, n)`` unless
    they have no rows.
    """
    count, n = floor.shape[0], q0.shape[0]
    q, v, still = np.empty((count, n)), np.empty((count, n)), np.zeros((count, n))
    wanted, delta, response = np.empty((count, n)), np.empty((count, n)), np.empty((count, n))
    noise = np.empty((count, n))
    for r in range(count):
        for i in range(n):
            q[r, i], v[r, i] = q0[i], v0[i]
    rotations, translations, revolute, index, tip = chain
    rot, trans, rev, idx, inertias, armature, base = inertial
    sines, cosines = np.empty((rotations.shape[0], count)), np.empty((rotations.shape[0], count))
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, 0])
    _record_rows(q_out, v_out, 0, q, v)
    for k in range(q_ref.shape[0] - 1):
        period = k // hold
        for r in range(count):
            for i in range(n):
                noise[r, i] = floor[r, period, i] * std[i]
        _computed_torque_terms(q, v, kp, kd, q_ref[k], v_ref[k], a_ref[k], tau_ff[k], tau_id[k], noise,
                               wanted, delta)
        aba_lanes_turned(q, still, delta, response, 0, count, sines, cosines, rot, trans, rev, idx, inertias,
                         armature, base)
        for r in range(count):
            for i in range(n):
                response[r, i] += wanted[r, i]
        euler_step_inplace(q, v, response, h)
        flag_divergence(q, v, h, k + 1, diverged)
        joint_sincos(q, index, sines, cosines)
        tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, k + 1])
        _record_rows(q_out, v_out, k + 1, q, v)


@numba.njit(cache=True, nogil=True)
def _record_rows(q_out: np.ndarray, v_out: np.ndarray, sample: int, q: np.ndarray,
                 v: np.ndarray) -> None:  # pragma: no cover - compiled
    """`_record` inside compiled code: an output without rows is not kept."""
    if q_out.shape[0]:
        q_out[:, sample] = q
    if v_out.shape[0]:
        v_out[:, sample] = v


@numba.njit(cache=True, nogil=True)
def _computed_torque_terms(q: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray,
                           v_ref: np.ndarray, a_ref: np.ndarray, tau_ff: np.ndarray, tau_id: np.ndarray,
                           noise: np.ndarray, wanted: np.ndarray, delta: np.ndarray) -> None:  # pragma: no cover
    """``a* = a_ref + K_p (q_ref - q) + K_d (v_ref - v)`` and ``δ = τ_ff - τ_id + w`` per row."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            wanted[k, i] = a_ref[i] + kp[i] * (q_ref[i] - q[k, i]) + kd[i] * (v_ref[i] - v[k, i])
            delta[k, i] = tau_ff[i] - tau_id[i] + noise[k, i]


@packed  # the lane ABA inside
@numba.njit(cache=True, nogil=True)
def horizon_rows(first: int, last: int, q0: np.ndarray, v0: np.ndarray, w: np.ndarray, std: np.ndarray, hold: int,
                 tau_nominal: np.ndarray, h: float, substeps: int, dynamics: tuple, chain: tuple, axes: np.ndarray,
                 p_out: np.ndarray, diverged: np.ndarray) -> None:  # pragma: no cover - compiled
    """The Euler playback of trials ``first .. last - 1`` over the whole horizon in one call:
    ``substeps`` steps of ``h`` per control period, the torque ``tau_nominal[k] + std w[:, k // hold]``
    (``w`` trial-major, ``(K, periods, n)``: a noise block as it is drawn),
    divergence flagged, the end points into ``p_out[first:last]`` ``(K, T, m)``. The loop body
    is `integrate`'s per-step one (the ABA eight trials at a time, `sfcore.aba_lanes`, then
    `sfcore.integration.euler_advance`'s steps) on a block, each state's joint sines and cosines
    computed once for its end point and the next ABA.
    """
    count = last - first
    n = q0.shape[0]
    q = np.empty((count, n))
    v = np.empty((count, n))
    tau = np.empty((count, n))
    acc = np.empty((count, n))
    for k in range(count):
        for i in range(n):
            q[k, i] = q0[i]
            v[k, i] = v0[i]
            tau[k, i] = w[first + k, 0, i] * std[i] + tau_nominal[0, i]
    rotations, translations, revolute, index, tip = chain
    # the joints' sines and cosines once a state: the end points and the next ABA read them
    sines, cosines = np.empty((rotations.shape[0], count)), np.empty((rotations.shape[0], count))
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[first:last, 0])
    flags = diverged[first:last]
    steps = tau_nominal.shape[0] - 1
    rot, trans, rev, idx, inertias, armature, base = dynamics
    for k in range(steps):
        for _ in range(substeps - 1):
            aba_lanes_turned(q, v, tau, acc, 0, count, sines, cosines, rot, trans, rev, idx, inertias, armature,
                             base)
            euler_step_inplace(q, v, acc, h)
            joint_sincos(q, index, sines, cosines)
        aba_lanes_turned(q, v, tau, acc, 0, count, sines, cosines, rot, trans, rev, idx, inertias, armature, base)
        # `sfcore.integration.euler_advance`, the sines and cosines kept for the next step
        euler_step_inplace(q, v, acc, h)
        flag_divergence(q, v, h, k + 1, flags)
        joint_sincos(q, index, sines, cosines)
        tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes,
                             p_out[first:last, k + 1])
        after = min(k + 1, steps - 1)  # the torque of the next step (none after the last)
        noise_next, tau_next = w[first:last, after // hold], tau_nominal[after]
        for r in range(count):
            for i in range(n):
                tau[r, i] = noise_next[r, i] * std[i] + tau_next[i]


def integrate_horizon(arm: Arm, trajectory: Trajectory,
                      w: np.ndarray | Callable[[int, int], tuple[np.ndarray, np.ndarray]],
                      hold: int, substeps: int, bar: tqdm, diverged: np.ndarray, p_out: np.ndarray,
                      threads: int | None = None, block: int = HORIZON_BLOCK, first_trial: int = 0) -> None:
    """`integrate`'s Euler playback on the compiled ABA, the whole horizon one compiled call per
    block of ``block`` trials, blocks spread over ``threads`` threads (None: the arm's) from a
    queue. Writes ``p_out`` ``(K, T, m)`` and ``diverged`` ``(K,)`` in place.

    ``w`` is the chunk's noise ``(periods, K, n)``, or ``w(first, last)`` that draws the noise of
    the chunk's trials ``first .. last - 1`` as ``(draws (K, periods, n), std (n,))``, the noise
    being ``std * draws`` (trial-major, as a generator draws it: no copy, the kernel scales it
    with the same product): then each block draws its own in its thread, while
    the other threads integrate (and no chunk-wide noise array is held). Blocks start at trials
    whose number (``first_trial`` + row) is a multiple of ``block``, as the noise's streams do
    (`sfcore.noise.GaussianNoise.BLOCK`), so that no stream is drawn twice.
    """
    batch = p_out.shape[0]
    threads = usable_threads(arm.num_threads if threads is None else threads)
    constants = (trajectory.q[0].copy(), trajectory.v[0].copy())
    rest = (hold, trajectory.tau, trajectory.dt / substeps, substeps, arm.dynamics.arrays, arm.chain.arrays,
            np.array(arm.axes_index, dtype=np.int64))

    def run(first: int, last: int) -> None:
        # one C-contiguous layout whatever the caller passes: one compiled specialisation (numba's
        # on-disk cache is shared by every process, and fewer specialisations race less)
        if callable(w):
            draws, std = w(first, last)
        else:
            draws, std = w[:, first:last].transpose(1, 0, 2), np.ones(w.shape[2])
        args = (0, last - first, *constants, np.ascontiguousarray(draws), std, *rest, p_out[first:last],
                diverged[first:last])
        horizon_rows(*args)

    _run_blocks(run, batch, block, threads, bar, first_trial)


def _run_blocks(run: Callable[[int, int], None], batch: int, block: int, threads: int, bar: tqdm,
                first_trial: int = 0) -> None:
    """``run(first, last)`` over the blocks of ``batch`` rows, each starting at a row whose trial
    number (``first_trial`` + row) is a multiple of ``block``, on ``threads`` threads from a queue.
    """
    edges = [0, *range(-first_trial % block or block, batch, block), batch]
    blocks = [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:]) if hi > lo]
    if threads == 1 or len(blocks) == 1:
        for first, last in blocks:
            run(first, last)
            bar.update(last - first)
        return
    with concurrent.futures.ThreadPoolExecutor(min(threads, len(blocks))) as pool:
        futures = {pool.submit(run, first, last): last - first for first, last in blocks}
        try:
            for done in concurrent.futures.as_completed(futures):
                done.result()
                bar.update(futures[done])
        finally:  # Ctrl-C: the blocks not started are dropped, the running ones end in milliseconds
            for future in futures:
                future.cancel()


def plays_whole_horizon(integrator: str, dynamics: str, q_out: np.ndarray | None, v_out: np.ndarray | None) -> bool:
    """Whether a feed-forward chunk takes `integrate_horizon` (Euler on the compiled ABA, no joint
    history recorded) rather than the per-step loop of `integrate`.
    """
    return integrator == "euler" and dynamics == "compiled" and q_out is None and v_out is None


def _start(arm: Arm, trajectory: Trajectory, batch: int) -> tuple[np.ndarray, tuple, np.ndarray, np.ndarray]:
    """The per-step loops' output axes, chain arrays, and every trial's start posture and velocity ``(K, n)``."""
    q = np.repeat(trajectory.q[:1], batch, axis=0)
    v = np.repeat(trajectory.v[:1], batch, axis=0)
    return np.array(arm.axes_index, dtype=np.int64), arm.chain.arrays, q, v


def integrate(arm: Arm, trajectory: Trajectory, w: np.ndarray, hold: int, integrator: str, substeps: int,
               bar: tqdm, diverged: np.ndarray, p_out: np.ndarray, q_out: np.ndarray | None,
               v_out: np.ndarray | None, dynamics: str = "compiled") -> None:
    """Integrate one chunk of trials, writing end points ``(K, T, m)`` (and joints) in place.

    The default (Euler on the compiled ABA, no joints recorded) is `integrate_horizon`. Otherwise,
    per control period, one batched ABA call (four for RK4) and one compiled call for everything
    else (Euler update, tip positions, next torque).
    """
    if plays_whole_horizon(integrator, dynamics, q_out, v_out):
        integrate_horizon(arm, trajectory, w, hold, substeps, bar, diverged, p_out)
        return
    batch = w.shape[1]
    dt = trajectory.dt
    axes, chain, q, v = _start(arm, trajectory, batch)
    tau = w[0] + trajectory.tau[0]
    choice = ThreadChoice(arm.num_threads)
    steps = trajectory.n_samples - 1
    tau_nominal = trajectory.tau
    aba = _forward_dynamics(arm, tau, choice, dynamics)
    tip_positions(q, *chain, axes, p_out[:, 0])
    _record(q_out, v_out, 0, q, v)
    h = dt / substeps
    unscaled = np.ones(arm.n)  # w comes scaled
    for k in range(steps):
        if integrator == "euler":
            for _ in range(substeps - 1):
                euler_step_inplace(q, v, aba(q, v), h)
            after = min(k + 1, steps - 1)  # the torque of the next step (none after the last)
            euler_advance(q, v, aba(q, v), h, chain, axes, p_out[:, k + 1], w[after // hold], unscaled,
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


def integrate_closed_loop(arm: Arm, trajectory: Trajectory, law: FeedbackLaw, w: np.ndarray,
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
    axes, chain, q, v = _start(arm, trajectory, batch)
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
        integrate_closed_loop_horizon(arm, trajectory, law, chunk_draws(w), False, hold, bar, diverged, saturated,
                                      p_out, q_out, v_out)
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
