"""What a run folder may make this code do: nothing but read data. Backend-neutral.

A run folder is often received (a tarball, a shared drive): everything in it is written by
someone else. The rules every backend follows, with the helpers that enforce them:

| name                                   | what it does                                                |
|----------------------------------------|-------------------------------------------------------------|
| ``trust_pickle()``                     | ``SWARM_ENV_TRUST_PICKLE`` is ``1``/``true``/``yes`` (only) |
| ``read_member(path, name)``            | a zip member's bytes, decompressed in bounded chunks: never |
|                                        | past its declared size nor ``MAX_BYTES`` (a lying central   |
|                                        | directory or a deflate bomb stops at the bound)             |
| ``torch_load_bytes(raw, where, ...)``  | a ``torch.save`` file read with ``weights_only=True`` after |
|                                        | checking it is a zip of *stored* records (no nested deflate)|
|                                        | whose tensor data fits the size the config implies          |
| ``check_net_arch(arch, ...)``          | hidden sizes bounded (width, depth, parameter count) before |
|                                        | any network is allocated from config.json                   |
| ``refuse_symlinks(run)``               | a one-line ``RunFolderError`` if any entry of the folder is |
|                                        | a symbolic link (nothing outside a run folder is touched)   |
| ``sign_folder`` / ``folder_signature_problem`` | an HMAC-SHA256 of a folder's manifest with a per-user key |
|                                        | kept outside every run folder: RLlib's pickled checkpoints  |
|                                        | are restored only when this user's key signed them          |
"""

from __future__ import annotations

import hashlib
import hmac
import io
import json
import os
import secrets
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = [
    "TRUST_ENV", "KEY_ENV", "MAX_BYTES", "MAX_RATIO", "MAX_WIDTH", "MAX_LAYERS", "MAX_PARAMS",
    "ModelFileError", "RunFolderError", "check_model_zip", "net_arch_of", "npz_headers", "trust_pickle", "check_sizes", "read_member", "check_torch_bytes",
    "torch_load_bytes", "torch_load_file", "check_net_arch", "mlp_parameters", "refuse_symlinks",
    "key_path", "user_key", "sign_folder", "folder_signature_problem", "SIGNATURE",
]  # fmt: skip

TRUST_ENV = "SWARM_ENV_TRUST_PICKLE"
#: the per-user signing key's file (default ``$XDG_CONFIG_HOME/swarm-env/run-signing.key``)
KEY_ENV = "SWARM_ENV_KEY_FILE"
#: the largest decompressed size of a model file (all members) read; past it the file is refused
MAX_BYTES = 1 << 30
#: the largest compression ratio of a member (zip bombs compress far more than weights do)
MAX_RATIO = 200
#: config.json's network sizes: the widest hidden layer, the most hidden layers, the most weights
MAX_WIDTH = 4096
MAX_LAYERS = 8
MAX_PARAMS = 1 << 24
#: the hidden layers of a run that names none (``RunArgs.net_arch``'s default)
NET_ARCH = (64, 64)
SIGNATURE = "signature.json"
_CHUNK = 1 << 20


class ModelFileError(ValueError):
    """A model file cannot be used; the message is one line naming the file and why."""


class RunFolderError(ValueError):
    """A run folder holds something this code refuses to follow (a symbolic link); one line."""


def trust_pickle(flag: bool = False) -> bool:
    """True if pickles of a run folder may be read: ``flag``, or ``SWARM_ENV_TRUST_PICKLE`` set
    to ``1``, ``true`` or ``yes`` (any case). Every other value (``0``, ``false``, ``no``,
    ``off``, empty) means no."""
    return bool(flag) or os.environ.get(TRUST_ENV, "").strip().lower() in ("1", "true", "yes")


