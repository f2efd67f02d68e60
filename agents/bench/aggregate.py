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

rliable is in the ``bench`` extra (``pip install "swarm-formation-env[bench]"``).
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["iqm", "iqm_interval", "normalise", "performance_profile", "first_budget_at_least", "BOOTSTRAP_REPS"]

BOOTSTRAP_REPS = 2000
_SEED = 0


def _rliable():
    from swarm_env.extras import require

    # arch (under rliable) warns that RandomState is deprecated; we pass one on purpose, for
    # reproducible intervals
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    library = require("rliable.library", "bench", "FormationBench statistics")
    metrics = require("rliable.metrics", "bench", "FormationBench statistics")
    return library, metrics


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
    profiles, _ = library.create_performance_profile({"x": m}, taus, reps=1)
    prof = np.asarray(profiles["x"], dtype=np.float64)
    if m.shape[0] < 2:
        return taus, prof, (prof, prof)
    # the bands from the same stratified bootstrap, with a fixed random state (rliable's
    # create_performance_profile takes none, so its bands would change from run to run)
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
