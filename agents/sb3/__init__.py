"""The Stable-Baselines3 backend, split by job.

| module                   | what it holds                                                       |
|--------------------------|---------------------------------------------------------------------|
| ``agents.sb3.vecenv``    | ``SwarmVecEnv``: the batched swarm as an SB3 VecEnv (one slot a robot) |
| ``agents.sb3.callbacks`` | episode metrics, evaluations, checkpoint sets, the wall-clock limit |
| ``agents.sb3.resume``    | the newest checkpoint set that loads completely                     |
| ``agents.sb3.train``     | ``TrainArgs`` (``RunArgs`` + SB3's options) and ``train``: PPO / SAC |
| ``agents.sb3.backend``   | ``BACKEND``, the ``agents.runs.backend.Backend`` object             |

``from agents.sb3 import SwarmVecEnv`` keeps working; the names are imported on first use so
that ``agents.sb3.backend`` (and ``swarm-env train --help``) needs no SB3.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["SwarmVecEnv", "TrainArgs", "train"]

_LAZY = {"SwarmVecEnv": "agents.sb3.vecenv", "TrainArgs": "agents.sb3.train", "train": "agents.sb3.train"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'agents.sb3' has no attribute {name!r}")
