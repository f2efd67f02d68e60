"""FormationBench v2's start-state rule: no evaluation world starts with bodies overlapping.

``start_clear(core)`` says, per world of a freshly reset core, whether every pair of robots is
at least 2 r apart (a body radius r each; v1's corridor had three of its 20 worlds start with
two robots 0.60-0.64 m apart, counted as a collision at t = 0) and no robot centre lies within
r of an obstacle. ``clear_seeds(task, start, count)`` is the rule v2's held-out seeds were
chosen by (the first ``count`` seeds from ``start`` clear in every case of the task); the seeds
are frozen in ``agents.bench.v2.tasks`` and tests/agents/test_bench_v2.py re-checks each.
"""

from __future__ import annotations

import numpy as np

from swarm_env import geometry

__all__ = ["start_clear", "clear_seeds"]


def start_clear(core) -> np.ndarray:
    """(E,) bool: the current state has no overlapping robot bodies and no robot in an obstacle."""
    w = core.world
    p = w.positions
    N = p.shape[1]
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    d[:, np.arange(N), np.arange(N)] = np.inf
    r = float(core.scenario.robot.body_radius)
    ok = d.min(axis=(1, 2)) >= 2.0 * r if N > 1 else np.ones(len(p), dtype=bool)
    for v in w.obstacle_polygons:  # a handful of obstacles, each batched over worlds and robots
        v = np.asarray(v, np.float64)
        inside = geometry.points_in_polygon(p, v)
        _, dist = geometry.nearest_on_contour(p, v)
        ok &= ~(inside | (dist < r)).any(axis=1)
    return ok


def clear_seeds(task, start: int, count: int, batch: int = 64) -> tuple[int, ...]:
    """The first ``count`` seeds from ``start`` whose start is clear in every case of ``task``."""
    from agents.bench.evaluate import eval_env_kwargs
    from baselines.rollout import make_core

    out: list[int] = []
    s = int(start)
    while len(out) < count:
        seeds: list[int | None] = list(range(s, s + batch))
        good = np.ones(batch, dtype=bool)
        for case in task.cases():
            core = make_core(
                case.scenario, num_worlds=batch, **{**eval_env_kwargs(False, None), **case.overrides}
            )
            core.reset(seeds=seeds)
            good &= start_clear(core)
        out += [int(x) for x, g in zip(seeds, good, strict=True) if g and x is not None]
        s += batch
    return tuple(out[:count])
