"""Scripted policies: the paper's potential-field controller and two reference points.

Each policy works on the PettingZoo dict API (``policy(obs_dict) -> {agent: action}``) and
has SB3's ``predict(observation, state=None, episode_start=None, deterministic=True)`` for
arrays (D,), (B, D) or (E, N, D), so one evaluation path serves scripted, RL and residual
policies.

| policy                | action                                                              |
|-----------------------|---------------------------------------------------------------------|
| PotentialFieldPolicy  | the observation's ``controller`` slice: the paper's force F_a + F_r  |
|                       | + F_m + F_o for the env's variants, after the actuator limit, / m a_max |
|                       | (zero on a residual env, where the action is a correction to it)    |
| RandomPolicy          | uniform in [-1, 1]^2, from its own seeded Generator                 |
| ZeroPolicy            | zero force                                                          |

The variants are the env's own (kwargs attraction, repulsion, obstacle): the observation
already carries the controller force computed with them. ``VARIANTS`` names the three
combinations the evaluation CLI offers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["VARIANTS", "PotentialFieldPolicy", "RandomPolicy", "ZeroPolicy", "find_env_config"]

VARIANTS: dict[str, dict[str, str]] = {
    "basic": {"attraction": "basic", "obstacle": "basic", "repulsion": "paper"},  # eqs. 8, 40, 9
    "modified": {"attraction": "modified", "obstacle": "escape", "repulsion": "paper"},  # 45, 41, 9
    "field": {"attraction": "modified", "obstacle": "escape", "repulsion": "field"},  # ours
}


def find_env_config(env):
    """The ``EnvConfig`` behind a FormationEnv (or its AEC/wrapped forms), a SwarmVectorEnv or
    an ``agents.sb3.SwarmVecEnv``; raises TypeError naming the object otherwise."""
    seen = set()
    stack = [env]
    while stack:
        obj = stack.pop()
        if obj is None or id(obj) in seen:
            continue
        seen.add(id(obj))
        cfg = getattr(obj, "config", None)
        if cfg is not None and hasattr(cfg, "scenario") and hasattr(cfg, "residual"):
            return cfg
        for name in ("unwrapped", "core", "env", "venv", "vector_env", "par_env", "aec_env"):
            try:
                stack.append(getattr(obj, name, None))
            except Exception:  # noqa: BLE001 -- some wrappers raise on attribute access
                continue
    raise TypeError(
        f"cannot find a swarm_env configuration in {type(env).__name__}; pass a formation_v1 env, "
        "a SwarmVectorEnv or an agents.sb3.SwarmVecEnv"
    )


class _ArrayPolicy:
    """Shared dict/array plumbing; subclasses implement ``_act(obs (B, D)) -> (B, 2)``."""

    def __init__(self, env) -> None:
        self.config = find_env_config(env)
        from swarm_env.core import observation_size
        from swarm_env.observations import ObservationLayout

        obs_cfg = self.config.observation
        self.layout = ObservationLayout(obs_cfg.num_neighbours, obs_cfg.num_obstacle_points)
        self.size = observation_size(self.config)  # the layout, then any extra observation terms

    def _act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: actions with the observation's leading shape, and ``state`` (None)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation has {obs.shape[-1]} features, this env's layout has {self.size}")
        flat = obs.reshape(-1, self.size)
        actions = self._act(flat).astype(np.float32)
        return actions.reshape(obs.shape[:-1] + (2,)), state

    def __call__(self, observations: dict) -> dict:
        """PettingZoo dict API: {agent: obs} -> {agent: action (2,) float32}."""
        agents = list(observations)
        if not agents:
            return {}
        actions, _ = self.predict(np.stack([observations[a] for a in agents]))
        return {a: actions[i] for i, a in enumerate(agents)}


class PotentialFieldPolicy(_ArrayPolicy):
    """The paper's controller, decentralised: each robot applies the force in its observation.

    Args:
        env: the environment it will act in (its variants and residual setting are used).
    """

    def __init__(self, env) -> None:
        super().__init__(env)
        self.residual = bool(self.config.residual)
        self.variants = self.config.scenario.variants

    def _act(self, obs: np.ndarray) -> np.ndarray:
        if self.residual:  # the action is a correction: the controller alone is zero correction
            return np.zeros((len(obs), 2), dtype=np.float32)
        return obs[:, self.layout.controller]

    def __repr__(self) -> str:
        v = self.variants
        return (
            f"PotentialFieldPolicy(attraction={v.attraction}, repulsion={v.repulsion}, obstacle={v.obstacle})"
        )


class RandomPolicy(_ArrayPolicy):
    """Uniform random force commands in [-1, 1]^2 from a Generator seeded by ``seed``."""

    def __init__(self, env, seed: int | None = 0) -> None:
        super().__init__(env)
        self.rng = np.random.default_rng(seed)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(len(obs), 2))


class ZeroPolicy(_ArrayPolicy):
    """No force at all: the robots only coast to rest under friction."""

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((len(obs), 2))
