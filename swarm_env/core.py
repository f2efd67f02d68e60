"""The batched environment core: E worlds stepped at once, arrays in and out.

One implementation of observations, rewards, episode end and metrics, shared by the PettingZoo
env (E = 1, ``swarm_env.env``) and the vector env (E > 1, ``swarm_env.vector``). The step
order is written out once, in ``SwarmCore.step``:

1. validate the actions (E, N, 2); bound them to the action space [-1, 1];
2. force: u = a m a_max, or with ``residual`` u = u_controller + s a m a_max (s the residual
   scale, u_controller the paper's controller at the current state);
3. ``World.step(u)`` (actuator and speed limits, target motion, transitions, contour);
4. the step view (``swarm_env.step.StepView``), once: inside flags, nearest contour points and
   signed distances, the pairs (``neighbours.step_pairs``: dense, or the cell list above
   ``neighbours.DENSE_MAX_ROBOTS``), obstacle contacts, the controller force at the new state;
5. observations, rewards, termination (convergence) and truncation (horizon), metrics, all
   read from the view.

``SwarmCore.reset`` draws each world's target (with ``shape_choices`` / ``radius_range``: a
shape, then a radius, from the world's own Generator) and then its start from the scenario's
layout; ``SwarmCore.set_state`` starts episodes from given positions and velocities (hand-built
states for tests and analyses) and keeps each world's current target.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarm_env import budget, contour_field, geometry, membership, neighbours, terms
from swarm_env.catalogue import make_scenario
from swarm_env.controller import potential_field_force
from swarm_env.forces import ForceParams, limit_norm
from swarm_env.metrics import MetricsTracker
from swarm_env.neighbours import PairView
from swarm_env.observations import ObservationConfig, ObservationLayout, observe
from swarm_env.rewards import RewardWeights, reward_terms, total_reward
from swarm_env.safety import SAFETY_OPTION_NAMES, SafetyConfig, SafetyFilter
from swarm_env.scenarios import Scenario, UnknownOverrideError
from swarm_env.step import StepView
from swarm_env.validation import NonFiniteStateError, check_int, check_number
from swarm_env.world import RobotParams, World, WorldConfig

__all__ = ["EnvConfig", "SwarmCore", "make_config", "observation_size", "ENV_OPTION_NAMES"]


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an environment: the scenario and the RL-facing options.

    Attributes:
        scenario: the physics and task (see ``swarm_env.scenarios``).
        observation: neighbour/obstacle counts, sensing radius, distance scale.
        rewards: reward weights.
        residual: if True the action is a correction added to the paper's controller.
        residual_scale: s, the correction's share of m a_max.
        converge_speed: robots slower than this (m/s) and all inside count as settled.
        settle_time: settled for this long (s) terminates the episode (static final targets).
        extra_observations: names of registered observation terms (``swarm_env.terms``),
            appended in this order after the built-in layout.
        extra_rewards: registered reward term name -> weight (>= 0), added to the reward.
        safety: the safety filter's options (``safety_filter``, ``safety_margin``,
            ``safety_gain``; ``swarm_env.safety``), off by default.
    """

    scenario: Scenario
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    rewards: RewardWeights = field(default_factory=RewardWeights)
    residual: bool = False
    residual_scale: float = 0.3
    converge_speed: float = 0.5
    settle_time: float = 5.0
    extra_observations: tuple[str, ...] = ()
    extra_rewards: tuple[tuple[str, float], ...] = ()
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.residual, (bool, np.bool_)):
            raise TypeError(f"residual must be True or False, got {self.residual!r}")
        for name in ("residual_scale", "converge_speed", "settle_time"):
            check_number(name, getattr(self, name))
        # normalised to tuples (the frozen config compares and hashes); unknown names raise
        extra_obs = self.extra_observations
        if isinstance(extra_obs, (str, bytes)) or not isinstance(extra_obs, (tuple, list, np.ndarray)):
            raise TypeError(
                f"extra_observations must be a list of observation term names (registered with "
                f"swarm_env.terms; [] for none), got {extra_obs!r}"[:300]
            )
        object.__setattr__(
            self, "extra_observations", tuple(terms.observation_term(n).name for n in extra_obs)
        )
        extra_rew = _reward_weights(self.extra_rewards)
        for name, weight in extra_rew.items():
            terms.reward_term(name)
            check_number(f"extra_rewards[{name!r}]", weight)
        object.__setattr__(self, "extra_rewards", tuple((n, float(w)) for n, w in extra_rew.items()))

    @property
    def sensing_radius(self) -> float:
        r = self.observation.sensing_radius
        return float(self.scenario.params.R_s if r is None else r)

    @property
    def distance_scale(self) -> float | None:
        """D (m): ``distance_scale``, else the scenario's radius; None when the target is drawn
        per episode and no ``distance_scale`` is given (then D is each world's own drawn
        circumradius, ``SwarmCore.distance_scale``)."""
        d = self.observation.distance_scale
        if d is None and self.scenario.randomises_target:
            return None
        return float(self.scenario.radius if d is None else d)


