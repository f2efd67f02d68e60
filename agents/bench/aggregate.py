"""FormationBench's statistics across training runs, with rliable (Agarwal et al. 2021).

    from agents.bench.aggregate import iqm_interval, normalise, performance_profile
    point, (lo, hi) = iqm_interval(scores)            # scores (runs, tasks): IQM, stratified bootstrap 95%
    norm = normalise(scores, controller)               # (score - controller) / (1 - controller), per task
    taus, profile, (plo, phi) = performance_profile(norm)

- *Interquartile mean* (IQM): the mean of the middle 50% of all run x task scores
  (``rliable.metrics.aggregate_iqm``); robust to one outlying seed, far less noisy than the
  median at a handful of runs.
- *Stratified bootstrap*: runs are resampled with replacement within each task
  (``rliable.library.get_interval_estimates``), percentile 95% intervals, a fixed random
  state so a report is reproducible.
- *Controller-normalised score*: (score - controller) / (1 - controller) per task: 0 is the
  paper's controller, 1 a perfect score, negative worse than the controller. Aggregates over
  tasks use it, so that no task weighs more because its raw scale is larger.
- *Performance profile*: the fraction of run x task scores above each threshold tau, with
  bootstrap bands (``rliable.library.create_performance_profile``).
- *All runs*: an aggregate takes every run of every task (``iqm_interval_ragged``): the IQM of
  the pooled run x task scores, its interval from the same stratified bootstrap with each task's
  runs resampled within the task at its own count (rliable's ``StratifiedBootstrap`` when every
  task has as many runs; our own resampling, the same scheme, when they differ). Nothing is cut
  to the least-run task.
- *Fewer than 3 seeds*: no interval and no verdict (``MIN_SEEDS``): the result says n.
- *Against the controller*: (+)/(-) and "the first budget that beats the controller" come from
  the lower (upper) bound of a 95% interval of the *difference* arm - controller
  (``difference_interval``), a two-level bootstrap: training seeds resampled, then each
  resampled seed's evaluation episodes, against the controller's episodes resampled; the
  episode noise and the seed noise are both in it. Never from point estimates.

rliable is in the ``bench`` extra (``pip install "swarm-formation-env[bench]"``).
"""

from __future__ import annotations

import contextlib
import warnings
from typing import TypeGuard

import numpy as np

__all__ = [
    "iqm",
    "iqm_interval",
    "iqm_interval_ragged",
    "normalise",
    "has_interval",
    "best_arm",
    "performance_profile",
    "first_budget_at_least",
    "difference_interval",
    "verdict",
    "first_budget_beating",
    "BOOTSTRAP_REPS",
    "MIN_SEEDS",
    "COMPLETE_SEEDS",
]

BOOTSTRAP_REPS = 2000
#: fewer training seeds than this: no interval and no (+)/(-)
MIN_SEEDS = 3
#: a committed run is complete when every learning cell has this many training seeds (issue 18)
COMPLETE_SEEDS = 5
_SEED = 0


def _rliable():
    from swarm_env.extras import require

    # arch (under rliable) warns that RandomState is deprecated; we pass one on purpose, for
    # reproducible intervals
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    library = require("rliable.library", "bench", "FormationBench statistics")
    metrics = require("rliable.metrics", "bench", "FormationBench statistics")
    return library, metrics


@contextlib.contextmanager
def _seeded():
    """rliable's ``StratifiedBootstrap.update_indices`` draws from numpy's *global* generator
    (``np.random.choice``), whatever ``random_state`` says: seed it for the call and restore the
    caller's state after, so an interval is the same on every run of the report."""
    saved = np.random.get_state()  # noqa: NPY002 (rliable uses the global generator)
    np.random.seed(_SEED)  # noqa: NPY002 (rliable uses the global generator)
    try:
        yield
    finally:
        np.random.set_state(saved)  # noqa: NPY002 (rliable uses the global generator)


def _matrix(scores) -> np.ndarray:
    m = np.asarray(scores, dtype=np.float64)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2 or m.size == 0:
        raise ValueError(f"scores must be a non-empty (runs, tasks) matrix, got shape {m.shape}")
    if not np.isfinite(m).all():
        raise ValueError("scores must be finite (a missing run is left out, not NaN)")
    return m


