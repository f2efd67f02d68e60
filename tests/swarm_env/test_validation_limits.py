"""One validation path: every override, constructor argument and reset option raises our
TypeError/ValueError naming it (never numpy's), leaves the state alone, and every accepted
configuration runs without NaN/inf; what one step may cost is bounded."""

from __future__ import annotations

import copy
import math
import pickle
import time
import traceback

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm_env import formation_v1
from swarm_env.core import SwarmCore, make_config
from swarm_env.validation import (
    LIMITS,
    MAX_CONTOUR_POINTS,
    NonFiniteStateError,
    check_int,
    check_integrator,
    check_number,
    check_seed,
)
from swarm_env.vector import SwarmVectorEnv

SMALL = {"num_robots": 4, "max_cycles": 5}


def _raised_by_us(err: BaseException) -> bool:
    """The innermost frame that raised is in swarm_env (not numpy, not gymnasium)."""
    frames = traceback.extract_tb(err.__traceback__)
    return bool(frames) and "/swarm_env/" in frames[-1].filename


def _finite_run(env, steps: int = 3) -> None:
    obs, _ = env.reset(seed=0)
    assert all(np.isfinite(o).all() for o in obs.values())
    rng = np.random.default_rng(0)
    for _ in range(steps):
        if not env.agents:  # the episode ended (max_cycles may be 1)
            break
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        obs, rewards, *_ = env.step(actions)
        u = env.unwrapped
        assert np.isfinite(u.positions).all() and np.isfinite(u.velocities).all()
        assert all(np.isfinite(o).all() for o in obs.values()) and all(
            math.isfinite(r) for r in rewards.values()
        )


# ---------------------------------------------------------------- the checks themselves
@pytest.mark.parametrize(
    ("value", "error", "words"),
    [
        (True, TypeError, "must be an integer"),
        ("3", TypeError, "must be an integer"),
        (None, TypeError, "must be an integer"),
        (1.5, ValueError, "must be an integer, got 1.5"),
        (float("nan"), ValueError, "must be an integer"),
        (0, ValueError, r"out of range: it must be an integer in \[1, 10000\]"),
        (10**20, ValueError, "out of range"),
    ],
)
def test_check_int_rejects_naming_the_value(value, error, words):
    with pytest.raises(error, match=words):
        check_int("substeps", value)
    assert check_int("substeps", 3.0) == 3 and check_int("substeps", np.int64(2)) == 2


def test_limits_bound_huge_and_tiny_values():
    for name, value in [("ForceParams.k_a", 1e308), ("mass", 1e-300), ("dt", 1e308), ("diameter", 2e4)]:
        with pytest.raises(ValueError, match=f"{name.split('.')[-1]}=.* is out of range"):
            check_number(name, value, positive=name != "diameter")
    assert set(LIMITS) >= {"k_a", "beta_m", "mass", "dt", "substeps", "num_robots", "radius"}


def test_seed_check():
    assert check_seed(None) is None and check_seed(np.int64(3)) == 3
    for bad, error in [(1.5, TypeError), ("3", TypeError), (True, TypeError), (-1, ValueError)]:
        with pytest.raises(error, match="seed must be"):
            check_seed(bad)


def test_unstable_integrator_is_refused_with_the_stable_range():
    check_integrator(mass=3.0, friction=5.0, dt=0.05, substeps=1)  # the defaults: 0.083
    with pytest.raises(ValueError, match=r"friction \* dt / \(substeps \* mass\) = .* must be <= 1") as err:
        formation_v1.parallel_env("convergence", mass=0.125, **SMALL)
    assert "mass >= 0.25 kg" in str(err.value) and "substeps >= 2" in str(err.value)
    with pytest.raises(ValueError, match="unstable integration"):
        formation_v1.parallel_env("convergence", friction=300.0, **SMALL)
    _finite_run(formation_v1.parallel_env("convergence", mass=0.125, substeps=2, **SMALL))  # the fix works


