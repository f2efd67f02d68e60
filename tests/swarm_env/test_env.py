"""The PettingZoo env: official API checkers for every scenario, determinism, bad inputs,
episode end, inspection helpers."""

from __future__ import annotations

import functools
import types
import warnings

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    state_test,
)

from swarm_env import formation_v1
from swarm_env.catalogue import scenario_names
from swarm_env.env import FormationEnv
from swarm_env.metrics import METRIC_NAMES
from swarm_env.scenarios import Layout

SCENARIOS = scenario_names()
# small episodes so every checker runs through at least one truncation
FAST = {"max_cycles": 25}
# the large-N scenario at a size the API checkers run through in a second (its cell-list path at
# 300 robots is checked in test_swarm.py)
SIZE = {"swarm": {"num_robots": 60}}


def _zero_actions(env):
    return {a: np.zeros(2, dtype=np.float32) for a in env.agents}


def _random_actions(env, rng):
    return {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents}


# ------------------------------------------------------------------ pettingzoo.test, every scenario
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_api(scenario):
    parallel_api_test(formation_v1.parallel_env(scenario, **FAST, **SIZE.get(scenario, {})), num_cycles=40)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_aec_api(scenario):
    api_test(formation_v1.env(scenario, **FAST, **SIZE.get(scenario, {})), num_cycles=40)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_seed(scenario):
    parallel_seed_test(
        functools.partial(formation_v1.parallel_env, scenario, **FAST, **SIZE.get(scenario, {})),
        num_cycles=30,
    )


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_max_cycles(scenario):
    shim = types.SimpleNamespace(
        parallel_env=functools.partial(formation_v1.parallel_env, scenario, **SIZE.get(scenario, {})),
        env=functools.partial(formation_v1.env, scenario, **SIZE.get(scenario, {})),
    )
    max_cycles_test(shim)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_state(scenario):
    with warnings.catch_warnings():
        # the state holds positions / D, unbounded by design: the Box is (-inf, inf)
        warnings.filterwarnings("ignore", message=".*state space value is .*infinity")
        size = SIZE.get(scenario, {})
        state_test(
            formation_v1.env(scenario, **FAST, **size), formation_v1.parallel_env(scenario, **FAST, **size)
        )
    env = formation_v1.parallel_env(scenario, **FAST, **SIZE.get(scenario, {}))
    env.reset(seed=0)
    s = env.state()
    assert s.shape == env.state_space.shape == (4 * len(env.possible_agents) + 8,)
    assert s.dtype == np.float32 and np.all(np.isfinite(s))


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_render(scenario, monkeypatch):
    pytest.importorskip("pygame")  # the viz extra; our own render module must import without a skip
    import swarm_env.render  # noqa: F401

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # "human" mode opens a window: no display here
    render_test(functools.partial(formation_v1.env, scenario, **FAST, **SIZE.get(scenario, {})))


def test_registered_with_pettingzoo():
    env = pettingzoo.make("parallel", "swarm/formation-v1", scenario="transition", max_cycles=5)
    assert isinstance(env.unwrapped, FormationEnv)
    aec = pettingzoo.make("aec", "swarm/formation-v1", max_cycles=5)
    assert isinstance(aec.unwrapped, FormationEnv)
    assert formation_v1.raw_env is FormationEnv


# ------------------------------------------------------------------ determinism
def test_two_envs_same_seed_identical_for_200_steps():
    envs = [formation_v1.parallel_env("obstacles", num_robots=8) for _ in range(2)]
    out = [e.reset(seed=7)[0] for e in envs]
    for agent in envs[0].agents:
        assert np.array_equal(out[0][agent], out[1][agent])
    rngs = [np.random.default_rng(123), np.random.default_rng(123)]
    for _ in range(200):
        results = [e.step(_random_actions(e, r)) for e, r in zip(envs, rngs, strict=True)]
        (o1, r1, *_), (o2, r2, *_) = results
        assert o1.keys() == o2.keys()
        for agent in o1:
            assert np.array_equal(o1[agent], o2[agent])
            assert r1[agent] == r2[agent]  # exact floats
        assert np.array_equal(envs[0].unwrapped.positions, envs[1].unwrapped.positions)
        assert np.array_equal(envs[0].unwrapped.velocities, envs[1].unwrapped.velocities)
    assert envs[0].unwrapped.metrics() == envs[1].unwrapped.metrics()


