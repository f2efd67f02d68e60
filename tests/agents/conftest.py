"""Shared fixtures for the agents tests: one tiny trained run, made once per session."""

from __future__ import annotations

import pytest

TINY_OBSTACLES = dict(
    scenario="obstacles",
    num_worlds=1,
    overrides={"num_robots": 3, "max_cycles": 20},
    timesteps=60,
    n_steps=20,
    batch_size=60,
    n_epochs=1,
    net_arch=(8, 8),
    eval_freq=0,
    checkpoint_freq=0,
    progress_bar=False,
)


@pytest.fixture(scope="session")
def obstacles_run(tmp_path_factory):
    """A residual PPO run trained for 60 robot-steps on ``obstacles`` (3 robots, 20 steps)."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from agents.train import TrainArgs, train

    out = tmp_path_factory.mktemp("runs") / "obstacles-tiny"
    return train(TrainArgs(**TINY_OBSTACLES, out=str(out)))
