"""``BACKEND``: Ray RLlib's PPO (new API stack) as an ``agents.runs.backend.Backend``.

Importing this module needs no Ray; training and loading import it when called.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.runs.checkpoints import RLLIB_CHECKPOINTS
from agents.runs.config import RunConfig

__all__ = ["BACKEND", "RLlibBackend", "find_model"]


def find_model(path: Path, run_dir: Path) -> Path:
    """An RLlib run's model: the checkpoint folder given, else the run's newest complete one."""
    from agents.rllib.checkpoints import checkpoint_problem, latest_checkpoint  # Ray-free

    if path.resolve() != run_dir.resolve():
        problem = checkpoint_problem(path)
        if problem is None:
            return path
        raise FileNotFoundError(
            f"{path} is not a complete RLlib checkpoint (checkpoints/rllib_<t>_steps/): {problem}"
        )
    found = latest_checkpoint(run_dir)
    if found is None:
        raise FileNotFoundError(f"{run_dir} holds no complete RLlib checkpoint (checkpoints/rllib_<t>_steps/)")
    return found[0]


class RLlibBackend:
    """PPO with one shared policy over formation_v1 (or the core adapter), local or on a cluster."""

    name = "rllib"
    requires = (("ray.rllib", "ray"), ("torch", "ray"))
    checkpoints = RLLIB_CHECKPOINTS

    @property
    def args_type(self) -> type:
        from agents.rllib.train import RLlibTrainArgs

        return RLlibTrainArgs

    def validate(self, args: Any) -> Any:
        from agents.rllib.train import validate

        return validate(args)

    def train(self, args: Any) -> Path:
        from agents.rllib.train import train

        return train(args)

    def model_path(self, path: Path, run_dir: Path) -> Path:
        return find_model(Path(path), Path(run_dir))

    def load_policy(self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
        from swarm_env.extras import require

        require("ray.rllib", "ray", "loading a trained RLlib policy")
        from agents.rllib.policy import load

        return load(model_path, run_dir, config, device)


BACKEND = RLlibBackend()
