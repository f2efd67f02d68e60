"""Resuming a run: read its config, pick the newest complete checkpoint set, drop the discarded branch.

A run killed at step T_kill has checkpoint sets at T_1 < ... < T_k <= T_kill and logs (JSON
lines, evaluations.npz, TensorBoard) up to T_kill. Resuming continues from the newest
checkpoint set that loads completely, T_r, and everything logged after T_r belongs to a branch
that no longer exists: it is removed, so that the logs of a resumed run read as one run.

| name                              | what it does                                                   |
|-----------------------------------|----------------------------------------------------------------|
| ``read_run_config(run)``          | config.json of a run, or a one-line ``ResumeError`` saying why |
|                                   | it cannot be used (missing, not JSON, no ``args``)             |
| ``check_same_run(old, new, keys)``| ``ResumeError`` naming the arguments that differ               |
| ``require_trusted(run, ckpt)``    | ``ResumeError`` unless a checkpoint that must be unpickled     |
|                                   | (RLlib's) carries this user's signature (``agents.runs.trust``)|
| ``drop_discarded_branch(run, t)`` | remove log records after step t (JSON lines, evaluations.npz,  |
|                                   | TensorBoard events, which are rewritten without them)          |

TensorBoard: the events of the discarded branch are physically removed (every event file of
the run's TensorBoard folders is rewritten keeping only steps <= t), and the resumed run keeps
writing in the same folder, so any reader -- TensorBoard, its Python loader, pandas exporters
-- sees one curve with no step twice. (TensorBoard's own ``purge_step`` mechanism only hides
the steps in readers that implement it.) The resume step is recorded in config.json
(``resumes``).
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from agents.runs.arrays import NpzFileError, read_npz
from agents.runs.files import atomic_save, atomic_write_text, read_jsonl

__all__ = [
    "ResumeError",
    "read_run_config",
    "check_same_run",
    "drop_discarded_branch",
    "require_trusted",
]


class ResumeError(ValueError):
    """A run cannot be resumed as asked; the message is one line saying why and what to do."""


def read_run_config(run: str | Path) -> dict:
    """The run's config.json as a dict with an ``args`` dict.

    Raises:
        ResumeError: the file is missing, is not valid JSON, or has no ``args`` object.
    """
    path = Path(run) / "config.json"
    if not path.exists():
        raise ResumeError(
            f"cannot resume {run}: {path.name} is missing, so the run's scenario and options are "
            "unknown; restore it, or start a new run with --overwrite"
        )
    try:
        config = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ResumeError(f"cannot resume {run}: {path.name} is not valid JSON ({err}); restore it") from None
    if not isinstance(config, dict) or not isinstance(config.get("args"), dict):
        raise ResumeError(
            f"cannot resume {run}: {path.name} has no 'args' object (not a training run's config)"
        )
    return config


def require_trusted(run: str | Path, checkpoint: str | Path) -> None:
    """Restoring ``checkpoint`` unpickles (RLlib's learner state: RLlib insists on pickle), which
    can run code. Raise ResumeError unless the checkpoint carries this user's signature (made
    with a key that lives outside every run folder: ``agents.runs.trust.sign_folder``), so a
    received folder cannot pass, or the user trusts it explicitly (``SWARM_ENV_TRUST_PICKLE=1``).
    config.json's ``written_by`` is not a reason: anyone can write it."""
    from agents.runs.trust import TRUST_ENV, folder_signature_problem, trust_pickle

    if trust_pickle():
        return
    problem = folder_signature_problem(checkpoint, run)
    if problem is not None:
        raise ResumeError(
            f"cannot resume {run}: {Path(checkpoint).name} is not signed by this user ({problem}), and "
            f"restoring it unpickles, which can run code; if you trust it, rerun with {TRUST_ENV}=1"
        )


