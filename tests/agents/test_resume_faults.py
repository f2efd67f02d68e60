"""Issue 37, agents side: TorchRL's faults handled like SB3's (checksummed checkpoints, damage
falls back, nothing intact refuses in one line and deletes nothing, a full disk in one line),
and the evaluation due at a resume step runs."""

from __future__ import annotations

import errno
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")


def _cli(argv, capsys) -> tuple[int, str]:
    from agents.cli import main

    rc = main([str(a) for a in argv])
    return rc, capsys.readouterr().err


# ---------------------------------------------------------------------------------- TorchRL
TORCHRL_ARGV = ["train", "--backend", "torchrl", "--set", "num_robots=3", "max_cycles=20", "--num-worlds", "2",
                "--n-steps", "25", "--n-epochs", "1", "--minibatches", "2", "--net-arch", "8,8",
                "--checkpoint-freq", "150", "--verbose", "0"]  # fmt: skip


@pytest.fixture(scope="module")
def torchrl_run(tmp_path_factory):
    """A tiny MAPPO run with checkpoints at 150, 300, 450."""
    pytest.importorskip("torchrl")
    torch.set_num_threads(1)
    from agents.cli import main

    out = tmp_path_factory.mktemp("trl") / "run"
    assert main([*TORCHRL_ARGV, "--timesteps", "450", "--out", str(out)]) == 0
    return out


def _flip_a_weight(path: Path) -> None:
    """Flip one bit of the first tensor's bytes (a disk error inside the weights)."""
    import struct
    import zipfile

    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = next(i for i in z.infolist() if i.filename.endswith("/data/0"))
    name_len, extra_len = struct.unpack_from("<HH", raw, info.header_offset + 26)
    raw[info.header_offset + 30 + name_len + extra_len] ^= 0x10
    path.write_bytes(bytes(raw))


def _listing(run: Path) -> dict:
    return {
        str(p.relative_to(run)): p.read_bytes()
        for p in sorted(run.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


def test_torchrl_resume_skips_a_checkpoint_with_a_flipped_byte(torchrl_run, tmp_path, capsys):
    from agents.runs.checkpoints import TORCHRL_CHECKPOINTS

    run = Path(shutil.copytree(torchrl_run, tmp_path / "run"))
    _flip_a_weight(TORCHRL_CHECKPOINTS.path(run, 450))
    rc, err = _cli(["train", "--out", run, "--resume", "--timesteps", "600"], capsys)
    assert rc == 0, err
    assert "skipping 1 newer checkpoint(s)" in err and "torchrl_450_steps.pt" in err and "checksum" in err
    assert json.loads((run / "config.json").read_text())["resumes"][-1]["steps"] == 300


def test_torchrl_resume_with_no_intact_checkpoint_refuses_and_deletes_nothing(torchrl_run, tmp_path, capsys):
    run = Path(shutil.copytree(torchrl_run, tmp_path / "run"))
    for ck in (run / "checkpoints").iterdir():
        _flip_a_weight(ck)
    before = _listing(run)
    rc, err = _cli(["train", "--out", run, "--resume", "--timesteps", "600"], capsys)
    assert rc == 2
    (line,) = err.strip().splitlines()
    assert "none of its 3 checkpoint(s) is intact" in line and "nothing was deleted" in line
    assert _listing(run) == before  # logs and the damaged checkpoints all kept


def test_a_bad_or_truncated_model_pt_is_one_line_naming_the_file(torchrl_run, tmp_path, capsys):
    run = Path(shutil.copytree(torchrl_run, tmp_path / "run"))
    raw = (run / "model.pt").read_bytes()
    for content in (raw[: len(raw) // 2], b"not a model"):
        (run / "model.pt").write_bytes(content)
        rc, err = _cli(["evaluate", "--policy", run, "--seeds", "1", "--no-progress"], capsys)
        assert rc == 2
        (line,) = [x for x in err.strip().splitlines() if x]
        assert "model.pt" in line and "weights_only" not in line and "Traceback" not in err


def test_torchrl_full_disk_is_one_line_and_the_run_resumes(torchrl_run, tmp_path, capsys, monkeypatch):
    from agents.runs import files

    run = Path(shutil.copytree(torchrl_run, tmp_path / "run"))
    real = files._fsync_file

    def full(path):
        if Path(path).name.startswith(".torchrl_"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path)

    monkeypatch.setattr(files, "_fsync_file", full)
    rc, err = _cli(["train", "--out", run, "--resume", "--timesteps", "600"], capsys)
    assert rc == 2
    (line,) = err.strip().splitlines()
    assert "the disk is full" in line and "--resume" in line
    monkeypatch.setattr(files, "_fsync_file", real)  # space freed
    rc, err = _cli(["train", "--out", run, "--resume", "--timesteps", "600"], capsys)
    assert rc == 0, err


# ---------------------------------------------------------------------------------- SB3
def test_sb3_the_evaluation_due_at_the_resume_step_runs(tiny, tmp_path):
    """Killed between the checkpoint at 300 and its evaluation: the resume evaluates at 300."""
    from agents.runs.files import atomic_write_text
    from agents.sb3.train import train

    run = train(tiny(tmp_path / "run", timesteps=300))
    metrics = run / "eval" / "metrics.jsonl"
    kept = [line for line in metrics.read_text().splitlines() if json.loads(line)["timesteps"] < 300]
    atomic_write_text(metrics, "".join(line + "\n" for line in kept))
    with np.load(run / "eval" / "evaluations.npz") as npz:
        data = {k: npz[k] for k in npz.files}
    keep = data["timesteps"] < 300
    np.savez(run / "eval" / "evaluations.npz", **{k: v[keep] for k, v in data.items()})
    train(tiny(run, timesteps=450, resume=True))
    steps = [json.loads(line)["timesteps"] for line in metrics.read_text().splitlines()]
    assert steps == [150, 300, 450]
    with np.load(run / "eval" / "evaluations.npz") as npz:
        assert list(npz["timesteps"]) == [150, 300, 450]


# ---------------------------------------------------------------------------------- RLlib
def test_rllib_resume_with_no_whole_checkpoint_refuses_and_deletes_nothing(tmp_path):
    from agents.rllib.checkpoints import MARK, MODULE_STATE, checkpoint_dir, write_manifest
    from agents.rllib.train import RLlibTrainArgs, _prepare_run_folder
    from agents.runs.config import RunConfig
    from agents.runs.resume import ResumeError

    run = tmp_path / "run"
    args = RLlibTrainArgs(out=str(run), resume=True, timesteps=300, overrides={"num_robots": 3})
    RunConfig.from_args(args, "rllib").write(run)
    (run / "train_metrics.jsonl").write_text('{"timesteps": 400}\n')
    for steps in (400, 800):
        ck = checkpoint_dir(run, steps)
        (ck / MODULE_STATE).parent.mkdir(parents=True)
        (ck / MODULE_STATE).write_bytes(b"weights")
        (ck / MARK).write_text("{}")
        write_manifest(ck)
        (ck / MODULE_STATE).write_bytes(b"damaged")  # same size, other bytes
    before = sorted(str(p.relative_to(run)) for p in run.rglob("*"))
    with pytest.raises(ResumeError, match="none of its checkpoints is whole"):
        _prepare_run_folder(args, run)
    assert sorted(str(p.relative_to(run)) for p in run.rglob("*")) == before
    assert (run / "train_metrics.jsonl").read_text() == '{"timesteps": 400}\n'
