"""SwarmVecEnv: the batched swarm as a Stable-Baselines3 VecEnv with parameter sharing.

| Import        | ``from agents.sb3 import SwarmVecEnv``                                     |
|---------------|-----------------------------------------------------------------------------|
| Slots         | every robot of every world: ``num_envs = E * N``, slot ``e * N + i``        |
| Observation   | Box(-1, 1, (D,), float32) per slot; ``reset()`` returns (E * N, D)          |
| Action        | Box(-1, 1, (2,), float32) per slot; ``step`` takes (E * N, 2)               |
| Rewards       | (E * N,) float32, robot i of world e's own reward                            |
| Episode end   | whole worlds: all N slots of a world are done together, then auto-reset     |

One policy drives every robot (parameter sharing). Each step is one batched call of
``SwarmVectorEnv.step`` over all worlds; Python only loops over the *finished* worlds to
build their infos. The contract is DummyVecEnv's, slot by slot:

- every info has ``"TimeLimit.truncated"`` (True when the world was truncated and not
  terminated); the slots of a finished world also carry ``"terminal_observation"`` (that
  robot's final observation, (D,) float32) and ``"metrics"`` (the world's episode metrics,
  see ``swarm_env.metrics``). ``"episode"`` is left to VecMonitor.
- ``seed(s)`` seeds world e with s + e at the next ``reset()`` and returns the seed of each
  slot's world (E * N entries).
- ``get_attr`` / ``env_method`` see one *slot view* per index: its own ``world_index``,
  ``robot_index``, ``agent``, ``render_mode``, spaces, ``metrics()`` (its world's),
  ``state()`` and ``render()`` (its world's); anything else is looked up on the underlying
  ``SwarmVectorEnv`` (``num_robots``, ``config``, ``core``, ``controller_actions`` ...), and
  such shared methods are called once and their result repeated per index.
- ``set_attr`` sets a shared attribute (robots of a world share one environment), so it
  takes all slots (``indices=None``) or raises.

    vec = SwarmVecEnv(num_worlds=8, scenario="convergence", seed=0, residual=True, residual_scale=0.3)
    obs = vec.reset()                                  # (8 * 30, D)
    obs, rewards, dones, infos = vec.step(actions)     # actions (8 * 30, 2)
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from swarm_env.vector import SwarmVectorEnv

__all__ = ["SwarmVecEnv"]

_RENDER_MODES = ("human", "rgb_array")


class _SlotView:
    """What ``get_attr`` / ``env_method`` see for one slot: robot ``robot_index`` of world
    ``world_index``. Per-world methods are its own; the rest comes from the vector env."""

    def __init__(self, vec: SwarmVecEnv, slot: int) -> None:
        self._vec = vec
        self.slot = slot
        self.world_index, self.robot_index = divmod(slot, vec.num_robots)
        self.agent = f"robot_{self.robot_index}"

    @property
    def render_mode(self) -> str | None:
        return self._vec.render_mode

    @property
    def observation_space(self):
        return self._vec.observation_space

    @property
    def action_space(self):
        return self._vec.action_space

    @property
    def metadata(self) -> dict:
        return self._vec.env_metadata

    @property
    def spec(self) -> None:
        return None

    def metrics(self) -> dict:
        """The episode metrics of this slot's world so far."""
        return self._vec.venv.metrics(self.world_index)

    def state(self) -> np.ndarray:
        """(4N + 8,) the global state of this slot's world."""
        return self._vec.venv.state()[self.world_index]

    def render(self):
        return self._vec.render_world(self.world_index)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._vec.venv, name)


_OWN = frozenset(n for n in dir(_SlotView) if not n.startswith("_")) | {
    "slot",
    "world_index",
    "robot_index",
    "agent",
}


