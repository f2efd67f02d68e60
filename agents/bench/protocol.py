"""FormationBench's protocol: train each (task, arm, training seed) to log-spaced budgets and
evaluate it at every budget on the held-out seeds, batched, through the one rollout loop.

A *unit* is one (task, arm, seed): a task, an arm and the train arguments of the arm's
backend (``agents.sb3.TrainArgs`` or ``agents.torchrl.args.TorchRLTrainArgs``, built by
``train_args``). Its folder ``RUNS/<task>/<arm>/s<seed>/`` is a run folder like any other
(``agents.runs``): config.json (``RunConfig``, plus the unit's task, arm, budgets), the
backend's model (model.zip, model.pt) and checkpoints, train_metrics.jsonl, tb/, so
``swarm-env evaluate --policy RUNS/<task>/<arm>/s<seed>`` works; and

    evals.jsonl                one line per evaluation: budget, timesteps reached, per-case
                               per-episode scores and safety metrics, wall and CPU seconds
                               of the training segment and of the evaluation, the world seeds
                               of every training segment so far (``train_world_seeds``) and
                               the evaluation seeds

Training to each budget is one ``train`` call of the arm's backend (``agents.runs.backend``,
``arm.backend``) with ``resume=True``: it
continues from the run's newest checkpoint (the previous budget's final one), so a rerun
skips the budgets already in evals.jsonl and trains on from where the unit stopped. The
controller and the other scripted arms (``go_and_stop``) are one evaluation at budget 0. Timesteps are robot-steps (one SB3 slot step),
as everywhere in ``agents``; PPO collects whole rollouts, so a unit reaches each budget at
the first rollout boundary at or after it, and the timesteps reached are recorded.

World seeds (issue 18 item 2): training seed s, budget segment k (the k-th budget of the
unit) trains on the worlds seeded ``world_seed_base + s * WORLD_SEED_STRIDE + k * E + e``
(``train_world_seeds``): disjoint across training seeds and segments, from the ablation's
(its own base) and from every evaluation seed (``HELD_OUT_SEEDS``, the ablation's).

PPO settings (the same for every learning arm, backend and task): MLP (64, 64) for actor and
critic, n_steps 128 per slot, E = 8 worlds (8 N slots), 8 minibatches per rollout (a divisor of
n_steps x slots; TorchRL's minibatches hold whole world-steps), 5 epochs, learning rate 3e-4, gamma 0.99, VecNormalize on the rewards
only (the observations are already in [-1, 1]), torch at one thread.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.bench.arms import Arm, get_arm
from agents.bench.tasks import HELD_OUT_SEEDS, Task, get_task
from agents.runs.files import RunLock, append_jsonl, atomic_write_text, read_jsonl
from baselines.policies import ZeroPolicy

__all__ = [
    "PPOSettings", "Unit", "run_unit", "evaluate_policy_on_task", "unit_dir", "read_evals", "archive_unit", "archive_path", "read_unit_evals", "BUDGETS",
    "train_args", "train_world_seeds", "model_seed", "TRAIN_WORLD_SEED_BASE", "ABLATION_WORLD_SEED_BASE", "WORLD_SEED_STRIDE",
    "why_untrainable", "untrainable", "training_slots",
]  # fmt: skip

#: world seeds of the main run's training: base + seed * stride + segment * E + e (see the docstring)
TRAIN_WORLD_SEED_BASE = 1_000_000
#: the ablation's training worlds, disjoint from the main run's
ABLATION_WORLD_SEED_BASE = 3_000_000
#: world seeds per training seed (segments x E must fit)
WORLD_SEED_STRIDE = 10_000
#: training seeds per base (so that the main run's and the ablation's ranges never meet)
MAX_TRAIN_SEEDS = (ABLATION_WORLD_SEED_BASE - TRAIN_WORLD_SEED_BASE) // WORLD_SEED_STRIDE

#: Evaluation budgets (timesteps), roughly log-spaced; budget 0 is the untrained policy. Four
#: trained points (issue 18 item 6: evaluation was ~61% of the suite's cost at six points).
BUDGETS = (0, 100_000, 300_000, 1_000_000, 2_000_000)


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
    world_seed_base: int = TRAIN_WORLD_SEED_BASE

    def __post_init__(self) -> None:
        if not 0 <= int(self.seed) < MAX_TRAIN_SEEDS:
            raise ValueError(f"a unit's training seed must be in [0, {MAX_TRAIN_SEEDS}), got {self.seed!r}")

    def describe(self) -> dict:
        """config.json's unit keys (``seed`` is the run's own; the unit's is ``unit_seed``)."""
        d = {k: v for k, v in dataclasses.asdict(self).items() if k != "seed"}
        return {**d, "unit_seed": self.seed, "arm_settings": get_arm(self.arm).to_dict()}