# ---------------------------------------------------------------------------------- zips
def check_sizes(path: str | Path, infos: list[zipfile.ZipInfo]) -> None:
    """ModelFileError if the zip's members declare more than ``MAX_BYTES`` or one member
    compresses more than ``MAX_RATIO`` to 1. (The declared sizes are not trusted to bound
    what is decompressed: ``read_member`` stops at them.)"""
    total = sum(i.file_size for i in infos)
    if total > MAX_BYTES:
        raise ModelFileError(f"{path} would decompress to {total:,} bytes (> {MAX_BYTES:,}); refused")
    for i in infos:
        if i.file_size > MAX_RATIO * max(i.compress_size, 1) and i.file_size > 1 << 20:
            raise ModelFileError(
                f"{path}: member {i.filename} compresses {i.file_size / max(i.compress_size, 1):.0f}:1 "
                "(a zip bomb?); refused"
            )


def read_member(path: str | Path, name: str, limit: int = MAX_BYTES) -> bytes:
    """The bytes of member ``name`` of the zip ``path``, decompressed a MiB at a time and
    refused (ModelFileError, one line) as soon as they pass the member's declared size or
    ``limit``: a central directory that understates a size, or a bomb, never gets further."""
    try:
        with zipfile.ZipFile(path) as z:
            info = z.getinfo(name)
            bound = min(int(info.file_size), int(limit))
            out = bytearray()
            with z.open(info) as f:
                while True:
                    block = f.read(_CHUNK)
                    if not block:
                        break
                    out += block
                    if len(out) > bound:
                        raise ModelFileError(
                            f"{path}: member {name} decompresses past {bound:,} bytes (its declared size "
                            "or the limit); refused"
                        )
            return bytes(out)
    except ModelFileError:
        raise
    except KeyError:
        raise ModelFileError(f"{path} has no member {name}") from None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError, NotImplementedError) as err:
        raise ModelFileError(
            f"{path}: {name} is damaged ({type(err).__name__}: {err}); use another checkpoint"
        ) from None


def check_torch_bytes(raw: bytes, where: str, max_data: int | None = None) -> None:
    """ModelFileError (one line, naming ``where``) unless ``raw`` is a ``torch.save`` zip whose
    every record is stored uncompressed with its declared size (so nothing inside can expand,
    and no record is larger than the file), whose tensor data totals at most ``max_data``
    bytes (the size the run's config implies) and whose records match their CRC-32 (a
    damaged byte is refused), all checked before torch reads any of it."""
    if len(raw) > MAX_BYTES:
        raise ModelFileError(f"{where} has {len(raw):,} bytes (> {MAX_BYTES:,}); refused")
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
        raise ModelFileError(
            f"{where} is not a torch weights file (truncated or damaged? {type(err).__name__}); "
            "use another checkpoint"
        ) from None
    packed = [i.filename for i in infos if i.compress_type != zipfile.ZIP_STORED]
    if packed:
        raise ModelFileError(f"{where}: record {packed[0]} is compressed (torch never writes that); refused")
    lying = [
        i.filename
        for i in infos
        if i.file_size != i.compress_size or i.header_offset + i.file_size > len(raw)
    ]
    if lying:
        raise ModelFileError(f"{where}: record {lying[0]} declares a size the file does not hold; refused")
    data = sum(i.file_size for i in infos if "/data/" in i.filename and not i.filename.endswith(".pkl"))
    if max_data is not None and data > max_data:
        raise ModelFileError(
            f"{where} holds {data:,} bytes of tensors, more than the {max_data:,} its config.json's network "
            "needs; refused"
        )
    try:  # every record carries a CRC-32: a flipped byte is found here (stored: no expansion)
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            bad = z.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
        raise ModelFileError(f"{where} is damaged ({type(err).__name__}); use another checkpoint") from None
    if bad is not None:
        raise ModelFileError(f"{where}: record {bad} fails its checksum (damaged); use another checkpoint")


