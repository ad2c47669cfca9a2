"""Rollouts (sfcore.rollouts): the statistics read off the loci."""

import numpy as np
import pytest
from conftest import PAPER

import sfcore
from sfcore.control import PD


def _segment_distance(points, target):
    """The least distance from ``target`` to the polyline ``points`` (T, m), one segment at a time."""
    best = np.inf
    for a, b in zip(points[:-1], points[1:]):
        step = b - a
        s = 0.0 if step @ step == 0 else min(1.0, max(0.0, float((target - a) @ step / (step @ step))))
        best = min(best, float(np.linalg.norm(a + s * step - target)))
    return best


def test_miss_distance_is_the_closest_approach_up_to_a_divergence(sr402dd, plan):
    rollouts = sfcore.monte_carlo(sr402dd, plan, 25.0, 20, seed=0)
    target = plan.target
    expected = [_segment_distance(p, target) for p in rollouts.p]
    np.testing.assert_allclose(rollouts.miss_distance(target), expected, rtol=1e-12)
    # never more than the closest sample, which it was measured at before
    assert np.all(rollouts.miss_distance(target) <= np.min(np.linalg.norm(rollouts.p - target, axis=2), axis=1))
    rollouts.p[0, 100:] = np.nan  # a trial that diverged at sample 100 counts up to there
    assert np.isclose(rollouts.miss_distance(target)[0], _segment_distance(rollouts.p[0, :100], target))
    assert rollouts.hit_rate(target, 0.008).trials == 20
    np.testing.assert_allclose(rollouts.errors_at([0.1])[:, 0], rollouts.p[:, 100] - plan.p[100])


def test_a_fast_path_through_the_ball_between_two_samples_misses_it_by_nothing():
    """At 3.7 m/s and 1 ms the samples are 3.7 mm apart: a path through the ball midway between
    two of them was measured 1.85 mm away when the miss was the closest sample."""
    from sfcore.rollouts import closest_approach

    t = np.arange(10) * 1e-3
    path = np.stack([3.7 * t, 0.0005 + 0 * t], axis=1)[None]  # passes 0.5 mm from the ball
    ball = np.array([3.7 * 4.5e-3, 0.0])
    assert closest_approach(path, ball)[0] == pytest.approx(0.0005, rel=1e-9)
    assert closest_approach(path[:, :1], ball)[0] == pytest.approx(np.linalg.norm(path[0, 0] - ball))  # one sample


def test_the_record_names_the_controller(sr402dd, plan):
    open_loop = sfcore.monte_carlo(sr402dd, plan, 25.0, 5, seed=0)
    assert open_loop.to_dict()["controller"] == {"kind": "feedforward"} and open_loop.saturated_fraction == 0.0
    closed = sfcore.monte_carlo(sr402dd, plan, 25.0, 5, seed=0, controller=PD(kp=100.0, kd=10.0))
    assert closed.to_dict()["controller"]["kind"] == "pd" and "controller   pd" in closed.format()


def test_chunks_of_a_run_concatenate_to_the_run(sr402dd):
    from sfcore.exceptions import InvalidInputError
    from sfcore.rollouts import concatenate

    line = sfcore.plan_straight_line(sr402dd, PAPER.p0, PAPER.pf, PAPER.duration, q_init=sr402dd.q_home)
    whole = sfcore.monte_carlo(sr402dd, line, 9.0, 30, seed=2, progress=False)
    parts = [sfcore.monte_carlo(sr402dd, line, 9.0, count, seed=2, first_trial=first, progress=False)
             for first, count in ((0, 10), (10, 20))]
    joined = concatenate(parts)
    assert np.array_equal(joined.p, whole.p) and np.array_equal(joined.diverged, whole.diverged)
    options = {"keep": "statistics", "target": PAPER.pf, "cloud_times": [0.1, 0.2]}
    streamed = concatenate([sfcore.monte_carlo(sr402dd, line, 9.0, count, seed=2, first_trial=first, progress=False,
                                               **options) for first, count in ((0, 10), (10, 20))])
    assert np.array_equal(streamed.miss, whole.miss_distance(PAPER.pf))
    np.testing.assert_array_equal(streamed.errors_at([0.1, 0.2]), whole.errors_at([0.1, 0.2]))
    with pytest.raises(InvalidInputError, match="follow on"):
        concatenate(parts[::-1])