def unit_dir(runs: str | Path, unit: Unit) -> Path:
    return Path(runs) / unit.task / unit.arm / f"s{unit.seed}"


def read_evals(folder: str | Path) -> list[dict]:
    """The evaluations a unit recorded so far (empty when none)."""
    path = Path(folder) / "evals.jsonl"
    return read_jsonl(path) if path.exists() else []


def archive_path(out: str | Path, unit: Unit) -> Path:
    """Where a report folder keeps a copy of the unit's evaluations: ``OUT/units/<task>/<arm>/
    s<seed>.jsonl`` (JSON lines, no models), committed with the report so that ``swarm-env bench
    --report-only`` rebuilds every table and figure on a fresh clone."""
    return Path(out) / "units" / unit.task / unit.arm / f"s{unit.seed}.jsonl"


def archive_unit(runs: str | Path, unit: Unit, out: str | Path) -> bool:
    """Copy the unit's evals.jsonl from its run folder into the report folder (atomically);
    False when the run folder holds no evaluation of it."""
    src = unit_dir(runs, unit) / "evals.jsonl"
    if not src.exists():
        return False
    dst = archive_path(out, unit)
    dst.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dst, src.read_text())
    return True


def read_unit_evals(runs: str | Path, unit: Unit, out: str | Path | None = None) -> list[dict]:
    """The unit's evaluations from its run folder, else from the report folder's archive."""
    evals = read_evals(unit_dir(runs, unit))
    if not evals and out is not None and archive_path(out, unit).exists():
        evals = read_jsonl(archive_path(out, unit))
    return evals


def why_untrainable(task: Task, arm: Arm) -> str | None:
    """Why the learning ``arm`` cannot train on ``task`` (None when it can): the TorchRL backend
    steps one swarm size per run, and generalize trains on sizes drawn per world
    (``num_robots_choices``, which only the SB3 backend's ``SwarmVecEnv`` has). The plan leaves
    such pairs out and the report names them."""
    if arm.learns and arm.backend == "torchrl" and "num_robots_choices" in task.train_overrides:
        return "the TorchRL backend trains one swarm size per run; the task draws swarm sizes per world"
    return None


def untrainable(tasks, arms) -> list[dict]:
    """{"task", "arm", "reason"} for every learning arm of ``arms`` that cannot train on a task of
    ``tasks`` (``why_untrainable``; the plan leaves them out, the report names them). Task or arm
    names this checkout does not define (read from results) are skipped."""
    out = []
    for t in tasks:
        for a in arms:
            try:
                why = why_untrainable(get_task(t), get_arm(a))
            except ValueError:
                continue
            if why is not None:
                out.append({"task": t, "arm": a, "reason": why})
    return out


def training_slots(task: Task, arm: Arm, num_worlds: int) -> int:
    """SB3 slots (robots over every world) of the unit's training env: ``num_worlds`` worlds of
    the scenario's swarm, or split over the task's ``num_robots_choices`` as ``SwarmVecEnv`` splits
    them."""
    from swarm_env.core import make_config

    kwargs = env_kwargs_for(task, arm)
    choices = kwargs.pop("num_robots_choices", None)
    if choices is None:
        return num_worlds * make_config(task.scenario, **kwargs).scenario.num_robots
    from agents.sb3.vecenv import worlds_per_size

    return sum(int(n) * c for n, c in zip(choices, worlds_per_size(num_worlds, len(choices)), strict=True))


def env_kwargs_for(task: Task, arm: Arm) -> dict:
    """The env options of (task, arm): the task's reward (plus the arm's residual effort
    weight) and the arm's residual flag and scale."""
    kwargs = task.env_kwargs(**arm.env_kwargs())
    kwargs["reward_weights"] = {**kwargs["reward_weights"], "residual_effort": arm.residual_effort}
    return kwargs


# --------------------------------------------------------------------------- evaluation
def evaluate_policy_on_task(task: Task, arm: Arm, policy, seeds=HELD_OUT_SEEDS, residual_scale=None) -> dict:
    """Every evaluation case of ``task`` in one lockstep rollout (``agents.bench.evaluate``:
    ``len(seeds)`` worlds per case, one ``predict`` per step), in the env the arm trained in
    (its observation options, e.g. ``ppo_blind``'s ``observe_controller=False``).

    Returns ``as_eval_record``'s shape:
        {"cases": {case: {"episodes": [{seed, score, base_score, contact_share, contact_time,
         obstacle_contact_time, collisions, ...}], "score": mean}}, "score": mean over cases}
    """
    from agents.bench.evaluate import as_eval_record, evaluate

    scale = None
    if arm.residual:
        scale = float(arm.residual_scale if residual_scale is None else residual_scale)
    options = {k: v for k, v in arm.env_kwargs().items() if k not in ("residual", "residual_scale")}
    out = evaluate(policy, task, seeds, residual=arm.residual, residual_scale=scale, env_options=options)
    return as_eval_record(out)