class SwarmVecEnv(VecEnv):
    """E swarm worlds of N robots as an SB3 VecEnv of E * N slots; see the module docstring.

    Args:
        num_worlds: E, independent worlds stepped together.
        scenario: a registered scenario name (or Scenario).
        seed: world e is seeded ``seed + e`` at the first ``reset()`` (None: fresh entropy).
        render_mode: None, "rgb_array" (``render()`` returns world 0's frame) or "human".
        **overrides: any option of ``formation_v0.parallel_env`` / ``SwarmVectorEnv``
            (num_robots, radius, shape, max_cycles, horizon, residual, residual_scale,
            reward_weights, variants, ...). Unknown names raise ValueError.

    Attributes:
        venv: the underlying ``SwarmVectorEnv``.
        num_worlds (E), num_robots (N), num_envs (E * N).
    """

    def __init__(
        self,
        num_worlds: int = 1,
        scenario="convergence",
        seed: int | None = None,
        render_mode: str | None = None,
        **overrides,
    ) -> None:
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ValueError(f"render_mode must be one of {list(_RENDER_MODES)} or None, got {render_mode!r}")
        self.venv = SwarmVectorEnv(num_worlds=num_worlds, scenario=scenario, seed=seed, **overrides)
        self.num_worlds = self.venv.num_worlds
        self.num_robots = self.venv.num_robots
        self.render_mode = render_mode
        self.env_metadata = {"render_modes": list(_RENDER_MODES), "render_fps": 20, "name": "formation_v0"}
        n = self.num_worlds * self.num_robots
        # VecEnv.__init__ reads the slots' render_mode through get_attr, which needs the views.
        self.num_envs = n
        self._views = [_SlotView(self, s) for s in range(n)]
        super().__init__(n, self.venv.single_observation_space, self.venv.single_action_space)
        self._world_seed: int | None = None
        self._renderers: dict[int, Any] = {}
        self._actions: np.ndarray | None = None

    # ---------------------------------------------------------------- stepping
    def reset(self) -> np.ndarray:
        """Reset every world (seeded by a pending ``seed()``); returns obs (E * N, D) float32."""
        obs = self.venv.reset(seed=self._world_seed)
        self._world_seed = None
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        for renderer in self._renderers.values():
            renderer.reset()
            renderer.record()
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        """Step every world once with the pending actions (E * N, 2).

        Returns:
            obs (E * N, D) float32 (first observation of the next episode for the slots of
            worlds that just finished), rewards (E * N,) float32, dones (E * N,) bool, infos
            (list of E * N dicts; see the module docstring).
        """
        if self._actions is None:
            raise ValueError("step_wait() called without step_async(actions)")
        E, N = self.num_worlds, self.num_robots
        actions = np.asarray(self._actions)
        self._actions = None
        if actions.shape not in ((E * N, 2), (E, N, 2)):
            raise ValueError(f"actions must have shape ({E * N}, 2) (num_envs, 2), got {actions.shape}")
        obs, rewards, terminated, truncated, info = self.venv.step(actions.reshape(E, N, 2))
        done = info["done"]
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(E * N)]
        finished = np.flatnonzero(done)
        final_obs = info["final_observation"]
        for e in finished:
            time_limit = bool(truncated[e] and not terminated[e])
            metrics = info["final_metrics"][e]
            for i in range(N):
                infos[e * N + i] = {
                    "TimeLimit.truncated": time_limit,
                    "terminal_observation": final_obs[e, i],
                    "metrics": metrics,
                }
                self.reset_infos[e * N + i] = {}
        self._record_frames(finished)
        return (
            obs.reshape(E * N, -1),
            rewards.reshape(E * N).astype(np.float32),
            np.repeat(done, N),
            infos,
        )

    def seed(self, seed: int | None = None) -> list[int | None]:
        """World e gets ``seed + e`` at the next ``reset()`` (None draws one, as SB3 does).

        Returns:
            the seed of each slot's world, E * N entries (slot e * N + i -> seed + e).
        """
        if seed is None:
            seed = int(np.random.default_rng().integers(0, np.iinfo(np.uint32).max))
        self._world_seed = int(seed)
        self._seeds = [int(seed) + s // self.num_robots for s in range(self.num_envs)]
        return list(self._seeds)

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
        self.venv.close()

    # ---------------------------------------------------------------- attributes
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute as each slot sees it (see the module docstring)."""
        return [getattr(v, attr_name) for v in self._target_views(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set a shared attribute: ``render_mode`` on this VecEnv, anything else on the
        underlying SwarmVectorEnv. Only for all slots at once (``indices=None``)."""
        idx = self._get_indices(indices)
        if sorted(set(int(i) for i in idx)) != list(range(self.num_envs)):
            raise ValueError(
                f"set_attr({attr_name!r}) must target all {self.num_envs} slots (indices=None): the robots "
                "of a world share one environment"
            )
        if attr_name == "render_mode":
            if value is not None and value not in _RENDER_MODES:
                raise ValueError(f"render_mode must be one of {list(_RENDER_MODES)} or None, got {value!r}")
            self.render_mode = value
        else:
            setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call a method per slot. Per-world methods of the slot view (``metrics``, ``state``,
        ``render``) run per slot; methods of the shared SwarmVectorEnv run once and their
        result is repeated for every index."""
        views = self._target_views(indices)
        if method_name in _OWN:
            return [getattr(v, method_name)(*method_args, **method_kwargs) for v in views]
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in views]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        """No slot is a gymnasium.Wrapper (there are no per-slot gym envs)."""
        return [False for _ in self._get_indices(indices)]

    def _target_views(self, indices: VecEnvIndices) -> list[_SlotView]:
        return [self._views[int(i)] for i in self._get_indices(indices)]

    # ---------------------------------------------------------------- rendering
    def render_world(self, world: int = 0) -> np.ndarray | None:
        """A (H, W, 3) uint8 frame of world ``world`` ("rgb_array"), or show it ("human")."""
        if self.render_mode is None:
            warnings.warn("render() called with render_mode=None; pass render_mode='rgb_array'", stacklevel=2)
            return None
        renderer = self._renderer(world)
        if self.render_mode == "rgb_array":
            return renderer.rgb_array()
        renderer.show()
        return None

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """World 0's frame (not a tiling of all E * N slots)."""
        if mode is not None and mode != self.render_mode:
            warnings.warn(
                f"render mode {mode!r} differs from the env's render_mode {self.render_mode!r}", stacklevel=2
            )
            return None
        return self.render_world(0)

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per world (E entries, not E * N: the robots of a world share it)."""
        if self.render_mode != "rgb_array":
            warnings.warn(
                f"get_images() needs render_mode='rgb_array', got {self.render_mode!r}", stacklevel=2
            )
            return [None] * self.num_worlds
        return [self.render_world(e) for e in range(self.num_worlds)]

    def _renderer(self, world: int):
        if world not in self._renderers:
            from swarm_env.render import Renderer

            renderer = Renderer(self.venv.world, world)
            renderer.reset()
            renderer.record()
            self._renderers[world] = renderer
        return self._renderers[world]

    def _record_frames(self, finished: np.ndarray) -> None:
        if not self._renderers:
            return
        finished_set = {int(e) for e in finished}
        for e, renderer in self._renderers.items():
            if e in finished_set:
                renderer.reset()
            renderer.record()
        if self.render_mode == "human":
            self.render_world(0)
