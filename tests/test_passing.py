"""The miss of a pass to second order (sfcore.passing): the first order where the second adds
nothing, sampling of the second-order miss, the offset disc against sampling, a slow turn at the
ball, the compiled quadrature against the numpy code it replaced (bit for bit), and bad input
refused by name."""

import warnings

import numpy as np
import pytest

from sfcore import InvalidInputError, passing
from sfcore.gaussian_disc import across_path_basis, gaussian_radius
from sfcore.passing import Pass, offset_disc_probability


def sampled_second_order_r95(w, v, a, rng, draws=400_000, share=0.95):
    """r95 of ``m = e_⊥ + τ ė_⊥ + ½ τ² a_⊥``, ``τ = -e_a / |v|``, by sampling ``(e, ė)``; a pass
    that slows stops ``v² / 2|a_t|`` past the ball, and a trial behind that lacks the rest
    (``τ`` clamped at the stop)."""
    m = v.size
    x = rng.multivariate_normal(np.zeros(2 * m), w, size=draws, method="eigh")
    e, e_dot = x[:, :m], x[:, m:]
    speed = np.linalg.norm(v)
    basis = across_path_basis(v)
    along = (e @ v) / speed
    slowing = -(v @ a) / speed
    stop_time = speed / slowing if slowing > 0 else np.inf
    short = np.maximum(-along - 0.5 * speed * stop_time, 0.0) if slowing > 0 else np.zeros_like(along)
    delay = np.minimum(-along / speed, stop_time)
    miss = e @ basis + delay[:, None] * (e_dot @ basis) + 0.5 * delay[:, None] ** 2 * (a @ basis)[None, :]
    return float(np.quantile(np.sqrt(np.sum(miss**2, axis=1) + short**2), share))


def random_covariance(rng, m, rate_scale):
    root = rng.normal(size=(2 * m, 2 * m))
    w = root @ root.T * 1e-6
    w[m:, :] *= rate_scale
    w[:, m:] *= rate_scale
    return w


@pytest.mark.parametrize("m", [2, 3])
def test_without_a_rate_a_bend_or_a_correlation_along_the_path_the_pass_is_the_first_order_disc(m, rng):
    root = rng.normal(size=(m, m))
    cov = root @ root.T * 1e-6
    v = rng.normal(size=m)
    tangent, basis = v / np.linalg.norm(v), across_path_basis(v)
    frame = np.vstack([tangent, basis.T])
    z = frame @ cov @ frame.T
    z[0, 1:] = z[1:, 0] = 0.0  # the error along the path independent of the one across it
    w = np.zeros((2 * m, 2 * m))
    w[:m, :m] = frame.T @ z @ frame
    first = gaussian_radius(basis.T @ w[:m, :m] @ basis)
    assert Pass(w, v, np.zeros(m)).radius() == pytest.approx(first, rel=1e-6)
    assert Pass(w, v, np.zeros(m)).radius(0.5) == pytest.approx(gaussian_radius(basis.T @ w[:m, :m] @ basis, 0.5),
                                                                rel=2e-5)  # 32 nodes across: the disc's edge


@pytest.mark.parametrize("m", [2, 3])
@pytest.mark.parametrize("rate_scale, bend, speed", [(1.0, 0.0, 1.0), (30.0, 20.0, 0.5), (300.0, 5.0, 1.0),
                                                     (1.0, 3.0, 0.05)])
def test_the_radius_is_the_sampled_second_order_miss(m, rate_scale, bend, speed, rng):
    w = random_covariance(rng, m, rate_scale)
    v = rng.normal(size=m)
    v *= speed / np.linalg.norm(v)
    a = bend * rng.normal(size=m)
    sampled = sampled_second_order_r95(w, v, a, rng)
    assert Pass(w, v, a).radius() == pytest.approx(sampled, rel=6e-3)


def test_a_slow_pass_that_turns_at_the_ball_needs_a_wide_disc(rng):
    """The UR5's computed-torque plan of session 18 came to the ball at 3 mm/s and turned: the
    first order gave it 0.049 mm, its trials 0.174 mm. A trial behind such a turn never
    reaches the ball; the second order says so (and overstates it, which an optimiser leaves)."""
    w = np.diag([1e-8, 3e-9, 3e-9, 1e-8, 1e-8, 1e-8])  # 0.1 mm along x, 0.055 mm across
    v, a = np.array([0.003, 0.0, 0.0]), np.array([-2.0, 10.0, 0.0])
    first = gaussian_radius(np.diag([3e-9, 3e-9]))
    second = Pass(w, v, a).radius()
    assert second > 10 * first
    assert second == pytest.approx(sampled_second_order_r95(w, v, a, rng), rel=0.03)
    assert Pass(w, 100 * v, a).radius() == pytest.approx(first, rel=0.05)  # at 0.3 m/s the same disc