def iqm(scores) -> float:
    """Interquartile mean of a (runs, tasks) matrix (or a vector of runs)."""
    _, metrics = _rliable()
    return float(metrics.aggregate_iqm(_matrix(scores)))


def iqm_interval(scores, reps: int = BOOTSTRAP_REPS) -> tuple[float, tuple[float, float]]:
    """IQM and its stratified-bootstrap 95% interval (percentile method).

    Args:
        scores: (runs, tasks) matrix, or (runs,) for one task.
        reps: bootstrap replications.

    Returns:
        (point, (low, high)). With one run per task the interval is the point itself.
    """
    library, metrics = _rliable()
    m = _matrix(scores)
    point = float(metrics.aggregate_iqm(m))
    if m.shape[0] < 2:
        return point, (point, point)
    with _seeded():
        _, intervals = library.get_interval_estimates(
            {"x": m},
            lambda x: np.array([metrics.aggregate_iqm(x)]),
            reps=int(reps),
            random_state=np.random.RandomState(_SEED),
        )
    lo, hi = intervals["x"][:, 0]
    return point, (float(lo), float(hi))


def normalise(scores, controller) -> np.ndarray:
    """(score - controller) / (1 - controller) per task (the last axis).

    Raises:
        ValueError: a controller score of 1 (nothing left to improve: the task should not be
            in the suite) or a shape mismatch.
    """
    s = np.asarray(scores, dtype=np.float64)
    c = np.asarray(controller, dtype=np.float64)
    if c.shape != s.shape[-1:]:
        raise ValueError(f"controller scores {c.shape} do not match the tasks axis of scores {s.shape}")
    if np.any(c >= 1.0):
        raise ValueError(f"a controller score of 1 leaves no room to normalise: {c.tolist()}")
    return (s - c) / (1.0 - c)


def performance_profile(scores, taus=None, reps: int = BOOTSTRAP_REPS):
    """Fraction of run x task scores > tau, for each tau, with bootstrap 95% bands.

    Returns:
        taus (T,), profile (T,), (low (T,), high (T,)).
    """
    library, _ = _rliable()
    m = _matrix(scores)
    if taus is None:
        taus = np.linspace(min(-1.0, m.min()), 1.0, 41)
    taus = np.asarray(taus, dtype=np.float64)
    with _seeded():
        profiles, _ = library.create_performance_profile({"x": m}, taus, reps=1)
    prof = np.asarray(profiles["x"], dtype=np.float64)
    if m.shape[0] < 2:
        return taus, prof, (prof, prof)
    # the bands from the same stratified bootstrap, with a fixed random state (rliable's
    # create_performance_profile takes none, so its bands would change from run to run)
    with _seeded():
        _, cis = library.get_interval_estimates(
            {"x": m},
            lambda x: np.array([np.mean(x > tau) for tau in taus]),
            reps=int(reps),
            random_state=np.random.RandomState(_SEED),
        )
    lo, hi = np.asarray(cis["x"], dtype=np.float64)
    return taus, prof, (lo, hi)


def first_budget_at_least(budgets, means, threshold: float, strict: bool = False) -> int | None:
    """The first budget whose mean score is >= threshold (> with ``strict``), or None."""
    for b, m in zip(budgets, means, strict=True):
        if (m > threshold) if strict else (m >= threshold):
            return int(b)
    return None