def check_model_zip(path: str | Path, members: tuple[str, ...] = ("policy.pth",)) -> set[str]:
    """Raise ModelFileError (one line) unless ``path`` is a readable zip holding ``members``
    whose decompressed size stays under ``MAX_BYTES`` and no member compresses more than
    ``MAX_RATIO`` to 1; returns the names of its members."""
    path = Path(path)
    if path.is_dir():
        raise ModelFileError(f"{path} is a folder, not a model zip; pass the run folder or a .zip file")
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path} is not a zip file (truncated or damaged?); use another checkpoint")
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
        raise ModelFileError(f"{path} is unreadable ({err}); use another checkpoint") from None
    names = {i.filename for i in infos}
    missing = [m for m in members if m not in names]
    if missing:
        raise ModelFileError(f"{path} is not a model file of this kind (no {', '.join(missing)})")
    check_sizes(path, infos)
    return names


def torch_load_bytes(raw: bytes, where: str, max_data: int | None = None) -> Any:
    """``torch.load(weights_only=True)`` of ``raw`` on the CPU after ``check_torch_bytes``;
    anything torch refuses is a one-line ModelFileError naming ``where``."""
    import torch

    check_torch_bytes(raw, where, max_data)
    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 -- weights_only refuses anything but tensors and plain data
        first = (str(err).strip().splitlines() or [type(err).__name__])[0][:160]
        raise ModelFileError(
            f"{where} is not plain weights ({type(err).__name__}: {first}); refused"
        ) from None


