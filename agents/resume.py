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
| ``load_resume_point(run, ...)``   | the newest checkpoint whose model zip, VecNormalize statistics |
|                                   | and replay buffer all load (falling back with one warning)     |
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
import pickle
import re
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.callbacks import checkpoint_paths
from agents.runfiles import atomic_save, atomic_write_text, read_jsonl

__all__ = [
    "ResumeError",
    "ResumePoint",
    "read_run_config",
    "check_same_run",
    "checkpoint_steps",
    "load_resume_point",
    "drop_discarded_branch",
]


class ResumeError(ValueError):
    """A run cannot be resumed as asked; the message is one line saying why and what to do."""


@dataclass
class ResumePoint:
    """The checkpoint set a run resumes from, loaded."""

    checkpoint: Path
    steps: int
    model: Any
    vecnormalize: Any | None = None
    """the VecNormalize object (without its venv: call ``set_venv``), or None"""
    replay_buffer_loaded: bool = False
    warnings: list[str] = field(default_factory=list)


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


def checkpoint_steps(run: str | Path, prefix: str = "rl_model") -> list[int]:
    """The steps of the checkpoint zips of a run, newest first."""
    steps = []
    for p in (Path(run) / "checkpoints").glob(f"{prefix}_*_steps.zip"):
        m = re.fullmatch(rf"{re.escape(prefix)}_(\d+)_steps\.zip", p.name)
        if m:
            steps.append(int(m.group(1)))
    return sorted(steps, reverse=True)


def _check_zip(path: Path) -> str | None:
    """Why an SB3 model zip is unusable, or None."""
    if not path.exists():
        return "missing"
    if path.stat().st_size == 0:
        return "empty"
    if not zipfile.is_zipfile(path):
        return "not a zip file (truncated?)"
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if "data" not in names or "policy.pth" not in names:
                return "not an SB3 model (no data or policy.pth)"
            bad = z.testzip()
            if bad is not None:
                return f"damaged member {bad}"
    except (zipfile.BadZipFile, OSError, EOFError) as err:
        return f"unreadable ({err})"
    return None


def _load_pickle(path: Path) -> tuple[Any | None, str | None]:
    if not path.exists():
        return None, "missing"
    try:
        with path.open("rb") as f:
            return pickle.load(f), None
    except Exception as err:  # noqa: BLE001 -- any unpickling failure means "unusable"
        return None, f"unreadable ({type(err).__name__}: {err})"


def load_resume_point(
    run: str | Path,
    algo_cls,
    *,
    device: str = "cpu",
    vecnormalize: bool,
    replay_buffer: bool,
    partial: bool = False,
) -> ResumePoint | None:
    """Load the newest complete checkpoint set of a run.

    A set is complete when its model zip loads and, where the run uses them, its VecNormalize
    statistics and replay buffer load. Damaged or incomplete newer sets are skipped with one
    warning line (in ``ResumePoint.warnings``). If no set is complete, ``partial=True`` resumes
    from the newest loadable model zip without the missing pieces (fresh VecNormalize
    statistics, an empty replay buffer), with a warning saying so.

    Returns:
        The loaded ResumePoint, or None if the run has no checkpoint at all.

    Raises:
        ResumeError: there are checkpoints but none can be resumed from (as asked).
    """
    run = Path(run)
    steps_list = checkpoint_steps(run)
    if not steps_list:
        return None
    skipped: list[str] = []
    partial_candidate: tuple[int, list[str]] | None = None
    for steps in steps_list:
        paths = checkpoint_paths(run / "checkpoints", steps)
        problem = _check_zip(paths["model"])
        if problem is not None:
            skipped.append(f"{paths['model'].name}: {problem}")
            continue
        vec, missing = _load_extras(paths, vecnormalize=vecnormalize, replay_buffer=replay_buffer)
        if missing:
            skipped.append(f"{paths['model'].name}: {', '.join(missing)}")
            if partial_candidate is None:
                partial_candidate = (steps, missing)
            continue
        try:
            model = algo_cls.load(paths["model"], device=device)
        except Exception as err:  # noqa: BLE001 -- a zip that does not load is a damaged set
            skipped.append(f"{paths['model'].name}: does not load ({type(err).__name__}: {err})")
            continue
        point = _resume_point(paths, steps, model, vec, replay_buffer=replay_buffer)
        if skipped:
            point.warnings.append(
                f"warning: skipping {len(skipped)} newer checkpoint(s) that cannot be resumed from "
                f"({'; '.join(skipped)}); resuming from {paths['model'].name}"
            )
        return point
    if partial and partial_candidate is not None:
        return _load_partial(run, *partial_candidate, algo_cls, device, vecnormalize, replay_buffer)
    hint = (
        "pass --resume-partial to resume without the missing pieces, or --overwrite to start over"
        if partial_candidate is not None and not partial
        else "use --overwrite to start over"
    )
    raise ResumeError(f"cannot resume {run}: no complete checkpoint ({'; '.join(skipped)}); {hint}")


