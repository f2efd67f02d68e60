"""The one summary statistic of the project: mean, std (ddof = 1), n and a 95% interval of the
mean that respects the metric's range.

    from baselines.stats import summarize, summarize_rows
    s = summarize([0.91, 0.88, 0.97], low=0.0, high=1.0)
    s.mean, s.std, s.low, s.high, s.method      # method says how the interval was made
    str(s)                                      # "0.920 [0.808, 1.000]"
    table = summarize_rows(per_seed_rows)       # metric name -> Summary, ranges from METRIC_RANGES

The interval is Student's t interval for the mean, mean +- t_{0.975, n-1} s / sqrt(n). A metric
that cannot leave [low, high] (a fraction, a count) gets its interval clipped to that range, and
``method`` then says "t95, clipped to [0, 1]", so a reader never sees a fraction's interval
reach 1.06 or a count's reach -0.10. With n = 1 the interval is the single value and the std
is NaN (there is no spread to estimate). ``None`` and NaN values (a metric undefined for that
episode, e.g. ``all_inside_time`` when the swarm never got in) are left out and counted in
``missing``.

Statistics *across training runs* of RL (interquartile mean, stratified bootstrap, performance
profiles) are rliable's job: see ``agents.bench.aggregate``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Summary", "summarize", "summarize_rows", "METRIC_RANGES", "t_quantile"]

#: The range each episode metric of ``swarm_env.metrics`` can take (None: unbounded that side).
METRIC_RANGES: dict[str, tuple[float | None, float | None]] = {
    "inside_fraction": (0.0, 1.0),
    "inside_fraction_tail": (0.0, 1.0),
    "all_inside_time": (0.0, None),
    "converged": (0.0, 1.0),
    "min_separation": (0.0, None),
    "collisions": (0.0, None),
    "obstacle_contacts": (0.0, None),
    "contact_time": (0.0, None),
    "obstacle_contact_time": (0.0, None),
    "max_robot_penetration": (0.0, None),
    "max_obstacle_penetration": (0.0, None),
    "collided_fraction": (0.0, 1.0),
    "coverage": (0.0, 1.0),
    "shape_error": (0.0, None),
    "connectivity": (0.0, 1.0),
    "min_lambda2": (0.0, None),
    "convergence_time": (0.0, None),
    "uniformity": (0.0, None),
    "mean_path_length": (0.0, None),
    "control_effort": (0.0, 1.0),
    "time": (0.0, None),
    "score": (0.0, 1.0),
    # the safety filter's (swarm_env.safety): a change of the force is at most 2 m a_max
    "filter_intervention_rate": (0.0, 1.0),
    "filter_mean_correction": (0.0, 2.0),
    "filter_infeasible_rate": (0.0, 1.0),
}

# two-sided 97.5% quantiles of Student's t for 1..30 degrees of freedom (scipy.stats.t.ppf)
_T975 = (
    12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
    2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860,
    2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
)  # fmt: skip


def t_quantile(dof: int) -> float:
    """t_{0.975, dof}: the factor of a two-sided 95% interval (normal 1.96 beyond 30 dof,
    with a 1/dof correction that stays within 0.3% of the exact value)."""
    if dof < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {dof}")
    if dof <= len(_T975):
        return _T975[dof - 1]
    return 1.959964 + 2.37 / dof


@dataclass(frozen=True)
class Summary:
    """Mean, std (ddof = 1), count and a 95% interval of the mean of one metric."""

    mean: float
    std: float
    n: int
    low: float
    high: float
    method: str
    missing: int = 0

    def to_dict(self) -> dict:
        return asdict(self)

    def format(self, digits: int = 3) -> str:
        """ "mean [low, high]" rounded to ``digits`` decimals (no float noise like 5.99e-14)."""
        if self.n == 0:
            return "--"
        f = f"{{:.{digits}f}}"
        return f"{f.format(_clean(self.mean))} [{f.format(_clean(self.low))}, {f.format(_clean(self.high))}]"

    def __str__(self) -> str:
        return self.format()


def _clean(x: float) -> float:
    """-0.0 and tiny round-off (|x| < 1e-12) print as 0."""
    return 0.0 if abs(x) < 1e-12 else float(x)


def summarize(
    values: Iterable[float | None],
    *,
    low: float | None = None,
    high: float | None = None,
    confidence: float = 0.95,
) -> Summary:
    """Summary of one metric over episodes (or seeds).

    Args:
        values: the metric per episode; None / NaN are left out (counted in ``missing``).
        low, high: the metric's range, if bounded; the interval is clipped to it.
        confidence: only 0.95 is supported (the table of t quantiles is for 95%).

    Raises:
        ValueError: a confidence other than 0.95, low > high, or an infinite value.
    """
    if confidence != 0.95:
        raise ValueError(f"only 95% intervals are supported, got confidence={confidence!r}")
    if low is not None and high is not None and low > high:
        raise ValueError(f"low must be <= high, got low={low!r}, high={high!r}")
    raw = [None if v is None else float(v) for v in values]
    kept = np.array([v for v in raw if v is not None and not math.isnan(v)], dtype=np.float64)
    missing = len(raw) - len(kept)
    if np.isinf(kept).any():
        raise ValueError(f"cannot summarise infinite values: {kept[np.isinf(kept)][:3].tolist()}")
    n = len(kept)
    if n == 0:
        return Summary(math.nan, math.nan, 0, math.nan, math.nan, "no values", missing)
    mean = float(kept.mean())
    if n == 1:
        return Summary(mean, math.nan, 1, mean, mean, "n = 1, no interval", missing)
    std = float(kept.std(ddof=1))
    half = t_quantile(n - 1) * std / math.sqrt(n)
    lo, hi = mean - half, mean + half
    method = "t95"
    clipped_lo = low is not None and lo < low
    clipped_hi = high is not None and hi > high
    if clipped_lo or clipped_hi:
        lo = max(lo, low) if low is not None else lo
        hi = min(hi, high) if high is not None else hi
        rng = f"[{_fmt_bound(low)}, {_fmt_bound(high)}]"
        method = f"t95, clipped to {rng}"
    return Summary(mean, std, n, float(lo), float(hi), method, missing)


def _fmt_bound(x: float | None) -> str:
    return "inf" if x is None else f"{x:g}"


def summarize_rows(
    rows: Sequence[Mapping[str, object]],
    names: Iterable[str] | None = None,
    ranges: Mapping[str, tuple[float | None, float | None]] = METRIC_RANGES,
) -> dict[str, Summary]:
    """Summaries of several metrics over rows (one dict per episode).

    Args:
        rows: per-episode dicts, e.g. ``baselines.rollout.rollout``'s.
        names: the metrics to summarise (default: every numeric key of the first row but
            "seed").
        ranges: name -> (low, high) used to clip intervals (default ``METRIC_RANGES``).
    """
    if names is None:
        names = [k for k, v in (rows[0].items() if rows else ()) if k != "seed" and _numeric(v)]
    out = {}
    for name in names:
        lo, hi = ranges.get(name, (None, None))
        out[name] = summarize([_as_float(r.get(name)) for r in rows], low=lo, high=hi)
    return out


def _numeric(v: object) -> bool:
    return v is None or isinstance(v, (bool, int, float, np.integer, np.floating, np.bool_))


def _as_float(v: object) -> float | None:
    if v is None:
        return None
    return float(v)  # bools become 0/1
