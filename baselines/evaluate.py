"""Evaluate any policy over scenarios x seeds and report every metric of the env.

One path for scripted, RL and residual policies: anything with SB3's
``predict(observation, state, episode_start, deterministic)`` is run on all seeds of a
scenario at once (one batched ``SwarmCore`` with a world per seed; world i reset with seed
``seeds[i]``, which reproduces ``formation_v0.parallel_env(...).reset(seed=seeds[i])``).
Each metric is reported as mean, standard deviation and a 95% confidence interval of the mean
(Student's t), in the terminal and as JSON/CSV files.

    from baselines import PotentialFieldPolicy
    from baselines.evaluate import evaluate
    result = evaluate("potential-field", "convergence", seeds=range(10), variant="field")
    print(result.table())
"""

from __future__ import annotations

import csv
import difflib
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from baselines.policies import VARIANTS, PotentialFieldPolicy, RandomPolicy, ZeroPolicy
from swarm_env.core import SwarmCore, make_config
from swarm_env.metrics import METRIC_NAMES

__all__ = ["EvalResult", "evaluate", "make_policy", "summarize", "jsonable", "POLICY_NAMES"]

POLICY_NAMES = ("potential-field", "random", "zero")

# two-sided 95% Student-t quantiles for 1..30 degrees of freedom; 1.96 beyond
_T95 = [
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
]


def _t95(dof: int) -> float:
    return _T95[dof - 1] if 1 <= dof <= len(_T95) else 1.96


@dataclass
class EvalResult:
    """Per-seed metrics and their summary for one (scenario, policy, variant)."""

    scenario: str
    policy: str
    variant: str | None
    seeds: list[int]
    env_kwargs: dict
    per_seed: list[dict] = field(default_factory=list)
    summary: dict[str, dict[str, float | int | None]] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return f"{self.scenario} | {self.policy}" + (f" | {self.variant}" if self.variant else "")

    def table(self) -> str:
        """A plain-text table: metric, mean, std, 95% CI, n."""
        lines = [self.label, f"{'metric':<22} {'mean':>10} {'std':>10} {'95% CI':>23} {'n':>3}"]
        for name, s in self.summary.items():
            if s["n"] == 0:
                lines.append(f"{name:<22} {'-':>10} {'-':>10} {'-':>23} {0:>3}")
                continue
            lo, hi = s["ci95_low"], s["ci95_high"]
            lines.append(
                f"{name:<22} {s['mean']:>10.4g} {s['std']:>10.3g} {f'[{lo:.4g}, {hi:.4g}]':>23} {s['n']:>3}"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "policy": self.policy,
            "variant": self.variant,
            "seeds": self.seeds,
            "env_kwargs": jsonable(self.env_kwargs),
            "summary": self.summary,
            "per_seed": self.per_seed,
        }

    def save(self, out: str | Path) -> tuple[Path, Path]:
        """Write ``<label>.json`` (summary and per-seed) and ``<label>.csv`` (per-seed rows)."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        stem = "_".join(
            x.replace("/", "-").replace(".zip", "")
            for x in (self.scenario, Path(self.policy).stem, self.variant or "")
            if x
        )
        jpath, cpath = out / f"{stem}.json", out / f"{stem}.csv"
        jpath.write_text(json.dumps(self.to_dict(), indent=2))
        with cpath.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=["seed", *self.per_seed[0].keys() - {"seed"}])
            writer.writeheader()
            writer.writerows(self.per_seed)
        return jpath, cpath


def jsonable(obj, digits: int | None = None):
    """``obj`` with numpy scalars and arrays as plain Python values, non-finite floats as None,
    and floats rounded to ``digits`` when given -- ready for ``json.dumps``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, digits) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), digits)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return None if not math.isfinite(x) else (x if digits is None else round(x, digits))
    return obj


