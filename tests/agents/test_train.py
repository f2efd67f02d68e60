"""Tiny-budget training runs: PPO and SAC train, save, load and evaluate; --resume continues."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

from agents.evaluate import evaluate_metrics, load_policy, policy_env_kwargs, policy_scenario
from agents.sb3 import SwarmVecEnv
from agents.sb3.train import TrainArgs, latest_checkpoint, main, parse_args, train

torch.set_num_threads(1)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_tiny_run_trains_saves_loads_and_evaluates(tmp_path, algo, tiny):
    extra = {"learning_starts": 30, "buffer_size": 1000} if algo == "sac" else {}
    run = train(tiny(tmp_path / algo, algo=algo, timesteps=300, **extra))
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "train_summary.json", "eval/metrics.jsonl"):
        assert (run / name).exists(), name
    assert latest_checkpoint(run)[1] == 300
    assert json.loads((run / "train_summary.json").read_text())["num_timesteps"] == 300
    # one training world finished per 20 steps of 2 worlds: its metrics were logged
    lines = (run / "train_metrics.jsonl").read_text().splitlines()
    assert lines and "inside_fraction_tail" in json.loads(lines[0])

    kwargs = policy_env_kwargs(run)
    N = tiny.num_robots
    assert kwargs == {"residual": True, "residual_scale": 0.3, "num_robots": N, "max_cycles": 20}
    assert policy_scenario(run / "model.zip") == "convergence"
    for path in (run, run / "model.zip", latest_checkpoint(run)[0], run / "best" / "best_model.zip"):
        policy = load_policy(path)
        d = policy.observation_space.shape[0]
        obs = np.zeros((2, N, d), dtype=np.float32)
        for batch in (obs, obs.reshape(2 * N, d), obs[0], obs[0, 0]):
            actions, state = policy.predict(batch)
            assert actions.shape == (*batch.shape[:-1], 2) and state is None
            assert np.all(np.abs(actions) <= 1)
    # the harness path: metrics on held-out seeds, and SB3's evaluate_policy
    policy = load_policy(run)
    results = evaluate_metrics(policy, [1000, 1001, 1005], **kwargs)
    assert [r["seed"] for r in results] == [1000, 1001, 1005]
    assert all(r["time"] == pytest.approx(1.0) for r in results)
    env = VecMonitor(SwarmVecEnv(1, seed=1000, **kwargs))
    mean, _ = evaluate_policy(policy, env, n_eval_episodes=N)
    assert np.isfinite(mean)
    # evaluation is deterministic
    again = evaluate_metrics(load_policy(run), [1000, 1001, 1005], **kwargs)
    assert again == results


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_resume_continues_the_step_count(tmp_path, algo, tiny):
    extra = {"algo": algo, "learning_starts": 30, "buffer_size": 1000} if algo == "sac" else {}
    run = train(tiny(tmp_path / "resume", timesteps=300, **extra))
    first = json.loads((run / "config.json").read_text())
    assert first["resumed_from"] is None
    train(tiny(tmp_path / "resume", timesteps=600, resume=True, **extra))
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["num_timesteps"] == 600 and summary["trained_timesteps"] == 300
    assert latest_checkpoint(run)[1] == 600
    assert load_policy(run).model.num_timesteps == 600
    assert json.loads((run / "config.json").read_text())["resumed_from"].endswith("rl_model_300_steps.zip")
    assert sorted(p.name for p in (run / "tb").iterdir()) == [f"{algo}_1"]  # one TensorBoard run, continued
    evals = [
        json.loads(line)["timesteps"] for line in (run / "eval" / "metrics.jsonl").read_text().splitlines()
    ]
    assert evals[0] > 0 and evals == sorted(evals) and evals[-1] > 300  # no step-0 evaluation by default
    if algo == "sac":  # the replay buffer came back with the checkpoint: 300 + 300 transitions
        buffers = sorted((run / "checkpoints").glob("rl_model_replay_buffer_*_steps.npz"))
        # the two newest are kept, so that a resume can fall back one checkpoint
        assert [b.name for b in buffers] == [
            "rl_model_replay_buffer_450_steps.npz",
            "rl_model_replay_buffer_600_steps.npz",
        ]
        with np.load(buffers[1], allow_pickle=False) as npz:  # an npz: nothing of a run is a pickle
            n_envs = npz["observations"].shape[1]
            size = (npz["observations"].shape[0] if bool(npz["full"]) else int(npz["pos"])) * n_envs
        assert size == 600
    with pytest.raises(ValueError, match="residual"):
        train(tiny(tmp_path / "resume", timesteps=900, resume=True, residual=False, **extra))


def test_cli(tmp_path, tiny):
    args = parse_args(["--algo", "sac", "--no-residual", "--set", "radius=50", "--set", "shape=triangle",
                       "--set", 'reward_weights={"inside": 1.0}', "--net-arch", "32,16", "--max-minutes", "2"])  # fmt: skip
    assert (
        args.algo == "sac"
        and args.residual is False
        and args.net_arch == (32, 16)
        and args.max_minutes == 2.0
    )
    assert args.overrides == {"radius": 50, "shape": "triangle", "reward_weights": {"inside": 1.0}}
    with pytest.raises(SystemExit):
        parse_args(["--set", "radius"])
    out = tmp_path / "cli"
    argv = ["--out", str(out), "--timesteps", "150", "--num-worlds", "2",
            "--set", f"num_robots={tiny.num_robots}", "--set", "max_cycles=20", "--n-steps", "25",
            "--batch-size", "50", "--net-arch", "8", "--eval-freq", "0", "--checkpoint-freq", "0"]  # fmt: skip
    assert main(argv) == 0  # with the progress bar (tqdm + rich)
    assert (out / "model.zip").exists() and latest_checkpoint(out)[1] == 150


def test_invalid_args_raise(tmp_path):
    with pytest.raises(ValueError, match="algo"):
        TrainArgs(algo="dqn")
    with pytest.raises(ValueError, match="timesteps"):
        TrainArgs(timesteps=0)
    with pytest.raises(ValueError, match="unknown"):
        train(TrainArgs(overrides={"radiuss": 5}, out=str(tmp_path / "bad"), progress_bar=False))
    assert not (tmp_path / "bad").exists()  # validated before anything is written


def test_baselines_harness_evaluates_a_trained_run(tmp_path, tiny):
    """The batched harness (agents.runs.resolve -> baselines.evaluate) gives the numbers of a plain
    PettingZoo episode driven by the loaded policy, seed by seed."""
    from agents.evaluate import evaluate_run
    from swarm_env import formation_v1

    run = train(tiny(tmp_path / "harness", timesteps=150, eval_freq=0, checkpoint_freq=0))
    result = evaluate_run(run, seeds=[1000, 1001])
    policy = load_policy(run)
    for row in result.per_seed:
        env = formation_v1.parallel_env(policy_scenario(run), **policy_env_kwargs(run))
        obs, _ = env.reset(seed=row["seed"])
        while env.agents:
            obs, _, _, _, infos = env.step(policy(obs))
        metrics = next(iter(infos.values()))["metrics"]
        for name in ("inside_fraction_tail", "collisions", "mean_path_length", "time"):
            assert row[name] == pytest.approx(metrics[name], rel=1e-6, abs=1e-9)


@pytest.mark.expensive
def test_ppo_from_scratch_learns_to_enter_the_shape(tmp_path):
    """A learnable check (~35 s): 5 robots start 100 m below the shape; an untrained policy
    (mean action ~0) never gets one inside; 250k robot-steps of PPO bring about half of them in."""
    overrides = {
        "num_robots": 5,
        "radius": 50.0,
        "max_cycles": 1200,
        "reward_weights": {"inside": 1.0, "team": 0.0},
    }
    args = TrainArgs(
        residual=False, timesteps=250_000, num_worlds=8, overrides=overrides, n_steps=128, batch_size=1280,
        eval_freq=0, checkpoint_freq=0, progress_bar=False, out=str(tmp_path / "learn"),
    )  # fmt: skip
    run = train(args)
    results = evaluate_metrics(load_policy(run), range(1000, 1008), **policy_env_kwargs(run))
    assert np.mean([r["inside_fraction_tail"] for r in results]) > 0.3
