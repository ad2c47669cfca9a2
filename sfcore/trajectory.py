"""The `Trajectory`: the one currency between planners, simulation, metrics and viz."""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arguments import as_path, as_real_array
from .display import Summary, summary, vector
from .exceptions import InvalidInputError

_ARRAYS = ("t", "q", "v", "a", "tau", "p", "p_dot")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A nominal motion sampled at the control period.

    Sample ``k`` is at time ``t[k] = k * dt``; the torque ``tau[k]`` is held over
    ``[t[k], t[k+1])`` when the trajectory is played back (zero-order hold).

    Attributes:
        t: Sample times, shape ``(T,)`` [s], starting at 0.
        q: Joint positions, shape ``(T, n)`` [rad or m] (plain angles; see `sfcore.Arm`).
        v: Joint velocities, shape ``(T, n)`` [rad/s or m/s].
        a: Joint accelerations, shape ``(T, n)`` [rad/s^2 or m/s^2].
        tau: Nominal (feed-forward) joint torques, shape ``(T, n)`` [N m or N].
        p: End-point positions on the output axes, shape ``(T, m)`` [m].
        p_dot: End-point velocities ``J(q) v``, shape ``(T, m)`` [m/s].
        dt: Control period [s].
        source: What produced it, e.g. ``"straight_line"`` or ``"potential_field"``.
        status: ``"ok"`` for a motion that did what it was asked; planners document others.
        hit_time: Time at which the end point first reached the target [s], or None.
        target: The hit point, shape ``(m,)`` [m], or None.
        params: The planner's parameters (JSON-serialisable), for the record.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    p: np.ndarray
    p_dot: np.ndarray
    dt: float
    source: str
    status: str = "ok"
    hit_time: float | None = None
    target: np.ndarray | None = None
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        steps = self.t.shape[0]
        for name in _ARRAYS[1:]:
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[0] != steps:
                raise InvalidInputError(
                    f"Trajectory.{name} should have shape ({steps}, ·), its shape is {arr.shape}"
                )

    def _summary(self) -> Summary:
        if self.hit_time is not None:
            hit = f"hit at {self.hit_time:.3f} s"
        elif self.target is not None and np.allclose(self.target, self.p[-1], atol=1e-6):
            # a line's target is its end point: it does what it was asked, there is no ball to hit
            hit = f"passes its end point at {self.duration:.3f} s"
        else:
            hit = "no hit"
        rows = [("samples", f"{self.n_samples} every {1e3 * self.dt:g} ms, {self.duration:.3f} s"),
                ("joints, outputs", f"n = {self.q.shape[1]}, m = {self.p.shape[1]}"),
                ("end point [m]", f"{vector(self.p[0])} -> {vector(self.p[-1])}")]
        if self.target is not None:
            rows.append(("target [m]", vector(self.target)))
        rows.append(("peak |tau| [N m]", vector(np.abs(self.tau).max(axis=0), ".2f")))
        return summary(f"Trajectory '{self.source}': status {self.status!r}, {hit}", rows)

    def __repr__(self) -> str:
        return self._summary().text()

    def format(self) -> str:
        """A few lines: status, hit, samples, end points, peak torques."""
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    @property
    def n_samples(self) -> int:
        """Number of samples T."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    def tangent(self, min_speed: float = 1e-9) -> np.ndarray:
        """Unit tangent of the path, ``p_dot / |p_dot|``, shape ``(T, m)``; NaN where the end point
        is at rest (speed below ``min_speed`` [m/s]).
        """
        speed = np.linalg.norm(self.p_dot, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(speed > min_speed, self.p_dot / speed, np.nan)

    def index_at(self, time: ArrayLike) -> np.ndarray:
        """Index of the sample nearest to each ``time`` [s]; error if outside ``[0, duration]``."""
        time = np.atleast_1d(as_real_array(time, "time"))
        if not np.all(np.isfinite(time)):  # NaN compares False and would become a garbage index
            raise InvalidInputError(f"times should be finite, got {time}")
        if np.any(time < -0.5 * self.dt) or np.any(time > self.duration + 0.5 * self.dt):
            raise InvalidInputError(
                f"times {time} are outside the trajectory's [0, {self.duration:.4f}] s"
            )
        return np.rint(time / self.dt).astype(int)

    def replace(self, **changes: Any) -> Trajectory:
        """A copy with some fields replaced (validated like a new one)."""
        return replace(self, **changes)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the trajectory to a ``.npz`` file (written atomically) and return its path."""
        path = as_path(path, "path")
        meta = {"dt": self.dt, "source": self.source, "status": self.status,
                "hit_time": self.hit_time, "params": self.params}
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        if self.target is not None:
            arrays["target"] = self.target
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a trajectory written by `save`.

        Raises:
            InvalidInputError: No such file, or not a file that `save` wrote.
        """
        path = as_path(path, "path")
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {name: data[name] for name in _ARRAYS}
                target = data["target"] if "target" in data else None
        except FileNotFoundError:
            raise InvalidInputError(f"no trajectory file at {path}") from None
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
            raise InvalidInputError(f"{path} is not a trajectory written by Trajectory.save ({exc})") from None
        return cls(**arrays, target=target, **meta)

    def to_dict(self) -> dict[str, Any]:
        """Metadata as a JSON-friendly dict (no arrays)."""
        out = {k: v for k, v in asdict(self).items() if k not in _ARRAYS}
        out["target"] = None if self.target is None else self.target.tolist()
        out["n_samples"] = self.n_samples
        return out