def _load_extras(
    paths: dict[str, Path], *, vecnormalize: bool, replay_buffer: bool
) -> tuple[Any | None, list[str]]:
    """(the set's VecNormalize statistics or None, what of the pieces the run uses is missing
    or unusable -- one "<file> <why>" each). The replay buffer is only checked here; it is
    loaded into the model by ``_resume_point``."""
    from stable_baselines3.common.buffers import ReplayBuffer
    from stable_baselines3.common.vec_env import VecNormalize

    vec, missing = None, []
    for used, key, kind, what in (
        (vecnormalize, "vecnormalize", VecNormalize, "not VecNormalize statistics"),
        (replay_buffer, "replay_buffer", ReplayBuffer, "not a replay buffer"),
    ):
        if not used:
            continue
        obj, why = _load_pickle(paths[key])
        if why is None and not isinstance(obj, kind):
            why = what
        if why is not None:
            missing.append(f"{paths[key].name} {why}")
        elif key == "vecnormalize":
            vec = obj
    return vec, missing


def _resume_point(paths: dict[str, Path], steps: int, model, vec, *, replay_buffer: bool) -> ResumePoint:
    """The loaded set as a ResumePoint, its replay buffer loaded into ``model`` if asked."""
    if replay_buffer:
        model.load_replay_buffer(paths["replay_buffer"])
    return ResumePoint(paths["model"], steps, model, vec, replay_buffer_loaded=replay_buffer)


def _load_partial(
    run: Path, steps: int, missing: list[str], algo_cls, device: str, vecnormalize: bool, replay_buffer: bool
) -> ResumePoint:
    """``--resume-partial``: the newest set whose model loads, with whichever of its
    VecNormalize statistics and replay buffer are usable, and a warning naming the rest."""
    paths = checkpoint_paths(run / "checkpoints", steps)
    vec = None
    if vecnormalize and not any("vecnormalize" in m for m in missing):
        vec, _ = _load_pickle(paths["vecnormalize"])
    model = algo_cls.load(paths["model"], device=device)
    with_buffer = replay_buffer and not any("replay_buffer" in m for m in missing)
    point = _resume_point(paths, steps, model, vec, replay_buffer=with_buffer)
    point.warnings.append(
        f"warning: --resume-partial: resuming from {paths['model'].name} without "
        f"{', '.join(missing)} (fresh statistics / empty buffer)"
    )
    return point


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
            kept = [r for r in read_jsonl(path) if _keep(float(r.get("timesteps", 0)), steps)]
            atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in kept))
    npz = run / "eval" / "evaluations.npz"
    if npz.exists():
        try:
            with np.load(npz) as old:
                data = {k: old[k] for k in old.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile):
            data = None  # a damaged log cannot be continued; the new one starts afresh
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
        atomic_save(folder / new.name, lambda tmp, new=new: new.replace(tmp))
        staging.rmdir()
        for old in olds:
            if old.name != new.name:
                old.unlink()
