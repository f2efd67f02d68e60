"""Policies with SB3's ``predict`` interface, and the network settings used for training.

| name              | what it is                                                                  |
|-------------------|-----------------------------------------------------------------------------|
| ``SB3Policy``     | a trained SB3 model (+ its observation normalisation), batched over (..., D)|
| ``policy_kwargs`` | SB3 ``policy_kwargs`` for an algorithm, net size and initial action noise   |

Every ``predict(observation, state=None, episode_start=None, deterministic=True)`` accepts
observations of shape (D,), (N, D), (E * N, D) or (E, N, D) and returns actions of the same
leading shape with a trailing 2, and the (unused) state, as SB3's ``evaluate_policy`` expects.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SB3Policy", "policy_kwargs"]


def policy_kwargs(algo: str, net_arch: tuple[int, ...], log_std_init: float) -> dict[str, Any]:
    """SB3 ``policy_kwargs``: the same hidden layers for actor and critic, and the initial
    log standard deviation of the Gaussian policy (PPO) / of the squashed Gaussian (SAC).

    A residual policy starts near zero correction (SB3 initialises the action mean's layer
    with gain 0.01), so ``log_std_init`` sets how far exploration perturbs the controller at
    first: exp(-1) ~ 0.37 of ``residual_scale`` m a_max per robot."""
    arch = [int(h) for h in net_arch]
    if algo == "ppo":
        return {"net_arch": {"pi": arch, "vf": arch}, "log_std_init": float(log_std_init)}
    if algo == "sac":
        return {"net_arch": {"pi": arch, "qf": arch}, "log_std_init": float(log_std_init)}
    raise ValueError(f"unknown algo {algo!r}; choose 'ppo' or 'sac'")


def _flatten(observation: np.ndarray, space, expects: str, hint: str) -> tuple[np.ndarray, tuple[int, ...]]:
    """Observations (..., D) as rows (M, D) and the leading shape; D must be ``space``'s
    (the error names what ``expects`` it and ``hint`` says how to build the right env)."""
    obs = np.asarray(observation, dtype=np.float32)
    if obs.ndim == 0:
        raise ValueError(f"observation must have shape (..., D), got a scalar {observation!r}")
    expected = space.shape[0]
    if obs.shape[-1] != expected:
        raise ValueError(
            f"observation has {obs.shape[-1]} features per robot, {expects} expects {expected}; {hint}"
        )
    return obs.reshape(-1, obs.shape[-1]), obs.shape[:-1]


class SB3Policy:
    """A trained SB3 model as a batched policy.

    Args:
        model: a loaded SB3 algorithm (PPO, SAC, ...).
        obs_normalizer: a VecNormalize (without its venv) whose ``normalize_obs`` is applied
            first, or None (the observations are used as they are).
        env_kwargs: the env options the model was trained with (see
            ``agents.evaluate.policy_env_kwargs``); informational.
        scenario: the scenario name it was trained on; informational.
    """

    def __init__(
        self, model, obs_normalizer=None, env_kwargs: dict | None = None, scenario: str | None = None
    ):
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.env_kwargs = dict(env_kwargs or {})
        self.scenario = scenario
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions (..., 2) float32 in [-1, 1] for observations (..., D)."""
        obs, lead = _flatten(
            observation, self.observation_space, "the model", "build the env with policy_env_kwargs(path)"
        )
        if self.obs_normalizer is not None:
            obs = self.obs_normalizer.normalize_obs(obs).astype(np.float32)
        actions, _ = self.model.predict(obs, deterministic=deterministic)
        actions = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
        return actions.reshape(*lead, 2), state

    def __call__(self, observation):
        """Deterministic actions only: for an array (..., D) an array (..., 2); for a
        PettingZoo dict {agent: obs (D,)} a dict {agent: action (2,)}."""
        if isinstance(observation, dict):
            agents = list(observation)
            actions = self.predict(np.stack([observation[a] for a in agents]))[0]
            return {a: actions[j] for j, a in enumerate(agents)}
        return self.predict(observation)[0]
