"""The compiled batched ABA (sfcore.aba) against Pinocchio's, on every registry arm and a chain of
mixed, tilted joints; threads do not change a number; Monte Carlo with either engine agrees."""

import numpy as np
import pytest

import sfcore
from sfcore.aba import ChainDynamics
from sfcore.aba_lanes import aba_batch
from sfcore.robots import EXAMPLE_ARMS


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_compiled_aba_matches_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q = rng.uniform(-np.pi, np.pi, (50, arm.n))
    v = rng.normal(0, 2, (50, arm.n))
    tau = rng.normal(0, 5, (50, arm.n))
    reference = arm.forward_dynamics_batch(q, v, tau)
    compiled = aba_batch(arm.dynamics, q, v, tau, np.empty_like(q))
    np.testing.assert_allclose(compiled, reference, rtol=1e-10, atol=1e-10 * np.abs(reference).max())
    # one thread or two: the same numbers, bit for bit (each trial is computed alone)
    np.testing.assert_array_equal(aba_batch(arm.dynamics, q, v, tau, np.empty_like(q), threads=2), compiled)


def test_compiled_aba_on_a_mixed_chain(tmp_path, rng):
    """Revolute, prismatic with a tilted frame, continuous about an unaligned axis."""
    from test_model import SCARA

    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    q, v, tau = rng.normal(0, 0.7, (30, 3)), rng.normal(0, 1, (30, 3)), rng.normal(0, 2, (30, 3))
    np.testing.assert_allclose(aba_batch(arm.dynamics, q, v, tau, np.empty_like(q)),
                               arm.forward_dynamics_batch(q, v, tau), rtol=1e-10, atol=1e-12)


def test_monte_carlo_agrees_between_engines(sr402dd, plan):
    compiled = sfcore.monte_carlo(sr402dd, plan, 25.0, 200, seed=0)
    reference = sfcore.monte_carlo(sr402dd, plan, 25.0, 200, seed=0, dynamics="pinocchio")
    assert np.max(np.abs(compiled.p - reference.p)) < 1e-12  # metres, over the whole motion
    assert compiled.hit_rate(plan.target, 0.008).hits == reference.hit_rate(plan.target, 0.008).hits
    with pytest.raises(sfcore.InvalidInputError, match="dynamics"):
        sfcore.monte_carlo(sr402dd, plan, 25.0, 2, dynamics="mujoco")


def test_the_constants_are_the_models():
    arm = sfcore.Arm.from_example("ur5")
    dynamics = ChainDynamics.from_model(arm.model)
    masses = [dynamics.inertias[j, 5, 5] for j in range(arm.n)]
    np.testing.assert_allclose(masses, [arm.model.inertias[j].mass for j in range(1, arm.model.njoints)])
    np.testing.assert_allclose(dynamics.base_acceleration, [0, 0, 0, 0, 0, 9.81])


def test_compiled_aba_is_the_papers_closed_form(sr402dd, rng):
    """SR-402DD: a = M(q)^-1 (tau - h(q, v)) with M and h of eq. (11) and (12)."""
    from test_model import paper_bias, paper_mass

    q, v, tau = rng.uniform(-3, 3, (20, 2)), rng.normal(0, 2, (20, 2)), rng.normal(0, 5, (20, 2))
    expected = np.stack([np.linalg.solve(paper_mass(q[k]), tau[k] - paper_bias(q[k], v[k])) for k in range(20)])
    np.testing.assert_allclose(aba_batch(sr402dd.dynamics, q, v, tau, np.empty_like(q)), expected, rtol=1e-10,
                               atol=1e-10)


@pytest.mark.parametrize("name", ["ur5", "panda", "xarm7", "so101"])
def test_the_frames_are_turned_so_that_each_joint_rotation_is_rx_rz(name):
    """The kernel reads B_j = Rx(alpha) Rz(theta + q) off R_j: R_j e_z has no x part, and R_j is
    Rx(alpha) Rz(theta) exactly; the turn changes no mass and keeps gravity's size."""
    arm = sfcore.Arm.from_example(name)
    dynamics = ChainDynamics.from_model(arm.model)
    r = dynamics.rotations
    assert np.all(r[:, 0, 2] == 0.0)
    alpha, theta = np.arctan2(-r[:, 1, 2], r[:, 2, 2]), np.arctan2(-r[:, 0, 1], r[:, 0, 0])
    for j in range(arm.n):
        ca, sa, ct, st = np.cos(alpha[j]), np.sin(alpha[j]), np.cos(theta[j]), np.sin(theta[j])
        expected = np.array([[ct, -st, 0.0], [ca * st, ca * ct, -sa], [sa * st, sa * ct, ca]])
        np.testing.assert_allclose(r[j], expected, atol=1e-15)
    np.testing.assert_allclose(dynamics.inertias[:, 5, 5], [arm.model.inertias[j].mass for j in range(1, arm.n + 1)])
    assert np.isclose(np.linalg.norm(dynamics.base_acceleration[3:]), np.linalg.norm(arm.model.gravity.linear))
