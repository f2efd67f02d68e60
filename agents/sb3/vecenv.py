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
- the slots of a finished world also carry ``"target"`` ({"shape", "radius"}: the episode's
  target, drawn per episode with ``shape_choices`` / ``radius_range``).

Swarm sizes drawn across worlds: ``num_robots_choices=(10, 30, 60)`` builds one
``SwarmVectorEnv`` per size (a SwarmCore has one N), splits the E worlds among them as evenly
as possible (the first E mod n sizes get one more), and concatenates their slots in that order:
``num_envs = sum over worlds of N``, world w (over the whole list) is seeded s + w, and the
observation and action spaces are the same for every size (the observation is per robot).
``slot_world`` / ``world_num_robots`` / ``world_first_slot`` map slots and worlds;
``num_robots`` and ``venv`` exist only with one size (they raise AttributeError otherwise).

    vec = SwarmVecEnv(num_worlds=8, scenario="convergence", seed=0, residual=True, residual_scale=0.3)
    obs = vec.reset()                                  # (8 * 30, D)
    obs, rewards, dones, infos = vec.step(actions)     # actions (8 * 30, 2)
    mixed = SwarmVecEnv(num_worlds=6, num_robots_choices=(10, 30, 60), seed=0)   # 200 slots

Robots that fail or join (``failure_times``, ``failure_rate``, ``failure_mode``, ``join_times``;
``swarm_env.membership``): the slots stay N per world; a slot without an acting robot (failed,
not joined yet) observes zeros, is rewarded 0 and is done at every step, and its info carries
``"alive": False`` (the slot of a robot that fails is done at that step with its
``terminal_observation``, zeros, and ``"alive": False``). SB3's algorithms have no per-slot
mask, so PPO still sees these (zero) transitions: with a zero reward and no bootstrap their
value target is 0. VecMonitor counts each such step as a one-step episode of return 0; read
the episode metrics from ``infos[i]["metrics"]`` instead.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from swarm_env.extras import require
from swarm_env.vector import SwarmVectorEnv

if TYPE_CHECKING:  # the names as types; at run time through require (its one-line hint)
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices
else:
    _base = require("stable_baselines3.common.vec_env.base_vec_env", "rl", "agents.sb3 (SwarmVecEnv)")
    VecEnv, VecEnvIndices = _base.VecEnv, _base.VecEnvIndices

__all__ = ["SwarmVecEnv", "worlds_per_size", "check_sizes"]


def worlds_per_size(num_worlds: int, num_sizes: int) -> list[int]:
    """How ``SwarmVecEnv(num_worlds, num_robots_choices=...)`` splits its worlds over the sizes:
    as evenly as possible, the first sizes one world more."""
    return [num_worlds // num_sizes + (k < num_worlds % num_sizes) for k in range(num_sizes)]


def check_sizes(choices, num_worlds: int, overrides: dict) -> list[int]:
    """``num_robots_choices`` as a list of positive ints, with at least one world per size."""
    if "num_robots" in overrides:
        raise ValueError(
            f"num_robots={overrides['num_robots']!r} and num_robots_choices={choices!r} both given: pass one"
        )
    if (
        isinstance(choices, (str, bytes))
        or not isinstance(choices, Sequence | np.ndarray)
        or len(choices) == 0
    ):
        raise ValueError(f"num_robots_choices must be a non-empty sequence of swarm sizes, got {choices!r}")
    sizes = []
    for n in choices:
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"num_robots_choices must hold positive integers, got {n!r} in {choices!r}")
        sizes.append(int(n))
    if int(num_worlds) != num_worlds or num_worlds < len(sizes):
        raise ValueError(
            f"num_worlds={num_worlds!r} is fewer than the {len(sizes)} swarm sizes {sizes}: every size needs a world"
        )
    return sizes


_RENDER_MODES = ("human", "rgb_array")