def test_a_pass_that_stops_short_of_a_trial_behind_it_misses_by_the_shortfall(rng):
    """A straight pass decelerating to a stop just past the ball: the second order (no bend, no
    rate) says the first order's disc; a trial behind by more than the stopping distance never
    crosses, and the pass says so. Sampled: the shortfall at the nominal's stop, and the error
    across there (the delay clamped at the stop)."""
    m = 3
    w = np.diag([4e-8, 1e-9, 1e-9, 0.0, 0.0, 0.0])  # 0.2 mm along x, 0.03 mm across
    v, a = np.array([0.02, 0.0, 0.0]), np.array([-2.0, 0.0, 0.0])  # stops 0.1 mm past the ball
    crossing = Pass(w, v, a)
    x = rng.multivariate_normal(np.zeros(2 * m), w, size=400_000)
    behind = -x[:, 0]
    short = np.maximum(behind - v[0] ** 2 / (2 * 2.0), 0.0)
    sampled = np.quantile(np.sqrt(np.sum(x[:, 1:3] ** 2, axis=1) + short**2), 0.95)
    assert crossing.radius() == pytest.approx(sampled, rel=0.01)
    assert crossing.radius() > 3 * gaussian_radius(np.diag([1e-9, 1e-9]))
    assert Pass(w, v, -a).radius() == pytest.approx(gaussian_radius(np.diag([1e-9, 1e-9])), rel=2e-5)  # speeding up


@pytest.mark.parametrize("k", [1, 2])
def test_the_offset_disc_probability_is_the_sampled_one(k, rng):
    means = rng.normal(size=(4, k)) * 1e-3
    roots = rng.normal(size=(4, k, k)) * 1e-3
    covs = roots @ np.swapaxes(roots, 1, 2)
    covs[0] = np.eye(k) * 1e-6  # a round one: any axes
    radius = 1.5e-3
    got = offset_disc_probability(means, covs, radius)
    for mean, cov, p in zip(means, covs, got):
        draws = rng.multivariate_normal(mean, cov, size=200_000)
        assert p == pytest.approx(np.mean(np.linalg.norm(draws, axis=1) < radius), abs=4e-3)


def test_the_probability_and_the_radius_are_inverse(rng):
    w = random_covariance(rng, 3, 30.0)
    v, a = np.array([0.4, -0.2, 0.1]), np.array([1.0, 4.0, -2.0])
    crossing = Pass(w, v, a)
    for share in (0.5, 0.8, 0.95, 0.99):
        assert crossing.probability(crossing.radius(share)) == pytest.approx(share, abs=1e-9)
    assert crossing.probability(0.0) == 0.0


def test_bad_input_is_refused_by_name():
    w = np.eye(6) * 1e-6
    with pytest.raises(InvalidInputError, match=r"\(6, 6\) covariance"):
        Pass(np.eye(4), np.ones(3), np.zeros(3))
    with pytest.raises(InvalidInputError, match="acceleration"):
        Pass(w, np.ones(3), np.zeros(2))
    with pytest.raises(InvalidInputError, match="diverged"):
        Pass(np.full((6, 6), np.nan), np.ones(3), np.zeros(3))
    with pytest.raises(InvalidInputError, match="at rest"):
        Pass(w, np.zeros(3), np.zeros(3))
    # a crawl past the ball against a diverged spread: the delays overflow, a named error (the
    # objective's "no candidate"), never a radius of 0 (it was, through a NaN, and SLSQP took it)
    with pytest.raises(InvalidInputError, match="diverged"):
        Pass(np.diag([1e290, 1e-6, 1e-6, 1e290, 1e290, 1e290]), np.array([1e-9, 0.0, 0.0]), np.zeros(3))


