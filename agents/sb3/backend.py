"""``BACKEND``: Stable-Baselines3 (PPO, SAC) as an ``agents.runs.backend.Backend``.

Importing this module needs no SB3 (``swarm-env train --help`` lists every backend's options);
training and loading import it when called.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

from agents.runs.backend import LazyBackend, find_model_file
from agents.runs.checkpoints import SB3_CHECKPOINTS
from agents.runs.config import RunConfig

__all__ = ["BACKEND", "SB3Backend", "find_model", "load_policy"]


def find_model(path: Path, run_dir: Path) -> Path:
    """The model a path names: a file itself; a folder's model.zip, else its newest checkpoint."""
    return find_model_file(path, run_dir, SB3_CHECKPOINTS, "model.zip")


def _vecnormalize_for(model_path: Path, run_dir: Path) -> Path | None:
    """The VecNormalize pickle saved with ``model_path``: a checkpoint's own, else the run's
    (its JSON statistics, ``agents.sb3.weights.stats_path``, sit beside it)."""
    from agents.sb3.callbacks import checkpoint_paths  # the one naming of a checkpoint set's files
    from agents.sb3.weights import stats_path

    steps = SB3_CHECKPOINTS.steps_of(model_path.name)
    if model_path.parent.name == "checkpoints" and steps is not None:
        p = checkpoint_paths(model_path.parent, steps)["vecnormalize"]
        if p.exists() or stats_path(p).exists():
            return p
    p = run_dir / "vecnormalize.pkl"
    return p if p.exists() or stats_path(p).exists() else None


def _normalizer(model_path: Path, run_dir: Path, size: int | None = None) -> Any:
    """The observation statistics of a run that normalised observations: the JSON beside the
    pickle (for ``size`` observation features); an older run's pickle only when trusted
    (``SWARM_ENV_TRUST_PICKLE=1``)."""
    from agents.sb3.weights import TRUST_ENV, ModelFileError, load_obs_normalizer, stats_path, trust_pickle

    pkl = _vecnormalize_for(model_path, run_dir)
    if pkl is None:
        raise FileNotFoundError(f"{run_dir} normalised observations but has no vecnormalize.json / .pkl")
    if stats_path(pkl).exists():
        return load_obs_normalizer(stats_path(pkl), size)
    if not trust_pickle():
        raise ModelFileError(
            f"{pkl} is a pickle (an older run), which can run code when read; if you trust {run_dir}, "
            f"rerun with {TRUST_ENV}=1"
        )
    with pkl.open("rb") as f:
        normalizer = pickle.load(f)  # noqa: S301 -- trusted explicitly by the user
    normalizer.training = False
    return normalizer


def load_policy(model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
    """An ``agents.policies.SB3Policy`` over the model at ``model_path`` (and the run's
    observation statistics when it normalised observations), unpickling nothing: the network
    is rebuilt from config.json and its weights read from the zip's ``policy.pth``
    (``agents.sb3.weights``)."""
    from swarm_env.extras import require

    require("stable_baselines3", "rl", "loading a trained SB3 policy")
    from agents.policies import SB3Policy
    from agents.sb3.weights import load_sb3_policy

    model = load_sb3_policy(model_path, config, device=device)
    size = int(model.observation_space.shape[0])
    normalizer = _normalizer(model_path, run_dir, size) if config.options.get("norm_obs") else None
    return SB3Policy(model, normalizer, env_kwargs=config.env_kwargs, scenario=config.scenario)


class SB3Backend(LazyBackend):
    """PPO / SAC with one shared policy over ``agents.sb3.SwarmVecEnv``."""

    name = "sb3"
    requires = (("torch", "rl"), ("stable_baselines3", "rl"))
    checkpoints = SB3_CHECKPOINTS
    args_ref = "agents.sb3.train:TrainArgs"
    train_module = "agents.sb3.train"
    loader_ref = "agents.sb3.backend:load_policy"
    load_requires = ("stable_baselines3", "rl", "loading a trained SB3 policy")
    final_model = "model.zip"
    #: the options that define the env, the data and the network: a resume keeps the run's
    resume_keys = ("scenario", "algo", "residual", "residual_scale", "overrides", "num_worlds", "net_arch")  # fmt: skip


BACKEND = SB3Backend()
