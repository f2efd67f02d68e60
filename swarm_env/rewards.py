"""Per-robot rewards, computed batched from quantities the env computes once per step.

| term        | formula (per robot i, per step)                                  | default weight |
|-------------|------------------------------------------------------------------|----------------|
| progress    | w * (d_i(t-1) - d_i(t)) / 1 m, d_i = max(signed distance, 0):    | 1.0            |
|             | potential-based shaping with Phi = -w d_i (gamma = 1); 0 inside  |                |
| inside      | w * n(l, p_i)                                                    | 0.1            |
| collision   | -w * #{j != i : ||p_i - p_j|| < collision distance}              | 1.0            |
| obstacle    | -w * [robot i inside or within its body radius of an obstacle    | 1.0            |
|             | or wall]                                                         |                |
| effort      | -w * ||a_i||^2, a_i the applied force / (m a_max) (in [0, 1])    | 0.01           |
| team        | w * (fraction of the robots of this world inside)                | 0.1            |
| residual_effort | -w * ||c_i||^2, c_i the agent's action in [-1, 1]^2: with        | 0.0            |
|             | ``residual=True`` the correction itself, not the applied force   |                |

The collision distance is the operational diameter d_t, or two body radii when d_t = 0.
With robots that fail or join (``swarm_env.membership``) only the robots that acted in a step
are rewarded for it (the others get 0 for every term) and ``team`` counts the alive robots.
The reward is the sum of the weighted terms; ``reward_terms`` returns each one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from swarm_env.validation import check_number

__all__ = ["RewardWeights", "reward_terms", "total_reward"]


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the module table). All must be finite and >= 0."""

    progress: float = 1.0
    inside: float = 0.1
    collision: float = 1.0
    obstacle: float = 1.0
    effort: float = 0.01
    team: float = 0.1
    residual_effort: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_number(f"reward weight {f.name}", getattr(self, f.name))

    @classmethod
    def from_dict(cls, weights: dict[str, float] | None) -> RewardWeights:
        """Defaults with ``weights`` overriding; unknown names raise ValueError listing the valid ones."""
        valid = [f.name for f in dataclasses.fields(cls)]
        if weights is not None and not isinstance(weights, Mapping):
            raise TypeError(
                f'reward_weights must be a dict of weights, e.g. {{"collision": 30}}, got {weights!r} '
                f"({type(weights).__name__}); valid names: {valid}"
            )
        weights = dict(weights or {})
        unknown = sorted(set(weights) - set(valid))
        if unknown:
            raise ValueError(f"unknown reward weight(s) {unknown}; valid: {valid}")
        return cls(**weights)


def reward_terms(
    *,
    outside_distance_before: np.ndarray,
    outside_distance_after: np.ndarray,
    inside: np.ndarray,
    collisions_per_robot: np.ndarray,
    obstacle_contact: np.ndarray,
    applied_force: np.ndarray,
    max_force: float,
    weights: RewardWeights,
    actions: np.ndarray | None = None,
    alive: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Each weighted term, (E, N) float64.

    Args:
        outside_distance_before, outside_distance_after: (E, N) max(signed distance, 0) in metres
            before and after the step.
        inside: (E, N) bool after the step.
        collisions_per_robot: (E, N) number of robots closer than the collision distance.
        obstacle_contact: (E, N) bool.
        applied_force: (E, N, 2) the force the robots applied (after the actuator limit), N.
        max_force: m a_max (N).
        weights: the weights.
        actions: (E, N, 2) the agents' actions in [-1, 1] (for ``residual_effort``; None: 0).
        alive: (E, N) bool, the robots alive after the step (``swarm_env.membership``): the
            team term is the fraction of *these* inside (None: every robot is).
    """
    w = weights
    sq = applied_force * applied_force
    a2 = (sq[..., 0] + sq[..., 1]) / (max_force * max_force)
    team = np.empty(inside.shape)
    count = inside.shape[-1] if alive is None else np.maximum(np.count_nonzero(alive, axis=-1), 1)
    team[:] = (w.team * (np.count_nonzero(inside, axis=-1) / count))[:, None]
    return {
        "progress": w.progress * (outside_distance_before - outside_distance_after),
        "inside": w.inside * inside,
        "collision": -w.collision * collisions_per_robot,
        "obstacle": -w.obstacle * obstacle_contact,
        "effort": -w.effort * a2,
        "team": team,
        "residual_effort": _residual_effort(w.residual_effort, actions, inside.shape),
    }


def _residual_effort(weight: float, actions: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    """-w ||c||^2 of the agents' own actions (the residual correction when residual=True)."""
    if actions is None or weight == 0.0:
        return np.zeros(shape)
    return -weight * (actions[..., 0] * actions[..., 0] + actions[..., 1] * actions[..., 1])


def total_reward(terms: dict[str, np.ndarray]) -> np.ndarray:
    """Sum of the weighted terms in table order, (E, N) float64 (a new array)."""
    it = iter(terms.values())
    total = np.array(next(it), dtype=np.float64)
    for term in it:
        total += term
    return total