def _reward_weights(value: object) -> Mapping:
    """``extra_rewards`` as a mapping name -> weight: a dict, or (name, weight) pairs."""
    if isinstance(value, Mapping):
        return value
    pairs = value if isinstance(value, (tuple, list)) else None
    if pairs is None or not all(
        isinstance(p, (tuple, list)) and len(p) == 2 and isinstance(p[0], str) for p in pairs
    ):
        raise TypeError(
            f"extra_rewards must be a dict of reward term name -> weight (e.g. {{'my_term': 0.5}}, registered with swarm_env.terms), got "
            f"{value!r}"[:300]
        )
    return dict(pairs)


_OBS_FIELDS = tuple(f.name for f in dataclasses.fields(ObservationConfig))
ENV_OPTION_NAMES = (
    "reward_weights",
    "residual",
    "residual_scale",
    "converge_speed",
    "settle_time",
    "extra_observations",
    "extra_rewards",
    *_OBS_FIELDS,
    *SAFETY_OPTION_NAMES,
)


def observation_size(config: EnvConfig) -> int:
    """D, the features per robot: the built-in layout's, then the extra observation terms'."""
    obs = config.observation
    extra = sum(terms.observation_term(n).size for n in config.extra_observations)
    return ObservationLayout(obs.num_neighbours, obs.num_obstacle_points).size + extra


def make_config(scenario: str | Scenario | EnvConfig = "convergence", **kwargs) -> EnvConfig:
    """Build an EnvConfig from a scenario name (or Scenario) and keyword options.

    Keywords are the env options (``reward_weights`` dict, ``residual``, ``residual_scale``,
    ``converge_speed``, ``settle_time``, ``num_neighbours``, ``num_obstacle_points``,
    ``sensing_radius``, ``distance_scale``, ``safety_filter``, ``safety_margin``,
    ``safety_gain``) and any scenario override (num_robots, shape,
    radius, obstacles, horizon, max_cycles, dt, force parameters, attraction, obstacle,
    repulsion, ...). Unknown names raise ``UnknownOverrideError`` (a ValueError) listing the
    valid ones.
    """
    if isinstance(scenario, EnvConfig):
        if kwargs:
            raise ValueError(f"pass either an EnvConfig or keyword options, not both: {sorted(kwargs)}")
        return scenario
    env_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in ENV_OPTION_NAMES}
    try:
        sc = make_scenario(scenario, **kwargs)
    except UnknownOverrideError as err:
        raise UnknownOverrideError(err.unknown, [*err.valid, *ENV_OPTION_NAMES], "keyword argument") from None
    obs = ObservationConfig(**{k: env_kwargs.pop(k) for k in list(env_kwargs) if k in _OBS_FIELDS})
    rewards = RewardWeights.from_dict(env_kwargs.pop("reward_weights", None))
    safety = SafetyConfig.from_options({k: env_kwargs.pop(k) for k in SAFETY_OPTION_NAMES if k in env_kwargs})
    return EnvConfig(scenario=sc, observation=obs, rewards=rewards, safety=safety, **env_kwargs)


def check_budget(
    config: EnvConfig,
    wc: WorldConfig,
    num_worlds: int,
    *,
    metric_window: int,
    dense_pairs: bool | None = None,
) -> None:
    """Refuse, before anything is allocated, a configuration whose arrays exceed
    ``validation.MAX_BYTES`` or whose step is estimated at more than
    ``budget.MAX_STEP_SECONDS`` of CPU per world (``swarm_env.budget``: the one work and memory
    model, which names the option driving the largest part), or whose grid tables take more
    than ``contour_field.MAX_BUILD_WORK`` node-sample pairs to build. ``dense_pairs`` is
    ignored (the model chooses the pair path as ``neighbours`` does)."""
    budget.check(
        budget.estimate(
            config, wc, num_worlds, metric_window=metric_window, observation_size=observation_size(config)
        )
    )
    if config.scenario.variants.contour_forces == "grid":
        assert wc.num_contour_points is not None  # WorldConfig fills the default in
        contour_field.check_build(config.scenario.variants.grid_resolution, wc.num_contour_points)


