"""The checkpoints of an RLlib run folder: naming, finding the newest complete one, saving atomically.

    checkpoints/rllib_<t>_steps/      an ``Algorithm.save_to_path`` folder at t robot-steps

A checkpoint folder is written under a hidden temporary name in ``checkpoints/`` and renamed
into place when ``save_to_path`` has returned, so a final name always holds a complete
checkpoint (``rllib_checkpoint.json`` is the mark RLlib writes); a killed save leaves only a
hidden temporary folder, which the next ``--resume`` deletes. Ray-free (``agents.resolve``
uses it to find a run's model).
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Callable
from pathlib import Path

from agents.runs.checkpoints import RLLIB_CHECKPOINTS, find_checkpoints
from agents.runs.checkpoints import latest_checkpoint as _latest

__all__ = ["checkpoint_dir", "checkpoint_steps", "latest_checkpoint", "is_checkpoint", "atomic_save_dir"]

MARK = "rllib_checkpoint.json"


def checkpoint_dir(run: str | Path, steps: int) -> Path:
    """``run/checkpoints/rllib_<steps>_steps``."""
    return RLLIB_CHECKPOINTS.path(run, steps)


def is_checkpoint(path: str | Path) -> bool:
    """True for a complete Algorithm checkpoint folder."""
    path = Path(path)
    return path.is_dir() and (path / MARK).exists() and (path / "learner_group").is_dir()


def checkpoint_steps(run: str | Path) -> list[int]:
    """The steps of a run's complete checkpoints, newest first."""
    return [steps for steps, _ in find_checkpoints(run, RLLIB_CHECKPOINTS, is_checkpoint)]


def latest_checkpoint(run: str | Path) -> tuple[Path, int] | None:
    """The newest complete checkpoint of a run and its steps, or None (``agents.runs.checkpoints``)."""
    return _latest(run, RLLIB_CHECKPOINTS, is_checkpoint)


def atomic_save_dir(path: str | Path, save_fn: Callable[[Path], object]) -> Path:
    """``save_fn(tmp)`` writes a folder at a hidden temporary name next to ``path``; it then
    replaces ``path`` (an older folder of that name is removed first)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        save_fn(tmp)
        if path.exists():
            old = path.with_name(f".{path.name}.old-{secrets.token_hex(4)}")
            os.replace(path, old)
            shutil.rmtree(old, ignore_errors=True)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return path
