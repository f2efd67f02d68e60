"""SwarmVecEnv(num_robots_choices=...): worlds of different swarm sizes in one SB3 VecEnv.

One SwarmVectorEnv per size, worlds split evenly, slots concatenated; world w (over the whole
list) equals ``formation_v1.parallel_env`` with that world's size reset with seed s + w, across
auto-resets, slot by slot."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

from agents.sb3 import SwarmVecEnv
from baselines import PotentialFieldPolicy
from swarm_env import formation_v1
from swarm_env.scenarios import Layout

torch.set_num_threads(1)

SIZES = (2, 3, 4)
KW = dict(radius=30.0, layout=Layout("box", size=60.0), max_cycles=12, converge_speed=10.0, settle_time=0.25)


def test_worlds_are_split_evenly_and_slots_concatenated():
    vec = SwarmVecEnv(5, seed=7, num_robots_choices=SIZES, **KW)
    assert [v.num_worlds for v in vec.venvs] == [2, 2, 1] and vec.sizes == [2, 3, 4]
    assert vec.num_worlds == 5 and vec.num_envs == 2 * 2 + 2 * 3 + 4
    assert vec.world_num_robots.tolist() == [2, 2, 3, 3, 4]
    assert vec.world_first_slot.tolist() == [0, 2, 4, 7, 10]
    assert vec.slot_world.tolist() == [0, 0, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 4]
    assert vec.get_attr("world_index", [3, 4, 13]) == [1, 2, 4]
    assert vec.get_attr("robot_index", [3, 4, 13]) == [1, 0, 3]
    assert vec.get_attr("num_robots", [0, 4, 13]) == [2, 3, 4]  # each slot's own vector env
    assert all(v.single_observation_space == vec.observation_space for v in vec.venvs)
    assert [c.num_robots for c in vec.cores] == [2, 3, 4] and vec.cores[1] is vec.venvs[1].core
    assert vec.seed(100) == [100 + w for w in vec.slot_world]
    with pytest.raises(AttributeError, match="swarm sizes"):
        _ = vec.num_robots
    with pytest.raises(AttributeError, match="venvs"):
        _ = vec.venv
    # one size behaves as before
    one = SwarmVecEnv(2, num_robots=3)
    assert one.num_robots == 3 and one.venv is one.venvs[0] and one.num_envs == 6


@pytest.mark.parametrize(
    "extra", [{}, {"shape_choices": ("triangle", "hexagon"), "radius_range": (20.0, 40.0)}]
)
def test_each_world_equals_the_single_env_of_its_size_across_auto_resets(extra):
    seed = 3
    kw = {**{k: v for k, v in KW.items() if not (k == "radius" and extra)}, **extra}
    vec = SwarmVecEnv(4, seed=seed, num_robots_choices=(2, 4), residual=True, **kw)
    sizes = vec.world_num_robots.tolist()
    envs = [formation_v1.parallel_env(num_robots=n, residual=True, **kw) for n in sizes]
    obs = vec.reset()
    first = vec.world_first_slot
    for w, env in enumerate(envs):
        o, _ = env.reset(seed=seed + w)
        np.testing.assert_array_equal(obs[first[w] : first[w] + sizes[w]], np.stack(list(o.values())))
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(30):  # at least two episodes per world
        actions = rng.uniform(-1, 1, (vec.num_envs, 2)).astype(np.float32)
        obs, rewards, dones, infos = vec.step(actions)
        for w, env in enumerate(envs):
            sl = slice(first[w], first[w] + sizes[w])
            o, r, te, tr, inf = env.step(dict(zip(env.agents, actions[sl], strict=True)))
            a0 = env.possible_agents[0]
            np.testing.assert_array_equal(rewards[sl], np.array(list(r.values()), dtype=np.float32))
            assert dones[sl].tolist() == [te[a0] or tr[a0]] * sizes[w]
            if te[a0] or tr[a0]:
                ends += 1
                for i, s in enumerate(range(sl.start, sl.stop)):
                    np.testing.assert_array_equal(infos[s]["terminal_observation"], o[f"robot_{i}"])
                    assert infos[s]["TimeLimit.truncated"] == bool(tr[a0] and not te[a0])
                    assert infos[s]["metrics"] == inf[a0]["metrics"]
                    assert infos[s]["target"] == inf[a0]["target"]
                o, _ = env.reset()
            else:
                assert all("terminal_observation" not in infos[s] for s in range(sl.start, sl.stop))
            np.testing.assert_array_equal(obs[sl], np.stack(list(o.values())))
    assert ends >= 2 * len(envs)


def test_ppo_trains_on_mixed_sizes_and_shapes():
    vec = SwarmVecEnv(
        3,
        seed=0,
        num_robots_choices=(3, 5, 8),
        shape_choices=("triangle", "square", "hexagon"),
        radius_range=(20.0, 40.0),
        max_cycles=20,
    )
    env = VecMonitor(vec)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=400)
    assert model.num_timesteps >= 400  # 16 steps x 16 slots per rollout
    targets = []
    seen = []

    def record(locals_, globals_):
        info = locals_["info"]
        if locals_["done"]:
            seen.append(locals_["i"])
            targets.append(info["target"])

    evaluate_policy(model, env, n_eval_episodes=vec.num_envs, callback=record, warn=False)
    # every slot of every size finished an episode, reporting its world's target
    assert sorted(set(seen)) == list(range(vec.num_envs))
    assert {t["shape"] for t in targets} <= {"triangle", "square", "hexagon"}
    assert all(20.0 - 1e-9 <= t["radius"] <= 40.0 + 1e-9 for t in targets)
    # the scripted controller acts on the mixed env as on any other
    rewards, _ = evaluate_policy(PotentialFieldPolicy(env), env, n_eval_episodes=vec.num_envs, warn=False)
    assert np.isfinite(rewards)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_robots_choices": ()}, "non-empty"),
        ({"num_robots_choices": 10}, "non-empty sequence.*10"),
        ({"num_robots_choices": (10, 0)}, "positive integers, got 0"),
        ({"num_robots_choices": (10, 2.5)}, "positive integers, got 2.5"),
        ({"num_robots_choices": (True, 3)}, "positive integers, got True"),
        ({"num_robots_choices": (3, 4), "num_robots": 5}, "num_robots=5 and num_robots_choices"),
        ({"num_robots_choices": (3, 4, 5, 6)}, "num_worlds=3 is fewer than the 4 swarm sizes"),
    ],
)
def test_bad_sizes_raise_naming_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SwarmVecEnv(3, **kwargs)


def test_render_a_world_of_the_second_size(robot_pixels):
    pytest.importorskip("pygame")
    vec = SwarmVecEnv(2, seed=0, num_robots_choices=(2, 5), render_mode="rgb_array", **KW)
    vec.reset()
    vec.step(np.zeros((vec.num_envs, 2), dtype=np.float32))
    frames = vec.get_images()
    assert len(frames) == 2 and all(f.ndim == 3 and f.dtype == np.uint8 for f in frames)
    assert all(robot_pixels(f) > 0 for f in frames)  # drawn worlds, not blank frames
    assert vec.env_method("render", indices=[vec.num_envs - 1])[0].shape == frames[1].shape
    vec.close()
