"""The home posture (sfcore.posture): kept when well conditioned, moved off a singularity to a
maximum of the manipulability, inside the limits."""

import numpy as np
import pytest

import sfcore
from sfcore.posture import PULL, conditioning, generic_rank, neutral_posture, well_conditioned_posture

L1, L2 = 0.4, 0.3


def planar_jacobian(q):
    """The closed form of a planar two-link arm: det J = l1 l2 sin q2."""
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def test_the_neutral_posture_is_zero_or_the_middle_of_a_range_without_zero():
    assert np.array_equal(neutral_posture([-1.0, 0.5, -np.inf], [1.0, 1.5, np.inf]), [0.0, 1.0, 0.0])


def test_a_stretched_planar_arm_bends_its_elbow_to_the_manipulability_maximum():
    """Manipulability |det J| = l1 l2 |sin q2| is largest at q2 = +-pi/2; with the pull to the
    neutral posture, -log|sin q2| + PULL q2^2 is least where cot|q2| = 2 PULL |q2| (closed form),
    and q1 stays where it was."""
    inf = np.full(2, np.inf)
    q = well_conditioned_posture(planar_jacobian, -inf, inf)
    assert abs(1.0 / np.tan(abs(q[1])) - 2 * PULL * abs(q[1])) < 1e-4
    assert 1.5 < abs(q[1]) < np.pi / 2
    assert abs(q[0]) < 1e-3
    assert conditioning(planar_jacobian(q), 2) > 0.3  # l2/l1-dependent; 0 when stretched


def test_the_limits_and_their_margin_are_kept():
    """Allowed q2 in [-1, 1]: the maximum is beyond the range, so the home stays inside it, away
    from the limit by the log barrier and the margin."""
    q = well_conditioned_posture(planar_jacobian, np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert 0.3 < abs(q[1]) < 0.95 and abs(q[0]) < 0.95


def test_a_well_conditioned_neutral_posture_is_kept_exactly():
    start = np.array([0.2, 1.2])
    inf = np.full(2, np.inf)
    assert np.array_equal(well_conditioned_posture(planar_jacobian, -inf, inf, neutral=start), start)


def test_the_rank_is_that_of_generic_postures():
    """A planar arm asked for three axes has rank 2 everywhere: that is not a singularity."""
    def three_axes(q):
        return np.vstack([planar_jacobian(q), np.zeros(2)])
    inf = np.full(2, np.inf)
    assert generic_rank(three_axes, -inf, inf) == 2


@pytest.mark.parametrize("name", ["double_pendulum_simple", "finger_edu", "TwoDofs", "borinot_flying_arm_2"])
def test_small_arms_by_file_name_get_a_home_inside_their_limits_and_off_singularities(name):
    arm = sfcore.Arm.from_example(name)
    rank = generic_rank(arm.jacobian, arm.lower_limits, arm.upper_limits)
    assert conditioning(arm.jacobian(arm.q_home), rank) > 0.05
    assert np.all(arm.q_home >= arm.lower_limits) and np.all(arm.q_home <= arm.upper_limits)


def test_a_given_home_is_kept():
    arm = sfcore.Arm.from_example("finger_edu", q_home=[0.0, 0.0, 0.0])
    assert np.array_equal(arm.q_home, np.zeros(3))


def test_of_two_mirror_maxima_the_lexicographically_smallest_is_the_home():
    """Issue 30: a stretched planar arm has two mirror maxima, q2 = +-1.37 (with the pull); which one
    a search reaches from the singular start was decided by rounding in the BLAS kernel. The rule:
    of the optima tied within 1e-7 in cost, the smallest posture joint by joint, equal within 1e-6."""
    inf = np.full(2, np.inf)
    q = well_conditioned_posture(planar_jacobian, -inf, inf)
    assert q[1] < 0 and abs(q[0]) < 1e-9


def test_the_home_is_polished_to_the_optimum_not_left_at_the_searchs_tolerance():
    """The polished home satisfies the closed form cot|q2| = 2 PULL |q2| to 1e-9, where the
    quasi-Newton search alone stopped within about 1e-5 of it."""
    inf = np.full(2, np.inf)
    q = well_conditioned_posture(planar_jacobian, -inf, inf)
    assert abs(1.0 / np.tan(abs(q[1])) - 2 * PULL * abs(q[1])) < 1e-9


def test_choose_optimum_breaks_ties_by_a_rule_and_keeps_a_clear_winner():
    from sfcore.posture import choose_optimum

    def cost(q):
        return float(q[1] ** 2 - 1) ** 2 + 1e-3 * (q[0] == 5.0)

    tied = [np.array([3e-8, 1.0]), np.array([-3e-8, -1.0])]
    assert choose_optimum(tied, cost)[1] == -1.0
    assert choose_optimum(tied[::-1], cost)[1] == -1.0  # the order found does not matter
    assert choose_optimum([np.array([5.0, -1.0]), np.array([0.0, 1.0])], cost)[1] == 1.0  # a better cost wins
