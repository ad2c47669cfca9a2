"""A controller compiled for one trajectory: the arrays and compiled kernels that command every
trial's torque inside the Monte Carlo loop, and the law's linearisation for the prediction.

`sfcore.control` builds these (`Controller.law`); `sfcore.monte_carlo` calls
`FeedbackLaw.command` once per control period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from .inverse_dynamics import rnea_lane_rows
from .lanes import packed
from .model import Arm
from .threads import run_rows
from .trajectory import Trajectory

#: The compiled laws: no feedback, linear state feedback (PD, LQR), computed torque (an RNEA).
NO_FEEDBACK, LINEAR, COMPUTED_TORQUE = 0, 1, 2
_NO_SCALE = np.zeros((1, 1))  # the kernels' placeholder for "no signal-dependent noise"


@dataclass(frozen=True, eq=False)
class FeedbackLaw:
    """A controller compiled for one trajectory on one arm.

    Attributes:
        controller: The `sfcore.control.Controller` it came from.
        gains: The linearised feedback ``K_j`` with ``δu = -K_j δx_j``, shape ``(T - 1, n, 2n)``
            [N m/rad, N m s/rad] (zero for `FeedForward`).
        delay_steps: Feedback delay ``d`` in control periods.
        limits: Effort limits, shape ``(n,)`` [N m or N] (inf where the URDF gives none or 0).
        saturate: Clip the command at ``limits``.
        kind_code: Which compiled law the Monte Carlo runs (none, linear, computed torque).
        kp: Computed torque's ``ω²`` per joint, shape ``(n,)`` [1/s^2] (zeros otherwise).
        kd: Computed torque's ``2 ζ ω``, shape ``(n,)`` [1/s].
        tau_id: Computed torque's RNEA on the nominal, shape ``(T, n)`` [N m], subtracted so
            that the nominal gets exactly ``tau_ff``; ``(0, n)`` for the other kinds, and for a
            law compiled for the prediction (``Controller.law(..., reference_torque=False)``).
    """

    controller: Any
    gains: np.ndarray
    delay_steps: int
    limits: np.ndarray
    saturate: bool
    kind_code: int
    kp: np.ndarray
    kd: np.ndarray
    tau_id: np.ndarray

    @property
    def has_feedback(self) -> bool:
        """False for the feed-forward law."""
        return self.kind_code != NO_FEEDBACK

    def command(self, arm: Arm, trajectory: Trajectory, k: int, q_seen: np.ndarray, v_seen: np.ndarray,
                noise: np.ndarray, tau: np.ndarray, saturated: np.ndarray, work: np.ndarray,
                threads: int = 1, scaled: np.ndarray | None = None) -> None:
        """The torque of every trial for step ``k``, in place (no validation: the loop's own arrays).

        Args:
            arm: The arm.
            trajectory: The nominal.
            k: Control step.
            q_seen: The measured postures ``q_{k-d}`` (the nominal start for ``k < d``), ``(K, n)``.
            v_seen: The measured velocities, ``(K, n)``.
            noise: Torque noise of the step, ``(K, n)`` [N m].
            tau: Commanded torque plus noise, ``(K, n)``, written.
            saturated: Per trial, control periods with a clipped joint so far, ``(K,)``, updated.
            work: Scratch, ``(K, n)``.
            threads: Threads for computed torque's RNEA.
            scaled: Signal-dependent noise's ``c ε1`` of the step, ``(K, n)``: each trial then
                also gets ``|command| c ε1`` (`sfcore.noise.SignalDependentNoise`); None: none.
        """
        signal = scaled is not None
        scaled = _NO_SCALE if scaled is None else scaled
        j = k - self.delay_steps
        if j < 0 or self.kind_code == NO_FEEDBACK:
            _no_feedback(trajectory.tau[k], noise, self.limits, self.saturate, tau, saturated, scaled, signal)
        elif self.kind_code == LINEAR:
            _linear_command(q_seen, v_seen, self.gains[j], trajectory.q[j], trajectory.v[j], trajectory.tau[k], noise,
                            self.limits, self.saturate, tau, saturated, scaled, signal)
        else:
            states = (q_seen, v_seen, self.kp, self.kd, trajectory.q[j], trajectory.v[j], trajectory.a[j],
                      self.tau_id[j], trajectory.tau[k], noise, self.limits, self.saturate, tau, saturated, work,
                      scaled, signal)
            run_rows(_computed_torque_rows, _computed_torque_parallel, states, q_seen.shape[0], arm.dynamics.arrays,
                     threads)


@numba.njit(cache=True, nogil=True)
def _no_feedback(tau_ff: np.ndarray, noise: np.ndarray, limits: np.ndarray, saturate: bool, tau: np.ndarray,
                 saturated: np.ndarray, scaled: np.ndarray, signal: bool) -> None:  # pragma: no cover - compiled
    """``tau = clip(tau_ff) + noise``."""
    zero = np.zeros(tau_ff.shape[0])
    for k in range(noise.shape[0]):
        _finish_row(k, tau_ff, zero, noise, limits, saturate, tau, saturated, scaled, signal)


@numba.njit(cache=True, nogil=True)
def _linear_command(q: np.ndarray, v: np.ndarray, gain: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                    tau_ff: np.ndarray, noise: np.ndarray, limits: np.ndarray, saturate: bool, tau: np.ndarray,
                    saturated: np.ndarray, scaled: np.ndarray, signal: bool) -> None:  # pragma: no cover - compiled
    """``tau = clip(tau_ff - K (x - x_ref)) + noise`` for every row, ``K`` ``(n, 2n)``."""
    n = q.shape[1]
    u = np.empty(n)
    for k in range(q.shape[0]):
        for i in range(n):
            total = 0.0
            for j in range(n):
                total -= gain[i, j] * (q[k, j] - q_ref[j]) + gain[i, n + j] * (v[k, j] - v_ref[j])
            u[i] = total
        _finish_row(k, tau_ff, u, noise, limits, saturate, tau, saturated, scaled, signal)


@packed  # the lane RNEA inside
@numba.njit(cache=True, nogil=True)
def _computed_torque_rows(q: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray,
                          v_ref: np.ndarray, a_ref: np.ndarray, tau_id: np.ndarray, tau_ff: np.ndarray,
                          noise: np.ndarray, limits: np.ndarray, saturate: bool, tau: np.ndarray,
                          saturated: np.ndarray, work: np.ndarray, scaled: np.ndarray, signal: bool, first: int,
                          last: int, rotations: np.ndarray,
                          translations: np.ndarray, revolute: np.ndarray, index: np.ndarray, inertias: np.ndarray,
                          armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    """``tau = clip(tau_ff + RNEA(q, v, a_ref + K_p e + K_d ė) - tau_id) + noise`` for rows
    ``first .. last - 1``; ``work`` ``(K, n)`` holds the reference accelerations.
    """
    n = q.shape[1]
    for k in range(first, last):
        for i in range(n):
            work[k, i] = a_ref[i] + kp[i] * (q_ref[i] - q[k, i]) + kd[i] * (v_ref[i] - v[k, i])
    # RNEA's torques go into tau, then become the command row by row
    rnea_lane_rows(q, v, work, tau, first, last, rotations, translations, revolute, index, inertias, armature, base)
    u = np.empty(n)
    for k in range(first, last):
        for i in range(n):
            u[i] = tau[k, i] - tau_id[i]
        _finish_row(k, tau_ff, u, noise, limits, saturate, tau, saturated, scaled, signal)


@packed
@numba.njit(cache=True, parallel=True)
def _computed_torque_parallel(q: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray,
                              v_ref: np.ndarray, a_ref: np.ndarray, tau_id: np.ndarray, tau_ff: np.ndarray,
                              noise: np.ndarray, limits: np.ndarray, saturate: bool, tau: np.ndarray,
                              saturated: np.ndarray, work: np.ndarray, scaled: np.ndarray, signal: bool, blocks: int,
                              rotations: np.ndarray,
                              translations: np.ndarray, revolute: np.ndarray, index: np.ndarray, inertias: np.ndarray,
                              armature: np.ndarray, base: np.ndarray) -> None:  # pragma: no cover - compiled
    count = q.shape[0]
    for block in numba.prange(blocks):
        _computed_torque_rows(q, v, kp, kd, q_ref, v_ref, a_ref, tau_id, tau_ff, noise, limits, saturate, tau,
                              saturated, work, scaled, signal, block * count // blocks, (block + 1) * count // blocks,
                              rotations, translations, revolute, index, inertias, armature, base)


@packed  # the lane RNEA inside
@numba.njit(cache=True, nogil=True)
def command_rows(kind_code: int, q: np.ndarray, v: np.ndarray, gain: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                 q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray, tau_id: np.ndarray, tau_ff: np.ndarray,
                 noise: np.ndarray, limits: np.ndarray, saturate: bool, tau: np.ndarray, saturated: np.ndarray,
                 work: np.ndarray, scaled: np.ndarray, signal: bool, rotations: np.ndarray, translations: np.ndarray,
                 revolute: np.ndarray, index: np.ndarray, inertias: np.ndarray, armature: np.ndarray,
                 base: np.ndarray) -> None:  # pragma: no cover - compiled
    """`FeedbackLaw.command` without delay inside compiled code, for every row of one block: the
    same kernels, so the same numbers (the closed loop's whole-horizon playback,
    `sfcore.closed_loop_horizon`). ``gain`` is ``K_k`` ``(n, 2n)``; the references and ``tau_id`` are step
    ``k``'s rows.
    """
    if kind_code == NO_FEEDBACK:
        _no_feedback(tau_ff, noise, limits, saturate, tau, saturated, scaled, signal)
    elif kind_code == LINEAR:
        _linear_command(q, v, gain, q_ref, v_ref, tau_ff, noise, limits, saturate, tau, saturated, scaled, signal)
    else:
        _computed_torque_rows(q, v, kp, kd, q_ref, v_ref, a_ref, tau_id, tau_ff, noise, limits, saturate, tau,
                              saturated, work, scaled, signal, 0, q.shape[0], rotations, translations, revolute,
                              index, inertias, armature, base)


@numba.njit(cache=True, nogil=True, inline="always")
def _finish_row(k: int, tau_ff: np.ndarray, u: np.ndarray, noise: np.ndarray, limits: np.ndarray, saturate: bool,
                tau: np.ndarray, saturated: np.ndarray, scaled: np.ndarray,
                signal: bool) -> None:  # pragma: no cover - compiled
    """Row ``k``: ``tau = clip(tau_ff + u) + noise`` (``+ |clip(...)| c ε1`` with ``signal``),
    counting a clipped row.
    """
    clipped = False
    for i in range(u.shape[0]):
        command = tau_ff[i] + u[i]
        if saturate:
            if command > limits[i]:
                command = limits[i]
                clipped = True
            elif command < -limits[i]:
                command = -limits[i]
                clipped = True
        tau[k, i] = command + noise[k, i] + (abs(command) * scaled[k, i] if signal else 0.0)
    if clipped:
        saturated[k] += 1
