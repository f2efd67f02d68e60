"""Load a trained run as a policy, know which env it needs, and measure it on fixed seeds.

    from agents.evaluate import load_policy, policy_env_kwargs, evaluate_metrics
    policy = load_policy("runs/residual-r50/model.zip")      # or the run folder
    kwargs = policy_env_kwargs("runs/residual-r50")           # {"residual": True, ..., "radius": 50}
    actions, _ = policy.predict(obs)                          # obs (E * N, D), (N, D) or (E, N, D)
    per_seed = evaluate_metrics(policy, range(1000, 1020), scenario=policy.scenario, **kwargs)

``load_policy`` reads ``config.json`` of the run folder (the file's own folder, or the one
above ``checkpoints/`` or ``best/``) for the algorithm, scenario and env options, and the
matching VecNormalize statistics when the observations were normalised. A residual policy's
actions are corrections: the env must be built with ``policy_env_kwargs(path)`` (which sets
``residual=True`` and its scale), as ``baselines/evaluate.py`` does for any policy.
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Iterable
from pathlib import Path

from agents.policies import SB3Policy

__all__ = ["load_policy", "policy_env_kwargs", "policy_scenario", "run_config", "evaluate_metrics"]


def _run_dir(path: Path) -> Path:
    for candidate in (path, path.parent, path.parent.parent):
        if (candidate / "config.json").exists():
            return candidate
    raise FileNotFoundError(f"no config.json next to or above {path}; was it written by agents.train?")


def _model_path(path: Path) -> Path:
    if path.is_dir():
        if (path / "model.zip").exists():
            return path / "model.zip"
        from agents.train import latest_checkpoint

        found = latest_checkpoint(path)
        if found is None:
            raise FileNotFoundError(f"{path} holds neither model.zip nor checkpoints/rl_model_*_steps.zip")
        return found[0]
    if not path.exists():
        raise FileNotFoundError(f"no model at {path}")
    return path


def run_config(path: str | Path) -> dict:
    """The ``config.json`` of the run that ``path`` (a model file or run folder) belongs to."""
    return json.loads((_run_dir(Path(path)) / "config.json").read_text())


def policy_env_kwargs(path: str | Path) -> dict:
    """The env options the policy at ``path`` was trained with: ``residual``,
    ``residual_scale`` and the scenario overrides (num_robots, radius, max_cycles,
    reward_weights, ...). Not the scenario name: see ``policy_scenario``."""
    return dict(run_config(path)["env_kwargs"])


def policy_scenario(path: str | Path) -> str:
    """The scenario name the policy at ``path`` was trained on."""
    return run_config(path)["args"]["scenario"]


def _vecnormalize_for(model_path: Path, run: Path) -> Path | None:
    if model_path.parent.name == "checkpoints":
        p = model_path.with_name(model_path.name.replace("rl_model_", "rl_model_vecnormalize_")).with_suffix(
            ".pkl"
        )
        if p.exists():
            return p
    p = run / "vecnormalize.pkl"
    return p if p.exists() else None


def load_policy(path: str | Path, device: str = "cpu") -> SB3Policy:
    """A saved model (model.zip, a checkpoint, best/best_model.zip or a run folder) as an
    ``SB3Policy`` with SB3's ``predict(observation, state, episode_start, deterministic)``.

    Its ``env_kwargs`` and ``scenario`` attributes say which env it expects."""
    from stable_baselines3 import PPO, SAC

    path = Path(path)
    model_path = _model_path(path)
    run = _run_dir(model_path)
    config = json.loads((run / "config.json").read_text())
    args = config["args"]
    algo = {"ppo": PPO, "sac": SAC}[args["algo"]]
    model = algo.load(model_path, device=device)
    normalizer = None
    if args.get("norm_obs"):
        stats = _vecnormalize_for(model_path, run)
        if stats is None:
            raise FileNotFoundError(f"{run} normalised observations but has no vecnormalize.pkl")
        with stats.open("rb") as f:
            normalizer = pickle.load(f)
        normalizer.training = False
    return SB3Policy(model, normalizer, env_kwargs=config["env_kwargs"], scenario=args["scenario"])


def evaluate_metrics(
    policy,
    seeds: Iterable[int],
    scenario: str = "convergence",
    deterministic: bool = True,
    **env_kwargs,
) -> list[dict]:
    """One episode per seed, through the baseline's harness (``baselines.evaluate.evaluate``):
    all seeds batched, world i reset with seed ``seeds[i]``, as
    ``formation_v0.parallel_env(...).reset(seed=seeds[i])`` would be.

    Args:
        policy: anything with ``predict(obs (E * N, D), state, episode_start, deterministic)``,
            or a name the harness knows ("potential-field", "zero", ...).
        seeds: the episode seeds.
        scenario, **env_kwargs: the env (use ``policy_env_kwargs`` for a trained policy).

    Returns:
        the episode metrics of each seed, in the order given (``swarm_env.metrics``), each
        with its ``"seed"``.
    """
    from baselines.evaluate import evaluate

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty: pass at least one episode seed")
    result = evaluate(policy, scenario, seeds, progress=False, deterministic=deterministic, **env_kwargs)
    return [{k: v for k, v in row.items() if k != "mean_return"} for row in result.per_seed]
