"""MAPPO / IPPO on TorchRL: a few hundred robot-steps each, checkpoints, resume, determinism, predict."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from agents.torchrl.algorithms import (  # noqa: E402
    TorchRLOptions,
    build_modules,
    latest_checkpoint,
    load_policy,
    train,
)
from agents.torchrl.env import SwarmTorchRLEnv  # noqa: E402

torch.set_num_threads(1)
N = 3
#: 2 worlds of 3 robots, 20-step episodes, rollouts of 25 steps (150 robot-steps each)
TINY = dict(num_worlds=2, overrides={"num_robots": N, "max_cycles": 20}, n_steps=25, n_epochs=1,
            minibatches=2, net_arch=(8, 8), timesteps=300, checkpoint_freq=150)  # fmt: skip


def _opts(**changes) -> TorchRLOptions:
    return TorchRLOptions(**{**TINY, **changes})


def _scalars(folder, tag: str) -> list[float]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(folder / "tb"))
    acc.Reload()
    return [e.value for e in acc.Scalars(tag)] if tag in acc.Tags()["scalars"] else []


@pytest.mark.parametrize("algo,critic_input", [("mappo", "state"), ("mappo", "observations"), ("ippo", "state")])
def test_train_writes_a_loadable_run_with_swarm_metrics(tmp_path, algo, critic_input):
    summary = train(_opts(algo=algo, critic_input=critic_input), tmp_path, log=None)
    assert summary["timesteps"] == 300 and summary["stopped"] == "timesteps"
    assert [p.name for p in sorted((tmp_path / "checkpoints").iterdir())] == [
        "torchrl_150_steps.pt", "torchrl_300_steps.pt"]  # fmt: skip
    torch.load(tmp_path / "checkpoints" / "torchrl_300_steps.pt", weights_only=True)  # no pickled objects
    assert json.loads((tmp_path / "torchrl_options.json").read_text())["algo"] == algo
    inside = _scalars(tmp_path, "swarm/inside_fraction")
    assert len(inside) == 2 and all(0.0 <= v <= 1.0 for v in inside)
    assert len(_scalars(tmp_path, "swarm/collisions")) == 2
    policy = load_policy(tmp_path)
    E, D = 5, policy.observation_size
    obs = np.random.default_rng(0).uniform(-1, 1, (N * E, D)).astype(np.float32)
    actions, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)
    assert actions.shape == (N * E, 2) and actions.dtype == np.float32 and state is None
    assert np.abs(actions).max() <= 1.0
    np.testing.assert_array_equal(policy.predict(obs)[0], actions)  # deterministic
    ckpt = load_policy(tmp_path, checkpoint=tmp_path / "checkpoints" / "torchrl_300_steps.pt")
    np.testing.assert_array_equal(ckpt.predict(obs)[0], actions)


def test_same_seed_same_weights_other_seed_differs(tmp_path):
    def weights(folder, seed):
        train(_opts(seed=seed, timesteps=150, checkpoint_freq=0), folder, log=None)
        return torch.load(folder / "model.pt", weights_only=True)["actor"]

    a, b, c = weights(tmp_path / "a", 0), weights(tmp_path / "b", 0), weights(tmp_path / "c", 1)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_resume_continues_the_count_and_checks_the_options(tmp_path):
    train(_opts(timesteps=150), tmp_path, log=None)
    with pytest.raises(FileExistsError, match="already holds a run"):
        train(_opts(timesteps=150), tmp_path, log=None)
    with pytest.raises(ValueError, match="algo='ippo'"):
        train(_opts(algo="ippo", timesteps=450, resume=True), tmp_path, log=None)
    with pytest.raises(ValueError, match="timesteps=150 is already reached"):
        train(_opts(timesteps=150, resume=True), tmp_path, log=None)
    messages = []
    summary = train(_opts(timesteps=450, resume=True), tmp_path, log=messages.append)
    assert summary["timesteps"] == 450 and "resuming" in messages[0]
    assert latest_checkpoint(tmp_path)[1] == 450
    with pytest.raises(FileNotFoundError, match="no run with a checkpoint"):
        train(_opts(resume=True), tmp_path / "empty", log=None)


def test_max_minutes_stops_after_a_rollout(tmp_path):
    summary = train(_opts(timesteps=10**9, max_minutes=1e-9, checkpoint_freq=0), tmp_path, log=None)
    assert summary["stopped"] == "max_minutes" and summary["timesteps"] == 150


def test_residual_policy_starts_as_the_controller():
    """residual: the action mean's layer is zero, so the untrained mean correction is exactly 0."""
    env = SwarmTorchRLEnv(2, "convergence", seed=0, num_robots=N)
    opts = _opts()
    actor, critic = build_modules(opts, env)
    td = env.reset()
    actor(td)
    assert torch.count_nonzero(td["agents", "loc"]) == 0
    assert torch.allclose(td["agents", "scale"], torch.full((2, N, 2), float(np.exp(-1.0))))
    critic(td)
    assert td["agents", "state_value"].shape == (2, N, 1)
    scratch, _ = build_modules(_opts(residual=False), env)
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
        _opts(**changes)


