"""Threads in a forked process (sfcore.threads): a child forked after the parent ran threaded
compiled code runs on one thread and finishes, with the parent's numbers."""

import multiprocessing

import numpy as np

import sfcore
from sfcore.aba_derivatives import aba_derivatives_batch
from sfcore.threads import forked, usable_threads


def _derivatives_in_child(_: int) -> tuple[bool, int, float]:
    arm = sfcore.Arm.sr402dd()
    q = np.linspace(-1, 1, 400).reshape(200, 2)
    da_dq, _, _ = aba_derivatives_batch(arm.dynamics, q, q, q, threads=2)
    return forked(), usable_threads(2), float(da_dq.sum())


def test_a_forked_child_runs_threaded_code_on_one_thread():
    arm = sfcore.Arm.sr402dd()
    q = np.linspace(-1, 1, 400).reshape(200, 2)
    expected = float(aba_derivatives_batch(arm.dynamics, q, q, q, threads=2)[0].sum())  # the parent's threads start
    assert not forked() and usable_threads(2) == 2
    with multiprocessing.get_context("fork").Pool(2) as pool:
        result = pool.map_async(_derivatives_in_child, range(2)).get(timeout=120)  # hung before the fix
    assert all(child_forked and threads == 1 and total == expected for child_forked, threads, total in result)
