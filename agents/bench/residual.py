"""The residual levers during training (see ``agents.bench.arms``): the residual scale's ramp,
the critic warm-up, and the zero-initialised action mean."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticPolicy

from agents.bench.arms import Arm

__all__ = ["ResidualLevers", "zero_action_mean", "set_residual_scale"]


def zero_action_mean(model) -> None:
    """Zero the last layer of the action mean, so the deterministic policy outputs exactly 0
    (with ``residual=True``: exactly the controller) until the first update."""
    net = model.policy.action_net
    net.weight.data.zero_()
    net.bias.data.zero_()


def _cores(vec) -> list:
    """The SwarmCores behind an ``agents.sb3.SwarmVecEnv`` (several with num_robots_choices)."""
    return [v.core for v in vec.venvs]


def set_residual_scale(vec, scale: float) -> None:
    """Set s on every core of ``vec`` (takes effect at the next step)."""
    for core in _cores(vec):
        core.config = dataclasses.replace(core.config, residual_scale=float(scale))


class ResidualLevers(BaseCallback):
    """Applies an arm's residual scale ramp and critic warm-up during ``model.learn``.

    Args:
        arm: the arm (its ``scale_ramp`` and ``critic_warmup``, in timesteps of training).
        vec: the ``SwarmVecEnv`` being trained on (unwrapped).
    """

    def __init__(self, arm: Arm, vec) -> None:
        super().__init__(verbose=0)
        self.arm, self.vec = arm, vec

    def _actor_parameters(self) -> Iterator[torch.nn.Parameter]:
        p = self.model.policy
        assert isinstance(p, ActorCriticPolicy), type(p)
        yield from p.mlp_extractor.policy_net.parameters()
        yield from p.action_net.parameters()
        yield p.log_std

    def _apply(self) -> None:
        t = self.model.num_timesteps
        if self.arm.residual and self.arm.scale_ramp is not None:
            set_residual_scale(self.vec, self.arm.scale_at(t))
        frozen = t < self.arm.critic_warmup
        for param in self._actor_parameters():
            param.requires_grad_(not frozen)

    def _on_training_start(self) -> None:
        self._apply()

    def _on_rollout_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        return True
