"""The noise kinds (sfcore.runs.noises): each a model built for the arm, its table read against
its own keys (the actuator's share of the command defaults to 0.05); the prediction and the
Monte Carlo ask the model, never its class."""

import numpy as np
import pytest

import sfcore
from sfcore.noise import GaussianNoise, NoiseModel, SignalDependentNoise
from sfcore.prediction import propagate_covariance
from sfcore.runs import Scenario, load_config
from sfcore.runs.noises import NOISES, ActuatorNoiseOptions


def test_each_kind_builds_its_model_from_its_own_keys():
    base = load_config("paper_hitting")
    assert isinstance(Scenario(base).noise, GaussianNoise)
    loud = Scenario(base.with_overrides({"noise.kind": "signal_dependent", "noise.torque_fraction": 0.1}))
    assert isinstance(loud.noise, SignalDependentNoise) and loud.torque_fraction.tolist() == [0.1, 0.1]
    actuator = load_config("ur5_physical")
    assert isinstance(actuator.noise, ActuatorNoiseOptions) and actuator.noise.torque_fraction == (0.05,)
    assert NOISES["actuator"].saturates and not NOISES["constant"].saturates


def test_a_kinds_required_key_and_another_kinds_key_are_named():
    base = load_config("paper_hitting")
    with pytest.raises(sfcore.runs.ConfigError, match="noise.floor_share does not apply to kind = 'constant'"):
        base.with_overrides({"noise.floor_share": 0.02})
    with pytest.raises(sfcore.runs.MissingConfigKeyError, match="noise.variance is required for kind = 'constant'"):
        sfcore.runs.config.from_dict({**base.raw, "noise": {"seed": 0}})


class Halved(NoiseModel):
    """A model the prediction knows only through the interface: Gaussian of a given variance."""

    def __init__(self, variance):
        self.inner = GaussianNoise(variance)

    def sample(self, trials, periods, n):
        return self.inner.sample(trials, periods, n)

    def floor_variance(self, n):
        return self.inner.floor_variance(n)


def test_the_prediction_and_the_monte_carlo_ask_the_model_not_its_class():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    line = sfcore.plan_straight_line(arm, [0.22, 0.0], [0.30, 0.20], 0.3)
    ours = propagate_covariance(arm, line, noise=Halved(25.0))
    np.testing.assert_array_equal(ours.covariance, propagate_covariance(arm, line, 25.0).covariance)
    np.testing.assert_array_equal(sfcore.monte_carlo(arm, line, noise=Halved(25.0), trials=64).p,
                                  sfcore.monte_carlo(arm, line, 25.0, 64).p)

    class Silent(NoiseModel):
        def sample(self, trials, periods, n):
            return np.zeros((len(trials), periods, n))

    with pytest.raises(sfcore.InvalidInputError, match="gives no floor_variance"):
        propagate_covariance(arm, line, noise=Silent())
