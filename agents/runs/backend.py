"""The training backend interface and the registry of backends.

A backend is a package (``agents/sb3/``, ``agents/rllib/``, ``agents/torchrl/``) whose
``backend`` module exposes ``BACKEND``, an object with:

    name: str                        "sb3" | "rllib" | ...
    args_type: type[RunArgs]         the backend's argument dataclass: ``RunArgs`` (what every
                                     backend shares) plus the backend's own options as fields
    requires: tuple[tuple[str, str], ...]   (module, pip extra) pairs it needs, checked first
    checkpoints: CheckpointNaming    how its checkpoints are named (``agents.runs.checkpoints``)
    def validate(args)               raise ValueError/TypeError for env options that cannot be built
    def train(args, hooks=None, *, locked=False) -> Path
                                     (hooks, locked: what FormationBench passes; sb3, torchrl)
                                     lock the run folder (``agents.runs.folder.RunFolder``), build
                                     from ``args``, learn ``args.timesteps`` (resuming if
                                     ``args.resume``), checkpoint, save; returns the run folder
    def model_path(path, run_dir) -> Path      the model a path names (a run folder: its final model)
    def load_policy(model_path, run_dir, config: RunConfig, device) -> Policy

A Policy is any object with SB3's ``predict(obs, state=None, episode_start=None,
deterministic=True)``: obs (N * E, D) float32 as ``agents.sb3.SwarmVecEnv`` gives it
(robot-major within a world, worlds concatenated), returning (actions (N * E, 2), state).

Adding a backend: write the package and one line in ``BACKEND_MODULES``.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Protocol

from agents.runs.args import RunArgs
from agents.runs.checkpoints import CheckpointNaming
from agents.runs.config import RunConfig

__all__ = ["Backend", "Policy", "BACKEND_MODULES", "backend_names", "get_backend"]

#: backend name -> the module holding its ``BACKEND`` object (imported on demand)
BACKEND_MODULES: dict[str, str] = {
    "sb3": "agents.sb3.backend", "rllib": "agents.rllib.backend", "torchrl": "agents.torchrl.backend",
}  # fmt: skip


class Policy(Protocol):
    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[Any, Any]: ...


class Backend(Protocol):
    name: str
    args_type: type[RunArgs]
    requires: tuple[tuple[str, str], ...]
    checkpoints: CheckpointNaming

    def validate(self, args: Any) -> Any: ...

    def train(self, args: Any) -> Path: ...

    def model_path(self, path: Path, run_dir: Path) -> Path: ...

    def load_policy(self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Policy: ...


def backend_names() -> tuple[str, ...]:
    return tuple(BACKEND_MODULES)


def get_backend(name: str) -> Backend:
    """The backend called ``name``; ValueError naming the known ones (and the nearest)."""
    if name not in BACKEND_MODULES:
        import difflib

        near = difflib.get_close_matches(str(name), list(BACKEND_MODULES), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown backend {name!r}{hint}; choose one of {', '.join(BACKEND_MODULES)}")
    backend: Backend = importlib.import_module(BACKEND_MODULES[name]).BACKEND
    return backend
