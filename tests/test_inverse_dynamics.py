"""The compiled batched RNEA (sfcore.inverse_dynamics) against Pinocchio's on every registry arm and a
chain of mixed, tilted joints, against the compiled ABA (its inverse) and the SR-402DD's closed form."""

import numpy as np
import pytest
from conftest import random_states

import sfcore
from sfcore.aba_lanes import aba_batch
from sfcore.inverse_dynamics import rnea_batch
from sfcore.robots import EXAMPLE_ARMS


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_compiled_rnea_matches_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q, v, a = random_states(rng, 40, arm.n)
    reference = arm.inverse_dynamics_batch(q, v, a)
    compiled = rnea_batch(arm.dynamics, q, v, a, np.empty_like(q))
    np.testing.assert_allclose(compiled, reference, rtol=1e-10, atol=1e-10 * np.abs(reference).max())
    np.testing.assert_array_equal(rnea_batch(arm.dynamics, q, v, a, np.empty_like(q), threads=2), compiled)


def test_compiled_rnea_inverts_the_compiled_aba_on_a_mixed_chain(tmp_path, rng):
    from test_model import SCARA

    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    q, v, tau = rng.normal(0, 0.7, (30, 3)), rng.normal(0, 1, (30, 3)), rng.normal(0, 2, (30, 3))
    acc = aba_batch(arm.dynamics, q, v, tau, np.empty_like(q))
    np.testing.assert_allclose(rnea_batch(arm.dynamics, q, v, acc, np.empty_like(q)), tau, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(rnea_batch(arm.dynamics, q, v, acc, np.empty_like(q)),
                               arm.inverse_dynamics_batch(q, v, acc), rtol=1e-10, atol=1e-10)


def test_compiled_rnea_is_the_papers_closed_form(sr402dd, rng):
    """SR-402DD: tau = M(q) a + h(q, v) with M and h of eq. (11) and (12)."""
    from test_model import paper_bias, paper_mass

    q, v, a = rng.uniform(-3, 3, (20, 2)), rng.normal(0, 2, (20, 2)), rng.normal(0, 5, (20, 2))
    expected = np.stack([paper_mass(q[k]) @ a[k] + paper_bias(q[k], v[k]) for k in range(20)])
    np.testing.assert_allclose(rnea_batch(sr402dd.dynamics, q, v, a, np.empty_like(q)), expected, rtol=1e-10,
                               atol=1e-10)


def _lane_rnea(arm, q, v, a, first=0, last=None):
    from sfcore.inverse_dynamics import rnea_lane_rows

    out = np.full_like(q, np.nan)
    rnea_lane_rows(q, v, a, out, first, q.shape[0] if last is None else last, *arm.dynamics.arrays)
    return out


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_the_lane_rnea_is_the_scalar_one_and_pinocchios(name, rng):
    """Eight trials at a time (the Monte Carlo's computed torque): within 1e-12 of the scalar
    kernel and 1e-10 of Pinocchio, over whole lane groups and a part."""
    arm = sfcore.Arm.from_example(name)
    q, v, a = random_states(rng, 29, arm.n)
    lanes = _lane_rnea(arm, q, v, a)
    scalar = rnea_batch(arm.dynamics, q, v, a, np.empty_like(q))
    np.testing.assert_allclose(lanes, scalar, rtol=1e-12, atol=1e-12 * np.abs(scalar).max())
    reference = arm.inverse_dynamics_batch(q, v, a)
    np.testing.assert_allclose(lanes, reference, rtol=1e-10, atol=1e-10 * np.abs(reference).max())


def test_the_lane_rnea_on_a_mixed_chain_writes_only_its_rows(tmp_path, rng):
    from test_model import SCARA

    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    q, v, a = rng.normal(0, 0.7, (30, 3)), rng.normal(0, 1, (30, 3)), rng.normal(0, 2, (30, 3))
    lanes = _lane_rnea(arm, q, v, a, 3, 14)
    assert np.isnan(lanes[:3]).all() and np.isnan(lanes[14:]).all()
    np.testing.assert_allclose(lanes[3:14], arm.inverse_dynamics_batch(q, v, a)[3:14], rtol=1e-10, atol=1e-10)
