"""Issue 22 item 9, agents side: a training killed (SIGKILL) at random instants, its newest
checkpoint then damaged or not, always resumes to a whole run whose policy loads without a
pickle and acts finitely. The fast form (two instants) runs in ``make test``; the long form
(``expensive``) kills at many."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

#: what the damaged-checkpoint cases do to the newest checkpoint zip before resuming
DAMAGES = ("none", "truncate", "zero")


def kill_and_resume(run: Path, tiny, delay: float, damage: str, after_steps: int = 0) -> dict:
    """Start ``swarm-env train`` on ``run``, SIGKILL it ``delay`` s later (after it checkpointed
    ``after_steps`` robot-steps, if > 0), damage its newest
    checkpoint as ``damage`` says, resume to 150 robot-steps past the newest checkpoint and
    check the run. Returns what happened: {"delay", "damage", "killed_at", "resumes", "outcome"},
    outcome "resumed" or "clear error" (a one-line ResumeError: the only checkpoint was damaged)."""
    from agents.runs.files import read_jsonl
    from agents.runs.resolve import resolve
    from agents.runs.resume import ResumeError
    from agents.sb3.train import latest_checkpoint, train

    argv = [
        sys.executable,
        "-m",
        "agents.cli",
        "train",
        "--out",
        str(run),
        "--timesteps",
        "100000",
        *tiny.argv,
    ]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2]), "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while (
            after_steps
            and (latest_checkpoint(run) or (0, 0))[1] < after_steps
            and time.monotonic() < deadline
        ):
            assert proc.poll() is None, "training ended before its first checkpoint"
            time.sleep(0.02)
        time.sleep(delay)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    newest = latest_checkpoint(run)
    killed_at = 0 if newest is None else newest[1]
    if newest is not None and damage != "none":
        path = newest[0]
        path.write_bytes(b"" if damage == "zero" else path.read_bytes()[: path.stat().st_size // 2])
    happened = {"delay": delay, "damage": damage, "killed_at": killed_at, "resumes": []}
    try:
        train(tiny(run, timesteps=killed_at + 150, resume=True))
    except ResumeError as err:
        assert "\n" not in str(err) and "--overwrite" in str(err)
        return {**happened, "outcome": "clear error"}
    assert (run / "model.zip").exists()
    assert not [p for p in run.rglob("*") if ".tmp-" in p.name]
    for log in (run / "train_metrics.jsonl", run / "eval" / "metrics.jsonl"):
        steps = [r["timesteps"] for r in read_jsonl(log)]
        assert steps == sorted(steps), (log, steps)
    eval_steps = [r["timesteps"] for r in read_jsonl(run / "eval" / "metrics.jsonl")]
    assert len(eval_steps) == len(set(eval_steps)), eval_steps  # no step twice
    resolved = resolve(run)
    obs = np.random.default_rng(0).uniform(-1, 1, (4, resolved.observation_size)).astype(np.float32)
    actions, _ = resolved.policy.predict(obs)
    assert np.isfinite(actions).all()
    resumes = json.loads((run / "config.json").read_text()).get("resumes", [])
    return {**happened, "resumes": resumes, "outcome": "resumed"}


@pytest.mark.parametrize("case", [(3.0, "none", 0), (0.3, "truncate", 300)], ids=["kill", "kill-truncate"])
def test_killed_at_an_instant_resumes_to_a_whole_run(tmp_path, tiny, case):
    delay, damage, after_steps = case
    happened = kill_and_resume(tmp_path / "run", tiny, delay, damage, after_steps)
    assert happened["outcome"] == "resumed"
    if after_steps:  # resumed from the checkpoint before the truncated newest one
        assert happened["resumes"][0]["steps"] < happened["killed_at"]


@pytest.mark.expensive
def test_killed_at_random_instants_always_resumes(tmp_path, tiny):
    rng = np.random.default_rng(22)
    outcomes = [
        kill_and_resume(tmp_path / f"run{i}", tiny, float(rng.uniform(0.2, 12.0)), DAMAGES[i % len(DAMAGES)])
        for i in range(12)
    ]
    assert all(o["outcome"] in ("resumed", "clear error") for o in outcomes)
    assert any(o["outcome"] == "resumed" and o["killed_at"] > 0 for o in outcomes), outcomes
