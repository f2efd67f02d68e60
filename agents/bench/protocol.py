"""FormationBench's protocol: train each (task, arm, training seed) to log-spaced budgets and
evaluate it at every budget on the held-out seeds, batched, through the one rollout loop.

A *unit* is one (task, arm, seed). Its folder ``RUNS/<task>/<arm>/s<seed>/`` holds

    config.json                what the unit is (task, arm, seed, budgets, PPO settings), in
                               the shape ``agents.resolve`` reads (``args``, ``env_kwargs``), so
                               ``swarm-env evaluate --policy RUNS/<task>/<arm>/s<seed>`` works
    model_<T>.zip              the policy after T timesteps (atomic writes); model.zip the last
    vecnormalize_<T>.pkl       VecNormalize's reward statistics at the same point
    evals.jsonl                one line per evaluation: budget, timesteps reached, per-case
                               per-episode scores and safety metrics

and a unit is *resumable*: a rerun skips the budgets already in evals.jsonl, loads the newest
checkpoint whose evaluation is recorded and trains on from there. The controller arm is one
evaluation at budget 0. Timesteps are robot-steps (one SB3 slot step), as everywhere in
``agents``. PPO collects whole rollouts, so a unit reaches each budget at the first rollout
boundary at or after it; the timesteps actually reached are recorded with every evaluation.

PPO settings (the same for every learning arm and task): MLP (64, 64) for actor and critic,
n_steps 128 per slot, E = 8 worlds (8 N slots), 8 minibatches per rollout (a divisor of
n_steps x slots), 5 epochs, learning rate 3e-4, gamma 0.99, VecNormalize on the rewards
only (the observations are already in [-1, 1]), torch at one thread.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.bench.arms import Arm, get_arm
from agents.bench.tasks import HELD_OUT_SEEDS, Task, get_task
from agents.runfiles import RunLock, append_jsonl, atomic_save, atomic_write_text, read_jsonl
from baselines.evaluate import jsonable
from baselines.policies import ZeroPolicy
from baselines.rollout import make_core, rollout

__all__ = ["PPOSettings", "Unit", "run_unit", "evaluate_policy_on_task", "unit_dir", "read_evals", "BUDGETS"]

#: Log-spaced evaluation budgets (timesteps); budget 0 is the untrained policy.
BUDGETS = (0, 50_000, 100_000, 200_000, 500_000, 1_000_000, 2_000_000)

#: the safety and task metrics kept per episode
EPISODE_KEYS = ("score", "collisions", "min_separation", "obstacle_contacts", "inside_fraction")


@dataclass(frozen=True)
class PPOSettings:
    """PPO's settings, shared by every learning arm (see the module docstring)."""

    num_worlds: int = 8
    n_steps: int = 128
    n_minibatches: int = 8
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class Unit:
    """One (task, arm, training seed) with its budgets and evaluation seeds."""

    task: str
    arm: str
    seed: int
    budgets: tuple[int, ...] = BUDGETS
    eval_seeds: tuple[int, ...] = HELD_OUT_SEEDS
    ppo: PPOSettings = field(default_factory=PPOSettings)

    def describe(self) -> dict:
        return {**dataclasses.asdict(self), "arm_settings": get_arm(self.arm).to_dict()}


def unit_dir(runs: str | Path, unit: Unit) -> Path:
    return Path(runs) / unit.task / unit.arm / f"s{unit.seed}"


def read_evals(folder: str | Path) -> list[dict]:
    """The evaluations a unit recorded so far (empty when none)."""
    path = Path(folder) / "evals.jsonl"
    return read_jsonl(path) if path.exists() else []


def env_kwargs_for(task: Task, arm: Arm) -> dict:
    """The env options of (task, arm): the task's reward (plus the arm's residual effort
    weight) and the arm's residual flag and scale."""
    kwargs = task.env_kwargs(**arm.env_kwargs())
    kwargs["reward_weights"] = {**kwargs["reward_weights"], "residual_effort": arm.residual_effort}
    return kwargs


