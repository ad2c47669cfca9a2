"""A toy noise kind: uniform torque noise in [-h, h]: one file, one `register` line."""

from dataclasses import dataclass

import numpy as np

from sfcore.noise import NoiseModel
from sfcore.runs.noises import NoiseKind, NoiseOptions
from sfcore.runs.registry import register
from sfcore.runs.schema import key, must_be_positive


class UniformNoise(NoiseModel):
    """Uniform in ``[-h, h]`` per joint and period; trial ``k`` draws from ``default_rng([seed, k])``."""

    def __init__(self, half_width: float, seed: int):
        self.half_width, self.seed = half_width, seed

    def sample(self, trials, periods, n):
        return np.stack([np.random.default_rng([self.seed, int(k)]).uniform(-self.half_width, self.half_width,
                                                                             (periods, n)) for k in trials])

    def floor_variance(self, n):
        return np.full(n, self.half_width**2 / 3.0)


@dataclass(frozen=True, kw_only=True)
class UniformOptions(NoiseOptions):
    half_width: float = key("float", 1.0, must_be_positive, "the noise's bound h [N m]")


register(NoiseKind("uniform", lambda o, arm: UniformNoise(o.half_width, o.seed), UniformOptions,
                   doc="uniform torque noise in [-h, h]"))
