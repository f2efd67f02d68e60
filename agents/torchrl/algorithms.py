"""MAPPO and IPPO's pieces on ``SwarmTorchRLEnv``, from TorchRL's own parts: the networks, the loss,
the update, the reward scaling, and the trained policy (``TorchRLPolicy``, ``load_policy``).

Training a run is ``agents.torchrl.train.train`` (``swarm-env train --backend torchrl``), the
run layer's backend ``agents.torchrl.backend.BACKEND``; its options are
``agents.torchrl.args.TorchRLTrainArgs`` (alias ``TorchRLOptions``).

| algo    | actor (shared by every robot)         | critic                                                   |
|---------|---------------------------------------|----------------------------------------------------------|
| mappo   | MLP on the robot's observation        | centralised: one MLP on the global ``state`` -> a value per robot (``critic_input="state"``), or ``MultiAgentMLP(centralised=True)`` over all robots' observations (``"observations"``) |
| ippo    | MLP on the robot's observation        | per robot on its own observation (shared parameters)     |

As the SB3 backend (``agents.sb3``, ``agents.policies.policy_kwargs``): hidden layers
``net_arch`` (64, 64) with Tanh for actor and critic, orthogonal initialisation (gain sqrt 2 for
hidden layers, 0.01 for the action mean, 1 for the value), a state-independent log std
(``log_std_init``, default -1 residual / 0 scratch), a Gaussian whose samples are clipped to the
action space by the env (SB3's handling of Box actions: the log-probability is the unclipped
sample's), PPO with clip 0.2, GAE lambda 0.95, advantages normalised per minibatch, value loss
coefficient 0.5, gradient norm 0.5, Adam 3e-4, rewards scaled by a running estimate of the
return's std (``norm_reward``, VecNormalize's scaling). With ``residual`` the action mean's layer starts at
exactly zero: the untrained deterministic policy is the paper's controller.

TorchRL pieces: ``ProbabilisticActor`` (``IndependentNormal``), ``ValueOperator``, ``MultiAgentMLP``,
``ClipPPOLoss`` with its GAE value estimator, ``Collector`` (0.14's name of ``SyncDataCollector``) over the batched env.
Timesteps are robot-steps (one env step is E * N of them), as in the SB3 backend.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from agents.torchrl.args import TorchRLOptions, TorchRLTrainArgs
from agents.torchrl.env import GROUP, SwarmTorchRLEnv, torch
from swarm_env.extras import require

nn = torch.nn
_tdnn = require("tensordict.nn", "torchrl", "agents.torchrl (MAPPO / IPPO)")
_modules = require("torchrl.modules", "torchrl", "agents.torchrl (MAPPO / IPPO)")
_objectives = require("torchrl.objectives", "torchrl", "agents.torchrl (MAPPO / IPPO)")

__all__ = ["TorchRLOptions", "TorchRLTrainArgs", "TorchRLPolicy", "GaussianHead", "RewardScaler",
           "build_modules", "make_loss", "ppo_update", "load_policy", "head_of"]  # fmt: skip


# ---------------------------------------------------------------------------------------- networks
def _orthogonal(module: nn.Module, out_gain: float) -> None:
    """SB3's initialisation: orthogonal weights (gain sqrt 2, the last layer ``out_gain``), zero biases."""
    linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
    for k, lin in enumerate(linears):
        gain = out_gain if k == len(linears) - 1 else math.sqrt(2)
        if gain == 0:
            nn.init.zeros_(lin.weight)
        else:
            nn.init.orthogonal_(lin.weight, gain=gain)
        nn.init.zeros_(lin.bias)


def _mlp(in_features: int, out_features: int, net_arch: tuple[int, ...], out_gain: float) -> nn.Module:
    mlp = _modules.MLP(in_features=in_features, out_features=out_features, num_cells=list(net_arch),
                       activation_class=nn.Tanh)  # fmt: skip
    _orthogonal(mlp, out_gain)
    return mlp


