"""Crash-safe runs: damaged checkpoints, a killed training, two writers, broken config.json,
refusing to overwrite, the discarded branch removed from the logs; the budget and minibatch."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from agents.evaluate import load_policy
from agents.runs.files import RunLock, RunLockedError
from agents.runs.resume import ResumeError
from agents.sb3.train import (
    RunExistsError,
    latest_checkpoint,
    main,
    planned_timesteps,
    ppo_batch_size,
    train,
)

torch.set_num_threads(1)


def _eval_steps(run) -> list[int]:
    lines = (run / "eval" / "metrics.jsonl").read_text().splitlines()
    return [json.loads(line)["timesteps"] for line in lines]


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("swarm-env train: error: ") and "\n" not in err, err
    return err


@pytest.mark.parametrize("damage", ["zero", "truncate"])
def test_resume_skips_a_damaged_newest_checkpoint(tmp_path, capsys, damage, tiny):
    run = train(tiny(tmp_path / "run", timesteps=450, eval_at_start=True))
    newest = run / "checkpoints" / "rl_model_450_steps.zip"
    data = newest.read_bytes()
    newest.write_bytes(b"" if damage == "zero" else data[: len(data) // 2])
    capsys.readouterr()
    train(tiny(run, timesteps=600, resume=True))
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: skipping 1 newer checkpoint")
    assert "rl_model_450_steps.zip" in err[0] and "resuming from rl_model_300_steps.zip" in err[0]
    config = json.loads((run / "config.json").read_text())
    assert config["resumes"] == [{"from": str(run / "checkpoints" / "rl_model_300_steps.zip"), "steps": 300}]
    assert latest_checkpoint(run)[1] == 600
    # evaluations continue the first part's (t = 0 kept), without the discarded branch's 450
    assert _eval_steps(run) == [0, 150, 300, 450, 600]
    with np.load(run / "eval" / "evaluations.npz") as npz:
        assert list(npz["timesteps"]) == [0, 150, 300, 450, 600]
        assert npz["results"].shape == (5, tiny.num_robots)
    train_steps = [
        json.loads(line)["timesteps"] for line in (run / "train_metrics.jsonl").read_text().splitlines()
    ]
    assert train_steps == sorted(train_steps)
    assert not [p for p in run.rglob("*") if ".tmp-" in p.name]


def test_tensorboard_keeps_no_step_of_the_discarded_branch(tmp_path, tiny):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = train(tiny(tmp_path / "run", timesteps=450, eval_at_start=True))
    (run / "checkpoints" / "rl_model_450_steps.zip").write_bytes(b"")
    train(tiny(run, timesteps=600, resume=True))
    (folder,) = (run / "tb").iterdir()
    acc = EventAccumulator(str(folder), purge_orphaned_data=False)  # no help from TensorBoard's purge
    acc.Reload()
    steps = [e.step for e in acc.Scalars("eval/mean_reward")]
    assert steps == [0, 150, 300, 450, 600]  # 450 once: the discarded branch's point is gone


def test_missing_vecnormalize_is_an_error_unless_resume_partial(tmp_path, capsys, tiny):
    run = train(tiny(tmp_path / "run", timesteps=300))
    for p in (run / "checkpoints").glob("rl_model_vecnormalize_*_steps.json"):  # what --resume reads
        p.unlink()
    with pytest.raises(ResumeError, match="--resume-partial"):
        train(tiny(run, timesteps=450, resume=True))
    capsys.readouterr()
    train(tiny(run, timesteps=450, resume=True, resume_partial=True))
    assert "--resume-partial: resuming from rl_model_300_steps.zip without" in capsys.readouterr().err
    assert latest_checkpoint(run)[1] == 450


def test_sac_falls_back_to_the_previous_set_with_its_replay_buffer(tmp_path, capsys, tiny):
    sac = dict(algo="sac", learning_starts=30, buffer_size=1000, eval_freq=0)
    run = train(tiny(tmp_path / "run", timesteps=300, **sac))
    (run / "checkpoints" / "rl_model_replay_buffer_300_steps.npz").write_bytes(b"PK\x03\x04")  # torn
    train(tiny(run, timesteps=450, resume=True, **sac))
    assert "resuming from rl_model_150_steps.zip" in capsys.readouterr().err
    with np.load(run / "checkpoints" / "rl_model_replay_buffer_450_steps.npz", allow_pickle=False) as npz:
        n_envs = npz["observations"].shape[1]
        size = (npz["observations"].shape[0] if bool(npz["full"]) else int(npz["pos"])) * n_envs
    # 150 - 6 kept + 300 new: SB3 runs callbacks before it stores the step's transitions, so a
    # mid-training checkpoint's buffer lacks its last vector step (6 robot-steps here)
    assert size == 444


def test_killed_training_resumes_from_its_newest_complete_checkpoint(tmp_path, tiny):
    run = tmp_path / "run"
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
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while latest_checkpoint(run) is None or latest_checkpoint(run)[1] < 300:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no checkpoint within 60 s"
            time.sleep(0.05)
        # a second writer while the first one runs: one line, exit 2, nothing touched
        second = subprocess.run([*argv[:4], "--out", str(run), "--resume", *tiny.argv], env=env,
                                capture_output=True, text=True, timeout=60)  # fmt: skip
        assert second.returncode == 2
        assert second.stderr.strip().splitlines() == [
            f"swarm-env train: error: {run} is in use by another process (pid {proc.pid}); "
            "wait for it to finish or choose another --out"
        ]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    killed_at = latest_checkpoint(run)[1]
    assert not (run / "model.zip").exists()
    (run / "checkpoints" / ".rl_model_999_steps.tmp-1-abcd.zip").write_bytes(b"half")  # a torn write
    train(tiny(run, timesteps=killed_at + 150, resume=True))
    assert json.loads((run / "config.json").read_text())["resumes"][0]["steps"] <= killed_at
    assert latest_checkpoint(run)[1] >= killed_at + 150 and (run / "model.zip").exists()
    steps = _eval_steps(run)
    assert steps[0] > 0 and steps == sorted(set(steps))  # no step-0 evaluation by default
    assert not [p for p in run.rglob("*") if ".tmp-" in p.name]


def test_a_locked_run_folder_gives_one_line(tmp_path, capsys, tiny):
    run = tmp_path / "run"
    with RunLock(run):
        with pytest.raises(RunLockedError, match="in use by another process"):
            train(tiny(run, timesteps=150))
        assert main(["--out", str(run), "--timesteps", "150", *tiny.argv]) == 2
    assert "in use by another process" in _one_line_error(capsys)
    assert not (run / "config.json").exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "config.json is missing"),
        ("{not json", "config.json is not valid JSON"),
        ('{"env_kwargs": {}}', "has no 'args' object"),
        ("[1, 2]", "is not a JSON object"),
    ],
)
def test_broken_config_json_is_a_clear_error(tmp_path, capsys, content, message, tiny):
    run = train(tiny(tmp_path / "run", timesteps=150, eval_freq=0))
    if content is None:
        (run / "config.json").unlink()
    else:
        (run / "config.json").write_text(content)
    with pytest.raises(ResumeError, match=message):
        train(tiny(run, timesteps=300, resume=True))
    assert main(["--out", str(run), "--timesteps", "300", "--resume", *tiny.argv]) == 2
    assert message in _one_line_error(capsys)
    assert latest_checkpoint(run)[1] == 150  # nothing was trained or written


def test_a_run_never_resumes_on_another_scenario(tmp_path, capsys, tiny):
    run = train(tiny(tmp_path / "run", timesteps=150, eval_freq=0))
    with pytest.raises(ResumeError, match="scenario"):
        train(tiny(run, timesteps=300, resume=True, scenario="moving"))
    assert (
        main(["--out", str(run), "--timesteps", "300", "--resume", "--scenario", "moving", *tiny.argv]) == 2
    )
    assert "--scenario 'moving' (the run: 'convergence')" in _one_line_error(capsys)


def test_an_existing_run_is_not_overwritten_without_overwrite(tmp_path, capsys, tiny):
    run = train(tiny(tmp_path / "run", timesteps=300, eval_freq=0))
    (run / "notes.txt").write_text("mine")
    with pytest.raises(RunExistsError, match="--resume to continue it, --overwrite to replace it"):
        train(tiny(run, timesteps=150))
    assert main(["--out", str(run), "--timesteps", "150", *tiny.argv]) == 2
    assert "already holds a run" in _one_line_error(capsys)
    assert latest_checkpoint(run)[1] == 300
    train(tiny(run, timesteps=150, eval_freq=0, overwrite=True))
    assert latest_checkpoint(run)[1] == 150 and not (run / "checkpoints" / "rl_model_300_steps.zip").exists()
    assert (run / "notes.txt").read_text() == "mine"  # only the run's own files are replaced
    with pytest.raises(ValueError, match="exclude each other"):
        tiny(run, resume=True, overwrite=True)


def test_budget_rounding_is_said_and_the_bar_ends_at_the_total(tmp_path, capsys, tiny):
    run = train(tiny(tmp_path / "run", timesteps=200, eval_freq=150, eval_at_start=True))
    out = capsys.readouterr().out
    # a PPO rollout is 25 steps x 6 slots = 150 robot-steps: 200 becomes 300, and we say so
    assert "timesteps: 200 rounded up to 300 (whole rollouts of 25 steps x 6 slots = 150 robot-steps)" in out
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["num_timesteps"] == summary["timesteps_planned"] == 300
    assert summary["timesteps_requested"] == 200
    # the learning signal: one line per evaluation
    lines = [line for line in out.splitlines() if line.startswith("eval @ ")]
    assert [line.split(" steps")[0] for line in lines] == ["eval @ 0", "eval @ 150", "eval @ 300"]
    best = run / "best" / "best_model.zip"  # written by the evaluations at 150 / 300, not by the one at 0
    assert best.exists() and load_policy(best).model.num_timesteps > 0
    assert all(
        "reward " in line and "inside_fraction_tail " in line and "collisions " in line for line in lines
    )
    assert planned_timesteps(tiny(run, timesteps=300), 6, 0) == (300, 150)
    assert planned_timesteps(tiny(run, timesteps=301, algo="sac"), 6, 0) == (306, 6)


@pytest.mark.parametrize("rollout", [128 * 8 * 30, 128 * 8 * 15, 128 * 4 * 7, 150, 97, 2048, 4096])
def test_default_minibatch_divides_the_rollout(rollout):
    batch = ppo_batch_size(rollout)
    assert rollout % batch == 0 and batch <= 2048
    assert all(rollout % b for b in range(batch + 1, min(rollout, 2048) + 1))  # the largest such


def test_ctrl_c_saves_a_checkpoint_says_one_line_exits_130_and_resume_continues(tmp_path, tiny):
    """Issue 21 item 3: SIGINT during `swarm-env train`: one line on stderr (no traceback),
    exit status 130, a checkpoint at the interruption, and --resume continues from it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    run = tmp_path / "interrupted"
    argv = [sys.executable, "-m", "agents.cli", "train", *tiny.argv, "--timesteps", "10000000", "--eval-freq", "0",
            "--checkpoint-freq", "0", "--out", str(run)]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while not (run / "train_metrics.jsonl").exists() and time.monotonic() < deadline:
        time.sleep(0.2)  # the first finished episode: inside learn()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "interrupted at" in lines[0] and "Traceback" not in err, err
    found = latest_checkpoint(run)
    assert found is not None and found[1] > 0
    from agents.sb3.train import train

    train(tiny(run, timesteps=found[1] + 150, eval_freq=0, checkpoint_freq=0, resume=True))
    summary = json.loads((run / "train_summary.json").read_text())
    assert (
        summary["num_timesteps"] >= found[1] + 150 and summary["trained_timesteps"] < summary["num_timesteps"]
    )
