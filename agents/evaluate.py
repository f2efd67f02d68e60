"""Measure a trained run on fixed seeds (thin helpers over ``agents.runs.resolve``).

    from agents.evaluate import load_policy, policy_env_kwargs, evaluate_metrics, evaluate_run
    result = evaluate_run("runs/residual-r50")          # 10 held-out seeds, the run's scenario and options
    policy = load_policy("runs/residual-r50/model.zip")                   # or the run folder
    kwargs = policy_env_kwargs("runs/residual-r50")                        # {"residual": True, ..., "radius": 50}
    per_seed = evaluate_metrics(policy, range(1000, 1020), scenario=policy.scenario, **kwargs)
    print(compare_table([controller_result, result]))                      # side by side, paired

Which model file a path means, and how the run's ``config.json`` decides the scenario and env
options, is ``agents.runs.resolve``'s job (one resolver for the CLI, the benchmarks and every
backend). A residual policy's actions are corrections: build its env with the run's options
(``resolve_env`` or ``policy_env_kwargs``), never with the defaults.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from agents.runs.resolve import resolve, resolve_env, run_dir_of

__all__ = [
    "load_policy",
    "policy_env_kwargs",
    "policy_scenario",
    "run_config",
    "evaluate_metrics",
    "evaluate_run",
    "limit_torch_threads",
    "compare_table",
    "paired_differences",
    "COMPARE_METRICS",
]


def limit_torch_threads(threads: int = 1) -> None:
    """``torch.set_num_threads(threads)`` if torch is installed (a no-op otherwise).

    Evaluating a trained policy runs its network once per step on all robots of all worlds
    (a few hundred rows): torch's default of one thread per core gains nothing there, and on a
    loaded machine it made ``swarm-env evaluate --policy RUN`` about 10x slower than the
    controller (benchmarks/evaluate_speed.py measures both).

    Raises:
        ValueError: ``threads`` is not an integer >= 1.
    """
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"torch threads must be an integer >= 1, got {threads!r}")
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(threads)


def run_config(path: str | Path) -> dict:
    """The ``config.json`` of the run that ``path`` (a model file or run folder) belongs to."""
    import json

    return json.loads((run_dir_of(path) / "config.json").read_text())


def policy_env_kwargs(path: str | Path) -> dict:
    """The env options the policy at ``path`` was trained with: ``residual``,
    ``residual_scale`` and the scenario overrides (num_robots, radius, max_cycles,
    reward_weights, ...). Not the scenario name: see ``policy_scenario``."""
    return dict(run_config(path)["env_kwargs"])


def policy_scenario(path: str | Path) -> str:
    """The scenario name the policy at ``path`` was trained on."""
    from agents.runs.config import RunConfig

    return RunConfig.from_dict(run_config(path)).scenario


def load_policy(path: str | Path, device: str = "cpu"):
    """A saved model (model.zip, a checkpoint, best/best_model.zip or a run folder) as a policy
    with SB3's ``predict(observation, state, episode_start, deterministic)``
    (``resolve(path).policy``). Its ``env_kwargs`` and ``scenario`` attributes say which env
    it expects."""
    return resolve(path, device=device).policy


def evaluate_run(
    path: str | Path,
    seeds: Iterable[int] | None = None,
    scenario: str | None = None,
    variant: str | None = None,
    progress: bool = False,
    deterministic: bool = True,
    torch_threads: int = 1,
    **overrides,
):
    """Evaluate the run at ``path`` on its own scenario and options (explicit ``scenario`` and
    ``overrides`` win, checked by ``resolve_env``); a ``baselines.evaluate.EvalResult``. The
    network runs on ``torch_threads`` threads (``limit_torch_threads``)."""
    from baselines.evaluate import eval_seeds, evaluate

    limit_torch_threads(torch_threads)
    seeds = eval_seeds(10) if seeds is None else seeds
    resolved = resolve(path)
    scenario, kwargs = resolve_env(resolved, scenario, **overrides)
    return evaluate(
        resolved.policy,
        scenario,
        seeds,
        variant=variant,
        progress=progress,
        deterministic=deterministic,
        **kwargs,
    )


def evaluate_metrics(
    policy,
    seeds: Iterable[int],
    scenario: str = "convergence",
    deterministic: bool = True,
    **env_kwargs,
) -> list[dict]:
    """One episode per seed, through the baseline's harness (``baselines.evaluate.evaluate``):
    all seeds batched, world i reset with seed ``seeds[i]``, as
    ``formation_v1.parallel_env(...).reset(seed=seeds[i])`` would be.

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


