"""``TorchRLTrainArgs``: a TorchRL run's arguments, the run layer's ``RunArgs`` plus MAPPO / IPPO's
own options. Needs neither torch nor torchrl (``swarm-env train --help`` lists every backend's
options without importing them)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from agents.runs.args import SEED_MAX, RunArgs

__all__ = ["TorchRLTrainArgs", "TorchRLOptions", "ALGOS", "CRITIC_INPUTS"]

ALGOS = ("mappo", "ippo")
CRITIC_INPUTS = ("state", "observations")


@dataclass
class TorchRLTrainArgs(RunArgs):
    """A TorchRL run: the shared ``RunArgs`` (``ent_coef``, ``net_arch``, ``log_std_init``, ...)
    and MAPPO / IPPO's own options below."""

    algo: str = field(default="mappo", metadata={"choices": ALGOS})
    """"mappo" (centralised critic on the global state) or "ippo" (per-robot critic on its observation)"""
    num_worlds: int = 8
    """E, worlds stepped together (world e gets seed + e)"""
    world_seed: int | None = None
    """seed the training worlds apart from ``seed``: world e starts from world_seed + e (default:
    the seed; a resumed run draws one from (seed, timesteps))"""
    n_steps: int = 128
    """env steps per world per rollout (a rollout holds n_steps * E * N robot-steps)"""
    minibatches: int = 4
    """minibatches per epoch (of whole world-steps: all robots of a world-step stay together)"""
    n_epochs: int = 5
    """passes over each rollout"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    clip_epsilon: float = 0.2
    """PPO's clip range"""
    vf_coef: float = 0.5
    """value loss coefficient"""
    max_grad_norm: float = 0.5
    """clip the gradient's global norm to this"""
    critic_input: str = field(default="state", metadata={"choices": CRITIC_INPUTS})
    """MAPPO only: "state" (the global state) or "observations" (all robots' observations)"""
    norm_reward: bool = True
    """scale rewards by a running estimate of the return's std (the SB3 backend's VecNormalize, clip 10)"""
    device: str = "cpu"
    """torch device"""
    verbose: int = 1
    """1: one line per rollout; 0: quiet"""

    backend_name: ClassVar[str] = "torchrl"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {list(ALGOS)}, got {self.algo!r}")
        if self.critic_input not in CRITIC_INPUTS:
            raise ValueError(f"critic_input must be one of {list(CRITIC_INPUTS)}, got {self.critic_input!r}")
        if self.algo == "ippo" and self.critic_input != "state":
            raise ValueError(
                f"critic_input={self.critic_input!r} applies to mappo only (ippo's critic is local)"
            )
        for name in ("num_worlds", "n_steps", "minibatches", "n_epochs"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("clip_epsilon", "max_grad_norm"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not float(self.vf_coef) >= 0:
            raise ValueError(f"vf_coef must be >= 0, got {self.vf_coef!r}")
        if not 0 <= float(self.gae_lambda) <= 1:
            raise ValueError(f"gae_lambda must be in [0, 1], got {self.gae_lambda!r}")
        if self.n_steps * self.num_worlds < self.minibatches:
            raise ValueError(
                f"minibatches={self.minibatches} exceeds the n_steps * num_worlds world-steps per rollout"
            )
        if self.world_seed is not None and not 0 <= int(self.world_seed) <= SEED_MAX - int(self.num_worlds):
            raise ValueError(
                f"world_seed must be an integer in [0, 2**32 - 1 - num_worlds], got {self.world_seed!r}"
            )

    @property
    def run_tag(self) -> str:
        return self.algo


#: the name the TorchRL trainer's options had before the run layer (the same dataclass)
TorchRLOptions = TorchRLTrainArgs
