"""`Rollouts`: the end-point loci of a Monte Carlo run, and the statistics read straight off them."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from .arguments import as_vector, real_number
from .batting import HitRate
from .display import Summary, shape, summary, vector
from .exceptions import InvalidInputError
from .trajectory import Trajectory


class _Counts:
    """What a Monte Carlo's record counts, whatever it kept of the end points."""

    diverged: np.ndarray | None
    saturated: np.ndarray | None
    nominal: Trajectory

    @property
    def trials(self) -> int:  # pragma: no cover - each record says how it counts its trials
        raise NotImplementedError

    @property
    def diverged_count(self) -> int:
        """Number of trials that diverged."""
        return 0 if self.diverged is None else int(np.sum(self.diverged >= 0))

    @property
    def saturated_fraction(self) -> float:
        """Share of the trials' control periods whose command was clipped (0 without saturation)."""
        if self.saturated is None:
            return 0.0
        return float(np.sum(self.saturated)) / (self.trials * max(self.nominal.n_samples - 1, 1))


@dataclass(frozen=True, eq=False)
class Rollouts(_Counts):
    """The end-point loci of a Monte Carlo run.

    Attributes:
        p: End-point positions of every trial at every sample, shape ``(trials, T, m)`` [m].
        q: Joint positions, shape ``(trials, T, n)`` [rad], or None if not recorded.
        v: Joint velocities, shape ``(trials, T, n)`` [rad/s], or None if not recorded.
        nominal: The trajectory whose torque was played back.
        noise_variance: Torque-noise variance per joint, shape ``(n,)`` [N^2 m^2].
        noise_period: Period at which the noise was resampled [s].
        seed: Seed of the noise.
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``.
        first_trial: Index of the first trial (trial ``first_trial + i`` is row ``i``).
        diverged: Per trial, the first sample at which its state was no longer trustworthy
            (non-finite, or a joint turning more than half a revolution per integration step,
            ``|v| h > π``), or -1; shape ``(trials,)``. From that sample on the trial's
            positions are NaN, and statistics use it up to there (a hit before it counts).
        substeps: Integration steps per control period.
        controller: The controller that executed the motion (`Controller.to_dict`); None for
            the feed-forward playback.
        saturated: Per trial, the control periods whose command was clipped at the effort limits,
            shape ``(trials,)``; None unless the controller saturates.
    """

    p: np.ndarray
    q: np.ndarray | None
    v: np.ndarray | None
    nominal: Trajectory
    noise_variance: np.ndarray
    noise_period: float
    seed: int
    integrator: str
    first_trial: int = 0
    diverged: np.ndarray | None = None
    substeps: int = 1
    controller: dict[str, Any] | None = None
    saturated: np.ndarray | None = None

    def _summary(self) -> Summary:
        variance = "custom noise model" if np.all(np.isnan(self.noise_variance)) else \
            f"variance {vector(self.noise_variance, 'g')} N^2 m^2"
        return summary(
            f"Rollouts: {self.trials} trials of '{self.nominal.source}' ({self.nominal.n_samples} samples, "
            f"{self.nominal.duration:.3f} s), {self.integrator}, seed {self.seed}",
            [("noise", f"{variance}, resampled every {1e3 * self.noise_period:g} ms"),
             ("p", shape(self.p, "m")), ("q", shape(self.q, "rad")), ("v", shape(self.v, "rad/s")),
             ("first trial", str(self.first_trial)),
             ("controller", "feed-forward" if self.controller is None else self.controller["kind"]
              + (f", {100 * self.saturated_fraction:.2f} % of periods saturated" if self.saturated is not None
                 else "")),
             ("diverged", f"{self.diverged_count} of {self.trials} trials")])

    def __repr__(self) -> str:
        return self._summary().text()

    def format(self) -> str:
        """A few lines: trials, noise, shapes, divergences."""
        return self._summary().text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: the run's set-up and counts (the arrays stay in the object)."""
        return {"trials": self.trials, "first_trial": int(self.first_trial), "seed": self.seed,
                "integrator": self.integrator, "noise_variance_N2m2": self.noise_variance.tolist(),
                "noise_period_s": self.noise_period, "diverged_trials": self.diverged_count,
                "controller": self.controller or {"kind": "feedforward"},
                "saturated_fraction": self.saturated_fraction, "nominal": self.nominal.to_dict()}

    def _repr_html_(self) -> str:
        return self._summary().html()

    @property
    def trials(self) -> int:
        """Number of trials."""
        return int(self.p.shape[0])

    @property
    def t(self) -> np.ndarray:
        """Sample times, shape ``(T,)`` [s]."""
        return self.nominal.t

    def errors_at(self, times: ArrayLike) -> np.ndarray:
        """End-point errors ``p - p_nominal`` at the samples nearest ``times``.

        Returns:
            Shape ``(trials, len(times), m)`` [m].
        """
        idx = self.nominal.index_at(times)
        return self.p[:, idx] - self.nominal.p[idx]

    def miss_distance(self, target: ArrayLike, contact_radius: float | None = None) -> np.ndarray:
        """Closest approach of each trial's end point to ``target``: over the whole motion, or
        with ``contact_radius`` over its first pass through that radius (`closest_approach`).

        Args:
            target: Ball centre, shape ``(m,)`` [m].
            contact_radius: The radius [m] within which the end point touches the ball (the
                task's hit radius); None: the whole motion.

        Returns:
            Shape ``(trials,)`` [m].
        """
        if contact_radius is not None:
            contact_radius = real_number(contact_radius, "contact_radius", positive=True)
        return closest_approach(self.p, as_vector(target, "target", self.p.shape[2]), contact_radius=contact_radius)

    def hit_rate(self, target: ArrayLike, radius: float) -> HitRate:
        """Fraction of trials whose end point passes within ``radius`` [m] of ``target``.

        For the paper's task the radius is ``(D_t + D_b) / 2 = 8 mm``: the 6 mm bat touches the
        10 mm ball.
        """
        radius = real_number(radius, "radius", positive=True)
        return HitRate.from_misses(self.miss_distance(target), radius)


