"""The compiled ABA derivatives (sfcore.aba_derivatives) three ways: against Pinocchio's
computeABADerivatives on every registry arm and a chain of mixed, tilted joints, against central
differences of the compiled ABA, and against the SR-402DD's closed-form mass matrix; and the
inverse dynamics' (`rnea_derivatives_batch`) against computeRNEADerivatives and the ABA's own."""

import numpy as np
import pinocchio as pin
import pytest

import sfcore
from sfcore.aba_derivatives import aba_derivatives_batch, rnea_derivatives_batch, velocity_derivatives_batch
from sfcore.aba_lanes import aba_batch
from sfcore.robots import EXAMPLE_ARMS


def _pinocchio(arm, q, v, tau):
    out = [np.empty((len(q), arm.n, arm.n)) for _ in range(3)]
    for k, qk in enumerate(arm.pin_q(q)):
        da_dq, da_dv, m_inv = pin.computeABADerivatives(arm.model, arm.data, qk, v[k], tau[k])
        out[0][k], out[1][k] = da_dq, da_dv
        out[2][k] = np.triu(m_inv) + np.triu(m_inv, 1).T  # Pinocchio fills the upper triangle
    return out


def _close(compiled, reference, rtol):
    for got, want in zip(compiled, reference):
        np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * np.abs(want).max())


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_derivatives_match_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q = rng.uniform(-np.pi, np.pi, (40, arm.n))
    v = rng.normal(0, 2, (40, arm.n))
    tau = rng.normal(0, 5, (40, arm.n))
    compiled = aba_derivatives_batch(arm.dynamics, q, v, tau)
    _close(compiled, _pinocchio(arm, q, v, tau), 1e-9)
    # one thread or two: the same numbers, bit for bit (each state is computed alone)
    for one, two in zip(compiled, aba_derivatives_batch(arm.dynamics, q, v, tau, threads=2)):
        np.testing.assert_array_equal(one, two)


def test_derivatives_on_a_mixed_chain(tmp_path, rng):
    """Revolute, prismatic with a tilted frame, continuous about an unaligned axis."""
    from test_model import SCARA

    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    q, v, tau = rng.normal(0, 0.7, (30, 3)), rng.normal(0, 1, (30, 3)), rng.normal(0, 2, (30, 3))
    _close(aba_derivatives_batch(arm.dynamics, q, v, tau), _pinocchio(arm, q, v, tau), 1e-9)


@pytest.mark.parametrize("name", ["sr402dd", "panda"])
def test_derivatives_are_the_slopes_of_the_compiled_aba(name, rng):
    """Central differences of `aba_batch`, step 1e-6: agreement to the differences' own error."""
    arm = sfcore.Arm.from_example(name)
    q, v, tau = rng.uniform(-2, 2, (5, arm.n)), rng.normal(0, 1, (5, arm.n)), rng.normal(0, 3, (5, arm.n))
    da_dq, da_dv, m_inv = aba_derivatives_batch(arm.dynamics, q, v, tau)
    step = 1e-6
    for which, derivative in ((0, da_dq), (1, da_dv), (2, m_inv)):
        for c in range(arm.n):
            plus, minus = [x.copy() for x in (q, v, tau)], [x.copy() for x in (q, v, tau)]
            plus[which][:, c] += step
            minus[which][:, c] -= step
            slope = (aba_batch(arm.dynamics, *plus, np.empty_like(q))
                     - aba_batch(arm.dynamics, *minus, np.empty_like(q))) / (2 * step)
            np.testing.assert_allclose(derivative[:, :, c], slope, rtol=1e-6, atol=1e-6 * np.abs(slope).max())


def test_inverse_mass_is_the_papers_closed_form(sr402dd, rng):
    from test_model import paper_mass

    q = rng.uniform(-3, 3, (10, 2))
    _, _, m_inv = aba_derivatives_batch(sr402dd.dynamics, q, np.zeros((10, 2)), np.zeros((10, 2)))
    np.testing.assert_allclose(m_inv, np.linalg.inv(np.stack([paper_mass(qk) for qk in q])), rtol=1e-10)


def test_at_rest_without_torque_velocity_does_not_matter(sr402dd):
    """At v = 0 the Coriolis terms vanish to first order: ∂q̈/∂v = 0 (a closed form)."""
    q = np.array([[0.3, -1.1], [1.2, 0.4]])
    _, da_dv, _ = aba_derivatives_batch(sr402dd.dynamics, q, np.zeros((2, 2)), np.ones((2, 2)))
    np.testing.assert_allclose(da_dv, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_inverse_dynamics_derivatives_match_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q, v, a = rng.uniform(-np.pi, np.pi, (20, arm.n)), rng.normal(0, 2, (20, arm.n)), rng.normal(0, 5, (20, arm.n))
    reference = [np.empty((20, arm.n, arm.n)) for _ in range(4)]
    for k, qk in enumerate(arm.pin_q(q)):
        dq, dv, mass = pin.computeRNEADerivatives(arm.model, arm.data, qk, v[k], a[k])
        mass = np.triu(mass) + np.triu(mass, 1).T
        reference[0][k], reference[1][k], reference[2][k], reference[3][k] = dq, dv, mass, np.linalg.inv(mass)
    compiled = rnea_derivatives_batch(arm.dynamics, q, v, a)
    _close(compiled, reference, 1e-9)
    inertia = rnea_derivatives_batch(arm.dynamics, q, v, a, threads=2, velocity_terms=False)
    assert not inertia[0].any() and not inertia[1].any()
    for one, two in zip(compiled[2:], inertia[2:]):  # the inertia alone, on two threads: the same bits
        np.testing.assert_array_equal(one, two)
    # the velocity's derivative alone, on one or two threads (64 states: the parallel kernel): the same bits
    many = [np.repeat(x, 4, axis=0) for x in (q, v, a)]
    for threads in (1, 2):
        np.testing.assert_array_equal(velocity_derivatives_batch(arm.dynamics, *many[:2], threads=threads),
                                      np.repeat(compiled[1], 4, axis=0))


def test_inverse_dynamics_derivatives_are_the_forward_ones_turned(rng):
    """``∂q̈/∂x = -M⁻¹ ∂RNEA/∂x`` at ``q̈ = ABA(q, v, τ)``: the two batches cross-checked."""
    arm = sfcore.Arm.from_example("panda")
    q, v, tau = rng.uniform(-2, 2, (10, 7)), rng.normal(0, 1, (10, 7)), rng.normal(0, 3, (10, 7))
    acc = aba_batch(arm.dynamics, q, v, tau, np.empty_like(q))
    dtau_dq, dtau_dv, mass, m_inv = rnea_derivatives_batch(arm.dynamics, q, v, acc)
    da_dq, da_dv, m_inv_aba = aba_derivatives_batch(arm.dynamics, q, v, tau)
    _close([-m_inv @ dtau_dq, -m_inv @ dtau_dv, m_inv, mass @ m_inv], [da_dq, da_dv, m_inv_aba,
                                                                        np.broadcast_to(np.eye(7), mass.shape)], 1e-9)
