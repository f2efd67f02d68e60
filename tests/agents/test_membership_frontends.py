"""Robots that fail or join, and mixed swarm sizes, through the SB3 VecEnv and the TorchRL env
(issue 34): fixed N slots, an ``alive`` mask, dead slots zero and done, learners on them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from agents.sb3 import SwarmVecEnv  # noqa: E402
from agents.torchrl.algorithms import make_loss  # noqa: E402
from agents.torchrl.args import TorchRLTrainArgs  # noqa: E402
from agents.torchrl.env import GROUP, SwarmTorchRLEnv  # noqa: E402
from agents.torchrl.train import train  # noqa: E402

torch.set_num_threads(1)
FAIL = {"num_robots": 4, "max_cycles": 20, "failure_times": (0.2, 0.4), "join_times": (0.3,)}


def test_sb3_dead_slots_are_zero_and_done_and_ppo_learns_through_them():
    vec = SwarmVecEnv(2, seed=0, failure_mode="stop", **FAIL)
    vec.reset()
    saw_dead = False
    for _ in range(12):
        alive = vec.venv.alive.reshape(-1)
        obs, rewards, dones, infos = vec.step(np.zeros((vec.num_envs, 2)))
        now = vec.venv.alive.reshape(-1)
        dead = ~now
        saw_dead |= bool(dead.any())
        assert dones[dead].all() and not obs[dead].any() and not rewards[~alive].any()
        for i in np.flatnonzero(dead & ~dones.all()):
            assert infos[i]["alive"] is False and not infos[i]["terminal_observation"].any()
        assert not dones[now].any()  # the world goes on for the robots that act
    assert saw_dead
    model = PPO("MlpPolicy", VecMonitor(vec), n_steps=8, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    assert model.num_timesteps >= 64


def test_torchrl_alive_mask_is_in_the_spec_and_dead_slots_are_done():
    env = SwarmTorchRLEnv(num_worlds=2, seed=0, failure_mode="remove", **FAIL)
    assert (GROUP, "alive") in env.observation_spec.keys(True)
    check_env_specs(env)
    td = env.rollout(15, break_when_any_done=False)
    alive = td["next", GROUP, "alive"]
    assert (~alive).any()
    assert td["next", GROUP, "done"][~alive].all() and td["next", GROUP, "terminated"][~alive].all()
    assert not td["next", GROUP, "observation"][~alive.squeeze(-1)].any()
    assert not td["next", GROUP, "reward"][~td[GROUP, "alive"]].any()
    assert torch.isfinite(td["next", "state"]).all()


def test_torchrl_loss_leaves_the_dead_slots_out():
    opts = TorchRLTrainArgs(num_worlds=2, overrides={}, out="unused")
    from agents.torchrl.algorithms import build_modules

    env = SwarmTorchRLEnv(num_worlds=2, seed=0, **FAIL)
    actor, critic = build_modules(opts, env)
    assert make_loss(opts, actor, critic, masked=env.masked).loss_mask_key == (GROUP, "alive")
    assert make_loss(opts, actor, critic).loss_mask_key == "auto"  # unchanged without membership


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_torchrl_trains_on_a_mixed_size_batch(tmp_path, algo):
    # worlds of 2, 3 and 4 robots side by side, padded to 4 and masked; MAPPO's critic reads the
    # fixed-size state (4 N + 8, the padding zero)
    args = TorchRLTrainArgs(
        algo=algo, num_worlds=3, overrides={"num_robots_choices": (2, 3, 4), "max_cycles": 20}, n_steps=25,
        n_epochs=1, minibatches=2, net_arch=(8, 8), timesteps=300, checkpoint_freq=0, verbose=0,
        out=str(tmp_path / "run"),
    )  # fmt: skip
    run = train(args)
    assert (run / "model.pt").exists() or any(run.glob("*.pt"))
    env = SwarmTorchRLEnv(num_worlds=6, seed=0, num_robots_choices=(2, 3, 4))
    sizes = env.reset()[GROUP, "alive"].sum((-1, -2))
    assert env.num_robots == 4 and len(set(sizes.tolist())) > 1


def test_evaluate_a_policy_trained_small_at_larger_swarms(obstacles_run, capsys, tmp_path):
    # trained at 3 robots; evaluated at 5 and 8 with the same observation layout (per robot)
    from agents.cli import main

    argv = ["evaluate", "--policy", str(obstacles_run), "--num-robots", "5", "8", "--seeds", "1",
            "--set", "max_cycles=5", "--no-progress", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "num_robots=5" in out and "num_robots=8" in out
    assert (tmp_path / "num_robots_8").is_dir() and (tmp_path / "num_robots_5").is_dir()
    assert main(["evaluate", "--policy", str(obstacles_run), "--num-robots", "0", "--seeds", "1"]) == 2
    assert "--num-robots takes swarm sizes >= 1, got 0" in capsys.readouterr().err


@pytest.mark.parametrize("mode", ["stop", "remove"])
def test_rllib_adapters_drop_failed_agents_alike(mode):
    pytest.importorskip("ray.rllib")
    from agents.rllib.env import check_env, make_env

    kwargs = {"scenario": "convergence", "env_kwargs": {**FAIL, "failure_mode": mode, "num_robots": 5}}
    a, b = make_env({**kwargs, "adapter": "pettingzoo"}), make_env({**kwargs, "adapter": "core"})
    check_env(b)
    assert set(a.observation_space.keys()) == set(a.possible_agents)  # the joiner's space too
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    rng = np.random.default_rng(0)
    ended = set()
    for _ in range(20):
        assert oa.keys() == ob.keys() and not (set(oa) & ended)  # a dead agent sends nothing
        for agent in oa:
            np.testing.assert_array_equal(oa[agent], ob[agent])
        live = [x for x in oa if x not in ended]
        actions = {x: rng.uniform(-1, 1, 2).astype(np.float32) for x in live}
        oa, ra, ta, tra, _ = a.step(actions)
        ob, rb, tb, trb, _ = b.step(actions)
        assert ra == rb and ta == tb and tra == trb
        ended |= {x for x, t in ta.items() if t and x != "__all__"}
        oa = {x: o for x, o in oa.items() if x not in ended}
        ob = {x: o for x, o in ob.items() if x not in ended}
        if tra["__all__"] or ta["__all__"]:
            break
    assert len(ended) == 2 and tra["__all__"]
