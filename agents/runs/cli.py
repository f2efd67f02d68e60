"""``swarm-env train [--backend sb3|rllib] ...`` / ``python -m agents.train``: pick the backend,
parse its argument dataclass (``RunArgs`` + the backend's options, ``--help`` generated from
the fields' docstrings), validate everything before the run folder is touched, train."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import sys
import typing
from typing import Any

from agents.runs.backend import backend_names, get_backend
from swarm_env.overrides import OneLineParser, add_set_argument, parse_overrides

__all__ = ["main", "split_backend", "field_parser", "field_help", "parse_args", "user_error"]


def field_help(cls: type) -> dict[str, str]:
    """The docstring under each field of the dataclass ``cls`` and of its bases, for --help."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(inspect.getsource(klass))
        except (OSError, TypeError):  # pragma: no cover - source unavailable
            continue
        body = tree.body[0].body  # type: ignore[attr-defined]
        for node, nxt in zip(body, body[1:], strict=False):
            if (
                isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
            ):  # fmt: skip
                out[node.target.id] = str(nxt.value.value)
    return out


def _base_type(hint: typing.Any) -> typing.Any:
    args = typing.get_args(hint)
    return next((a for a in args if a is not type(None)), hint) if args and type(None) in args else hint


def field_parser(parser: Any, cls: type, names: Any = None) -> Any:
    """Add --field-name for each field of the dataclass ``cls`` (or those in ``names``): its
    docstring as help; bools as --x/--no-x; ``overrides`` as --set KEY=VALUE; ``net_arch``
    comma-separated; a field with ``metadata["choices"]`` restricted to them. ``parser`` is an
    ``argparse.ArgumentParser`` or one of its argument groups; returns it."""
    helps = field_help(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if names is not None and f.name not in names:
            continue
        help_text = helps.get(f.name, "")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[operator]
        if f.name == "overrides":
            add_set_argument(parser, help=help_text, dest="overrides")
            continue
        flag = "--" + f.name.replace("_", "-")
        base = _base_type(hints[f.name])
        if base is bool:
            parser.add_argument(
                flag, dest=f.name, action=argparse.BooleanOptionalAction, default=default, help=help_text
            )
        elif f.name == "net_arch":
            parser.add_argument(
                flag, dest=f.name, default=default, help=help_text + " (comma-separated, e.g. 64,64)",
                type=lambda s: tuple(int(h) for h in s.split(",") if h.strip()),
            )  # fmt: skip
        else:
            choices = f.metadata.get("choices")
            parser.add_argument(
                flag, dest=f.name, type=base, default=default, help=help_text, choices=choices
            )
    return parser


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the help, the epilog's lines kept."""


def build_parser(backend_name: str) -> argparse.ArgumentParser:
    """argparse over the backend's argument dataclass, shared arguments and its own options in
    two groups."""
    from agents.runs.args import own_field_names, shared_field_names

    backend = get_backend(backend_name)
    parser = OneLineParser(
        prog="swarm-env train",
        description=f"Train one shared policy for every robot with the {backend_name} backend "
        f"(backends: {', '.join(backend_names())}; swarm-env train --backend NAME --help).",
        formatter_class=_Formatter,
        epilog=_other_backends(backend_name),
    )
    parser.add_argument(
        "--backend", choices=backend_names(), default=backend_name, help="the training backend"
    )
    field_parser(parser.add_argument_group("every backend"), backend.args_type, shared_field_names())
    field_parser(
        parser.add_argument_group(f"{backend_name} options"),
        backend.args_type,
        own_field_names(backend.args_type),
    )
    return parser


def _other_backends(current: str) -> str:
    """The other backends' own options, named, for the end of --help."""
    from agents.runs.args import own_field_names

    lines = []
    for name in backend_names():
        if name != current:
            own = own_field_names(get_backend(name).args_type)
            flags = ", ".join("--" + n.replace("_", "-") for n in own)
            lines.append(f"--backend {name} options (see swarm-env train --backend {name} --help): {flags}")
    return "\n".join(lines)


def parse_args(argv: list[str] | None, backend_name: str = "sb3"):
    """The backend's argument dataclass from command-line arguments."""
    ns = vars(build_parser(backend_name).parse_args(argv))
    ns.pop("backend", None)
    ns["overrides"] = parse_overrides(ns["overrides"])
    return get_backend(backend_name).args_type(**ns)


def user_error(err: BaseException) -> int:
    print(f"swarm-env train: error: {' '.join(str(err).split())}", file=sys.stderr)
    return 2


def split_backend(argv: list[str]) -> tuple[str, list[str]]:
    """(the ``--backend`` value, default "sb3"; the other arguments). Raises ValueError for an
    unknown backend or a missing value."""
    rest, backend, i = [], "sb3", 0
    while i < len(argv):
        a = argv[i]
        if a == "--backend" or a.startswith("--backend="):
            if "=" in a:
                backend = a.split("=", 1)[1]
            elif i + 1 < len(argv):
                backend, i = argv[i + 1], i + 1
            else:
                raise ValueError(f"--backend needs a value: one of {', '.join(backend_names())}")
        else:
            rest.append(a)
        i += 1
    get_backend(backend)  # unknown names raise
    return backend, rest


def _check_requirements(backend_name: str) -> None:
    """The backend's own packages first, so the install hint names the backend's extra."""
    from swarm_env.extras import require

    for module, extra in get_backend(backend_name).requires:
        require(module, extra, f"swarm-env train --backend {backend_name}")


def main(argv: list[str] | None = None) -> int:
    """Parse, validate (before the run folder is touched), train, print where the run is."""
    from agents.runs.files import DiskFullError, RunLockedError
    from agents.runs.folder import RunExistsError, TrainingInterrupted
    from agents.runs.resume import ResumeError
    from agents.runs.trust import ModelFileError, RunFolderError

    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        backend_name, _ = split_backend(argv)
    except ValueError as err:
        return user_error(err)
    _check_requirements(backend_name)
    try:
        args = parse_args(argv, backend_name)
        backend = get_backend(backend_name)
        backend.validate(args)
    except (TypeError, ValueError) as err:
        return user_error(err)
    try:
        run = backend.train(args)
    except (
        RunLockedError,
        RunExistsError,
        ResumeError,
        DiskFullError,
        RunFolderError,
        ModelFileError,
    ) as err:  # failures inside a library stay tracebacks
        return user_error(err)
    except TrainingInterrupted as err:  # Ctrl-C: a checkpoint was saved; one line, exit 130
        print(f"swarm-env train: {err}", file=sys.stderr)
        return 130
    print(f"saved {backend.model_path(run, run)} (evaluate with: swarm-env evaluate --policy {run})")
    return 0
