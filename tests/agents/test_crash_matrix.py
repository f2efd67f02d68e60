"""Issue 37: faults at the writes of a run (a full disk, an I/O error, a kill) at the fsync or
the rename of an atomic write, each followed by ``--resume``: the run completes, nothing torn
is left, the logs read as one run. The fast form (one fault per backend) runs in ``make test``;
the matrix over every fault, operation and position is ``expensive``."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")


class Killed(BaseException):
    """The process dies here (raised past every ``except Exception``)."""


def _inject(monkeypatch, op: str, at: int, fault: str) -> dict:
    """Make the ``at``-th fsync or rename of ``agents.runs.files``' atomic writes fail."""
    from agents.runs import files

    seen = {"n": 0, "fired": False}
    name = {"fsync": "_fsync_file", "rename": "_rename"}[op]
    real = getattr(files, name)

    def faulty(*args):
        seen["n"] += 1
        if seen["n"] == at:
            seen["fired"] = True
            if fault == "kill":
                raise Killed
            raise OSError(errno.ENOSPC if fault == "enospc" else errno.EIO, fault)
        return real(*args)

    monkeypatch.setattr(files, name, faulty)
    return seen


def _train(backend: str, out: Path, tiny, **changes):
    if backend == "sb3":
        from agents.sb3.train import train

        return train(tiny(out, timesteps=300, **changes))
    pytest.importorskip("torchrl")
    from agents.torchrl.args import TorchRLTrainArgs
    from agents.torchrl.train import train

    opts = dict(num_worlds=2, overrides={"num_robots": 3, "max_cycles": 20}, n_steps=25, n_epochs=1,
                minibatches=2, net_arch=(8, 8), timesteps=300, checkpoint_freq=150, verbose=0)  # fmt: skip
    return train(TorchRLTrainArgs(**{**opts, "out": str(out), **changes}))


def _monotone(path: Path) -> bool:
    if not path.exists():
        return True
    steps = [json.loads(line)["timesteps"] for line in path.read_text().splitlines() if line.strip()]
    return steps == sorted(steps)


def _crash_and_resume(backend, op, at, fault, tmp_path, tiny, monkeypatch):
    run = tmp_path / "run"
    seen = _inject(monkeypatch, op, at, fault)
    try:
        _train(backend, run, tiny)
    except (OSError, Killed):
        pass
    assert seen["fired"], f"the run made only {seen['n']} {op} calls"
    monkeypatch.undo()  # the disk has room again / the process is restarted
    torch.set_num_threads(1)
    _train(backend, run, tiny, resume=True)
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["num_timesteps"] == 300
    assert _monotone(run / "train_metrics.jsonl") and _monotone(run / "eval" / "metrics.jsonl")
    assert not [p for p in run.rglob("*") if ".tmp-" in p.name]
    from agents.runs.resolve import resolve

    assert resolve(run).policy is not None  # the final model reads


@pytest.mark.parametrize(
    "backend, op, at, fault", [("sb3", "fsync", 5, "enospc"), ("torchrl", "rename", 3, "kill")]
)
def test_a_fault_then_resume_completes_the_run(backend, op, at, fault, tmp_path, tiny, monkeypatch):
    _crash_and_resume(backend, op, at, fault, tmp_path, tiny, monkeypatch)


@pytest.mark.expensive
@pytest.mark.parametrize("backend", ["sb3", "torchrl"])
@pytest.mark.parametrize("op", ["fsync", "rename"])
@pytest.mark.parametrize("fault", ["enospc", "eio", "kill"])
@pytest.mark.parametrize("at", [1, 2, 4, 6])
def test_the_crash_matrix(backend, op, at, fault, tmp_path, tiny, monkeypatch):
    _crash_and_resume(backend, op, at, fault, tmp_path, tiny, monkeypatch)
