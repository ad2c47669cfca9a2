"""The step loops of the Monte Carlo: one chunk of trials integrated over the whole horizon,
the torque played back (`integrate`) or commanded by a feedback law every control period
(`integrate_closed_loop`), recording end points and flagging diverged trials as they go.
`sfcore.simulation.monte_carlo` draws the noise and hands each chunk to one of them.

The default playback (Euler, the compiled ABA) runs the whole horizon in one compiled call per
block of trials (`horizon_rows`): no Python per step, and threads take blocks from a queue, so
no thread waits for another at any step (a per-step barrier is what a busy core stalls). Each
trial is integrated alone by the same compiled code whatever the block or thread that runs it:
the numbers do not depend on the thread count or the block size. A law without a delay runs the
same way (`sfcore.closed_loop_horizon`); `integrate_closed_loop`'s per-step loop is its reference
and runs the rest (a delay, RK4, substeps, Pinocchio's dynamics).
"""

from __future__ import annotations

import concurrent.futures
import time
from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin
from tqdm import tqdm

from .aba_lanes import aba_batch, aba_lanes_turned
from .batched import ThreadChoice
from .feedback import FeedbackLaw
from .integration import euler_advance, euler_flag_tips, euler_step_inplace, flag_divergence, rk4_step
from .kinematics import joint_sincos, tip_positions, tip_positions_turned
from .lanes import packed
from .model import Arm
from .threads import usable_threads
from .trajectory import Trajectory

#: Trials in one block of the whole-horizon playback: enough to amortise a call (~20 us), few
#: enough that every thread gets several blocks of a 1000-trial chunk (UR5: ~25 ms a block).
HORIZON_BLOCK = 64


@numba.njit(cache=True, nogil=True)
def record_rows(q_out: np.ndarray, v_out: np.ndarray, sample: int, q: np.ndarray,
                 v: np.ndarray) -> None:  # pragma: no cover - compiled
    """`_record` inside compiled code: an output without rows is not kept."""
    if q_out.shape[0]:
        q_out[:, sample] = q
    if v_out.shape[0]:
        v_out[:, sample] = v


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

    run_blocks(run, batch, block, threads, bar, first_trial)


def run_blocks(run: Callable[[int, int], None], batch: int, block: int, threads: int, bar: tqdm,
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