# --------------------------------------------------------------------------- evaluation
def evaluate_policy_on_task(task: Task, arm: Arm, policy, seeds=HELD_OUT_SEEDS, residual_scale=None) -> dict:
    """Every evaluation case of ``task``: one batched rollout of ``len(seeds)`` worlds each.

    Returns:
        {"cases": {case: {"episodes": [{seed, score, collisions, ...}], "score": mean}},
         "score": the mean of the cases' scores}
    """
    kwargs = eval_env_kwargs(task, arm)
    if arm.residual:
        kwargs["residual_scale"] = float(arm.residual_scale if residual_scale is None else residual_scale)
    cases = {}
    for case in task.cases():
        core = make_core(case.scenario, num_worlds=len(seeds), **{**kwargs, **case.overrides})
        score = task.make_score(core.scenario)
        p = policy(core) if isinstance(policy, type) or not hasattr(policy, "predict") else policy
        rows = rollout(core, p, seeds, recorders=[score])
        episodes = [{"seed": r["seed"], **{k: _num(r[k]) for k in EPISODE_KEYS}} for r in rows]
        cases[case.name] = {"episodes": episodes, "score": float(np.mean([e["score"] for e in episodes]))}
    return {"cases": cases, "score": float(np.mean([c["score"] for c in cases.values()]))}


def _num(v):
    return None if v is None else float(v)


# --------------------------------------------------------------------------- training
def run_unit(unit: Unit, runs: str | Path, log=print) -> list[dict]:
    """Train and evaluate one unit (resuming what is on disk); returns its evaluations."""
    folder = unit_dir(runs, unit)
    folder.mkdir(parents=True, exist_ok=True)
    with RunLock(folder):
        task, arm = get_task(unit.task), get_arm(unit.arm)
        _write_config(folder, unit, task, arm)
        done = {e["budget"] for e in read_evals(folder)}
        todo = [b for b in unit.budgets if b not in done]
        if not todo:
            _publish_final_model(folder, unit)
            return read_evals(folder)
        if not arm.learns:
            t0 = time.perf_counter()
            result = evaluate_policy_on_task(task, arm, ZeroPolicy, unit.eval_seeds)
            _record(folder, unit, 0, 0, result, time.perf_counter() - t0, 0.0)
            log(f"{unit.task} {unit.arm}: score {result['score']:.3f}")
            return read_evals(folder)
        _train(unit, task, arm, folder, todo, log)
        _publish_final_model(folder, unit)
    return read_evals(folder)


def _publish_final_model(folder: Path, unit: Unit) -> None:
    """model.zip = the model of the largest budget (what resolving the folder loads)."""
    import shutil

    final = folder / f"model_{max(unit.budgets)}.zip"
    if get_arm(unit.arm).learns and final.exists():
        atomic_save(folder / "model.zip", lambda p: shutil.copyfile(final, p))


def eval_env_kwargs(task: Task, arm: Arm) -> dict:
    """The env a trained policy of (task, arm) is evaluated in (``agents.resolve`` reads it
    from config.json): training-only options dropped, the final residual scale."""
    kwargs = {k: v for k, v in env_kwargs_for(task, arm).items() if k not in task.train_overrides}
    if arm.residual:
        kwargs["residual_scale"] = float(arm.residual_scale)
    return kwargs


def _write_config(folder: Path, unit: Unit, task: Task, arm: Arm) -> None:
    path = folder / "config.json"
    new = unit.describe()
    # what agents.resolve reads: the algorithm, the scenario and the env options
    new["args"] = {"scenario": task.scenario, "algo": "ppo", "norm_obs": False, "backend": "sb3"}
    new["env_kwargs"] = eval_env_kwargs(task, arm)
    if path.exists():
        old = json.loads(path.read_text())
        if {k: old.get(k) for k in ("task", "arm", "seed")} != {k: new[k] for k in ("task", "arm", "seed")}:
            raise ValueError(f"{folder} holds a different unit: {old.get('task')}/{old.get('arm')}/{old.get('seed')}")
        new["budgets"] = sorted(set(old.get("budgets", [])) | set(new["budgets"]))
    atomic_write_text(path, json.dumps(jsonable(new), indent=2))