def summarize(per_seed: list[dict]) -> dict[str, dict[str, float | int | None]]:
    """Mean, std (ddof = 1), 95% t-interval and count of every metric over the seeds.

    None values (e.g. ``all_inside_time`` when never all inside) are left out of that metric's
    statistics, so ``n`` says for how many seeds it exists; booleans count as 0/1.
    """
    names = [k for k in per_seed[0] if k != "seed"]
    out = {}
    for name in names:
        vals = np.array([float(r[name]) for r in per_seed if r[name] is not None], dtype=np.float64)
        n = len(vals)
        if n == 0:
            out[name] = {"mean": None, "std": None, "ci95_low": None, "ci95_high": None, "n": 0}
            continue
        mean = float(vals.mean())
        std = float(vals.std(ddof=1)) if n > 1 else 0.0
        half = _t95(n - 1) * std / math.sqrt(n) if n > 1 else 0.0
        out[name] = {"mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half, "n": n}
    return out


def make_policy(policy: str, env, seed: int = 0):
    """A scripted policy by name ("potential-field", "random", "zero") for ``env`` (a
    PettingZoo env or a SwarmCore). Trained policies are not names: load them with
    ``agents.resolve.resolve(path).policy`` and pass the object."""
    if policy == "potential-field":
        return PotentialFieldPolicy(env)
    if policy == "random":
        return RandomPolicy(env, seed=seed)
    if policy == "zero":
        return ZeroPolicy(env)
    hint = difflib.get_close_matches(str(policy), POLICY_NAMES, n=1)
    raise ValueError(
        f"unknown policy {policy!r}"
        + (f"; did you mean {hint[0]!r}?" if hint else "")
        + f" (names: {', '.join(POLICY_NAMES)}; for a trained run pass agents.resolve.resolve(path).policy)"
    )


def evaluate(
    policy: str | Callable,
    scenario: str = "convergence",
    seeds: Iterable[int] = range(10),
    variant: str | None = None,
    progress: bool = True,
    deterministic: bool = True,
    **env_kwargs,
) -> EvalResult:
    """Run ``policy`` for one episode per seed and summarise the env's metrics.

    Args:
        policy: a scripted policy's name (see ``make_policy``), an object with ``predict``
            (e.g. ``agents.resolve.resolve(path).policy``), or a factory callable
            ``core -> policy`` (called with the batched ``SwarmCore``). No file formats here.
        scenario: a registered scenario name.
        seeds: one episode per seed.
        variant: "basic" | "modified" | "field" sets attraction/obstacle/repulsion together
            (see ``baselines.policies.VARIANTS``); None keeps the scenario's (or env_kwargs').
        progress: show a progress bar over steps.
        deterministic: passed to ``predict``.
        **env_kwargs: env options and scenario overrides (e.g. radius=50, residual=True).

    Returns:
        EvalResult with per-seed metrics (plus ``mean_return``, the episode return averaged
        over robots) and their summary.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("need at least one seed")
    kwargs = dict(env_kwargs)
    if variant is not None:
        if variant not in VARIANTS:
            raise ValueError(f"unknown variant {variant!r}; choose one of {list(VARIANTS)}")
        kwargs.update(VARIANTS[variant])
    policy_name = (
        policy
        if isinstance(policy, str)
        else getattr(policy, "name", None) or getattr(policy, "__name__", type(policy).__name__)
    )
    core = SwarmCore(make_config(scenario, **kwargs), num_worlds=len(seeds))
    if isinstance(policy, str):
        agent = make_policy(policy, core)
    elif hasattr(policy, "predict"):
        agent = policy
    else:
        agent = policy(core)
    obs = core.reset(seeds=seeds)
    E, N = core.num_worlds, core.num_robots
    returns = np.zeros((E, N))
    finished = np.zeros(E, dtype=bool)
    rows: list[dict | None] = [None] * E
    bar = _progress(core.max_cycles, progress, f"{scenario} {policy_name} {variant or ''}".strip())
    episode_start = np.ones(E * N, dtype=bool)
    while not finished.all():
        actions, _ = agent.predict(obs.reshape(E * N, -1), None, episode_start, deterministic)
        episode_start[:] = False
        obs, rewards, terminated, truncated, _ = core.step(np.asarray(actions).reshape(E, N, 2))
        returns += np.where(finished[:, None], 0.0, rewards)
        done = (terminated | truncated) & ~finished
        for e in np.flatnonzero(done):
            rows[e] = {
                "seed": seeds[e],
                **core.metrics.summary(int(e)),
                "mean_return": float(returns[e].mean()),
            }
        finished |= done
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    per_seed = [r for r in rows if r is not None]
    return EvalResult(
        scenario=scenario if isinstance(scenario, str) else scenario.name,
        policy=policy_name,
        variant=variant,
        seeds=seeds,
        env_kwargs=kwargs,
        per_seed=per_seed,
        summary=summarize(per_seed),
    )


def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="step", leave=False)


def metric_names() -> tuple[str, ...]:
    return (*METRIC_NAMES, "mean_return")
