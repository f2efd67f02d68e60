"""One resolver from a trained run to a policy and the env it needs, for every backend.

| name                                   | what it does                                                  |
|----------------------------------------|---------------------------------------------------------------|
| ``resolve(path) -> ResolvedPolicy``    | a run folder or model file -> policy + the run's scenario,     |
|                                        | env options, run folder, model file and config.json           |
| ``resolve_env(resolved, scenario=None, | the (scenario, env_kwargs) to build the env with: the run's    |
| **overrides) -> (scenario, kwargs)``   | options with the user's explicit overrides on top; raises on a |
|                                        | combination the policy cannot work with                        |
| ``register_backend(name, loader)``     | teach ``resolve`` a new backend; "sb3" and "rllib" are built in |

    from agents.runs.resolve import resolve, resolve_env       # = agents.runs.resolve
    from baselines.evaluate import evaluate
    run = resolve("runs/obstacles-ppo-residual-s0")        # or .../model.zip, checkpoints/..., best/...
    scenario, kwargs = resolve_env(run, max_cycles=600)    # the run's scenario ("obstacles") and options
    result = evaluate(run.policy, scenario, seeds=range(20), **kwargs)

A path is a run folder (holding ``config.json``) or a model file inside one: the folder's
``model.zip`` (else its newest ``checkpoints/rl_model_<t>_steps.zip``), a checkpoint, or
``best/best_model.zip``; the run folder is the file's own folder or the one above
``checkpoints/`` / ``best/``. An RLlib run (``"backend": "rllib"``, ``agents.rllib.train``)
loads its newest complete ``checkpoints/rllib_<t>_steps/`` folder, or the one given, as an
``agents.rllib.policy.RLlibPolicy``. ``config.json`` (``agents.runs.config.RunConfig``, schema 2
or the older schema 1) says the backend (whose ``find_model`` and ``load_policy`` are used:
``agents.runs.backend``), the scenario and the env options (residual, residual_scale and the
scenario overrides).

A run folder is data: ``resolve`` unpickles nothing from it. The SB3 policy is rebuilt from
config.json and the env's spaces with the zip's ``policy.pth`` weights (``torch.load(weights_only=True)``,
decompressed sizes checked first: ``agents.runs.trust``, ``agents.sb3.weights``), VecNormalize statistics come from the
JSON beside the pickle, an RLlib checkpoint's policy from its ``policy_weights.npz``. An older
run with only pickles loads only with ``SWARM_ENV_TRUST_PICKLE=1`` (the error says so); ``--resume``
does unpickle (optimizer state, replay buffer) and so resumes only folders this code wrote
(config.json's ``written_by``: ``agents.runs.resume.require_trusted``). config.json that is not an
object, nested too deeply or of the wrong types is a one-line ``ConfigError``.

``resolve_env`` makes results trustworthy: without an explicit ``scenario`` the run's is used;
an explicit different one is allowed but warns (``ScenarioMismatchWarning``, one line); a
``residual`` override that contradicts the policy, or options that change the observation size
the policy was trained on, raise ValueError naming the values.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "ResolvedPolicy",
    "ScenarioMismatchWarning",
    "resolve",
    "resolve_env",
    "register_backend",
    "backend_of",
    "run_dir_of",
]

# a loader: (model_path, run_dir, config: RunConfig, device) -> an object with SB3-style predict
Loader = Callable[[Path, Path, Any, str], Any]


class ScenarioMismatchWarning(UserWarning):
    """A policy is run on a different scenario than it was trained on (explicitly asked for)."""


@dataclass(frozen=True)
class ResolvedPolicy:
    """A trained policy and everything needed to run it as it was trained.

    Attributes:
        policy: an object with SB3's ``predict(observation, state, episode_start,
            deterministic)`` over observations (..., D).
        scenario: the scenario name the policy was trained on.
        env_kwargs: the run's env options (residual, residual_scale, scenario overrides such
            as num_robots, max_cycles, reward_weights, ...); a copy is yours to change.
        run_dir: the run folder (holding config.json).
        model_path: the model file that was loaded.
        config: the run's config.json as a dict, as written.
        backend: the backend that loaded it ("sb3", ...).
        run_config: the same config.json read as ``agents.runs.config.RunConfig``.
    """

    policy: Any
    scenario: str
    env_kwargs: dict = field(default_factory=dict)
    run_dir: Path = Path(".")
    model_path: Path = Path(".")
    config: dict = field(default_factory=dict)
    backend: str = "sb3"
    run_config: Any = None

    @property
    def observation_size(self) -> int | None:
        """D, the per-robot observation size the policy expects (None if it does not say)."""
        space = getattr(self.policy, "observation_space", None)
        shape = getattr(space, "shape", None)
        return int(shape[-1]) if shape else None

    @property
    def residual(self) -> bool:
        """True if the policy's actions are corrections to the paper's controller."""
        return bool(self.env_kwargs.get("residual", False))

    @property
    def name(self) -> str:
        """A short label: the run folder, plus the model file when it is not model.zip."""
        rel = (
            self.model_path.relative_to(self.run_dir)
            if self.model_path.is_relative_to(self.run_dir)
            else None
        )
        return str(self.run_dir) if rel == Path("model.zip") else str(self.model_path)


# ---------------------------------------------------------------------------------- paths
def run_dir_of(path: str | Path) -> Path:
    """The run folder ``path`` (a run folder or a model file in one) belongs to."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no run folder or model file at {path}")
    for candidate in (path, path.parent, path.parent.parent):
        if candidate.is_dir() and (candidate / "config.json").exists():
            return candidate
    raise FileNotFoundError(f"no config.json in or above {path}; was it written by swarm-env train?")