def closest_approach(p: np.ndarray, target: np.ndarray, rows: int = 64,
                     contact_radius: float | None = None) -> np.ndarray:
    """Each trial's closest approach to ``target``, shape ``(trials,)`` [m]: the least distance
    from ``target`` to the end point's path, taken as straight between consecutive samples.
    Segments with a NaN end (after a divergence) are skipped, so a trial counts up to where it
    diverged.

    Between the samples, not at them: at 3.7 m/s and a 1 ms period the samples are 3.7 mm apart,
    and a path through the ball would be measured as missing it by up to half of that.

    With ``contact_radius`` [m] (where the end point touches the ball: the task's hit radius),
    the closest approach of the trial's first pass through it: the segments up to the first
    sample outside the radius after a segment came within it. The ball is struck on entering
    the radius, so what the path does after it has left does not count: a motion that circles
    inside the ball, or comes back for a second pass, is measured by the pass that struck it.
    A trial that never comes within the radius misses by its closest approach, as without it;
    so the two agree at and beyond the radius (the batting average there is the same), and on
    a trial that passes once they are the same numbers.

    End points in float64 take one compiled pass per trial (`_closest_rows`, numpy's operations in
    numpy's order: the same bits as `closest_approach_numpy`, about ten times faster); others, and
    ``rows``, take the numpy reference.
    """
    p = np.asarray(p)
    target = np.ascontiguousarray(target, dtype=np.float64)
    contact2 = np.inf if contact_radius is None else float(contact_radius) ** 2
    if p.dtype != np.float64 or p.ndim != 3 or p.shape[0] == 0 or p.shape[1] < 2:
        return closest_approach_numpy(p, target, rows, contact_radius)
    out = np.empty(p.shape[0])
    _closest_rows(p, target, contact2, out)  # a strided view as it is: no copy of a large run's end points
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _closest_rows(p: np.ndarray, target: np.ndarray, contact2: float,
                  out: np.ndarray) -> None:  # pragma: no cover - compiled
    """`closest_approach_numpy` trial by trial: each sum over the axes left to right from its first
    term (numpy's reduction of fewer than eight), the clip's NaN kept, a segment without length
    (or with a NaN) taken at its start, NaN segments skipped (``nanmin``; all NaN gives NaN); a
    trial's segments end at the first sample farther than ``sqrt(contact2)`` after its least
    distance came within it (never with ``inf``).
    """
    trials, samples, m = p.shape
    for r in range(trials):
        best = np.nan
        for t in range(samples - 1):
            length2 = 0.0
            dot = 0.0
            for k in range(m):
                step = p[r, t + 1, k] - p[r, t, k]
                start = p[r, t, k] - target[k]
                length2 = step * step if k == 0 else length2 + step * step
                dot = start * step if k == 0 else dot + start * step
            along = 0.0
            if length2 > 0.0:
                along = -dot / length2
                if not np.isnan(along):  # numpy's clip: max then min, a NaN kept
                    along = along if along > 0.0 else 0.0
                    along = along if along < 1.0 else 1.0
            dist2 = 0.0
            for k in range(m):
                nearest = (p[r, t, k] - target[k]) + along * (p[r, t + 1, k] - p[r, t, k])
                dist2 = nearest * nearest if k == 0 else dist2 + nearest * nearest
            if not np.isnan(dist2) and (np.isnan(best) or dist2 < best):
                best = dist2
            if best <= contact2:  # within the contact radius: the pass ends where the path leaves it
                end2 = 0.0
                for k in range(m):
                    gap = p[r, t + 1, k] - target[k]
                    end2 = gap * gap if k == 0 else end2 + gap * gap
                if end2 > contact2:
                    break
        out[r] = np.sqrt(best)