def torch_load_file(path: str | Path, max_data: int | None = None) -> Any:
    """``torch_load_bytes`` of the file ``path`` (at most ``MAX_BYTES``; one-line errors)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ModelFileError(f"{path} has {size:,} bytes (> {MAX_BYTES:,}); refused")
        raw = path.read_bytes()
    except ModelFileError:
        raise
    except OSError as err:
        raise ModelFileError(f"{path} cannot be read ({err.strerror or err})") from None
    return torch_load_bytes(raw, str(path), max_data)


def npz_headers(path: str | Path) -> dict[str, tuple[tuple[int, ...], Any]]:
    """(shape, dtype) of every array of an npz, from the .npy headers only (no data read);
    raises zipfile.BadZipFile / OSError / ValueError for a damaged file."""
    import numpy as np

    out = {}
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with z.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"npy version {version}")
            out[info.filename[: -len(".npy")]] = (tuple(shape), dtype)
    return out


# ---------------------------------------------------------------------------------- networks
def net_arch_of(config, in_dim: int | None = None) -> tuple[int, ...]:
    """config.json's net_arch (the shared argument; the RunArgs default if absent), bounded
    (``agents.runs.trust.check_net_arch``) before any network is built from it."""
    arch = config.arguments.get("net_arch", config.options.get("net_arch"))
    if arch is None:
        arch = NET_ARCH
    try:
        return check_net_arch(arch, in_dim, where="config.json: net_arch")
    except ValueError as err:
        raise ModelFileError(str(err)) from None


def mlp_parameters(sizes: Iterable[int]) -> int:
    """The weights and biases of an MLP through ``sizes`` (input, hidden..., output)."""
    sizes = list(sizes)
    return sum(a * b + b for a, b in zip(sizes, sizes[1:], strict=False))


def check_net_arch(
    arch: Any, in_dim: int | None = None, out_dim: int = 1, where: str = "net_arch"
) -> tuple[int, ...]:
    """``arch`` as a tuple of hidden sizes, or ValueError (one line naming ``where``) unless it
    has 1..``MAX_LAYERS`` integers in 1..``MAX_WIDTH`` and, with ``in_dim``, the MLP from
    ``in_dim`` to ``out_dim`` has at most ``MAX_PARAMS`` weights."""
    if (
        not isinstance(arch, (list, tuple))
        or not 1 <= len(arch) <= MAX_LAYERS
        or not all(isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= MAX_WIDTH for h in arch)
    ):
        shown = repr(arch)[:80]
        raise ValueError(
            f"{where} must be 1 to {MAX_LAYERS} layer sizes, each an integer in 1..{MAX_WIDTH}, got {shown}"
        )
    arch = tuple(int(h) for h in arch)
    if in_dim is not None and mlp_parameters((int(in_dim), *arch, int(out_dim))) > MAX_PARAMS:
        raise ValueError(
            f"{where} {list(arch)} with {in_dim} inputs has {mlp_parameters((int(in_dim), *arch, int(out_dim))):,} "
            f"weights (> {MAX_PARAMS:,}); refused"
        )
    return arch


# ---------------------------------------------------------------------------------- folders
def refuse_symlinks(run: str | Path) -> None:
    """RunFolderError (one line) if any entry inside ``run`` is a symbolic link, so that no
    write, rewrite or deletion in the folder can reach a file outside it."""
    run = Path(run)
    if not run.exists():
        return
    for root, dirs, files in os.walk(run, followlinks=False):
        for name in (*dirs, *files):
            p = Path(root, name)
            if p.is_symlink():
                raise RunFolderError(
                    f"{p} is a symbolic link; a run folder may hold none (nothing outside it is "
                    "touched): remove it, or choose another --out"
                )


def key_path() -> Path:
    """The per-user signing key: ``$SWARM_ENV_KEY_FILE``, else
    ``$XDG_CONFIG_HOME/swarm-env/run-signing.key`` (``~/.config`` by default)."""
    explicit = os.environ.get(KEY_ENV)
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "swarm-env" / "run-signing.key"


def user_key(create: bool = True) -> bytes | None:
    """This user's 32-byte signing key (created with mode 0600 on first use if ``create``), or
    None if there is none."""
    path = key_path()
    try:
        with open(path, "rb", opener=lambda p, f: os.open(p, f | os.O_NOFOLLOW)) as f:
            key = f.read(256)
        if len(key) >= 32:
            return key
    except FileNotFoundError:
        pass
    except OSError:
        return None
    if not create:
        return None
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    key = secrets.token_bytes(32)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(key)
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    return key


def _digest(folder: Path, key: bytes) -> str:
    """HMAC-SHA256 over the sorted (relative path, size, SHA-256) of every file but the signature."""
    h = hmac.new(key, digestmod=hashlib.sha256)
    for p in sorted(q for q in folder.rglob("*") if q.is_file() and q.name != SIGNATURE):
        rel = str(p.relative_to(folder))
        sha = hashlib.sha256()
        with p.open("rb") as f:
            for block in iter(lambda: f.read(_CHUNK), b""):
                sha.update(block)
        h.update(f"{rel}\0{p.stat().st_size}\0{sha.hexdigest()}\n".encode())
    return h.hexdigest()


def sign_folder(folder: str | Path) -> Path:
    """``folder/signature.json``: this user's HMAC of every file in ``folder``."""
    folder = Path(folder)
    key = user_key(create=True)
    assert key is not None
    path = folder / SIGNATURE
    path.write_text(json.dumps({"hmac_sha256": _digest(folder, key)}))
    return path


def folder_signature_problem(folder: str | Path, run: str | Path | None = None) -> str | None:
    """Why ``folder`` (inside the run folder ``run``, default ``folder`` itself) is not signed
    by this user's key, which must lie outside the run folder; None if it is."""
    folder = Path(folder)
    path = key_path()
    try:
        if path.resolve().is_relative_to(Path(run if run is not None else folder).resolve()):
            return f"the signing key {path} lies inside the run folder"
    except OSError:
        return "the signing key cannot be located"
    key = user_key(create=False)
    if key is None:
        return f"there is no signing key ({path}): this user signed nothing"
    try:
        expected = json.loads((folder / SIGNATURE).read_text(encoding="utf-8"))["hmac_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        return f"it has no {SIGNATURE} made by this user"
    refuse_symlinks(folder)
    if not isinstance(expected, str) or not hmac.compare_digest(expected, _digest(folder, key)):
        return f"its {SIGNATURE} was not made with this user's key (received from elsewhere, or changed)"
    return None
