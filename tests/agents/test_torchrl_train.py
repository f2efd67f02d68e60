"""MAPPO / IPPO through the run layer (``swarm-env train --backend torchrl``): a few hundred
robot-steps each; checkpoints, resume, Ctrl-C, determinism, and runs that evaluate, render and
resolve like any other."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from agents.cli import main  # noqa: E402
from agents.runs.checkpoints import find_checkpoints  # noqa: E402
from agents.runs.config import read_config  # noqa: E402
from agents.runs.resolve import resolve  # noqa: E402
from agents.torchrl.algorithms import build_modules, load_policy  # noqa: E402
from agents.torchrl.args import TorchRLOptions, TorchRLTrainArgs  # noqa: E402
from agents.torchrl.backend import TORCHRL_CHECKPOINTS  # noqa: E402
from agents.torchrl.env import SwarmTorchRLEnv  # noqa: E402
from agents.torchrl.train import train  # noqa: E402

torch.set_num_threads(1)
N = 3
#: 2 worlds of 3 robots, 20-step episodes, rollouts of 25 steps (150 robot-steps each)
TINY = dict(num_worlds=2, overrides={"num_robots": N, "max_cycles": 20}, n_steps=25, n_epochs=1,
            minibatches=2, net_arch=(8, 8), timesteps=300, checkpoint_freq=150, verbose=0)  # fmt: skip
ARGV = ["train", "--backend", "torchrl", "--set", f"num_robots={N}", "max_cycles=20", "--num-worlds", "2",
        "--n-steps", "25", "--n-epochs", "1", "--minibatches", "2", "--net-arch", "8,8",
        "--checkpoint-freq", "150", "--verbose", "0"]  # fmt: skip


def _opts(out, **changes) -> TorchRLTrainArgs:
    return TorchRLTrainArgs(**{**TINY, "out": str(out), **changes})


def _scalars(run, algo: str, tag: str) -> list[float]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run / "tb" / algo))
    acc.Reload()
    return [e.value for e in acc.Scalars(tag)] if tag in acc.Tags()["scalars"] else []


def _steps(run) -> list[int]:
    return sorted(t for t, _ in find_checkpoints(run, TORCHRL_CHECKPOINTS))


@pytest.mark.parametrize(
    "algo,critic_input", [("mappo", "state"), ("mappo", "observations"), ("ippo", "state")]
)
def test_cli_trains_a_run_that_resolves_with_swarm_metrics(tmp_path, capsys, algo, critic_input):
    run = tmp_path / algo
    argv = [*ARGV, "--algo", algo, "--critic-input", critic_input, "--timesteps", "300", "--out", str(run)]
    assert main(argv) == 0, capsys.readouterr().err
    assert _steps(run) == [150, 300]
    state = torch.load(TORCHRL_CHECKPOINTS.path(run, 300), weights_only=True)  # tensors and numbers only
    assert state["timesteps"] == 300 and {"actor", "critic", "optimizer", "reward_scaler"} <= set(state)
    config = read_config(run)
    assert (config.backend, config.schema_version, config.timesteps) == ("torchrl", 2, 300)
    assert config.options["algo"] == algo and config.options["critic_input"] == critic_input
    assert not (run / "torchrl_options.json").exists()
    inside = _scalars(run, algo, "swarm/inside_fraction")
    assert len(inside) == 2 and all(0.0 <= v <= 1.0 for v in inside)
    assert len(_scalars(run, algo, "swarm/collisions")) == 2
    lines = [json.loads(x) for x in (run / "train_metrics.jsonl").read_text().splitlines()]
    assert lines and all({"timesteps", "inside_fraction"} <= set(x) for x in lines)
    resolved = resolve(run)
    assert resolved.backend == "torchrl" and resolved.model_path == run / "model.pt"
    assert resolved.scenario == "convergence" and resolved.env_kwargs["num_robots"] == N
    E, D = 5, resolved.observation_size
    obs = np.random.default_rng(0).uniform(-1, 1, (N * E, D)).astype(np.float32)
    actions, state = resolved.policy.predict(obs, state=None, episode_start=None, deterministic=True)
    assert actions.shape == (N * E, 2) and actions.dtype == np.float32 and state is None
    assert np.abs(actions).max() <= 1.0
    np.testing.assert_array_equal(resolved.policy.predict(obs)[0], actions)  # deterministic
    ckpt = resolve(TORCHRL_CHECKPOINTS.path(run, 300)).policy  # the final checkpoint holds the same policy
    np.testing.assert_array_equal(ckpt.predict(obs)[0], actions)
    older = resolve(TORCHRL_CHECKPOINTS.path(run, 150)).policy
    assert not np.array_equal(older.predict(obs)[0], actions)


def test_help_lists_the_torchrl_options(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--backend", "torchrl", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for flag in (
        "--algo",
        "--critic-input",
        "--minibatches",
        "--clip-epsilon",
        "--world-seed",
        "--max-minutes",
    ):
        assert flag in out
    assert "{mappo,ippo}" in out


def test_a_run_evaluates_and_renders_from_the_cli(tmp_path, capsys, robot_pixels):
    import imageio.v2 as imageio

    run = tmp_path / "run"
    assert main([*ARGV, "--timesteps", "150", "--out", str(run)]) == 0, capsys.readouterr().err
    out = tmp_path / "eval"
    assert (
        main(["evaluate", "--policy", str(run), "--seeds", "2", "--out", str(out), "--no-progress"]) == 0
    ), capsys.readouterr().err
    assert str(run) in capsys.readouterr().out
    gif = tmp_path / "run.gif"
    assert main(["render", "--policy", str(run), "--max-cycles", "10", "--every", "5", "--out", str(gif),
                 "--no-progress"]) == 0  # fmt: skip
    frames = imageio.mimread(gif)
    assert len(frames) == 3 and all(robot_pixels(f) > 0 for f in frames)


def test_same_seed_same_weights_other_seed_differs(tmp_path):
    def weights(name, seed):
        run = train(_opts(tmp_path / name, seed=seed, timesteps=150, checkpoint_freq=0))
        return torch.load(run / "model.pt", weights_only=True)["policy"]

    a, b, c = weights("a", 0), weights("b", 0), weights("c", 1)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_resume_continues_the_count_and_checks_the_options(tmp_path, capsys):
    run = tmp_path / "run"
    assert main([*ARGV, "--timesteps", "150", "--out", str(run)]) == 0
    capsys.readouterr()
    assert main([*ARGV, "--timesteps", "150", "--out", str(run)]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert main([*ARGV, "--algo", "ippo", "--timesteps", "450", "--out", str(run), "--resume"]) == 2
    assert "--algo 'ippo' (the run: 'mappo')" in capsys.readouterr().err
    assert main([*ARGV, "--timesteps", "450", "--out", str(run), "--resume", "--verbose", "1"]) == 0
    assert "resuming" in capsys.readouterr().out
    assert _steps(run) == [150, 300, 450]
    config = read_config(run)
    assert config.resumes == [{"from": str(TORCHRL_CHECKPOINTS.path(run, 150)), "steps": 150}]
    assert [len(_scalars(run, "mappo", "rollout/reward_mean"))] == [3]  # one curve, no step twice
    scaler = torch.load(TORCHRL_CHECKPOINTS.path(run, 450), weights_only=True)["reward_scaler"]
    first = torch.load(TORCHRL_CHECKPOINTS.path(run, 150), weights_only=True)["reward_scaler"]
    assert float(scaler["count"]) > float(first["count"]) + 280  # the statistics went on
    assert (
        main([*ARGV, "--timesteps", "450", "--out", str(run), "--resume"]) == 0
    )  # reached: nothing to train
    assert json.loads((run / "train_summary.json").read_text())["stopped"] == "already_reached"


def test_resume_skips_a_torn_checkpoint(tmp_path, capsys):
    run = train(_opts(tmp_path / "run"))
    TORCHRL_CHECKPOINTS.path(run, 300).write_bytes(b"torn")
    train(_opts(run, timesteps=450, resume=True))
    assert "torchrl_300_steps.pt: is not a torch weights file" in capsys.readouterr().err
    assert read_config(run).resumes[-1]["steps"] == 150 and _steps(run) == [150, 300, 450]


def test_max_minutes_stops_after_a_rollout(tmp_path):
    run = train(_opts(tmp_path, timesteps=10**9, max_minutes=1e-9, checkpoint_freq=0))
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["stopped"] == "max_minutes" and summary["num_timesteps"] == 150


def test_ctrl_c_saves_the_last_whole_rollout_and_resumes(tmp_path, monkeypatch, capsys):
    from agents.torchrl import train as train_module

    calls = {"n": 0}
    real = train_module._Learner.update

    def interrupted(self, data):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, data)

    monkeypatch.setattr(train_module._Learner, "update", interrupted)
    run = tmp_path / "run"
    assert main([*ARGV, "--timesteps", "600", "--checkpoint-freq", "0", "--out", str(run)]) == 130
    assert "interrupted at 150 timesteps" in capsys.readouterr().err and _steps(run) == [150]
    monkeypatch.setattr(train_module._Learner, "update", real)
    assert main([*ARGV, "--timesteps", "300", "--checkpoint-freq", "0", "--out", str(run), "--resume"]) == 0
    assert _steps(run) == [150, 300]


def test_residual_policy_starts_as_the_controller():
    """residual: the action mean's layer is zero, so the untrained mean correction is exactly 0."""
    env = SwarmTorchRLEnv(2, "convergence", seed=0, num_robots=N)
    opts = _opts("unused")
    actor, critic = build_modules(opts, env)
    td = env.reset()
    actor(td)
    assert torch.count_nonzero(td["agents", "loc"]) == 0
    assert torch.allclose(td["agents", "scale"], torch.full((2, N, 2), float(np.exp(-1.0))))
    critic(td)
    assert td["agents", "state_value"].shape == (2, N, 1)
    scratch, _ = build_modules(_opts("unused", residual=False), env)
    scratch(td)
    assert torch.count_nonzero(td["agents", "loc"]) > 0