# ---------------------------------------------------------------------------------- backends
# backends registered at run time (a third party's); the built-in ones come from agents.runs.backend
_BACKENDS: dict[str, Loader] = {}
_FINDERS: dict[str, Callable[[Path, Path], Path]] = {}
_ALGO_BACKEND = {"ppo": "sb3", "sac": "sb3"}


def register_backend(
    name: str,
    loader: Loader,
    algos: tuple[str, ...] = (),
    find_model: Callable[[Path, Path], Path] | None = None,
) -> None:
    """Make ``resolve`` load runs of backend ``name`` with ``loader(model_path, run_dir,
    config: RunConfig, device) -> policy``; ``algos`` are the schema-1 ``args["algo"]`` values
    that mean this backend when the config does not name one; ``find_model(path, run_dir)``
    picks the model to load for a path (default: SB3's model.zip / newest checkpoint zip).
    A backend package is found without registering (``agents.runs.backend.BACKEND_MODULES``)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"backend name must be a non-empty string, got {name!r}")
    if not callable(loader):
        raise TypeError(
            f"loader must be callable (model_path, run_dir, config, device) -> policy, got {loader!r}"
        )
    if find_model is not None and not callable(find_model):
        raise TypeError(f"find_model must be callable (path, run_dir) -> model path, got {find_model!r}")
    from agents.runs.backend import get_backend  # the run layer names backends, never imports one

    _BACKENDS[name] = loader
    _FINDERS[name] = find_model or get_backend("sb3").model_path
    for algo in algos:
        _ALGO_BACKEND[str(algo)] = name


def backend_of(config: dict) -> str:
    """The backend of a run's config.json dict: ``backend`` (schema 2, or schema 1's top level
    or ``args``), or the one schema 1's ``args["algo"]`` belongs to."""
    args = config.get("args")
    args = args if isinstance(args, dict) else {}
    backend = config.get("backend") or args.get("backend")
    if backend:
        return str(backend)
    algo = args.get("algo")
    if algo in _ALGO_BACKEND:
        return _ALGO_BACKEND[algo]
    raise ValueError(
        f"config.json names no backend and its algo {algo!r} is not one of {sorted(_ALGO_BACKEND)}; "
        "register one with agents.runs.resolve.register_backend"
    )


def _loader(backend: str, run_dir: Path) -> tuple[Callable[[Path, Path], Path], Loader]:
    """(find_model, load) of ``backend``: a registered one, else the backend package's."""
    if backend in _BACKENDS:
        return _FINDERS[backend], _BACKENDS[backend]
    from agents.runs.backend import backend_names, get_backend

    if backend not in backend_names():
        known = sorted({*_BACKENDS, *backend_names()})
        raise ValueError(f"{run_dir}/config.json: unknown backend {backend!r}; known: {known}")
    impl = get_backend(backend)
    return impl.model_path, impl.load_policy