def iqm_interval_ragged(columns, reps: int = BOOTSTRAP_REPS) -> tuple[float, tuple[float, float] | None]:
    """IQM over every run of every task and its stratified-bootstrap 95% interval.

    Args:
        columns: one 1-D array of runs per task (counts may differ between tasks).

    Returns:
        (point, (low, high)), or (point, None) when a task has fewer than ``MIN_SEEDS`` runs.
    """
    from scipy.stats import trim_mean

    cols = [np.asarray(c, dtype=np.float64).ravel() for c in columns]
    if not cols or any(c.size == 0 for c in cols):
        raise ValueError("need at least one task with at least one run")
    if not all(np.isfinite(c).all() for c in cols):
        raise ValueError("scores must be finite (a missing run is left out, not NaN)")
    pooled = np.concatenate(cols)
    point = float(trim_mean(pooled, 0.25))
    if min(c.size for c in cols) < MIN_SEEDS:
        return point, None
    if len({c.size for c in cols}) == 1:  # a full runs x tasks matrix: rliable's own
        _, interval = iqm_interval(np.stack(cols, axis=1), reps)
        return point, interval
    rng = np.random.default_rng(_SEED)
    draws = np.concatenate([c[rng.integers(0, c.size, (int(reps), c.size))] for c in cols], axis=1)
    stats = trim_mean(draws, 0.25, axis=1)
    lo, hi = np.percentile(stats, [2.5, 97.5])
    return point, (float(lo), float(hi))


def _episodes_matrix(per_seed_episodes) -> np.ndarray:
    m = np.asarray(per_seed_episodes, dtype=np.float64)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2 or m.size == 0:
        raise ValueError(
            f"per-seed episode scores must be a non-empty (seeds, episodes) matrix, got shape {m.shape}"
        )
    if not np.isfinite(m).all():
        raise ValueError("episode scores must be finite")
    return m


def difference_interval(arm_episodes, controller_episodes, reps: int = BOOTSTRAP_REPS) -> dict:
    """Arm minus controller: the point difference of the means and a two-level bootstrap 95% interval.

    Args:
        arm_episodes: (seeds, episodes) per-episode scores, one row per training seed (every
            seed evaluated on the same number of episodes).
        controller_episodes: (episodes,) the controller's per-episode scores.

    Returns:
        {"diff", "low", "high", "n"}; low and high are None below ``MIN_SEEDS`` seeds.
    """
    arm = _episodes_matrix(arm_episodes)
    ctl = np.asarray(controller_episodes, dtype=np.float64).ravel()
    if ctl.size == 0 or not np.isfinite(ctl).all():
        raise ValueError("controller episode scores must be a non-empty finite vector")
    n, k = arm.shape
    out = {"diff": float(arm.mean() - ctl.mean()), "low": None, "high": None, "n": int(n)}
    if n < MIN_SEEDS:
        return out
    rng = np.random.default_rng(_SEED)
    reps = int(reps)
    seeds = rng.integers(0, n, (reps, n))  # level 1: training seeds
    eps = rng.integers(0, k, (reps, n, k))  # level 2: each resampled seed's episodes
    arm_means = arm[seeds[..., None], eps].mean(axis=(1, 2))
    ctl_means = ctl[rng.integers(0, ctl.size, (reps, ctl.size))].mean(axis=1)
    lo, hi = np.percentile(arm_means - ctl_means, [2.5, 97.5])
    out.update(low=float(lo), high=float(hi))
    return out


def has_interval(diff: dict | None) -> TypeGuard[dict]:
    """The difference has a bootstrap interval (its cell has ``MIN_SEEDS`` seeds): a verdict can be read."""
    return diff is not None and diff.get("low") is not None


def best_arm(arms_rows: dict) -> tuple[str, str] | None:
    """The learned arm with the highest IQM at its last evaluated budget, and that budget (the
    report's "best at the last budget"); None when no arm has a cell. ``arms_rows``: arm ->
    budget (str) -> cell, as results.json's ``tasks[t]["arms"]``."""
    finals = {a: max(cells, key=int) for a, cells in arms_rows.items() if cells}
    if not finals:
        return None
    best = max(finals, key=lambda a: arms_rows[a][finals[a]]["iqm"])
    return best, finals[best]


def verdict(diff: dict | None) -> str:
    """ "+" when the difference's interval lies above 0, "-" below, "" otherwise or without one."""
    if not has_interval(diff):
        return ""
    if diff["low"] > 0.0:
        return "+"
    if diff["high"] < 0.0:
        return "-"
    return ""


def first_budget_beating(budgets, diffs) -> int | None:
    """The first budget whose difference against the controller has a lower bound above 0."""
    for b, d in zip(budgets, diffs, strict=True):
        if verdict(d) == "+":
            return int(b)
    return None
