"""RLlib's known notices stay off a user's terminal and its TensorBoard holds per-swarm tags.

A tiny ``swarm-env train --backend rllib`` and ``swarm-env evaluate`` of it, run as a user runs
them (a subprocess, its stderr as the user sees it): none of ``agents.rllib.quiet.KNOWN_WARNINGS``
is printed, and the run's TensorBoard has no per-robot tag (``robot_<i>``), only their means.
"""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from agents.rllib.quiet import KNOWN_WARNINGS, ROBOT_MEAN, silence_known_warnings, tensorboard_scalars

# every test that starts a local Ray cluster runs in one xdist worker (`-n 2 --dist loadgroup`):
# two clusters started side by side on 2 cores starve each other
pytestmark = pytest.mark.xdist_group("ray")

ROOT = Path(__file__).resolve().parents[2]
TINY = [
    "--scenario", "convergence", "--residual", "--set", "num_robots=6", "--set", "max_cycles=40",
    "--train-batch-size", "480", "--minibatch-size", "240", "--num-epochs", "1", "--net-arch", "16,16",
    "--timesteps", "480", "--num-env-runners", "1", "--num-cpus", "2",
]  # fmt: skip


def _swarm_env(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "agents.cli", *argv]
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def test_tensorboard_scalars_average_the_robots_and_drop_connector_pieces():
    result = {
        "env_runners": {
            "agent_episode_returns_mean": {"robot_0": 1.0, "robot_1": 3.0, "robot_2": 5.0},
            "episode_return_mean": 9.0,
            "swarm": {"inside_fraction": 0.5},
            "timers": {"connectors": {"numpy_to_tensor": 0.1}},
            "connector_pipeline_timer": 0.2,
        },
        "learners": {"shared_policy": {"vf_loss": float("nan"), "policy_loss": -0.1}},
        "config": {"lr": 3e-4},
        "pid": 1234,
        "timestamp": 1.7e9,
        "done": False,
    }
    assert tensorboard_scalars(result) == {
        f"env_runners/agent_episode_returns_mean/{ROBOT_MEAN}": 3.0,
        "env_runners/episode_return_mean": 9.0,
        "env_runners/swarm/inside_fraction": 0.5,
        "env_runners/connector_pipeline_timer": 0.2,
        "learners/shared_policy/policy_loss": -0.1,
    }


def test_the_filters_drop_only_the_known_notices(caplog):
    silence_known_warnings()
    silence_known_warnings()  # idempotent: one filter per logger
    name, piece = KNOWN_WARNINGS[1]
    log = logging.getLogger(name)
    assert len(log.filters) == 1
    with caplog.at_level(logging.WARNING, logger=name):
        log.warning("You are running PPO on the new API stack! This is the new default ...")
        log.warning("train_batch_size is not a multiple of the rollout fragment length")
    assert [r.getMessage() for r in caplog.records] == [
        "train_batch_size is not a multiple of the rollout fragment length"
    ]


def test_a_tiny_rllib_run_and_its_evaluation_print_no_known_notice_and_log_no_robot_tag(tmp_path):
    pytest.importorskip("ray.rllib")
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = tmp_path / "rllib-tiny"
    trained = _swarm_env("train", "--backend", "rllib", *TINY, "--out", str(run))
    assert trained.returncode == 0, trained.stderr[-2000:]
    evaluated = _swarm_env(
        "evaluate", "--policy", str(run), "--seeds", "1", "--set", "max_cycles=20", "--no-progress"
    )
    assert evaluated.returncode == 0, evaluated.stderr[-2000:]
    for proc in (trained, evaluated):
        printed = [piece for _, piece in KNOWN_WARNINGS if piece in proc.stderr]
        assert printed == [], proc.stderr[-2000:]

    tags = EventAccumulator(str(run / "tb" / "rllib_ppo")).Reload().Tags()["scalars"]
    per_robot = [t for t in tags if re.search(r"(^|/)robot_\d+(/|$)", t)]
    assert per_robot == []
    assert f"env_runners/agent_episode_returns_mean/{ROBOT_MEAN}" in tags
    assert "env_runners/swarm/inside_fraction" in tags and "env_runners/episode_return_mean" in tags
    assert len(tags) < 100  # RLlib's 122 tags at 30 robots (many per robot) made ~90, whatever N
