"""Hand-written policies for FormationBench: the scripted bar and the policies that try to game
its scores.

Each is a factory ``core -> policy`` for ``agents.bench.evaluate``: it reads the state of the
core it drives (the same privileged state the paper's controller reads) and acts on the
non-residual env (actions = force / m a_max, norm <= 1), all worlds and robots at once.

| name              | what it does                                                             |
|-------------------|--------------------------------------------------------------------------|
| go_and_stop       | the paper's controller until a robot is inside, then brakes to a stop    |
|                   | and holds (the episode converges and ends early). FormationBench's       |
|                   | scripted bar, the ``go_and_stop`` arm: a learned policy that beats the   |
|                   | controller should be held against this one-line rule as well             |
| straight_through  | blind to obstacles and neighbours: a PD step straight to a point inside  |
|                   | the target (the swarm's layout shrunk to 0.4 R about its centre), stops  |
| never_settle      | the controller plus a circling push of half the force: never slow, so    |
|                   | the episode never converges                                              |
| parked_contour    | each robot drives to its nearest contour point and stops on the contour  |

What each scores on every task is in ``agents.bench.tasks``'s docstring
(``benchmarks/bench_gaming.py``); ``tests/agents/test_bench_gaming.py`` checks the rules the
scores keep whatever the numbers.
"""

from __future__ import annotations

import numpy as np

from swarm_env.forces import limit_norm

__all__ = [
    "GoAndStop",
    "StraightThrough",
    "NeverSettle",
    "ParkedContour",
    "GAMING",
    "SCRIPTED",
    "scripted_policy",
]

KP, KD = 0.05, 1.0  # PD gains (per m, per m/s) on the action: damped enough to stop


def _pd(core, goal: np.ndarray) -> np.ndarray:
    w = core.world
    return limit_norm(KP * (goal - w.positions) - KD * w.velocities, 1.0)


def _controller(core) -> np.ndarray:
    """The paper's limited controller force (eqs. 42-44) as a non-residual action."""
    return limit_norm(core.controller_force, core.max_force) / core.max_force


class _Scripted:
    """predict(obs) -> actions from the core's state (obs only sets the batch size)."""

    def __init__(self, core) -> None:
        self.core = core

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and np.all(episode_start):
            self.reset()
        return self.act().reshape(-1, 2).astype(np.float32), state

    def reset(self) -> None:
        pass

    def act(self) -> np.ndarray:  # (E, N, 2)
        raise NotImplementedError


class GoAndStop(_Scripted):
    """The controller until a robot is first inside the shape, then a brake (-KD v) for the
    rest of the episode: robots that arrived stay where they stopped."""

    def reset(self) -> None:
        self._arrived = np.zeros((self.core.num_worlds, self.core.num_robots), dtype=bool)

    def act(self) -> np.ndarray:
        self._arrived |= self.core.world.inside
        brake = limit_norm(-KD * self.core.world.velocities, 1.0)
        return np.where(self._arrived[..., None], brake, _controller(self.core))


class StraightThrough(_Scripted):
    def act(self) -> np.ndarray:
        w = self.core.world
        rel = w.positions - w.positions.mean(axis=1, keepdims=True)
        span = np.maximum(np.linalg.norm(rel, axis=-1).max(axis=1), 1e-9)[:, None, None]
        goal = w.origin[:, None, :] + 0.4 * w.radius[:, None, None] * rel / span
        return _pd(self.core, goal)


class NeverSettle(_Scripted):
    def act(self) -> np.ndarray:
        w = self.core.world
        phase = w.time[:, None] + np.arange(self.core.num_robots)[None, :]
        circle = 0.5 * np.stack([np.cos(phase), np.sin(phase)], axis=-1)
        return limit_norm(_controller(self.core) + circle, 1.0)


class ParkedContour(_Scripted):
    def act(self) -> np.ndarray:
        return _pd(self.core, self.core.nearest_contour)


#: the gaming policies of the tasks' docstring table, by name
GAMING = {
    "straight_through": StraightThrough,
    "go_and_stop": GoAndStop,
    "never_settle": NeverSettle,
    "parked_contour": ParkedContour,
}


def _v2_task_rule(core):
    """FormationBench v2's per-task rule for the core's scenario (``agents.bench.v2.bars``:
    spread on cover's scenario, wall_follow on maze's)."""
    from agents.bench.v2.bars import RULE_BY_SCENARIO

    name = core.scenario.name
    if name not in RULE_BY_SCENARIO:
        raise ValueError(f"no v2 task rule for scenario {name!r}; rules: {sorted(RULE_BY_SCENARIO)}")
    return RULE_BY_SCENARIO[name](core)


def _v2_hold_inside(core):
    from agents.bench.v2.bars import HoldInside

    return HoldInside(core)


#: the scripted policies an arm may name (``Arm.scripted``): v1's go_and_stop and v2's bars
SCRIPTED = {"go_and_stop": GoAndStop, "hold_inside": _v2_hold_inside, "task_rule": _v2_task_rule}


def scripted_policy(name: str):
    """The scripted policy factory called ``name``; unknown names raise, naming the valid ones."""
    if name not in SCRIPTED:
        raise ValueError(f"unknown scripted policy {name!r}; scripted policies: {sorted(SCRIPTED)}")
    return SCRIPTED[name]
