"""The training backend interface and the registry of backends.

A backend is a package (``agents/sb3/``, ``agents/rllib/``, ``agents/torchrl/``) whose
``backend`` module exposes ``BACKEND``, an object with:

    name: str                        "sb3" | "rllib" | ...
    args_type: type[RunArgs]         the backend's argument dataclass: ``RunArgs`` (what every
                                     backend shares) plus the backend's own options as fields
    requires: tuple[tuple[str, str], ...]   (module, pip extra) pairs it needs, checked first
    checkpoints: CheckpointNaming    how its checkpoints are named (``agents.runs.checkpoints``)
    def validate(args)               raise ValueError/TypeError for env options that cannot be built
    def train(args, hooks=None, *, locked=False) -> Path
                                     (hooks: ``agents.runs.session.Hooks``, one type for
                                     every backend; locked: the caller holds the lock)
                                     the run procedure of ``agents.runs.session``: lock, build
                                     from ``args``, learn ``args.timesteps`` (resuming if
                                     ``args.resume``), checkpoint, save; returns the run folder
    resume_keys                      the options that define a run: a resume keeps the run's
    def model_path(path, run_dir) -> Path      the model a path names (a run folder: its final model)
    def load_policy(model_path, run_dir, config: RunConfig, device) -> Policy

A Policy is any object with SB3's ``predict(obs, state=None, episode_start=None,
deterministic=True)``: obs (N * E, D) float32 as ``agents.sb3.SwarmVecEnv`` gives it
(robot-major within a world, worlds concatenated), returning (actions (N * E, 2), state).

Adding a backend: write the package and one line in ``BACKEND_MODULES``. ``LazyBackend`` is
the shared body of the built-in ones (each names the modules it imports when called), and
``find_model_file`` finds a backend's model when it is one file (SB3's zip, TorchRL's .pt).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Protocol

from agents.runs.args import RunArgs
from agents.runs.checkpoints import CheckpointNaming
from agents.runs.config import RunConfig

__all__ = [
    "Backend", "Policy", "BACKEND_MODULES", "LazyBackend", "backend_names", "find_model_file", "get_backend",
]  # fmt: skip

#: backend name -> the module holding its ``BACKEND`` object (imported on demand)
BACKEND_MODULES: dict[str, str] = {
    "sb3": "agents.sb3.backend", "rllib": "agents.rllib.backend", "torchrl": "agents.torchrl.backend",
}  # fmt: skip


class Policy(Protocol):
    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[Any, Any]: ...


class Backend(Protocol):
    name: str
    args_type: type[RunArgs]
    requires: tuple[tuple[str, str], ...]
    checkpoints: CheckpointNaming
    resume_keys: tuple[str, ...]
    """the options that define a run (env, data, network): a resume keeps the run's"""

    def validate(self, args: Any) -> Any: ...

    def train(self, args: Any, hooks: Any = None, *, locked: bool = False) -> Path: ...

    def model_path(self, path: Path, run_dir: Path) -> Path: ...

    def load_policy(
        self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu"
    ) -> Policy: ...


def find_model_file(path: Path, run_dir: Path, naming: CheckpointNaming, final: str) -> Path:
    """The model a path names when a model is one file: the file itself; a folder's ``final``
    (e.g. ``model.zip``), else the run's newest checkpoint named by ``naming``."""
    from agents.runs.checkpoints import latest_checkpoint

    path = Path(path)
    if path.is_file():
        return path
    if (path / final).exists():
        return path / final
    found = latest_checkpoint(run_dir, naming)
    if found is None:
        raise FileNotFoundError(
            f"{path} holds neither {final} nor checkpoints/{naming.prefix}_<t>{naming.suffix}"
        )
    return found[0]


def _imported(ref: str) -> Any:
    """The object a ``"package.module:name"`` reference names, imported now."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


class LazyBackend:
    """A backend whose module imports its framework only when called (``swarm-env train
    --help`` lists every backend's options without torch, SB3 or Ray). A subclass names:

        name, requires, checkpoints      as in ``Backend``
        args_ref                         "module:Class" of its argument dataclass
        train_module                     the module with ``validate(args)`` and
                                         ``train(args, hooks=None, *, locked=False)``
        loader_ref                       "module:function" (model_path, run_dir, config, device)
        load_requires                    (module, pip extra, what) checked before loading
        final_model                      the file a finished run folder holds (``find_model``)
    """

    name: str
    requires: tuple[tuple[str, str], ...]
    checkpoints: CheckpointNaming
    args_ref: str
    train_module: str
    loader_ref: str
    load_requires: tuple[str, str, str]
    final_model: str = ""
    resume_keys: tuple[str, ...] = ("scenario", "residual", "residual_scale", "overrides", "net_arch")

    @property
    def args_type(self) -> type:
        args_type: type = _imported(self.args_ref)
        return args_type

    def validate(self, args: Any) -> Any:
        return _imported(f"{self.train_module}:validate")(args)

    def train(self, args: Any, hooks: Any = None, *, locked: bool = False) -> Path:
        run: Path = _imported(f"{self.train_module}:train")(args, hooks, locked=locked)
        return run

    def find_model(self, path: Path, run_dir: Path) -> Path:
        """The model ``path`` names (a run folder: its ``final_model``, else its newest checkpoint)."""
        return find_model_file(path, run_dir, self.checkpoints, self.final_model)

    def model_path(self, path: Path, run_dir: Path) -> Path:
        return self.find_model(Path(path), Path(run_dir))

    def load_policy(self, model_path: Path, run_dir: Path, config: RunConfig, device: str = "cpu") -> Any:
        from swarm_env.extras import require

        module, extra, what = self.load_requires
        require(module, extra, what)
        return _imported(self.loader_ref)(model_path, run_dir, config, device)


def backend_names() -> tuple[str, ...]:
    return tuple(BACKEND_MODULES)


def get_backend(name: str) -> Backend:
    """The backend called ``name``; ValueError naming the known ones (and the nearest)."""
    if name not in BACKEND_MODULES:
        import difflib

        near = difflib.get_close_matches(str(name), list(BACKEND_MODULES), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown backend {name!r}{hint}; choose one of {', '.join(BACKEND_MODULES)}")
    backend: Backend = importlib.import_module(BACKEND_MODULES[name]).BACKEND
    return backend
