"""Statistics of Monte Carlo end-point errors and of singular-vector alignment along a path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arguments import as_real_array, choice, positive_int, real_number
from .batting import HitRadius, HitRate
from .controllability import error_direction, output_controllability_along
from .display import cloud_table, summary
from .exceptions import InvalidInputError
from .model import Arm
from .rollouts import Rollouts, StreamedRollouts
from .trajectory import Trajectory


def line_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between lines (not vectors) ``a`` and ``b`` along the last axis, in [0, 90] deg.

    Singular vectors and principal axes have no sign, so the angle of ``a`` and ``-b`` is the
    same as that of ``a`` and ``b``. NaN where either is NaN or zero.
    """
    a, b = as_real_array(a, "a"), as_real_array(b, "b")
    if a.ndim == 0 or b.ndim == 0 or a.shape[-1] != b.shape[-1]:
        raise InvalidInputError(f"line_angle takes vectors along the last axis of equal length, got shapes "
                                f"{a.shape} and {b.shape}")
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(a * b, axis=-1)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


@dataclass(frozen=True, eq=False)
class ErrorClouds:
    """The end-point error clouds at a few times of a Monte Carlo run (section III-B, Fig. 4).

    Attributes:
        times: Sample times, shape ``(k,)`` [s].
        errors: Error samples ``p - p_nominal``, shape ``(trials, k, m)`` [m].
        mean: Mean error, shape ``(k, m)`` [m].
        covariance: Error covariance, shape ``(k, m, m)`` [m^2].
        std_major: Standard deviation along the principal axis, shape ``(k,)`` [m].
        std_minor: Smallest standard deviation, shape ``(k,)`` [m].
        principal_axis: Unit principal axis, shape ``(k, m)``.
        u1: Singular vector ``u_N1`` at the nominal posture, shape ``(k, m)``.
        angle_to_u1: Angle between principal axis and ``u_N1``, shape ``(k,)`` [deg].
    """

    times: np.ndarray
    errors: np.ndarray
    mean: np.ndarray
    covariance: np.ndarray
    std_major: np.ndarray
    std_minor: np.ndarray
    principal_axis: np.ndarray
    u1: np.ndarray
    angle_to_u1: np.ndarray

    def __repr__(self) -> str:
        rows = [(f"t = {t:.3f} s", f"major {1e3 * a:.3f} mm, minor {1e3 * b:.3f} mm, {d:.2f} deg to u_N1")
                for t, a, b, d in zip(self.times, self.std_major, self.std_minor, self.angle_to_u1)]
        return summary(f"ErrorClouds: {self.errors.shape[0]} trials at {len(self.times)} times", rows[:8]).text()

    @property
    def anisotropy(self) -> np.ndarray:
        """``std_major / std_minor``, shape ``(k,)``: how line-like each cloud is."""
        with np.errstate(divide="ignore"):
            return self.std_major / self.std_minor

    def to_dict(self) -> dict[str, Any]:
        """The clouds' sizes and alignment (JSON-friendly; units in the key names)."""
        return {"times_s": self.times.tolist(), "std_major_mm": (1e3 * self.std_major).tolist(),
                "std_minor_mm": (1e3 * self.std_minor).tolist(), "angle_to_u1_deg": self.angle_to_u1.tolist()}

    def format(self) -> str:
        """A plain-text table: time, major and minor std [mm], anisotropy, angle to u_N1 [deg]."""
        d = self.to_dict()
        return cloud_table(d["times_s"], d["std_major_mm"], d["std_minor_mm"], d["angle_to_u1_deg"])


