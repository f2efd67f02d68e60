"""``BACKEND``: Stable-Baselines3 (PPO, SAC) as an ``agents.runs.backend.Backend``.

Importing this module needs no SB3 (``swarm-env train --help`` lists every backend's options);
training and loading import it when called.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

from agents.runs.checkpoints import SB3_CHECKPOINTS, latest_checkpoint
from agents.runs.config import RunConfig

__all__ = ["BACKEND", "SB3Backend", "find_model", "load_policy"]


def find_model(path: Path, run_dir: Path) -> Path:
    """The model a path names: a file itself; a folder's model.zip, else its newest checkpoint."""
    if path.is_file():
        return path
    if (path / "model.zip").exists():
        return path / "model.zip"
    found = latest_checkpoint(run_dir, SB3_CHECKPOINTS)
    if found is None:
        raise FileNotFoundError(f"{path} holds neither model.zip nor checkpoints/rl_model_<t>_steps.zip")
    return found[0]


def _vecnormalize_for(model_path: Path, run_dir: Path) -> Path | None:
    """The VecNormalize statistics saved with ``model_path``: a checkpoint's own, else the run's."""
    from agents.sb3.callbacks import checkpoint_paths  # the one naming of a checkpoint set's files

    steps = SB3_CHECKPOINTS.steps_of(model_path.name)
    if model_path.parent.name == "checkpoints" and steps is not None:
        p = checkpoint_paths(model_path.parent, steps)["vecnormalize"]
        if p.exists():
            return p
    p = run_dir / "vecnormalize.pkl"
    return p if p.exists() else None


def load_policy(model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
    """An ``agents.policies.SB3Policy`` over the model at ``model_path`` (and the run's
    observation statistics when it normalised observations)."""
    from swarm_env.extras import require

    sb3 = require("stable_baselines3", "rl", "loading a trained SB3 policy")
    from agents.policies import SB3Policy

    name = config.options.get("algo", "ppo")
    algo = {"ppo": sb3.PPO, "sac": sb3.SAC}.get(name)
    if algo is None:
        raise ValueError(f"{run_dir}/config.json: the sb3 backend knows algo 'ppo' and 'sac', got {name!r}")
    model = algo.load(model_path, device=device)
    normalizer = None
    if config.options.get("norm_obs"):
        stats = _vecnormalize_for(model_path, run_dir)
        if stats is None:
            raise FileNotFoundError(f"{run_dir} normalised observations but has no vecnormalize.pkl")
        with stats.open("rb") as f:
            normalizer = pickle.load(f)
        normalizer.training = False
    return SB3Policy(model, normalizer, env_kwargs=config.env_kwargs, scenario=config.scenario)


class SB3Backend:
    """PPO / SAC with one shared policy over ``agents.sb3.SwarmVecEnv``."""

    name = "sb3"
    requires = (("torch", "rl"), ("stable_baselines3", "rl"))
    checkpoints = SB3_CHECKPOINTS

    @property
    def args_type(self) -> type:
        from agents.sb3.train import TrainArgs

        return TrainArgs

    def validate(self, args: Any) -> Any:
        from agents.sb3.train import validate

        return validate(args)

    def train(self, args: Any, hooks: Any = None, *, locked: bool = False) -> Path:
        from agents.sb3.train import train

        return train(args, hooks, locked=locked)

    def model_path(self, path: Path, run_dir: Path) -> Path:
        return find_model(Path(path), Path(run_dir))

    def load_policy(self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
        return load_policy(model_path, run_dir, config, device)


BACKEND = SB3Backend()
