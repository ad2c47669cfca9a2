"""Property-based tests (hypothesis): whatever a user passes to the public API, only an
SfcoreError escapes, and whatever comes back is finite.

Each argument is drawn either valid or hostile (text, None, dicts, ragged lists, complex,
NaN and inf, bools where counts belong, wrong shapes, huge and negative numbers). The number
of examples is bounded so that the suite stays within a minute or two in CI.
"""

import functools
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sfcore
from sfcore.prediction import propagate_covariance

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
                    derandomize=True)

HOSTILE = st.one_of(
    st.none(), st.text(max_size=5), st.booleans(), st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.complex_numbers(allow_nan=False, max_magnitude=10), st.just(float("nan")), st.just(float("inf")),
    st.just([[1.0, 2.0], [3.0]]), st.just([1.0, "a"]), st.just(np.array([object()], dtype=object)),
    st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.floats(-10, 10), max_size=4), st.just(np.zeros((2, 2, 2))), st.just(np.array([1 + 2j, 3j])),
)


def vector(size, scale=1.0):
    return st.lists(st.floats(-scale, scale, allow_nan=False), min_size=size, max_size=size).map(np.array)


def maybe(valid):
    return st.one_of(valid, valid, HOSTILE)  # two valid draws for one hostile


def finite(result):
    if isinstance(result, (tuple, list)):
        return all(finite(r) for r in result)
    if isinstance(result, np.ndarray):
        return result.dtype.kind in "biuf" and bool(np.all(np.isfinite(result)))
    if isinstance(result, float):
        return math.isfinite(result)
    return True


def call(fn, *args, **kwargs):
    try:
        result = fn(*args, **kwargs)
    except sfcore.SfcoreError:
        return None
    return result


@pytest.fixture(scope="module")
def arm():
    return sfcore.Arm.sr402dd()


@functools.cache
def _rollouts(arm, line):
    return sfcore.monte_carlo(arm, line, 1.0, 3, progress=False)


@pytest.fixture(scope="module")
def line(arm):
    return sfcore.plan_straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.05)


@SETTINGS
@given(q=maybe(vector(2, 3.0)), v=maybe(vector(2, 3.0)), tau=maybe(vector(2, 10.0)))
def test_arm_methods(arm, q, v, tau):
    for method, args in ((arm.mass, (q,)), (arm.bias, (q, v)), (arm.gravity, (q,)), (arm.gravity_jacobian, (q,)),
                         (arm.jacobian, (q,)), (arm.position, (q,)), (arm.forward_dynamics, (q, v, tau)),
                         (arm.inverse_dynamics, (q, v, tau)), (arm.jacobian_dot_v, (q, v))):
        assert finite(call(method, *args))


@SETTINGS
@given(rows=st.integers(1, 4), q=st.one_of(st.none(), HOSTILE), v=st.one_of(st.none(), HOSTILE))
def test_batched_methods(arm, rows, q, v):
    rng = np.random.default_rng(rows)
    good = rng.normal(size=(rows, 2))
    q = good if q is None else q
    v = good if v is None else v
    for method, args in ((arm.position_batch, (q,)), (arm.world_position_batch, (q,)), (arm.jacobian_batch, (q,)),
                         (arm.forward_dynamics_batch, (q, v, good)), (arm.inverse_dynamics_batch, (q, good[:1], v))):
        assert finite(call(method, *args))


@SETTINGS
@given(noise_var=maybe(st.floats(0, 50)), trials=maybe(st.integers(1, 20)), seed=maybe(st.integers(0, 100)),
       period=maybe(st.sampled_from([None, 1e-3, 2e-3])), integrator=maybe(st.sampled_from(["euler", "rk4"])),
       chunk_size=maybe(st.sampled_from([None, 1, 7, 64])), first_trial=maybe(st.integers(0, 1000)))
def test_monte_carlo(arm, line, noise_var, trials, seed, period, integrator, chunk_size, first_trial):
    rollouts = call(sfcore.monte_carlo, arm, line, noise_var, trials, seed=seed, period=period,
                    integrator=integrator, chunk_size=chunk_size, first_trial=first_trial, progress=False)
    if rollouts is not None:
        assert finite(rollouts.p)
        assert finite(call(rollouts.hit_rate, line.p[-1], 0.008).rate)


@SETTINGS
@given(target=maybe(vector(2, 0.4)), dt=maybe(st.sampled_from([1e-3, 2e-3])),
       direction=maybe(st.sampled_from(["N", "gramian", "propagated"])), noise_var=maybe(st.floats(0, 10)),
       horizon=maybe(st.floats(1e-3, 0.2)), diameter=maybe(st.floats(1e-3, 0.05)))
