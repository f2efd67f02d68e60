"""Resuming an SB3 run: the newest checkpoint set whose model zip, VecNormalize statistics and
replay buffer all load (falling back one set with a warning line); see ``agents.runs.resume``
for what is common to every backend (the config check, dropping the discarded branch)."""

from __future__ import annotations

import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.runs.checkpoints import SB3_CHECKPOINTS, find_checkpoints
from agents.runs.resume import ResumeError, require_trusted
from agents.sb3.callbacks import checkpoint_paths
from agents.sb3.weights import ModelFileError, check_sizes

__all__ = ["ResumePoint", "checkpoint_steps", "load_resume_point"]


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


def checkpoint_steps(run: str | Path) -> list[int]:
    """The steps of the checkpoint zips of a run, newest first (``agents.runs.checkpoints``)."""
    return [steps for steps, _ in find_checkpoints(run, SB3_CHECKPOINTS)]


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
            check_sizes(path, z.infolist())  # a zip bomb is refused before testzip decompresses it
            bad = z.testzip()
            if bad is not None:
                return f"damaged member {bad}"
    except (zipfile.BadZipFile, OSError, EOFError) as err:
        return f"unreadable ({err})"
    except ModelFileError as err:
        return str(err)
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
    require_trusted(run)  # everything below unpickles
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