class GaussianHead(nn.Module):
    """obs (..., D) -> (loc (..., 2), scale (..., 2)): an MLP mean and a state-independent log std."""

    def __init__(self, obs_size: int, net_arch: tuple[int, ...], log_std_init: float, zero_mean: bool):
        super().__init__()
        self.mean = _mlp(obs_size, 2, net_arch, out_gain=0.0 if zero_mean else 0.01)
        self.log_std = nn.Parameter(torch.full((2,), float(log_std_init)))

    def forward(self, obs):
        loc = self.mean(obs)
        return loc, self.log_std.exp().expand_as(loc)


class StateCritic(nn.Module):
    """MAPPO's centralised critic: the global state (..., S) -> a value per robot (..., N, 1)."""

    def __init__(self, state_size: int, num_robots: int, net_arch: tuple[int, ...]):
        super().__init__()
        self.num_robots = num_robots
        self.net = _mlp(state_size, num_robots, net_arch, out_gain=1.0)

    def forward(self, state):
        return self.net(state).unsqueeze(-1)


def _critic(opts: TorchRLOptions, env: SwarmTorchRLEnv):
    """The value module writing ("agents", "state_value") (..., N, 1)."""
    TDM, D, N = _tdnn.TensorDictModule, env.observation_size, env.num_robots
    out = [(GROUP, "state_value")]
    if opts.algo == "ippo":
        return TDM(_mlp(D, 1, opts.net_arch, out_gain=1.0), in_keys=[(GROUP, "observation")], out_keys=out)
    if opts.critic_input == "state":
        return TDM(StateCritic(env.state_size, N, opts.net_arch), in_keys=["state"], out_keys=out)
    net = _modules.MultiAgentMLP(n_agent_inputs=D, n_agent_outputs=1, n_agents=N, centralised=True,
                                 share_params=True, depth=len(opts.net_arch), num_cells=list(opts.net_arch),
                                 activation_class=nn.Tanh)  # fmt: skip
    stateful = net.get_stateful_net()
    _orthogonal(stateful, out_gain=1.0)
    net.from_stateful_net(stateful)
    return TDM(net, in_keys=[(GROUP, "observation")], out_keys=out)


def build_modules(opts: TorchRLOptions, env: SwarmTorchRLEnv):
    """(actor, critic): a ``ProbabilisticActor`` over ("agents", "observation") writing
    ("agents", "action") and its log-probability, and the critic (see the module table)."""
    head = GaussianHead(env.observation_size, opts.net_arch, opts.initial_log_std, zero_mean=opts.residual)
    module = _tdnn.TensorDictModule(
        head, in_keys=[(GROUP, "observation")], out_keys=[(GROUP, "loc"), (GROUP, "scale")]
    )
    actor = _modules.ProbabilisticActor(
        module=module,
        in_keys=[(GROUP, "loc"), (GROUP, "scale")],
        out_keys=[(GROUP, "action")],
        distribution_class=_modules.IndependentNormal,
        return_log_prob=True,
        log_prob_key=(GROUP, "action_log_prob"),
        default_interaction_type=_tdnn.InteractionType.RANDOM,
    )
    return actor, _critic(opts, env)


def make_loss(opts: TorchRLOptions, actor, critic, masked: bool = False):
    """ClipPPOLoss with GAE over the group's keys; ``masked`` (an env whose robots fail or join,
    or whose worlds differ in size: ``SwarmTorchRLEnv.masked``): the slots without an acting
    robot are left out of every loss term (TorchRL's validity mask ``("agents", "alive")``)."""
    loss = _objectives.ClipPPOLoss(
        actor_network=actor, critic_network=critic, clip_epsilon=opts.clip_epsilon,
        entropy_coeff=opts.ent_coef, critic_coeff=opts.vf_coef, loss_critic_type="l2",
        normalize_advantage=True,
    )  # fmt: skip
    loss.set_keys(
        reward=(GROUP, "reward"), action=(GROUP, "action"), sample_log_prob=(GROUP, "action_log_prob"),
        value=(GROUP, "state_value"), done=(GROUP, "done"), terminated=(GROUP, "terminated"),
    )  # fmt: skip
    loss.make_value_estimator(_objectives.ValueEstimators.GAE, gamma=opts.gamma, lmbda=opts.gae_lambda)
    if masked:
        loss.loss_mask_key = (GROUP, "alive")
    return loss