# ---------------------------------------------------------------- overrides and arguments
@pytest.mark.parametrize(
    ("overrides", "error", "words"),
    [
        ({"radius": "50"}, TypeError, "radius must be a number"),
        ({"radius": True}, TypeError, "radius must be a number"),
        ({"radius": 1e12}, ValueError, "radius=.* is out of range"),
        ({"substeps": 1e6}, ValueError, "substeps=.* is out of range"),
        ({"substeps": 10**20}, ValueError, "substeps=.* is out of range"),
        ({"substeps": 1.5}, ValueError, "substeps must be an integer"),
        ({"num_robots": float("nan")}, ValueError, "num_robots must be an integer"),
        ({"num_robots": "5"}, TypeError, "num_robots must be an integer"),
        ({"dt": 1e-9}, ValueError, "dt=.* is out of range"),
        ({"dt": 1e308}, ValueError, "dt=.* is out of range"),
        ({"k_a": 1e308}, ValueError, "k_a=.* is out of range"),
        ({"k_m": float("inf")}, ValueError, "k_m must be finite"),
        ({"mass": 1e-300}, ValueError, "mass=.* is out of range"),
        ({"a_max": 1e-300}, ValueError, "a_max=.* is out of range"),
        ({"diameter": 2e4}, ValueError, "diameter=.* is out of range"),
        ({"max_cycles": 2.5}, ValueError, "max_cycles must be an integer"),
        ({"max_cycles": True}, TypeError, "max_cycles must be an integer"),
        ({"num_contour_points": 10**9}, ValueError, "num_contour_points=.* is out of range"),
    ],
)
def test_bad_overrides_raise_our_error_everywhere(overrides, error, words):
    kw = {**SMALL, **overrides}
    if "max_cycles" in overrides or "dt" in overrides:
        kw = {"num_robots": 4, **overrides}
    for build in (
        lambda: formation_v1.parallel_env("convergence", **kw),
        lambda: SwarmVectorEnv(2, "convergence", **kw),
        lambda: make_config("convergence", **kw),
    ):
        with pytest.raises(error, match=words) as err:
            build()
        assert _raised_by_us(err.value), err.value


def test_vector_env_seed_is_checked_like_the_parallel_env():
    for bad in (1.5, "3", True):
        with pytest.raises(TypeError, match="seed must be an integer"):
            SwarmVectorEnv(2, "convergence", seed=bad, **SMALL)
        with pytest.raises(TypeError, match="seed must be an integer"):
            formation_v1.parallel_env("convergence", **SMALL).reset(seed=bad)
    venv = SwarmVectorEnv(2, "convergence", **SMALL)
    with pytest.raises(TypeError, match="seed must be an integer"):
        venv.reset(seed=2.0)
    with pytest.raises(ValueError, match="seed must be >= 0"):
        venv.seed(-1)


# ---------------------------------------------------------------- what a step may cost
def test_contour_samples_are_capped_so_a_huge_shape_steps_quickly():
    env = formation_v1.parallel_env("convergence", radius=1e6, **SMALL)
    assert env.unwrapped.core.world.config.num_contour_points == MAX_CONTOUR_POINTS
    t0 = time.monotonic()
    _finite_run(env, steps=3)
    assert time.monotonic() - t0 < 5.0  # was 8.5 s a step at radius 1e6 before the cap


def test_oversized_configurations_are_refused_before_allocating():
    with pytest.raises(ValueError, match="GiB .* most of it .* from num_robots="):
        SwarmVectorEnv(4096, "convergence", num_robots=256, max_cycles=5)  # dense pairs: 23 GiB
    with pytest.raises(ValueError, match="GiB .* most of it .* from dt="):
        SwarmVectorEnv(64, "convergence", num_robots=4, dt=2e-6, max_cycles=5, mass=30.0)
    with pytest.raises(ValueError, match="num_worlds=.* is out of range"):
        SwarmVectorEnv(10**9, "convergence", **SMALL)


def test_overflow_within_the_ranges_is_refused_naming_the_parameters():
    # each value is in range; together exp(beta_m (d_t - d)) would overflow in eq. 38
    with pytest.raises(ValueError, match=r"beta_m=900 x diameter=9000 .* eq. 38"):
        formation_v1.parallel_env("convergence", beta_m=900.0, diameter=9000.0, **SMALL)


def test_a_non_finite_state_is_detected_and_names_the_overrides():
    env = formation_v1.parallel_env("convergence", beta_m=0.5, diameter=2.0, **SMALL)
    env.reset(seed=0)
    env.unwrapped.core.world.velocities[:] = np.inf  # what an overflow would leave
    with pytest.raises(
        NonFiniteStateError, match=r"non-finite .*'convergence': .*diameter=2.0.*beta_m=0.5"
    ) as err:
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert isinstance(err.value, ValueError)


