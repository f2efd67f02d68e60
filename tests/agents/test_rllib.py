"""The Ray RLlib backend: RLlib's env check, the two adapters, PPO training through the CLI with
one env runner, checkpoint -> restore -> continue, and the restored policy evaluated through
``swarm-env evaluate``. One local Ray instance (2 CPUs, no dashboard) for the module."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ray.rllib")
torch = pytest.importorskip("torch")
torch.set_num_threads(1)

import ray  # noqa: E402
from rllib_tiny import TRAIN, start_local_ray  # noqa: E402

from agents.cli import main as cli_main  # noqa: E402
from agents.rllib.env import SwarmMultiAgentEnv, check_env, make_env  # noqa: E402
from agents.runs.resolve import resolve, resolve_env  # noqa: E402

# every test that starts a local Ray cluster runs in one xdist worker (`-n 2 --dist loadgroup`):
# two clusters started side by side on 2 cores starve each other
pytestmark = pytest.mark.xdist_group("ray")

SMALL = {"num_robots": 5, "max_cycles": 40}


@pytest.fixture(scope="module")
def local_ray():
    start_local_ray()
    yield
    ray.shutdown()


@pytest.mark.parametrize("adapter", ["pettingzoo", "core"])
def test_rllib_env_check_passes(adapter):
    env = make_env({"scenario": "convergence", "env_kwargs": {**SMALL, "residual": True}, "adapter": adapter})
    check_env(env)  # RLlib's own MultiAgentEnv check
    assert env.possible_agents == [f"robot_{i}" for i in range(5)]


def test_adapters_give_the_same_episode_and_report_metrics_at_the_end():
    kwargs = {"scenario": "obstacles", "env_kwargs": {"num_robots": 4, "max_cycles": 15}}
    a, b = make_env({**kwargs, "adapter": "pettingzoo"}), make_env({**kwargs, "adapter": "core"})
    assert isinstance(b, SwarmMultiAgentEnv)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(15):
        for agent in oa:
            np.testing.assert_array_equal(oa[agent], ob[agent])
        actions = {f"robot_{i}": rng.uniform(-1, 1, 2).astype(np.float32) for i in range(4)}
        oa, ra, ta, tra, ia = a.step(actions)
        ob, rb, tb, trb, ib = b.step(actions)
        assert ra == rb and ta == tb and tra == trb
    assert tra["__all__"] and trb["__all__"]  # the horizon ends the episode for every robot
    assert ia["robot_0"]["metrics"] == ib["robot_0"]["metrics"]
    assert 0.0 <= ib["robot_2"]["metrics"]["inside_fraction"] <= 1.0


def test_make_env_rejects_bad_config():
    with pytest.raises(ValueError, match="unknown env config key.*'scenaro'"):
        make_env({"scenaro": "convergence"})
    with pytest.raises(ValueError, match="adapter must be one of"):
        make_env({"adapter": "vector"})
    with pytest.raises(ValueError, match="num_robot"):
        make_env({"env_kwargs": {"num_robot": 5}})


def test_initial_module_is_the_controller_with_sb3_noise():
    """A fresh residual policy acts (almost) zero correction with log std -1, as our SB3 one."""
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from agents.rllib.module import SwarmPPOTorchRLModule, module_config

    env = make_env({"env_kwargs": SMALL})
    spec = RLModuleSpec(
        module_class=SwarmPPOTorchRLModule,
        observation_space=env.observation_space["robot_0"],
        action_space=env.action_space["robot_0"],
        model_config=module_config((16, 16), -1.0),
    )
    module = spec.build()
    obs, _ = env.reset(seed=0)
    out = module.forward_inference({"obs": torch.from_numpy(np.stack(list(obs.values())))})
    mean, log_std = out["action_dist_inputs"].chunk(2, dim=-1)
    assert torch.all(log_std == -1.0)
    assert mean.abs().max() < 0.05


def test_train_checkpoint_resume_and_evaluate(local_ray, tmp_path, capsys):
    run = tmp_path / "rllib-small"
    assert cli_main([*TRAIN, "--timesteps", "800", "--out", str(run)]) == 0
    lines = [json.loads(line) for line in (run / "train_metrics.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in lines] == [400, 800]  # two iterations, robot-steps counted
    for r in lines:  # the env's episode metrics in RLlib's results
        assert 0.0 <= r["swarm"]["inside_fraction"] <= 1.0
        assert r["swarm"]["collisions"] >= 0.0
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["rllib_400_steps", "rllib_800_steps"]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tb = EventAccumulator(str(run / "tb" / "rllib_ppo")).Reload()
    tags = tb.Tags()["scalars"]
    assert "env_runners/swarm/inside_fraction" in tags and "env_runners/swarm/collisions" in tags
    assert [e.step for e in tb.Scalars("env_runners/episode_return_mean")] == [400, 800]
    config = json.loads((run / "config.json").read_text())
    assert config["backend"] == "rllib" and config["env_kwargs"]["num_robots"] == 5

    # a second run into the same folder refuses; --resume continues from the checkpoint
    assert cli_main([*TRAIN, "--timesteps", "800", "--out", str(run)]) == 2
    assert "already holds a run" in capsys.readouterr().err
    before = resolve(run / "checkpoints" / "rllib_800_steps").policy
    assert cli_main([*TRAIN, "--timesteps", "1200", "--out", str(run), "--resume"]) == 0
    lines = [json.loads(line) for line in (run / "train_metrics.jsonl").read_text().splitlines()]
    assert [(r["timesteps"], r["iteration"]) for r in lines] == [(400, 1), (800, 2), (1200, 3)]
    assert json.loads((run / "config.json").read_text())["resumes"][0]["steps"] == 800
    # resuming with other env options is refused before anything changes
    assert (
        cli_main([*TRAIN, "--timesteps", "1600", "--out", str(run), "--resume", "--residual-scale", "0.5"])
        == 2
    )
    assert "--residual-scale 0.5 (the run: 0.3)" in capsys.readouterr().err

    # the restored-and-continued policy: newest checkpoint, deterministic, SB3's predict
    resolved = resolve(run)
    assert resolved.backend == "rllib" and resolved.model_path.name == "rllib_1200_steps"
    scenario, kwargs = resolve_env(resolved)
    assert scenario == "convergence" and kwargs["num_robots"] == 5 and kwargs["residual"] is True
    obs = np.random.default_rng(1).uniform(-1, 1, (2, 5, resolved.observation_size)).astype(np.float32)
    a1, _ = resolved.policy.predict(obs)
    a2, _ = resolved.policy.predict(obs)
    assert a1.shape == (2, 5, 2) and a1.dtype == np.float32
    np.testing.assert_array_equal(a1, a2)
    assert not np.array_equal(a1, before.predict(obs)[0])  # training went on after the restore

    out = tmp_path / "eval"
    capsys.readouterr()
    assert (
        cli_main(["evaluate", "--policy", str(run), "--seeds", "2", "--no-progress", "--out", str(out)]) == 0
    )
    printed = capsys.readouterr()
    assert "inside_fraction" in printed.out and "rllib_1200_steps" in printed.err
    (result,) = out.glob("*.json")
    assert json.loads(result.read_text())  # the harness's table, as for SB3 and scripted policies
    pytest.importorskip("imageio")
    gif = tmp_path / "run.gif"
    assert (
        cli_main(["render", "--policy", str(run), "--out", str(gif), "--every", "20", "--no-progress"]) == 0
    )
    assert gif.stat().st_size > 0


def test_train_backend_errors(tmp_path, capsys):
    assert cli_main(["train", "--backend", "jax"]) == 2
    assert "unknown backend 'jax'" in capsys.readouterr().err
    assert (
        cli_main(["train", "--backend", "rllib", "--set", "num_robot=5", "--out", str(tmp_path / "r")]) == 2
    )
    assert "num_robot" in capsys.readouterr().err
    assert (
        cli_main(["train", "--backend", "rllib", "--minibatch-size", "500", "--train-batch-size", "400"]) == 2
    )
    assert "minibatch_size (500) must be <= train_batch_size (400)" in capsys.readouterr().err
    assert cli_main(["train", "--backend", "rllib", "--max-grad-norm", "-0.5"]) == 2
    assert "max_grad_norm must be >= 0, got -0.5" in capsys.readouterr().err


def test_ppo_options_reach_rllib_config():
    from agents.rllib.train import RLlibTrainArgs, build_algorithm_config

    default = build_algorithm_config(RLlibTrainArgs())
    assert default.grad_clip is None and default.vf_loss_coeff == 1.0 and default.use_kl_loss is False
    assert default.count_steps_by == "agent_steps" and default.train_batch_size_per_learner == 30_720
    sb3_like = build_algorithm_config(RLlibTrainArgs(max_grad_norm=0.5, vf_coef=0.5, num_env_runners=3))
    assert sb3_like.grad_clip == 0.5 and sb3_like.vf_loss_coeff == 0.5 and sb3_like.num_env_runners == 3


def test_resolve_rllib_run_without_checkpoint(tmp_path):
    run = tmp_path / "empty"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"backend": "rllib", "args": {"scenario": "convergence"}}))
    with pytest.raises(FileNotFoundError, match="no complete RLlib checkpoint"):
        resolve(run)


def test_iteration_without_a_finished_episode_logs_none_not_nan():
    """Episodes longer than a batch: RLlib reports NaN episode stats; the log has None / {}."""
    from agents.rllib.train import _iteration_record, _progress_line

    nan = float("nan")
    result = {
        "training_iteration": 3,
        "env_runners": {"num_episodes": nan, "episode_return_mean": nan, "swarm": {"inside_fraction": nan}},
    }
    record = _iteration_record(result, timesteps=1200, seconds=2.0, agent_steps=400)
    assert record["episodes"] == 0 and record["episode_return_mean"] is None and record["swarm"] == {}
    assert json.loads(json.dumps(record, allow_nan=False)) == record
    assert "no episode ended" in _progress_line(record)
