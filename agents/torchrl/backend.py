"""``BACKEND``: MAPPO / IPPO on TorchRL (``agents.torchrl.train``) as an ``agents.runs.backend.Backend``.

Importing this module needs neither torch nor torchrl (``swarm-env train --help`` lists every
backend's options); training and loading import them when called.
"""

from __future__ import annotations

from pathlib import Path

from agents.runs.backend import LazyBackend, find_model_file
from agents.runs.checkpoints import TORCHRL_CHECKPOINTS

__all__ = ["BACKEND", "TorchRLBackend", "TORCHRL_CHECKPOINTS", "find_model"]


def find_model(path: Path, run_dir: Path) -> Path:
    """The model a path names: a file itself; a folder's model.pt, else its newest checkpoint."""
    return find_model_file(path, run_dir, TORCHRL_CHECKPOINTS, "model.pt")


class TorchRLBackend(LazyBackend):
    """MAPPO (centralised critic on the global state) and IPPO with a parameter-shared actor
    over the batched ``agents.torchrl.env.SwarmTorchRLEnv``."""

    name = "torchrl"
    requires = (("torch", "rl"), ("torchrl", "torchrl"), ("tensordict", "torchrl"))
    checkpoints = TORCHRL_CHECKPOINTS
    args_ref = "agents.torchrl.args:TorchRLTrainArgs"
    train_module = "agents.torchrl.train"
    loader_ref = "agents.torchrl.algorithms:load_policy"
    load_requires = ("torchrl", "torchrl", "loading a trained TorchRL policy")
    final_model = "model.pt"
    #: the options that define the env, the data and the network: a resume keeps the run's
    resume_keys = ("scenario", "algo", "residual", "residual_scale", "overrides", "num_worlds", "net_arch",
                   "critic_input", "norm_reward")  # fmt: skip


BACKEND = TorchRLBackend()