_F32_MAX = float(np.finfo(np.float32).max)


def _same(a: object, b: object) -> bool:
    """Equal values, element by element for arrays and (nested) tuples of them."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        try:
            return bool(np.array_equal(np.asarray(a), np.asarray(b)))
        except (TypeError, ValueError):
            return False
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _differences(current: Any, base: Any, skip: tuple[str, ...] = ()) -> list[str]:
    """``name=value`` of the dataclass fields of ``current`` that differ from ``base``'s, nested
    configurations (ForceParams, RobotParams, ...) by their own fields' (flat) names."""
    out = []
    for f in dataclasses.fields(current):
        if f.name in skip or f.name in ("name", "description"):
            continue
        a, b = getattr(current, f.name), getattr(base, f.name)
        if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b) and type(a) is type(b):
            out += _differences(a, b)
        elif not _same(a, b):
            text = repr(a)
            out.append(f"{f.name}={text if len(text) <= 60 else text[:57] + '...'}")
    return out


class SwarmCore:
    """E worlds of one scenario with observations, rewards, episode end and metrics.

    No auto-reset here: ``step`` returns terminated/truncated flags and the caller decides
    (the PettingZoo env stops; the vector env resets the finished worlds).

    The current state's joint quantities are one read-only ``StepView`` (``core.view``),
    built once per step (and at reset / set_state) and read, never written, by observations,
    rewards, termination, metrics and the extension terms. The read-only properties
    ``nearest_contour``, ``signed_distance``, ``obstacle_contact``, ``controller_force``,
    ``controller_action``, ``pairs`` (``neighbours.PairView``), ``collision_counts``,
    ``pair_distances`` and ``collision_pairs`` read it. Above ``neighbours.DENSE_MAX_ROBOTS``
    robots the pairs come from the cell list, without any (E, N, N) array (``pair_distances``
    and ``collision_pairs`` are then built when read: O(N^2) memory, for moderate N only);
    observations, rewards and metrics are the same numbers either way.
    """

    def __init__(self, config: EnvConfig, num_worlds: int = 1) -> None:
        self.config = config
        sc = config.scenario
        self.scenario = sc
        num_worlds = check_int("num_worlds", num_worlds)
        wc = sc.world_config()
        assert wc.num_contour_points is not None  # WorldConfig fills the default in
        window = int(np.ceil(50.0 / sc.dt)) + 2  # the metrics' tail ring buffer (MetricsTracker)
        check_budget(config, wc, num_worlds, metric_window=window)
        self.world = World(wc, num_worlds)
        self.num_worlds = self.world.num_worlds
        self.num_robots = sc.num_robots
        self.layout = ObservationLayout(
            config.observation.num_neighbours, config.observation.num_obstacle_points
        )
        self._extra_observations = [terms.observation_term(n) for n in config.extra_observations]
        self._extra_rewards = [(terms.reward_term(n), w) for n, w in config.extra_rewards]
        self.observation_size = observation_size(config)
        self.state_size = 4 * self.num_robots + 8
        robot = sc.robot
        self.max_force = robot.max_force
        self.collision_distance = robot.collision_distance
        self.max_cycles = sc.max_cycles
        self.variants = sc.variants
        self.rngs: list[np.random.Generator | None] = [None] * self.num_worlds
        self.steps = np.zeros(self.num_worlds, dtype=np.int64)
        self._settled_for = np.zeros(self.num_worlds)
        self.metrics = MetricsTracker(
            self.num_worlds,
            self.num_robots,
            sc.horizon,
            dt=sc.dt,
            sensing_radius=self.config.sensing_radius,
            filter_metrics=config.safety.safety_filter,
        )
        self.safety_filter = SafetyFilter.for_core(self) if config.safety.safety_filter else None
        self._view: StepView | None = None  # built at reset / set_state, or when first read
        self._last_schedule_time = float(self.world.shape_times[-1])
        # robots that fail or join, swarm sizes (swarm_env.membership): per slot, when it joins
        # and when it fails, drawn at reset; everything else is derived from these and the time
        self.membership = sc.membership()
        self.join_at = np.zeros((self.num_worlds, self.num_robots))
        self.fail_at = np.full((self.num_worlds, self.num_robots), np.inf)
        self.world_sizes = np.full(self.num_worlds, self.num_robots, dtype=np.int64)
        self.shape_labels = sc.shape_labels()  # names of the world's shape table
        if sc.radius_range is not None:  # before any reset: the first choice, mid-range
            lo, hi = sc.radius_range
            # not World.reset: the N robots all at the origin would be N^2 / 2 contact pairs
            self.world.set_scales(
                np.full(self.num_worlds, 0.5 * (lo + hi) / self.world.shape_circumradius[0])
            )

    # ---------------------------------------------------------------- episode control
    def reset(self, worlds: np.ndarray | None = None, seeds: list[int | None] | None = None) -> np.ndarray:
        """Reset the given worlds (default all); world i's seed is ``seeds[i]`` (None keeps its
        generator going, or draws fresh entropy the first time). Returns obs (E, N, D)."""
        idx = np.arange(self.num_worlds) if worlds is None else np.asarray(worlds, dtype=np.int64)
        if seeds is not None and len(seeds) != len(idx):
            raise ValueError(f"got {len(seeds)} seeds for {len(idx)} worlds")
        starts = []
        drawn = self.scenario.randomises_target  # else: the schedule's first shape, as given
        shapes = np.array(self.world.shape_index[idx]) if drawn else np.zeros(len(idx), dtype=np.int64)
        scales = np.array(self.world.shape_scale[idx]) if drawn else np.ones(len(idx))
        for j, e in enumerate(idx):
            seed = None if seeds is None else seeds[j]
            if seed is not None:
                self.rngs[e] = np.random.default_rng(seed)
            elif self.rngs[e] is None:
                self.rngs[e] = np.random.default_rng()
            shapes[j], scales[j] = self._draw_target(self.rngs[e], shapes[j], scales[j])
            start_vertices = self._initial_vertices(shapes[j], scales[j])
            starts.append(self._draw_start(int(e), start_vertices))
        return self._start(np.stack(starts), None, idx, (shapes, scales) if drawn else None)

    def _draw_start(self, e: int, vertices: np.ndarray) -> np.ndarray:
        """World ``e``'s start positions (N, 2) and, with membership options, its size, join
        and failure times (``swarm_env.membership``: size, then layout, then the schedule)."""
        rng, ms = self.rngs[e], self.membership
        assert rng is not None
        if not ms.active:
            return self.scenario.initial_positions(rng, vertices)
        n = self.num_robots if not ms.sizes else int(ms.sizes[int(rng.integers(len(ms.sizes)))])
        pos = self.scenario.layout.sample(rng, n, vertices)
        self.world_sizes[e] = n
        self.join_at[e], self.fail_at[e] = membership.draw_schedule(ms, n, rng)
        # the padding slots sit on the world's robots (finite, in range); absent, they meet nothing
        return pos[np.arange(self.num_robots) % n]

    def _draw_target(self, rng: np.random.Generator, shape: int, scale: float) -> tuple[int, float]:
        """One world's target for its next episode: (index into the shape table, scale).

        With ``shape_choices`` a shape uniformly from them, then with ``radius_range`` a
        circumradius uniformly in [lo, hi] (the scale brings the shape's largest vertex
        distance from the target frame's origin, ``shapes.circumradius``, to it); without
        either, nothing is drawn and the fixed target is kept.
        """
        sc = self.scenario
        if sc.shape_choices is not None:
            shape = int(rng.integers(len(sc.shape_choices)))
        if sc.radius_range is not None:
            lo, hi = sc.radius_range
            scale = float(rng.uniform(lo, hi)) / float(self.world.shape_circumradius[shape])
        return shape, scale

    def set_state(
        self,
        positions: np.ndarray,
        velocities: np.ndarray | None = None,
        worlds: np.ndarray | None = None,
    ) -> np.ndarray:
        """Start a new episode of the given worlds (default all) from chosen robot states.

        Like ``reset`` but with the start given instead of drawn: time, step count, target pose,
        contour deformation and metrics restart at t = 0. The worlds' Generators are untouched,
        and each world keeps its current target (with ``shape_choices`` / ``radius_range``: the
        one drawn at its last ``reset``; before any reset the first choice at mid-range).

        Args:
            positions: (len(worlds), N, 2) world-frame positions (m).
            velocities: same shape (m/s), default zero.
            worlds: indices of the worlds (default all).

        Returns:
            obs (E, N, D) float32 of every world.

        Raises:
            ValueError: wrong shapes or non-finite values (from ``World.reset``).
        """
        idx = np.arange(self.num_worlds) if worlds is None else np.asarray(worlds, dtype=np.int64)
        return self._start(positions, velocities, idx, None)

    def _start(self, positions, velocities, idx: np.ndarray, targets) -> np.ndarray:
        shapes, scales = (None, None) if targets is None else targets
        self.world.reset(positions, velocities, worlds=idx, shapes=shapes, scales=scales)
        self._update_membership()
        self.steps[idx] = 0
        self._settled_for[idx] = 0.0
        self._compute_joint()
        self._check_finite()
        self.metrics.reset(idx)
        self.metrics.observe_start(idx, self.view)
        self._observe_contacts(0.0, idx)
        obs = self.observations()
        self._check_finite(obs=obs)
        return obs

    def _initial_vertices(self, shape: int = 0, scale: float = 1.0) -> np.ndarray:
        """(M, 2) world-frame vertices at t = 0 (for the layout) of the shape table's entry
        ``shape`` scaled by ``scale`` (entry 0 is the first scheduled shape)."""
        w = self.world
        m = int(w.shape_vertex_counts[shape])
        origin, theta, _ = self.scenario.motion.pose(np.zeros(1))
        return geometry.pose_to_world(w.shape_vertices[shape][:m] * scale, origin, theta)[0]

    # ---------------------------------------------------------------- the target per world
    @property
    def distance_scale(self) -> np.ndarray:
        """D (E,) metres per world: ``distance_scale`` if given, else the scenario's radius, or
        with a target drawn per episode each world's own circumradius (scale-free observations)."""
        d = self.config.distance_scale
        if d is None:
            return self.world.radius.copy()
        return np.full(self.num_worlds, d)

    @property
    def shape_names(self) -> list[str]:
        """Each world's current shape by name (registered name or "custom_<j>"), E entries."""
        return [self.shape_labels[int(s)] for s in self.world.shape_index]

    def target(self, world: int = 0) -> dict[str, str | float]:
        """World ``world``'s current target: {"shape": name, "radius": circumradius (m)}."""
        return {
            "shape": self.shape_labels[int(self.world.shape_index[world])],
            "radius": float(self.world.radius[world]),
        }

    def validate_actions(self, actions: np.ndarray) -> np.ndarray:
        """(E, N, 2) float64 actions bounded to [-1, 1]; wrong shape, dtype or NaN/inf raise."""
        a = np.asarray(actions)
        expected = (self.num_worlds, self.num_robots, 2)
        if a.shape != expected:
            raise ValueError(f"actions must have shape {expected}, got {a.shape}")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"actions must be numeric, got dtype {a.dtype}")
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            e, n, _ = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(f"action of robot_{n} (world {e}) is not finite: {a[e, n].tolist()}")
        return np.clip(a, -1.0, 1.0)  # the action space's own bounds

    def applied_force(self, actions: np.ndarray) -> np.ndarray:
        """The force command for actions in [-1, 1] (before the world's actuator limit).

        With ``residual`` the correction is added to the controller's force *after* its
        actuator limit (what the robot would apply): outside the shape the raw sum of eq. 8 or
        45 is tens of times m a_max, and a correction added before the limit would vanish in it.
        """
        if self.config.residual:
            # limit_norm is idempotent, so a zero correction is bit for bit the controller's
            base = limit_norm(self.controller_force, self.max_force)
            return base + self.config.residual_scale * actions * self.max_force
        return actions * self.max_force

    # ---------------------------------------------------------------- membership
    @property
    def alive(self) -> np.ndarray:
        """(E, N) bool: the robots that act now (``swarm_env.membership``; all True without
        failures, joiners or ``num_robots_choices``)."""
        return self.world.alive.copy()

    @property
    def present(self) -> np.ndarray:
        """(E, N) bool: the bodies in the world now (alive, or failed with failure_mode "stop")."""
        return self.world.present.copy()

    def _update_membership(self) -> bool:
        """Set the world's masks for its current time; True when they changed."""
        if not self.membership.active:
            return False
        alive, present = membership.masks_at(
            self.world.time, self.join_at, self.fail_at, self.membership.failure_mode
        )
        w = self.world
        if np.array_equal(alive, w.alive) and np.array_equal(present, w.present):
            return False
        w.set_membership(alive, present)
        return True

    def filter_force(self, u: np.ndarray) -> np.ndarray:
        """The force command through the safety filter (``swarm_env.safety``) with
        ``safety_filter=True``, its intervention counted in the metrics; ``u`` itself when off."""
        if self.safety_filter is None:
            return u
        view = self.view
        filtered, stats = self.safety_filter.filter(view.positions, view.velocities, u, view.pairs)
        self.metrics.observe_filter(stats)
        return filtered

    def _observe_contacts(self, dt: float, worlds: np.ndarray | None = None) -> None:
        """Hand the world's contact state (issue 17's harm metrics) to the tracker."""
        w = self.world
        sel = slice(None) if worlds is None else worlds
        self.metrics.observe_contacts(
            touching=w.robot_touching[sel],
            obstacle_touching=self.obstacle_contact[sel],
            robot_penetration=w.robot_penetration[sel],
            obstacle_penetration=w.obstacle_penetration[sel],
            dt=dt,
            worlds=worlds,
        )

    def step(self, actions: np.ndarray):
        """Advance every world one step. Returns obs (E, N, D) float32, rewards (E, N) float64,
        terminated (E,), truncated (E,) bool and an info dict of arrays (``reward_terms``:
        name -> (E, N); ``applied_force``: (E, N, 2) after the actuator limit)."""
        a = self.validate_actions(actions)
        acted = self.world.alive.copy() if self.world.masked else None  # who acts in this step
        if acted is not None:
            a = a * acted[..., None]  # a slot that is not alive applies nothing
            u = self.filter_force(self.applied_force(a) * acted[..., None]) * acted[..., None]
        else:
            u = self.filter_force(self.applied_force(a))
        u_applied = limit_norm(u, self.max_force)  # what the world's actuator limit applies
        before_pos = self.world.positions
        outside_before = np.maximum(self.signed_distance, 0.0)
        self.world.step(u)
        self.steps += 1
        if self._update_membership() and acted is None:
            acted = np.ones((self.num_worlds, self.num_robots), dtype=bool)
        self._compute_joint()
        reward_parts = reward_terms(
            outside_distance_before=outside_before,
            outside_distance_after=np.maximum(self.signed_distance, 0.0),
            inside=self.view.inside,
            collisions_per_robot=self.collision_counts,
            obstacle_contact=self.obstacle_contact,
            applied_force=u_applied,
            max_force=self.max_force,
            weights=self.config.rewards,
            actions=a,
            alive=None if acted is None else self.world.alive,
        )
        terminated = self._converged()
        if acted is not None:  # a world whose robots have all failed is over
            terminated |= ~self.world.alive.any(axis=-1)
        truncated = (self.steps >= self.max_cycles) & ~terminated
        self.metrics.update(
            self.view, self.world.positions - before_pos, u_applied, self.max_force, terminated
        )
        self._observe_contacts(self.world.config.dt)
        for term, weight in self._extra_rewards:  # user terms (swarm_env.terms), after the built-in ones
            reward_parts[term.name] = weight * terms.evaluate_reward_term(term, self.view)
        if acted is not None:  # only the robots that acted in this step are rewarded for it
            reward_parts = {k: np.where(acted, v, 0.0) for k, v in reward_parts.items()}
        info = {"reward_terms": reward_parts, "applied_force": u_applied, "alive": self.alive}
        rewards = total_reward(reward_parts)
        obs = self.observations()
        self._check_finite(rewards, obs)
        return obs, rewards, terminated, truncated, info

    def _check_finite(self, rewards: np.ndarray | None = None, obs: np.ndarray | None = None) -> None:
        """Raise NonFiniteStateError naming the options that differ from the scenario's if a
        world's state, controller force, observation, ``state()`` or reward is NaN or infinite
        (the ranges of ``swarm_env.validation`` are chosen so that this does not happen; it is
        the net under them)."""
        w = self.world
        # |x| <= bound is False for NaN and inf: one reduction checks each array finite and
        # within float32 once scaled as state() scales it (positions / D, velocities / v_max)
        D, v_max = self.distance_scale, self.scenario.robot.v_max
        parts = {
            "positions": np.abs(w.positions).max(axis=(1, 2)) <= _F32_MAX * D,
            "velocities": np.abs(w.velocities).max(axis=(1, 2)) <= _F32_MAX * v_max,
            "state()": np.isfinite(w.origin / D[:, None]).all(axis=1)
            & np.isfinite(w.theta + w.time + w.compression)
            & np.isfinite(w.target_velocity).all(axis=1),
        }
        view = self._view
        if view is not None and view.controller_computed:  # not computed: nothing to check
            parts["controller force"] = np.isfinite(view.controller_force).all(axis=(1, 2))
        if obs is not None:
            parts["observations"] = np.isfinite(obs).all(axis=(1, 2))
        if rewards is not None:
            parts["rewards"] = np.isfinite(rewards).all(axis=1)
        ok = np.logical_and.reduce(list(parts.values()))
        if ok.all():
            return
        raise NonFiniteStateError(
            f"the state of world(s) {np.flatnonzero(~ok).tolist()[:10]} became non-finite at step "
            f"{int(self.steps.max())} ({', '.join(k for k, v in parts.items() if not v.all())}): the "
            f"configuration overflows float64/float32; the options that differ from scenario "
            f"{self.scenario.name!r}: {self._non_default_parameters() or 'none'}"
        )

    def _non_default_parameters(self) -> str:
        """``name=value`` of every option (flat override names) that differs from the registered
        scenario of this name (else from the defaults) and from the env options' defaults."""
        from swarm_env.scenarios import SCENARIOS

        sc = self.scenario
        base = SCENARIOS.get(sc.name)
        out = _differences(sc, base) if base is not None else []
        if base is None:
            for current, default in ((sc.params, ForceParams()), (sc.robot, RobotParams())):
                out += _differences(current, default)
            out += [f"dt={sc.dt!r}", f"substeps={sc.substeps!r}", f"radius={sc.radius!r}"]
        out += _differences(self.config, EnvConfig(scenario=sc), skip=("scenario",))
        return ", ".join(out)

    def _converged(self) -> np.ndarray:
        cfg = self.config
        if not self.scenario.has_static_final_target:
            return np.zeros(self.num_worlds, dtype=bool)
        v = self.world.velocities  # zero for the robots that are not alive
        speed2 = (v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1]).max(axis=-1)
        inside = self.view.inside | ~self.world.alive  # every alive robot inside
        settled = inside.all(axis=-1) & (speed2 < cfg.converge_speed * cfg.converge_speed)
        settled &= self.world.time >= self._last_schedule_time
        self._settled_for = np.where(settled, self._settled_for + self.scenario.dt, 0.0)
        return settled & (self._settled_for >= cfg.settle_time - 1e-9)

    # ---------------------------------------------------------------- the step view
    def _compute_joint(self) -> None:
        """Every quantity of the current state that more than one consumer reads, once."""
        self._view = self._build_view(self.world)

    def _build_view(self, w: World) -> StepView:
        nearest, dist = geometry.nearest_on_contour(w.positions, w.contour_vertices)
        obs = self.config.observation
        masked = w.masked  # robots failed, not joined or padding: only alive ones act and count
        pairs = neighbours.step_pairs(
            w.positions,
            self.collision_distance,
            self.config.sensing_radius,
            obs.num_neighbours,
            members=w.present if masked else None,
        )
        inside = w.inside & w.alive if masked else w.inside
        return StepView(
            positions=w.positions,
            velocities=w.velocities,
            inside=inside,
            nearest_contour=nearest,
            signed_distance=np.where(w.inside, -dist, dist),
            obstacle_contact=w.obstacle_contact(),
            controller=self._controller_of(w, pairs, w.alive.copy() if masked else None),
            pairs=pairs,
            time=w.time,
            steps=self.steps.copy(),
            origin=w.origin,
            target_velocity=w.target_velocity,
            theta=w.theta,
            contour_vertices=w.contour_vertices,
            obstacle_points=w.obstacle_points,
            distance_scale=self.distance_scale,
            scenario=self.scenario,
            alive=w.alive.copy() if masked else None,
            present=w.present.copy() if masked else None,
        )

    def _controller_of(self, w: World, pairs: PairView, alive: np.ndarray | None = None):
        """The controller's (force, action) at the world's current state, as a function the
        view calls when something first reads it (the observation's ``controller`` slice, a
        residual action, a scripted policy, a term): a blind observation with a plain action
        never computes it. It computes from a snapshot of the state (``World.snapshot``), so
        the numbers are those of the state the view was built of, whenever it is read. Robots
        that are not ``alive`` (None: all are) get zero force."""
        snap, params, variants, max_force = w.snapshot(), self.scenario.params, self.variants, self.max_force

        def controller() -> tuple[np.ndarray, np.ndarray]:
            force = potential_field_force(snap, params, variants, pairs)
            if alive is not None:
                force = np.where(alive[..., None], force, 0.0)
            return force, limit_norm(force, max_force) / max_force

        return controller

    @property
    def view(self) -> StepView:
        """The current state as observations, metrics and terms read it (``StepView``)."""
        if self._view is None:  # read before the first reset / set_state
            self._compute_joint()
        assert self._view is not None
        return self._view

    @property
    def pairs(self) -> PairView:
        """The current robot pairs (``neighbours.PairView``)."""
        return self.view.pairs

    @property
    def dense_pairs(self) -> bool:
        """True when the pairs take the dense (E, N, N) path (N <= ``neighbours.DENSE_MAX_ROBOTS``)."""
        return self.view.pairs.method == "dense"

    @property
    def nearest_contour(self) -> np.ndarray:
        """(E, N, 2) the nearest point of the target contour (m)."""
        return self.view.nearest_contour

    @property
    def signed_distance(self) -> np.ndarray:
        """(E, N) distance to the target contour (m), negative inside."""
        return self.view.signed_distance

    @property
    def obstacle_contact(self) -> np.ndarray:
        """(E, N) bool: touching an obstacle or wall."""
        return self.view.obstacle_contact

    @property
    def controller_force(self) -> np.ndarray:
        """(E, N, 2) the paper's controller force (N), before the actuator limit."""
        return self.view.controller_force

    @property
    def controller_action(self) -> np.ndarray:
        """(E, N, 2) the controller's force after the actuator limit, over m a_max."""
        return self.view.controller_action

    @property
    def collision_counts(self) -> np.ndarray:
        """(E, N) int: robots closer than the collision distance to each."""
        return self.view.pairs.collision_counts

    @property
    def pair_distances(self) -> np.ndarray:
        """(E, N, N) pair distances, inf on the diagonal (built when read above the switch)."""
        return self.view.pair_distances

    @property
    def collision_pairs(self) -> np.ndarray:
        """(E, N, N) bool: pairs closer than the collision distance."""
        return self.view.pairs.collision_pairs()

    def observations(self) -> np.ndarray:
        """obs (E, N, D) float32 of the current state (see ``swarm_env.observations``), then
        the env's ``extra_observations`` terms (``swarm_env.terms``)."""
        view = self.view
        obs = observe(
            view,
            self.layout,
            self.config.sensing_radius,
            self.scenario.robot.v_max,
            controller=self.config.observation.observe_controller,  # False: the slice stays, empty
        )
        if self._extra_observations:
            extra = [
                terms.evaluate_observation_term(t, view).astype(np.float32) for t in self._extra_observations
            ]
            obs = np.concatenate([obs, *extra], axis=-1)  # user terms after the built-in layout
        if view.alive is not None:  # a slot that is not alive observes nothing
            obs *= view.alive[..., None]
        return obs

    def controller_actions(self) -> np.ndarray:
        """The paper's controller as actions in [-1, 1] (E, N, 2): its force after the
        actuator limit over m a_max (what the observation's ``controller`` slice holds)."""
        return self.controller_action.copy()

    def state(self) -> np.ndarray:
        """Global state (E, 4N + 8) float32: positions / D, velocities / v_max, target origin / D,
        cos and sin of its angle, its velocity / v_max, compression a, time / horizon."""
        w, D = self.world, self.distance_scale[:, None]
        E = self.num_worlds
        pos = w.positions if not w.masked else np.where(w.present[..., None], w.positions, 0.0)
        parts = [
            pos.reshape(E, -1) / D,
            w.velocities.reshape(E, -1) / self.scenario.robot.v_max,
            w.origin / D,
            np.stack([np.cos(w.theta), np.sin(w.theta)], -1),
            w.target_velocity / self.scenario.robot.v_max,
            w.compression[:, None],
            (w.time / self.scenario.horizon)[:, None],
        ]
        return np.concatenate(parts, axis=-1).astype(np.float32)
