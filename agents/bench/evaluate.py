"""Anyone's policy on FormationBench: ``evaluate(policy, task)`` on a task's held-out seeds.

    import numpy as np
    from agents.bench import evaluate

    class Still:  # any object with SB3's predict: obs (N * E, D) -> actions (N * E, 2)
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 2), np.float32), state

    out = evaluate(Still(), "chatter", seeds=range(100_000, 100_004))
    print(f"{out['score']:.3f}", out["ci"], len(out["episodes"]), out["collisions"])
    out = evaluate(Still(), "chatter", seeds=[100_000], residual=True)  # zero correction = the controller

(the test ``tests/agents/test_bench_evaluate.py`` runs this example). ``policy`` is an SB3 model,
``agents.runs.resolve(...).policy`` (SB3, RLlib), a TorchRL policy or a scripted one; with
``residual=True`` its actions are corrections to the paper's controller (scaled by
``residual_scale``, default the ``residual`` arm's). A *factory* (a class or function taking the
core, such as ``baselines.policies.PotentialFieldPolicy``) is called once per evaluation case
and then asked per case.

**Batching.** Every evaluation case of a task (generalize has 7, each its own swarm size or
shape, so its own core) runs in lockstep: one loop over the longest horizon, each case's core
stepped for all its seeds at once, and one ``predict`` call per step on the observations of
every robot of every case and seed, concatenated case after case (robot-major within a world,
worlds concatenated, as ``agents.sb3.SwarmVecEnv`` gives them). A case whose episodes have
all ended is no longer stepped. ``benchmarks/bench_evaluate.py`` measures the speed-up against
case-after-case evaluation (what the protocol did before; it now evaluates through ``evaluate``): on generalize,
an untrained SB3 PPO MlpPolicy, 4 seeds, ``python benchmarks/bench_evaluate.py --seeds 4`` gave
805 s case after case and 487 s in lockstep (x1.65, scores identical), on the 2 shared cores
under a load of about 9 (wall times; rerun on a quiet machine for the absolute cost).

Returns ``{"score", "ci", "n", "episodes", "cases", ...safety}``: the score is the mean over
seeds of the mean over cases, ``ci`` its t 95% interval over seeds (None below 3 seeds), the
episodes one row per (case, seed), and the safety metrics the means over episodes of the env's
own metrics (``collisions`` and ``obstacle_contacts`` are onsets; ``contact_time``,
``obstacle_contact_time``, ``max_robot_penetration``, ``max_obstacle_penetration`` and
``collided_fraction`` when the env reports them; None otherwise).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from agents.bench.tasks import HELD_OUT_SEEDS, REWARD_WEIGHTS, Task, get_task
from baselines.rollout import make_core
from swarm_env.metrics import CONTACT_METRICS
from swarm_env.observations import ObservationConfig
from swarm_env.safety import FILTER_METRICS, SAFETY_OPTION_NAMES

__all__ = [
    "evaluate",
    "evaluate_run_or_name",
    "rollout_cases",
    "as_eval_record",
    "SAFETY_KEYS",
    "MIN_SEEDS_FOR_INTERVAL",
    "OBSERVATION_OPTIONS",
    "ENV_OPTIONS",
]

#: per-episode safety metrics reported beside the score (means over episodes; a key the env does
#: not report is None): swarm_env's contact metrics and the closest approach
SAFETY_KEYS = (*CONTACT_METRICS, "min_separation")

#: the env options ``evaluate(env_options=...)`` accepts: what a policy's observation depends on
OBSERVATION_OPTIONS = (*(f.name for f in dataclasses.fields(ObservationConfig)), "extra_observations")

#: the env options ``evaluate(env_options=...)`` accepts: the observation options and the safety
#: filter's (``safety_filter=True`` scores any policy through ``swarm_env.safety``, at evaluation)
ENV_OPTIONS = (*OBSERVATION_OPTIONS, *SAFETY_OPTION_NAMES)

#: below this many seeds no interval is given (statistics rule of FormationBench)
MIN_SEEDS_FOR_INTERVAL = 3


def _seeds(seeds) -> list[int]:
    seeds = list(HELD_OUT_SEEDS if seeds is None else seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed, got an empty list")
    for s in seeds:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
            raise TypeError(f"seeds must be integers, got {s!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {seeds!r}")
    return [int(s) for s in seeds]


def _task(task) -> Task:
    if isinstance(task, Task):
        return task
    if isinstance(task, str):
        return get_task(task)
    raise TypeError(f"task must be a task name or an agents.bench.tasks.Task, got {task!r}")


def _observation_options(options: dict | None) -> dict:
    """The env options a policy's observation depends on and the safety filter's; any other key
    raises."""
    options = dict(options or {})
    bad = sorted(k for k in options if k not in ENV_OPTIONS)
    if bad:
        raise ValueError(
            f"env_options may hold only observation and safety filter options {sorted(ENV_OPTIONS)}, got {bad}"
        )
    return options


def _is_factory(policy) -> bool:
    return isinstance(policy, type) or (callable(policy) and not hasattr(policy, "predict"))


def eval_env_kwargs(residual: bool, residual_scale: float | None) -> dict:
    """The env a policy is scored in: the task reward and the residual flag (and its scale)."""
    if not isinstance(residual, (bool, np.bool_)):
        raise TypeError(f"residual must be True or False, got {residual!r}")
    kwargs: dict = {"reward_weights": dict(REWARD_WEIGHTS), "residual": bool(residual)}
    if residual:
        if residual_scale is None:
            from agents.bench.arms import get_arm

            residual_scale = get_arm("residual").residual_scale
        kwargs["residual_scale"] = float(residual_scale)
    elif residual_scale is not None:
        raise ValueError(f"residual_scale={residual_scale!r} needs residual=True")
    return kwargs


def evaluate(
    policy,
    task,
    seeds: Iterable[int] | None = None,
    residual: bool = False,
    *,
    residual_scale: float | None = None,
    deterministic: bool = True,
    env_options: dict | None = None,
) -> dict:
    """Score ``policy`` on every evaluation case of ``task`` (see the module docstring).

    Args:
        policy: an object with SB3's ``predict``, or a factory ``core -> such an object``.
        task: a task name (``agents.bench.tasks.task_names()``) or a ``Task``.
        seeds: the world seeds (default the task's held-out seeds, ``Task.eval_seeds()``:
            ``HELD_OUT_SEEDS`` for v1's tasks); distinct integers.
        residual: True when the policy's actions are corrections to the controller.
        residual_scale: the correction's share of m a_max (only with ``residual``).
        deterministic: passed to ``predict``.
        env_options: observation options the policy was trained with, applied to every case
            (``observe_controller``, ``num_neighbours``, ``extra_observations``, ...;
            ``OBSERVATION_OPTIONS``), and the safety filter's (``safety_filter=True``,
            ``safety_margin``, ``safety_gain``: the policy's forces filtered, the result then
            carries the filter's means ``FILTER_METRICS``); anything else raises, since the task
            fixes the scenario and the reward.

    Raises:
        ValueError / TypeError: an unknown task, bad seeds, residual_scale without residual,
            a policy without ``predict`` whose actions have the wrong shape.
    """
    t = _task(task)
    seeds = _seeds(t.eval_seeds() if seeds is None else seeds)
    if not (_is_factory(policy) or hasattr(policy, "predict")):
        raise TypeError(
            f"policy must have predict(obs, state, episode_start, deterministic) or be a factory, got {policy!r}"
        )
    kwargs = {**eval_env_kwargs(residual, residual_scale), **_observation_options(env_options)}
    cases = t.cases()
    cores = [make_core(c.scenario, num_worlds=len(seeds), **{**kwargs, **c.overrides}) for c in cases]
    recorders = [t.make_score(core.scenario) for core in cores]
    rows = rollout_cases(cores, policy, seeds, recorders, deterministic=deterministic)
    episodes = [{"case": c.name, **r} for c, case_rows in zip(cases, rows, strict=True) for r in case_rows]
    return summarise_episodes(episodes, [c.name for c in cases], seeds, t.score_range)


def rollout_cases(
    cores: Sequence, policy, seeds: Sequence[int], recorders: Sequence, *, deterministic: bool = True
) -> list[list[dict]]:
    """One episode per seed in every core, all cores in lockstep (one ``predict`` per step).

    Returns, per core, one row per seed as ``baselines.rollout.rollout`` gives it (the env's
    metrics, ``mean_return``, the recorder's keys)."""
    policies = [policy(core) for core in cores] if _is_factory(policy) else None
    obs = [core.reset(seeds=list(seeds)) for core in cores]
    for core, rec in zip(cores, recorders, strict=True):
        rec.start(core)
    runs = [_Run(core) for core in cores]
    state = None
    start = True
    while any(r.active.any() for r in runs):
        if policies is None:
            actions, state = _predict_all(policy, obs, state, start, deterministic)
        else:
            actions = [
                p.predict(o.reshape(-1, o.shape[-1]), None, _starts(o, start), deterministic)[0]
                for p, o in zip(policies, obs, strict=True)
            ]
        start = False
        for k, (run, rec) in enumerate(zip(runs, recorders, strict=True)):
            if run.active.any():
                obs[k] = run.step(actions[k], rec, seeds)
    return [r.finished_rows() for r in runs]


def _starts(o: np.ndarray, start: bool) -> np.ndarray:
    return np.full(o.shape[0] * o.shape[1], start, dtype=bool)


def _predict_all(policy, obs: list[np.ndarray], state, start: bool, deterministic: bool):
    """One predict call on every robot of every core; the actions split back per core."""
    flat = [o.reshape(-1, o.shape[-1]) for o in obs]
    x = np.concatenate(flat, axis=0)
    actions, state = policy.predict(x, state, np.full(len(x), start, dtype=bool), deterministic)
    actions = np.asarray(actions)
    if actions.shape != (len(x), 2):
        raise ValueError(f"policy.predict returned actions of shape {actions.shape}, expected {(len(x), 2)}")
    bounds = np.cumsum([len(f) for f in flat])[:-1]
    return np.split(actions, bounds), state


class _Run:
    """One core's episodes: the returns, which worlds are still running, the finished rows."""

    def __init__(self, core) -> None:
        self.core = core
        self.active = np.ones(core.num_worlds, dtype=bool)
        self.returns = np.zeros((core.num_worlds, core.num_robots))
        self.rows: list[dict | None] = [None] * core.num_worlds

    def step(self, actions: np.ndarray, rec, seeds: Sequence[int]) -> np.ndarray:
        core = self.core
        obs, rewards, terminated, truncated, _ = core.step(
            np.asarray(actions).reshape(core.num_worlds, core.num_robots, 2)
        )
        self.returns += np.where(self.active[:, None], rewards, 0.0)
        rec.step(core, self.active)
        done = (terminated | truncated) & self.active
        for e in map(int, np.flatnonzero(done)):  # once per episode end, not per step
            row = {
                "seed": int(seeds[e]),
                **core.metrics.summary(e),
                "mean_return": float(self.returns[e].mean()),
            }
            row.update(rec.finish(core, e))
            self.rows[e] = row
        self.active &= ~done
        return obs

    def finished_rows(self) -> list[dict]:
        """Every world's episode row, once all have ended."""
        rows = [row for row in self.rows if row is not None]
        if len(rows) != len(self.rows):
            raise RuntimeError(f"{len(self.rows) - len(rows)} episode(s) never ended")
        return rows


def summarise_episodes(
    episodes: list[dict], cases: list[str], seeds: list[int], score_range: tuple = (0.0, 1.0)
) -> dict:
    """Score (mean over seeds of the mean over cases), its interval over seeds, the safety means."""
    from baselines.stats import summarize

    by_seed: dict[int, list[float]] = {s: [] for s in seeds}
    for e in episodes:
        by_seed[e["seed"]].append(float(e["score"]))
    per_seed = np.array([np.mean(v) for v in by_seed.values()])
    n = len(per_seed)
    ci = None
    if n >= MIN_SEEDS_FOR_INTERVAL:
        s = summarize(per_seed, low=score_range[0], high=score_range[1])
        ci = (float(s.low), float(s.high))
    out = {
        "score": float(per_seed.mean()),
        "ci": ci,
        "n": n,
        "seed_scores": per_seed.tolist(),
        "cases": {c: float(np.mean([e["score"] for e in episodes if e["case"] == c])) for c in cases},
        "episodes": episodes,
    }
    for key in SAFETY_KEYS:
        vals = [float(v) for e in episodes if (v := e.get(key)) is not None]
        out[key] = float(np.mean(vals)) if vals else None
    for key in FILTER_METRICS:  # only when the safety filter was on
        vals = [float(v) for e in episodes if (v := e.get(key)) is not None]
        if vals:
            out[key] = float(np.mean(vals))
    return out


#: the per-episode keys a protocol evaluation record keeps (evals.jsonl)
RECORD_KEYS = ("seed", "score", "base_score", "contact_share", "inside_fraction", *SAFETY_KEYS,
               "harm", "obstacle_share", "impact_cost", "obstacle_impact_cost")  # fmt: skip


def as_eval_record(out: dict) -> dict:
    """``evaluate``'s result in the shape of a protocol evaluation (evals.jsonl, what
    ``agents.bench.report.load_results`` reads): ``{"cases": {case: {"episodes", "score"}},
    "score"}``, so the protocol can evaluate through ``evaluate`` (one lockstep rollout)."""
    cases: dict = {c: {"episodes": [], "score": float(v)} for c, v in out["cases"].items()}
    for e in out["episodes"]:
        cases[e["case"]]["episodes"].append(
            {
                k: (None if e.get(k) is None else float(e[k]) if k != "seed" else int(e[k]))
                for k in RECORD_KEYS
                if k in e
            }
        )
    return {"cases": cases, "score": float(out["score"])}


def evaluate_run_or_name(run_or_name: str | Path, task, seeds: Iterable[int] | None = None) -> dict:
    """``swarm-env bench --policy RUN_OR_NAME``: a run folder or model file (``agents.runs.resolve``,
    residual as the run was trained) or a scripted policy's name (``controller``: the paper's
    controller, zero correction on the residual env; ``zero``: zero force; ``random``; or a
    scripted arm's policy, ``go_and_stop``)."""
    from agents.bench.scripted import SCRIPTED
    from baselines.policies import RandomPolicy, ZeroPolicy

    named = {"controller": (ZeroPolicy, True), "zero": (ZeroPolicy, False), "random": (RandomPolicy, False),
             **{k: (v, False) for k, v in SCRIPTED.items()}}  # fmt: skip
    if isinstance(run_or_name, str) and run_or_name in named:
        factory, residual = named[run_or_name]
        return evaluate(factory, task, seeds, residual=residual)
    path = Path(run_or_name)
    if not path.exists():
        raise FileNotFoundError(
            f"--policy {str(run_or_name)!r}: no run folder or model file there, and not a name ({sorted(named)})"
        )
    from agents.runs.resolve import resolve

    run = resolve(path)
    scale = run.env_kwargs.get("residual_scale") if run.residual else None
    options = {k: v for k, v in run.env_kwargs.items() if k in OBSERVATION_OPTIONS}
    return evaluate(run.policy, task, seeds, residual=run.residual, residual_scale=scale, env_options=options)
