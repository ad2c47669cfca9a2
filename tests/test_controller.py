"""What a controller is (sfcore.controller): the Monte Carlo and the prediction run any
`LinearFeedback` subclass through its gains alone, the same to the bit as the built-in law with
those gains; `make_controller` finds every subclass by its kind."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

import sfcore
from sfcore.control import PD
from sfcore.controller import CONTROLLER_CLASSES, LinearFeedback, make_controller
from sfcore.prediction import propagate_covariance


@dataclass(frozen=True)
class SamePD(LinearFeedback):
    """PD's gains, given through the interface only."""

    kind: ClassVar[str] = "same_pd_test"
    kp: float = 0.0
    kd: float = 0.0

    def feedback_gains(self, arm, trajectory, lin):
        steps = max(trajectory.n_samples - 1, 1)
        gain = np.hstack([self.kp * np.eye(arm.n), self.kd * np.eye(arm.n)])
        return np.broadcast_to(gain, (steps, arm.n, 2 * arm.n)).copy()


@dataclass(frozen=True)
class Wrong(LinearFeedback):
    kind: ClassVar[str] = "wrong_shape_test"

    def feedback_gains(self, arm, trajectory, lin):
        return np.zeros((2, 2))


@pytest.fixture(scope="module")
def case():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    line = sfcore.plan_straight_line(arm, [0.22, 0.0], [0.30, 0.20], 0.3)
    return arm, line


def test_a_linear_law_given_by_its_gains_is_pd_to_the_bit(case):
    arm, line = case
    ours, pd = SamePD(kp=40.0, kd=4.0), PD(kp=40.0, kd=4.0)
    a = sfcore.monte_carlo(arm, line, 25.0, 64, controller=ours)
    b = sfcore.monte_carlo(arm, line, 25.0, 64, controller=pd)
    np.testing.assert_array_equal(a.p, b.p)
    pa = propagate_covariance(arm, line, 25.0, controller=ours)
    pb = propagate_covariance(arm, line, 25.0, controller=pd)
    np.testing.assert_array_equal(pa.covariance, pb.covariance)
    assert not np.allclose(b.p, sfcore.monte_carlo(arm, line, 25.0, 64).p)  # the feedback acts


def test_make_controller_finds_a_subclass_by_its_kind_and_refuses_bad_gains_before_work(case):
    arm, line = case
    assert CONTROLLER_CLASSES["same_pd_test"] is SamePD
    assert make_controller("same_pd_test", kp=1.0) == SamePD(kp=1.0)
    with pytest.raises(sfcore.InvalidInputError, match="one of .*'pd'.*'same_pd_test'"):
        make_controller("mpc")
    with pytest.raises(sfcore.InvalidInputError, match=r"feedback_gains should be finite, shape \(\d+, 2, 4\)"):
        sfcore.monte_carlo(arm, line, 25.0, 8, controller=Wrong())


def test_to_dict_gives_the_parameters_not_the_class_flags():
    assert PD(kp=1.0, kd=2.0).to_dict() == {"kind": "pd", "delay": 0.0, "saturate": False, "allow_unstable": False,
                                            "kp": 1.0, "kd": 2.0}
    assert PD.feeds_back and not sfcore.FeedForward.feeds_back
