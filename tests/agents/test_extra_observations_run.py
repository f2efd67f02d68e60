"""A run trained with an extra observation term evaluates and renders from the command line
(issue 19 item 3: the observation size is the core's, extra terms counted, everywhere)."""

from __future__ import annotations

import json

import imageio.v2 as imageio
import numpy as np
import pytest

from swarm_env import terms


def _clock(view):
    t = view.time / view.scenario.horizon
    return np.broadcast_to(np.clip(t, 0.0, 1.0)[:, None, None], (view.num_worlds, view.num_robots, 1))


@pytest.fixture
def clock_term():
    terms.register_observation_term("clock", 1, _clock, replace=True)
    yield "clock"
    terms.OBSERVATION_TERMS.pop("clock", None)


def test_a_run_with_an_extra_observation_evaluates_and_renders(
    tmp_path, tiny, clock_term, capsys, robot_pixels
):
    from agents.cli import main

    run = tmp_path / "clock-run"
    argv = ["train", *tiny.argv, "--timesteps", "150", "--eval-freq", "0", "--scenario", "convergence",
            "--set", 'extra_observations=["clock"]', "--out", str(run)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    config = json.loads((run / "config.json").read_text())
    assert config["env_kwargs"]["extra_observations"] == ["clock"]

    out = tmp_path / "eval"
    assert (
        main(["evaluate", "--policy", str(run), "--seeds", "1", "--out", str(out), "--no-progress"]) == 0
    ), capsys.readouterr().err
    assert "features" not in capsys.readouterr().err
    gif = tmp_path / "clock.gif"
    assert main(["render", "--policy", str(run), "--max-cycles", "10", "--every", "5", "--out", str(gif),
                 "--no-progress"]) == 0  # fmt: skip
    frames = imageio.mimread(gif)
    assert len(frames) == 3 and all(robot_pixels(f) > 0 for f in frames)
