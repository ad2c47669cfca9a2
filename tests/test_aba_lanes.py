"""The ABA eight trials at a time (sfcore.aba_lanes) against the scalar kernel it transcribes
(sfcore.aba._aba_rows) and Pinocchio's, on every registry arm and a mixed chain; its code is
packed (vector multiplies on ymm or zmm registers), not scalar."""

import re

import numba
import numpy as np
import pytest
from conftest import random_states

import sfcore
from sfcore.aba import _aba_rows
from sfcore.aba_lanes import aba_batch, aba_lane_rows
from sfcore.lanes import LANES, compiled_with_slp
from sfcore.robots import EXAMPLE_ARMS


def _scalar(arm, q, v, tau):
    out = np.empty_like(q)
    _aba_rows(q, v, tau, out, 0, q.shape[0], *arm.dynamics.arrays)
    return out


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_lanes_match_the_scalar_kernel_and_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q, v, tau = random_states(rng, 61, arm.n)  # seven whole groups and a part
    lanes = aba_batch(arm.dynamics, q, v, tau, np.empty_like(q))
    scalar = _scalar(arm, q, v, tau)
    scale = np.abs(scalar).max()
    np.testing.assert_allclose(lanes, scalar, rtol=1e-12, atol=1e-12 * scale)
    reference = arm.forward_dynamics_batch(q, v, tau)
    np.testing.assert_allclose(lanes, reference, rtol=1e-10, atol=1e-10 * np.abs(reference).max())


def test_lanes_on_a_mixed_chain(tmp_path, rng):
    """Revolute, prismatic with a tilted frame, continuous about an unaligned axis."""
    from test_model import SCARA

    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    q, v, tau = rng.normal(0, 0.7, (13, 3)), rng.normal(0, 1, (13, 3)), rng.normal(0, 2, (13, 3))
    lanes = aba_batch(arm.dynamics, q, v, tau, np.empty_like(q))
    np.testing.assert_allclose(lanes, _scalar(arm, q, v, tau), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lanes, arm.forward_dynamics_batch(q, v, tau), rtol=1e-10, atol=1e-12)


def test_a_trial_gets_the_same_bits_in_every_lane_block_and_thread_count(ur5, rng):
    """A trial's numbers depend on neither its lane, its group's other trials, the block's
    length nor the threads: the Monte Carlo's are the same whatever its batching."""
    q, v, tau = random_states(rng, 1, ur5.n)
    others = random_states(rng, 2 * LANES + 3, ur5.n)
    alone = aba_batch(ur5.dynamics, q, v, tau, np.empty_like(q))
    for lane in range(2 * LANES + 3):
        mixed = [np.insert(x, lane, y[0], axis=0) for x, y in zip(others, (q, v, tau))]
        out = aba_batch(ur5.dynamics, *mixed, np.empty_like(mixed[0]), threads=1 + lane % 2)
        np.testing.assert_array_equal(out[lane], alone[0])


def test_a_block_writes_only_its_own_rows(ur5, rng):
    q, v, tau = random_states(rng, 40, ur5.n)
    out = np.full_like(q, np.nan)
    aba_lane_rows(q, v, tau, out, 5, 18, *ur5.dynamics.arrays)
    assert np.isnan(out[:5]).all() and np.isnan(out[18:]).all()
    np.testing.assert_array_equal(out[5:18], aba_batch(ur5.dynamics, q[5:18], v[5:18], tau[5:18],
                                                        np.empty((13, ur5.n))))


def _fresh_assembly(kernel):
    """The assembly of ``kernel`` compiled afresh (numba gives none for code loaded from its cache)
    as `sfcore.lanes.packed` compiles it, for the signatures it has run with."""
    options = {key: value for key, value in kernel.targetoptions.items() if key != "nopython"} | {"cache": False}
    fresh = numba.njit(**options)(kernel.py_func)
    with compiled_with_slp():
        for signature in kernel.signatures:
            fresh.compile(signature)
    return "\n".join(fresh.inspect_asm(signature) for signature in fresh.signatures)


def _multiplies(assembly):
    """Packed (ymm or zmm) and scalar double-precision multiplies and multiply-adds."""
    packed = len(re.findall(r"v(?:mul|fn?m(?:add|sub)\w*)pd\s+[^\n]*%[yz]mm", assembly))
    scalar = len(re.findall(r"v(?:mul|fn?m(?:add|sub)\w*)sd\s", assembly))
    return packed, scalar


def test_the_kernel_is_packed(ur5, rng):
    """The SLP vectoriser packs it: vector multiplies on ymm (AVX2) or zmm (AVX-512) registers,
    and few scalar ones (the sines' and cosines' range reduction)."""
    q, v, tau = random_states(rng, 8, ur5.n)
    aba_batch(ur5.dynamics, q, v, tau, np.empty_like(q))
    packed, scalar = _multiplies(_fresh_assembly(aba_lane_rows))
    assert packed > 200 and scalar < packed / 10, (packed, scalar)


def test_the_monte_carlo_kernels_that_embed_it_are_packed_too(ur5):
    """The playback's and the closed loop's whole-horizon kernels (computed torque's one-ABA
    kernel, and every other law's) carry the lane ABA's packed multiplies (the ABA inlined or
    linked into them)."""
    from sfcore.closed_loop_horizon import _computed_torque_rows, _law_rows
    from sfcore.control import ComputedTorque
    from sfcore.noise import SignalDependentNoise
    from sfcore.stepping import horizon_rows

    p0 = ur5.position(ur5.q_home)
    line = sfcore.plan_straight_line(ur5, p0, p0 + np.array([0.05, 0.05, 0.0]), 0.05)
    sfcore.monte_carlo(ur5, line, 1.0, 9, seed=0, progress=False)
    sfcore.monte_carlo(ur5, line, 1.0, 9, seed=0, progress=False, controller=ComputedTorque(frequency_hz=5.0))
    sfcore.monte_carlo(ur5, line, trials=9, seed=0, progress=False, noise=SignalDependentNoise.actuator(
        ur5.effort_limits), controller=ComputedTorque(frequency_hz=5.0, saturate=True))
    # the rest is scalar: the tips, Euler, the torque; in the general law's kernel also the law's
    # own row-by-row work (the noise scaled per joint, linear feedback's n x 2n products, the clip)
    for kernel, share in ((horizon_rows, 4), (_computed_torque_rows, 4), (_law_rows, 3)):
        packed, scalar = _multiplies(_fresh_assembly(kernel))
        assert packed > 200 and scalar < packed / share, (kernel, packed, scalar)

