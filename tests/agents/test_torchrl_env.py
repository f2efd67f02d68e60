"""SwarmTorchRLEnv: TorchRL's specs, the batched core underneath, partial resets, seeds, options."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

import swarm_env  # noqa: E402
from agents.torchrl.env import SwarmTorchRLEnv  # noqa: E402
from swarm_env.vector import SwarmVectorEnv  # noqa: E402

torch.set_num_threads(1)


@pytest.mark.parametrize("scenario", swarm_env.scenario_names())
def test_check_env_specs_passes_on_every_scenario(scenario):
    env = SwarmTorchRLEnv(2, scenario, seed=0, num_robots=4)
    check_env_specs(env, seed=0)
    td = env.reset()
    E, N, D = 2, 4, env.observation_size
    assert td["agents", "observation"].shape == (E, N, D)
    assert td["state"].shape == (E, 4 * N + 8)
    assert env.full_action_spec["agents", "action"].shape == (E, N, 2)
    assert env.full_reward_spec["agents", "reward"].shape == (E, N, 1)


def test_default_size_passes_check_env_specs():
    check_env_specs(SwarmTorchRLEnv(3, "convergence", seed=1))


def _random_actions(rng, E, N):
    return rng.uniform(-1, 1, (E, N, 2)).astype(np.float32)


def test_steps_match_swarm_vector_env_through_resets():
    """Same seed, same actions: TorchRL's step_and_maybe_reset reproduces SwarmVectorEnv's
    auto-reset bit for bit (world i seeded s + i, finished worlds continue their generators)."""
    E, N = 3, 5
    env = SwarmTorchRLEnv(E, "convergence", seed=7, num_robots=N, max_cycles=4)
    venv = SwarmVectorEnv(E, "convergence", seed=7, num_robots=N, max_cycles=4)
    td = env.reset()
    np.testing.assert_array_equal(td["agents", "observation"].numpy(), venv.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(10):
        a = _random_actions(rng, E, N)
        td.set(("agents", "action"), torch.from_numpy(a))
        td, nxt = env.step_and_maybe_reset(td)
        obs, rewards, terminated, truncated, _ = venv.step(a)
        np.testing.assert_array_equal(
            td["next", "agents", "reward"].numpy()[..., 0], rewards.astype(np.float32)
        )
        np.testing.assert_array_equal(td["next", "truncated"].numpy()[:, 0], truncated)
        np.testing.assert_array_equal(nxt["agents", "observation"].numpy(), obs)
        np.testing.assert_array_equal(nxt["state"].numpy(), venv.state())
        ended += int(td["next", "done"].sum())
        td = nxt
    assert ended == 2 * E  # episodes of 4 steps: two ends per world in 10 steps
    metrics = env.pop_episode_metrics()
    assert len(metrics) == 2 * E and {"inside_fraction", "collisions"} <= set(metrics[0])
    assert env.pop_episode_metrics() == []


def test_partial_reset_resets_only_the_masked_worlds():
    E, N = 3, 4
    env = SwarmTorchRLEnv(E, "convergence", seed=0, num_robots=N)
    td = env.reset()
    td.set(("agents", "action"), torch.zeros(E, N, 2))
    before = env.step(td)["next"]
    positions = env.core.world.positions.copy()
    mask = torch.tensor([[True], [False], [False]])
    after = env.reset(before.clone().set("_reset", mask))
    assert not np.array_equal(env.core.world.positions[0], positions[0])
    np.testing.assert_array_equal(env.core.world.positions[1:], positions[1:])
    np.testing.assert_array_equal(after["agents", "observation"][1:], before["agents", "observation"][1:])
    assert int(env.core.steps[0]) == 0 and env.core.steps[1:].tolist() == [1, 1]
    group_mask = torch.zeros(E, N, 1, dtype=torch.bool)
    group_mask[2, 1] = True  # one robot's flag resets its world
    env.reset(after.clone().set(("agents", "_reset"), group_mask))
    assert env.core.steps.tolist() == [0, 1, 0]


def test_same_seed_same_rollout_and_set_seed():
    def rollout(env):
        torch.manual_seed(0)
        return env.rollout(6, break_when_any_done=False)

    a = rollout(SwarmTorchRLEnv(2, "bench_chatter", seed=3, num_robots=4, max_cycles=3))
    b = SwarmTorchRLEnv(2, "bench_chatter", num_robots=4, max_cycles=3)
    b.set_seed(3)
    b = rollout(b)
    assert torch.equal(a["next", "agents", "observation"], b["next", "agents", "observation"])
    assert torch.equal(a["next", "agents", "reward"], b["next", "agents", "reward"])
    c = rollout(SwarmTorchRLEnv(2, "bench_chatter", seed=4, num_robots=4, max_cycles=3))
    assert not torch.equal(a["agents", "observation"], c["agents", "observation"])


def test_residual_and_overrides_take_effect():
    """residual=True: a zero action is the paper's controller (the scratch env does not move)."""
    res = SwarmTorchRLEnv(1, "convergence", seed=0, num_robots=4, residual=True, radius=30.0)
    scratch = SwarmTorchRLEnv(1, "convergence", seed=0, num_robots=4, residual=False, radius=30.0)
    assert res.config.scenario.radius == 30.0
    zero = torch.zeros(1, 4, 2)
    moved = []
    for env in (res, scratch):
        td = env.reset()
        start = env.core.world.positions.copy()
        env.step(td.set(("agents", "action"), zero))
        moved.append(np.abs(env.core.world.positions - start).max())
    assert moved[0] > 0 and moved[1] == 0


def test_bad_input_raises_one_line_errors():
    with pytest.raises(ValueError, match="not_an_option"):
        SwarmTorchRLEnv(2, "convergence", not_an_option=1)
    with pytest.raises(ValueError, match="num_worlds"):
        SwarmTorchRLEnv(0, "convergence")
    env = SwarmTorchRLEnv(2, "convergence", num_robots=3)
    td = env.reset()
    td.set(("agents", "action"), torch.full((2, 3, 2), float("nan")))
    with pytest.raises(ValueError, match="not finite"):
        env.step(td)


def test_missing_torchrl_names_the_extra(monkeypatch):
    from swarm_env.extras import MissingExtraError

    monkeypatch.setitem(sys.modules, "torchrl", None)
    monkeypatch.setitem(sys.modules, "torchrl.envs", None)
    monkeypatch.delitem(sys.modules, "agents.torchrl.env")
    with pytest.raises(MissingExtraError, match=r"'torchrl' extra"):
        importlib.import_module("agents.torchrl.env")
    monkeypatch.undo()
    importlib.import_module("agents.torchrl.env")
