"""SwarmVecEnv honours SB3's VecEnv contract exactly as DummyVecEnv does, slot by slot.

The reference is SB3's own DummyVecEnv over E gymnasium envs, each one world of
``formation_v1.parallel_env`` (observations (N, D), actions (N, 2), per-robot rewards in the
info), seeded alike: DummyVecEnv seeds env e with s + e, as SwarmVecEnv seeds world e.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

from agents.sb3 import SwarmVecEnv
from baselines import ZeroPolicy
from swarm_env import formation_v1
from swarm_env.scenarios import Layout
from swarm_env.vector import SwarmVectorEnv

torch.set_num_threads(1)

E, N = 4, 3
# Robots start in a box larger than the shape, the residual controller pulls them in, and a
# world is "converged" once all are inside for 0.25 s: worlds end at different steps, some
# terminated, some truncated at max_cycles.
MIXED = dict(
    num_robots=N,
    radius=30.0,
    layout=Layout("box", size=60.0),
    max_cycles=40,
    converge_speed=10.0,
    settle_time=0.25,
    residual=True,
    residual_scale=0.1,
)


class OneWorld(gym.Env):
    """One world of the PettingZoo env as a gymnasium Env: obs (N, D), actions (N, 2),
    reward 0 with the per-robot rewards in ``info["rewards"]``."""

    metadata = {"render_modes": []}

    def __init__(self, **kwargs) -> None:
        self.par = formation_v1.parallel_env(**kwargs)
        self.agents = self.par.possible_agents
        d = self.par.observation_space(self.agents[0]).shape[0]
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (len(self.agents), d), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(self.agents), 2), np.float32)
        self.render_mode = None

    def reset(self, seed=None, options=None):
        obs, _ = self.par.reset(seed=seed)
        return np.stack([obs[a] for a in self.agents]), {}

    def step(self, action):
        obs, rew, term, trunc, _ = self.par.step({a: action[i] for i, a in enumerate(self.agents)})
        a0 = self.agents[0]
        info = {"rewards": np.array([rew[a] for a in self.agents], dtype=np.float32)}
        return np.stack([obs[a] for a in self.agents]), 0.0, term[a0], trunc[a0], info


def _pair(seed: int, **kwargs):
    vec = SwarmVecEnv(E, **kwargs)
    ref = DummyVecEnv([lambda: OneWorld(**kwargs) for _ in range(E)])
    assert vec.seed(seed) == [seed + s // N for s in range(E * N)]
    assert ref.seed(seed) == [seed + e for e in range(E)]
    return vec, ref


def test_matches_dummy_vec_env_slot_by_slot():
    vec, ref = _pair(11, **MIXED)
    obs, ref_obs = vec.reset(), ref.reset()
    assert obs.shape == (E * N, vec.observation_space.shape[0]) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs, ref_obs.reshape(E * N, -1))
    rng = np.random.default_rng(0)
    seen_terminated = seen_truncated = 0
    for _ in range(130):
        actions = rng.uniform(-1, 1, (E * N, 2)).astype(np.float32)
        obs, rewards, dones, infos = vec.step(actions)
        ref_obs, _, ref_dones, ref_infos = ref.step(actions.reshape(E, N, 2))
        assert rewards.dtype == np.float32 and rewards.shape == (E * N,)
        assert dones.dtype == bool and dones.shape == (E * N,)
        assert len(infos) == E * N
        np.testing.assert_array_equal(obs, ref_obs.reshape(E * N, -1))
        np.testing.assert_array_equal(dones, np.repeat(ref_dones, N))
        np.testing.assert_array_equal(rewards, np.concatenate([i["rewards"] for i in ref_infos]))
        for s in range(E * N):
            e, i = divmod(s, N)
            assert infos[s]["TimeLimit.truncated"] == ref_infos[e]["TimeLimit.truncated"]
            assert ("terminal_observation" in infos[s]) == ("terminal_observation" in ref_infos[e])
            if dones[s]:
                np.testing.assert_array_equal(
                    infos[s]["terminal_observation"], ref_infos[e]["terminal_observation"][i]
                )
                assert infos[s]["metrics"]["time"] > 0
        finished = ref_dones
        seen_truncated += sum(info["TimeLimit.truncated"] for info in ref_infos)
        seen_terminated += int(finished.sum()) - sum(info["TimeLimit.truncated"] for info in ref_infos)
    # the run exercised both kinds of episode end, in different worlds at different steps
    assert seen_terminated > 0 and seen_truncated > 0


def test_seeding_world_e_with_s_plus_e():
    kwargs = dict(num_robots=N, max_cycles=10)
    vec = SwarmVecEnv(E, seed=5, **kwargs)
    first = vec.reset()
    for e in range(E):
        par = formation_v1.parallel_env(**kwargs)
        obs, _ = par.reset(seed=5 + e)
        np.testing.assert_array_equal(first[e * N : (e + 1) * N], np.stack([obs[a] for a in par.agents]))
    # the constructor's seed is used once; seed(s) gives the same worlds again
    assert not np.array_equal(vec.reset(), first)
    vec.seed(5)
    np.testing.assert_array_equal(vec.reset(), first)
    np.testing.assert_array_equal(first, SwarmVectorEnv(E, seed=5, **kwargs).reset().reshape(E * N, -1))


def test_step_rejects_wrong_action_shape():
    vec = SwarmVecEnv(2, num_robots=N, seed=0)
    vec.reset()
    with pytest.raises(ValueError, match=r"\(6, 2\)"):
        vec.step(np.zeros((5, 2)))


def test_attributes_and_methods_per_slot():
    vec = SwarmVecEnv(2, num_robots=N, seed=0, residual=True, residual_scale=0.2)
    vec.reset()
    assert vec.num_envs == 2 * N
    assert vec.get_attr("render_mode") == [None] * (2 * N)
    assert vec.get_attr("world_index", [0, N - 1, N]) == [0, 0, 1]
    assert vec.get_attr("agent", [N + 1]) == ["robot_1"]
    assert vec.get_attr("num_robots", 0) == [N]  # from the underlying SwarmVectorEnv
    assert vec.get_attr("observation_space", 0)[0] is vec.observation_space
    assert vec.venv.config.residual is True and vec.venv.config.residual_scale == 0.2
    assert vec.has_attr("render_mode") and not vec.has_attr("no_such_attribute")
    assert vec.env_method("metrics", indices=[N])[0] == vec.venv.metrics(1)
    np.testing.assert_array_equal(vec.env_method("state", indices=[N])[0], vec.venv.state()[1])
    shared = vec.env_method("controller_actions", indices=[0, 1])
    assert shared[0] is shared[1] and shared[0].shape == (2, N, 2)
    assert vec.env_is_wrapped(Monitor) == [False] * (2 * N)
    vec.set_attr("render_mode", "rgb_array")
    assert vec.render_mode == "rgb_array"
    with pytest.raises(ValueError, match="all 6 slots"):
        vec.set_attr("render_mode", None, indices=[0])


def test_render_rgb_array_of_world_zero(robot_pixels):
    pytest.importorskip("pygame")
    vec = SwarmVecEnv(2, num_robots=N, seed=0, render_mode="rgb_array")
    vec.reset()
    vec.step(np.zeros((2 * N, 2)))
    frame = vec.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert robot_pixels(frame) > 0  # the robots are drawn, not a blank frame
    images = vec.get_images()
    assert len(images) == 2 and all(robot_pixels(f) > 0 for f in images)
    vec.close()
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert SwarmVecEnv(1, num_robots=N).render() is None


def test_wrappers_and_evaluate_policy():
    kwargs = dict(num_robots=N, max_cycles=15, residual=True)
    # VecMonitor's episode return of a slot is that robot's summed reward in its world.
    venv = SwarmVectorEnv(2, seed=3, **kwargs)
    venv.reset()
    returns = np.zeros((2, N))
    for _ in range(15):
        _, r, _, _, _ = venv.step(np.zeros((2, N, 2)))
        returns += r
    monitored = VecMonitor(SwarmVecEnv(2, seed=3, **kwargs))
    rewards, lengths = evaluate_policy(
        ZeroPolicy(monitored), monitored, n_eval_episodes=2 * N, return_episode_rewards=True, warn=False
    )
    assert lengths == [15] * (2 * N)
    np.testing.assert_allclose(sorted(rewards), sorted(returns.astype(np.float32).ravel()), rtol=1e-5)
    # VecNormalize over VecMonitor: normalised rewards and terminal observations pass through.
    norm = VecNormalize(VecMonitor(SwarmVecEnv(2, seed=3, **kwargs)), norm_obs=True, norm_reward=True)
    obs = norm.reset()
    assert obs.shape == (2 * N, norm.observation_space.shape[0])
    for _ in range(15):
        obs, r, dones, infos = norm.step(np.zeros((2 * N, 2), dtype=np.float32))
    assert dones.all() and all("episode" in i and "terminal_observation" in i for i in infos)
    assert np.all(np.isfinite(r)) and np.all(np.abs(obs) <= norm.clip_obs)


def test_zero_residual_reproduces_the_controller():
    kwargs = dict(num_robots=10, radius=50.0)
    residual = SwarmVecEnv(2, seed=7, residual=True, residual_scale=0.3, **kwargs)
    controller = SwarmVectorEnv(2, seed=7, **kwargs)
    residual.reset()
    controller.reset()
    for _ in range(150):
        residual.step(np.zeros((2 * 10, 2), dtype=np.float32))
        controller.step(controller.controller_actions())
        # u = u_c + 0 on one side, (limit(u_c) / m a_max) * m a_max on the other: equal to
        # rounding (one ulp), never further apart than that drift allows.
        np.testing.assert_allclose(
            residual.venv.world.positions, controller.world.positions, rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(
            residual.venv.world.velocities, controller.world.velocities, rtol=0, atol=1e-9
        )


def test_world_and_held_overrides_reach_the_world():
    """The flat names (a world field, a robot field, a variant) work on SwarmVecEnv as on
    parallel_env: each lands in the configuration that owns it."""
    vec = SwarmVecEnv(
        1, "obstacles", num_robots=3, dt=0.04, mass=2.0, obstacle_spacing=2.0, attraction="basic"
    )
    core = vec.venvs[0].core
    cfg = core.world.config
    got = (vec.num_envs, cfg.num_robots, cfg.dt, cfg.robot.mass, cfg.obstacle_spacing)
    assert got == (3, 3, 0.04, 2.0, 2.0)
    assert core.variants.attraction == "basic"
    with pytest.raises(ValueError, match="obstacle_spacing"):
        SwarmVecEnv(1, "obstacles", obstacle_spacing=-1.0)