@pytest.mark.parametrize("m", [1, 2, 3])
def test_the_compiled_closest_approach_is_numpys_to_the_bit(m):
    """Issue 33: the compiled pass (one per trial) gives the numpy reference's numbers, bit for bit,
    on paths with stops (repeated samples), divergences (NaN tails), a trial all NaN, a path
    through the ball, and end points of every scale."""
    from sfcore.rollouts import closest_approach, closest_approach_numpy

    rng = np.random.default_rng(m)
    p = np.cumsum(rng.standard_normal((150, 80, m)) * rng.choice([1e-6, 1e-3, 1.0], size=(150, 1, m)), axis=1)
    target = p[:, 40].mean(0) + rng.standard_normal(m) * 1e-3
    p[3, 20:30] = p[3, 20]  # stopped: segments of no length
    p[5, 50:] = np.nan  # diverged at sample 50
    p[6] = np.nan  # diverged before it began
    p[7, :, :] = p[7, :1]  # at rest throughout
    p[8, 10] = target  # through the ball at a sample
    p[9, 60, 0] = np.inf
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning, match="All-NaN"):
        expected = closest_approach_numpy(p, target)
    got = closest_approach(p, target)
    assert got.tobytes() == expected.tobytes()
    assert np.isnan(got[6]) and got[8] == 0.0
    with pytest.warns(RuntimeWarning, match="All-NaN"):  # one sample: the distance to it (the reference's rule)
        single = closest_approach(p[:, :1], target)
    np.testing.assert_array_equal(single, np.linalg.norm(p[:, 0] - target, axis=1))
    as32 = p.astype(np.float32)  # other dtypes keep the reference
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning):
        np.testing.assert_array_equal(closest_approach(as32, target), closest_approach_numpy(as32, target))


def test_the_compiled_closest_approach_reads_a_strided_view_as_numpy_does():
    from sfcore.rollouts import closest_approach, closest_approach_numpy

    rng = np.random.default_rng(0)
    p = np.cumsum(rng.standard_normal((100, 60, 3)), axis=1)
    view = p[::3, ::2]  # every third trial, every second sample: not contiguous, not copied
    target = p[:, 30].mean(0)
    assert not view.flags["C_CONTIGUOUS"]
    assert closest_approach(view, target).tobytes() == closest_approach_numpy(view, target).tobytes()


def _two_passes(offsets, samples=400):
    """A path along x through the ball's plane twice: out and back, ``offsets[0]`` then
    ``offsets[1]`` [m] off the ball in y; shape ``(1, samples, 3)``."""
    t = np.linspace(0.0, 1.0, samples)
    x = 0.01 * np.cos(4 * np.pi * t)  # through x = 0 at t = 1/8, 3/8, 5/8, 7/8
    y = np.where(t < 0.5, offsets[0], offsets[1])
    return np.stack([x, y, 0 * t], axis=1)[None]


def test_the_first_pass_is_the_pass_that_enters_the_contact_radius_first():
    """A path that comes within the contact radius 3 mm off the ball, leaves, and comes back
    0.5 mm off: the first pass misses by 3 mm, the whole motion by 0.5 mm; with a 2 mm radius
    the first pass within it is the second (0.5 mm); one that never enters the radius misses by
    its closest approach, as over the whole motion."""
    from sfcore.rollouts import closest_approach, closest_approach_numpy

    path, ball = _two_passes((0.003, 0.0005)), np.zeros(3)
    assert closest_approach(path, ball)[0] == pytest.approx(0.0005, rel=1e-9)
    assert closest_approach(path, ball, contact_radius=0.005)[0] == pytest.approx(0.003, rel=1e-9)
    assert closest_approach(path, ball, contact_radius=0.002)[0] == pytest.approx(0.0005, rel=1e-9)
    assert closest_approach(path, ball, contact_radius=1e-4)[0] == closest_approach(path, ball)[0]
    for radius in (0.005, 0.002, 1e-4):  # the numpy reference's rule
        assert closest_approach_numpy(path, ball, contact_radius=radius)[0] == closest_approach(
            path, ball, contact_radius=radius)[0]
    fast = np.array([[[-0.004, 0.001, 0.0], [0.004, 0.001, 0.0], [0.004, 0.0, 0.0], [-0.004, 0.0, 0.0]]])
    # in and out of a 3 mm radius within one segment (1 mm off), then back through the centre
    assert closest_approach(fast, ball, contact_radius=0.003)[0] == pytest.approx(0.001, rel=1e-12)
    assert closest_approach(fast, ball)[0] == 0.0