# ---------------------------------------------------------------- reset options
@pytest.mark.parametrize(
    ("options", "error", "words"),
    [
        ({"positions": np.full((4, 2), np.nan)}, ValueError, "'positions' must be finite"),
        ({"positions": np.full((4, 2), 1e200)}, ValueError, "'positions' entries must be within"),
        (
            {"positions": np.zeros((4, 2)), "velocities": np.full((4, 2), np.inf)},
            ValueError,
            "'velocities' must be finite",
        ),
        (
            {"positions": np.zeros((4, 2)), "velocities": np.full((4, 2), 1e3)},
            ValueError,
            "'velocities' entries",
        ),
        ({"positions": np.zeros((3, 2))}, ValueError, r"must have shape \(4, 2\)"),
        ({"positions": [["a", "b"]] * 4}, TypeError, "array of numbers"),
        ({"positions": np.zeros((4, 2), dtype=bool)}, TypeError, "array of numbers"),
        ({"positions": [[0, 0], [1]]}, ValueError, "array of numbers"),
        ({"velocities": np.zeros((4, 2))}, ValueError, "needs 'positions' too"),
    ],
)
def test_bad_start_states_are_rejected_and_leave_the_state_alone(options, error, words):
    env = formation_v1.parallel_env("convergence", **SMALL)
    env.reset(seed=3)
    env.step({a: np.ones(2, np.float32) for a in env.agents})
    before = (env.unwrapped.positions.copy(), env.unwrapped.velocities.copy(), env.state().copy())
    with pytest.raises(error, match=words) as err:
        env.reset(seed=4, options=options)
    assert _raised_by_us(err.value)
    after = (env.unwrapped.positions, env.unwrapped.velocities, env.state())
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


# ---------------------------------------------------------------- the fuzz test
NUMBER_NAMES = ["radius", "dt", "horizon", "mass", "friction", "a_max", "v_max", "body_radius", "diameter",
                "k_a", "k_ac", "k_r", "k_m", "k_o", "beta_a", "beta_r", "beta_m", "beta_o", "R_s", "lambda_c",
                "residual_scale", "settle_time", "converge_speed", "sensing_radius", "distance_scale"]  # fmt: skip
INT_NAMES = [
    "num_robots",
    "substeps",
    "max_cycles",
    "num_contour_points",
    "num_neighbours",
    "num_obstacle_points",
]
BAD = st.one_of(
    st.booleans(), st.text(max_size=3), st.none(), st.just([1.0]), st.just({"a": 1}),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**30), 10**30),
)  # fmt: skip
CHEAP_INTS = st.integers(-3, 12)  # accepted sizes stay cheap to run


@st.composite
def overrides(draw):
    out = {}
    for _ in range(draw(st.integers(1, 3))):
        if draw(st.booleans()):
            name = draw(st.sampled_from(NUMBER_NAMES))
            out[name] = draw(st.one_of(BAD, st.floats(1e-3, 1e3)))
        else:
            name = draw(st.sampled_from(INT_NAMES))
            out[name] = draw(st.one_of(st.booleans(), st.text(max_size=2), st.floats(-5, 20), CHEAP_INTS))
    out.setdefault("num_robots", 4)
    if "horizon" not in out:
        out.setdefault("max_cycles", 4)
    return out


@settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(overrides(), st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5)))
def test_fuzzed_overrides_raise_our_errors_or_run_finite(kw, start_scale):
    if (
        isinstance(kw.get("horizon"), (int, float))
        and not isinstance(kw["horizon"], bool)
        and kw["horizon"] > 1
    ):
        kw["horizon"] = 0.2  # keep accepted episodes short
    try:
        env = formation_v1.parallel_env("convergence", **kw)
    except (TypeError, ValueError) as err:
        assert _raised_by_us(err), f"{kw}: {type(err).__name__}: {err}"
        return
    N = env.unwrapped.core.num_robots
    try:
        _finite_run(env, steps=2)
    except NonFiniteStateError:
        return  # detected and named: an accepted configuration never yields NaN silently
    if start_scale is not None:
        before = env.state().copy()
        options = {"positions": np.full((N, 2), float(start_scale)) * np.arange(N)[:, None]}
        try:
            env.reset(seed=1, options=options)
        except (TypeError, ValueError) as err:
            assert _raised_by_us(err), f"{options}: {err}"
            assert np.array_equal(env.state(), before)
            return
        assert np.isfinite(env.state()).all()


# ---------------------------------------------------------------- copies
def test_env_pickles_and_deep_copies_after_render():
    pytest.importorskip("pygame")
    env = formation_v1.parallel_env("convergence", render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert np.array_equal(clone.unwrapped.positions, env.unwrapped.positions)
        clone.step({a: np.zeros(2, np.float32) for a in clone.agents})
        assert clone.render().shape == frame.shape  # the renderer is rebuilt on demand
    core = SwarmCore(make_config("convergence", **SMALL), 2)
    assert np.array_equal(pickle.loads(pickle.dumps(core)).world.positions, core.world.positions)