def test_predict_rejects_a_wrong_observation_width(tmp_path):
    train(_opts(timesteps=150, checkpoint_freq=0), tmp_path, log=None)
    policy = load_policy(tmp_path)
    with pytest.raises(ValueError, match=f"\\(\\.\\.\\., {policy.observation_size}\\)"):
        policy.predict(np.zeros((4, policy.observation_size + 1), dtype=np.float32))
    with pytest.raises(FileNotFoundError, match="model.pt"):
        load_policy(tmp_path / "nothing")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a TorchRL model"):
        load_policy(tmp_path / "other.pt")
    np.testing.assert_array_equal(  # a model file works as well as its folder
        load_policy(tmp_path / "model.pt").predict(np.zeros((2, policy.observation_size)))[0],
        policy.predict(np.zeros((2, policy.observation_size)))[0],
    )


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
        np.testing.assert_allclose(scaled[:, t], np.clip(reward[:, t] / np.sqrt(rms.var + 1e-8), -10, 10), rtol=1e-5)
        ret[done[:, t]] = 0


def test_resume_restores_the_reward_scaler(tmp_path):
    train(_opts(timesteps=150), tmp_path, log=None)
    first = torch.load(tmp_path / "checkpoints" / "torchrl_150_steps.pt", weights_only=True)["reward_scaler"]
    assert float(first["count"]) > 150 / N  # every robot-step's return went into the statistics
    train(_opts(timesteps=300, resume=True), tmp_path, log=None)
    second = torch.load(tmp_path / "checkpoints" / "torchrl_300_steps.pt", weights_only=True)["reward_scaler"]
    assert float(second["count"]) > float(first["count"]) + 140


def test_policies_run_through_the_projects_evaluation_harness(tmp_path):
    """A TorchRL policy is evaluated like any other (agents.evaluate, SB3's predict over (E * N, D));
    the untrained residual policy is exactly the paper's controller (the "zero" correction)."""
    from agents.evaluate import evaluate_metrics
    from agents.torchrl.algorithms import GaussianHead, TorchRLPolicy

    train(_opts(timesteps=150, checkpoint_freq=0), tmp_path, log=None)
    trained = load_policy(tmp_path)
    env = dict(trained.env_kwargs)
    rows = evaluate_metrics(trained, [5, 6], scenario=trained.scenario, **env)
    assert [r["seed"] for r in rows] == [5, 6] and all(0.0 <= r["inside_fraction"] <= 1.0 for r in rows)
    opts = _opts()
    untrained = TorchRLPolicy(GaussianHead(trained.observation_size, opts.net_arch, -1.0, zero_mean=True),
                              opts, trained.observation_size)  # fmt: skip
    assert evaluate_metrics(untrained, [5, 6], scenario="convergence", **env) == evaluate_metrics(
        "zero", [5, 6], scenario="convergence", **env
    )
