"""The one ``--set KEY=VALUE`` grammar of every command line (``swarm-env``, ``train``, benchmarks).

Each item is ``key=value``. The value is read as JSON first, then as one of a few literals,
else kept as the text itself:

| you write                                  | you get                                   |
|--------------------------------------------|-------------------------------------------|
| ``radius=50``, ``k_a=1.5``, ``dt=1e-2``    | 50, 1.5, 0.01 (JSON numbers)              |
| ``residual=true``, ``residual=false``      | True, False (JSON)                        |
| ``residual=True``, ``residual=False``      | True, False (literals)                    |
| ``settle_time=null``, ``=None``, ``=none`` | None (JSON null; literals None, none)     |
| ``shape=[[0,0],[2,0],[1,2]]``              | a list of vertices (JSON array)           |
| ``reward_weights={"collision": 30}``       | a dict (JSON object; quote it in a shell) |
| ``shape=star``, ``shape="star"``           | the string "star"                         |

Several items may follow one ``--set`` and ``--set`` may be repeated: ``--set a=1 b=2`` and
``--set a=1 --set b=2`` are the same. A key given twice is an error. Importing this module
needs nothing beyond the standard library (no torch, no numpy).

``OneLineParser`` is the ``argparse.ArgumentParser`` of every ``swarm-env`` command: a usage
error prints one line, ``<prog>: error: ... (see <prog> --help)``, and exits with status 2.

    from swarm_env.overrides import parse_overrides
    parse_overrides(["radius=50", "residual=True", 'reward_weights={"collision": 30}'])
    # {'radius': 50, 'residual': True, 'reward_weights': {'collision': 30}}
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Iterable
from typing import Any

__all__ = [
    "parse_overrides",
    "parse_override",
    "parse_value",
    "add_set_argument",
    "OneLineParser",
    "LITERALS",
]

# the non-JSON spellings accepted (Python's, and a lower-case none)
LITERALS: dict[str, Any] = {"True": True, "False": False, "None": None, "none": None}

_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def parse_value(text: str) -> Any:
    """A value of ``key=value``: JSON, else a literal of ``LITERALS``, else ``text`` itself."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    except (ValueError, RecursionError) as err:  # a number of > 4300 digits, nesting beyond the stack
        raise ValueError(
            f"--set: {_brief(text)} is not a usable value ({type(err).__name__}: {err})"[:300]
        ) from None
    stripped = text.strip()
    if stripped in LITERALS:
        return LITERALS[stripped]
    if stripped and stripped[0] in "[{":
        raise ValueError(
            f"--set: {text!r} looks like JSON but does not parse (use double quotes for strings)"
        )
    return text


def _brief(text: str) -> str:
    return repr(text) if len(text) <= 40 else f"{text[:18]!r}...{text[-18:]!r} ({len(text)} characters)"


def parse_override(item: str) -> tuple[str, Any]:
    """``"radius=50"`` -> ``("radius", 50)``; ValueError unless the item is ``key=value`` (the
    message names the key when the value does not parse)."""
    key, sep, raw = str(item).partition("=")
    key = key.strip()
    if not sep or not _KEY.fullmatch(key):
        raise ValueError(f"--set expects key=value (e.g. radius=50), got {_brief(str(item))}")
    try:
        return key, parse_value(raw.strip())
    except ValueError as err:
        raise ValueError(f"{err} (for {key})") from None


def parse_overrides(items: Iterable[str] | None) -> dict[str, Any]:
    """``["radius=50", "shape=star", "residual=true"]`` -> ``{"radius": 50, "shape": "star",
    "residual": True}``. Items may also be already-parsed ``(key, value)`` pairs.

    Raises:
        ValueError: an item is not ``key=value``, a key is given twice, or a value starts
            like JSON but does not parse.
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, value = item if isinstance(item, tuple) else parse_override(item)
        if key in out:
            raise ValueError(f"--set: {key!r} is given twice ({out[key]!r} and {value!r})")
        out[key] = value
    return out


def _argparse_item(item: str) -> tuple[str, Any]:
    try:
        return parse_override(item)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_set_argument(parser: argparse.ArgumentParser, help: str = "scenario/env overrides", **kw) -> None:
    """Add ``--set KEY=VALUE [KEY=VALUE ...]`` (repeatable) to ``parser``; ``args.<dest>`` is a
    list of (key, value) pairs for ``parse_overrides`` (default dest "set")."""
    parser.add_argument(
        "--set",
        nargs="+",
        action="extend",
        type=_argparse_item,
        default=[],
        metavar="KEY=VALUE",
        help=help + " (JSON values; --set a=1 b=2 or --set a=1 --set b=2; see swarm_env/overrides.py)",
        **kw,
    )


class OneLineParser(argparse.ArgumentParser):
    """argparse with one-line errors: ``<prog>: error: <message> (see <prog> --help)``, exit 2."""

    def error(self, message: str):  # argparse's hook for usage errors
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
