"""The run procedure every backend follows, in one place: the lock, the folder, the resume
point, config.json, the resumed seed, the summary. A backend supplies how it learns, where it
resumes (``find``: the newest intact checkpoint, or None) and its versions.

| name                                   | what it does                                              |
|----------------------------------------|-----------------------------------------------------------|
| ``Hooks``                              | what a caller (FormationBench) adds to a run: one type    |
|                                        | for every backend                                         |
| ``in_run_folder(args, body, ...)``     | ``body(run)`` under the folder's ``RunLock`` (unless the  |
|                                        | caller holds it)                                          |
| ``prepare_folder(args, run, ...)``     | refuse / overwrite / resume: the config check, the resume |
|                                        | point (its warnings printed), what was logged after it    |
|                                        | dropped; never deletes anything when resuming fails       |
| ``write_config(args, run, ...)``       | config.json with the resumes and versions                 |
| ``resumed_seed(seed, steps)``          | the seed of a run resumed at ``steps`` (fresh, repeatable)|
| ``write_summary(run, **fields)``       | train_summary.json, atomically                            |
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from agents.runs.args import RunArgs

__all__ = ["Hooks", "in_run_folder", "prepare_folder", "write_config", "resumed_seed", "write_summary"]

P = TypeVar("P")


@dataclass
class Hooks:
    """What a caller that trains through a backend (FormationBench) adds to a run.

    Attributes:
        on_new_model: called with a freshly built model (not a resumed one) before learning,
            e.g. to zero-initialise its action mean (backends with a model object: sb3).
        callbacks: ``callbacks(vec) -> [callback, ...]`` added to the run's own (sb3).
        config_extra: further keys written into config.json (``RunConfig.extra``).
        policy_env_kwargs: the env options the trained policy is run with (config.json's
            ``env_kwargs``, what ``agents.runs.resolve`` reads), if not the training env's.
    """

    on_new_model: Callable[[Any], None] | None = None
    callbacks: Callable[[Any], list] | None = None
    config_extra: dict = field(default_factory=dict)
    policy_env_kwargs: dict | None = None

    def refuse(self, backend: str, names: tuple[str, ...]) -> None:
        """TypeError if any of ``names`` is set: the backend cannot honour it (every option
        takes effect or raises)."""
        given = [n for n in names if getattr(self, n) is not None]
        if given:
            raise TypeError(f"the {backend} backend does not support the hooks {given}")


def in_run_folder(args: RunArgs, body: Callable[[Path], Path], *, locked: bool = False) -> Path:
    """``body(run)`` holding the run folder's lock (``locked``: the caller already holds it)."""
    from agents.runs.files import RunLock

    run = args.run_dir
    if locked:
        return body(run)
    with RunLock(run):
        return body(run)


def prepare_folder(
    args: RunArgs,
    run: Path,
    backend: str,
    *,
    artefacts: tuple[str, ...],
    keys: tuple[str, ...],
    has_checkpoints: Callable[[Path], bool],
    find: Callable[[Path], P | None],
    steps_of: Callable[[P], int],
    say: Callable[[str], None] = print,
) -> tuple[P | None, list]:
    """Refuse, overwrite or resume the run in ``run``: (the resume point or None, the run's
    earlier resumes). Resuming checks config.json against ``args`` (``keys``), finds the resume
    point (``find`` raises ResumeError when checkpoints exist and none is intact: nothing is
    changed then) and drops what was logged after it."""
    from agents.runs.folder import check_resumable, clear_for_new_run, drop_after

    if not args.resume:
        clear_for_new_run(run, artefacts, overwrite=args.overwrite)
        return None, []
    history: list = []
    if (run / "config.json").exists() or has_checkpoints(run):
        history = check_resumable(args, run, backend, keys)  # a missing or broken config.json is an error
    point = find(run)
    if point is None:
        say(f"--resume: no checkpoint in {run / 'checkpoints'}; starting a new run")
    for line in getattr(point, "warnings", ()):
        print(line, file=sys.stderr)
    drop_after(run, 0 if point is None else steps_of(point))
    return point, history


def write_config(
    args: RunArgs, run: Path, backend: str, point: tuple[Path, int] | None, history: list, versions: dict,
    hooks: Hooks | None = None,
) -> None:  # fmt: skip
    """config.json (``agents.runs.config.RunConfig``): the arguments, env options (the hooks'
    ``policy_env_kwargs`` if given), the resumes (this one appended), versions, extra keys."""
    from agents.runs.folder import write_run_config

    hooks = hooks or Hooks()
    write_run_config(
        args,
        run,
        backend,
        point,
        history,
        versions,
        extra=hooks.config_extra,
        env_kwargs=hooks.policy_env_kwargs,
    )


def resumed_seed(seed: int, steps: int) -> int:
    """The seed of a run: ``seed`` itself from 0; resumed at ``steps``, a fresh but repeatable
    one drawn from (seed, steps), so the second part does not replay the first's episodes."""
    if steps == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(steps)]).generate_state(1)[0])


def write_summary(run: Path, **fields: Any) -> Path:
    """``run/train_summary.json`` (indented JSON), atomically."""
    from agents.runs.files import atomic_write_text

    return atomic_write_text(run / "train_summary.json", json.dumps(fields, indent=2))
