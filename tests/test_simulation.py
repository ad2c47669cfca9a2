"""Monte Carlo simulation: correctness, determinism, and the section III-B claim."""

import numpy as np
import pytest
from conftest import PAPER

import sfcore
from sfcore.simulation import monte_carlo, playback


def test_noise_free_playback_retraces_the_line(sr402dd, line):
    drift = np.linalg.norm(playback(sr402dd, line) - line.p, axis=1)
    assert drift.max() < 0.5e-3
    drift_rk4 = np.linalg.norm(playback(sr402dd, line, "rk4") - line.p, axis=1)
    assert drift_rk4.max() < 1e-3  # the exact response to the held torque lags by dt/2 * speed


def test_rk4_retraces_the_midpoint_line(sr402dd):
    mid = sfcore.plan_straight_line(sr402dd, PAPER.p0, PAPER.pf, PAPER.duration, torque_at="midpoint")
    assert np.linalg.norm(playback(sr402dd, mid, "rk4") - mid.p, axis=1).max() < 0.05e-3


def test_euler_and_rk4_agree_statistically(sr402dd, line):
    euler = monte_carlo(sr402dd, line, 9.0, 300, seed=3)
    rk4 = monte_carlo(sr402dd, line, 9.0, 300, seed=3, integrator="rk4")
    gap = np.linalg.norm(euler.p - rk4.p, axis=2).max()
    assert gap < 2e-3  # same noise, same trials: the integrators differ by O(dt)
    std_e, std_r = euler.errors_at([0.4]).std(0), rk4.errors_at([0.4]).std(0)
    np.testing.assert_allclose(std_e, std_r, rtol=0.05)


def test_noise_free_euler_is_a_python_loop_of_aba(sr402dd, line):
    """The batched simulator equals a hand-written loop of pin.aba and semi-implicit Euler."""
    rollouts = monte_carlo(sr402dd, line, 4.0, 3, seed=9, record_q=True)
    w = sfcore.GaussianNoise(4.0, 9).sample(np.arange(3), line.n_samples - 1, 2)
    for trial in range(3):
        q, v = line.q[0].copy(), line.v[0].copy()
        for k in range(line.n_samples - 1):
            v = v + line.dt * sr402dd.forward_dynamics(q, v, line.tau[k] + w[trial, k])
            q = q + line.dt * v
        np.testing.assert_allclose(rollouts.q[trial, -1], q, atol=1e-12)
        np.testing.assert_allclose(rollouts.p[trial, -1], sr402dd.position(q), atol=1e-12)


def test_same_seed_same_result_and_batch_independence(sr402dd, line):
    a = monte_carlo(sr402dd, line, 9.0, 40, seed=5)
    b = monte_carlo(sr402dd, line, 9.0, 40, seed=5)
    np.testing.assert_array_equal(a.p, b.p)
    chunked = monte_carlo(sr402dd, line, 9.0, 40, seed=5, chunk_size=7)
    np.testing.assert_array_equal(a.p, chunked.p)
    part = monte_carlo(sr402dd, line, 9.0, 5, seed=5, first_trial=30)
    np.testing.assert_array_equal(a.p[30:35], part.p)
    other = monte_carlo(sr402dd, line, 9.0, 40, seed=6)
    assert not np.array_equal(a.p, other.p)


def test_recorded_velocities_and_float32_end_points(sr402dd, line):
    full = monte_carlo(sr402dd, line, 9.0, 20, seed=8, record_q=True, record_v=True)
    assert full.v.shape == (20, line.n_samples, 2)
    np.testing.assert_allclose(np.diff(full.q, axis=1), line.dt * full.v[:, 1:], atol=1e-12)  # q += dt v
    small = monte_carlo(sr402dd, line, 9.0, 20, seed=8, p_dtype=np.float32)
    assert small.p.dtype == np.float32 and small.p.nbytes == full.p.nbytes // 2
    assert np.abs(small.p - full.p).max() < 1e-7  # [m]: far below the 8 mm hit radius
    with pytest.raises(sfcore.InvalidInputError, match="p_dtype"):
        monte_carlo(sr402dd, line, 9.0, 2, p_dtype=np.int32)