class _SlotView:
    """What ``get_attr`` / ``env_method`` see for one slot: robot ``robot_index`` of world
    ``world_index``. Per-world methods are its own; the rest comes from the vector env."""

    def __init__(self, vec: SwarmVecEnv, slot: int) -> None:
        self._vec = vec
        self.slot = slot
        self.world_index = int(vec.slot_world[slot])
        self.robot_index = slot - int(vec.world_first_slot[self.world_index])
        self.agent = f"robot_{self.robot_index}"
        self._venv, self._local = vec.locate(self.world_index)  # its group and world in it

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
        return self._venv.metrics(self._local)

    def state(self) -> np.ndarray:
        """(4N + 8,) the global state of this slot's world."""
        return self._venv.state()[self._local]

    def render(self):
        return self._vec.render_world(self.world_index)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._venv, name)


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
        num_robots_choices: swarm sizes, one ``SwarmVectorEnv`` per size with the worlds split
            evenly among them (see the module docstring); None: one size, ``num_robots``.
        **overrides: any option of ``formation_v1.parallel_env`` / ``SwarmVectorEnv``
            (num_robots, radius, shape, shape_choices, radius_range, max_cycles, horizon,
            residual, residual_scale, reward_weights, variants, ...). Unknown names raise
            ValueError.

    Attributes:
        venvs: the underlying ``SwarmVectorEnv`` of each size, in order; cores: their cores.
        venv: the one ``SwarmVectorEnv`` (one size only).
        num_worlds (E), num_robots (N, one size only), num_envs (sum of N over worlds).
        slot_world: (num_envs,) world of each slot; world_num_robots: (E,) N of each world;
        world_first_slot: (E,) its first slot (robot i of world w is slot first + i).
        config: the EnvConfig of the first size (every other setting is shared by all sizes).
    """

    def __init__(
        self,
        num_worlds: int = 1,
        scenario="convergence",
        seed: int | None = None,
        render_mode: str | None = None,
        num_robots_choices: Sequence[int] | None = None,
        **overrides,
    ) -> None:
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ValueError(f"render_mode must be one of {list(_RENDER_MODES)} or None, got {render_mode!r}")
        if num_robots_choices is None:
            self.venvs = [SwarmVectorEnv(num_worlds=num_worlds, scenario=scenario, seed=seed, **overrides)]
        else:
            sizes = check_sizes(num_robots_choices, num_worlds, overrides)
            counts = worlds_per_size(num_worlds, len(sizes))
            offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
            self.venvs = [
                SwarmVectorEnv(
                    num_worlds=c,
                    scenario=scenario,
                    seed=None if seed is None else int(seed) + int(o),
                    num_robots=n,
                    **overrides,
                )
                for n, c, o in zip(sizes, counts, offsets, strict=True)
            ]
        self._world_offsets = np.concatenate([[0], np.cumsum([v.num_worlds for v in self.venvs])]).astype(int)
        self.num_worlds = int(self._world_offsets[-1])
        self.world_num_robots = np.concatenate([np.full(v.num_worlds, v.num_robots) for v in self.venvs])
        self.world_first_slot = np.concatenate([[0], np.cumsum(self.world_num_robots)[:-1]]).astype(int)
        self.slot_world = np.repeat(np.arange(self.num_worlds), self.world_num_robots)
        sizes_slots = [v.num_worlds * v.num_robots for v in self.venvs]
        self._slot_offsets = np.concatenate([[0], np.cumsum(sizes_slots)]).astype(int)
        self.render_mode = render_mode
        self.env_metadata = {"render_modes": list(_RENDER_MODES), "render_fps": 20, "name": "formation_v1"}
        n = int(self._slot_offsets[-1])
        # VecEnv.__init__ reads the slots' render_mode through get_attr, which needs the views.
        self.num_envs = n
        self._views = [_SlotView(self, s) for s in range(n)]
        first = self.venvs[0]
        super().__init__(n, first.single_observation_space, first.single_action_space)
        self._world_seed: int | None = None
        self._renderers: dict[int, Any] = {}
        self._actions: np.ndarray | None = None

    # ---------------------------------------------------------------- sizes and worlds
    @property
    def venv(self) -> SwarmVectorEnv:
        """The underlying ``SwarmVectorEnv`` (one swarm size only; else see ``venvs``)."""
        if len(self.venvs) != 1:
            raise AttributeError(
                f"this SwarmVecEnv has {len(self.venvs)} swarm sizes {self.sizes}: use venvs[k] (one per size)"
            )
        return self.venvs[0]

    @property
    def num_robots(self) -> int:
        """N, robots per world (one swarm size only; else see ``world_num_robots``)."""
        if len(self.venvs) != 1:
            raise AttributeError(
                f"this SwarmVecEnv has swarm sizes {self.sizes}: use world_num_robots / world_first_slot"
            )
        return self.venvs[0].num_robots

    @property
    def cores(self) -> list:
        """The ``SwarmCore`` of each swarm size, in slot order (one with a single size)."""
        return [v.core for v in self.venvs]

    @property
    def sizes(self) -> list[int]:
        """The swarm size of each underlying vector env, in slot order."""
        return [v.num_robots for v in self.venvs]

    @property
    def config(self):
        """The first size's EnvConfig; every setting but num_robots is shared by all sizes."""
        return self.venvs[0].config

    def locate(self, world: int) -> tuple[SwarmVectorEnv, int]:
        """(the SwarmVectorEnv holding world ``world``, its index there)."""
        if not 0 <= world < self.num_worlds:
            raise ValueError(f"world must be in [0, {self.num_worlds}), got {world!r}")
        k = int(np.searchsorted(self._world_offsets, world, side="right") - 1)
        return self.venvs[k], int(world - self._world_offsets[k])

    # ---------------------------------------------------------------- stepping
    def reset(self) -> np.ndarray:
        """Reset every world (seeded by a pending ``seed()``); returns obs (num_envs, D) float32."""
        s = self._world_seed
        parts = [
            v.reset(seed=None if s is None else s + int(o)).reshape(v.num_worlds * v.num_robots, -1)
            for v, o in zip(self.venvs, self._world_offsets, strict=False)
        ]
        self._world_seed = None
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        for renderer in self._renderers.values():
            renderer.reset()
            renderer.record()
        return np.concatenate(parts)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        """Step every world once with the pending actions (E * N, 2).

        Returns:
            obs (num_envs, D) float32 (first observation of the next episode for the slots of
            worlds that just finished), rewards (num_envs,) float32, dones (num_envs,) bool,
            infos (list of num_envs dicts; see the module docstring).
        """
        if self._actions is None:
            raise ValueError("step_wait() called without step_async(actions)")
        actions = np.asarray(self._actions)
        self._actions = None
        n = self.num_envs
        one = len(self.venvs) == 1 and actions.shape == (self.num_worlds, self.venvs[0].num_robots, 2)
        if actions.shape != (n, 2) and not one:
            raise ValueError(f"actions must have shape ({n}, 2) (num_envs, 2), got {actions.shape}")
        actions = actions.reshape(n, 2)
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(n)]
        obs_parts, reward_parts, done_parts, finished_worlds = [], [], [], []
        for k, v in enumerate(self.venvs):
            E, N, s0, w0 = v.num_worlds, v.num_robots, int(self._slot_offsets[k]), int(self._world_offsets[k])
            obs, rewards, terminated, truncated, info = v.step(actions[s0 : s0 + E * N].reshape(E, N, 2))
            done = info["done"]
            final_obs = info["final_observation"]
            slot_done = info["robot_done"]  # the world's flag, or the slot holds no acting robot
            if v.core.membership.active:
                self._mark_dead_slots(infos, s0, obs, done, slot_done)
            for e in np.flatnonzero(done):
                time_limit = bool(truncated[e] and not terminated[e])
                metrics, target = info["final_metrics"][e], info["final_target"][e]
                for i in range(N):
                    slot = s0 + e * N + i
                    infos[slot] = {
                        "TimeLimit.truncated": time_limit,
                        "terminal_observation": final_obs[e, i],
                        "metrics": metrics,
                        "target": target,
                    }
                    self.reset_infos[slot] = {}
                finished_worlds.append(w0 + int(e))
            obs_parts.append(obs.reshape(E * N, -1))
            reward_parts.append(rewards.reshape(E * N))
            done_parts.append(slot_done.reshape(E * N))
        self._record_frames(np.array(finished_worlds, dtype=np.int64))
        return (
            np.concatenate(obs_parts),
            np.concatenate(reward_parts).astype(np.float32),
            np.concatenate(done_parts),
            infos,
        )

    def _mark_dead_slots(self, infos: list, s0: int, obs: np.ndarray, done: np.ndarray, slot_done) -> None:
        """The infos of the slots done while their world goes on: no acting robot (zero
        ``terminal_observation``, ``"alive": False``)."""
        E, N = slot_done.shape
        for e, i in np.argwhere(slot_done & ~done[:, None]):
            infos[s0 + e * N + i] = {
                "TimeLimit.truncated": False,
                "terminal_observation": obs[e, i],
                "alive": False,
            }

    def seed(self, seed: int | None = None) -> list[int | None]:
        """World e gets ``seed + e`` at the next ``reset()`` (None draws one, as SB3 does).

        Returns:
            the seed of each slot's world, num_envs entries (a slot of world e -> seed + e).
        """
        if seed is None:
            seed = int(np.random.default_rng().integers(0, np.iinfo(np.uint32).max))
        self._world_seed = int(seed)
        self._seeds = [int(seed) + int(w) for w in self.slot_world]
        return list(self._seeds)

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
        for v in self.venvs:
            v.close()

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
            for v in self.venvs:
                setattr(v, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call a method per slot. Per-world methods of the slot view (``metrics``, ``state``,
        ``render``) run per slot; methods of the shared SwarmVectorEnv run once (per swarm
        size) and their result is repeated for every index of that size."""
        views = self._target_views(indices)
        if method_name in _OWN:
            return [getattr(v, method_name)(*method_args, **method_kwargs) for v in views]
        results: dict[int, Any] = {}
        for v in views:
            if id(v._venv) not in results:
                results[id(v._venv)] = getattr(v._venv, method_name)(*method_args, **method_kwargs)
        return [results[id(v._venv)] for v in views]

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
        return self._renderer(world).frame(self.render_mode, fps=self.env_metadata["render_fps"])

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

            venv, local = self.locate(world)
            renderer = Renderer(venv.world, local)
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