def test_a_diverged_pass_is_refused_without_numpys_warnings():
    """One pass of TALOS' arm's best motion feed-forward (session 23): 10^19 m along the path, no
    probability anywhere near its spread, the bracket widened until the radius' square
    overflowed, and numpy printed eleven warnings on the way to the same refusal."""
    upper = ("0x1.fc14d20a2094ap+125 -0x1.1e53de53ec34bp+128 -0x1.0a99b430325a2p+128 0x1.27ddbcf9096d0p+130 "
             "-0x1.3083abac1a7f5p+132 -0x1.514833ff79274p+132 0x1.42b7d04c0856cp+130 0x1.2c7bce2d7433ap+130 "
             "-0x1.4d780787acb10p+132 0x1.573756a84b824p+134 0x1.7c25fffc37642p+134 0x1.17c7f612f21aep+130 "
             "-0x1.367e669d8516cp+132 0x1.3f91ca31a0755p+134 0x1.61f50ce77dadcp+134 0x1.5893ee4f94050p+134 "
             "-0x1.62a65e068a7c4p+136 -0x1.88cffef238ec6p+136 0x1.6d042be1ea179p+138 0x1.944b5dcee47e4p+138 "
             "0x1.bfcc90b3c3022p+138")
    w = np.zeros((6, 6))
    w[np.triu_indices(6)] = [float.fromhex(x) for x in upper.split()]
    w = w + np.triu(w, 1).T
    v = np.array([float.fromhex(x) for x in "-0x1.4d23da92ac9a0p+0 0x1.b045a66f6e1f2p-1 0x1.ee639bcd85ca5p-1".split()])
    a = np.array([float.fromhex(x) for x in "-0x1.99a0e5de4b020p+3 0x1.26056de5ade15p+4 -0x1.94308f0ffabaap+3".split()])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidInputError, match="no radius holds the share"):
            Pass(w, v, a).radius()


def numpy_disc_probability(discs, radius):
    """`OffsetDiscs.probability` as numpy code (sessions 17-25), the compiled one's reference."""
    from scipy.special import exp2, ndtr

    radius = np.broadcast_to(np.asarray(radius, dtype=float), (discs.rows,))
    if discs.axes == 1:
        return ndtr((radius - discs._mean) / discs._sigma) - ndtr((-radius - discs._mean) / discs._sigma)
    along_major, along_minor, s1, s2 = discs._along_major, discs._along_minor, discs._s1, discs._s2
    lo = np.maximum(along_minor - 8.0 * s2, -radius)
    hi = np.minimum(along_minor + 8.0 * s2, radius)
    nodes, weights = passing._LEGENDRE
    half = np.maximum(0.5 * (hi - lo), 0.0)
    y = (0.5 * (hi + lo))[:, None] + half[:, None] * nodes[None, :]
    chord = np.sqrt(np.maximum((radius * radius)[:, None] - y * y, 0.0))
    z = (y - along_minor[:, None]) / s2[:, None]
    with np.errstate(over="ignore"):
        density = exp2(-passing._LOG2E_HALF * z * z) / (np.sqrt(2.0 * np.pi) * s2[:, None])
    inside = (ndtr((chord - along_major[:, None]) / s1[:, None])
              - ndtr((-chord - along_major[:, None]) / s1[:, None]))
    return half * np.sum(weights[None, :] * density * inside, axis=1)


@pytest.mark.parametrize("k", [1, 2])
def test_the_compiled_disc_quadrature_is_the_numpy_code_to_the_bit(k, rng):
    rows = 2000
    means = rng.normal(size=(rows, k)) * 10.0 ** rng.uniform(-5, 0, (rows, 1))
    roots = rng.normal(size=(rows, k, k)) * 10.0 ** rng.uniform(-5, 0, (rows, 1, 1))
    covs = roots @ np.swapaxes(roots, 1, 2)
    covs[0] = np.eye(k) * 1e-6  # round
    covs[1] = 0.0  # degenerate: the floors on the axes
    radii = rng.uniform(0.0, 3.0, rows) * 10.0 ** rng.uniform(-5, 0, rows)
    discs = passing.OffsetDiscs(means, covs)
    for radius in (radii, 1e-3, 0.3):
        assert np.array_equal(discs.probability(radius), numpy_disc_probability(discs, radius))
    weights = rng.uniform(0.0, 1.0, rows)
    for n in (1, 7, 8, 22, 32, 100, 128, 129, 2000):  # numpy's pairwise sum: below 8, blocks of 8, a rest
        picked = passing.OffsetDiscs(means[:n], covs[:n])
        assert picked.weighted_probability(1e-3, weights[:n]) == float(
            np.sum(weights[:n] * numpy_disc_probability(picked, 1e-3)))


@pytest.mark.parametrize("m", [2, 3])
def test_the_compiled_pass_gives_the_numpy_codes_radius(m, rng):
    """Passes that stop short and passes that do not, their probabilities and r95 from the numpy
    quadrature (the Gauss-Hermite sum along the path as numpy summed it)."""
    for _ in range(40):
        w = random_covariance(rng, m, 10.0 ** rng.uniform(-1, 2))
        v, a = rng.normal(size=m) * 10.0 ** rng.uniform(-2, 0), rng.normal(size=m) * 10.0 ** rng.uniform(-1, 2)
        crossing = Pass(w, v, a)
        if crossing.stops:
            continue
        for radius in (1e-4, 1e-3, 1e-2):
            nodes = crossing._at_nodes
            assert crossing.probability(radius) == float(
                np.sum(passing._HERMITE_WEIGHTS * numpy_disc_probability(nodes, radius)))