def test_longer_noise_period_spreads_more(sr402dd, line):
    fast = monte_carlo(sr402dd, line, 9.0, 300, seed=2)
    slow = monte_carlo(sr402dd, line, 9.0, 300, seed=2, period=5e-3)
    # held five times longer, the same variance moves the arm about sqrt(5) times further
    ratio = slow.errors_at([0.4]).std(0).max() / fast.errors_at([0.4]).std(0).max()
    assert 1.8 < ratio < 2.7


def test_section_III_B_error_follows_the_singular_vector(sr402dd, section_iii_b):
    clouds = sfcore.error_clouds(sr402dd, section_iii_b.monte_carlo("straight_line", trials=500), PAPER.sample_times)
    assert np.all(clouds.angle_to_u1 <= 5.0), clouds.format()
    assert np.all(clouds.anisotropy > 3.0)
    assert np.all(np.diff(clouds.std_major) > 0)  # the error grows along the motion


def test_hit_rate_and_miss_distance(sr402dd, line):
    rollouts = monte_carlo(sr402dd, line, 25.0, 200, seed=0)
    miss = rollouts.miss_distance(PAPER.ph)
    assert miss.shape == (200,) and np.all(miss >= 0)
    rate = rollouts.hit_rate(PAPER.ph, PAPER.hit_radius)
    assert rate.hits == int(np.sum(miss < PAPER.hit_radius))
    assert rate.low <= rate.rate <= rate.high
    exact = rollouts.hit_rate(PAPER.ph, 1.0)
    assert exact.rate == 1.0


def test_bad_simulation_inputs(sr402dd, line, ur5):
    with pytest.raises(sfcore.InvalidInputError, match="whole multiple"):
        monte_carlo(sr402dd, line, 9.0, 2, period=1.5e-3)
    with pytest.raises(sfcore.InvalidInputError, match="integrator"):
        monte_carlo(sr402dd, line, 9.0, 2, integrator="leapfrog")
    with pytest.raises(sfcore.InvalidInputError, match="variance"):
        monte_carlo(sr402dd, line, -1.0, 2)
    with pytest.raises(sfcore.InvalidInputError, match=r"2 entries \(one per joint\), got shape \(3,\)"):
        monte_carlo(sr402dd, line, [1.0, 2.0, 3.0], 2)
    with pytest.raises(sfcore.InvalidInputError, match="trials"):
        monte_carlo(sr402dd, line, 9.0, 0)
    with pytest.raises(sfcore.InvalidInputError, match="the arm has n = 6"):
        monte_carlo(ur5, line, 9.0, 2)
    with pytest.raises(sfcore.InvalidInputError, match="seed"):
        monte_carlo(sr402dd, line, 9.0, 2, seed=-1)


def test_thread_choice_probes_both_options_and_keeps_the_faster():
    from sfcore.batched import ThreadChoice

    probe = 2 * ThreadChoice.PROBE
    choice = ThreadChoice(2)
    used = []
    for step in range(ThreadChoice.PERIOD + 3 * ThreadChoice.PERIOD + probe):
        threads = choice.next()
        used.append(threads)
        # two threads are sometimes as quick, usually slower: the median decides, not the quickest
        choice.record(threads, 0.5 if threads == 1 else (0.5 if step == 0 else 1.0))
    assert used[:probe] == [2, 1] * ThreadChoice.PROBE and set(used[probe:ThreadChoice.PERIOD]) == {1}
    first_gap = ThreadChoice.PERIOD
    assert used[first_gap:first_gap + probe] == [2, 1] * ThreadChoice.PROBE  # it looks again,
    second = first_gap + 2 * ThreadChoice.PERIOD  # and, the choice standing, after twice as long
    assert set(used[first_gap + probe:second]) == {1}
    assert used[second:second + probe] == [2, 1] * ThreadChoice.PROBE


def test_thread_choice_keeps_the_threads_only_when_they_win_clearly():
    from sfcore.batched import ThreadChoice

    for threaded, expected in ((0.95, 1), (0.5, 2)):
        choice = ThreadChoice(2)
        for _ in range(2 * ThreadChoice.PROBE + 5):
            threads = choice.next()
            choice.record(threads, threaded if threads == 2 else 1.0)
        assert choice.best == expected


