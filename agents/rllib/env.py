"""formation_v1 under RLlib's multi-agent API: the env creator and the two adapters.

| name                                  | what it is                                                       |
|---------------------------------------|------------------------------------------------------------------|
| ``ENV_NAME``                          | "swarm_formation_v1", the name ``register_env`` gives the creator |
| ``make_env(config) -> MultiAgentEnv`` | the env creator: ``config`` = {"scenario", "env_kwargs",          |
|                                       | "adapter"}; any scenario overrides, residual or not               |
| ``SwarmMultiAgentEnv``                | a ``MultiAgentEnv`` over the batched ``SwarmCore`` (E = 1)        |
| ``register()``                        | ``ray.tune.registry.register_env(ENV_NAME, make_env)``            |
| ``ADAPTERS``                          | "pettingzoo" (RLlib's own ``ParallelPettingZooEnv`` over          |
|                                       | ``formation_v1.parallel_env``) and "core" (``SwarmMultiAgentEnv``) |

    from agents.rllib.env import make_env
    env = make_env({"scenario": "convergence", "env_kwargs": {"num_robots": 5, "residual": True}})
    obs, infos = env.reset(seed=0)        # {"robot_0": (D,) float32, ...}

Both adapters are the same episode bit for bit (the same ``SwarmCore`` with E = 1; a test
checks it): agents ``robot_0 .. robot_{N-1}``, every robot's Box(-1, 1, (D,)) observation
and Box(-1, 1, (2,)) action, per-robot rewards, ``"__all__"`` done when the world ends, and
on the last step every robot's info holds the episode's ``"metrics"`` (``swarm_env.metrics``)
and ``"target"``, which ``agents.rllib.callbacks`` reports in RLlib's results.

Robots that fail or join, and swarm sizes drawn per episode (``swarm_env.membership``): RLlib's
multi-agent API lets agents come and go, so both adapters do as PettingZoo does -- a robot
that fails is ``terminated`` at that step and sends nothing after it (RLlib's episode closes
that agent's trajectory: no learner sees a dead robot), a robot that joins appears in the
observations at the step it joins, and the spaces list all N possible agents. ``"__all__"`` is
done when the world ends.

The default adapter is "pettingzoo" -- RLlib as it is, on our PettingZoo env -- because
``benchmarks/rllib_throughput.py`` found "core" no faster (x0.77-0.88 of it in three runs, also
per CPU-second): both hand RLlib one dict entry per robot per step, and the cost per step is
RLlib's per-agent episode and connector bookkeeping (about 140 us of CPU per robot-step against
the env's 43 us), not the env (docs/rllib/README.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from swarm_env.extras import require

if TYPE_CHECKING:  # the base class as a type; at run time through require (its one-line hint)
    from ray.rllib.env.multi_agent_env import MultiAgentEnv
else:
    MultiAgentEnv = require(
        "ray.rllib.env.multi_agent_env", "ray", "agents.rllib (the RLlib backend)"
    ).MultiAgentEnv

__all__ = ["ENV_NAME", "ADAPTERS", "make_env", "register", "SwarmMultiAgentEnv", "check_env"]

ENV_NAME = "swarm_formation_v1"
ADAPTERS = ("pettingzoo", "core")
_CONFIG_KEYS = ("scenario", "env_kwargs", "adapter")


class SwarmMultiAgentEnv(MultiAgentEnv):
    """One world of the batched ``SwarmCore`` as an RLlib ``MultiAgentEnv`` (no PettingZoo layer).

    Args:
        scenario: a registered scenario name.
        **kwargs: env options and scenario overrides, as for ``formation_v1.parallel_env``
            (residual, residual_scale, num_robots, max_cycles, reward_weights, ...).
    """

    def __init__(self, scenario: str = "convergence", **kwargs) -> None:
        super().__init__()
        from swarm_env.core import SwarmCore, make_config

        self.core = SwarmCore(make_config(scenario, **kwargs), num_worlds=1)
        n = self.core.num_robots
        names = [f"robot_{i}" for i in range(n)]
        self.possible_agents = [*names]
        self.agents = []
        self._slot: dict[Any, int] = {a: i for i, a in enumerate(names)}
        obs_space = spaces.Box(-1.0, 1.0, (self.core.observation_size,), np.float32)
        act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_spaces = dict.fromkeys(self.possible_agents, obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, act_space)
        # gymnasium's Dict wants str keys; MultiAgentEnv types agent ids as any hashable
        self.observation_space = spaces.Dict(dict.fromkeys(names, obs_space))
        self.action_space = spaces.Dict(dict.fromkeys(names, act_space))
        self._running = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs = self.core.reset(seeds=[seed])[0]
        self.agents = self._alive_agents()
        self._running = True
        return {a: obs[self._slot[a]] for a in self.agents}, {a: {} for a in self.agents}

    def _alive_agents(self) -> list[Any]:
        alive = self.core.world.alive[0]
        return [a for a, live in zip(self.possible_agents, alive, strict=True) if live]

    def step(self, action_dict: dict):
        if not self._running:
            raise ValueError("the episode is over (or never started): call reset() before step()")
        missing = [a for a in self.agents if a not in action_dict]
        if missing or len(action_dict) != len(self.agents):
            unknown = [a for a in action_dict if a not in self.possible_agents]
            raise ValueError(
                f"actions must cover exactly the live agents; missing {missing}, unknown {unknown}"
            )
        before = self.agents
        batch = np.zeros((1, len(self.possible_agents), 2))
        batch[0, [self._slot[a] for a in before]] = [
            np.asarray(action_dict[a], dtype=np.float64) for a in before
        ]
        obs, rewards, terminated, truncated, _ = self.core.step(batch)
        now = self._alive_agents()
        live = set(before) | set(now)  # the agents of this step and those that joined in it
        agents = [a for a in self.possible_agents if a in live]
        term, trunc = bool(terminated[0]), bool(truncated[0])
        observations = {a: obs[0, self._slot[a]] for a in agents}
        reward_dict = {a: float(rewards[0, self._slot[a]]) for a in agents}
        failed = set(before) - set(now)
        terms = {**{a: term or a in failed for a in agents}, "__all__": term}
        truncs = {**dict.fromkeys(agents, trunc), "__all__": trunc}
        if term or trunc:
            info = {"metrics": self.core.metrics.summary(0), "target": self.core.target(0)}
            infos = {a: info for a in agents}
            self.agents = []
            self._running = False
        else:
            infos = {a: {} for a in agents}
            self.agents = now
        return observations, reward_dict, terms, truncs, infos


def _check_config(config: Any) -> tuple[str, dict, str]:
    cfg = dict(config or {})
    unknown = sorted(set(cfg) - set(_CONFIG_KEYS))
    if unknown:
        raise ValueError(f"unknown env config key(s) {unknown}; the creator takes {list(_CONFIG_KEYS)}")
    scenario = cfg.get("scenario", "convergence")
    kwargs = cfg.get("env_kwargs") or {}
    if not isinstance(kwargs, dict):
        raise TypeError(f"env_kwargs must be a dict of env options, got {type(kwargs).__name__}")
    adapter = cfg.get("adapter", "pettingzoo")
    if adapter not in ADAPTERS:
        raise ValueError(f"adapter must be one of {ADAPTERS}, got {adapter!r}")
    return scenario, dict(kwargs), adapter


def make_env(config: Any = None):
    """RLlib's env creator: ``config`` (a dict or RLlib's ``EnvContext``) holds "scenario"
    (default "convergence"), "env_kwargs" (residual, residual_scale and scenario overrides)
    and "adapter" ("pettingzoo", default, or "core"). Unknown keys or options raise."""
    scenario, kwargs, adapter = _check_config(config)
    if adapter == "core":
        return SwarmMultiAgentEnv(scenario, **kwargs)
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from swarm_env import formation_v1

    env = ParallelPettingZooEnv(formation_v1.parallel_env(scenario=scenario, **kwargs))
    # RLlib's wrapper lists agents from a set (no fixed order); keep robot_0 .. robot_{N-1}
    env.agents = list(env.par_env.possible_agents)
    env.possible_agents = list(env.par_env.possible_agents)
    # and its spaces from the agents of its first reset: every possible agent's (a robot that
    # joins later, or a slot of a larger swarm size, is not there at that reset)
    par = env.par_env
    env._agent_ids = set(env.possible_agents)
    names = list(par.possible_agents)
    env.observation_space = spaces.Dict({a: par.observation_space(a) for a in names})
    env.action_space = spaces.Dict({a: par.action_space(a) for a in names})
    return env


def register() -> str:
    """Register ``make_env`` with Ray under ``ENV_NAME`` (in this process and for the workers
    it starts); returns the name."""
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return ENV_NAME


def check_env(env) -> None:
    """RLlib's own check of a ``MultiAgentEnv`` (``ray.rllib.utils.pre_checks.env``): reset
    and one step of sampled actions return well-formed multi-agent dicts. Raises ValueError."""
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    check_multiagent_environments(env)