def test_reset_with_seed_repeats_and_without_seed_continues():
    env = formation_v1.parallel_env("convergence", num_robots=5, max_cycles=3)
    env.reset(seed=3)
    first = env.unwrapped.positions
    env.reset(seed=3)
    assert np.array_equal(env.unwrapped.positions, first)
    env.reset()  # continues the generator: a new start
    assert not np.array_equal(env.unwrapped.positions, first)


# ------------------------------------------------------------------ bad inputs
@pytest.fixture
def small_env():
    env = formation_v1.parallel_env("transition", num_robots=3, max_cycles=4)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_names_agent_and_value(small_env, bad):
    actions = _zero_actions(small_env)
    actions["robot_1"] = np.array([0.0, bad], dtype=np.float32)
    with pytest.raises(ValueError, match=r"robot_1.*(nan|inf)"):
        small_env.step(actions)


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 1)), 0.5, [0.1], "up", None])
def test_wrong_action_shape_names_agent_and_value(small_env, bad):
    actions = _zero_actions(small_env)
    actions["robot_2"] = bad
    with pytest.raises(ValueError, match=rf"robot_2.*{__import__('re').escape(repr(bad)[:4])}"):
        small_env.step(actions)


def test_action_for_unknown_agent(small_env):
    actions = _zero_actions(small_env)
    actions["robot_99"] = np.array([0.25, 0.0])
    with pytest.raises(ValueError, match=r"robot_99.*0\.25"):
        small_env.step(actions)


def test_missing_agent(small_env):
    actions = _zero_actions(small_env)
    del actions["robot_0"]
    with pytest.raises(ValueError, match="robot_0"):
        small_env.step(actions)


def test_action_for_finished_agent(small_env):
    for _ in range(4):
        *_, truncations, _ = small_env.step(_zero_actions(small_env))
    assert all(truncations.values()) and small_env.agents == []
    with pytest.raises(ValueError, match=r"robot_0.*0\.5.*reset"):
        small_env.step({"robot_0": np.array([0.5, 0.5])})
    with pytest.raises(ValueError, match="reset"):
        small_env.step({})


def test_step_before_reset():
    env = formation_v1.parallel_env("transition", num_robots=2)
    with pytest.raises(ValueError, match="reset"):
        env.step({"robot_0": np.zeros(2), "robot_1": np.zeros(2)})


def test_actions_not_a_dict(small_env):
    with pytest.raises(TypeError, match="dict"):
        small_env.step(np.zeros((3, 2)))


def test_unknown_kwarg_and_scenario():
    with pytest.raises(ValueError, match="num_robot"):
        formation_v1.parallel_env(num_robot=3)
    with pytest.raises(ValueError, match="no_such_case"):
        formation_v1.parallel_env("no_such_case")
    with pytest.raises(ValueError, match="sideways"):
        formation_v1.parallel_env(attraction="sideways")
    with pytest.raises(ValueError, match="render_mode"):
        formation_v1.parallel_env(render_mode="ascii")
    with pytest.raises(ValueError, match="colour"):
        formation_v1.parallel_env(reward_weights={"colour": 1.0})


def test_unknown_agent_for_spaces(small_env):
    with pytest.raises(ValueError, match="robot_7"):
        small_env.observation_space("robot_7")


def test_out_of_box_actions_are_bounded_not_rejected(small_env):
    a = small_env.unwrapped
    out = a.core.validate_actions(np.full((1, 3, 2), 5.0))
    assert np.array_equal(out, np.ones((1, 3, 2)))
    small_env.step({ag: np.array([3.0, -7.0]) for ag in small_env.agents})


def test_integer_and_list_actions_accepted(small_env):
    """Lists, tuples and integer arrays act exactly as the same float32 actions do."""
    twin = formation_v1.parallel_env("transition", num_robots=3, max_cycles=4)
    twin.reset(seed=0)
    obs, rewards, *_ = small_env.step(
        {"robot_0": [0, 1], "robot_1": (0.5, 0.5), "robot_2": np.array([1, 0], dtype=np.int8)}
    )
    as_float = {
        a: np.asarray(v, dtype=np.float32)
        for a, v in {"robot_0": [0, 1], "robot_1": [0.5, 0.5], "robot_2": [1, 0]}.items()
    }
    obs2, rewards2, *_ = twin.step(as_float)
    assert np.array_equal(small_env.unwrapped.positions, twin.unwrapped.positions)
    assert rewards == rewards2 and all(np.array_equal(obs[a], obs2[a]) for a in obs)
    assert not np.array_equal(small_env.unwrapped.velocities[0], np.zeros(2))  # the action took effect