def test_results_do_not_depend_on_threads_or_chunks(sr402dd, line):
    reference = sfcore.monte_carlo(sr402dd, line, 9.0, 130, seed=3, chunk_size=1000).p
    single = sfcore.Arm.sr402dd(num_threads=1)
    np.testing.assert_array_equal(sfcore.monte_carlo(single, line, 9.0, 130, seed=3, chunk_size=50).p, reference)
    with pytest.raises(sfcore.InvalidInputError, match="chunk_size"):
        sfcore.monte_carlo(sr402dd, line, 9.0, 10, chunk_size=-1)


def test_diverging_trials_are_flagged_and_counted_up_to_their_divergence(sr402dd, line):
    """Absurd torque noise (std 1e5 N m) makes the joints spin beyond π per step within a few
    steps: those trials are flagged, their later samples are NaN, and the statistics use each
    trial up to its divergence instead of turning it into a silent miss or a NaN median."""
    with pytest.warns(sfcore.DivergenceWarning, match="diverged"):
        rollouts = monte_carlo(sr402dd, line, 1e10, 20, seed=0)
    assert rollouts.diverged_count == 20 and np.all(rollouts.diverged >= 1)
    first = rollouts.diverged.min()
    assert np.all(np.isfinite(rollouts.p[:, :first])) and np.all(np.isnan(rollouts.p[:, -1]))
    miss = rollouts.miss_distance(line.p[0])
    assert np.all(np.isfinite(miss)) and np.all(miss < 1e-2)  # every trial started at p0
    assert rollouts.hit_rate(line.p[0], 0.008).hits == 20  # a hit before the divergence counts
    assert "20 of 20 trials" in repr(rollouts)


def test_quiet_runs_report_no_divergence_and_substeps_refine(sr402dd, line):
    rollouts = monte_carlo(sr402dd, line, 9.0, 16, seed=0)
    assert rollouts.diverged_count == 0
    fine = monte_carlo(sr402dd, line, 9.0, 16, seed=0, substeps=4)
    assert fine.substeps == 4
    # the same noise integrated 4x finer: end points agree to the integration error (< 1 mm)
    assert np.abs(fine.p - rollouts.p).max() < 1e-3
    with pytest.raises(sfcore.InvalidInputError, match="substeps"):
        monte_carlo(sr402dd, line, 9.0, 4, substeps=0)


def test_the_divergence_warning_points_at_the_caller(sr402dd, line):
    with pytest.warns(sfcore.DivergenceWarning) as record:
        monte_carlo(sr402dd, line, 1e9, 5, seed=0)
    assert record[0].filename == __file__  # not a line of sfcore's own


def test_talos_left_arm_trials_that_hit_then_diverge_count_as_hits():
    """Issue 12's arm: the TALOS left arm with its gripper joint on the chain (its tip then, now
    asked for by name), whose light gripper spins up under heavy noise (300 N^2 m^2, a line
    passing the ball at 0.15 s). A trial that passes the ball and later diverges is
    flagged, warned about, and counts as the hit it was; its miss distance is finite."""
    from sfcore.planning import retimed_line_in_reach
    from sfcore.runs.arms import BALL_OFFSET

    arm = sfcore.Arm.from_example("talos_left_arm", tip="gripper_left_motor_double_link",
                                  q_home=np.zeros(7))  # the home of issue 12 (a well-conditioned one would not spin)
    start = arm.position(arm.q_home)
    target = start - np.array(BALL_OFFSET)  # the offset issue 12 found in reach (its IK leaves a limit)
    line = retimed_line_in_reach(arm, start, target, 0.15, stretch=2.0, q_init=arm.q_home)
    with pytest.warns(sfcore.DivergenceWarning, match="trials diverged"):
        rollouts = monte_carlo(arm, line, 300.0, 200, seed=0)
    diverged = rollouts.diverged >= 0
    miss = rollouts.miss_distance(target)
    assert rollouts.diverged_count == int(diverged.sum()) >= 1
    assert np.all(np.isfinite(miss))
    hit_then_diverged = diverged & (miss < 0.008)
    assert hit_then_diverged.any()
    assert rollouts.hit_rate(target, 0.008).hits == int(np.sum(miss < 0.008))
    first = int(rollouts.diverged[hit_then_diverged][0])
    k = int(np.nanargmin(np.linalg.norm(rollouts.p[hit_then_diverged][0] - target, axis=1)))
    assert k < first  # the hit came before the divergence