def _record(folder, unit, budget, reached, result, eval_seconds, train_seconds) -> None:
    append_jsonl(
        folder / "evals.jsonl",
        {
            "task": unit.task,
            "arm": unit.arm,
            "seed": unit.seed,
            "budget": int(budget),
            "timesteps": int(reached),
            "train_seconds": float(train_seconds),
            "eval_seconds": float(eval_seconds),
            **result,
        },
    )


def _train(unit: Unit, task: Task, arm: Arm, folder: Path, todo: list[int], log) -> None:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.bench.residual import ResidualLevers, zero_action_mean
    from agents.policies import policy_kwargs
    from agents.sb3 import SwarmVecEnv

    torch.set_num_threads(1)
    s = unit.ppo
    top = max(unit.budgets)
    kwargs = env_kwargs_for(task, arm)
    vec = SwarmVecEnv(s.num_worlds, task.scenario, seed=100 * unit.seed, **kwargs)
    slots = vec.num_envs
    resume = _newest_checkpoint(folder, unit)
    if resume is None:
        env = VecNormalize(vec, norm_obs=False, norm_reward=True, gamma=s.gamma)
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=s.n_steps,
            batch_size=s.n_steps * slots // s.n_minibatches,
            n_epochs=s.n_epochs,
            learning_rate=s.learning_rate,
            gamma=s.gamma,
            policy_kwargs=policy_kwargs("ppo", s.net_arch, arm.log_std_init),
            seed=unit.seed,
            device="cpu",
            verbose=0,
        )
        if arm.zero_init:
            zero_action_mean(model)
    else:
        budget, path = resume
        env = VecNormalize.load(str(folder / f"vecnormalize_{budget}.pkl"), vec)
        model = PPO.load(path, env=env, device="cpu")
        log(f"{unit.task} {unit.arm} s{unit.seed}: resuming from {model.num_timesteps} timesteps")
    levers = ResidualLevers(arm, top, vec)
    train_seconds = 0.0
    for budget in todo:
        t0 = time.perf_counter()
        if budget > model.num_timesteps:
            model.learn(budget - model.num_timesteps, callback=levers, reset_num_timesteps=False, progress_bar=False)
        train_seconds += time.perf_counter() - t0
        atomic_save(folder / f"vecnormalize_{budget}.pkl", lambda p: env.save(str(p)))
        atomic_save(folder / f"model_{budget}.zip", lambda p: model.save(str(p)))
        t1 = time.perf_counter()
        result = evaluate_policy_on_task(task, arm, model, unit.eval_seeds, arm.scale_at(model.num_timesteps, top))
        _record(folder, unit, budget, model.num_timesteps, result, time.perf_counter() - t1, train_seconds)
        log(
            f"{unit.task} {unit.arm} s{unit.seed}: {model.num_timesteps:>9,} timesteps, score "
            f"{result['score']:.3f} (train {train_seconds:.0f} s, eval {time.perf_counter() - t1:.0f} s)"
        )
    vec.close()


def _newest_checkpoint(folder: Path, unit: Unit) -> tuple[int, Path] | None:
    """The largest evaluated budget whose model and statistics are on disk and load."""
    import zipfile

    for budget in sorted({e["budget"] for e in read_evals(folder)}, reverse=True):
        model, stats = folder / f"model_{budget}.zip", folder / f"vecnormalize_{budget}.pkl"
        if model.exists() and stats.exists() and zipfile.is_zipfile(model):
            return budget, model
    return None