# --------------------------------------------------------------------------- training
def run_unit(unit: Unit, runs: str | Path, log=print) -> list[dict]:
    """Train and evaluate one unit (resuming what is on disk); returns its evaluations."""
    folder = unit_dir(runs, unit)
    folder.mkdir(parents=True, exist_ok=True)
    with RunLock(folder):
        task, arm = get_task(unit.task), get_arm(unit.arm)
        _check_unit(folder, unit)
        done = {e["budget"] for e in read_evals(folder)}
        todo = [b for b in unit.budgets if b not in done]
        if not arm.learns:
            if todo:
                t0, c0 = time.perf_counter(), time.process_time()
                result = evaluate_policy_on_task(task, arm, _scripted(arm), unit.eval_seeds)
                _record(
                    folder,
                    unit,
                    0,
                    0,
                    result,
                    (time.perf_counter() - t0, time.process_time() - c0),
                    (0.0, 0.0),
                )
                log(f"{unit.task} {unit.arm}: score {result['score']:.3f}")
            return read_evals(folder)
        for budget in todo:
            _train_and_evaluate(unit, task, arm, folder, budget, log)
    return read_evals(folder)


def _scripted(arm: Arm):
    """A non-learning arm's policy: its scripted policy, or the zero residual (the controller)."""
    if arm.scripted is None:
        return ZeroPolicy
    from agents.bench.scripted import scripted_policy

    return scripted_policy(arm.scripted)


def train_world_seeds(unit: Unit, budget: int, num_worlds: int) -> range:
    """The world seeds the unit's training towards ``budget`` starts its E worlds from."""
    k = sorted(set(unit.budgets) | {budget}).index(budget)
    if (k + 1) * num_worlds > WORLD_SEED_STRIDE:
        raise ValueError(
            f"{len(unit.budgets)} budgets x {num_worlds} worlds exceed WORLD_SEED_STRIDE {WORLD_SEED_STRIDE}"
        )
    start = unit.world_seed_base + unit.seed * WORLD_SEED_STRIDE + k * num_worlds
    return range(start, start + num_worlds)


def model_seed(unit: Unit) -> int:
    """The backend's seed (network initialisation, exploration noise, minibatch order) of a unit:
    ``world_seed_base + seed``, so that the main run's training seed s is another seed than the
    ablation's s (settings chosen by the ablation are reported on fresh seeds, issue 18 item 2)."""
    return int(unit.world_seed_base) + int(unit.seed)


def train_args(unit: Unit, task: Task, arm: Arm, folder: Path, budget: int):
    """The train arguments of the unit's training up to ``budget`` (resuming): the arm's
    backend's dataclass (``agents.sb3.TrainArgs``, ``agents.torchrl.args.TorchRLTrainArgs``)."""
    s = unit.ppo
    kwargs = env_kwargs_for(task, arm)
    overrides = {k: v for k, v in kwargs.items() if k not in ("residual", "residual_scale")}
    common: dict[str, Any] = dict(
        scenario=task.scenario, residual=arm.residual, residual_scale=float(kwargs.get("residual_scale", 0.3)),
        timesteps=max(int(budget), 1), seed=model_seed(unit), overrides=overrides, out=str(folder), resume=True,
        learning_rate=s.learning_rate, gamma=s.gamma, net_arch=s.net_arch, log_std_init=arm.log_std_init,
        checkpoint_freq=0, num_worlds=s.num_worlds, world_seed=train_world_seeds(unit, budget, s.num_worlds).start,
        n_steps=s.n_steps, n_epochs=s.n_epochs, norm_reward=True, verbose=0,
    )  # fmt: skip
    if arm.backend == "torchrl":
        from agents.torchrl.args import TorchRLTrainArgs

        return TorchRLTrainArgs(**common, algo=arm.algo, minibatches=s.n_minibatches)
    from agents.sb3.train import TrainArgs

    slots = training_slots(task, arm, s.num_worlds)
    # no evaluation during training (eval_freq 0), but the unused evaluation env is still built:
    # with num_robots_choices it needs a world per size
    eval_worlds = max(2, len(kwargs.get("num_robots_choices", ())))
    return TrainArgs(**common, batch_size=s.n_steps * slots // s.n_minibatches, norm_obs=False, eval_freq=0,
                     eval_worlds=eval_worlds, progress_bar=False)  # fmt: skip


