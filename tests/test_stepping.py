"""The Monte Carlo's step loops (sfcore.stepping): a chunk integrated on its own is the chunk of
the whole run, bit for bit."""

import numpy as np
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

