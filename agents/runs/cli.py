"""``swarm-env train [--backend sb3|rllib] ...`` / ``swarm-env train``: pick the backend,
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


def given_options(parser: argparse.ArgumentParser, argv: list[str] | None) -> set[str]:
    """The destinations of the options ``argv`` gives explicitly (not left to their default)."""
    import copy

    bare = copy.deepcopy(parser)
    for action in bare._actions:
        action.default = argparse.SUPPRESS
    return set(vars(bare.parse_args(argv)))


#: what a command controls about a run folder, never taken from (or compared with) its config
_CONTROL = ("out", "resume", "overwrite", "resume_partial", "backend")


def _jsonish(value: Any) -> Any:
    import json

    from baselines.evaluate import jsonable

    return json.loads(json.dumps(jsonable(value)))


def from_run_config(ns: dict, given: set[str], backend_name: str) -> dict:
    """``--resume``: the options not given come from the run's config.json; those given again
    that define the run (the backend's ``resume_keys``) must match it, else one ValueError
    naming them. Other options given (``--timesteps``, ``--max-minutes``, ...) win. A folder
    without a readable config.json is left to the backend's own resume check (one line too)."""
    from pathlib import Path

    from agents.runs.config import ConfigError, read_config

    args_type = get_backend(backend_name).args_type
    if ns.get("out"):
        run = Path(ns["out"])
    else:  # the default folder of these options (built without the resume flags)
        run = args_type(**{**ns, **{k: False for k in ("resume", "resume_partial") if k in ns}}).run_dir
    try:
        config = read_config(run)
    except ConfigError:
        return ns
    if config.backend != backend_name:
        return ns
    old = config.args
    keys = get_backend(backend_name).resume_keys
    differ = [
        k for k in keys if k in given and k in old and _jsonish(ns[k]) != _jsonish(old[k])
    ]  # fmt: skip
    if differ:
        shown = "; ".join(
            f"--{k.replace('_', '-')} {_jsonish(ns[k])!r} (the run: {old[k]!r})" for k in differ
        )
        raise ValueError(
            f"cannot resume {run} with other values of what defines the run: {shown}; leave them out "
            "to keep the run's (config.json), or choose a new --out"
        )
    fields = {f.name for f in dataclasses.fields(args_type)}
    for key, value in old.items():
        if key in fields and key not in given and key not in _CONTROL:
            ns[key] = tuple(value) if key == "net_arch" and isinstance(value, list) else value
    return ns


#: options of one meaning under each backend's name (what an unknown option's message suggests)
EQUIVALENTS: tuple[dict[str, str], ...] = (
    {"sb3": "batch_size", "torchrl": "minibatches", "rllib": "minibatch_size"},
    {"sb3": "n_epochs", "torchrl": "n_epochs", "rllib": "num_epochs"},
    {"sb3": "n_steps", "torchrl": "n_steps", "rllib": "train_batch_size"},
    {"torchrl": "clip_epsilon", "rllib": "clip_param"},
)


def unknown_options(extras: list[str], backend_name: str) -> str:
    """One line for arguments the backend does not know: for each option, the backends that
    have it and this backend's equivalent (``EQUIVALENTS``), if any."""
    import difflib

    from agents.runs.args import own_field_names

    own = {b: own_field_names(get_backend(b).args_type) for b in backend_names()}
    parts = []
    options = [raw for raw in extras if raw.startswith("--")]
    if not options:
        return f"unexpected argument(s) {' '.join(extras)} (every setting is an --option)"
    for raw in options:
        name = raw[2:].split("=", 1)[0].replace("-", "_").removeprefix("no_")
        has = [b for b in backend_names() if b != backend_name and name in own[b]]
        hint = f"--{name.replace('_', '-')} is an option of --backend {' / '.join(has)}" if has else ""
        same = [g[backend_name] for g in EQUIVALENTS if name in g.values() and backend_name in g]
        if same and same[0] != name:
            hint += f"; {backend_name}'s nearest is --{same[0].replace('_', '-')}"
        if not hint:
            flags = [f"--{n.replace('_', '-')}" for n in (*own[backend_name], *_shared())]
            near = difflib.get_close_matches(raw.split("=", 1)[0], flags, n=1)
            hint = f"{raw.split('=', 1)[0]} is unknown" + (f" (did you mean {near[0]}?)" if near else "")
        parts.append(hint)
    names = " ".join(raw.split("=", 1)[0] for raw in options)
    return f"--backend {backend_name} does not take {names}: {'; '.join(parts)}"


def _shared() -> tuple[str, ...]:
    from agents.runs.args import shared_field_names

    return shared_field_names()


def parse_args(argv: list[str] | None, backend_name: str = "sb3"):
    """The backend's argument dataclass from command-line arguments; with ``--resume`` the
    options not given are the run's (``from_run_config``)."""
    parser = build_parser(backend_name)
    known, extras = parser.parse_known_args(argv)
    if extras:
        raise ValueError(unknown_options(extras, backend_name))
    ns = vars(known)
    ns.pop("backend", None)
    ns["overrides"] = parse_overrides(ns["overrides"])
    if ns.get("resume"):
        ns = from_run_config(ns, given_options(parser, argv), backend_name)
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


def _option(argv: list[str], flag: str) -> str | None:
    """The value of ``flag`` in ``argv`` (``--flag V`` or ``--flag=V``; the last one), or None."""
    value = None
    for i, a in enumerate(argv):
        if a == flag and i + 1 < len(argv):
            value = argv[i + 1]
        elif a.startswith(flag + "="):
            value = a.split("=", 1)[1]
    return value


def resume_backend(argv: list[str]) -> str | None:
    """``--resume --out RUN`` without ``--backend``: the backend of RUN's config.json (so the
    line a Ctrl-C prints works for every backend), or None."""
    from pathlib import Path

    from agents.runs.config import ConfigError, read_config

    out = _option(argv, "--out")
    if "--resume" not in argv or out is None or _option(argv, "--backend") is not None:
        return None
    try:
        backend = read_config(Path(out)).backend
    except (ConfigError, OSError):
        return None
    return backend if backend in backend_names() else None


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
    backend_name = resume_backend(argv) or backend_name
    try:
        args = parse_args(argv, backend_name)  # before torch is imported: a wrong option costs no wait
    except (TypeError, ValueError) as err:
        return user_error(err)
    _check_requirements(backend_name)
    try:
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
