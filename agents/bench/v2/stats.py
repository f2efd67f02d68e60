"""FormationBench v2's statistics: paired differences on common worlds, t intervals, strata.

Every arm and every bar is evaluated on the same held-out worlds (a task's ``eval_seeds()`` in
each of its cases), so a comparison is *paired*: the difference of two episodes on the same
world, not of two unrelated resamples (v1 resampled the controller's episodes unpaired).

- ``paired_difference(arm, bar)``: ``arm`` is (seeds, cases, worlds) episode scores, one row
  per training seed; ``bar`` is (cases, worlds), a scripted bar's (deterministic, one run).
  Each training seed's difference is the mean over cases (the strata, equal weight) of the mean
  over worlds of ``arm - bar``; the interval is Student's t over the training seeds
  (``t_interval``), none below ``MIN_SEEDS`` seeds. A single run (``arm`` (cases, worlds): a
  scripted arm or a privileged reference against a bar) gets the stratified t over worlds: the variance is the sum over strata of ``s_h^2 / (n_h H^2)``, the
  degrees of freedom Welch-Satterthwaite's.
- ``t_interval(x)``: the mean and its two-sided 95% Student t interval. The coverage simulation
  (``coverage``, tests/agents/test_bench_v2_stats.py) checks it at the seed counts v2 uses
  (5 and 10) on a skewed per-seed distribution (one bad seed of five on average): it must cover
  the true mean at least 93% of the time. A percentile bootstrap at n = 5 covers about 85%.
- ``seed_summary(x)``: mean, worst seed and IQM (``scipy.stats.trim_mean(x, 0.25)``) side by side:
  the IQM of 5 seeds drops 2 of them, so the mean and the worst seed are reported beside it.
- ``normalise_to_bar(score, best_bar)``: (score - best bar) / (1 - best bar): 0 is the best
  scripted bar of the task, 1 a perfect score; ``normalise_to_bar(score, controller)`` is the
  controller-normalised score reported beside it.

**Platform tolerance.** Episodes are bit-for-bit deterministic on one machine, not across CPUs
and BLAS builds: on another CPU 7 of v1 reform's 20 controller episodes differed, two by one
robot (a robot inside or not at a phase end). A score may therefore differ by up to
``PLATFORM_TOLERANCE`` (2 robots of 20 in one episode of 20, 0.005 of a task mean) on another
platform; a reproduction within it is a reproduction.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as _st

__all__ = [
    "t_interval",
    "stratified_t_interval",
    "paired_difference",
    "seed_summary",
    "normalise_to_bar",
    "coverage",
    "verdict",
    "PLATFORM_TOLERANCE",
    "MIN_SEEDS",
]

#: a task mean may differ by this much on another CPU (see the module docstring)
PLATFORM_TOLERANCE = 0.005
#: fewer than this many training seeds: no interval
MIN_SEEDS = 3


def _finite(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite (a missing run is left out, not NaN)")
    return a


def t_interval(x, confidence: float = 0.95) -> tuple[float, tuple[float, float] | None]:
    """Mean of ``x`` and its two-sided Student t interval (None with fewer than 2 values)."""
    a = _finite(x, "values").ravel()
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    m = float(a.mean())
    if a.size < 2:
        return m, None
    half = float(_st.t.ppf(0.5 + confidence / 2, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))
    return m, (m - half, m + half)


def stratified_t_interval(strata, confidence: float = 0.95) -> tuple[float, tuple[float, float] | None]:
    """Mean over strata (equal weight) of each stratum's mean, and its t interval (Welch-
    Satterthwaite degrees of freedom); ``strata`` is a list of 1-D arrays."""
    cols = [_finite(s, "stratum").ravel() for s in strata]
    H = len(cols)
    if H == 0:
        raise ValueError("need at least one stratum")
    m = float(np.mean([c.mean() for c in cols]))
    if any(c.size < 2 for c in cols):
        return m, None
    parts = np.array([c.var(ddof=1) / c.size / H**2 for c in cols])
    var = float(parts.sum())
    if var == 0.0:
        return m, (m, m)
    dof = var**2 / float(np.sum(parts**2 / np.array([c.size - 1 for c in cols])))
    half = float(_st.t.ppf(0.5 + confidence / 2, dof) * math.sqrt(var))
    return m, (m - half, m + half)


def paired_difference(arm, bar) -> dict:
    """Arm minus bar on common worlds (see the module docstring).

    Args:
        arm: (seeds, cases, worlds) or (cases, worlds) (one run) episode scores.
        bar: (cases, worlds) the bar's episode scores on the same worlds, in the same order.

    Returns:
        {"diff", "low", "high", "n", "per_seed"}: low and high None when no interval can be given
        (fewer than MIN_SEEDS training seeds of a learned arm, or a stratum of one world).
    """
    a = _finite(arm, "arm episodes")
    b = _finite(bar, "bar episodes")
    single_run = a.ndim == 2  # a scripted arm: one deterministic run, its noise is the worlds'
    if single_run:
        a = a[None]
    if a.ndim != 3 or b.ndim != 2 or a.shape[1:] != b.shape:
        raise ValueError(
            f"arm (seeds, cases, worlds) {a.shape} and bar (cases, worlds) {b.shape} do not pair"
        )
    d = a - b[None]  # (seeds, cases, worlds): one difference per common world
    per_seed = d.mean(axis=2).mean(axis=1)
    out = {"diff": float(per_seed.mean()), "low": None, "high": None, "n": int(len(per_seed)),
           "per_seed": per_seed.tolist()}  # fmt: skip
    if single_run:
        _, ci = stratified_t_interval(list(d[0]))
    elif len(per_seed) >= MIN_SEEDS:
        _, ci = t_interval(per_seed)
    else:
        ci = None
    if ci is not None:
        out["low"], out["high"] = ci
    return out


def verdict(diff: dict) -> str:
    """ "+" when the interval lies above 0, "-" below, "" otherwise or without one."""
    if diff.get("low") is None:
        return ""
    return "+" if diff["low"] > 0 else "-" if diff["high"] < 0 else ""


def seed_summary(per_seed) -> dict:
    """{"mean", "worst", "iqm", "n"} of per-seed scores."""
    a = _finite(per_seed, "per-seed scores").ravel()
    return {"mean": float(a.mean()), "worst": float(a.min()), "iqm": float(_st.trim_mean(a, 0.25)),
            "n": int(a.size)}  # fmt: skip


def normalise_to_bar(score, bar) -> np.ndarray:
    """(score - bar) / (1 - bar): 0 at the bar, 1 perfect; a bar of 1 or more raises."""
    s, b = np.asarray(score, dtype=np.float64), np.asarray(bar, dtype=np.float64)
    if np.any(b >= 1.0):
        raise ValueError(f"a bar at or above 1 leaves no room to normalise: {np.ravel(b).tolist()}")
    return (s - b) / (1.0 - b)


def coverage(sample, n: int, true_mean: float, trials: int = 4000, seed: int = 0) -> float:
    """The fraction of ``trials`` draws of ``n`` values (``sample(rng, size)``) whose
    ``t_interval`` covers ``true_mean``."""
    rng = np.random.default_rng(seed)
    x = sample(rng, (trials, n))
    m = x.mean(axis=1)
    half = _st.t.ppf(0.975, n - 1) * x.std(axis=1, ddof=1) / math.sqrt(n)
    return float(np.mean((m - half <= true_mean) & (true_mean <= m + half)))
