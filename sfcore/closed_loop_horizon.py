"""The closed loop's Monte Carlo over the whole horizon: a feedback law without a delay (computed
torque, PD, LQR, feed-forward with saturation; saturating or not; constant or signal-dependent
noise) run for one block of 64 trials per compiled call, the blocks from a queue on the arm's
threads, each drawing its own noise in its thread: no Python per step and no chunk-wide noise
array. The law's command is the per-step loop's own compiled code (`sfcore.feedback.command_rows`,
`sfcore.stepping.integrate_closed_loop` is the reference), so the trials are that loop's to the
bit, whatever the block or thread that runs them. `sfcore.monte_carlo` takes this path whenever
`whole_horizon_law` holds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numba
import numpy as np
from tqdm import tqdm

from .aba_lanes import aba_lanes_turned
from .feedback import COMPUTED_TORQUE, FeedbackLaw, command_rows
from .integration import euler_step_inplace, flag_divergence
from .kinematics import joint_sincos, tip_positions_turned
from .lanes import packed
from .model import Arm
from .stepping import HORIZON_BLOCK, record_rows, run_blocks
from .threads import usable_threads
from .trajectory import Trajectory

#: ``draw(first, last)``: the noise of a chunk's trials ``first .. last - 1``, trial-major, as
#: ``(floor draws (K, periods, n), floor std (n,), command draws (K, periods, n), command share
#: (n,))``: the noise is ``std * floor draws`` plus, for a signal-dependent model, ``|command| *
#: share * command draws``; each block of trials draws its own in the thread that integrates it.
NoiseBlocks = Callable[[int, int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]

NO_DRAWS = np.zeros((1, 1, 1))  # the kernels' placeholder for "no signal-dependent noise"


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

    run_blocks(run, p_out.shape[0], block, usable_threads(arm.num_threads), bar, first_trial)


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
    q, v, sines, cosines = _start_rows(q0, v0, count, chain, axes, p_out, q_out, v_out)
    tau, acc, work = np.empty((count, n)), np.empty((count, n)), np.empty((count, n))
    noise, scaled = np.empty((count, n)), np.zeros((count, n))
    rot, trans, rev, idx, inertias, armature, base = dynamics
    for k in range(q_ref.shape[0] - 1):
        _period_noise(floor, std, k // hold, noise)
        if signal:
            _period_noise(command, share, k // hold, scaled)
        row = k if kind_code == COMPUTED_TORQUE else 0
        command_rows(kind_code, q, v, gains[k], kp, kd, q_ref[k], v_ref[k], a_ref[k], tau_id[row], tau_ff[k], noise,
                     limits, saturate, tau, saturated, work, scaled, signal, rot, trans, rev, idx, inertias,
                     armature, base)
        aba_lanes_turned(q, v, tau, acc, 0, count, sines, cosines, rot, trans, rev, idx, inertias, armature, base)
        _advance_rows(q, v, acc, h, k + 1, chain, axes, sines, cosines, p_out, diverged, q_out, v_out)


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
    q, v, sines, cosines = _start_rows(q0, v0, count, chain, axes, p_out, q_out, v_out)
    still = np.zeros((count, n))
    wanted, delta, response = np.empty((count, n)), np.empty((count, n)), np.empty((count, n))
    noise = np.empty((count, n))
    rot, trans, rev, idx, inertias, armature, base = inertial
    for k in range(q_ref.shape[0] - 1):
        _period_noise(floor, std, k // hold, noise)
        _computed_torque_terms(q, v, kp, kd, q_ref[k], v_ref[k], a_ref[k], tau_ff[k], tau_id[k], noise,
                               wanted, delta)
        aba_lanes_turned(q, still, delta, response, 0, count, sines, cosines, rot, trans, rev, idx, inertias,
                         armature, base)
        for r in range(count):
            for i in range(n):
                response[r, i] += wanted[r, i]
        _advance_rows(q, v, response, h, k + 1, chain, axes, sines, cosines, p_out, diverged, q_out, v_out)


@numba.njit(cache=True, nogil=True, inline="always")
def _start_rows(q0: np.ndarray, v0: np.ndarray, count: int, chain: tuple, axes: np.ndarray, p_out: np.ndarray,
                q_out: np.ndarray, v_out: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                               np.ndarray]:  # pragma: no cover - compiled
    """``count`` trials at the start state: ``q, v (K, n)``, their joints' sines and cosines
    ``(joints, K)``, the first end points and joints recorded.
    """
    n = q0.shape[0]
    q, v = np.empty((count, n)), np.empty((count, n))
    for r in range(count):
        for i in range(n):
            q[r, i], v[r, i] = q0[i], v0[i]
    rotations, translations, revolute, index, tip = chain
    sines, cosines = np.empty((rotations.shape[0], count)), np.empty((rotations.shape[0], count))
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, 0])
    record_rows(q_out, v_out, 0, q, v)
    return q, v, sines, cosines


@numba.njit(cache=True, nogil=True, inline="always")
def _period_noise(draws: np.ndarray, scale: np.ndarray, period: int,
                  out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out = draws[:, period] * scale`` per row: a period's noise from trial-major draws."""
    for r in range(out.shape[0]):
        for i in range(out.shape[1]):
            out[r, i] = draws[r, period, i] * scale[i]


@numba.njit(cache=True, nogil=True, inline="always")
def _advance_rows(q: np.ndarray, v: np.ndarray, acc: np.ndarray, h: float, sample: int, chain: tuple,
                  axes: np.ndarray, sines: np.ndarray, cosines: np.ndarray, p_out: np.ndarray, diverged: np.ndarray,
                  q_out: np.ndarray, v_out: np.ndarray) -> None:  # pragma: no cover - compiled
    """The Euler step to ``sample``, its divergence flagged, the joints' sines and cosines for the
    end points and the next ABA, the end points and joints recorded.
    """
    rotations, translations, revolute, index, tip = chain
    euler_step_inplace(q, v, acc, h)
    flag_divergence(q, v, h, sample, diverged)
    joint_sincos(q, index, sines, cosines)
    tip_positions_turned(q, sines, cosines, rotations, translations, revolute, index, tip, axes, p_out[:, sample])
    record_rows(q_out, v_out, sample, q, v)


@numba.njit(cache=True, nogil=True)
def _computed_torque_terms(q: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray,
                           v_ref: np.ndarray, a_ref: np.ndarray, tau_ff: np.ndarray, tau_id: np.ndarray,
                           noise: np.ndarray, wanted: np.ndarray, delta: np.ndarray) -> None:  # pragma: no cover
    """``a* = a_ref + K_p (q_ref - q) + K_d (v_ref - v)`` and ``δ = τ_ff - τ_id + w`` per row."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            wanted[k, i] = a_ref[i] + kp[i] * (q_ref[i] - q[k, i]) + kd[i] * (v_ref[i] - v[k, i])
            delta[k, i] = tau_ff[i] - tau_id[i] + noise[k, i]
