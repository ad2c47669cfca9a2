"""The closed loop's Monte Carlo over the whole horizon (sfcore.closed_loop_horizon): the
per-step loop's trials to the bit, for every law, thread count and block size, without a
chunk-wide noise array."""

import numpy as np
import pytest
from tqdm import tqdm

import sfcore


def _ur5_closed_loop(ur5, kind, options, trials):
    """A UR5 line under controller ``kind``, saturating at 0.6 of the line's peak torques (so that
    it clips), actuator noise (a floor and a signal-dependent share) held two steps, ``trials``
    trials from trial 130 (straddling 64-trial groups)."""
    import dataclasses

    from sfcore.control import make_controller
    from sfcore.noise import SignalDependentNoise

    start = ur5.position(ur5.q_home)
    line = sfcore.plan_straight_line(ur5, start, start + np.array([0.15, -0.1, 0.05]), 0.3, q_init=ur5.q_home)
    law = make_controller(kind, saturate=True, **options).law(ur5, line)
    law = dataclasses.replace(law, limits=0.6 * np.abs(line.tau).max(axis=0))
    noise = SignalDependentNoise.actuator(ur5.effort_limits, floor_share=0.02, torque_fraction=0.1, seed=4)
    return line, law, noise, np.arange(130, 130 + trials), (line.n_samples - 1 + 1) // 2


@pytest.mark.parametrize("kind, options", [("computed_torque", {"frequency_hz": 5.0}), ("pd", {"kp": 50.0, "kd": 1.0}),
                                           ("lqr", {}), ("feedforward", {})])
def test_the_closed_loop_whole_horizon_kernel_is_the_step_loop_for_every_law(ur5, kind, options):
    """Issue 33: a law without delay, saturating, under signal-dependent noise, runs the whole
    horizon in one compiled call per block, each block drawing its own noise (no chunk-wide
    array): the per-step loop's end points, joints, clipped periods and divergence flags to the
    bit, for every thread count and block size."""
    from sfcore.closed_loop_horizon import integrate_closed_loop_horizon
    from sfcore.simulation import _law_noise
    from sfcore.stepping import integrate_closed_loop

    line, law, noise, ids, periods = _ur5_closed_loop(ur5, kind, options, 100)
    shape = (ids.size, line.n_samples)

    def run(step_loop, **options):
        p, q = np.empty((*shape, ur5.m)), np.empty((*shape, ur5.n))
        diverged, saturated = np.full(ids.size, -1, dtype=np.int64), np.zeros(ids.size, dtype=np.int64)
        with tqdm(disable=True) as bar:
            if step_loop:
                integrate_closed_loop(ur5, line, law, noise.sample_by_period(ids, periods, ur5.n),
                                      noise.command_draws(ids, periods, ur5.n), 2, "euler", 1, bar, diverged,
                                      saturated, p, q, None, "compiled")
            else:
                integrate_closed_loop_horizon(ur5, line, law, _law_noise(noise, ids, periods, ur5.n, True), True, 2,
                                              bar, diverged, saturated, p, q, None, **options)
        return p, q, diverged, saturated

    reference = run(True)
    assert reference[3].min() > 0 and np.isfinite(reference[0]).all()  # every trial clipped, none diverged
    for options in ({"first_trial": 130}, {"first_trial": 130, "block": 7}):
        again = run(False, **options)
        assert all(np.array_equal(a, b) for a, b in zip(again, reference)), options


def test_a_streamed_closed_loop_run_holds_no_chunk_wide_noise(ur5):
    """The closed loop's Monte Carlo no longer holds a chunk's noise: 2000 streamed trials of
    saturating computed torque under signal-dependent noise, in one chunk, peak below that chunk's
    two noise arrays (29 MB) and its end points (14 MB), which it held together before, with the
    misses of the same trials run in chunks of 300."""
    import tracemalloc

    from sfcore.control import ComputedTorque

    line, _, noise, _, periods = _ur5_closed_loop(ur5, "computed_torque", {}, 1)
    controller = ComputedTorque(frequency_hz=5.0, saturate=True)
    target = line.p[line.n_samples // 2]
    options = {"noise": noise, "trials": 2000, "period": 2 * line.dt, "controller": controller, "progress": False}
    tracemalloc.start()
    try:
        streamed = sfcore.monte_carlo(ur5, line, keep="statistics", target=target, chunk_size=2000, **options)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    chunk_noise, end_points = 2 * 8 * 2000 * periods * ur5.n, 8 * 2000 * line.n_samples * ur5.m
    assert peak < chunk_noise + end_points, (peak, chunk_noise, end_points)  # 37 MB; 66 when it held the noise
    chunked = sfcore.monte_carlo(ur5, line, keep="statistics", target=target, chunk_size=300, **options)
    assert np.array_equal(streamed.miss_distance(target), chunked.miss_distance(target))


def test_computed_torque_without_saturation_takes_one_aba_a_step_and_agrees_with_the_step_loop(ur5):
    """Computed torque without saturation or signal-dependent noise takes the one-ABA kernel
    (``a* + M⁻¹ δ``) instead of an RNEA and an ABA a step: the same closed loop to rounding
    (1e-12 m), under constant noise."""
    import dataclasses

    from sfcore.closed_loop_horizon import integrate_closed_loop_horizon
    from sfcore.noise import GaussianNoise
    from sfcore.simulation import _law_noise
    from sfcore.stepping import integrate_closed_loop

    line, law, _, ids, periods = _ur5_closed_loop(ur5, "computed_torque", {"frequency_hz": 5.0}, 70)
    law = dataclasses.replace(law, saturate=False)
    noise = GaussianNoise(4.0, seed=2)
    p, again = np.empty((ids.size, line.n_samples, ur5.m)), np.empty((ids.size, line.n_samples, ur5.m))
    flags, saturated = np.full(ids.size, -1, dtype=np.int64), np.zeros(ids.size, dtype=np.int64)
    with tqdm(disable=True) as bar:
        integrate_closed_loop(ur5, line, law, noise.sample_by_period(ids, periods, ur5.n), None, 2, "euler", 1, bar,
                              flags, saturated, p, None, None, "compiled")
        integrate_closed_loop_horizon(ur5, line, law, _law_noise(noise, ids, periods, ur5.n, False), False, 2, bar,
                                      flags.copy(), saturated.copy(), again, None, None, first_trial=130)
    assert np.isfinite(p).all() and not np.array_equal(p, again)  # another computation ...
    np.testing.assert_allclose(again, p, rtol=0, atol=1e-12)  # ... of the same loop