def test_a_monte_carlo_that_does_not_fit_in_memory_is_refused_before_it_allocates(monkeypatch):
    """The API refuses as the command line does: a named ResourceError with the size it would need
    and how many trials fit, not numpy's MemoryError (or the machine swapping)."""
    from sfcore import arguments as inputs

    arm = sfcore.Arm.sr402dd()
    line = sfcore.plan_straight_line(arm, PAPER.p0, PAPER.pf, PAPER.duration, q_init=arm.q_home)
    monkeypatch.setattr(inputs, "available_memory", lambda: 10 * 2**20)  # a 10 MiB machine
    with pytest.raises(sfcore.exceptions.ResourceError, match=r"monte_carlo: 100000 trials .* GiB.*about \d+ fit"):
        monte_carlo(arm, line, 1.0, 100_000)
    assert monte_carlo(arm, line, 1.0, 100, progress=False).p.shape[0] == 100  # 0.6 MB: fits
    with pytest.raises(sfcore.exceptions.ResourceError, match="propagate_covariance"):
        monkeypatch.setattr(inputs, "available_memory", lambda: 2**10)
        sfcore.prediction.propagate_covariance(arm, line, 1.0)


def test_the_old_names_of_playback_and_of_the_scenarios_monte_carlo_warn(section_v):
    """`sfcore.simulate` was a noise-free playback and `Scenario.simulate` a Monte Carlo: renamed
    `playback` and `Scenario.monte_carlo`, the old names kept as deprecations."""
    plan = section_v.plan("planned")
    with pytest.warns(DeprecationWarning, match="sfcore.playback"):
        old = sfcore.simulate(section_v.arm, plan)
    assert np.array_equal(old, sfcore.playback(section_v.arm, plan))
    with pytest.warns(DeprecationWarning, match="Scenario.monte_carlo"):
        rollouts = section_v.simulate("planned", trials=5)
    assert np.array_equal(rollouts.p, section_v.monte_carlo("planned", trials=5).p)


def test_streamed_statistics_are_the_full_runs_numbers_bit_for_bit(sr402dd, section_v):
    """keep="statistics" keeps each trial's closest approach and the clouds at a few times, chunk
    by chunk: the same misses, hits and kept end points as the full array, for any chunking."""
    from sfcore.rollouts import StreamedRollouts

    plan = section_v.plan("planned")
    target = section_v.target
    full = monte_carlo(sr402dd, plan, 25.0, 3000, seed=0, progress=False)
    streamed = monte_carlo(sr402dd, plan, 25.0, 3000, seed=0, progress=False, keep="statistics", target=target,
                           cloud_times=[0.05, 0.1], chunk_size=700)
    assert isinstance(streamed, StreamedRollouts) and streamed.p_kept.shape == (3000, 3, 2)  # two times and the hit
    assert np.array_equal(streamed.miss_distance(), full.miss_distance(target))
    ours, theirs = streamed.hit_rate(target, 0.008), full.hit_rate(target, 0.008)
    assert (ours.hits, ours.trials, ours.low, ours.high) == (theirs.hits, theirs.trials, theirs.low, theirs.high)
    assert np.array_equal(streamed.errors_at([0.05, plan.hit_time]), full.errors_at([0.05, plan.hit_time]))
    with pytest.raises(sfcore.InvalidInputError, match="kept the misses to"):
        streamed.hit_rate([0.0, 0.0], 0.008)
    with pytest.raises(sfcore.InvalidInputError, match="not kept"):
        streamed.errors_at([0.3])
    with pytest.raises(sfcore.InvalidInputError, match="needs target="):
        monte_carlo(sr402dd, plan, 25.0, 10, keep="statistics")
    with pytest.raises(sfcore.InvalidInputError, match="keep"):
        monte_carlo(sr402dd, plan, 25.0, 10, keep="some")


def test_streamed_statistics_under_feedback_too(sr402dd, section_v):
    plan = section_v.plan("planned")
    held = sfcore.control.ComputedTorque(frequency_hz=2.0)
    full = monte_carlo(sr402dd, plan, 25.0, 600, seed=1, progress=False, controller=held)
    streamed = monte_carlo(sr402dd, plan, 25.0, 600, seed=1, progress=False, controller=held, keep="statistics",
                           target=section_v.target, chunk_size=250)
    assert np.array_equal(streamed.miss, full.miss_distance(section_v.target))