# ---------------------------------------------------------------------------------- resolve
def resolve(path: str | Path, device: str = "cpu") -> ResolvedPolicy:
    """Load the policy at ``path`` (a run folder or a model file in one) with its run's
    scenario and env options.

    Raises:
        FileNotFoundError: nothing at ``path``, no config.json, or no model in the folder.
        ValueError: config.json names an unknown backend or algorithm.
        ImportError: the backend's extra is not installed (the message says which).
    """
    path = Path(path)
    run_dir = run_dir_of(path)
    from agents.runs.config import RunConfig, read_config_dict

    raw = read_config_dict(run_dir)  # ConfigError (one line) for a list, a torn or deeply nested file
    backend = backend_of(raw)
    config = RunConfig.from_dict({**raw, "backend": backend}, str(run_dir / "config.json"))
    find_model, load = _loader(backend, run_dir)
    model_path = find_model(path, run_dir)
    policy = load(model_path, run_dir, config, device)
    resolved = ResolvedPolicy(
        policy=policy,
        scenario=config.scenario,
        env_kwargs=dict(config.env_kwargs),
        run_dir=run_dir,
        model_path=model_path,
        config=raw,
        backend=backend,
        run_config=config,
    )
    if getattr(policy, "name", None) is None:
        try:
            policy.name = resolved.name  # the label evaluate() reports
        except AttributeError:
            pass
    return resolved


def resolve_env(resolved: ResolvedPolicy, scenario: str | None = None, **overrides) -> tuple[str, dict]:
    """The scenario and env options to run ``resolved.policy`` with.

    Args:
        resolved: from ``resolve``.
        scenario: None (the run's scenario) or a scenario name; a different one than the
            run's is allowed (the user asked for it) and warns ``ScenarioMismatchWarning``.
        **overrides: env options and scenario overrides given explicitly by the user; they
            win over the run's (e.g. max_cycles=600, num_robots=50).

    Returns:
        (scenario, env_kwargs) for ``formation_v1.parallel_env(scenario, **env_kwargs)``,
        ``baselines.evaluate.evaluate(policy, scenario, **env_kwargs)`` and the like.

    Raises:
        ValueError: an unknown option (via ``make_config``), a ``residual`` override that
            contradicts the policy, or options under which the env's observation size differs
            from the one the policy was trained on.
    """
    from swarm_env.core import make_config, observation_size

    trained = resolved.scenario
    if scenario is None:
        scenario = trained
    elif scenario != trained:
        warnings.warn(
            ScenarioMismatchWarning(
                f"the policy was trained on scenario {trained!r}; running it on {scenario!r} as asked"
            ),
            stacklevel=2,
        )
    if "residual" in overrides and bool(overrides["residual"]) != resolved.residual:
        kind = "a correction to the paper's controller" if resolved.residual else "the whole force"
        raise ValueError(
            f"residual={overrides['residual']!r} contradicts the policy at {resolved.name}: it was trained "
            f"with residual={resolved.residual} (its action is {kind}); drop the residual override"
        )
    run_kwargs = dict(resolved.env_kwargs)
    if "horizon" in overrides or "max_cycles" in overrides:  # the user's episode length replaces the run's
        run_kwargs.pop("horizon", None)
        run_kwargs.pop("max_cycles", None)
    kwargs = {**run_kwargs, **overrides}
    config = make_config(scenario, **kwargs)  # unknown or invalid options raise here
    size = observation_size(config)  # the core's own count: the layout and any extra observation terms
    expected = resolved.observation_size
    if expected is not None and size != expected:
        obs_keys = sorted(k for k in overrides if k in ("num_neighbours", "num_obstacle_points"))
        raise ValueError(
            f"the env's observation has {size} features per robot, the policy at {resolved.name} expects "
            f"{expected} (num_neighbours, num_obstacle_points as in training: "
            f"{resolved.env_kwargs.get('num_neighbours', 'default')}, "
            f"{resolved.env_kwargs.get('num_obstacle_points', 'default')})"
            + (f"; drop the override(s) {obs_keys}" if obs_keys else "")
        )
    return scenario, kwargs