@pytest.mark.parametrize(
    "changes,match",
    [({"algo": "ppo"}, "algo"), ({"algo": "ippo", "critic_input": "observations"}, "mappo only"),
     ({"n_steps": 0}, "n_steps"), ({"gamma": 1.5}, "gamma"), ({"max_minutes": 0}, "max_minutes"),
     ({"net_arch": ()}, "net_arch")],
)  # fmt: skip
def test_bad_options_raise(changes, match):
    with pytest.raises(ValueError, match=match):
        _opts("unused", **changes)


def test_reward_scaler_matches_vecnormalize():
    """The same scaled rewards as SB3's VecNormalize (norm_reward, clip 10) on one reward stream."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from agents.torchrl.algorithms import RewardScaler

    rng = np.random.default_rng(0)
    E, T, n = 2, 30, 3
    reward = rng.normal(0.5, 2.0, (E, T, n, 1)).astype(np.float32)
    done = np.zeros((E, T, n, 1), dtype=bool)
    done[:, 12] = True
    scaled = RewardScaler(0.99, (E, n, 1))(torch.from_numpy(reward), torch.from_numpy(done)).numpy()
    rms, ret = RunningMeanStd(shape=()), np.zeros((E, n, 1))
    for t in range(T):  # VecNormalize.normalize_reward after _update_reward, step by step
        ret = ret * 0.99 + reward[:, t]
        rms.update(ret.reshape(-1))
        np.testing.assert_allclose(
            scaled[:, t], np.clip(reward[:, t] / np.sqrt(rms.var + 1e-8), -10, 10), rtol=1e-5
        )
        ret[done[:, t]] = 0


def test_predict_rejects_a_wrong_observation_width(tmp_path):
    run = train(_opts(tmp_path / "run", timesteps=150, checkpoint_freq=0))
    policy = load_policy(run)
    with pytest.raises(ValueError, match=f"\\(\\.\\.\\., {policy.observation_size}\\)"):
        policy.predict(np.zeros((4, policy.observation_size + 1), dtype=np.float32))
    with pytest.raises(FileNotFoundError, match="model.pt"):
        load_policy(tmp_path / "nothing")
    torch.save({"weights": torch.zeros(2)}, run / "other.pt")
    with pytest.raises(ValueError, match="not a TorchRL model"):
        load_policy(run / "other.pt")
    np.testing.assert_array_equal(  # a model file works as well as its folder
        load_policy(run / "model.pt").predict(np.zeros((2, policy.observation_size)))[0],
        policy.predict(np.zeros((2, policy.observation_size)))[0],
    )


def test_policies_run_through_the_projects_evaluation_harness(tmp_path):
    """A TorchRL policy is evaluated like any other (agents.evaluate, SB3's predict over (E * N, D));
    the untrained residual policy is exactly the paper's controller (the "zero" correction)."""
    from agents.evaluate import evaluate_metrics
    from agents.torchrl.algorithms import GaussianHead, TorchRLPolicy

    trained = load_policy(train(_opts(tmp_path / "run", timesteps=150, checkpoint_freq=0)))
    env = dict(trained.env_kwargs)
    rows = evaluate_metrics(trained, [5, 6], scenario=trained.scenario, **env)
    assert [r["seed"] for r in rows] == [5, 6] and all(0.0 <= r["inside_fraction"] <= 1.0 for r in rows)
    D = trained.observation_size
    untrained = TorchRLPolicy(GaussianHead(D, (8, 8), -1.0, zero_mean=True), D)
    assert evaluate_metrics(untrained, [5, 6], scenario="convergence", **env) == evaluate_metrics(
        "zero", [5, 6], scenario="convergence", **env
    )


def test_torchrl_options_is_the_run_args_dataclass():
    assert TorchRLOptions is TorchRLTrainArgs
