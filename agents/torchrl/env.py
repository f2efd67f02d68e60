"""SwarmTorchRLEnv: E swarm worlds as one native TorchRL ``EnvBase`` (batch dimension = worlds).

    from agents.torchrl.env import SwarmTorchRLEnv
    env = SwarmTorchRLEnv(num_worlds=64, scenario="convergence", seed=0, residual=True)
    td = env.reset()                       # td["agents", "observation"]: (E, N, D) float32
    td = env.rollout(100, break_when_any_done=False)   # finished worlds reset, the rest go on

Built like TorchRL's ``VmasEnv``: ``batch_size = [E]`` and one group ``"agents"`` of stacked
tensors, over the batched core (``swarm_env.core.SwarmCore``, no PettingZoo dicts, no Python
loop over robots or worlds in a step):

| key                                   | shape        | dtype   | what                                  |
|---------------------------------------|--------------|---------|---------------------------------------|
| ``("agents", "observation")``         | (E, N, D)    | float32 | each robot's local observation        |
| ``("agents", "action")``              | (E, N, 2)    | float32 | in [-1, 1] (the core bounds it)       |
| ``("agents", "reward")``              | (E, N, 1)    | float32 | each robot's own reward               |
| ``("agents", "done" / "terminated" / "truncated")`` | (E, N, 1) | bool | the world's flags, per robot |
| ``"done"`` / ``"terminated"`` / ``"truncated"`` | (E, 1) | bool  | per world (episodes end per world)    |
| ``("agents", "alive")``               | (E, N, 1)    | bool    | the slot holds an acting robot        |
| ``"state"``                           | (E, 4N + 8)  | float32 | ``SwarmCore.state()``, for centralised critics |

Robots that fail or join, and worlds of several sizes (``swarm_env.membership``: options
``failure_times``, ``failure_rate``, ``failure_mode``, ``join_times``, ``num_robots_choices``):
N is the maximum and ``("agents", "alive")`` (part of the observation spec) marks the slots
that hold an acting robot; the other slots observe zeros and get zero rewards, and their
``("agents", "done")`` / ``("agents", "terminated")`` are True (a robot that fails is terminal at
the step it fails). A loss ignores them with ``loss.loss_mask_key = ("agents", "alive")``
(TorchRL's validity mask; ``agents.torchrl.algorithms.make_loss`` sets it for such envs). A
reset that finds no world to reset (only dead slots are done) changes nothing.

Partial reset follows TorchRL's contract: ``reset(td)`` with a ``"_reset"`` (E, 1) mask (or
``("agents", "_reset")`` (E, N, 1), any robot's flag resets its world) resets only those worlds;
the others keep their state and observation. Seeds as the other front ends: a seed given to the
constructor or to ``set_seed(s)`` seeds world i with s + i at the next full reset; partial resets
continue each world's Generator (as ``SwarmVectorEnv`` does), so world i reproduces
``SwarmVectorEnv(seed=s)``'s world i step by step. ``**overrides`` are every option of
``SwarmVectorEnv`` (num_robots, radius, residual, residual_scale, reward_weights, variants, ...).

Episode metrics (``swarm_env.metrics``, e.g. ``inside_fraction``, ``collisions``) of every world that
finished are kept and handed out by ``pop_episode_metrics()`` (for TensorBoard).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from swarm_env.core import SwarmCore, make_config
from swarm_env.extras import require
from swarm_env.validation import check_int, check_seed

if TYPE_CHECKING:  # the names as types; at run time through require (its one-line hint)
    import torch
    from tensordict import TensorDict
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase
else:
    torch = require("torch", "torchrl", "agents.torchrl (SwarmTorchRLEnv)")
    _td = require("tensordict", "torchrl", "agents.torchrl (SwarmTorchRLEnv)")
    _envs = require("torchrl.envs", "torchrl", "agents.torchrl (SwarmTorchRLEnv)")
    _specs = require("torchrl.data", "torchrl", "agents.torchrl (SwarmTorchRLEnv)")
    TensorDict = _td.TensorDict
    EnvBase = _envs.EnvBase
    Bounded, Categorical, Composite, Unbounded = (
        _specs.Bounded,
        _specs.Categorical,
        _specs.Composite,
        _specs.Unbounded,
    )

__all__ = ["SwarmTorchRLEnv", "GROUP", "DONE_KEYS"]

GROUP = "agents"
DONE_KEYS = ("done", "terminated", "truncated")


class SwarmTorchRLEnv(EnvBase):
    """E worlds of one scenario as a batched TorchRL env; see the module docstring.

    Args:
        num_worlds: E, worlds stepped together (the env's batch size).
        scenario: a registered scenario name (or Scenario / EnvConfig).
        seed: world i is seeded seed + i at the first reset (None: fresh entropy).
        device: torch device of the returned tensors (the physics runs in numpy on the CPU).
        **overrides: env options as for ``SwarmVectorEnv``; unknown names raise ValueError.

    Attributes:
        core: the ``SwarmCore``; num_worlds (E), num_robots (N), observation_size (D), state_size.
    """

    def __init__(self, num_worlds: int = 1, scenario="convergence", seed: int | None = None,
                 device="cpu", **overrides) -> None:  # fmt: skip
        check_seed(seed)
        check_int("num_worlds", num_worlds)
        self.config = make_config(scenario, **overrides)
        self.core = SwarmCore(self.config, num_worlds)
        E, N = self.core.num_worlds, self.core.num_robots
        super().__init__(device=torch.device(device), batch_size=torch.Size([E]))
        self.num_worlds, self.num_robots = E, N
        self.observation_size, self.state_size = self.core.observation_size, self.core.state_size
        self._pending_seed = seed
        self._done = np.zeros(E, dtype=bool)
        self._episode_metrics: list[dict] = []
        self.masked = self.core.membership.active  # robots fail or join, or sizes differ
        self._last = None  # the last output (a reset of no world returns it again)
        self._make_specs()

    # ---------------------------------------------------------------- specs
    def _make_specs(self) -> None:
        E, N, D, dev = self.num_worlds, self.num_robots, self.observation_size, self.device
        flags = {k: Categorical(2, shape=(E, N, 1), dtype=torch.bool, device=dev) for k in DONE_KEYS}
        root = {k: Categorical(2, shape=(E, 1), dtype=torch.bool, device=dev) for k in DONE_KEYS}
        self.observation_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "observation": Unbounded(shape=(E, N, D), dtype=torch.float32, device=dev),
                        "alive": Categorical(2, shape=(E, N, 1), dtype=torch.bool, device=dev),
                    },
                    shape=(E, N),
                ),
                "state": Unbounded(shape=(E, self.state_size), dtype=torch.float32, device=dev),
            },
            shape=(E,),
        )
        self.action_spec = Composite(
            {
                GROUP: Composite(
                    {"action": Bounded(-1.0, 1.0, shape=(E, N, 2), dtype=torch.float32, device=dev)},
                    shape=(E, N),
                )
            },
            shape=(E,),
        )
        self.reward_spec = Composite(
            {
                GROUP: Composite(
                    {"reward": Unbounded(shape=(E, N, 1), dtype=torch.float32, device=dev)}, shape=(E, N)
                )
            },
            shape=(E,),
        )
        self.done_spec = Composite({**root, GROUP: Composite(flags, shape=(E, N))}, shape=(E,))

    # ---------------------------------------------------------------- episode control
    def _set_seed(self, seed: int | None) -> None:
        """World i gets seed + i at the next full reset."""
        self._pending_seed = check_seed(seed)

    def _reset(self, tensordict=None, **kwargs):
        mask = self._reset_mask(tensordict)
        if mask is None or mask.all():
            s = self._pending_seed
            seeds: list[int | None] | None = (
                None if s is None else [int(s) + i for i in range(self.num_worlds)]
            )
            self._pending_seed = None
            obs = self.core.reset(seeds=seeds)
            self._done[:] = False
        else:
            idx = np.flatnonzero(mask)
            if not idx.size and self._last is not None:  # only dead slots were done: nothing resets
                return self._last.exclude((GROUP, "reward"))
            obs = self.core.reset(worlds=idx) if idx.size else self.core.observations()
            self._done[idx] = False
        return self._output(obs, self._done, self._done, np.zeros_like(self._done))

    def _reset_mask(self, tensordict) -> np.ndarray | None:
        """(E,) bool worlds to reset from a "_reset" mask (root (E, 1) or per robot (E, N, 1))."""
        if tensordict is None:
            return None
        m = tensordict.get("_reset", None)
        if m is None:
            m = tensordict.get((GROUP, "_reset"), None)
            if m is None:
                return None
            return m.reshape(self.num_worlds, -1).any(-1).cpu().numpy()
        return m.reshape(self.num_worlds).cpu().numpy()

    def _step(self, tensordict):
        action = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        obs, rewards, terminated, truncated, _ = self.core.step(action)
        done = terminated | truncated
        self._done = done.copy()
        if done.any():  # loops over the finished worlds only (as SwarmVectorEnv does)
            self._episode_metrics.extend(self.core.metrics.summary(int(e)) for e in np.flatnonzero(done))
        out = self._output(obs, done, terminated, truncated)
        out.set((GROUP, "reward"), self._tensor(rewards.astype(np.float32)[..., None]))
        self._last = out
        return out

    def _tensor(self, a: np.ndarray):
        t = torch.from_numpy(np.ascontiguousarray(a))
        return t if self.device.type == "cpu" else t.to(self.device)

    def _output(self, obs: np.ndarray, done: np.ndarray, terminated: np.ndarray, truncated: np.ndarray):
        """The step / reset TensorDict: observations, state and the done flags at both levels."""
        E, N = self.num_worlds, self.num_robots
        flags = {"done": done, "terminated": terminated, "truncated": truncated}
        root = {k: self._tensor(v.reshape(E, 1).copy()) for k, v in flags.items()}  # no alias of _done
        group = {k: v[:, None, :].expand(E, N, 1).clone() for k, v in root.items()}
        alive = self._tensor(self.core.world.alive[..., None].copy())
        if self.masked:  # a slot without an acting robot is done (terminal when its robot failed)
            for k in ("done", "terminated"):
                group[k] |= ~alive
        group["observation"] = self._tensor(obs)
        group["alive"] = alive
        agents = TensorDict(group, batch_size=(E, N), device=self.device)
        state = self._tensor(self.core.state())
        return TensorDict({**root, GROUP: agents, "state": state}, batch_size=(E,), device=self.device)

    # ---------------------------------------------------------------- helpers
    def pop_episode_metrics(self) -> list[dict]:
        """The episode metrics of every world that finished since the last call (and forget them)."""
        out, self._episode_metrics = self._episode_metrics, []
        return out

    def controller_actions(self):
        """(E, N, 2) float32 tensor: the paper's controller as actions at the current state."""
        return self._tensor(self.core.controller_actions().astype(np.float32))

    def metrics(self, world: int = 0) -> dict:
        """The episode metrics of world ``world`` so far."""
        return self.core.metrics.summary(check_int("world", world))