def test_plan_hitting(arm, target, dt, direction, noise_var, horizon, diameter):
    plan = call(sfcore.plan_potential_field, arm, target, start=[0.22, 0.0], dt=dt, time_limit=0.05,
                direction=direction, noise_variance=noise_var, gramian_horizon=horizon, ball_diameter=diameter)
    if plan is not None:
        assert finite(plan.q) and finite(plan.tau) and finite(plan.p)


@SETTINGS
@given(p0=maybe(vector(2, 0.3)), pf=maybe(vector(2, 0.3)), duration=maybe(st.floats(0.01, 0.1)),
       dt=maybe(st.sampled_from([1e-3, 5e-3])))
def test_straight_line(arm, p0, pf, duration, dt):
    line = call(sfcore.plan_straight_line, arm, p0, pf, duration, dt=dt)
    if line is not None:
        assert finite(line.q) and finite(line.tau)


@SETTINGS
@given(target=maybe(vector(2, 0.5)), q_init=maybe(vector(2, 3.0)), tol=maybe(st.floats(1e-12, 1e-3)),
       max_iter=maybe(st.integers(1, 50)))
def test_solve_ik(arm, target, q_init, tol, max_iter):
    assert finite(call(sfcore.solve_ik, arm, target, q_init, tol=tol, max_iter=max_iter))


@SETTINGS
@given(noise_var=maybe(st.floats(0, 50)), period=maybe(st.sampled_from([None, 1e-3, 5e-3])),
       method=maybe(st.sampled_from(["linear", "unscented"])), kappa=maybe(st.floats(-1.5, 3.0)))
def test_propagate_covariance(arm, line, noise_var, period, method, kappa):
    prediction = call(propagate_covariance, arm, line, noise_var, period=period, method=method, kappa=kappa)
    if prediction is not None:
        assert finite(prediction.covariance)


@SETTINGS
@given(hits=maybe(st.integers(0, 50)), trials=maybe(st.integers(1, 50)))
def test_wilson_interval(hits, trials):
    interval = call(sfcore.wilson_interval, hits, trials)
    if interval is not None:
        low, high = interval
        assert 0.0 <= low <= high <= 1.0 and finite(interval)


@SETTINGS
@given(stride=maybe(st.integers(1, 20)), direction=maybe(st.sampled_from(["N", "gramian"])),
       until=st.one_of(st.none(), maybe(st.floats(0.0, 0.05))), time=maybe(st.floats(0.0, 0.05)))
def test_statistics_and_trajectory_lookups(arm, line, stride, direction, until, time):
    """A stride of 0 divided by zero, NaN times became garbage indices, a 2-D direction was ambiguous."""
    angles = call(sfcore.tangent_angles, arm, line, stride, direction)
    assert angles is None or (angles[0].size >= 1 and finite(angles[0]))
    call(sfcore.mean_tangent_angle, arm, line, until)
    index = call(line.index_at, time)
    if index is not None:
        assert np.all((0 <= index) & (index < line.n_samples))
    call(sfcore.line_angle, time, [1.0, 0.0])


@SETTINGS
@given(path=HOSTILE, tip=st.one_of(st.none(), HOSTILE), locked=st.one_of(st.none(), HOSTILE),
       kind=maybe(st.sampled_from(["pd", "lqr", "feedforward"])), variance=maybe(st.floats(0.0, 30.0)))
def test_loaders_controllers_and_noise(path, tip, locked, kind, variance):
    """Non-path paths, array tips, non-mapping locks, unhashable controller kinds and text
    variances raised TypeError, ValueError or AttributeError."""
    call(sfcore.Arm.from_urdf, path)
    call(sfcore.Arm.from_example, "sr402dd", tip=tip, locked=locked)
    call(sfcore.make_controller, kind)
    noise = call(sfcore.GaussianNoise, variance)
    assert noise is None or (noise.variance.size >= 1 and finite(noise.variance))


@SETTINGS
@given(hit_time=st.one_of(maybe(st.floats(0.05, 0.4)), st.just(1e308)),
       stretch=st.one_of(maybe(st.floats(1.1, 3.0)), st.just(1e308)), dt=maybe(st.just(1e-3)),
       path=HOSTILE, times=maybe(st.lists(st.floats(0.0, 0.05), min_size=1, max_size=3)),
       p=maybe(vector(2, 0.3)))
