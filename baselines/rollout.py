"""The one loop that drives a batched ``SwarmCore`` with a policy: one episode per world.

    from baselines.rollout import rollout, make_core
    core = make_core("convergence", num_worlds=20, radius=50.0)
    rows = rollout(core, policy, seeds=range(1000, 1020))       # one dict per seed
    rows[0]["inside_fraction_tail"], rows[0]["mean_return"], rows[0]["seed"]

World i is reset with ``seeds[i]`` exactly as ``formation_v1.parallel_env(...).reset(seed=s)``
would be, so a row equals the single env's episode with that seed. Every world runs until its
own episode ends (termination or truncation); worlds that ended keep being stepped (the batch
stays whole) but nothing of theirs is recorded after their end.

``policy`` is anything with SB3's ``predict(obs, state, episode_start, deterministic)``
taking obs of shape (E * N, D) and returning actions (E * N, 2) (the baselines' policies, an
SB3 model, ``agents.runs.resolve``'s policies).

Per-step measurements beyond the env's metrics go through *recorders*: objects with

    start(core)                  after the reset (t = 0)
    step(core, active)           after every step; active (E,) bool: worlds still in their episode
    finish(core, world) -> dict  at the world's episode end; merged into its row

(e.g. the benchmark tasks' scores in ``agents.bench.tasks``). Recorders see the core's
arrays after the step (``core.world.positions``, ``core.world.inside``, ``core.pair_distances``
...) and must not modify them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np

from swarm_env.core import SwarmCore, make_config

__all__ = ["Recorder", "rollout", "make_core"]


class Recorder(Protocol):
    """A per-step measurement over the worlds of a rollout (see the module docstring)."""

    def start(self, core: SwarmCore) -> None: ...

    def step(self, core: SwarmCore, active: np.ndarray) -> None: ...

    def finish(self, core: SwarmCore, world: int) -> dict: ...


def make_core(scenario: str = "convergence", num_worlds: int = 1, **env_kwargs) -> SwarmCore:
    """A ``SwarmCore`` of ``num_worlds`` worlds of a scenario with env options and overrides."""
    return SwarmCore(make_config(scenario, **env_kwargs), num_worlds=int(num_worlds))


def rollout(
    core: SwarmCore,
    policy,
    seeds: Iterable[int],
    *,
    deterministic: bool = True,
    recorders: Sequence[Recorder] = (),
    progress: bool | str = False,
) -> list[dict]:
    """One episode per world of ``core``, world i reset with ``seeds[i]``.

    Args:
        core: the batched env; ``core.num_worlds`` must equal the number of seeds.
        policy: an object with ``predict(obs (E * N, D), state, episode_start, deterministic)``.
        seeds: one integer seed per world.
        deterministic: passed to ``predict``.
        recorders: per-step measurements whose ``finish`` dicts are merged into the rows.
        progress: show a tqdm bar over steps (a string is used as its label).

    Returns:
        one dict per seed, in the order given: ``seed``, the env's episode metrics
        (``swarm_env.metrics``), ``mean_return`` (the episode return averaged over robots) and
        the recorders' keys.

    Raises:
        ValueError: the number of seeds differs from ``core.num_worlds``, or a seed is not an
            integer; whatever the core raises for bad actions.
    """
    seeds = [_seed(s) for s in seeds]
    E, N = core.num_worlds, core.num_robots
    if len(seeds) != E:
        raise ValueError(f"need one seed per world: got {len(seeds)} seeds for {E} worlds")
    obs = core.reset(seeds=seeds)
    for r in recorders:
        r.start(core)
    returns = np.zeros((E, N))
    active = np.ones(E, dtype=bool)
    rows: list[dict | None] = [None] * E
    episode_start = np.ones(E * N, dtype=bool)
    state = None
    bar = _progress_bar(core.max_cycles, progress)
    while active.any():
        actions, state = policy.predict(obs.reshape(E * N, -1), state, episode_start, deterministic)
        episode_start[:] = False
        obs, rewards, terminated, truncated, _ = core.step(np.asarray(actions).reshape(E, N, 2))
        returns += np.where(active[:, None], rewards, 0.0)
        for r in recorders:
            r.step(core, active)
        done = (terminated | truncated) & active
        for e in np.flatnonzero(done):
            row = {"seed": seeds[e], **core.metrics.summary(int(e)), "mean_return": float(returns[e].mean())}
            for r in recorders:
                row.update(r.finish(core, int(e)))
            rows[e] = row
        active &= ~done
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return [r for r in rows if r is not None]


def _seed(s) -> int:
    if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
        raise ValueError(f"seeds must be integers, got {s!r}")
    return int(s)


def _progress_bar(total: int, progress: bool | str):
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # tqdm is in the dev/rl extras; the loop runs without it
        return None
    label = progress if isinstance(progress, str) else "rollout"
    return tqdm(total=total, desc=label, unit="step", leave=False)
