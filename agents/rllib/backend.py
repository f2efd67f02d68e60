"""``BACKEND``: Ray RLlib's PPO (new API stack) as an ``agents.runs.backend.Backend``.

Importing this module needs no Ray; training and loading import it when called.
"""

from __future__ import annotations

from pathlib import Path

from agents.runs.backend import LazyBackend
from agents.runs.checkpoints import RLLIB_CHECKPOINTS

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
        raise FileNotFoundError(
            f"{run_dir} holds no complete RLlib checkpoint (checkpoints/rllib_<t>_steps/)"
        )
    return found[0]


class RLlibBackend(LazyBackend):
    """PPO with one shared policy over formation_v1 (or the core adapter), local or on a cluster."""

    name = "rllib"
    requires = (("ray.rllib", "ray"), ("torch", "ray"))
    checkpoints = RLLIB_CHECKPOINTS
    args_ref = "agents.rllib.train:RLlibTrainArgs"
    train_module = "agents.rllib.train"
    loader_ref = "agents.rllib.policy:load"
    load_requires = ("ray.rllib", "ray", "loading a trained RLlib policy")
    #: the options that define the env, the data and the network: a resume keeps the run's
    resume_keys = ("scenario", "residual", "residual_scale", "overrides", "net_arch", "adapter")  # fmt: skip

    def find_model(self, path: Path, run_dir: Path) -> Path:
        return find_model(path, run_dir)


BACKEND = RLlibBackend()