def test_durations_paths_and_points(arm, line, tmp_path_factory, hit_time, stretch, dt, path, times, p):
    """A hit time of 1e308 s overflowed a sample count, a stretch of 1e308 divided by zero, a
    holding trajectory took any dt, a path that is no path was a TypeError, 2-D times an einsum error."""
    from sfcore.planning import plan_windup, retimed_line

    q0 = line.q[0]
    call(plan_windup, arm, (0.3, 0.2), hit_time, q0=q0, iterations=1, dt=dt)
    call(sfcore.plan_straight_line, arm, (0.22, 0.0), (0.3, 0.2), 0.4, dt=1e-300 if isinstance(stretch, float) and stretch == 1e308 else dt)
    call(retimed_line, arm, (0.22, 0.0), (0.3, 0.2), hit_time, stretch=stretch, dt=dt)
    held = call(sfcore.holding_trajectory, arm, q0, hit_time, dt)
    assert held is None or finite(held.q)
    call(sfcore.Trajectory.load, path)
    if not isinstance(path, str):  # a name would be written (into the working folder): refused types only
        call(line.save, path)
    call(sfcore.require_ok, path)
    call(arm.embed, p)
    clouds = call(sfcore.error_clouds, arm, _rollouts(arm, line), times)
    assert clouds is None or finite(clouds.covariance)
    corrupt = tmp_path_factory.mktemp("t") / "x.npz"
    corrupt.write_bytes(b"not a zip")
    assert call(sfcore.Trajectory.load, corrupt) is None


@settings(SETTINGS, max_examples=20)  # a scene takes 0.1 s to build; its arguments are checked before that
@given(target=maybe(vector(2, 0.3)), radius=st.one_of(st.none(), maybe(st.floats(0.001, 0.05))))
def test_scene_ball(arm, line, target, radius):
    from sfcore import viz

    call(viz.scene_for, arm, line, target=target, radius=radius, glyphs=2)


CONFIGS = sorted((__import__("pathlib").Path(__file__).parent.parent / "configs").glob("*.toml"))


def _leaves(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaves(value, prefix + (key,))
        else:
            yield prefix + (key,)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(config=st.sampled_from(CONFIGS), pick=st.integers(0, 10**6), value=HOSTILE)
def test_mutated_configs_fail_with_a_config_error_or_validate(config, pick, value):
    """A shipped config with one value replaced by junk: loading and validating it (the arm, the
    start and target) either works or raises an SfcoreError naming the problem."""
    import copy

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    from sfcore.runs import Scenario
    from sfcore.runs.config import from_dict

    raw = tomllib.loads(config.read_text())
    leaves = list(_leaves(raw))
    path = leaves[pick % len(leaves)]
    mutated = copy.deepcopy(raw)
    node = mutated
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value.tolist() if isinstance(value, np.ndarray) and value.dtype != object else value
    try:
        Scenario(from_dict(mutated, config), check=False)
    except sfcore.SfcoreError as exc:
        assert str(exc)


SR402DD_CONFIGS = [c for c in CONFIGS if c.stem in ("paper_hitting", "paper_error_direction", "sweep_gains")]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(config=st.sampled_from(SR402DD_CONFIGS), pick=st.integers(0, 10**6),
       factor=st.sampled_from([0.0, 0.5, 1.5, 3.0, 20.0, -1.0]))
def test_what_validate_passes_run_does_not_reject(config, pick, factor, tmp_path_factory):
    """A shipped config with one number scaled (plausible mistakes, not junk): if `sfcore
    validate`'s checks pass, the run raises no SfcoreError (it may plan a motion that fails;
    that is a status, not an error)."""
    import copy

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    from sfcore.runs import run_experiment
    from sfcore.runs.config import from_dict
    from sfcore.runs.run import prepare

    raw = tomllib.loads(config.read_text())
    numbers = [path for path in _leaves(raw) if _number_at(raw, path)]
    path = numbers[pick % len(numbers)]
    mutated = copy.deepcopy(raw)
    node = mutated
    for key in path[:-1]:
        node = node[key]
    value = node[path[-1]]
    node[path[-1]] = [factor * x for x in value] if isinstance(value, list) else type(value)(factor * value)
    mutated.setdefault("simulation", {})["trials"] = 5
    mutated.setdefault("outputs", {}).update({"figures": False, "html": False, "arrays": False})
    try:  # what `sfcore validate` does
        cfg = from_dict(mutated, config)
        prepare(cfg)
    except sfcore.SfcoreError:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sfcore.SfcoreWarning)  # diverging trials may warn
        run_experiment(cfg, tmp_path_factory.mktemp("run") / "out", progress=False)


def _number_at(raw, path):
    node = raw
    for key in path:
        node = node[key]
    numeric = (int, float)
    return (isinstance(node, numeric) and not isinstance(node, bool)) or (
        isinstance(node, list) and node and all(isinstance(x, numeric) and not isinstance(x, bool) for x in node))
