"""The checkpoints of an RLlib run folder: naming, finding the newest complete one, saving atomically.

    checkpoints/rllib_<t>_steps/      an ``Algorithm.save_to_path`` folder at t robot-steps

A checkpoint folder is written under a hidden temporary name in ``checkpoints/`` and renamed
into place when ``save_to_path`` has returned, so a final name always holds a complete
checkpoint (``rllib_checkpoint.json`` is the mark RLlib writes); a killed save leaves only a
hidden temporary folder, which the next ``--resume`` deletes. Ray-free (``agents.runs.resolve``
uses it to find a run's model).

``save_checkpoint`` also writes, inside the folder before it is renamed:

- ``policy_weights.npz``: the shared policy's RLModule weights (read back from the module
  state RLlib has just pickled, by this process), what evaluation loads -- no pickle is read
  from a run folder to evaluate it (``agents.rllib.policy``);
- ``manifest.json``: the size and SHA-256 of every file, which ``is_checkpoint`` checks, so a
  checkpoint damaged afterwards (truncated learner_group files, a lost file) is skipped by
  ``latest_checkpoint`` -- ``--resume`` and evaluate fall back to the newest whole one, with
  one warning line naming what was skipped.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

from agents.runs.checkpoints import RLLIB_CHECKPOINTS, find_checkpoints
from agents.runs.trust import SIGNATURE, sign_folder

__all__ = [
    "checkpoint_dir", "checkpoint_steps", "latest_checkpoint", "is_checkpoint", "checkpoint_problem",
    "atomic_save_dir", "save_checkpoint", "WEIGHTS", "MANIFEST",
]  # fmt: skip

MARK = "rllib_checkpoint.json"
MANIFEST = "manifest.json"
WEIGHTS = "policy_weights.npz"
#: the shared policy's module state inside an Algorithm checkpoint (RLlib's layout)
MODULE_STATE = Path("learner_group", "learner", "rl_module", "shared_policy", "module_state.pkl")


def checkpoint_dir(run: str | Path, steps: int) -> Path:
    """``run/checkpoints/rllib_<steps>_steps``."""
    return RLLIB_CHECKPOINTS.path(run, steps)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.name not in (MANIFEST, SIGNATURE))


def write_manifest(folder: str | Path) -> Path:
    """``folder/manifest.json``: {relative path: [size, sha256]} of every file in ``folder``."""
    folder = Path(folder)
    entries = {str(p.relative_to(folder)): [p.stat().st_size, _sha256(p)] for p in _files(folder)}
    path = folder / MANIFEST
    path.write_text(json.dumps(entries, indent=1))
    return path


def checkpoint_problem(path: str | Path) -> str | None:
    """Why ``path`` is not a whole Algorithm checkpoint folder, or None. With a manifest every
    file it lists must be there with its size and SHA-256; without (an older run) RLlib's mark
    and the learner group must be there and no file may be empty."""
    path = Path(path)
    if not path.is_dir():
        return "not a folder"
    if not (path / MARK).exists() or not (path / "learner_group").is_dir():
        return f"no {MARK} or learner_group/ (an interrupted save)"
    manifest = path / MANIFEST
    if not manifest.exists():
        empty = [str(p.relative_to(path)) for p in _files(path) if p.stat().st_size == 0]
        return f"empty file(s) {empty[:3]}" if empty else None
    try:
        entries = json.loads(manifest.read_text())
        items = [(str(k), int(v[0]), str(v[1])) for k, v in entries.items()]
    except (ValueError, TypeError, AttributeError, IndexError, KeyError, OSError, RecursionError):
        return f"{MANIFEST} is damaged"
    for name, size, digest in items:
        f = path / name
        if not f.is_file():
            return f"{name} is missing"
        if f.stat().st_size != size:
            return f"{name} has {f.stat().st_size} bytes, {size} were written (truncated?)"
        if _sha256(f) != digest:
            return f"{name} differs from what was written (damaged)"
    return None


def is_checkpoint(path: str | Path) -> bool:
    """True for a whole Algorithm checkpoint folder (``checkpoint_problem`` is None)."""
    return checkpoint_problem(path) is None


def checkpoint_steps(run: str | Path) -> list[int]:
    """The steps of a run's complete checkpoints, newest first."""
    return [steps for steps, _ in find_checkpoints(run, RLLIB_CHECKPOINTS, is_checkpoint)]


def latest_checkpoint(run: str | Path, warn: bool = True) -> tuple[Path, int] | None:
    """The newest whole checkpoint of a run and its steps, or None (``agents.runs.checkpoints``).
    Newer damaged ones are skipped, with one warning line on stderr (``warn``) naming them."""
    skipped: list[str] = []
    for steps, path in find_checkpoints(run, RLLIB_CHECKPOINTS):
        problem = checkpoint_problem(path)
        if problem is None:
            if skipped and warn:
                print(
                    f"warning: skipping {len(skipped)} newer checkpoint(s) that cannot be used "
                    f"({'; '.join(skipped)}); using {path.name}",
                    file=sys.stderr,
                )
            return path, steps
        skipped.append(f"{path.name}: {problem}")
    return None


def atomic_save_dir(path: str | Path, save_fn: Callable[[Path], object]) -> Path:
    """``save_fn(tmp)`` writes a folder at a hidden temporary name next to ``path``; it then
    replaces ``path`` (an older folder of that name is removed first)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        save_fn(tmp)
        if path.exists():
            old = path.with_name(f".{path.name}.old-{secrets.token_hex(4)}")
            os.replace(path, old)
            shutil.rmtree(old, ignore_errors=True)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return path


def _write_weights(folder: Path) -> None:
    """``folder/policy_weights.npz`` from the shared policy's module state RLlib has just
    pickled into ``folder`` (this process wrote it: reading it here is reading our own data)."""
    import pickle

    import numpy as np

    state_file = folder / MODULE_STATE
    if not state_file.exists():
        return
    with state_file.open("rb") as f:
        state = pickle.load(f)  # noqa: S301 -- written by this process a moment ago
    arrays = {str(k): np.asarray(v) for k, v in state.items()}
    with (folder / WEIGHTS).open("wb") as f:
        # numpy's stub also types **arrays as savez's allow_pickle: bool (a keyword of numpy >= 2.1)
        np.savez(f, **arrays)  # type: ignore[arg-type]


def save_checkpoint(path: str | Path, algo) -> Path:
    """``algo.save_to_path`` into a temporary folder, plus ``policy_weights.npz`` and the
    manifest, renamed onto ``path`` (``atomic_save_dir``)."""

    def save(tmp: Path) -> None:
        algo.save_to_path(str(tmp.resolve()))
        _write_weights(tmp)
        write_manifest(tmp)
        sign_folder(tmp)  # this user's key: what lets --resume unpickle it (agents.runs.resume)

    return atomic_save_dir(path, save)
