"""Crash-safe files of a run folder: atomic writes, append-only logs, a single-writer lock.

A training run (or a benchmark) is killed at any moment -- ``kill -9``, a full disk, a power
cut. What it leaves behind must be either the previous complete file or the new complete
file, never half of one, and two processes must never write one run folder at once.

| name                               | what it does                                                   |
|------------------------------------|----------------------------------------------------------------|
| ``atomic_write_bytes(path, data)`` | write ``data`` to a temporary name in the same folder, fsync,  |
|                                    | ``os.replace`` onto ``path`` (and fsync the folder)            |
| ``atomic_write_text(path, text)``  | the same for text (UTF-8)                                      |
| ``atomic_save(path, save_fn)``     | ``save_fn(tmp_path)`` writes the file (e.g. ``model.save``),   |
|                                    | then it is fsynced and renamed onto ``path``                   |
| ``append_jsonl(path, record)``     | append one JSON line, flush and fsync                          |
| ``read_jsonl(path)``               | the records of a JSON-lines file, skipping a torn last line    |
| ``RunLock(run_dir)``               | context manager holding ``fcntl.flock`` on ``run_dir/.lock``;  |
|                                    | a second holder gets ``RunLockedError`` (a ``RuntimeError``)   |

The temporary name is ``.<stem>.tmp-<pid>-<random><suffix>``: hidden, in the same folder (so
the rename is atomic on POSIX file systems), and keeping the final suffix so that writers which
append one when it is missing (SB3's ``save``) write exactly the name they are given. Globs
over final names (``rl_model_*_steps.zip``) never see a temporary file.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_save",
    "append_jsonl",
    "read_jsonl",
    "RunLock",
    "RunLockedError",
    "DiskFullError",
    "temporary_path",
]


class DiskFullError(OSError):
    """A run file could not be written because the disk (or the quota) is full; one line."""


def _disk_full(err: OSError, path: Path) -> OSError:
    """``err`` as a one-line DiskFullError if it says the disk is full, else ``err`` itself."""
    if isinstance(err, DiskFullError) or err.errno not in (errno.ENOSPC, errno.EDQUOT):
        return err
    return DiskFullError(
        err.errno,
        f"the disk is full: cannot write {path} ({err.strerror or err}); free some space and rerun "
        "(a training run continues with --resume; the previous file is intact)",
    )


#: the rename that publishes a file (one name, so a fault test can inject at every rename)
_rename = os.replace


def temporary_path(path: str | Path) -> Path:
    """A fresh hidden temporary name next to ``path`` with the same suffix."""
    path = Path(path)
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}-{secrets.token_hex(4)}{path.suffix}")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # some file systems do not allow fsync on a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_save(path: str | Path, save_fn: Callable[[Path], Any]) -> Path:
    """Write ``path`` all-or-nothing: ``save_fn(tmp)`` writes a temporary file, which is then
    fsynced and renamed onto ``path``. Creates the parent folder.

    Args:
        path: the final file name.
        save_fn: called with the temporary path (same folder and suffix as ``path``); must
            write exactly that file (e.g. ``lambda p: model.save(p)``).

    Returns:
        ``path`` as a Path.

    Raises:
        FileNotFoundError: ``save_fn`` returned without writing the temporary file.
        Whatever ``save_fn`` raises; the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        save_fn(tmp)
        if not tmp.exists():
            raise FileNotFoundError(f"atomic_save: the save function did not write {tmp} (for {path})")
        _fsync_file(tmp)
        _rename(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(err, OSError) and _disk_full(err, path) is not err:
            raise _disk_full(err, path) from None
        raise
    _fsync_dir(path.parent)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` all-or-nothing (temporary name, fsync, ``os.replace``)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"atomic_write_bytes: data must be bytes, got {type(data).__name__}")
    return atomic_save(path, lambda tmp: Path(tmp).write_bytes(bytes(data)))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` all-or-nothing."""
    if not isinstance(text, str):
        raise TypeError(f"atomic_write_text: text must be a str, got {type(text).__name__}")
    return atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(value: Any) -> Any:
    """numpy scalars and arrays, tuples and paths as JSON (no numpy import needed here)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (tuple, set, frozenset)):
        return list(value)
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) as JSON")


def append_jsonl(path: str | Path, record: dict) -> None:
    """Append ``record`` as one JSON line to ``path`` (created with its folder), then flush
    and fsync, so a finished call survives a crash. A crash during the call can leave a torn
    last line, which ``read_jsonl`` skips."""
    if not isinstance(record, dict):
        raise TypeError(f"append_jsonl: record must be a dict, got {type(record).__name__}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(record, default=_json_default, allow_nan=True) + "\n"
    if path.exists() and path.stat().st_size > 0:
        with path.open("rb") as r:  # a torn line left by a crash must not swallow this record
            r.seek(-1, os.SEEK_END)
            if r.read(1) != b"\n":
                line = "\n" + line
    try:
        with path.open("a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
    except OSError as err:
        if _disk_full(err, path) is not err:
            raise _disk_full(err, path) from None
        raise


def read_jsonl(path: str | Path) -> list[dict]:
    """The records of a JSON-lines file; lines that do not parse (a torn write) are skipped.
    A missing file gives []."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


class RunLockedError(RuntimeError):
    """Another process holds the run folder's lock."""


class RunLock:
    """Exclusive, non-blocking lock on a run folder (``fcntl.flock`` on ``run_dir/.lock``).

    The lock is held from ``__enter__`` (or ``acquire``) to ``__exit__`` (or ``release``) and
    dies with the process, so a killed run never leaves a stale lock. The lock file holds the
    holder's pid, for the error message.

        with RunLock("runs/my-run"):
            ...  # only this process writes runs/my-run

    Raises:
        RunLockedError: the folder is locked by another process (or another RunLock of this
            one); the message is one line naming the folder and the holder's pid.
        agents.runs.trust.RunFolderError: ``.lock`` or any other entry of the folder is a
            symbolic link (one line; nothing is written through it).
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / ".lock"
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> RunLock:
        if self._fd is not None:
            return self
        from agents.runs.trust import RunFolderError, refuse_symlinks

        self.run_dir.mkdir(parents=True, exist_ok=True)
        try:  # O_NOFOLLOW: a .lock that is a symbolic link is refused, never truncated through
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as err:
            if err.errno == errno.ELOOP or self.path.is_symlink():
                raise RunFolderError(
                    f"{self.path} is a symbolic link; a run folder may hold none (nothing outside it "
                    "is touched): remove it, or choose another --out"
                ) from None
            raise
        if not os.path.samestat(os.fstat(fd), os.lstat(self.path)):  # pragma: no cover - a race
            os.close(fd)
            raise RunFolderError(f"{self.path} changed while it was opened; retry")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "unknown"
            finally:
                os.close(fd)
            raise RunLockedError(
                f"{self.run_dir} is in use by another process (pid {holder}); "
                "wait for it to finish or choose another --out"
            ) from None
        try:  # held: no other writer can add a link from now on; refuse any already there
            refuse_symlinks(self.run_dir)
        except RunFolderError:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:  # pragma: no cover - safety net
        with contextlib.suppress(Exception):
            self.release()
