"""Issue 36, item 6: ``--resume`` reads the run's config.json. Options not given again come
from the run, options given again that define the run must match (one line naming them), and
the line a Ctrl-C prints works as printed."""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")


def _cli(argv, capsys) -> tuple[int, str]:
    from agents.cli import main

    rc = main([str(a) for a in argv])
    return rc, capsys.readouterr().err


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, tiny_session):
    """A tiny SB3 run trained from the command line with non-default options (300 steps)."""
    from agents.cli import main

    out = tmp_path_factory.mktemp("cli") / "run"
    argv = ["train", "--out", str(out), "--timesteps", "300", "--no-residual", "--seed", "3",
            *tiny_session.argv, "--eval-freq", "0"]  # fmt: skip
    assert main(argv) == 0
    return out


def _rewind(run: Path, tmp_path: Path) -> Path:
    """A copy of ``run`` as a kill at 150 steps leaves it (its 300-step checkpoint gone)."""
    run = Path(shutil.copytree(run, tmp_path / "run"))
    (run / "checkpoints" / "rl_model_300_steps.zip").unlink()
    (run / "model.zip").unlink()
    return run


def test_the_printed_resume_line_works_as_printed(cli_run, tmp_path, capsys):
    from agents.runs.folder import TrainingInterrupted

    run = _rewind(cli_run, tmp_path)
    line = str(TrainingInterrupted(run, run / "checkpoints" / "rl_model_150_steps.zip", 150))
    command = shlex.split(line.split("continue with: ", 1)[1])
    assert command[:2] == ["swarm-env", "train"]
    rc, err = _cli(command[1:], capsys)
    assert rc == 0, err
    config = json.loads((run / "config.json").read_text())
    assert config["residual"] is False and config["seed"] == 3  # the run's, not the defaults
    assert config["arguments"]["net_arch"] == [8, 8] and config["options"]["num_worlds"] == 2
    assert json.loads((run / "train_summary.json").read_text())["num_timesteps"] == 300  # its budget


def test_an_option_given_again_with_another_value_is_refused_in_one_line(cli_run, tmp_path, capsys):
    run = _rewind(cli_run, tmp_path)
    before = sorted(p.name for p in (run / "checkpoints").iterdir())
    rc, err = _cli(["train", "--out", run, "--resume", "--scenario", "obstacles", "--residual"], capsys)
    assert rc == 2
    (line,) = err.strip().splitlines()
    assert "--scenario 'obstacles' (the run: 'convergence')" in line and "--residual True" in line
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == before  # nothing changed


def test_options_given_again_with_the_run_s_values_and_a_new_budget_resume(cli_run, tmp_path, capsys):
    run = _rewind(cli_run, tmp_path)
    rc, err = _cli(["train", "--out", run, "--resume", "--no-residual", "--timesteps", "450"], capsys)
    assert rc == 0, err
    assert json.loads((run / "train_summary.json").read_text())["num_timesteps"] == 450


@pytest.mark.parametrize(
    "argv, says",
    [
        (["--backend", "torchrl", "--batch-size", "64"],
         "--batch-size is an option of --backend sb3; torchrl's nearest is --minibatches"),
        (["--minibatch-size", "64"], "--minibatch-size is an option of --backend rllib; sb3's nearest is --batch-size"),
        (["--backend", "rllib", "--n-epochs", "3"], "--n-epochs is an option of --backend sb3 / torchrl; rllib's nearest is --num-epochs"),
        (["--bogus-thing", "1"], "--bogus-thing is unknown"),
    ],
)  # fmt: skip
def test_an_unknown_option_names_the_backend_that_has_it(argv, says, capsys):
    rc, err = _cli(["train", *argv], capsys)
    assert rc == 2
    (line,) = err.strip().splitlines()
    assert says in line


def test_an_unknown_option_is_answered_before_torch_is_imported():
    import subprocess
    import sys

    code = (
        "import sys; from agents.cli import main; rc = main(['train', '--backend', 'torchrl', '--batch-size', '64']);"
        "print(rc, 'torch' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.split() == ["2", "False"]
