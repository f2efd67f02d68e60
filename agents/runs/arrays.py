"""Reading a run's ``.npz`` files (evaluation logs, RLlib policy weights) as data, checked first.

``np.load`` trusts each member's header: a header that declares a shape of 2**40 float64 (8 TiB)
in a file of a few hundred bytes makes it try to allocate 8 TiB and raise a MemoryError that
names no file. ``read_npz`` reads every header first and refuses, in one line naming the file
and the member, an array whose declared size is more than the member holds, more than
``MAX_NPZ_BYTES`` in all, or of object dtype (a pickle); then it loads with
``allow_pickle=False``.

| name                       | what                                                          |
|----------------------------|---------------------------------------------------------------|
| ``read_npz(path)``         | {name: array} of an ``.npz``; ``NpzFileError`` (one line)      |
| ``NpzFileError``           | a ``ValueError``: the file is not a readable ``.npz``          |
| ``MAX_NPZ_BYTES``          | the most the arrays of one file may hold (1 GiB)              |
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["read_npz", "NpzFileError", "MAX_NPZ_BYTES"]

MAX_NPZ_BYTES = 1 << 30
"""A run's evaluation log or policy weights hold megabytes; more than this is not one of ours."""


class NpzFileError(ValueError):
    """An ``.npz`` of a run folder that cannot be read as data; the message names the file."""


def _size(n: int) -> str:
    """Bytes for a message: "8 TiB", "1.5 GiB", "300 bytes"."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:,} bytes"


def _declared_bytes(z: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> int:
    """The bytes the member's .npy header declares (shape x itemsize), after checking that the
    member holds them and that the dtype is not an object (pickled) one."""
    where = f"{path} (member {info.filename!r})"
    with z.open(info) as f:
        try:
            version = np.lib.format.read_magic(f)
            header = (
                np.lib.format.read_array_header_1_0(f)
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0(f)
            )
        except (ValueError, EOFError, OSError, SyntaxError) as err:
            raise NpzFileError(f"{where} is not a numpy array ({type(err).__name__}: {err})"[:300]) from None
        offset = f.tell()
    shape, _, dtype = header
    if dtype.hasobject:
        raise NpzFileError(f"{where} holds Python objects (a pickle), which are not read")
    declared = math.prod(int(s) for s in shape) * dtype.itemsize
    held = info.file_size - offset
    if declared > held:
        raise NpzFileError(
            f"{where} declares {_size(declared)} (shape {tuple(shape)}, {dtype}) but holds "
            f"{_size(held)}: the file is damaged"
        )
    return declared


def read_npz(path: str | Path, max_bytes: int = MAX_NPZ_BYTES) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` at ``path`` by name (without the ``.npy``), read with
    ``allow_pickle=False`` after every header was checked (module docstring).

    Raises:
        NpzFileError: the file is missing, not a zip, damaged, declares more than it holds or
            more than ``max_bytes`` in all, or holds object arrays; one line naming the file.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            infos = [i for i in z.infolist() if not i.is_dir()]
            total = sum(_declared_bytes(z, i, path) for i in infos if i.filename.endswith(".npy"))
        if total > max_bytes:
            raise NpzFileError(
                f"{path} declares {_size(total)} of arrays, more than the {_size(max_bytes)} a run's file "
                "holds; refused"
            )
        with np.load(path, allow_pickle=False) as npz:
            return {k: np.array(npz[k]) for k in npz.files}
    except NpzFileError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as err:
        raise NpzFileError(f"{path} is not a readable .npz ({type(err).__name__}: {err})"[:300]) from None