# ---------------------------------------------------------------------------------------- training
class RewardScaler:
    """VecNormalize's reward scaling for one (E, N) batch of robots: a running discounted return
    per robot, its running variance over all robots (Chan et al.'s parallel update), rewards
    divided by its std (+1e-8) and clipped to [-10, 10]. Loops over the rollout's time steps only."""

    def __init__(self, gamma: float, shape: tuple[int, ...]) -> None:
        self.gamma = gamma
        self.returns = torch.zeros(shape)
        self.mean, self.var, self.count = torch.zeros(()), torch.ones(()), torch.tensor(1e-4)

    def _update(self, x) -> None:
        n, m, v = x.numel(), x.mean(), x.var(unbiased=False)
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    def __call__(self, reward, done):
        """Scaled rewards for a rollout's reward and done (E, T, N, 1), in time order."""
        out = torch.empty_like(reward)
        for t in range(reward.shape[1]):
            self.returns = self.returns * self.gamma + reward[:, t]
            self._update(self.returns)
            out[:, t] = (reward[:, t] / torch.sqrt(self.var + 1e-8)).clamp(-10.0, 10.0)
            self.returns = self.returns * (~done[:, t]).to(reward.dtype)
        return out

    def state_dict(self) -> dict:
        return {"returns": self.returns, "mean": self.mean, "var": self.var, "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.returns, self.mean, self.var, self.count = (
            state[k].clone() for k in ("returns", "mean", "var", "count")
        )


def ppo_update(opts: TorchRLOptions, loss, optim, data) -> dict[str, float]:
    """GAE over the rollout, then n_epochs of minibatch PPO steps; the last minibatch's losses."""
    with torch.no_grad():
        loss.value_estimator(
            data, params=loss.critic_network_params, target_params=loss.target_critic_network_params
        )
    flat = data.reshape(-1)
    out = None
    for _ in range(opts.n_epochs):
        for idx in torch.randperm(flat.shape[0]).chunk(opts.minibatches):
            with warnings.catch_warnings():  # advantages normalised over every robot of the minibatch, as SB3
                warnings.filterwarnings("ignore", message="You requested advantage normalization")
                out = loss(flat[idx])
            total = sum(v for k, v in out.items() if k.startswith("loss_"))
            optim.zero_grad()
            total.backward()
            nn.utils.clip_grad_norm_(loss.parameters(), opts.max_grad_norm)
            optim.step()
    assert out is not None  # n_epochs >= 1 and minibatches >= 1 (TorchRLTrainArgs checks)
    return {k: float(v.detach()) for k, v in out.items() if v.numel() == 1}


def head_of(actor) -> GaussianHead:
    """The ``GaussianHead`` inside a ``ProbabilisticActor`` (what a policy file stores)."""
    return next(m for m in actor.modules() if isinstance(m, GaussianHead))


