"""A run folder for every backend: refuse, overwrite or resume what is in it, write its
config.json (``RunConfig``), all under the folder's lock (``agents.runs.files.RunLock``).

Layout (every backend; a backend adds its own files, listed in its ``artefacts``):

| path                     | what                                                       |
|--------------------------|------------------------------------------------------------|
| config.json              | ``RunConfig``: backend, scenario, env options, arguments   |
| checkpoints/             | ``agents.runs.checkpoints`` names; what --resume reads     |
| train_metrics.jsonl      | one JSON line per finished training episode / iteration    |
| train_summary.json       | timesteps, wall time, throughput                           |
| tb/                      | TensorBoard                                                |
| .lock                    | held by the one process writing here                       |
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
from pathlib import Path

from agents.runs.args import RunArgs
from agents.runs.config import ConfigError, RunConfig, read_config
from agents.runs.resume import ResumeError, check_same_run, drop_discarded_branch

__all__ = [
    "RunExistsError",
    "TrainingInterrupted",
    "close_progress_bars",
    "clear_for_new_run",
    "check_resumable",
    "write_run_config",
    "COMMON_ARTEFACTS",
]

COMMON_ARTEFACTS = ("config.json", "checkpoints", "train_metrics.jsonl", "train_summary.json", "tb")


class RunExistsError(FileExistsError):
    """The run folder already holds a run and neither --resume nor --overwrite was given."""


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training, after the backend saved a checkpoint at the interruption; the
    message is the one line ``swarm-env train`` prints (it then exits 130)."""

    def __init__(self, run: Path, checkpoint: Path, steps: int) -> None:
        super().__init__(
            f"interrupted at {steps:,} timesteps; checkpoint {checkpoint} saved; "
            f"continue with: swarm-env train --out {run} --resume"
        )
        self.run, self.checkpoint, self.steps = run, checkpoint, steps


def close_progress_bars() -> None:
    """Close every open tqdm bar (an interrupted SB3 ``learn`` leaves its bar open, which
    prints an "Exception ignored" traceback at exit)."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm comes with the rl extra
        return
    for bar in list(getattr(tqdm, "_instances", ())):
        try:
            bar.close()
        except Exception:  # noqa: BLE001,S112 -- a bar half torn down by the interrupt
            continue


def clear_for_new_run(run: Path, artefacts: tuple[str, ...], *, overwrite: bool) -> None:
    """Make ``run`` ready for a new run: delete the ``artefacts`` it holds if ``overwrite``,
    else raise RunExistsError naming them. Nothing else in the folder is touched."""
    existing = [name for name in artefacts if (run / name).exists()]
    if existing and not overwrite:
        raise RunExistsError(
            f"{run} already holds a run ({', '.join(existing)}); pass --resume to continue it, "
            "--overwrite to replace it, or choose another --out"
        )
    for name in existing:
        path = run / name
        shutil.rmtree(path) if path.is_dir() else path.unlink()


def flat_args(args: RunArgs) -> dict:
    """``args`` as JSON would give it back (tuples as lists), for comparing with a config."""
    from baselines.evaluate import jsonable

    return json.loads(json.dumps(jsonable(dataclasses.asdict(args))))


def check_resumable(args: RunArgs, run: Path, backend: str, keys: tuple[str, ...]) -> list:
    """Resuming ``run`` with ``args``: its config.json must exist, be this backend's and agree
    on ``keys``; returns the run's earlier resumes. Raises ResumeError (one line)."""
    try:
        old = read_config(run)
    except ConfigError as err:
        raise ResumeError(
            f"cannot resume {run}: {err}; restore it, or start a new run with --overwrite"
        ) from None
    if old.backend != backend:
        raise ResumeError(f"cannot resume {run} with --backend {backend}: it is a {old.backend!r} run")
    check_same_run(old.args, flat_args(args), keys)
    return list(old.resumes)


def drop_after(run: Path, steps: int) -> None:
    """Remove what was logged after ``steps`` (the checkpoint a resume continues from)."""
    drop_discarded_branch(run, steps)


def write_run_config(
    args: RunArgs,
    run: Path,
    backend: str,
    resume_from: tuple[Path, int] | None,
    history: list,
    versions: dict,
    *,
    extra: dict | None = None,
    env_kwargs: dict | None = None,
) -> RunConfig:
    """config.json: the arguments, env options (``env_kwargs`` if the policy runs in other
    options than it trained in), the resumes (this one appended), versions and ``extra`` keys."""
    if resume_from is not None:
        history = [*history, {"from": str(resume_from[0]), "steps": int(resume_from[1])}]
    config = RunConfig.from_args(args, backend, **(extra or {}))
    if env_kwargs is not None:
        config.env_kwargs = dict(env_kwargs)
    config.resumed_from = None if resume_from is None else str(resume_from[0])
    config.resumes = history
    config.versions = {"python": sys.version.split()[0], **versions}
    config.write(run)
    return config