def error_clouds(arm: Arm, rollouts: Rollouts | StreamedRollouts, times: ArrayLike) -> ErrorClouds:
    """Covariance, principal axis and alignment with ``u_N1`` of the error at each time.

    Args:
        arm: The arm (for ``u_N1`` at the nominal postures).
        rollouts: A Monte Carlo run.
        times: Times at which to look, shape ``(k,)`` [s]; each is rounded to the nearest sample.
    """
    times = np.atleast_1d(as_real_array(times, "times"))
    if times.ndim != 1:
        raise InvalidInputError(f"times should have shape (k,), its shape is {times.shape}")
    idx = rollouts.nominal.index_at(times)
    errors = rollouts.errors_at(times)
    mean = errors.mean(axis=0)
    centred = errors - mean
    cov = np.einsum("tki,tkj->kij", centred, centred) / max(1, errors.shape[0] - 1)
    eigval, eigvec = np.linalg.eigh(cov)
    axis = eigvec[:, :, -1]
    u1 = output_controllability_along(arm, rollouts.nominal.q[idx]).u1
    return ErrorClouds(
        times=rollouts.nominal.t[idx], errors=errors, mean=mean, covariance=cov,
        std_major=np.sqrt(np.maximum(eigval[:, -1], 0.0)),
        std_minor=np.sqrt(np.maximum(eigval[:, 0], 0.0)),
        principal_axis=axis, u1=u1, angle_to_u1=line_angle(axis, u1),
    )


def _directions(arm: Arm, q: np.ndarray, direction: str, gramian_horizon: float) -> np.ndarray:
    """The error direction at each posture ``(K, n)``: `error_direction`,
    with ``"N"`` taken from one batched SVD along the path (the same ``u_N1``, sign aside).
    """
    if direction == "N":
        return output_controllability_along(arm, q).u1
    return np.stack([error_direction(arm, qk, direction, gramian_horizon) for qk in q])


def planned_direction(trajectory: Trajectory) -> tuple[str, float]:
    """The direction source a potential-field plan used (``"N"`` or ``"gramian"``) and the
    Gramian horizon [s]; ``"N"`` for other motions and for ``"propagated"`` plans.
    """
    direction = trajectory.params.get("direction", "N")
    return ("gramian" if direction == "gramian" else "N"), float(trajectory.params.get("gramian_horizon", 0.1))


