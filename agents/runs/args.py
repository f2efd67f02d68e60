"""The arguments every training backend shares (``RunArgs``); a backend's own options are a
dataclass deriving from it (``agents.sb3.TrainArgs``, ``agents.rllib.RLlibTrainArgs``), so a
run is built from one flat object and ``config.json`` stores the two parts apart
(``agents.runs.config.RunConfig``).

Every field has a docstring below it: ``swarm-env train --help`` is generated from them
(``agents.runs.cli.field_parser``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from agents.runs.trust import NET_ARCH, check_net_arch

__all__ = ["RunArgs", "shared_field_names", "own_field_names", "SEED_MAX", "RESIDUAL_SCALE"]


def _env_default(name: str) -> Any:
    """The default of an env option, where it is written once (``swarm_env.core.EnvConfig``)."""
    from swarm_env.core import EnvConfig

    return next(f.default for f in dataclasses.fields(EnvConfig) if f.name == name)


#: the correction's share of m a_max by default: the env's own default (one place)
RESIDUAL_SCALE: float = _env_default("residual_scale")

#: seeds go to numpy's SeedSequence, torch and the worlds: non-negative and below 2**32
SEED_MAX = 2**32 - 1


@dataclass
class RunArgs:
    """What every backend's training run depends on; written to ``config.json``."""

    scenario: str = "convergence"
    """the registered scenario to train on (see ``swarm_env.scenario_names()``)"""
    residual: bool = True
    """learn a correction on top of the paper's controller (False: learn the force from scratch)"""
    residual_scale: float = RESIDUAL_SCALE
    """the correction's share of m a_max (residual only; the env's default and range)"""
    timesteps: int = 1_000_000
    """total robot-steps to train for (a resumed run counts from its checkpoint)"""
    max_minutes: float | None = None
    """stop after this many minutes of training even if ``timesteps`` is not reached"""
    seed: int = 0
    """seeds Python, numpy, torch and the training worlds"""
    overrides: dict = field(default_factory=dict)
    """env options, e.g. {"radius": 50, "num_robots": 30, "max_cycles": 3000, "reward_weights": {...}}"""
    out: str | None = None
    """the run folder (default runs/<scenario>-<algo or backend>-<residual|scratch>-s<seed>)"""
    resume: bool = False
    """continue from the newest complete checkpoint in ``out``, keeping its timestep count"""
    overwrite: bool = False
    """replace the run already in ``out`` (without it, an existing run is an error unless --resume)"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    gamma: float = 0.99
    """discount factor"""
    ent_coef: float = 0.0
    """entropy bonus"""
    net_arch: tuple[int, ...] = NET_ARCH
    """hidden layers of the actor and of the critic"""
    log_std_init: float | None = None
    """initial log std of the Gaussian policy (default -1 for residual, 0 from scratch)"""
    checkpoint_freq: int = 500_000
    """save a checkpoint every this many robot-steps (0: only at the end)"""
    torch_threads: int = 1
    """torch.set_num_threads (1: the env and the learner share few cores better)"""

    #: the backend's name, the tag of the default run folder
    backend_name: ClassVar[str] = "run"

    def __post_init__(self) -> None:
        if not isinstance(self.overrides, dict):
            raise TypeError(f"overrides must be a dict of env options, got {type(self.overrides).__name__}")
        for name in ("timesteps", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if int(self.checkpoint_freq) < 0:
            raise ValueError(f"checkpoint_freq must be >= 0 (0 disables), got {self.checkpoint_freq!r}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or not 0 <= int(self.seed) <= SEED_MAX:
            raise ValueError(f"seed must be an integer in [0, 2**32 - 1], got {self.seed!r}")
        if not (math.isfinite(float(self.learning_rate)) and float(self.learning_rate) > 0):
            raise ValueError(f"learning_rate must be a finite number > 0, got {self.learning_rate!r}")
        if not 0.0 < float(self.gamma) <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma!r}")
        from swarm_env.validation import check_number

        self.residual_scale = check_number(
            "residual_scale", self.residual_scale, positive=True
        )  # the env's rule
        if self.resume and self.overwrite:
            raise ValueError("resume and overwrite exclude each other: continue the run or replace it")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"max_minutes must be > 0 or None, got {self.max_minutes!r}")
        self.net_arch = check_net_arch(tuple(self.net_arch))  # the bounds every loader applies

    @property
    def run_tag(self) -> str:
        """The middle of the default run folder's name (the algorithm or the backend)."""
        return self.backend_name

    @property
    def run_dir(self) -> Path:
        kind = "residual" if self.residual else "scratch"
        return Path(self.out or f"runs/{self.scenario}-{self.run_tag}-{kind}-s{self.seed}")

    @property
    def env_kwargs(self) -> dict:
        """The env options of the run: residual, residual_scale and the overrides."""
        return {
            "residual": bool(self.residual),
            "residual_scale": float(self.residual_scale),
            **self.overrides,
        }

    @property
    def initial_log_std(self) -> float:
        if self.log_std_init is not None:
            return float(self.log_std_init)
        return -1.0 if self.residual else 0.0

    def own_options(self) -> dict[str, Any]:
        """The backend's own options (the fields its dataclass adds to ``RunArgs``)."""
        return {name: getattr(self, name) for name in own_field_names(type(self))}


def shared_field_names() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(RunArgs))


def own_field_names(cls: type) -> tuple[str, ...]:
    """The fields ``cls`` adds to ``RunArgs``."""
    shared = set(shared_field_names())
    return tuple(f.name for f in dataclasses.fields(cls) if f.name not in shared)
