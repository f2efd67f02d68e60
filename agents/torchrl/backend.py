"""``BACKEND``: MAPPO / IPPO on TorchRL (``agents.torchrl.train``) as an ``agents.runs.backend.Backend``.

Importing this module needs neither torch nor torchrl (``swarm-env train --help`` lists every
backend's options); training and loading import them when called.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.runs.checkpoints import TORCHRL_CHECKPOINTS, latest_checkpoint
from agents.runs.config import RunConfig

__all__ = ["BACKEND", "TorchRLBackend", "TORCHRL_CHECKPOINTS", "find_model"]


def find_model(path: Path, run_dir: Path) -> Path:
    """The model a path names: a file itself; a folder's model.pt, else its newest checkpoint."""
    path = Path(path)
    if path.is_file():
        return path
    if (path / "model.pt").exists():
        return path / "model.pt"
    found = latest_checkpoint(run_dir, TORCHRL_CHECKPOINTS)
    if found is None:
        raise FileNotFoundError(f"{path} holds neither model.pt nor checkpoints/torchrl_<t>_steps.pt")
    return found[0]


class TorchRLBackend:
    """MAPPO (centralised critic on the global state) and IPPO with a parameter-shared actor
    over the batched ``agents.torchrl.env.SwarmTorchRLEnv``."""

    name = "torchrl"
    requires = (("torch", "rl"), ("torchrl", "torchrl"), ("tensordict", "torchrl"))
    checkpoints = TORCHRL_CHECKPOINTS

    @property
    def args_type(self) -> type:
        from agents.torchrl.args import TorchRLTrainArgs

        return TorchRLTrainArgs

    def validate(self, args: Any) -> Any:
        from agents.torchrl.train import validate

        return validate(args)

    def train(self, args: Any, hooks: Any = None, *, locked: bool = False) -> Path:
        from agents.torchrl.train import train

        return train(args, hooks, locked=locked)

    def model_path(self, path: Path, run_dir: Path) -> Path:
        return find_model(Path(path), Path(run_dir))

    def load_policy(self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
        from swarm_env.extras import require

        require("torchrl", "torchrl", "loading a trained TorchRL policy")
        from agents.torchrl.algorithms import load_policy

        return load_policy(model_path, run_dir, config, device)


BACKEND = TorchRLBackend()
