"""Torque-noise models for the Monte Carlo simulation."""

from __future__ import annotations

import abc
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .arguments import as_real_array, per_joint
from .draws import BLOCK as STREAM_TRIALS
from .draws import block_draws
from .exceptions import InvalidInputError

#: The noise models, as the config's ``noise.kind`` names them.
NOISE_KINDS = ("constant", "signal_dependent", "actuator")
#: The actuator model's defaults (docs/noise.md gives the sources): a floor of 1 % of each joint's
#: URDF effort limit (its standard deviation) and a signal-dependent share of 5 % of the command.
ACTUATOR_FLOOR_SHARE = 0.01
ACTUATOR_TORQUE_FRACTION = 0.05


class NoiseModel(abc.ABC):
    """Joint-torque noise ``w(t)``, sampled once per noise period and held in between.

    Subclasses draw the samples of trial ``k`` from a stream that depends only on ``k`` (and
    the model's seed), so a trial's noise does not depend on the batch it is simulated in.
    """

    @abc.abstractmethod
    def sample(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """Noise samples for the given trial indices.

        Args:
            trials: Trial indices, shape ``(K,)``.
            periods: Number of noise periods to draw.
            n: Number of joints.

        Returns:
            Torque noise, shape ``(K, periods, n)`` [N m].
        """

    def sample_by_period(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """The same samples laid out period by period, shape ``(periods, K, n)`` [N m] (C order):
        each period's noise for the whole batch is one contiguous block, as the simulator reads it.
        """
        return np.ascontiguousarray(self.sample(trials, periods, n).transpose(1, 0, 2))

    # What the simulator and the prediction ask of a model (they never ask what class it is).
    #: The noise also grows with each trial's command: the simulator then adds
    #: ``|command| x command_draws`` to `sample`'s part (`SignalDependentNoise`).
    depends_on_command: bool = False

    def floor_variance(self, n: int) -> np.ndarray | None:
        """The variance of the part that does not depend on the command, per joint, shape ``(n,)``
        [N^2 m^2]; None for a model that only samples (it cannot be predicted).
        """
        return None

    def command_share(self, n: int) -> np.ndarray:
        """``c`` per joint, shape ``(n,)``: the command-dependent part's standard deviation per unit
        of command (zero for a model that does not depend on it).
        """
        return np.zeros(n)

    def command_draws(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """``c ε1`` period by period, shape ``(periods, K, n)``, for a model that
        `depends_on_command`: times ``|command|`` it is the command-dependent part.
        """
        raise NotImplementedError(f"{type(self).__name__} does not depend on the command")

    def standard_draws(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The samples trial-major as ``(draws (K, periods, n), std (n,))``, their product the
        noise [N m]: the feed-forward kernel scales the draws itself.
        """
        return self.sample(trials, periods, n), np.ones(n)

    def command_standard_draws(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """`command_draws` trial-major as ``(draws (K, periods, n), share (n,))``, their product
        ``c ε1``: the closed loop's whole-horizon kernel scales them itself, one block of trials at
        a time.
        """
        return np.ascontiguousarray(self.command_draws(trials, periods, n).transpose(1, 0, 2)), np.ones(n)

    def replaced(self, variance: float | np.ndarray | None = None, seed: int | None = None) -> NoiseModel:
        """The same model with another floor ``variance`` [N^2 m^2] or ``seed`` (None keeps it):
        what a calibration scales and a planner's own trials reseed.

        Raises:
            InvalidInputError: A model without those parameters, asked to change them.
        """
        if variance is None and seed is None:
            return self
        raise InvalidInputError(f"{type(self).__name__} has no floor variance or seed to replace; give the model "
                                f"itself instead of a variance or seed")


class GaussianNoise(NoiseModel):
    """Zero-mean Gaussian torque noise, independent per joint and per period.

    Trials come in blocks of `BLOCK` = 64: trial ``k`` is row ``k % 64`` of the
    ``(64, periods, n)`` standard normals drawn by ``numpy.random.default_rng([seed, k // 64])``.
    Its noise is therefore reproducible and independent of how trials are batched, chunked or
    distributed, while a generator is created once per 64 trials rather than once per trial.

    Args:
        variance: Variance per joint, a scalar or shape ``(n,)`` [N^2 m^2].
        seed: Non-negative integer seed.
    """

    def __init__(self, variance: float | np.ndarray, seed: int = 0):
        var = np.atleast_1d(as_real_array(variance, "noise variance"))
        if var.ndim != 1 or var.size == 0 or not np.all(np.isfinite(var)) or np.any(var < 0):
            raise InvalidInputError(f"noise variance should be finite and >= 0 [N^2 m^2], got {variance}")
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidInputError(f"seed should be a non-negative integer, got {seed!r}")
        self.variance = var
        self.seed = int(seed)

    def per_joint(self, n: int) -> np.ndarray:
        """The variance of each of ``n`` joints, shape ``(n,)`` [N^2 m^2]."""
        if self.variance.size not in (1, n):
            raise InvalidInputError(
                f"noise variance has {self.variance.size} entries for an arm with n = {n} joints"
            )
        return np.broadcast_to(self.variance, (n,)).copy()

    BLOCK = STREAM_TRIALS

    def floor_variance(self, n: int) -> np.ndarray:
        """See `NoiseModel.floor_variance`: the variance, shape ``(n,)`` [N^2 m^2]."""
        return self.per_joint(n)

    def standard_draws(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """See `NoiseModel.standard_draws` (`standard_by_trial`)."""
        return self.standard_by_trial(trials, periods, n)

    def replaced(self, variance: float | np.ndarray | None = None, seed: int | None = None) -> GaussianNoise:
        """See `NoiseModel.replaced`."""
        return GaussianNoise(self.variance if variance is None else variance, self.seed if seed is None else seed)

    def sample(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """See `NoiseModel.sample`."""
        return self.sample_by_period(trials, periods, n).transpose(1, 0, 2).copy()

    def standard_by_trial(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The standard normal draws of ``trials`` trial-major, ``(K, periods, n)``, and the
        standard deviation per joint ``(n,)`` [N m]: the noise is their product (the numbers of
        `sample`). Consecutive trials of one block are a view of its draws: no copy.
        """
        return by_trial(trials, periods, n, lambda block: [self.seed, block]), np.sqrt(self.per_joint(n))

    def sample_by_period(self, trials: np.ndarray, periods: int, n: int,
                         threads: int | None = None) -> np.ndarray:
        """See `NoiseModel.sample_by_period`; blocks are drawn on ``threads`` threads
        (default: all cores; numpy's generators release the GIL), which changes no number.
        """
        std = np.sqrt(self.per_joint(n))
        trials = np.asarray(trials, dtype=int)
        out = np.empty((periods, len(trials), n))
        blocks = trials // self.BLOCK

        def draw(block: int) -> None:
            rows = np.flatnonzero(blocks == block)
            picked = trials[rows] % self.BLOCK
            draws = block_draws([self.seed, int(block)], periods, n, int(picked.max()) + 1)
            if rows.size and rows[-1] - rows[0] == rows.size - 1 and np.all(np.diff(picked) == 1):
                # the usual case, consecutive trials: one strided copy, scaled on the way
                np.multiply(draws[picked[0]:picked[-1] + 1].transpose(1, 0, 2), std,
                            out=out[:, rows[0]:rows[-1] + 1])
            else:
                out[:, rows] = draws[picked].transpose(1, 0, 2) * std

        unique = [int(b) for b in np.unique(blocks)]
        workers = min(len(unique), threads or os.cpu_count() or 1)
        if workers <= 1:
            for block in unique:
                draw(block)
        else:
            with ThreadPoolExecutor(workers) as pool:
                list(pool.map(draw, unique))
        return out


class SignalDependentNoise(NoiseModel):
    """Torque noise whose spread grows with the command (Harris & Wolpert 1998; Todorov & Jordan
    2002): joint ``i`` gets ``w_i = σ0_i ε0_i + c_i |τ_i| ε1_i``, ``τ`` the torque commanded at
    that control step (feed-forward, plus feedback under a controller), ``ε0`` and ``ε1``
    independent standard normal draws held over each noise period.

    ``ε0`` is `GaussianNoise`'s stream of the same seed, so with ``c = 0`` the noise is
    `GaussianNoise(floor_variance, seed)`'s, bit for bit; ``ε1`` is a second stream of the same
    layout (``default_rng([seed, k // 64, 1])``): reproducible per trial, whatever the batching.

    Args:
        floor_variance: ``σ0²`` per joint, a scalar or shape ``(n,)`` [N^2 m^2].
        torque_fraction: ``c`` per joint, a scalar or shape ``(n,)`` (dimensionless, >= 0).
        seed: Non-negative integer seed.
    """

    def __init__(self, floor_variance: float | np.ndarray, torque_fraction: float | np.ndarray, seed: int = 0):
        self.floor = GaussianNoise(floor_variance, seed)
        fraction = np.atleast_1d(np.asarray(torque_fraction, dtype=float))
        if fraction.ndim != 1 or not np.all(np.isfinite(fraction)) or np.any(fraction < 0):
            raise InvalidInputError(f"torque_fraction should be finite and >= 0 (dimensionless), got {torque_fraction}")
        self.torque_fraction = fraction
        self.seed = int(seed)
        self.variance = self.floor.variance

    @classmethod
    def actuator(cls, effort_limits: np.ndarray, floor_share: float = ACTUATOR_FLOOR_SHARE,
                 torque_fraction: float | np.ndarray = ACTUATOR_TORQUE_FRACTION, seed: int = 0) -> SignalDependentNoise:
        """Noise grounded in the actuators: a floor whose standard deviation is ``floor_share`` of
        each joint's effort limit (torque ripple, current-sensor noise), plus ``torque_fraction`` of
        the command (Harris & Wolpert 1998; Jones, Hamilton & Wolpert 2002), docs/noise.md.

        Args:
            effort_limits: Each joint's effort limit, shape ``(n,)`` [N m], all > 0.
            floor_share: ``σ0_i / effort_limit_i`` (dimensionless, >= 0).
            torque_fraction: ``c``, a scalar or shape ``(n,)`` (dimensionless, >= 0).
            seed: Non-negative integer seed.

        Raises:
            InvalidInputError: A limit that is not finite and > 0, or a negative share.
        """
        limits = np.atleast_1d(np.asarray(effort_limits, dtype=float))
        if limits.ndim != 1 or not np.all(np.isfinite(limits)) or np.any(limits <= 0):
            raise InvalidInputError(f"the actuator noise needs every joint's effort limit > 0 [N m], got {limits}")
        if not (np.isfinite(floor_share) and floor_share >= 0):
            raise InvalidInputError(f"floor_share should be a finite share >= 0 of the effort limit, got {floor_share}")
        return cls((floor_share * limits) ** 2, torque_fraction, seed)

    @classmethod
    def matching(cls, variance: float | np.ndarray, tau: np.ndarray, floor_share: float = 0.2, seed: int = 0,
                 per_joint: bool = False) -> SignalDependentNoise:
        """The noise whose variance over the torques ``tau`` ``(T, n)`` [N m] is ``variance``
        [N^2 m^2]: the floor ``floor_share variance`` and ``c = sqrt((1 - floor_share) variance /
        mean τ²)``. By default one ``c`` for every joint, the variance matched on average over the
        joints (a coefficient of variation, as in the motor-control models); ``per_joint`` matches
        each joint's (a joint that barely works, a wrist, then gets a ``c`` of 10 or more, which
        under stiff feedback makes the noise larger than the command).
        """
        tau = np.asarray(tau, dtype=float)
        variance = np.asarray(variance, dtype=float)
        mean_square = np.mean(tau**2, axis=0) if per_joint else np.mean(tau**2)
        fraction = np.sqrt((1 - floor_share) * variance / np.maximum(mean_square, 1e-18))
        return cls(floor_share * variance, fraction, seed)

    depends_on_command = True

    def per_joint(self, n: int) -> np.ndarray:
        """The floor variance ``σ0²`` of each of ``n`` joints, shape ``(n,)`` [N^2 m^2]."""
        return self.floor.per_joint(n)

    def floor_variance(self, n: int) -> np.ndarray:
        """See `NoiseModel.floor_variance`: ``σ0²``, shape ``(n,)`` [N^2 m^2]."""
        return self.per_joint(n)

    def command_share(self, n: int) -> np.ndarray:
        """See `NoiseModel.command_share`: ``c``, shape ``(n,)``."""
        return self.fraction_per_joint(n)

    def command_draws(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """See `NoiseModel.command_draws` (`scaled_draws`)."""
        return self.scaled_draws(trials, periods, n)

    def replaced(self, variance: float | np.ndarray | None = None, seed: int | None = None) -> SignalDependentNoise:
        """See `NoiseModel.replaced`: ``c`` kept."""
        return SignalDependentNoise(self.variance if variance is None else variance, self.torque_fraction,
                                    self.seed if seed is None else seed)

    def fraction_per_joint(self, n: int) -> np.ndarray:
        """``c`` of each of ``n`` joints, shape ``(n,)``."""
        if self.torque_fraction.size not in (1, n):
            raise InvalidInputError(f"torque_fraction has {self.torque_fraction.size} entries for an arm with "
                                    f"n = {n} joints (give 1 or {n})")
        return np.broadcast_to(self.torque_fraction, (n,)).copy()

    def variance_at(self, tau: np.ndarray) -> np.ndarray:
        """The noise variance ``σ0² + c² τ²`` at torques ``tau`` ``(..., n)`` [N^2 m^2]."""
        n = tau.shape[-1]
        return self.per_joint(n) + self.fraction_per_joint(n) ** 2 * tau**2

    def sample(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """The floor's samples ``σ0 ε0``, shape ``(K, periods, n)`` [N m]: the part that does not
        depend on the torque (the simulator adds ``c |τ| ε1`` from `scaled_draws`).
        """
        return self.floor.sample(trials, periods, n)

    def sample_by_period(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """``σ0 ε0`` period by period, ``(periods, K, n)`` [N m]."""
        return self.floor.sample_by_period(trials, periods, n)

    def standard_draws(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """See `NoiseModel.standard_draws`: the floor's draws ``ε0`` and ``σ0``."""
        return self.floor.standard_by_trial(trials, periods, n)

    def command_standard_draws(self, trials: np.ndarray, periods: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """See `NoiseModel.command_standard_draws`: ``ε1`` trial-major and ``c`` (the numbers of
        `scaled_draws`).
        """
        return by_trial(trials, periods, n, lambda block: [self.seed, block, 1]), self.fraction_per_joint(n)

    def scaled_draws(self, trials: np.ndarray, periods: int, n: int) -> np.ndarray:
        """``c ε1`` period by period, shape ``(periods, K, n)``: times ``|τ|`` it is the
        torque-dependent part.
        """
        fraction = self.fraction_per_joint(n)
        trials = np.asarray(trials, dtype=int)
        out = np.empty((periods, len(trials), n))
        blocks = trials // GaussianNoise.BLOCK
        for block in np.unique(blocks):
            rows = np.flatnonzero(blocks == block)
            picked = trials[rows] % GaussianNoise.BLOCK
            draws = block_draws([self.seed, int(block), 1], periods, n, int(picked.max()) + 1)
            out[:, rows] = draws[picked].transpose(1, 0, 2) * fraction
        return out


def by_trial(trials: np.ndarray, periods: int, n: int, key: Callable[[int], list[int]]) -> np.ndarray:
    """The standard normal draws of ``trials`` trial-major, ``(K, periods, n)``: trial ``k`` is row
    ``k % 64`` of the ``(64, periods, n)`` draws of ``numpy.random.default_rng(key(k // 64))``.
    Consecutive trials of one block are a view of its draws: no copy.
    """
    trials = np.asarray(trials, dtype=int)
    blocks = trials // GaussianNoise.BLOCK
    parts = []
    for block in np.unique(blocks):
        picked = trials[blocks == block] % GaussianNoise.BLOCK
        draws = block_draws(key(int(block)), periods, n, int(picked.max()) + 1)
        consecutive = np.all(np.diff(picked) == 1)
        parts.append(draws[picked[0]:picked[-1] + 1] if consecutive else draws[picked])
    order = np.argsort(blocks, kind="stable")
    joined = parts[0] if len(parts) == 1 else np.concatenate(parts)
    if np.any(order != np.arange(len(trials))):
        joined = joined[np.argsort(order, kind="stable")]
    return joined


def noise_terms(n: int, noise_variance: float | np.ndarray | None,
                noise: NoiseModel | None) -> tuple[np.ndarray, np.ndarray | None]:
    """What a prediction needs of the noise of an ``n``-joint arm: the floor's variance per joint
    ``(n,)`` [N^2 m^2], and ``c`` per joint ``(n,)`` for a model that `depends_on_command` (else
    None), from ``noise_variance`` or from a `NoiseModel`'s `floor_variance` and `command_share`.

    Raises:
        InvalidInputError: Neither is given, ``noise`` is not a model, or it gives no variance.
    """
    if noise is not None and not isinstance(noise, NoiseModel):
        raise InvalidInputError(f"noise should be a sfcore.NoiseModel, got {type(noise).__name__}")
    if noise is not None:
        floor = noise.floor_variance(n)
        if floor is None:
            raise InvalidInputError(f"{type(noise).__name__} gives no floor_variance(n): the prediction needs the "
                                    f"noise's variance (implement floor_variance, and command_share if it grows "
                                    f"with the command)")
        noise_variance = floor
    elif noise_variance is None:
        raise InvalidInputError("give noise_variance (variance per joint [N^2 m^2]) or a noise model (noise=)")
    fraction = noise.command_share(n) if noise is not None and noise.depends_on_command else None
    return per_joint(noise_variance, "noise_variance (torque-noise variance per joint [N^2 m^2])", n), fraction
