"""SwarmVectorEnv: E worlds stepped in one call, arrays in and out, with auto-reset.

    from swarm_env.vector import SwarmVectorEnv
    venv = SwarmVectorEnv(num_worlds=64, scenario="convergence", seed=0, **overrides)
    obs = venv.reset()                                  # (E, N, D) float32
    obs, rewards, terminated, truncated, infos = venv.step(actions)   # actions (E, N, 2)

The same ``SwarmCore`` as the PettingZoo env (which is this with E = 1), so world i seeded
s + i reproduces ``formation_v1.parallel_env`` reset with seed s + i, step by step, exactly.
When world i finishes (terminated or truncated), its final observation, metrics and target go
into ``infos["final_observation"][i]``, ``infos["final_metrics"][i]`` and
``infos["final_target"][i]`` ({"shape": name, "radius": m}), and it is reset at once
(its Generator continues, as a Gymnasium env's does on reset() without a seed); the returned
``obs[i]`` is the first observation of its next episode.

Robots that fail or join, and worlds of several sizes (``swarm_env.membership``): the arrays
keep N slots (the maximum) and ``infos["alive"]`` (E, N) bool marks the slots that hold an
acting robot in the returned ``obs`` (after any auto-reset); ``infos["robot_done"]`` (E, N)
marks the slots that are done at this step: their robot failed in it or before, never joined
yet, is padding, or its world finished. A slot that is not alive has a zero observation and
zero reward. ``venv.alive`` is the mask now.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from swarm_env.core import SwarmCore, make_config
from swarm_env.validation import check_int, check_seed

__all__ = ["SwarmVectorEnv"]


class SwarmVectorEnv:
    """E independent worlds of one scenario; see the module docstring.

    Attributes:
        num_worlds (E), num_robots (N), observation_size (D).
        single_observation_space, single_action_space: per-robot Box spaces.
        core: the underlying ``SwarmCore`` (world, metrics, layout).
    """

    def __init__(self, num_worlds: int = 1, scenario="convergence", seed: int | None = None, **overrides):
        check_seed(seed)
        check_int("num_worlds", num_worlds)
        self.config = make_config(scenario, **overrides)
        self.core = SwarmCore(self.config, num_worlds)
        self.num_worlds = self.core.num_worlds
        self.num_robots = self.core.num_robots
        self.observation_size = self.core.observation_size
        self.single_observation_space = spaces.Box(-1.0, 1.0, (self.observation_size,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._seed = seed
        self._started = False

    @property
    def layout(self):
        return self.core.layout

    @property
    def world(self):
        return self.core.world

    def seed(self, seed: int | None) -> None:
        """Seed world i with seed + i at the next ``reset()``."""
        self._seed = check_seed(seed)

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every world (world i seeded seed + i; None keeps or draws generators).

        Returns:
            obs (E, N, D) float32.
        """
        s = self._seed if seed is None else check_seed(seed)
        seeds: list[int | None] = (
            [None] * self.num_worlds if s is None else [int(s) + i for i in range(self.num_worlds)]
        )
        self._seed = None  # later resets continue the generators
        self._started = True
        return self.core.reset(seeds=seeds)

    def step(self, actions: np.ndarray):
        """Step every world; finished worlds are reset automatically.

        Args:
            actions: (E, N, 2) in [-1, 1] (bounded to it); NaN or infinite raise ValueError.

        Returns:
            obs (E, N, D) float32, rewards (E, N) float64, terminated (E,) bool, truncated (E,)
            bool, infos: dict with "reward_terms" (name -> (E, N)), "final_observation"
            ((E, N, D), rows of finished worlds valid), "final_metrics" (list of E dicts or
            None), "final_target" (list of E {"shape", "radius"} dicts or None), "done" ((E,) bool),
            "robot_done" ((E, N) bool: the slot is done at this step) and "alive" ((E, N) bool:
            the slots of the returned ``obs`` that hold an acting robot).
        """
        if not self._started:
            raise ValueError("call reset() before step()")
        obs, rewards, terminated, truncated, info = self.core.step(actions)
        done = terminated | truncated
        robot_done = ~info["alive"] | done[:, None]
        final_metrics: list[dict | None] = [None] * self.num_worlds
        final_target: list[dict | None] = [None] * self.num_worlds
        final_obs = np.zeros_like(obs)
        if done.any():
            idx = np.flatnonzero(done)
            final_obs[idx] = obs[idx]
            for e in idx:
                final_metrics[e] = self.core.metrics.summary(int(e))
                final_target[e] = self.core.target(int(e))
            obs = self.core.reset(worlds=idx)
        infos = {
            "reward_terms": info["reward_terms"],
            "final_observation": final_obs,
            "final_metrics": final_metrics,
            "final_target": final_target,
            "done": done,
            "robot_done": robot_done,
            "alive": self.core.alive,
        }
        return obs, rewards, terminated, truncated, infos

    @property
    def alive(self) -> np.ndarray:
        """(E, N) bool: the slots that hold an acting robot now (``swarm_env.membership``)."""
        return self.core.alive

    def controller_actions(self) -> np.ndarray:
        """(E, N, 2) the paper's controller as actions at the current state."""
        return self.core.controller_actions()

    def state(self) -> np.ndarray:
        """(E, 4N + 8) global states."""
        return self.core.state()

    def metrics(self, world: int = 0) -> dict:
        return self.core.metrics.summary(world)

    def close(self) -> None:
        pass
