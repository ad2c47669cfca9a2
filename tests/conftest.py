import numpy as np
import pytest

import sfcore
from sfcore.experiments import reference_line, reference_plan

Q0_PAPER = np.array([0.988, -1.977])  # DESIGN.md: the posture at p0 = (0.22, 0) on theta2 < 0


@pytest.fixture(scope="session")
def sr402dd():
    return sfcore.Arm.sr402dd()


@pytest.fixture(scope="session")
def ur5():
    return sfcore.Arm.from_example("ur5")


@pytest.fixture(scope="session")
def line(sr402dd):
    return reference_line(sr402dd)


@pytest.fixture(scope="session")
def plan(sr402dd):
    return reference_plan(sr402dd)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
