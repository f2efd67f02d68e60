"""Evaluate any policy over scenarios x seeds and report every metric of the env.

One path for scripted, RL and residual policies: anything with SB3's
``predict(observation, state, episode_start, deterministic)`` is run on all seeds of a
scenario at once (one batched ``SwarmCore`` with a world per seed; world i reset with seed
``seeds[i]``, which reproduces ``formation_v1.parallel_env(...).reset(seed=seeds[i])``), in
the one loop ``baselines.rollout.rollout``. Each metric is reported as mean, standard deviation (ddof = 1) and a 95% confidence interval
of the mean (Student's t, clipped to the metric's range: ``baselines.stats``), in the terminal
and as JSON/CSV files.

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
from baselines.rollout import rollout
from baselines.stats import summarize_rows
from swarm_env.core import SwarmCore, make_config
from swarm_env.metrics import METRIC_UNITS
from swarm_env.validation import check_seed

__all__ = [
    "EvalResult", "evaluate", "make_policy", "summarize", "jsonable", "POLICY_NAMES",
    "EVAL_SEED_START", "eval_seeds",
]  # fmt: skip

POLICY_NAMES = ("potential-field", "random", "zero")

#: The first held-out evaluation seed. Training never resets a world with a seed this large:
#: SB3 training worlds use ``seed + e`` (or ``world_seed + e``), the periodic evaluation during
#: training ``eval_seed + e`` (default 10,000 + e), FormationBench's held-out episodes
#: 100,000 ... 100,019, its training worlds 1,000,000 + ... and its ablation's 3,000,000 + ...
#: (agents.bench.protocol); evaluation defaults to 9,000,000, 9,000,001, ...
EVAL_SEED_START = 9_000_000


def eval_seeds(count: int = 10, start: int = EVAL_SEED_START) -> range:
    """``count`` held-out evaluation seeds from ``start`` (default ``EVAL_SEED_START``)."""
    return range(int(start), int(start) + int(count))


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
    identical: bool = False
    """every seed gave the same episode (a scenario without randomness): the summary is of one
    episode (n = 1), not of len(seeds) copies of it"""

    @property
    def label(self) -> str:
        return f"{self.scenario} | {self.policy}" + (f" | {self.variant}" if self.variant else "")

    def table(self) -> str:
        """A plain-text table: metric [unit], mean, std (ddof = 1), 95% interval of the mean, n.

        Intervals come from ``baselines.stats`` and stay inside the metric's range (marked
        ``*`` when clipped); values are rounded to 4 significant digits, so round-off noise
        (a std of 6e-14 for identical values) prints as 0."""
        head = f"{'metric [unit]':<34} {'mean':>9} {'std':>9} {'95% CI of the mean':>23} {'n':>3}"
        lines = [f"{self.label}  ({len(self.seeds)} seeds)", head]
        if self.identical:
            lines.insert(1, IDENTICAL_NOTE.format(k=len(self.seeds)))
        clipped = False
        for name, s in self.summary.items():
            label = f"{name} [{METRIC_UNITS.get(name, '-')}]"
            if s["n"] == 0:
                lines.append(f"{label:<34} {'-':>9} {'-':>9} {'-':>23} {0:>3}")
                continue
            mean, std = s["mean"], s["std"]
            scale = max(abs(mean), 1.0)
            std_text = "-" if std is None else _num(std if std > 1e-9 * scale else 0.0)
            mark = "*" if "clipped" in str(s.get("interval", "")) else " "
            clipped |= mark == "*"
            ci = f"[{_num(s['ci95_low'], scale)}, {_num(s['ci95_high'], scale)}]{mark}" if s["n"] > 1 else "-"
            lines.append(f"{label:<34} {_num(mean, scale):>9} {std_text:>9} {ci:>23} {s['n']:>3}")
        if clipped:
            lines.append("* interval clipped to the metric's range")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "policy": self.policy,
            "variant": self.variant,
            "seeds": self.seeds,
            "env_kwargs": jsonable(self.env_kwargs),
            "summary": self.summary,
            "identical_episodes": self.identical,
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


IDENTICAL_NOTE = (
    "note: the {k} seeds gave identical episodes (this scenario's start and targets do not depend "
    "on the seed), so the statistics are of one episode: n = 1"
)


def identical_episodes(per_seed: list[dict]) -> bool:
    """Whether every row equals the first one in every metric (the seed left out)."""
    if len(per_seed) < 2:
        return False
    first = {k: v for k, v in per_seed[0].items() if k != "seed"}
    return all({k: v for k, v in row.items() if k != "seed"} == first for row in per_seed[1:])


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


def summarize(per_seed: list[dict]) -> dict[str, dict[str, float | int | str | None]]:
    """Mean, std (ddof = 1), 95% interval of the mean and count of every metric over the seeds,
    as ``baselines.stats.summarize`` makes them (the interval clipped to the metric's range,
    ``interval`` saying how it was made).

    None values (e.g. ``all_inside_time`` when never all inside) are left out of that metric's
    statistics, so ``n`` says for how many seeds it exists; booleans count as 0/1. Undefined
    numbers (no values; the std of one value) are None.
    """
    names = [k for k in per_seed[0] if k != "seed"]
    out = {}
    for name, s in summarize_rows(per_seed, names).items():
        out[name] = {
            "mean": _finite(s.mean),
            "std": _finite(s.std),
            "ci95_low": _finite(s.low),
            "ci95_high": _finite(s.high),
            "n": s.n,
            "interval": s.method,
        }
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _num(x: float, scale: float | None = None) -> str:
    """4 significant digits; |x| below 1e-9 of ``scale`` (round-off) prints as 0."""
    if scale is not None and abs(x) < 1e-9 * scale:
        x = 0.0
    return f"{x:.4g}"


def _check_seed(j: int, seed: object) -> int:
    """seeds[j] as an int >= 0 (numpy seeds are never negative); None, floats, bools raise."""
    if seed is None:
        raise TypeError(f"seeds[{j}] must be an integer >= 0, got None")
    return check_seed(seed, f"seeds[{j}]")


def make_policy(policy: str, env, seed: int = 0):
    """A scripted policy by name ("potential-field", "random", "zero") for ``env`` (a
    PettingZoo env or a SwarmCore). Trained policies are not names: load them with
    ``agents.runs.resolve.resolve(path).policy`` and pass the object."""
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
        + f" (names: {', '.join(POLICY_NAMES)}; for a trained run pass agents.runs.resolve.resolve(path).policy)"
    )


def evaluate(
    policy: str | Callable,
    scenario: str = "convergence",
    seeds: Iterable[int] = eval_seeds(10),
    variant: str | None = None,
    progress: bool = True,
    deterministic: bool = True,
    **env_kwargs,
) -> EvalResult:
    """Run ``policy`` for one episode per seed and summarise the env's metrics.

    Args:
        policy: a scripted policy's name (see ``make_policy``), an object with ``predict``
            (e.g. ``agents.runs.resolve.resolve(path).policy``), or a factory callable
            ``core -> policy`` (called with the batched ``SwarmCore``). No file formats here.
        scenario: a registered scenario name.
        seeds: one episode per seed (default 10 held-out seeds from ``EVAL_SEED_START``).
            If every seed gives the same episode (a deterministic scenario) the result says so
            (``identical``) and its summary is of one episode, n = 1.
        variant: "basic" | "modified" | "field" sets attraction/obstacle/repulsion together
            (see ``baselines.policies.VARIANTS``); None keeps the scenario's (or env_kwargs').
        progress: show a progress bar over steps.
        deterministic: passed to ``predict``.
        **env_kwargs: env options and scenario overrides (e.g. radius=50, residual=True).

    Returns:
        EvalResult with per-seed metrics (plus ``mean_return``, the episode return averaged
        over robots) and their summary.
    """
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Iterable):
        raise TypeError(f"seeds must be an iterable of integers >= 0, got {seeds!r}")
    seeds = [_check_seed(j, s) for j, s in enumerate(seeds)]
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
    label = f"{scenario} {policy_name} {variant or ''}".strip()
    per_seed = rollout(core, agent, seeds, deterministic=deterministic, progress=label if progress else False)
    identical = identical_episodes(per_seed)
    return EvalResult(
        scenario=scenario if isinstance(scenario, str) else scenario.name,
        policy=policy_name,
        variant=variant,
        seeds=seeds,
        env_kwargs=kwargs,
        per_seed=per_seed,
        summary=summarize(per_seed[:1] if identical else per_seed),
        identical=identical,
    )
