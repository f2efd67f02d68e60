"""SwarmVectorEnv: E worlds reproduce E single envs seeded s + i exactly, across auto-resets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.metrics import METRIC_NAMES
from swarm_env.vector import SwarmVectorEnv


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("convergence", {"num_robots": 6}),
        ("obstacles", {"num_robots": 5}),
        ("channel", {"num_robots": 4, "residual": True}),
        ("transition_moving", {}),
        ("convergence", {}),  # the default 30 robots and K ~ 1132 contour samples
    ],
)
def test_worlds_reproduce_single_envs_across_auto_reset(scenario, overrides):
    E, seed, max_cycles, steps = 3, 11, 7, 18  # two auto-resets per world
    if not overrides:
        E, max_cycles, steps = 4, 3, 7
    venv = SwarmVectorEnv(E, scenario, seed=seed, max_cycles=max_cycles, **overrides)
    envs = [formation_v1.parallel_env(scenario, max_cycles=max_cycles, **overrides) for _ in range(E)]
    N, D = venv.num_robots, venv.observation_size
    obs = venv.reset()
    assert obs.shape == (E, N, D) and obs.dtype == np.float32
    single = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    agents = envs[0].possible_agents
    for i in range(E):
        assert np.array_equal(obs[i], np.stack([single[i][a] for a in agents]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, (E, N, 2)).astype(np.float32)
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        assert rewards.shape == (E, N) and terminated.shape == truncated.shape == (E,)
        for i, env in enumerate(envs):
            o, r, te, tr, inf = env.step({a: actions[i, j] for j, a in enumerate(agents)})
            assert np.array_equal(np.array([r[a] for a in agents]), rewards[i])
            assert terminated[i] == te[agents[0]] and truncated[i] == tr[agents[0]]
            assert infos["done"][i] == (te[agents[0]] or tr[agents[0]])
            final = np.stack([o[a] for a in agents])
            if infos["done"][i]:
                resets += 1
                assert np.array_equal(infos["final_observation"][i], final)
                assert infos["final_metrics"][i] == inf[agents[0]]["metrics"]
                o, _ = env.reset()  # the generator continues, as in the vector env
                final = np.stack([o[a] for a in agents])
            else:
                assert infos["final_metrics"][i] is None
            assert np.array_equal(obs[i], final)
            assert np.array_equal(venv.world.positions[i], env.unwrapped.positions)
            assert np.array_equal(venv.world.velocities[i], env.unwrapped.velocities)
            assert np.array_equal(venv.state()[i], env.state())
            assert np.array_equal(venv.controller_actions()[i], env.unwrapped.core.controller_actions()[0])
        for name, term in infos["reward_terms"].items():
            assert term.shape == (E, N), name
    assert resets == 2 * E


def test_final_metrics_are_complete():
    venv = SwarmVectorEnv(2, "transition", seed=0, num_robots=3, max_cycles=2)
    venv.reset()
    venv.step(np.zeros((2, 3, 2)))
    _, _, _, truncated, infos = venv.step(np.zeros((2, 3, 2)))
    assert truncated.all()
    for m in infos["final_metrics"]:
        assert set(m) == set(METRIC_NAMES)
        assert m["time"] == pytest.approx(2 * 0.05)
    # the worlds were reset: the metrics start over
    assert venv.metrics(0)["time"] == 0.0


def test_seed_none_is_random_and_seed_method_applies():
    a = SwarmVectorEnv(2, "convergence", num_robots=3)
    b = SwarmVectorEnv(2, "convergence", num_robots=3)
    assert not np.array_equal(a.reset(), b.reset())
    a.seed(5)
    b.seed(5)
    assert np.array_equal(a.reset(), b.reset())
    # world 1 with seed 5 is world 0 with seed 6
    c = SwarmVectorEnv(1, "convergence", num_robots=3)
    assert np.array_equal(c.reset(seed=6)[0], b.reset(seed=5)[1])


def test_bad_inputs():
    venv = SwarmVectorEnv(2, "transition", seed=0, num_robots=3)
    with pytest.raises(ValueError, match="reset"):
        venv.step(np.zeros((2, 3, 2)))
    venv.reset()
    with pytest.raises(ValueError, match=r"\(2, 3, 2\)"):
        venv.step(np.zeros((2, 3)))
    bad = np.zeros((2, 3, 2))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"robot_2 \(world 1\).*nan"):
        venv.step(bad)
    with pytest.raises(ValueError, match="num_robot"):
        SwarmVectorEnv(2, "transition", num_robot=3)
    with pytest.raises(ValueError, match="nowhere"):
        SwarmVectorEnv(2, "nowhere")
    with pytest.raises(ValueError, match="num_worlds"):
        SwarmVectorEnv(0, "transition")


def test_spaces_and_shapes():
    venv = SwarmVectorEnv(4, "obstacles", seed=0)
    obs = venv.reset()
    assert obs.shape == (4, 15, venv.single_observation_space.shape[0])
    assert venv.single_action_space.shape == (2,)
    assert venv.state().shape == (4, 4 * 15 + 8)
    assert venv.controller_actions().shape == (4, 15, 2)
    assert np.all(np.abs(venv.controller_actions()) <= 1.0 + 1e-12)
    assert venv.layout.size == venv.observation_size


@pytest.mark.exact_sums  # its step budget was set on the exact sums' trajectory, which is chaotic
def test_worlds_ending_at_different_steps_reproduce_single_envs():
    # robots start inside a static shape and settle: each world converges at its own step, so
    # auto-resets hit one world at a time (the partial-reset path of the core)
    from swarm_env.scenarios import Layout

    kw = dict(
        num_robots=5,
        radius=20.0,
        layout=Layout("shape"),
        repulsion="field",
        residual=True,
        settle_time=1.0,
        max_cycles=400,
    )
    E, seed = 3, 0
    venv = SwarmVectorEnv(E, "convergence", seed=seed, **kw)
    envs = [formation_v1.parallel_env("convergence", **kw) for _ in range(E)]
    venv.reset()
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    agents = envs[0].possible_agents
    zero = np.zeros((E, 5, 2), dtype=np.float32)
    done_at = {i: [] for i in range(E)}
    for t in range(330):
        obs, rewards, terminated, truncated, infos = venv.step(zero)
        for i, env in enumerate(envs):
            o, r, te, tr, inf = env.step({a: zero[i, j] for j, a in enumerate(agents)})
            assert np.array_equal(np.array([r[a] for a in agents]), rewards[i])
            if te[agents[0]] or tr[agents[0]]:
                assert terminated[i] and infos["final_metrics"][i] == inf[agents[0]]["metrics"]
                done_at[i].append(t)
                o, _ = env.reset()
            assert np.array_equal(obs[i], np.stack([o[a] for a in agents]))
            assert np.array_equal(venv.world.positions[i], env.unwrapped.positions)
    ends = [tuple(v) for v in done_at.values()]
    assert all(ends) and len(set(ends)) == E, ends  # every world ended, each at its own step


def test_partial_reset_joint_quantities_equal_full_recompute():
    venv = SwarmVectorEnv(4, "obstacles", seed=3, num_robots=6)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        venv.step(rng.uniform(-1, 1, (4, 6, 2)))
    core = venv.core
    held = core.pair_distances
    held_copy = held.copy()
    core.set_state(rng.uniform(-20, 20, (2, 6, 2)), worlds=np.array([1, 3]))
    assert np.array_equal(held, held_copy)  # arrays handed out earlier are not modified
    partial = core.view
    core._compute_joint()
    full = core.view
    assert full is not partial
    for f in dataclasses.fields(partial):
        value = getattr(partial, f.name)
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, getattr(full, f.name)), f.name
    assert np.array_equal(partial.pairs.distances(), full.pairs.distances())


def test_residual_is_added_to_the_limited_controller_force():
    # a correction of -1 x the controller's own action, at scale 1, cancels the applied force
    # exactly: robots at rest stay at rest. Added to the raw (unlimited) force, hundreds of
    # newtons outside the shape, it would barely change anything.
    venv = SwarmVectorEnv(2, "convergence", seed=3, residual=True, residual_scale=1.0)
    venv.reset()
    start = venv.world.positions.copy()
    venv.step(-venv.controller_actions())
    np.testing.assert_allclose(venv.world.velocities, 0.0, atol=1e-12)
    np.testing.assert_allclose(venv.world.positions, start, atol=1e-12)