def _hooks(unit: Unit, task: Task, arm: Arm):
    """The backend's hooks: config.json's unit keys and the evaluation env; on SB3 also the
    residual levers (zero init, critic warm-up, scale ramp: ``agents.bench.residual``)."""
    if (
        arm.backend == "torchrl"
    ):  # zero init when residual is the backend's own; no warm-up or ramp (Arm checks)
        from agents.torchrl.train import TorchRLHooks

        return TorchRLHooks(config_extra=unit.describe(), policy_env_kwargs=eval_env_kwargs(task, arm))
    from agents.bench.residual import ResidualLevers, zero_action_mean
    from agents.sb3.train import TrainHooks

    return TrainHooks(
        on_new_model=zero_action_mean if arm.zero_init else None,
        callbacks=lambda vec: [ResidualLevers(arm, vec)],
        config_extra=unit.describe(),
        policy_env_kwargs=eval_env_kwargs(task, arm),
    )


def _train_and_evaluate(unit: Unit, task: Task, arm: Arm, folder: Path, budget: int, log) -> None:
    """Train the unit on to ``budget`` through the arm's backend of the run layer, evaluate the
    run's final model, record it."""
    import contextlib
    import io

    import torch

    from agents.runs.backend import get_backend
    from agents.runs.resolve import resolve

    torch.set_num_threads(1)
    t0, c0 = time.perf_counter(), time.process_time()
    backend = get_backend(arm.backend)
    with contextlib.redirect_stdout(io.StringIO()):  # the backend's own progress lines
        backend.train(train_args(unit, task, arm, folder, budget), _hooks(unit, task, arm), locked=True)
    summary = json.loads((folder / "train_summary.json").read_text())
    reached = int(summary["num_timesteps"])
    train_seconds, train_cpu = time.perf_counter() - t0, time.process_time() - c0
    t1, c1 = time.perf_counter(), time.process_time()
    policy = resolve(folder).policy  # the final model (model.zip, model.pt)
    result = evaluate_policy_on_task(task, arm, policy, unit.eval_seeds, arm.scale_at(reached))
    _record(
        folder,
        unit,
        budget,
        reached,
        result,
        (time.perf_counter() - t1, time.process_time() - c1),
        (train_seconds, train_cpu),
    )
    log(
        f"{unit.task} {unit.arm} s{unit.seed}: {reached:>9,} timesteps, score "
        f"{result['score']:.3f} (train {train_seconds:.0f} s, eval {time.perf_counter() - t1:.0f} s)"
    )


def eval_env_kwargs(task: Task, arm: Arm) -> dict:
    """The env a trained policy of (task, arm) is evaluated in (``agents.runs.resolve`` reads it
    from config.json): training-only options dropped, the final residual scale."""
    kwargs = {k: v for k, v in env_kwargs_for(task, arm).items() if k not in task.train_overrides}
    if arm.residual:
        kwargs["residual_scale"] = float(arm.residual_scale)
    return kwargs


def _check_unit(folder: Path, unit: Unit) -> None:
    """A folder holds one unit: a config.json of another (task, arm, seed) is an error."""
    path = folder / "config.json"
    if not path.exists():
        return
    old = json.loads(path.read_text())
    if {k: old.get(k) for k in ("task", "arm")} != {"task": unit.task, "arm": unit.arm} or old.get(
        "unit_seed", old.get("seed")
    ) != unit.seed:
        raise ValueError(
            f"{folder} holds a different unit: {old.get('task')}/{old.get('arm')}/{old.get('seed')}"
        )


def _segment_seeds(unit: Unit, budget: int) -> list[list[int]]:
    """The E world seeds of each training segment up to ``budget`` (none for a scripted arm)."""
    if budget <= 0 or not get_arm(unit.arm).learns:
        return []
    E = unit.ppo.num_worlds
    return [list(train_world_seeds(unit, b, E)) for b in sorted(unit.budgets) if 0 < b <= budget]


def _record(folder, unit, budget, reached, result, eval_time: tuple, train_time: tuple) -> None:
    """One evaluation line; the times are (wall seconds, CPU seconds of this process): the CPU
    time is the unit's cost on a shared machine, where wall time depends on the load."""
    (eval_seconds, eval_cpu), (train_seconds, train_cpu) = eval_time, train_time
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
            "train_cpu_seconds": float(train_cpu),
            "eval_cpu_seconds": float(eval_cpu),
            # the worlds every training segment up to this budget started from (issue 30 item 4)
            "train_world_seeds": _segment_seeds(unit, budget),
            "eval_seeds": [int(s) for s in unit.eval_seeds],
            **result,
        },
    )