# ------------------------------------------------------------------ episode end
def test_truncation_at_max_cycles_empties_agents_and_reports_metrics():
    env = formation_v1.parallel_env("moving", num_robots=4, max_cycles=6)
    env.reset(seed=1)
    for t in range(1, 7):
        obs, rewards, terms, truncs, infos = env.step(_zero_actions(env))
        assert set(obs) == set(rewards) == set(terms) == set(truncs) == set(infos) == set(env.possible_agents)
        assert not any(terms.values())
        if t < 6:
            assert not any(truncs.values()) and env.agents == env.possible_agents
            assert all(info == {} for info in infos.values())
    assert all(truncs.values())
    assert env.agents == []
    for info in infos.values():
        assert set(info["metrics"]) == set(METRIC_NAMES)
        assert info["metrics"]["time"] == pytest.approx(6 * env.unwrapped.scenario.dt)
    assert env.unwrapped.metrics() == infos["robot_0"]["metrics"]


@pytest.mark.exact_sums  # its step budget was set on the exact sums' trajectory, which is chaotic
def test_converged_termination_in_a_static_shape():
    env = formation_v1.parallel_env(
        "convergence",
        num_robots=5,
        radius=20.0,
        layout=Layout("shape"),
        repulsion="field",
        residual=True,  # zero residual = the paper's controller
        max_cycles=1000,
        settle_time=1.0,
    )
    env.reset(seed=0)
    steps = 0
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(_zero_actions(env))
        steps += 1
    assert all(terms.values()) and not any(truncs.values()), f"no convergence in {steps} steps"
    assert steps < 1000
    m = infos["robot_3"]["metrics"]
    assert m["converged"] is True and m["inside_fraction"] == 1.0
    assert m["all_inside_time"] is not None
    # every robot was inside and slow for the last settle_time seconds
    assert np.all(np.linalg.norm(env.unwrapped.velocities, axis=1) < 0.5)


def test_moving_target_never_terminates_only_truncates():
    env = formation_v1.parallel_env(
        "moving", num_robots=3, layout=Layout("shape"), residual=True, max_cycles=120, settle_time=0.5
    )
    env.reset(seed=0)
    for _ in range(120):
        _, _, terms, truncs, _ = env.step(_zero_actions(env))
        assert not any(terms.values())
    assert all(truncs.values())


# ------------------------------------------------------------------ inspection and reset options
def test_positions_velocities_contour_are_copies_in_world_frame():
    env = formation_v1.parallel_env("obstacles", num_robots=4, max_cycles=5)
    env.reset(seed=0)
    u = env.unwrapped
    p = u.positions
    assert p.shape == (4, 2) and p.dtype == np.float64
    p[:] = 1e6
    assert not np.array_equal(u.positions, p)
    contour = u.target_contour()
    assert contour.shape == u.core.world.contour_points.shape[1:]
    # the obstacles triangle sits around (0, 130)
    assert np.allclose(contour.mean(axis=0), [0.0, 130.0], atol=10.0)
    assert u.target_vertices().shape == (3, 2)
    assert set(u.metrics()) == set(METRIC_NAMES)
    layout = u.observation_layout
    assert layout.controller == slice(layout.size - 2, layout.size)


def test_reset_options_place_robots():
    env = formation_v1.parallel_env("convergence", num_robots=3, max_cycles=5)
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [300.0, 300.0]])
    vel = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    obs, _ = env.reset(seed=0, options={"positions": pos, "velocities": vel})
    assert np.array_equal(env.unwrapped.positions, pos)
    assert np.array_equal(env.unwrapped.velocities, vel)
    layout = env.unwrapped.observation_layout
    assert obs["robot_0"][layout.inside][0] == 1.0 and obs["robot_2"][layout.inside][0] == 0.0
    assert np.allclose(obs["robot_0"][layout.velocity], [1.0 / 4.0, 0.0])
    env.reset(options={"speed": 1})  # unknown options are ignored (PettingZoo's checker sends some)
    with pytest.raises(ValueError, match="positions"):
        env.reset(options={"velocities": vel})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"positions": np.zeros((2, 2))})


def test_spaces_are_identical_objects():
    env = formation_v1.parallel_env("transition")
    assert env.observation_space("robot_0") is env.observation_space("robot_9")
    assert env.action_space("robot_0") is env.action_space("robot_3")
    assert env.observation_space("robot_0").shape == (env.unwrapped.observation_layout.size,)


def test_the_retired_formation_v0_says_to_use_v1():
    import importlib
    import sys

    sys.modules.pop("swarm_env.formation_v0", None)
    with pytest.raises(ImportError, match="formation_v1"):
        importlib.import_module("swarm_env.formation_v0")
