"""The Monte Carlo's step loops (sfcore.stepping): a chunk integrated on its own is the chunk of
the whole run, bit for bit."""

import numpy as np
from conftest import PAPER
from tqdm import tqdm

import sfcore
from sfcore.noise import GaussianNoise
from sfcore.stepping import integrate


def test_one_chunk_integrated_alone_is_that_chunk_of_the_run(sr402dd):
    line = sfcore.straight_line(sr402dd, PAPER.p0, PAPER.pf, PAPER.duration, q_init=sr402dd.q_home)
    run = sfcore.monte_carlo(sr402dd, line, 9.0, 40, seed=3, progress=False)
    steps = line.n_samples - 1
    ids = np.arange(10, 25)
    w = GaussianNoise(9.0, seed=3).sample_by_period(ids, steps, sr402dd.n)
    p = np.empty((ids.size, line.n_samples, sr402dd.m))
    diverged = np.full(ids.size, -1, dtype=np.int64)
    with tqdm(disable=True) as bar:
        integrate(sr402dd, line, w, 1, "euler", 1, bar, diverged, p, None, None)
    assert np.array_equal(p, run.p[10:25]) and np.all(diverged == -1)
