"""The predicted hit probability of the closest approach.

A trial hits when its end point passes within the radius of the ball at *some* time, which the
Monte Carlo measures as the least distance from the ball to the sampled path, taken as straight
between samples (`sfcore.rollouts.closest_approach`). `sfcore.prediction.predicted_hit_probability`
replaces that by a Gaussian across the path at the one sample where the nominal passes the ball.
That holds while the error is small against the path's curvature. Once the error is tens of
millimetres along a path that turns, the cloud at that sample bends along the path, and a
Gaussian no longer describes it. The trials then still pass the ball, only earlier or later.
docs/prediction.md gives the numbers.

`predict_hit` keeps the closest approach and takes the Gaussian where it holds, in the joints:

- **The joint-space error is the linear model's**: the simulator's Euler step linearised along
  the nominal, under the controller's linear law and its delay, the noise held over each
  period (`sfcore.covariance.closed_loop_covariance`). Up to a window around the hit its
  distribution is the propagated Gaussian.
- **Through the window each draw has its own path**: the linear closed loop stepped with its own
  noise draws. So the correlation between the samples is kept, and the timing of the pass with
  it. A signal-dependent part ``c |τ| ε1`` takes each draw's own command ``τ_ff - K x``: the
  multiplicative noise, and its heavy tail, stay in the window.
- **The end point is the nonlinear forward kinematics** of the nominal posture plus the draw's
  error. The error's mean is the simulator's own departure from the nominal: each Euler step of
  the nominal state misses the next sample by a residual (an analytic line's velocity is not the
  Euler step's), which the loop carries. Once the noise is small, that decides the hit. A draw's
  miss is its closest approach over the window, straight between the samples as the Monte Carlo
  measures it.

It neglects the nonlinearity of the dynamics in the error, saturation, and the non-Gaussian part
of the state where the window starts. The window spans five times the spread along the path over
the speed on each side of the hit, widened while more than `EDGE_SHARE` of the draws are closest
at its edge; a path that comes back to the ball after it is not counted. The draws come from a
fixed seed, block by block of `BLOCK` draws: the same numbers on every machine and thread count.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from .arguments import as_vector, nonnegative_int, positive_int, real_number
from .batting import HitRadius, HitRate
from .control import Controller, FeedForward
from .covariance import closed_loop_covariance, closed_loop_mean
from .display import summary
from .exceptions import InvalidInputError
from .fixed_order import psd_root
from .integration import hold_factor
from .kinematics import tip_positions
from .linearization import Linearisation
from .model import Arm
from .noise import NoiseModel, noise_terms
from .trajectory import Trajectory

#: Draws per block: each block's noise is drawn from the one stream ``default_rng(seed)`` in turn.
BLOCK = 512
#: About the most memory a block of draws takes [bytes].
BLOCK_BYTES = 64 * 2**20
#: The shares of hits whose radii `HitPrediction.quantiles` gives.
QUANTILE_SHARES = np.arange(1, 100) / 100.0
#: The window is widened while more than this share of the draws is closest at its edge.
EDGE_SHARE = 0.002


@dataclass(frozen=True, eq=False)
class HitPrediction:
    """The predicted closest approaches of a motion's trials, and what follows from them.

    Attributes:
        miss: Each draw's predicted closest approach to the ball, shape ``(draws,)`` [m].
        hit_sample: The nominal's closest sample to the ball.
        window: The first and last sample of the window the draws are stepped through.
        edge_share: Share of the draws closest at the window's edge (a pass outside it).
        seed: Seed of the draws.
        controller: The controller the prediction includes (`Controller.describe`).
    """

    miss: np.ndarray
    hit_sample: int
    window: tuple[int, int]
    edge_share: float
    seed: int
    controller: str = "feedforward"

    def hit_probability(self, radius: float) -> float:
        """The predicted batting average at a hit radius [m]: the share of draws within it."""
        radius = real_number(radius, "radius", positive=True)
        return float(np.mean(self.miss < radius))

    def hit_rate(self, radius: float) -> HitRate:
        """`hit_probability` with the Wilson interval of its draws (what the draws alone leave open)."""
        return HitRate.from_misses(self.miss, real_number(radius, "radius", positive=True))

    def radius_for(self, share: float = 0.95) -> HitRadius:
        """The radius [m] the predicted trials need for ``share`` of hits (r95 by default), with
        the interval its draws leave open (`sfcore.HitRadius`).
        """
        return HitRadius.from_misses(self.miss, share)

    def __repr__(self) -> str:
        return self.format()

    def format(self) -> str:
        """A few lines: the draws, the window, the predicted r95."""
        r95 = self.radius_for(0.95)
        return summary(f"HitPrediction ({self.controller}): {self.miss.size} draws, samples "
                       f"{self.window[0]}-{self.window[1]} around the hit at {self.hit_sample}",
                       [("predicted r95", f"{1e3 * r95.radius:.4g} mm ({1e3 * r95.low:.4g}-{1e3 * r95.high:.4g})"),
                        ("closest at the window's edge", f"{100 * self.edge_share:.2f} %")]).text()

    def quantiles(self) -> np.ndarray:
        """The predicted miss [m] that 1, 2, ..., 99 % of the trials stay within, shape ``(99,)``:
        the distribution in a hundred numbers (`probability_from_quantiles` reads it back).
        """
        return np.quantile(self.miss, QUANTILE_SHARES)

    def to_dict(self, radius: float | None = None) -> dict[str, Any]:
        """JSON-friendly: the draws, the window, r95 [mm], the `quantiles` [mm] and, given a radius
        [m], the batting average.
        """
        r95 = self.radius_for(0.95)
        out: dict[str, Any] = {"draws": int(self.miss.size), "window_samples": list(self.window),
                               "edge_share": self.edge_share, "r95_mm": 1e3 * r95.radius,
                               "r95_interval_mm": [1e3 * r95.low, 1e3 * r95.high],
                               "miss_quantiles_mm": (1e3 * self.quantiles()).tolist()}
        if radius is not None:
            out["batting_average"] = self.hit_probability(radius)
        return out


def probability_from_quantiles(quantiles: ArrayLike, radius: float) -> float:
    """The predicted batting average at ``radius`` from `HitPrediction.quantiles` ``(99,)``
    (both in the same unit), interpolated between them (from 0 at radius 0; 1 beyond the last).
    """
    quantiles = np.asarray(quantiles, dtype=float)
    if quantiles.shape != QUANTILE_SHARES.shape:
        raise InvalidInputError(f"quantiles should have shape {QUANTILE_SHARES.shape}, got {quantiles.shape}")
    if radius > quantiles[-1]:
        return 1.0
    return float(np.interp(radius, np.concatenate([[0.0], quantiles]), np.concatenate([[0.0], QUANTILE_SHARES])))


def predict_hit(
    arm: Arm,
    trajectory: Trajectory,
    target: ArrayLike,
    noise_variance: float | np.ndarray | None = None,
    *,
    noise: NoiseModel | None = None,
    period: float | None = None,
    controller: Controller | None = None,
    draws: int = 4000,
    seed: int = 0,
) -> HitPrediction:
    """Predict each trial's closest approach to the ball (the module's text says how).

    Args:
        arm: The arm.
        trajectory: The nominal motion.
        target: Ball centre, shape ``(m,)`` [m].
        noise_variance: Torque-noise variance per joint, scalar or shape ``(n,)`` [N^2 m^2] (or
            give ``noise``).
        noise: The noise model instead: any `sfcore.NoiseModel` that gives its `floor_variance`
            (and `command_share` if it `depends_on_command`).
        period: Noise period [s], a whole multiple of ``dt``; default ``dt``.
        controller: The feedback that executes the motion (`sfcore.control`); None plays the
            torque back.
        draws: Predicted trials (4000: a batting average to about 0.5 points at 90 %).
        seed: Seed of the draws.

    Returns:
        The predicted closest approaches (`HitPrediction`): its `hit_probability` at a radius,
        its `radius_for` a share of hits.

    Raises:
        InvalidInputError: Bad input, or the nominal is at rest where it passes the ball.
    """
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError(f"trajectory should be a sfcore.Trajectory, got {type(trajectory).__name__}")
    if trajectory.q.shape[1] != arm.n:
        raise InvalidInputError(f"the trajectory has n = {trajectory.q.shape[1]} joints, the arm n = {arm.n}")
    target = as_vector(target, "target", arm.m)
    variance, fraction = noise_terms(arm.n, noise_variance, noise)
    draws, seed = positive_int(draws, "draws"), nonnegative_int(seed, "seed")
    if controller is not None and not isinstance(controller, Controller):
        raise InvalidInputError(f"controller should be a sfcore.control.Controller, got {type(controller).__name__}")
    controller = FeedForward() if controller is None else controller
    dt, samples = trajectory.dt, trajectory.n_samples
    hold = hold_factor(dt, dt if period is None else real_number(period, "period", positive=True))
    k = int(np.argmin(np.linalg.norm(trajectory.p - target, axis=1)))
    speed = float(np.linalg.norm(trajectory.p_dot[k]))
    if speed < 1e-9:
        raise InvalidInputError("the nominal path is at rest where it passes the ball; no closest approach to predict")

    last = max(samples - 1, 1)
    lin = Linearisation.along(arm, trajectory.q[:last], trajectory.v[:last], trajectory.tau[:last], dt)
    law = controller.law(arm, trajectory, lin, reference_torque=False)  # the gains alone
    jac = arm.chain.jacobians(trajectory.q, arm.axes_index)
    signal = fraction is not None
    share = np.zeros(arm.n) if fraction is None else fraction
    tau = np.ascontiguousarray(trajectory.tau)

    def covariance(keep: int) -> tuple[np.ndarray, np.ndarray]:
        _, out_cov, kept = closed_loop_covariance(lin.A, lin.B, law.gains, law.delay_steps, np.sqrt(variance),
                                                  share, tau, signal, hold, samples, jac, keep)
        return out_cov, kept

    # the simulator's own step departs from a nominal whose samples are not the Euler step's
    # (an analytic line's velocity): each step's residual drives the mean of the draws, which
    # under feedback is 0.1-0.4 mm off the SR-402DD's line and decides the hit once the noise is
    # that small (the Monte Carlo without noise, to first order in that departure)
    acc = arm.forward_dynamics_batch(trajectory.q[:-1], trajectory.v[:-1], trajectory.tau[:-1], check=False,
                                     threads=1)
    v_next = trajectory.v[:-1] + dt * acc
    residual = np.ascontiguousarray(np.hstack([trajectory.q[:-1] + dt * v_next - trajectory.q[1:],
                                               v_next - trajectory.v[1:]]))
    out_cov, _ = covariance(-1)
    # the spread along the path over the speed: how far from the hit, in samples, a trial can pass
    # (the trace bounds the major variance, and is the same sum on every machine)
    spread = float(np.sqrt(max(float(np.trace(out_cov[k])), 0.0)))
    half = int(np.ceil(5.0 * spread / speed / dt)) + 4
    chain = arm.chain.arrays
    axes = np.asarray(arm.axes_index, dtype=np.int64)
    while True:
        first = (max(k - half, 0) // hold) * hold  # a period starts there: the held draws are new
        stop = min(k + half, samples - 1)
        _, kept = covariance(first)
        root = psd_root(kept)
        mean = closed_loop_mean(lin.A, lin.B, law.gains, law.delay_steps, residual, first)
        miss = np.empty(draws)
        edge = 0
        rng = np.random.default_rng(seed)  # block by block from one stream: the same draws on any machine
        # a block's noise, postures and end points, at most about `BLOCK_BYTES` (a long window
        # takes smaller blocks; the block size depends on the window only, so the draws stay fixed)
        per_draw = 8 * (stop - first + 1) * ((2 if signal else 1) * arm.n + arm.n + arm.m)
        size = max(16, min(BLOCK, BLOCK_BYTES // per_draw))
        for block in range(0, draws, size):
            count = min(size, draws - block)
            start = rng.standard_normal((root.shape[0], count))
            steps = rng.standard_normal(((stop - first) // hold + 1, 2 * arm.n if signal else arm.n, count))
            edge += _closest_approaches(mean, root, start, steps, lin.A, lin.B, law.gains, law.delay_steps,
                                        residual, np.sqrt(variance), share, tau, signal, hold, first, stop,
                                        samples, trajectory.q, target, *chain, axes, miss[block:block + count])
        whole = first == 0 and stop == samples - 1
        if edge <= EDGE_SHARE * draws or whole:
            break
        half *= 2
    return HitPrediction(miss, k, (first, stop), edge / draws, seed, controller.describe())


@numba.njit(cache=True, nogil=True)
def _closest_approaches(mean: np.ndarray, root: np.ndarray, start: np.ndarray, steps: np.ndarray,
                        a_mat: np.ndarray, b_mat: np.ndarray, gains: np.ndarray, delay: int,
                        residual: np.ndarray, floor_std: np.ndarray, fraction: np.ndarray, tau_ff: np.ndarray,
                        signal: bool, hold: int, first: int, stop: int, samples: int, q_nom: np.ndarray,
                        target: np.ndarray, rotations: np.ndarray, translations: np.ndarray, revolute: np.ndarray,
                        index: np.ndarray, tip: np.ndarray, axes: np.ndarray,
                        miss: np.ndarray) -> int:  # pragma: no cover - compiled
    """Each draw's closest approach over samples ``first..stop`` into ``miss``; returns how many
    draws were closest at the window's edge.

    Draw ``d`` starts at ``(x_first, ..., x_{first-delay}) = mean + root @ start[:, d]`` and steps
    ``x_{k+1} = A_k x_k + B_k (w_k - K_{k-d} x_{k-d}) + r_k`` (``r_k`` the nominal's residual),
    ``w_k = σ0 ε0 (+ c |τ_ff,k - K x| ε1)``, ``ε = steps[period, :, d]``; its end point is the
    forward kinematics of ``q_k + δq_k``. The draws are the last axis of every array, so that
    each step's loops run across them (packed, and each draw's sums in the same order whatever
    the vector width).
    """
    s, n, m = a_mat.shape[1], b_mat.shape[2], axes.shape[0]
    draws = start.shape[1]
    slots = delay + 1
    width = stop - first + 1
    ring = np.empty((slots, s, draws))
    state = np.empty((s, draws))
    command = np.empty((n, draws))
    posture = np.empty((draws * width, n))  # every draw's postures, then one batched kinematics
    point = np.empty((draws * width, m))
    # explicit loops over the draws: numba's array expressions would allocate a temporary each
    for i in range(slots):  # x_{first - i} in slot (first - i) mod slots
        slot = (first - i) % slots
        for a in range(s):
            row = ring[slot, a]
            row[:] = mean[i * s + a]
            for b in range(root.shape[1]):
                weight = root[i * s + a, b]
                if weight != 0.0:
                    column = start[b]
                    for d in range(draws):
                        row[d] += weight * column[d]
    feedback = False
    for value in gains.ravel():
        feedback = feedback or value != 0.0
    for k in range(first, stop + 1):
        x = ring[k % slots]
        for j in range(n):
            for d in range(draws):
                posture[d * width + k - first, j] = q_nom[k, j] + x[j, d]
        if k == stop:
            break
        eps = steps[(k - first) // hold]
        command[:, :] = 0.0
        if feedback and k >= delay:
            seen = ring[(k - delay) % slots]
            for i in range(n):
                row = command[i]
                for j in range(s):
                    gain = gains[k - delay, i, j]
                    column = seen[j]
                    for d in range(draws):
                        row[d] -= gain * column[d]
        for i in range(n):  # the torque into the arm: the feedback plus the noise
            row, floor, share = command[i], floor_std[i], fraction[i]
            ff, e0, e1 = tau_ff[k, i], eps[i], eps[n + i] if signal else eps[i]
            if signal:
                for d in range(draws):
                    row[d] += floor * e0[d] + share * np.abs(ff + row[d]) * e1[d]
            else:
                for d in range(draws):
                    row[d] += floor * e0[d]
        for a in range(s):
            row = state[a]
            row[:] = residual[k, a]
            for b in range(s):
                weight, column = a_mat[k, a, b], x[b]
                for d in range(draws):
                    row[d] += weight * column[d]
            for b in range(n):
                weight, column = b_mat[k, a, b], command[b]
                for d in range(draws):
                    row[d] += weight * column[d]
        ring[(k + 1) % slots] = state
    tip_positions(posture, rotations, translations, revolute, index, tip, axes, point)
    edge = 0
    for d in range(draws):
        miss[d], segment = _nearest_on_path(point[d * width:(d + 1) * width], target)
        if (segment == 0 and first > 0) or (segment == width - 2 and stop < samples - 1):
            edge += 1
    return edge


@numba.njit(cache=True, nogil=True)
def _nearest_on_path(point: np.ndarray, target: np.ndarray) -> tuple[float, int]:  # pragma: no cover - compiled
    """The least distance [m] from ``target`` to the path through ``point`` ``(K, m)``, straight
    between the samples, and the segment where it is (`sfcore.rollouts.closest_approach`'s rule).
    """
    best, where = np.inf, 0
    m = point.shape[1]
    for i in range(max(point.shape[0] - 1, 1)):
        j = min(i + 1, point.shape[0] - 1)
        along, length2 = 0.0, 0.0
        for a in range(m):
            step = point[j, a] - point[i, a]
            along -= (point[i, a] - target[a]) * step
            length2 += step * step
        along = min(max(along / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
        dist2 = 0.0
        for a in range(m):
            e = point[i, a] - target[a] + along * (point[j, a] - point[i, a])
            dist2 += e * e
        if dist2 < best:
            best, where = dist2, i
    return np.sqrt(best), where
