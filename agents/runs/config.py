"""``config.json``, the description of a run folder: one dataclass, ``RunConfig``.

Schema 2 (written since the run layer, ``SCHEMA_VERSION``)::

    {"schema_version": 2, "backend": "sb3" | "rllib" | ..., "scenario": ..., "env_kwargs": {...},
     "residual": bool, "residual_scale": float, "seed": int, "timesteps": int,
     "arguments": {the other shared arguments: learning_rate, gamma, net_arch, ...},
     "options": {the backend's own options: algo, n_steps, ...},
     "resumed_from": path | null, "resumes": [{"from", "steps"}], "versions": {...},
     "written_by": "swarm-formation-env agents.runs" (``WRITER``: what ``--resume`` trusts),
     ...any further keys a caller adds (FormationBench: task, arm, budgets), kept in ``extra``}

Schema 1 (every run before it: ``{"args": {every argument, flat}, "env_kwargs": ..., "backend"?}``,
FormationBench's units with a partial ``args``) is read as well: ``RunConfig.from_dict`` splits
its flat ``args`` into the shared arguments and the backend's options, and infers the backend
from ``backend`` or the SB3 ``algo`` ("ppo"/"sac" mean "sb3").
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.runs.args import RESIDUAL_SCALE, RunArgs, shared_field_names
from agents.runs.files import atomic_write_text

__all__ = ["RunConfig", "SCHEMA_VERSION", "ConfigError", "read_config", "read_config_dict", "WRITER"]

SCHEMA_VERSION = 2
#: the shared arguments stored at the top level of config.json
_TOP = ("scenario", "residual", "residual_scale", "seed", "timesteps")
#: what a run folder's caller controls, not what the run is: never stored in ``arguments``
_CONTROL = ("out", "resume", "overwrite")
_KNOWN = ("schema_version", "backend", "env_kwargs", "arguments", "options", "resumed_from",
          "resumes", "versions", "written_by", *_TOP)  # fmt: skip
_SB3_ALGOS = ("ppo", "sac")
#: config.json's ``written_by``: this code wrote the run folder (what ``--resume`` trusts)
WRITER = "swarm-formation-env agents.runs"
#: the largest config.json read (a run's description is a few kB)
MAX_CONFIG_BYTES = 16 << 20


class ConfigError(ValueError):
    """config.json is missing, not JSON, or not a run's description (one line saying which)."""


def _jsonable(value: Any) -> Any:
    from baselines.evaluate import jsonable

    return json.loads(json.dumps(jsonable(value)))


