"""Shared fixtures for the agents tests: the sizes of a training run that takes seconds, and one
tiny trained run, made once per session."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

TINY_ROBOTS = 3
#: TrainArgs of a run that takes seconds: 2 worlds of 3 robots, 20-step episodes, a rollout of
#: 25 steps x 6 slots, evaluations and checkpoints every 150 robot-steps.
TINY_TRAIN = dict(
    num_worlds=2,
    overrides={"num_robots": TINY_ROBOTS, "max_cycles": 20},
    n_steps=25,
    batch_size=50,
    n_epochs=1,
    net_arch=(8, 8),
    eval_freq=150,
    eval_worlds=1,
    checkpoint_freq=150,
    progress_bar=False,
)
#: The same sizes on the ``swarm-env train`` command line.
TINY_ARGV = ["--num-worlds", "2", "--set", f"num_robots={TINY_ROBOTS}", "--set", "max_cycles=20",
             "--n-steps", "25", "--batch-size", "50", "--n-epochs", "1", "--net-arch", "8,8",
             "--eval-freq", "150", "--checkpoint-freq", "150", "--eval-worlds", "1",
             "--no-progress-bar"]  # fmt: skip


@dataclass(frozen=True)
class TinyTraining:
    """``tiny(out, **changes)``: the TrainArgs of ``TINY_TRAIN`` writing to ``out``; ``tiny.argv``
    the same sizes as command-line arguments; ``tiny.num_robots`` the robots per world."""

    num_robots: int = TINY_ROBOTS
    argv: tuple[str, ...] = tuple(TINY_ARGV)

    def __call__(self, out: str | Path, **changes):
        from agents.sb3.train import TrainArgs

        return TrainArgs(**{**TINY_TRAIN, "out": str(out), **changes})


@pytest.fixture
def tiny() -> TinyTraining:
    """The tiny training run's arguments (see ``TinyTraining``), torch on one thread."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    return TinyTraining()


@pytest.fixture(scope="session")
def obstacles_run(tmp_path_factory):
    """A residual PPO run trained for 60 robot-steps on ``obstacles`` (3 robots, 20 steps): the
    tiny sizes on one world, one rollout of 20 steps, no evaluation or checkpoint."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from agents.sb3.train import train

    out = tmp_path_factory.mktemp("runs") / "obstacles-tiny"
    changes = dict(num_worlds=1, timesteps=60, n_steps=20, batch_size=60, eval_freq=0, checkpoint_freq=0)
    return train(TinyTraining()(out, scenario="obstacles", **changes))


#: steps of a held-out chatter episode under ``short_chatter`` (20 s of the task's 100 s)
SHORT_CHATTER_STEPS = 400


@pytest.fixture
def short_chatter(monkeypatch):
    """FormationBench's ``chatter`` task (``agents.bench.get_task("chatter")``, as a name or in a
    Unit) evaluated on ``SHORT_CHATTER_STEPS``-step episodes, scored by its WindowInside over
    their second half (its last 50 s do not fit in 20 s): for the tests that check what the
    evaluation and the protocol do with an episode, not the task's own numbers, at a fifth of
    the cost. Training is unchanged."""
    import dataclasses

    from agents.bench import tasks

    chatter = tasks.TASKS["chatter"]
    cases = tuple(
        dataclasses.replace(c, overrides={**c.overrides, "max_cycles": SHORT_CHATTER_STEPS})
        for c in chatter.cases()
    )
    short = dataclasses.replace(chatter, eval_cases=cases, make_score=tasks._second_half)
    monkeypatch.setitem(tasks.TASKS, "chatter", short)
    return short


def _robot_pixels(frame) -> int:
    """How many pixels of ``frame`` (H, W, 3 or 4) have a robot's colour (inside or outside the
    contour): 0 for a blank or background-only frame, which a render test must not accept."""
    import numpy as np

    from swarm_env.render import ROBOT_INSIDE, ROBOT_OUTSIDE

    rgb = np.asarray(frame)[..., :3].astype(int)
    return int(
        sum(np.all(np.abs(rgb - np.array(c)) <= 10, axis=-1).sum() for c in (ROBOT_INSIDE, ROBOT_OUTSIDE))
    )


@pytest.fixture
def robot_pixels():
    """``robot_pixels(frame)``: the number of robot-coloured pixels of a frame (see ``_robot_pixels``)."""
    return _robot_pixels


@pytest.fixture(autouse=True, scope="session")
def _signing_key_outside_the_home(tmp_path_factory):
    """Runs signed during the tests (RLlib checkpoints) use a key of the session's own, never
    the user's ``~/.config/swarm-env/run-signing.key`` (``agents.runs.trust.key_path``)."""
    import os

    from agents.runs.trust import KEY_ENV

    old = os.environ.get(KEY_ENV)
    os.environ[KEY_ENV] = str(tmp_path_factory.mktemp("key") / "run-signing.key")
    yield
    if old is None:
        os.environ.pop(KEY_ENV, None)
    else:
        os.environ[KEY_ENV] = old


@pytest.fixture(scope="session")
def tiny_session() -> TinyTraining:
    """``tiny`` for session- and module-scoped fixtures."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    return TinyTraining()
