"""Checkpoint naming and the one finder, for every backend.

A checkpoint lives in ``<run>/checkpoints/`` under ``<prefix>_<timesteps><suffix>``: SB3's
``rl_model_<t>_steps.zip`` (plus its ``_vecnormalize_`` / ``_replay_buffer_`` files), RLlib's
``rllib_<t>_steps/`` folder, TorchRL's ``torchrl_<t>_steps.pt``. A backend names its checkpoints with a ``CheckpointNaming`` and
finds them with ``find_checkpoints`` / ``latest_checkpoint`` (``complete`` says whether a
candidate is whole, e.g. RLlib's marker file); nothing else globs a checkpoint folder.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "CheckpointNaming", "SB3_CHECKPOINTS", "RLLIB_CHECKPOINTS", "TORCHRL_CHECKPOINTS", "find_checkpoints",
    "latest_checkpoint",
]  # fmt: skip


@dataclass(frozen=True)
class CheckpointNaming:
    """``<prefix>_<timesteps><suffix>`` inside ``<run>/checkpoints``."""

    prefix: str
    suffix: str

    def name(self, steps: int) -> str:
        return f"{self.prefix}_{int(steps)}{self.suffix}"

    def path(self, run: str | Path, steps: int) -> Path:
        """``<run>/checkpoints/<prefix>_<steps><suffix>``."""
        return Path(run) / "checkpoints" / self.name(steps)

    def steps_of(self, name: str) -> int | None:
        """The timesteps in a checkpoint's file name, or None if the name is not one."""
        m = re.fullmatch(rf"{re.escape(self.prefix)}_(\d+){re.escape(self.suffix)}", name)
        return int(m.group(1)) if m else None


SB3_CHECKPOINTS = CheckpointNaming("rl_model", "_steps.zip")
RLLIB_CHECKPOINTS = CheckpointNaming("rllib", "_steps")
TORCHRL_CHECKPOINTS = CheckpointNaming("torchrl", "_steps.pt")


def find_checkpoints(
    run: str | Path,
    naming: CheckpointNaming = SB3_CHECKPOINTS,
    complete: Callable[[Path], bool] | None = None,
) -> list[tuple[int, Path]]:
    """The (timesteps, path) of a run's checkpoints, newest first; ``complete(path)`` (if
    given) drops the ones that are not whole. Temporary names (``.<name>.tmp-...``) never match."""
    found = []
    folder = Path(run) / "checkpoints"
    if not folder.is_dir():
        return []
    for p in folder.iterdir():
        steps = naming.steps_of(p.name)
        if steps is not None and (complete is None or complete(p)):
            found.append((steps, p))
    return sorted(found, reverse=True)


def latest_checkpoint(
    run: str | Path,
    naming: CheckpointNaming = SB3_CHECKPOINTS,
    complete: Callable[[Path], bool] | None = None,
) -> tuple[Path, int] | None:
    """The newest checkpoint of a run and its timesteps, or None."""
    found = find_checkpoints(run, naming, complete)
    return (found[0][1], found[0][0]) if found else None