#: The metrics ``compare_table`` shows by default (those present in the rows), in this order.
COMPARE_METRICS = (
    "inside_fraction_tail",
    "inside_fraction",
    "all_inside_time",
    "collisions",
    "contact_time",
    "obstacle_contacts",
    "min_separation",
    "control_effort",
    "mean_return",
)


def paired_differences(a, b, metric: str) -> list[float | None]:
    """``b - a`` of ``metric`` seed by seed (``EvalResult`` rows on the same seeds); None where
    either is undefined.

    Raises:
        ValueError: the two results were not run on the same seeds.
    """
    if list(a.seeds) != list(b.seeds):
        raise ValueError(f"paired differences need the same seeds: {a.seeds[:3]}... vs {b.seeds[:3]}...")
    out: list[float | None] = []
    for ra, rb in zip(a.per_seed, b.per_seed, strict=True):
        va, vb = ra.get(metric), rb.get(metric)
        out.append(None if va is None or vb is None else float(vb) - float(va))
    return out


def compare_table(
    results: list, metrics: Iterable[str] | None = None, labels: list[str] | None = None
) -> str:
    """One table, side by side: each result's mean [95% interval] per metric, then the paired
    difference (result - the first) with its 95% interval (``baselines.stats.summarize`` of the
    per-seed differences: the same seeds, so the seed-to-seed spread shared by both cancels).

    Args:
        results: ``baselines.evaluate.EvalResult`` objects on the same scenario and seeds.
        metrics: which metrics (default ``COMPARE_METRICS``, those the rows have).
        labels: a column name per result (default A, B, C, ...).
    """
    from baselines.stats import METRIC_RANGES, summarize
    from swarm_env.metrics import METRIC_UNITS

    if len(results) < 2:
        raise ValueError(f"compare needs at least two policies, got {len(results)}")
    if all(getattr(r, "identical", False) for r in results):  # deterministic scenario: one episode each
        import dataclasses

        results = [dataclasses.replace(r, per_seed=r.per_seed[:1], seeds=r.seeds[:1]) for r in results]
    labels = labels or [chr(ord("A") + i) for i in range(len(results))]
    names = [m for m in (metrics or COMPARE_METRICS) if m in results[0].per_seed[0]]
    col = 30
    head = f"{'metric [unit]':<30}" + "".join(f"  {lab:>{col}}" for lab in labels)
    head += "".join(f"  {f'{lab} - {labels[0]} (paired)':>{col}}" for lab in labels[1:])
    lines = [head]
    for m in names:
        low, high = METRIC_RANGES.get(m, (None, None))
        cells = [_cell(summarize([r.get(m) for r in res.per_seed], low=low, high=high)) for res in results]
        cells += [_cell(summarize(paired_differences(results[0], res, m)), sign=True) for res in results[1:]]
        lines.append(
            f"{f'{m} [{METRIC_UNITS.get(m, chr(45))}]':<30}" + "".join(f"  {c:>{col}}" for c in cells)
        )
    return "\n".join(lines)


def _cell(s, sign: bool = False) -> str:
    """``mean [low, high]`` (4 significant digits), ``mean`` for n = 1, ``-`` for no values."""
    if s.n == 0:
        return "-"
    fmt = "{:+.3g}" if sign else "{:.4g}"
    import dataclasses

    def tiny(x: float) -> float:  # round-off (a paired difference of 6e-16) prints as 0
        return 0.0 if abs(x) < 1e-9 else x

    s = dataclasses.replace(s, mean=tiny(s.mean), low=tiny(s.low), high=tiny(s.high))
    if s.n == 1:
        return fmt.format(s.mean)
    return f"{fmt.format(s.mean)} [{s.low:.3g}, {s.high:.3g}]"
