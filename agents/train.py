"""``python -m agents.train`` = ``swarm-env train``: every backend (``--backend sb3|rllib``).

The run layer is ``agents.runs`` (folder, config, checkpoints, resume, resolve); the SB3
backend is ``agents.sb3`` (``TrainArgs`` and ``train`` re-exported here for existing imports),
the RLlib backend ``agents.rllib``.
"""

from __future__ import annotations

from agents.runs.cli import main, split_backend
from agents.runs.folder import RunExistsError, clear_for_new_run
from agents.sb3.train import (
    RUN_ARTEFACTS,
    TrainArgs,
    env_kwargs,
    latest_checkpoint,
    parse_args,
    planned_timesteps,
    ppo_batch_size,
    train,
    validate,
)

__all__ = [
    "TrainArgs", "train", "main", "latest_checkpoint", "env_kwargs", "validate", "ppo_batch_size",
    "planned_timesteps", "RunExistsError", "RUN_ARTEFACTS", "split_backend", "clear_for_new_run", "parse_args",
]  # fmt: skip

if __name__ == "__main__":
    raise SystemExit(main())
