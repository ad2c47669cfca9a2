"""The Monte Carlo's step loops (sfcore.stepping): a chunk integrated on its own is the chunk of
the whole run, bit for bit."""

import numpy as np
import pytest
from conftest import PAPER
from tqdm import tqdm

import sfcore
from sfcore.noise import GaussianNoise
from sfcore.stepping import integrate


def test_one_chunk_integrated_alone_is_that_chunk_of_the_run(sr402dd):
    line = sfcore.plan_straight_line(sr402dd, PAPER.p0, PAPER.pf, PAPER.duration, q_init=sr402dd.q_home)
    run = sfcore.monte_carlo(sr402dd, line, 9.0, 40, seed=3, progress=False)
    steps = line.n_samples - 1
    ids = np.arange(10, 25)
    w = GaussianNoise(9.0, seed=3).sample_by_period(ids, steps, sr402dd.n)
    p = np.empty((ids.size, line.n_samples, sr402dd.m))
    diverged = np.full(ids.size, -1, dtype=np.int64)
    with tqdm(disable=True) as bar:
        integrate(sr402dd, line, w, 1, "euler", 1, bar, diverged, p, None, None)
    assert np.array_equal(p, run.p[10:25]) and np.all(diverged == -1)


def _ur5_chunk(ur5, trials, seed=5):
    """A UR5 line and its noise for ``trials`` trials, hold 2 (the noise period twice dt)."""
    start = ur5.position(ur5.q_home)
    line = sfcore.plan_straight_line(ur5, start, start + np.array([0.15, -0.1, 0.05]), 0.4, q_init=ur5.q_home)
    steps = line.n_samples - 1
    w = GaussianNoise(4.0, seed=seed).sample_by_period(np.arange(trials), (steps + 1) // 2, ur5.n)
    return line, w


def _play(ur5, line, w, **options):
    from sfcore.stepping import integrate_horizon

    p = np.empty((w.shape[1], line.n_samples, ur5.m))
    diverged = np.full(w.shape[1], -1, dtype=np.int64)
    with tqdm(disable=True) as bar:
        integrate_horizon(ur5, line, w, 2, 1, bar, diverged, p, **options)
    return p, diverged


def test_the_whole_horizon_kernel_is_the_step_loop_and_independent_of_threads_and_blocks(ur5):
    """Issue 21: the playback in one compiled call per block equals the per-step loop bit for bit
    (the same operations compiled in another context: with reassociation allowed they differed
    by 1e-12 m) and is bit for bit the same for every thread count and block size."""
    line, w = _ur5_chunk(ur5, 150)
    p, diverged = _play(ur5, line, w, threads=1, block=64)
    for threads, block in ((2, 64), (2, 7), (1, 150), (2, 1)):
        again, flags = _play(ur5, line, w, threads=threads, block=block)
        assert np.array_equal(again, p) and np.array_equal(flags, diverged), (threads, block)
    # the per-step loop: `integrate` takes it when the joints are recorded
    stepped = np.empty_like(p)
    flags = np.full(w.shape[1], -1, dtype=np.int64)
    joints = np.empty((w.shape[1], line.n_samples, ur5.n))
    with tqdm(disable=True) as bar:
        integrate(ur5, line, w, 2, "euler", 1, bar, flags, stepped, joints, None)
    assert np.array_equal(stepped, p) and np.array_equal(flags, diverged)
    assert np.all(diverged == -1) and np.isfinite(p).all()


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
    from sfcore.simulation import _law_noise
    from sfcore.stepping import integrate_closed_loop, integrate_closed_loop_horizon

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
