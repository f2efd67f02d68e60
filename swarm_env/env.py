"""The PettingZoo parallel environment: a thin dict adapter over ``SwarmCore`` with E = 1.

| Import             | ``from swarm_env import formation_v1``                         |
|--------------------|-----------------------------------------------------------------|
| Actions            | Continuous, Box(-1, 1, (2,), float32) per agent                 |
| Parallel API       | Yes (``parallel_env``); AEC via PettingZoo's conversion (``env``)|
| Agents             | ``robot_0`` .. ``robot_{N-1}``, N = num_robots (scenario)       |
| Observation shape  | (12 + 5 k + 3 m,) float32 in [-1, 1] (k = 6, m = 4: 54)          |
| State shape        | (4 N + 8,) float32                                              |
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarm_env.core import EnvConfig, SwarmCore, make_config
from swarm_env.validation import check_points, check_seed

if TYPE_CHECKING:  # pygame is imported only when rendering
    from swarm_env.render import Renderer

__all__ = ["FormationEnv"]


class FormationEnv(ParallelEnv):
    """Swarm formation control with the bounded artificial forces of Qin et al. (2013).

    ## Description
    N point-mass robots (m dv/dt = u - b v, eqs. 1-4) must gather inside a target shape and
    spread evenly there. The paper drives them with bounded artificial forces (attraction from
    the shape outside it, repulsion from the contour inside it, repulsion between members and
    from obstacles); here each robot is an agent whose action is its force command, and whose
    observation carries the paper's own controller force, so a policy can use it, ignore it or
    correct it (``residual=True``). Scenarios are the paper's experiments (section 5):
    convergence, transition, obstacles, moving, channel (see ``swarm_env.scenarios``).

    ## Action Space
    Box(-1, 1, (2,), float32): a force command in units of m a_max. The applied force is
    u = a m a_max (or, with ``residual=True``, u = u_controller + s a m a_max, s =
    ``residual_scale``), with ``safety_filter=True`` then the safety filter (``swarm_env.safety``:
    the nearest force that keeps the barrier conditions), then the robot's actuator limit
    ||u|| <= m a_max (eq. 43). Actions outside the box are bounded to it; NaN or infinite
    actions raise ValueError.

    ## Observation Space
    Box(-1, 1, (D,), float32), egocentric, D = 12 + 5 k + 3 m:

    | index           | meaning                                              | scaling          |
    |-----------------|------------------------------------------------------|------------------|
    | 0-1             | own velocity                                         | / v_max          |
    | 2-3             | vector to the nearest contour point                  | squash(., D_s)   |
    | 4               | signed distance to the contour (negative inside)     | tanh(. / D_s)    |
    | 5               | inside flag n(l, p)                                  | 0 or 1           |
    | 6-7             | vector to the target frame origin                    | squash(., D_s)   |
    | 8-9             | target velocity                                      | squash(., v_max) |
    | 10 .. 10+5k     | k nearest neighbours within R_obs: rel. position,    | / R_obs,         |
    |                 | rel. velocity, mask (zero-padded)                    | / 2 v_max        |
    | .. +3m          | m nearest obstacle/wall samples within R_obs:        | / R_obs          |
    |                 | rel. position, mask                                  |                  |
    | last 2          | the paper's controller force after the actuator limit| / m a_max        |

    squash(v, D) = unit(v) tanh(||v|| / D); D_s = the shape's circumradius (this episode's
    drawn one with ``shape_choices`` / ``radius_range``) or ``distance_scale``, R_obs = R_s.
    Slices by name: ``env.unwrapped.observation_layout.controller`` etc.

    ## Rewards
    Per agent, the sum of (weights overridable with ``reward_weights={...}``):
    progress (1.0 x metres gained towards the shape, potential-based, 0 inside), inside (0.1
    per step inside), collision (-1.0 per robot closer than the collision distance), obstacle
    (-1.0 per step in contact with an obstacle or wall), effort (-0.01 ||a||^2), team (0.1 x
    fraction of the swarm inside). See ``swarm_env.rewards``.

    ## Starting State
    The scenario's layout (e.g. uniform in a 100 m box below the shape), zero velocities,
    drawn from the Generator seeded by ``reset(seed=...)``. A chosen start instead:
    ``reset(options={"positions": (N, 2), "velocities": (N, 2)})`` (velocities optional).

    ## Episode End
    - Termination (all agents): the formation has converged -- every robot inside and slower
      than ``converge_speed`` (0.5 m/s) for ``settle_time`` (5 s) -- in scenarios whose final
      target is static.
    - Truncation (all agents): ``max_cycles`` steps (horizon / dt).
    - Termination (one agent): its robot failed (``failure_times`` / ``failure_rate``); it
      is removed from ``env.agents`` after that step, as PettingZoo specifies (with
      ``failure_mode="stop"`` its body stays in the world as a static obstacle). A robot that
      joins (``join_times``) enters ``env.agents`` at the step it appears. With
      ``num_robots_choices`` the episode's agents are robot_0 .. robot_{n-1}, n drawn at
      reset. A world with no robot left alive terminates.
    At the end ``env.agents`` becomes empty and the
    infos carry ``metrics`` (see ``swarm_env.metrics``) and ``target`` ({"shape": name,
    "radius": m}, the episode's target).

    ## Arguments
    ``scenario`` (name or Scenario), any scenario override (num_robots, shape, radius,
    obstacles, horizon, max_cycles, dt, force parameters k_a ... R_s, robot parameters mass ...
    v_max, attraction "basic"|"modified", repulsion "paper"|"field", obstacle
    "basic"|"escape"; and, to draw the target per episode from the Generator ``reset(seed)``
    seeds, ``shape_choices`` -- a list of shapes (names or (M, 2) vertex arrays in the target
    frame), one drawn uniformly at every reset -- and ``radius_range`` -- (lo, hi) m, the
    circumradius drawn uniformly in it, a vertex array scaled to it; neither with a shape
    schedule, nor with ``shape`` / ``radius`` given too), ``reward_weights``, ``num_neighbours``, ``num_obstacle_points``,
    ``sensing_radius``, ``distance_scale``, ``residual``, ``residual_scale``,
    ``converge_speed``, ``settle_time``, ``safety_filter`` (True filters every applied force
    through ``swarm_env.safety``), ``safety_margin`` (m), ``safety_gain`` (1/s), ``render_mode``
    ("rgb_array" | "human" | None); robots that fail or join: ``failure_times``,
    ``failure_rate``, ``failure_mode`` ("stop" | "remove"), ``join_times``, and
    ``num_robots_choices`` (``swarm_env.membership``).
    Unknown arguments raise ValueError.

    ## Version History
    - v1: bodies are physical (issue 17). Obstacles and walls are solid in every scenario (swept
      tests along each sub-step's motion: no tunnelling, a body at most 1% of body_radius
      inside). Robot bodies are solid with ``contacts="solid"`` (the default of the bench_* and
      swarm scenarios; "none" keeps the paper's overlapping point masses); ``restitution`` and
      ``contact_friction`` apply to every contact. New harm metrics: contact_time,
      obstacle_contact_time, max_robot_penetration, max_obstacle_penetration,
      collided_fraction; collisions and obstacle_contacts are onsets. ``observe_controller``
      option. Why: under v0 a policy won bench_trap by driving through the cup's wall (score
      1.000 with 15 obstacle-contact onsets per episode), and onset counts did not measure harm.
    - v0: initial release: the paper's point masses, obstacles felt only through eqs. 40-41.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["human", "rgb_array"],
        "name": "formation_v1",
        "is_parallelizable": True,
        "render_fps": 20,
    }

    def __init__(self, scenario="convergence", render_mode: str | None = None, **kwargs) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.config: EnvConfig = make_config(scenario, **kwargs)
        self.core = SwarmCore(self.config, num_worlds=1)
        self.render_mode = render_mode
        n = self.core.num_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._obs_space = spaces.Box(-1.0, 1.0, (self.core.observation_size,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, (self.core.state_size,), np.float32)
        self._renderer: Renderer | None = None
        self._needs_reset = True
        self._ever_reset = False

    # ---------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """The same Box object for every agent and every call (PettingZoo requires identity)."""
        self._check_agent_name(agent)
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        self._check_agent_name(agent)
        return self._act_space

    def _check_agent_name(self, agent: str) -> None:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; agents are robot_0 .. robot_{len(self._index) - 1}")

    # ---------------------------------------------------------------- API
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``seed`` re-seeds the Generator (None continues it).

        Args:
            seed: as in Gymnasium.
            options: optional ``{"positions": (N, 2), "velocities": (N, 2)}`` to start from a
                chosen robot state instead of the scenario's layout (velocities default to
                zero). Other keys are ignored, as PettingZoo's API checker expects.
        """
        seed = check_seed(seed)
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        options = dict(options or {})
        if "velocities" in options and "positions" not in options:
            raise ValueError("reset option 'velocities' needs 'positions' too")
        pos = vel = None
        if "positions" in options:  # checked before anything changes
            N = self.core.num_robots
            pos = check_points("reset option 'positions'", options["positions"], N)[None]
            if options.get("velocities") is not None:
                vel = check_points(
                    "reset option 'velocities'",
                    options["velocities"],
                    N,
                    max_abs=self.core.scenario.robot.v_max,
                )[None]
        obs = self.core.reset(seeds=[seed])[0]
        if pos is not None:
            obs = self.core.set_state(pos, vel)[0]
        self.agents = self._alive_agents()
        self._needs_reset = False
        self._ever_reset = True
        if self._renderer is not None:
            self._renderer.reset()
            self._renderer.record()
        observations = {a: obs[self._index[a]] for a in self.agents}
        infos: dict[str, dict] = {a: {} for a in self.agents}
        return observations, infos

    def _alive_agents(self) -> list[str]:
        """The agents whose robots act now, in index order (all without ``swarm_env.membership``)."""
        alive = self.core.world.alive[0]
        if alive.all():
            return list(self.possible_agents)
        return [a for a, live in zip(self.possible_agents, alive, strict=True) if live]

    def step(self, actions: dict):
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}")
        if self._needs_reset:
            self._raise_not_running(actions)
        batch = self._action_batch(actions)
        before = self.agents
        if len(before) != len(self.possible_agents):  # the live agents' actions in their slots
            full = np.zeros((1, len(self.possible_agents), 2), dtype=batch.dtype)
            full[0, [self._index[a] for a in before]] = batch[0]
            batch = full
        obs, rewards, terminated, truncated, info = self.core.step(batch)
        done = bool(terminated[0] or truncated[0])
        now = self._alive_agents()
        if len(now) == len(before) == len(self.possible_agents):
            agents = before
        else:  # the live agents of this step, and those that joined in it
            joined = set(now) - set(before)
            agents = [a for a in self.possible_agents if a in joined or a in before]
        obs0, rew0 = obs[0], rewards[0]
        observations = {a: obs0[self._index[a]] for a in agents}
        reward_dict = {a: float(rew0[self._index[a]]) for a in agents}
        failed = set(before) - set(now)
        term = {a: bool(terminated[0]) or a in failed for a in agents}
        trunc = dict.fromkeys(agents, bool(truncated[0]))
        if done:
            metrics = self.core.metrics.summary(0)
            target = self.core.target(0)
            infos = {a: {"metrics": metrics, "target": target} for a in agents}
            self.agents = []
            self._needs_reset = True
        else:
            infos = {a: {} for a in agents}
            self.agents = now
        if self._renderer is not None:
            self._renderer.record()
        if self.render_mode == "human":
            self.render()
        return observations, reward_dict, term, trunc, infos

    def _raise_not_running(self, actions: dict):
        if self._ever_reset and actions:
            agent = next(iter(actions))
            raise ValueError(
                f"action for {agent} ({actions[agent]!r}), but the episode is over and every agent is "
                "done: call reset() before step()"
            )
        raise ValueError("the episode is over (or never started): call reset() before step()")

    def _action_batch(self, actions: dict) -> np.ndarray:
        """(1, N, 2) from {agent: action}: which agents act and the shape of each action, raising
        naming the agent; the values are checked once, by ``SwarmCore.validate_actions``."""
        agents = self.agents
        if len(actions) != len(agents) or not all(a in actions for a in agents):
            unknown = [a for a in actions if a not in self._index]
            if unknown:
                a = unknown[0]
                raise ValueError(
                    f"action for unknown agent {a!r} ({actions[a]!r}); agents: robot_0 .. "
                    f"robot_{len(self.possible_agents) - 1}"
                )
            missing = [a for a in agents if a not in actions]
            raise ValueError(f"missing actions for agent(s) {missing}; every live agent must act")
        try:
            batch = np.asarray([actions[a] for a in agents])
        except (TypeError, ValueError):  # ragged or not array-like: find the culprit below
            batch = None
        if batch is None or batch.shape != (len(agents), 2) or batch.dtype.kind not in "fiu":
            for agent in agents:
                action = actions[agent]
                a = np.asarray(action) if _array_like(action) else None
                if a is None or a.shape != (2,) or a.dtype.kind not in "fiu":
                    raise ValueError(
                        f"action for {agent} must be a numeric array of shape (2,), got {action!r}"
                    )
            raise ValueError(f"actions could not be stacked: {actions!r}")  # pragma: no cover
        return batch[None]  # values (NaN, inf) and bounds: SwarmCore.validate_actions, the one check

    def state(self) -> np.ndarray:
        """The global state (positions, velocities, target pose, deformation, time).

        Raises:
            gymnasium.error.ResetNeeded: before the first ``reset()``.
        """
        self._require_reset("state")
        return self.core.state()[0]

    def _require_reset(self, what: str) -> None:
        if not self._ever_reset:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded(f"call reset() before {what}(): there is no episode yet")

    def render(self):
        """An (H, W, 3) uint8 frame (``rgb_array``) or a window (``human``; needs a display).

        Raises:
            gymnasium.error.ResetNeeded: before the first ``reset()``.
            RuntimeError: ``human`` mode without a display.
        """
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        self._require_reset("render")
        if self._renderer is None:
            from swarm_env.render import Renderer

            self._renderer = Renderer(self.core.world, 0, sensing_radius=None)
            self._renderer.record()
        return self._renderer.frame(self.render_mode, fps=self.metadata["render_fps"])  # human: real time

    def __getstate__(self) -> dict:
        """Pickle and deepcopy without the renderer (it holds pygame surfaces and modules): a
        copy builds its own on its first ``render()``, starting its trails from there."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ---------------------------------------------------------------- inspection
    @property
    def positions(self) -> np.ndarray:
        """(N, 2) float64 robot positions, world frame, metres (a copy)."""
        return self.core.world.positions[0].copy()

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) float64 robot velocities, world frame, m/s (a copy)."""
        return self.core.world.velocities[0].copy()

    def target_contour(self) -> np.ndarray:
        """(K, 2) the target contour samples now: moved and deformed, world frame."""
        return self.core.world.contour_points[0].copy()

    def target_vertices(self) -> np.ndarray:
        """(M, 2) the target polygon's vertices now (moved and deformed), world frame."""
        return self.core.world.target_vertices(0)

    def metrics(self) -> dict:
        """The episode's metrics so far (see ``swarm_env.metrics``)."""
        return self.core.metrics.summary(0)

    def target(self) -> dict:
        """This episode's target: {"shape": name, "radius": circumradius in m} (drawn at reset
        with ``shape_choices`` / ``radius_range``)."""
        return self.core.target(0)

    @property
    def observation_layout(self):
        """Named slices of the observation vector (``swarm_env.observations.ObservationLayout``)."""
        return self.core.layout

    @property
    def scenario(self):
        return self.config.scenario


def _array_like(x) -> bool:
    try:
        np.asarray(x)
    except (TypeError, ValueError):
        return False
    return True