def tangent_angles(arm: Arm, trajectory: Trajectory, stride: int = 1, direction: str = "N",
                   gramian_horizon: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Angle between the error direction and the path tangent along a trajectory.

    Args:
        arm: The arm.
        trajectory: The motion.
        stride: Evaluate every ``stride``-th sample.
        direction: ``"N"`` (``u_N1`` of eq. 7) or ``"gramian"`` (principal direction of the
            output Gramian over ``gramian_horizon`` [s], see `sfcore.prediction`).
        gramian_horizon: Horizon of the Gramian [s].

    Returns:
        ``(t, angle)``: times ``(K,)`` [s] and angles ``(K,)`` [deg] in [0, 90]; NaN where the end
        point is at rest (no tangent).
    """
    idx = np.arange(0, trajectory.n_samples, positive_int(stride, "stride"))
    u1 = _directions(arm, trajectory.q[idx], choice(direction, "direction", ("N", "gramian")), gramian_horizon)
    return trajectory.t[idx], line_angle(u1, trajectory.tangent()[idx])


def mean_tangent_angle(arm: Arm, trajectory: Trajectory, until: float | None = None,
                       stride: int = 1, direction: str = "N", gramian_horizon: float = 0.1) -> tuple[float, float]:
    """Mean and maximum angle between the error direction and the tangent over ``[0, until]`` [deg].

    ``until`` defaults to the trajectory's hit time, or its end when it has none.
    Samples at rest (no tangent) are skipped; ``(nan, nan)`` when every sample up to ``until`` is
    at rest (a motion whose closest approach to the ball is its start). ``direction`` as in
    `tangent_angles`.
    """
    t, angle = tangent_angles(arm, trajectory, stride, direction, gramian_horizon)
    if until is not None:
        end = real_number(until, "until")
    else:
        end = trajectory.hit_time if trajectory.hit_time is not None else trajectory.duration
    keep = (t <= end + 1e-12) & np.isfinite(angle)
    if not keep.any():
        return float("nan"), float("nan")
    return float(np.mean(angle[keep])), float(np.max(angle[keep]))


@dataclass(frozen=True, eq=False)
class HittingSummary:
    """What a Monte Carlo run of one hitting motion measured.

    Attributes:
        hit_time: Nominal hit time [s]: the planner's, or for a line the time of closest approach
            if it passes within the radius; None for a nominal motion that does not hit.
        stop_time: Duration of the nominal motion [s].
        nominal_miss: Closest approach of the nominal end point to the ball [m].
        mean_angle: Mean angle between the error direction the motion was planned with
            (``u_N1``, or the Gramian's for a ``direction="gramian"`` plan) and the path tangent
            up to ``hit_time`` (or the closest approach) [deg].
        max_angle: Largest such angle [deg].
        miss: Closest approach of each trial, shape ``(trials,)`` [m] (up to its divergence).
        radius: Hit radius [m].
        diverged: Number of trials that diverged (see `sfcore.Rollouts.diverged`).
        cloud_angle: Angle between the principal axis of the Monte Carlo error cloud and the
            path tangent at the hit (or the closest approach) [deg]: near 0 when the error runs
            along the path.
        normal_std: Standard deviations of the error in the plane (3-D) or line (2-D) normal
            to the path there, largest first, ``m - 1`` values [m]: what decides a hit.
        cloud_mean_angle: Mean over the motion before the hit of the angle between the
            Monte Carlo error cloud's principal axis (the physical error direction, measured)
            and the tangent [deg].
        first_pass_miss: Closest approach of each trial over its first pass through ``radius``
            (`sfcore.rollouts.closest_approach`), shape ``(trials,)`` [m]: ``miss`` where a trial
            passes once; smaller in ``miss`` where it circles inside the ball or comes back.
            None where a streamed run did not keep it.
    """

    hit_time: float | None
    stop_time: float
    nominal_miss: float
    mean_angle: float
    max_angle: float
    miss: np.ndarray
    radius: float
    diverged: int = 0
    cloud_angle: float = float("nan")
    normal_std: tuple[float, ...] = ()
    cloud_mean_angle: float = float("nan")
    first_pass_miss: np.ndarray | None = None

    def batting_average(self, first: int | None = None) -> HitRate:
        """Batting average over the ``first`` trials (default: all), with its Wilson interval."""
        return HitRate.from_misses(self.miss[:first], self.radius)

    def format(self) -> str:
        """A few lines: hit and stop time, angles, batting average, median miss."""
        hit = "no hit" if self.hit_time is None else f"hit at {self.hit_time:.3f} s"
        return "\n".join([
            f"{hit}, stopped at {self.stop_time:.3f} s, nominal miss {1e3 * self.nominal_miss:.2f} mm",
            f"error direction / tangent before the hit: mean {self.mean_angle:.1f} deg, max {self.max_angle:.1f} deg;"
            f" Monte Carlo cloud at the hit {self.cloud_angle:.1f} deg",
            f"batting average {self.batting_average()}, median miss {1e3 * float(np.median(self.miss)):.2f} mm"
            + (f", {self.diverged} trials diverged" if self.diverged else ""),
            *self._first_pass_line(),
        ])

    def _first_pass_line(self) -> list[str]:
        """A line where some trials come back closer than their first pass (`format`), else none."""
        first = self._first_pass()
        if not first.get("first_pass_apart_trials"):
            return []
        return [f"{first['first_pass_apart_trials']} trials come back closer than their first pass through the "
                f"radius: r95 {first['first_pass_r95_mm']:.3g} mm over the first pass, "
                f"{1e3 * HitRadius.from_misses(self.miss, 0.95).radius:.3g} mm over the whole motion"]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary; units in the key names."""
        rate = self.batting_average()
        return {
            "hit_time_s": self.hit_time, "stop_time_s": self.stop_time,
            "nominal_miss_mm": 1e3 * self.nominal_miss,
            "mean_tangent_angle_deg": self.mean_angle, "max_tangent_angle_deg": self.max_angle,
            "hits": rate.hits, "trials": rate.trials, "batting_average": rate.rate,
            "batting_average_ci95": [rate.low, rate.high],
            "miss_median_mm": 1e3 * float(np.median(self.miss)),
            "miss_p95_mm": 1e3 * float(np.percentile(self.miss, 95)),
            **HitRadius.from_misses(self.miss, 0.95).to_dict(),
            "diverged_trials": self.diverged,
            "cloud_angle_to_tangent_deg": self.cloud_angle,
            "normal_std_mm": [1e3 * s for s in self.normal_std],
            "cloud_mean_angle_to_tangent_deg": self.cloud_mean_angle,
            **self._first_pass(),
        }

    def _first_pass(self) -> dict[str, Any]:
        """The first pass's r95 and median [mm], and how many trials it measures apart from
        ``miss`` (``to_dict``); nothing where the run did not keep it.
        """
        if self.first_pass_miss is None:
            return {}
        r95 = HitRadius.from_misses(self.first_pass_miss, 0.95).to_dict()
        return {"first_pass_r95_mm": r95["r95_mm"], "first_pass_r95_ci95_mm": r95["r95_ci95_mm"],
                "first_pass_miss_median_mm": 1e3 * float(np.median(self.first_pass_miss)),
                "first_pass_apart_trials": int(np.sum(~((self.first_pass_miss == self.miss)
                                                        | np.isnan(self.first_pass_miss) & np.isnan(self.miss))))}


def hitting_summary(arm: Arm, rollouts: Rollouts | StreamedRollouts, target: ArrayLike,
                    radius: float) -> HittingSummary:
    """Summarise a Monte Carlo run of a hitting motion aimed at ``target`` [m].

    Args:
        arm: The arm.
        rollouts: The Monte Carlo run of the motion: every end point (`Rollouts`), or a streamed
            run (`StreamedRollouts`) that kept the misses to ``target`` and the end points at
            `summary_times`.
        target: Ball centre, shape ``(m,)`` [m].
        radius: Hit radius [m].
    """
    trajectory = rollouts.nominal
    target = np.asarray(target, dtype=float)
    hit_time, closest, at, moving = _summary_samples(trajectory, target, radius)
    nominal_dist = float(np.linalg.norm(trajectory.p[closest] - target))
    direction, horizon = planned_direction(trajectory)
    until = hit_time if hit_time is not None else float(trajectory.t[closest])
    mean_angle, max_angle = mean_tangent_angle(arm, trajectory, until=until, direction=direction,
                                               gramian_horizon=horizon)
    cloud_angle, normal_std = _cloud_at(rollouts, at)
    angles = [_cloud_at(rollouts, int(k))[0] for k in moving]
    cloud_mean = float(np.nanmean(angles)) if angles and not np.all(np.isnan(angles)) else float("nan")
    kept_first_pass = isinstance(rollouts, Rollouts) or rollouts.contact_radius == float(radius)
    first_pass = rollouts.miss_distance(target, contact_radius=float(radius)) if kept_first_pass else None
    return HittingSummary(hit_time, trajectory.duration, nominal_dist, mean_angle,
                          max_angle, rollouts.miss_distance(target), float(radius), rollouts.diverged_count,
                          cloud_angle, normal_std, cloud_mean, first_pass)


def _summary_samples(trajectory: Trajectory, target: np.ndarray,
                     radius: float) -> tuple[float | None, int, int, list[int]]:
    """The hit time, the nominal's closest sample, the sample of the hit (or of the closest
    approach) and the moving samples before it (at most 60) whose clouds `hitting_summary` reads.
    """
    nominal_dist = np.linalg.norm(trajectory.p - target, axis=1)
    closest = int(np.argmin(nominal_dist))
    # A hit time only for a nominal motion that hits: the planner's, or, for a motion without a
    # planner's hit (a line), the time of closest approach if it passes within the radius.
    if trajectory.hit_time is not None:
        hit_time: float | None = trajectory.hit_time
    elif trajectory.source == "potential_field" or nominal_dist[closest] >= radius:
        hit_time = None
    else:
        hit_time = float(trajectory.t[closest])
    at = closest if hit_time is None else int(trajectory.index_at(hit_time)[0])
    samples = np.unique(np.linspace(1, at, min(at, 60)).astype(int)) if at >= 1 else np.array([], dtype=int)
    moving = [int(k) for k in samples if np.linalg.norm(trajectory.p_dot[k]) > 1e-3]
    return hit_time, closest, at, moving


def summary_times(trajectory: Trajectory, target: ArrayLike, radius: float) -> np.ndarray:
    """The times [s] whose end points `hitting_summary` reads (the hit, and up to 60 moving
    samples before it): what a streamed Monte Carlo (``keep="statistics"``) must keep
    (``cloud_times=``) for the summary to be the full array's.
    """
    _, _, at, moving = _summary_samples(trajectory, np.asarray(target, dtype=float), radius)
    return trajectory.t[np.array([*moving, at], dtype=int)]


def _cloud_at(rollouts: Rollouts | StreamedRollouts, k: int) -> tuple[float, tuple[float, ...]]:
    """Principal-axis angle to the tangent [deg] and normal standard deviations [m] of the error
    cloud at sample ``k`` (trials that diverged before it left out).
    """
    errors = rollouts.errors_at([rollouts.nominal.t[k]])[:, 0].astype(float)
    errors = errors[np.all(np.isfinite(errors), axis=1)]
    tangent = rollouts.nominal.p_dot[k]
    speed = float(np.linalg.norm(tangent))
    if errors.shape[0] < 3 or speed < 1e-9:
        return float("nan"), ()
    tangent = tangent / speed
    cov = np.cov(errors.T)
    axis = np.linalg.eigh(cov)[1][:, -1]
    angle = float(np.degrees(np.arccos(min(1.0, abs(float(axis @ tangent))))))
    basis = np.linalg.svd(np.eye(tangent.size) - np.outer(tangent, tangent))[0][:, : tangent.size - 1]
    normal = np.sqrt(np.maximum(np.linalg.eigvalsh(basis.T @ cov @ basis), 0.0))[::-1]
    return angle, tuple(float(s) for s in normal)


def paired_difference(miss_a: np.ndarray, miss_b: np.ndarray, radius: float,
                      z: float = 1.959963984540054) -> tuple[float, float, float]:
    """Batting average of A minus that of B, trial by trial on common random numbers.

    With ``b`` the trials A hits and B misses and ``c`` the reverse, the difference is
    ``(b - c) / N``; its 95 % interval is the Wald interval of paired proportions,
    ``± z sqrt(b + c - (b - c)^2 / N) / N`` (clipped to [-1, 1]).

    Args:
        miss_a: Closest approach of each trial under motion A, shape ``(N,)`` [m].
        miss_b: The same trials (the same noise) under motion B, shape ``(N,)`` [m].
        radius: Hit radius [m].
        z: Normal quantile of the interval (1.96: 95 %).

    Returns:
        ``(difference, low, high)``, fractions.
    """
    hit_a, hit_b = np.asarray(miss_a) < radius, np.asarray(miss_b) < radius
    if hit_a.shape != hit_b.shape or hit_a.size == 0:
        raise InvalidInputError(f"paired runs need the same trials, got {hit_a.shape} and {hit_b.shape}")
    trials = hit_a.size
    only_a, only_b = int(np.sum(hit_a & ~hit_b)), int(np.sum(~hit_a & hit_b))
    difference = (only_a - only_b) / trials
    half = z * np.sqrt(max(only_a + only_b - (only_a - only_b) ** 2 / trials, 0.0)) / trials
    return difference, max(-1.0, difference - half), min(1.0, difference + half)