@dataclass
class RunConfig:
    """What a run folder holds a run of (see the module docstring for the JSON)."""

    backend: str
    scenario: str
    env_kwargs: dict = field(default_factory=dict)
    residual: bool = True
    residual_scale: float = RESIDUAL_SCALE
    seed: int = 0
    timesteps: int = 0
    arguments: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    resumed_from: str | None = None
    resumes: list = field(default_factory=list)
    versions: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION
    written_by: str = ""
    """who wrote the folder: ``WRITER`` in every config.json this code writes (``to_dict``)"""

    @classmethod
    def from_args(cls, args: RunArgs, backend: str, **extra: Any) -> RunConfig:
        """The config of a run built from ``args`` (a backend's ``RunArgs`` subclass)."""
        shared = {n: getattr(args, n) for n in shared_field_names() if n not in _TOP and n not in _CONTROL}
        return cls(
            backend=backend, scenario=args.scenario, env_kwargs=_jsonable(args.env_kwargs),
            residual=bool(args.residual), residual_scale=float(args.residual_scale), seed=int(args.seed),
            timesteps=int(args.timesteps), arguments=_jsonable(shared), options=_jsonable(args.own_options()),
            extra=_jsonable(extra),
        )  # fmt: skip

    @property
    def args(self) -> dict:
        """Every argument, flat (the shape of schema 1's ``args``): top-level, shared, options."""
        return {
            **{k: getattr(self, k) for k in _TOP},
            **self.arguments,
            **self.options,
            "backend": self.backend,
        }

    def to_dict(self) -> dict:
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "extra"}
        return _jsonable({**self.extra, **out, "written_by": WRITER})  # writing it is writing it here

    @property
    def written_here(self) -> bool:
        """True if this code wrote the run folder (config.json's ``written_by``)."""
        return self.written_by == WRITER

    def write(self, folder: str | Path) -> Path:
        """``folder/config.json``, atomically."""
        return atomic_write_text(Path(folder) / "config.json", json.dumps(self.to_dict(), indent=2))

    @classmethod
    def from_dict(cls, data: dict, where: str = "config.json") -> RunConfig:
        """A RunConfig from config.json's dict, schema 2 or 1. Raises ConfigError."""
        if not isinstance(data, dict):
            raise ConfigError(f"{where} is not a JSON object")
        if "schema_version" in data:
            return cls._from_v2(data, where)
        if not isinstance(data.get("args"), dict):
            raise ConfigError(
                f"{where} has no 'args' object and no 'schema_version' (not a training run's config)"
            )
        return cls._from_v1(data)

    @classmethod
    def _from_v2(cls, data: dict, where: str) -> RunConfig:
        version = data["schema_version"]
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise ConfigError(
                f"{where}: schema_version must be an integer >= 1 (this code reads 1 to {SCHEMA_VERSION}), "
                f"got {str(version)[:40]!r} ({type(version).__name__})"
            )
        if version > SCHEMA_VERSION:
            raise ConfigError(
                f"{where}: schema_version {version} is newer than this code reads (1 to {SCHEMA_VERSION}); "
                "update swarm-env to read it"
            )
        missing = [k for k in ("backend", "scenario") if k not in data]
        if missing:
            raise ConfigError(f"{where}: missing {missing}")
        known = {k: data[k] for k in _KNOWN if k in data}
        _check_types(known, where)
        return cls(**known, extra={k: v for k, v in data.items() if k not in _KNOWN})

    @classmethod
    def _from_v1(cls, data: dict) -> RunConfig:
        args = dict(data["args"])
        env_kwargs = dict(data.get("env_kwargs") or {})
        shared = set(shared_field_names())
        return cls(
            backend=_v1_backend(data),
            scenario=str(args.get("scenario", "convergence")),
            env_kwargs=env_kwargs,
            residual=bool(args.get("residual", env_kwargs.get("residual", True))),
            residual_scale=float(
                args.get("residual_scale") or env_kwargs.get("residual_scale") or RESIDUAL_SCALE
            ),
            seed=int(args.get("seed", data.get("seed", 0))),
            timesteps=int(args.get("timesteps", 0)),
            arguments={k: v for k, v in args.items() if k in shared and k not in _TOP and k not in _CONTROL},
            options={k: v for k, v in args.items() if k not in shared and k != "backend"},
            resumed_from=data.get("resumed_from"),
            resumes=list(data.get("resumes") or []),
            versions=dict(data.get("versions") or {}),
            extra={k: v for k, v in data.items() if k not in (*_KNOWN, "args")},
            schema_version=1,
        )


_TYPES: dict[str, type | tuple[type, ...]] = {"backend": str, "scenario": str, "env_kwargs": dict, "arguments": dict, "options": dict,
          "resumes": list, "versions": dict, "residual": bool, "residual_scale": (int, float),
          "seed": int, "timesteps": int, "written_by": str}  # fmt: skip


def _check_types(known: dict, where: str) -> None:
    """ConfigError naming the first key of config.json whose value has the wrong type."""
    for key, kind in _TYPES.items():
        value = known.get(key)
        if key in known and (not isinstance(value, kind) or (kind is int and isinstance(value, bool))):
            names = kind.__name__ if isinstance(kind, type) else "number"
            raise ConfigError(
                f"{where}: {key!r} must be a {names}, got {type(value).__name__} {str(value)[:60]!r}"
            )


def _v1_backend(data: dict) -> str:
    args = data["args"]
    backend = data.get("backend") or args.get("backend")
    if backend:
        return str(backend)
    algo = args.get("algo", "ppo")
    if algo in _SB3_ALGOS:
        return "sb3"
    raise ConfigError(f"config.json names no backend and its algo {algo!r} is not one of {list(_SB3_ALGOS)}")


def read_config(folder: str | Path) -> RunConfig:
    """The RunConfig of the run folder ``folder``. Raises ConfigError (one line) if config.json
    is missing, not valid JSON or not a run's description."""
    path = Path(folder) / "config.json"
    return RunConfig.from_dict(read_config_dict(folder), str(path))


def read_config_dict(folder: str | Path) -> dict:
    """config.json of the run folder ``folder`` as a dict. Raises ConfigError (one line) if it
    is missing, a folder, too large, not valid JSON, nested too deeply or not a JSON object."""
    path = Path(folder) / "config.json"
    if not path.exists():
        raise ConfigError(f"{path} is missing")
    if not path.is_file():
        raise ConfigError(f"{path} is not a file")
    if path.stat().st_size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path} is larger than {MAX_CONFIG_BYTES:,} bytes; not a run's config")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path} is not valid JSON ({err})") from None
    except RecursionError:
        raise ConfigError(f"{path} is nested too deeply to be a run's config") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} is not a JSON object (a JSON {type(data).__name__}; not a run's config)")
    return data
