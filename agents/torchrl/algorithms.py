"""MAPPO and IPPO on ``SwarmTorchRLEnv`` with TorchRL's own pieces; ``train`` into a folder, ``load_policy``.

    from agents.torchrl.algorithms import TorchRLOptions, train, load_policy
    opts = TorchRLOptions(algo="mappo", scenario="convergence", timesteps=2_000_000, num_worlds=8)
    train(opts, "runs/conv-mappo")                 # checkpoints, TensorBoard, model.pt
    policy = load_policy("runs/conv-mappo")        # SB3-style predict over (N * E, D)

| algo    | actor (shared by every robot)         | critic                                                   |
|---------|---------------------------------------|----------------------------------------------------------|
| mappo   | MLP on the robot's observation        | centralised: one MLP on the global ``state`` -> a value per robot (``critic_input="state"``), or ``MultiAgentMLP(centralised=True)`` over all robots' observations (``"observations"``) |
| ippo    | MLP on the robot's observation        | per robot on its own observation (shared parameters)     |

As the SB3 backend (``agents.train``, ``agents.policies.policy_kwargs``): hidden layers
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

Run folder: ``torchrl_options.json`` (the options; the run layer keeps ``config.json``), ``checkpoints/torchrl_<t>_steps.pt``, ``model.pt``,
``tb/`` (TensorBoard: losses, episode reward, the swarm metrics ``inside_fraction``,
``collisions``, ...), ``train_summary.json``. Checkpoints hold only state_dicts, tensors and
numbers (``torch.save``; read back with ``torch.load(weights_only=True)``): no pickled objects.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.torchrl.env import GROUP, SwarmTorchRLEnv, torch
from swarm_env.extras import require

nn = torch.nn
_tdnn = require("tensordict.nn", "torchrl", "agents.torchrl (MAPPO / IPPO)")
_modules = require("torchrl.modules", "torchrl", "agents.torchrl (MAPPO / IPPO)")
_objectives = require("torchrl.objectives", "torchrl", "agents.torchrl (MAPPO / IPPO)")
_collectors = require("torchrl.collectors", "torchrl", "agents.torchrl (MAPPO / IPPO)")

__all__ = ["TorchRLOptions", "TorchRLPolicy", "train", "load_policy", "build_modules", "latest_checkpoint"]

ALGOS = ("mappo", "ippo")
OPTIONS_FILE = "torchrl_options.json"
CRITIC_INPUTS = ("state", "observations")


@dataclass
class TorchRLOptions:
    """Everything a MAPPO / IPPO run depends on; written to ``torchrl_options.json`` in the run folder
    and into every checkpoint and ``model.pt`` (so a model file describes itself)."""

    algo: str = "mappo"
    """"mappo" (centralised critic) or "ippo" (per-robot critic on the local observation)"""
    scenario: str = "convergence"
    """the registered scenario to train on"""
    residual: bool = True
    """learn a correction on top of the paper's controller (False: the force from scratch)"""
    residual_scale: float = 0.3
    """the correction's share of m a_max (residual only)"""
    overrides: dict = field(default_factory=dict)
    """env options, e.g. {"radius": 50, "num_robots": 30}"""
    timesteps: int = 1_000_000
    """total robot-steps (a resumed run counts from its checkpoint)"""
    max_minutes: float | None = None
    """stop after this many minutes of training even if ``timesteps`` is not reached"""
    seed: int = 0
    """seeds torch and the training worlds (world e gets seed + e)"""
    num_worlds: int = 8
    """E, worlds stepped together"""
    n_steps: int = 128
    """env steps per world per rollout (a rollout holds n_steps * E * N robot-steps)"""
    minibatches: int = 4
    """minibatches per epoch (of whole env steps: all robots of a world-step stay together)"""
    n_epochs: int = 5
    """passes over each rollout"""
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the actor and of the critic (Tanh)"""
    log_std_init: float | None = None
    """initial log std of the Gaussian policy (default -1 residual, 0 scratch)"""
    critic_input: str = "state"
    """MAPPO only: "state" (the global state) or "observations" (all robots' observations)"""
    norm_reward: bool = True
    """scale rewards by a running estimate of the return's std (SB3 backend's VecNormalize, clip 10)"""
    checkpoint_freq: int = 500_000
    """save a checkpoint every this many robot-steps (0: only at the end)"""
    resume: bool = False
    """continue from the newest checkpoint in the folder, keeping its timestep count"""
    device: str = "cpu"
    torch_threads: int = 1

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {list(ALGOS)}, got {self.algo!r}")
        if self.critic_input not in CRITIC_INPUTS:
            raise ValueError(f"critic_input must be one of {list(CRITIC_INPUTS)}, got {self.critic_input!r}")
        if self.algo == "ippo" and self.critic_input != "state":
            raise ValueError(f"critic_input={self.critic_input!r} applies to mappo only (ippo's critic is local)")
        if not isinstance(self.overrides, dict):
            raise TypeError(f"overrides must be a dict of env options, got {type(self.overrides).__name__}")
        for name in ("timesteps", "num_worlds", "n_steps", "minibatches", "n_epochs", "torch_threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if int(self.checkpoint_freq) < 0:
            raise ValueError(f"checkpoint_freq must be >= 0 (0: only at the end), got {self.checkpoint_freq!r}")
        for name in ("learning_rate", "clip_epsilon", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"max_minutes must be > 0 or None, got {self.max_minutes!r}")
        if self.n_steps * self.num_worlds < self.minibatches:
            raise ValueError(f"minibatches={self.minibatches} exceeds the n_steps * num_worlds env steps per rollout")
        self.net_arch = tuple(int(h) for h in self.net_arch)
        if not self.net_arch or min(self.net_arch) < 1:
            raise ValueError(f"net_arch must be positive layer sizes, got {self.net_arch!r}")

    @property
    def env_kwargs(self) -> dict:
        """The env options: residual, residual_scale and the overrides."""
        return {"residual": bool(self.residual), "residual_scale": float(self.residual_scale), **self.overrides}

    @property
    def initial_log_std(self) -> float:
        return float(self.log_std_init if self.log_std_init is not None else (-1.0 if self.residual else 0.0))

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["net_arch"] = list(self.net_arch)
        return d

    @classmethod
    def from_json(cls, d: dict) -> TorchRLOptions:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown TorchRL options {unknown}; known: {sorted(known)}")
        return cls(**d)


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
    module = _tdnn.TensorDictModule(head, in_keys=[(GROUP, "observation")], out_keys=[(GROUP, "loc"), (GROUP, "scale")])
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


def _loss(opts: TorchRLOptions, actor, critic):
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
    return loss


# ---------------------------------------------------------------------------------------- run folder
_CHECKPOINT = re.compile(r"torchrl_(\d+)_steps\.pt")
# options that define the env, the data and the networks: a resumed run must keep them
_RESUME_KEYS = ("algo", "scenario", "residual", "residual_scale", "overrides", "num_worlds", "net_arch",
                "critic_input", "norm_reward")  # fmt: skip


def latest_checkpoint(folder: str | Path) -> tuple[Path, int] | None:
    """The newest ``checkpoints/torchrl_<t>_steps.pt`` of a run folder and its t, or None."""
    found = [(int(m.group(1)), p) for p in (Path(folder) / "checkpoints").glob("torchrl_*_steps.pt")
             if (m := _CHECKPOINT.fullmatch(p.name))]  # fmt: skip
    if not found:
        return None
    steps, path = max(found)
    return path, steps


def _save(obj: dict, path: Path) -> None:
    """torch.save of state_dicts and numbers only, atomically (a temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


def _write_json(obj: dict, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


def _head(actor) -> GaussianHead:
    return next(m for m in actor.modules() if isinstance(m, GaussianHead))


def _start(opts: TorchRLOptions, folder: Path) -> tuple[int, dict | None]:
    """(timesteps so far, checkpoint state or None); writes torchrl_options.json for a new run."""
    config = folder / OPTIONS_FILE
    if not opts.resume:
        if config.exists():
            raise FileExistsError(f"{folder} already holds a run ({OPTIONS_FILE}): resume it or pick another folder")
        folder.mkdir(parents=True, exist_ok=True)
        _write_json(opts.to_json(), config)
        return 0, None
    found = latest_checkpoint(folder)
    if found is None or not config.exists():
        raise FileNotFoundError(f"resume: no run with a checkpoint in {folder} ({OPTIONS_FILE} + checkpoints/)")
    saved = json.loads(config.read_text())
    for key in _RESUME_KEYS:
        mine = opts.to_json()[key]
        if saved.get(key) != mine:
            raise ValueError(f"resume: {key}={mine!r} differs from the run's {saved.get(key)!r} in {config}")
    path, steps = found
    if steps >= opts.timesteps:
        raise ValueError(f"resume: timesteps={opts.timesteps} is already reached ({path.name}); pass a larger budget")
    _write_json(opts.to_json(), config)
    return steps, torch.load(path, weights_only=True)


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
        self.returns, self.mean, self.var, self.count = (state[k].clone() for k in ("returns", "mean", "var", "count"))


def _update(opts: TorchRLOptions, loss, optim, data) -> dict[str, float]:
    """GAE over the rollout, then n_epochs of minibatch PPO steps; the last losses."""
    with torch.no_grad():
        loss.value_estimator(data, params=loss.critic_network_params, target_params=loss.target_critic_network_params)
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
    return {k: float(v.detach()) for k, v in out.items() if v.numel() == 1}


def _log_rollout(writer, t: int, reward: float, losses: dict, episodes: list[dict], speed: float) -> None:
    writer.add_scalar("rollout/reward_mean", reward, t)
    writer.add_scalar("time/robot_steps_per_s", speed, t)
    for k, v in losses.items():
        writer.add_scalar(f"train/{k}", v, t)
    if episodes:
        writer.add_scalar("swarm/episodes", len(episodes), t)
        for key in episodes[0]:
            vals = [float(e[key]) for e in episodes if isinstance(e.get(key), (int, float, bool))]
            if vals:
                writer.add_scalar(f"swarm/{key}", float(np.mean(vals)), t)


def train(options: TorchRLOptions, folder: str | Path, log: Callable[[str], None] | None = print) -> dict:
    """Train MAPPO / IPPO into ``folder`` until ``options.timesteps`` robot-steps or ``max_minutes``.

    Returns the summary also written to ``train_summary.json``: timesteps, minutes, stopped
    ("timesteps" or "max_minutes"), robot_steps_per_s, model (the path of model.pt).
    """
    opts, folder, log = options, Path(folder), log or (lambda _msg: None)
    torch.set_num_threads(opts.torch_threads)
    done_steps, state = _start(opts, folder)
    torch.manual_seed(opts.seed + done_steps)  # a resumed run draws a new stream, reproducibly
    env = SwarmTorchRLEnv(opts.num_worlds, opts.scenario, seed=opts.seed + done_steps, device=opts.device,
                          **opts.env_kwargs)  # fmt: skip
    actor, critic = build_modules(opts, env)
    loss = _loss(opts, actor, critic)
    optim = torch.optim.Adam(loss.parameters(), lr=opts.learning_rate)
    scaler = RewardScaler(opts.gamma, (env.num_worlds, env.num_robots, 1)) if opts.norm_reward else None
    if state is not None:
        actor.load_state_dict(state["actor"])
        critic.load_state_dict(state["critic"])
        optim.load_state_dict(state["optimizer"])
        if scaler is not None:
            scaler.load_state_dict(state["reward_scaler"])
        log(f"resuming {folder} at {done_steps} timesteps")
    per_rollout = opts.n_steps * env.num_worlds * env.num_robots
    collector = _collectors.Collector(env, actor, frames_per_batch=opts.n_steps * env.num_worlds,
                                      total_frames=-1, device=opts.device,
                                      auto_register_policy_transforms=False)  # fmt: skip
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(folder / "tb"))
    t, t0, stopped = done_steps, time.monotonic(), "timesteps"
    next_ckpt = (t // opts.checkpoint_freq + 1) * opts.checkpoint_freq if opts.checkpoint_freq else None
    for data in collector:
        reward = data.get(("next", GROUP, "reward"))
        raw_reward = float(reward.mean())
        if scaler is not None:
            data.set(("next", GROUP, "reward"), scaler(reward, data.get(("next", GROUP, "done"))))
        losses = _update(opts, loss, optim, data)
        t += per_rollout
        minutes = (time.monotonic() - t0) / 60
        _log_rollout(writer, t, raw_reward, losses, env.pop_episode_metrics(), (t - done_steps) / (60 * minutes))
        state = {"actor": actor.state_dict(), "critic": critic.state_dict(), "optimizer": optim.state_dict(),
                 "timesteps": t, "options": opts.to_json()}  # fmt: skip
        if scaler is not None:
            state["reward_scaler"] = scaler.state_dict()
        if next_ckpt is not None and t >= next_ckpt:
            _save(state, folder / "checkpoints" / f"torchrl_{t}_steps.pt")
            next_ckpt = (t // opts.checkpoint_freq + 1) * opts.checkpoint_freq
        if t >= opts.timesteps:
            break
        if opts.max_minutes is not None and minutes >= opts.max_minutes:
            stopped = "max_minutes"
            break
    collector.shutdown()
    writer.close()
    _save(state, folder / "checkpoints" / f"torchrl_{t}_steps.pt")
    _save({"actor": _head(actor).state_dict(), "timesteps": t, "options": opts.to_json()}, folder / "model.pt")
    minutes = (time.monotonic() - t0) / 60
    summary = {"timesteps": t, "minutes": minutes, "stopped": stopped, "model": str(folder / "model.pt"),
               "robot_steps_per_s": (t - done_steps) / max(60 * minutes, 1e-9)}  # fmt: skip
    _write_json(summary, folder / "train_summary.json")
    log(f"trained {opts.algo} to {t} timesteps in {minutes:.1f} min ({stopped}); model {folder / 'model.pt'}")
    return summary


# ---------------------------------------------------------------------------------------- policy
class TorchRLPolicy:
    """A trained MAPPO / IPPO actor with SB3's ``predict`` (parameter-shared: any number of rows).

    Attributes:
        head: the ``GaussianHead``; options: the run's ``TorchRLOptions``; env_kwargs, scenario.
    """

    def __init__(self, head: GaussianHead, options: TorchRLOptions, observation_size: int):
        self.head = head.eval()
        self.options = options
        self.observation_size = observation_size
        self.env_kwargs = options.env_kwargs
        self.scenario = options.scenario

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


def load_policy(folder: str | Path, checkpoint: str | Path | None = None, device: str = "cpu") -> TorchRLPolicy:
    """The deterministic policy of a run folder's ``model.pt`` (or of ``checkpoint``, a training
    checkpoint or model file; ``folder`` may also be a model file). Read with
    ``torch.load(weights_only=True)`` onto ``device`` (predict returns numpy either way); the options
    are the ones stored in the file itself. Checkpoints are named ``torchrl_<t>_steps.pt``."""
    from swarm_env.core import make_config, observation_size

    folder = Path(folder)
    path = Path(checkpoint) if checkpoint is not None else (folder if folder.is_file() else folder / "model.pt")
    if not path.is_file():
        raise FileNotFoundError(f"no TorchRL model at {path} (a run folder holds model.pt)")
    saved = torch.load(path, weights_only=True, map_location=device)
    if not isinstance(saved, dict) or "options" not in saved or "actor" not in saved:
        raise ValueError(f"{path} is not a TorchRL model or checkpoint (no 'options' / 'actor')")
    opts = TorchRLOptions.from_json(saved["options"])
    D = observation_size(make_config(opts.scenario, **opts.env_kwargs))
    head = GaussianHead(D, opts.net_arch, opts.initial_log_std, zero_mean=opts.residual)
    weights = saved["actor"]
    if "optimizer" in saved:  # a training checkpoint: the ProbabilisticActor's state_dict
        prefix = next(k[: -len("log_std")] for k in weights if k.endswith("log_std"))
        weights = {k[len(prefix) :]: v for k, v in weights.items() if k.startswith(prefix)}
    head.load_state_dict(weights)
    return TorchRLPolicy(head.to(device), opts, D)