# ---------------------------------------------------------------------------------------- policy
class TorchRLPolicy:
    """A trained MAPPO / IPPO actor with SB3's ``predict`` (parameter-shared: any number of rows).

    Attributes:
        head: the ``GaussianHead``; observation_space: a Box (D,) (what ``agents.runs.resolve`` checks
        the env against); env_kwargs, scenario: the run's (from config.json).
    """

    def __init__(self, head: GaussianHead, observation_size: int, env_kwargs: dict | None = None,
                 scenario: str | None = None) -> None:  # fmt: skip
        from gymnasium.spaces import Box

        self.head = head.eval()
        self.observation_size = int(observation_size)
        self.observation_space = Box(-1.0, 1.0, (self.observation_size,), np.float32)
        self.env_kwargs = dict(env_kwargs or {})
        self.scenario = scenario

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions (..., 2) float32 in [-1, 1] for observations (..., D), e.g. (N * E, D) as
        ``agents.sb3.SwarmVecEnv`` gives them; deterministic: the Gaussian's mean (clipped)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim == 0 or obs.shape[-1] != self.observation_size:
            raise ValueError(
                f"observation must have shape (..., {self.observation_size}) (features per robot), got {obs.shape}"
            )
        with torch.no_grad():
            device = self.head.log_std.device
            loc, scale = self.head(torch.from_numpy(obs.reshape(-1, obs.shape[-1])).to(device))
            a = loc if deterministic else torch.normal(loc, scale)
        actions = np.clip(a.cpu().numpy(), -1.0, 1.0).astype(np.float32)
        return actions.reshape(*obs.shape[:-1], 2), state

    def __call__(self, observation):
        return self.predict(observation)[0]


def load_policy(model_path: str | Path, run_dir: str | Path | None = None, config: Any = None,
                device: str = "cpu") -> TorchRLPolicy:  # fmt: skip
    """The deterministic policy in ``model_path`` (a run's ``model.pt`` or a training checkpoint
    ``checkpoints/torchrl_<t>_steps.pt``; a run folder means its model.pt), read with
    ``torch.load(weights_only=True)`` onto ``device`` (predict returns numpy either way).
    ``run_dir`` and ``config`` (its ``RunConfig``) default to the run the file is in; the
    network is built from config.json's ``net_arch``, scenario and env options."""
    from agents.runs.config import read_config
    from agents.runs.resolve import run_dir_of
    from agents.runs.trust import ModelFileError, net_arch_of, torch_load_file
    from swarm_env.core import make_config, observation_size

    path = Path(model_path)
    if path.is_dir():
        path = path / "model.pt"
    if not path.is_file():
        raise FileNotFoundError(f"no TorchRL model at {path} (a run folder holds model.pt)")
    run_dir = Path(run_dir) if run_dir is not None else run_dir_of(path)
    config = config if config is not None else read_config(run_dir)
    D = observation_size(make_config(config.scenario, **config.env_kwargs))
    net_arch = net_arch_of(config, D)  # bounded before the network is allocated
    head = GaussianHead(D, net_arch, 0.0, zero_mean=False)
    saved = torch_load_file(path)  # stored records, CRC-32 checked, weights only (agents.runs.trust)
    if not isinstance(saved, dict) or not isinstance(saved.get("policy"), dict):
        raise ModelFileError(f"{path} is not a TorchRL model or checkpoint (no 'policy' weights)")
    expected = {k: tuple(v.shape) for k, v in head.state_dict().items()}
    found = {k: tuple(getattr(v, "shape", ())) for k, v in saved["policy"].items()}
    if found != expected:
        wrong = sorted(set(found) ^ set(expected)) or [k for k in expected if found[k] != expected[k]]
        raise ModelFileError(
            f"{path} does not fit the network of {run_dir}/config.json (net_arch {list(net_arch)}, {D} "
            f"observation features): {wrong[0]} is {found.get(wrong[0])}, expected {expected.get(wrong[0])}"
        )
    try:
        head.load_state_dict(saved["policy"])
    except RuntimeError as err:
        first = str(err).strip().splitlines()[0]
        raise ValueError(f"{path} does not fit the network of {run_dir}/config.json "
                         f"(net_arch {net_arch}, {D} observation features): {first}") from None  # fmt: skip
    return TorchRLPolicy(head.to(device), D, config.env_kwargs, config.scenario)
