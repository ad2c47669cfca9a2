from types import SimpleNamespace

import numpy as np
import pytest

import sfcore
from sfcore.runs import Scenario, load_config

Q0_PAPER = np.array([0.988, -1.977])  # DESIGN.md: the posture at p0 = (0.22, 0) on theta2 < 0

# The paper's numbers, read from its shipped configs (the one description of its experiments).
_V, _III_B = load_config("paper_hitting"), load_config("paper_error_direction")
PAPER = SimpleNamespace(
    p0=tuple(_V.task.start), ph=tuple(_V.task.target), pf=tuple(_V.motion("straight_line").end),
    duration=_V.motion("straight_line").duration, ball_diameter=_V.task.ball_diameter, hit_radius=_V.task.hit_radius,
    sample_times=tuple(_III_B.outputs.cloud_times),
)


@pytest.fixture(scope="session")
def sr402dd():
    return sfcore.Arm.sr402dd()


@pytest.fixture(scope="session")
def ur5():
    return sfcore.Arm.from_example("ur5")


@pytest.fixture(scope="session")
def section_v():
    """The paper's section V (the shipped paper_hitting config)."""
    return Scenario(_V)


@pytest.fixture(scope="session")
def section_iii_b():
    """The paper's section III-B (the shipped paper_error_direction config)."""
    return Scenario(_III_B)


@pytest.fixture(scope="session")
def line(section_iii_b):
    return section_iii_b.plan("straight_line")


@pytest.fixture(scope="session")
def plan(section_v):
    return section_v.plan("planned")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