@pytest.mark.parametrize("m", [2, 3])
def test_the_compiled_first_pass_is_numpys_to_the_bit(m):
    """The first pass's rule, compiled and in numpy, on the random paths of the closest
    approach's own test (stops, divergences, a trial all NaN) at radii that end some passes
    early; and on a trial that passes once, the same numbers as over the whole motion."""
    from sfcore.rollouts import closest_approach, closest_approach_numpy

    rng = np.random.default_rng(m)
    p = np.cumsum(rng.standard_normal((150, 80, m)) * rng.choice([1e-3, 1e-2], size=(150, 1, m)), axis=1)
    target = p[:, 40].mean(0)
    p[3, 20:30] = p[3, 20]
    p[5, 50:] = np.nan
    p[6] = np.nan
    whole = closest_approach(p, target)
    for radius in np.quantile(whole[np.isfinite(whole)], [0.2, 0.5, 0.9]):
        with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning, match="All-NaN"):
            expected = closest_approach_numpy(p, target, contact_radius=radius)
        got = closest_approach(p, target, contact_radius=radius)
        assert got.tobytes() == expected.tobytes()
        finite = np.isfinite(whole)
        assert np.all(got[finite] >= whole[finite])  # a pass of the motion, never closer than all of it
        beyond = finite & (whole > radius)  # never within the radius: the closest approach itself
        assert np.array_equal(got[beyond], whole[beyond])
        assert np.all((got[finite] <= radius) == (whole[finite] <= radius))  # the same hits at the radius
    line = np.linspace([-1.0, 0.001, 0.0][:m], [1.0, 0.001, 0.0][:m], 300)[None]
    once = line + 1e-4 * rng.standard_normal((20, 300, m))
    assert closest_approach(once, np.zeros(m), contact_radius=0.01).tobytes() == \
        closest_approach(once, np.zeros(m)).tobytes()


def test_a_streamed_run_keeps_the_first_passes_of_its_contact_radius(sr402dd):
    from sfcore.exceptions import InvalidInputError
    from sfcore.rollouts import concatenate

    line = sfcore.plan_straight_line(sr402dd, PAPER.p0, PAPER.pf, PAPER.duration, q_init=sr402dd.q_home)
    whole = sfcore.monte_carlo(sr402dd, line, 9.0, 30, seed=2, progress=False)
    options = {"keep": "statistics", "target": PAPER.pf, "contact_radius": 0.008}
    streamed = concatenate([sfcore.monte_carlo(sr402dd, line, 9.0, count, seed=2, first_trial=first, progress=False,
                                               **options) for first, count in ((0, 10), (10, 20))])
    assert np.array_equal(streamed.miss_distance(PAPER.pf, contact_radius=0.008),
                          whole.miss_distance(PAPER.pf, contact_radius=0.008))
    with pytest.raises(InvalidInputError, match="contact radius of 0.008 m only"):
        streamed.miss_distance(contact_radius=0.005)
    plain = sfcore.monte_carlo(sr402dd, line, 9.0, 5, seed=2, progress=False, keep="statistics", target=PAPER.pf)
    with pytest.raises(InvalidInputError, match="contact radius of none"):
        plain.miss_distance(contact_radius=0.008)
    with pytest.raises(InvalidInputError, match="contact_radius"):
        sfcore.monte_carlo(sr402dd, line, 9.0, 5, progress=False, contact_radius=-1.0, **{
            k: v for k, v in options.items() if k != "contact_radius"})
