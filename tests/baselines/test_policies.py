"""The scripted policies as a user calls them: dict API, SB3 predict, variants, action space."""

from __future__ import annotations

import numpy as np
import pytest

from baselines import VARIANTS, PotentialFieldPolicy, RandomPolicy, ZeroPolicy
from swarm_env import formation_v1
from swarm_env.controller import potential_field_force
from swarm_env.forces import limit_norm
from swarm_env.vector import SwarmVectorEnv


def test_potential_field_actions_lie_in_action_space_and_equal_the_controller():
    env = formation_v1.parallel_env(scenario="obstacles", max_cycles=200)
    policy = PotentialFieldPolicy(env)
    obs, _ = env.reset(seed=3)
    core = env.unwrapped.core
    while env.agents:
        actions = policy(obs)
        assert set(actions) == set(env.agents)
        for agent, a in actions.items():
            assert env.action_space(agent).contains(a), (agent, a)
        expected = (
            limit_norm(
                potential_field_force(core.world, core.scenario.params, core.variants), core.max_force
            )[0]
            / core.max_force
        )
        got = np.stack([actions[a] for a in env.possible_agents])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)  # float32 observation
        obs, *_ = env.step(actions)


def test_policy_uses_the_env_variant():
    for name, kw in VARIANTS.items():
        env = formation_v1.parallel_env(scenario="convergence", max_cycles=5, **kw)
        policy = PotentialFieldPolicy(env)
        assert policy.variants.attraction == kw["attraction"], name
        assert policy.variants.repulsion == kw["repulsion"], name
        assert policy.variants.obstacle == kw["obstacle"], name


def test_predict_accepts_single_flat_and_batched_arrays():
    venv = SwarmVectorEnv(3, "transition", seed=0)
    obs = venv.reset()
    policy = PotentialFieldPolicy(venv)
    batched, state = policy.predict(obs)
    assert state is None
    assert batched.shape == (3, venv.num_robots, 2) and batched.dtype == np.float32
    flat, _ = policy.predict(obs.reshape(-1, obs.shape[-1]))
    single, _ = policy.predict(obs[1, 2])
    np.testing.assert_array_equal(flat.reshape(batched.shape), batched)
    np.testing.assert_array_equal(single, batched[1, 2])
    np.testing.assert_allclose(batched, venv.controller_actions(), atol=1e-6)


def test_predict_rejects_an_observation_of_the_wrong_size():
    env = formation_v1.parallel_env(scenario="transition")
    with pytest.raises(ValueError, match="features"):
        PotentialFieldPolicy(env).predict(np.zeros((4, 7), dtype=np.float32))


def test_policy_on_a_residual_env_is_the_zero_correction():
    env = formation_v1.parallel_env(scenario="transition", residual=True)
    obs, _ = env.reset(seed=0)
    actions = PotentialFieldPolicy(env)(obs)
    assert all(np.all(a == 0) for a in actions.values())


def test_policy_needs_a_swarm_env():
    with pytest.raises(TypeError, match="swarm_env"):
        PotentialFieldPolicy(object())


def test_random_policy_is_seeded_and_bounded_and_zero_is_zero():
    env = formation_v1.parallel_env(scenario="transition")
    obs, _ = env.reset(seed=0)
    a1 = RandomPolicy(env, seed=5)(obs)
    a2 = RandomPolicy(env, seed=5)(obs)
    assert all(np.array_equal(a1[k], a2[k]) for k in a1)
    assert all(env.action_space(k).contains(v) for k, v in a1.items())
    assert not np.array_equal(a1["robot_0"], RandomPolicy(env, seed=6)(obs)["robot_0"])
    assert all(np.all(v == 0) for v in ZeroPolicy(env)(obs).values())


def test_policy_works_through_the_aec_env():
    """Through PettingZoo's AEC conversion the policy acts as in the parallel env: the same
    episode, to the metrics."""
    aec = formation_v1.env(scenario="transition", max_cycles=3)
    aec.reset(seed=0)
    policy = PotentialFieldPolicy(aec)
    acted = 0
    for _agent in aec.agent_iter():
        obs, _, term, trunc, _ = aec.last()
        action = None if term or trunc else policy.predict(obs)[0]
        if action is not None:
            assert aec.action_space(_agent).contains(action)
            acted += 1
        aec.step(action)
    par = formation_v1.parallel_env(scenario="transition", max_cycles=3)
    obs, _ = par.reset(seed=0)
    while par.agents:
        obs, *_ = par.step(PotentialFieldPolicy(par)(obs))
    assert acted == 3 * len(par.possible_agents)
    assert aec.unwrapped.metrics() == par.unwrapped.metrics()