def closest_approach_numpy(p: np.ndarray, target: np.ndarray, rows: int = 64,
                           contact_radius: float | None = None) -> np.ndarray:
    """`closest_approach` in numpy, ``rows`` trials at a time (about seven temporaries of
    ``rows * T * m`` floats: 64 trials of a UR5's 2.3 s motion take 14 MB): the reference the
    compiled pass is held to, and the path of end points in another dtype.
    """
    out = np.empty(p.shape[0])
    for first in range(0, p.shape[0], rows):
        chunk = p[first:first + rows]
        start, step = chunk[:, :-1] - target, np.diff(chunk, axis=1)
        length2 = np.sum(step * step, axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            along = np.clip(-np.sum(start * step, axis=2) / length2, 0.0, 1.0)
        along = np.where(length2 > 0.0, along, 0.0)
        nearest = start + along[..., None] * step
        dist2 = np.sum(nearest * nearest, axis=2)
        if chunk.shape[1] == 1:  # one sample: no segment
            dist2 = np.sum((chunk - target) ** 2, axis=2)
        elif contact_radius is not None:  # the segments after the first pass's end left out
            contact2 = float(contact_radius) ** 2
            end2 = np.sum((chunk[:, 1:] - target) ** 2, axis=2)
            with np.errstate(invalid="ignore"):
                inside = np.fmin.accumulate(dist2, axis=1) <= contact2  # the least so far within the radius
            ended = inside & (end2 > contact2)
            last = np.where(ended.any(axis=1), np.argmax(ended, axis=1), dist2.shape[1] - 1)
            dist2 = np.where(np.arange(dist2.shape[1]) <= last[:, None], dist2, np.nan)
        out[first:first + rows] = np.sqrt(np.nanmin(dist2, axis=1))
    return out


@dataclass(frozen=True, eq=False)
class StreamedRollouts(_Counts):
    """What a streamed Monte Carlo (``monte_carlo(..., keep="statistics")``) keeps instead of
    every end point: each trial's closest approach to the ball, and the end points at a few
    samples (the error clouds). Memory grows with the trials, not with trials x samples.
    The fields ``nominal``, ``noise_variance``, ``noise_period``, ``seed``, ``integrator``,
    ``first_trial``, ``diverged``, ``substeps``, ``controller`` and ``saturated`` are as in `Rollouts`.

    Attributes:
        miss: Each trial's closest approach to ``target``, shape ``(trials,)`` [m], the same
            numbers `Rollouts.miss_distance` gives.
        target: The ball centre the misses are measured to, shape ``(m,)`` [m].
        kept: The sample indices whose end points are kept, shape ``(K,)``.
        p_kept: End points at those samples, shape ``(trials, K, m)`` [m].
        contact_radius: The radius [m] of the first-pass misses, if the run kept them.
        first_pass_miss: Each trial's closest approach over its first pass through
            ``contact_radius`` (`closest_approach`), shape ``(trials,)`` [m], or None.
    """

    miss: np.ndarray
    target: np.ndarray
    kept: np.ndarray
    p_kept: np.ndarray
    nominal: Trajectory
    noise_variance: np.ndarray
    noise_period: float
    seed: int
    integrator: str
    first_trial: int = 0
    diverged: np.ndarray | None = None
    substeps: int = 1
    controller: dict[str, Any] | None = None
    saturated: np.ndarray | None = None
    contact_radius: float | None = None
    first_pass_miss: np.ndarray | None = None

    @property
    def trials(self) -> int:
        """Number of trials."""
        return int(self.miss.shape[0])

    def __repr__(self) -> str:
        return summary(f"StreamedRollouts: {self.trials} trials of '{self.nominal.source}' (statistics only)",
                       [("target", vector(self.target)), ("kept samples", str(self.kept.tolist())),
                        ("p_kept", shape(self.p_kept, "m")),
                        ("diverged", f"{self.diverged_count} of {self.trials} trials")]).text()

    def miss_distance(self, target: ArrayLike | None = None, contact_radius: float | None = None) -> np.ndarray:
        """Each trial's closest approach to the ball, shape ``(trials,)`` [m]: over the whole
        motion, or over its first pass through ``contact_radius`` [m] (`Rollouts.miss_distance`).

        Raises:
            InvalidInputError: ``target`` is not the ball the run measured to, or ``contact_radius``
                not the radius it kept the first passes for (the end points needed were not kept).
        """
        if target is not None:
            other = as_vector(target, "target", self.target.size)
            if not np.array_equal(other, self.target):
                raise InvalidInputError(f"this streamed run kept the misses to {self.target.tolist()} only, not "
                                        f"{other.tolist()}; run again with that target (or keep='all')")
        if contact_radius is None:
            return self.miss
        if self.first_pass_miss is None or contact_radius != self.contact_radius:
            kept = "none" if self.contact_radius is None else f"{self.contact_radius!r} m only"
            raise InvalidInputError(f"this streamed run kept the first passes for a contact radius of {kept}, not "
                                    f"{contact_radius!r} m; run again with contact_radius= (or keep='all')")
        return self.first_pass_miss

    def hit_rate(self, target: ArrayLike | None, radius: float) -> HitRate:
        """Fraction of trials that passed within ``radius`` [m] of the ball (see `Rollouts.hit_rate`)."""
        return HitRate.from_misses(self.miss_distance(target), real_number(radius, "radius", positive=True))

    def errors_at(self, times: ArrayLike) -> np.ndarray:
        """End-point errors at kept samples nearest ``times``, shape ``(trials, len(times), m)`` [m].

        Raises:
            InvalidInputError: A time whose sample was not kept.
        """
        idx = self.nominal.index_at(times)
        missing = sorted(set(np.atleast_1d(idx).tolist()) - set(self.kept.tolist()))
        if missing:
            raise InvalidInputError(f"samples {missing} were not kept; keep them with cloud_times=")
        columns = [int(np.flatnonzero(self.kept == k)[0]) for k in np.atleast_1d(idx)]
        return self.p_kept[:, columns] - self.nominal.p[np.atleast_1d(idx)]


def concatenate(parts: Sequence[Rollouts | StreamedRollouts]) -> Rollouts | StreamedRollouts:
    """One run from consecutive chunks of trials of one Monte Carlo (``first_trial`` following on),
    e.g. the chunks a Dask cluster ran: the same value one call over all the trials gives.

    Raises:
        InvalidInputError: The parts are not consecutive chunks of one run (other kinds, nominal,
            noise, ball or kept samples; a gap or an overlap in the trials).
    """
    if not parts:
        raise InvalidInputError("concatenate needs at least one part")
    first = parts[0]
    at = first.first_trial
    for part in parts:
        if type(part) is not type(first) or part.nominal is not first.nominal and not np.array_equal(
                part.nominal.p, first.nominal.p) or part.seed != first.seed:
            raise InvalidInputError("concatenate takes chunks of one Monte Carlo (the same kind, nominal and seed)")
        if part.first_trial != at:
            raise InvalidInputError(f"a chunk starts at trial {part.first_trial}, expected {at}: the chunks must "
                                    "follow on, in order")
        at += part.trials

    def optional(name: str) -> np.ndarray | None:
        arrays = [getattr(part, name) for part in parts]
        return None if any(a is None for a in arrays) else np.concatenate(arrays)

    def required(name: str) -> np.ndarray:
        return np.concatenate([getattr(part, name) for part in parts])

    if isinstance(first, StreamedRollouts):
        streamed = [part for part in parts if isinstance(part, StreamedRollouts)]
        if any(not np.array_equal(part.kept, first.kept) or not np.array_equal(part.target, first.target)
               for part in streamed):
            raise InvalidInputError("concatenate takes streamed chunks that kept the same samples for the same ball")
        if any(part.contact_radius != first.contact_radius for part in streamed):
            raise InvalidInputError("concatenate takes streamed chunks that kept the first passes for one radius")
        return dataclasses.replace(first, miss=required("miss"), p_kept=required("p_kept"),
                                   diverged=optional("diverged"), saturated=optional("saturated"),
                                   first_pass_miss=optional("first_pass_miss"))
    return dataclasses.replace(first, p=required("p"), q=optional("q"), v=optional("v"), diverged=optional("diverged"),
                               saturated=optional("saturated"))