def check_same_run(old: dict, new: dict, keys: tuple[str, ...]) -> None:
    """Raise ResumeError if any of ``keys`` differs between the run's args and the new args
    (a key absent from the old config counts as different)."""
    missing = object()
    changed = [k for k in keys if old.get(k, missing) != new.get(k)]
    if changed:
        was = {k: old.get(k, "<absent>") for k in changed}
        now = {k: new.get(k) for k in changed}
        raise ResumeError(
            f"cannot resume: {changed} differ from the run's config.json (run: {was}, given: {now}); "
            "pass the same values or choose a new --out"
        )


def _keep(t: float, steps: int) -> bool:
    """A record at step t survives a resume from ``steps`` (a resume from 0 keeps nothing)."""
    return t < steps or (steps > 0 and t == steps)


def drop_discarded_branch(run: str | Path, steps: int) -> None:
    """Remove what was logged after step ``steps`` (from 0: everything) in the run's logs:
    train_metrics.jsonl, eval/metrics.jsonl, eval/evaluations.npz and the TensorBoard events.
    Each file is rewritten atomically. Temporary files a killed writer left behind (the caller
    holds the run's lock, so none is in use) are deleted."""
    run = Path(run)
    for stale in sorted(run.rglob(".*.tmp-*"), reverse=True):
        stale.unlink(missing_ok=True)
    for stale in run.glob("best/.staging-*"):
        shutil.rmtree(stale, ignore_errors=True)
    for path in (run / "train_metrics.jsonl", run / "eval" / "metrics.jsonl"):
        if path.exists():
            records = [r for r in read_jsonl(path) if _keep(float(r.get("timesteps", 0)), steps)]
            atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in records))
    npz = run / "eval" / "evaluations.npz"
    if npz.exists():
        try:
            data: dict[str, Any] | None = read_npz(npz)
            if data is not None and "timesteps" not in data:
                raise NpzFileError(f"{npz} has no 'timesteps' array (not an evaluation log)")
        except NpzFileError as err:  # a damaged log cannot be continued; the new one starts afresh
            warnings.warn(f"{err}; the evaluation log starts afresh", stacklevel=2)
            data = None
        if data is None:
            npz.unlink()
        else:
            mask = np.array([_keep(float(t), steps) for t in data["timesteps"]], dtype=bool)
            kept = {k: (v[mask] if len(v) == len(mask) else v) for k, v in data.items()}
            atomic_save(npz, lambda tmp: np.savez(tmp, **kept))
    if steps == 0:
        shutil.rmtree(run / "tb", ignore_errors=True)  # nothing of the first attempt survives
    else:
        _drop_tensorboard_events(run / "tb", steps)


def _drop_tensorboard_events(tb: Path, steps: int) -> None:
    """Rewrite every TensorBoard event file under ``tb`` keeping only events with a step the
    resumed run keeps (and the run's metadata events)."""
    files = sorted(tb.glob("*/events.out.tfevents.*")) if tb.is_dir() else []
    if not files:
        return
    from tensorboard.backend.event_processing.event_file_loader import LegacyEventFileLoader
    from tensorboard.summary.writer.event_file_writer import EventFileWriter

    for folder in sorted({f.parent for f in files}):
        olds = sorted(folder.glob("events.out.tfevents.*"))
        kept = []
        for old in olds:
            try:
                for event in LegacyEventFileLoader(str(old)).Load():  # raw events, as written
                    if not event.file_version and _keep(event.step, steps):
                        kept.append(event)
            except Exception:  # noqa: BLE001,S112 -- a torn last record ends that file's events
                continue
        staging = folder / ".rewrite"
        staging.mkdir(exist_ok=True)
        writer = EventFileWriter(str(staging), filename_suffix=".resumed")
        for event in kept:
            writer.add_event(event)
        writer.close()
        (new,) = list(staging.glob("events.out.tfevents.*"))
        atomic_save(folder / new.name, new.replace)
        staging.rmdir()
        for old in olds:
            if old.name != new.name:
                old.unlink()
