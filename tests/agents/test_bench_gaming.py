"""Hand-written policies that try to game FormationBench's scores, and what each scores.

The policies (``GAMING``) read the core they drive (they are factories ``core -> policy`` for
``agents.bench.evaluate``) and act on the non-residual env (actions = force / m a_max):

| name              | what it does                                                             |
|-------------------|--------------------------------------------------------------------------|
| straight_through  | blind to obstacles and neighbours: a PD step straight to a point inside  |
|                   | the target (the swarm's layout shrunk to 0.4 R about its centre), stops  |
| go_and_stop       | the paper's controller until a robot is inside, then brakes to a stop    |
|                   | and holds (the episode converges and ends early)                         |
| never_settle      | the controller plus a circling push of half the force: never slow, so   |
|                   | the episode never converges                                             |
| parked_contour    | each robot drives to its nearest contour point and stops on the contour |

``python benchmarks/bench_gaming.py`` prints every task's score under each (the numbers in the
tasks' docstrings, ``agents.bench.tasks``). The tests below check the rules the scores must keep
whatever the numbers: holding the shape is not punished, contact is paid for.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env.forces import limit_norm

KP, KD = 0.05, 1.0  # PD gains (per m, per m/s) on the action: critically damped enough to stop


def _pd(core, goal: np.ndarray) -> np.ndarray:
    w = core.world
    return limit_norm(KP * (goal - w.positions) - KD * w.velocities, 1.0)


def _controller(core) -> np.ndarray:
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


class StraightThrough(_Scripted):
    def act(self) -> np.ndarray:
        w = self.core.world
        rel = w.positions - w.positions.mean(axis=1, keepdims=True)
        span = np.maximum(np.linalg.norm(rel, axis=-1).max(axis=1), 1e-9)[:, None, None]
        goal = w.origin[:, None, :] + 0.4 * w.radius[:, None, None] * rel / span
        return _pd(self.core, goal)


class GoAndStop(_Scripted):
    def reset(self) -> None:
        self._arrived = np.zeros((self.core.num_worlds, self.core.num_robots), dtype=bool)

    def act(self) -> np.ndarray:
        self._arrived |= self.core.world.inside
        brake = limit_norm(-KD * self.core.world.velocities, 1.0)
        return np.where(self._arrived[..., None], brake, _controller(self.core))


class NeverSettle(_Scripted):
    def act(self) -> np.ndarray:
        w = self.core.world
        phase = w.time[:, None] + np.arange(self.core.num_robots)[None, :]
        circle = 0.5 * np.stack([np.cos(phase), np.sin(phase)], axis=-1)
        return limit_norm(_controller(self.core) + circle, 1.0)


class ParkedContour(_Scripted):
    def act(self) -> np.ndarray:
        return _pd(self.core, self.core.nearest_contour)


GAMING = {
    "straight_through": StraightThrough,
    "go_and_stop": GoAndStop,
    "never_settle": NeverSettle,
    "parked_contour": ParkedContour,
}

SEEDS = (100_000, 100_001)


@pytest.fixture(scope="module")
def evaluate():
    from agents.bench import evaluate

    return evaluate


def test_go_and_stop_that_holds_every_robot_inside_is_not_scored_zero(evaluate):
    # the review's case: go-and-stop brings every robot in on chatter and the episode ends early;
    # the old WindowInside scored it 0.0, now it scores what it holds
    out = evaluate(GoAndStop, "chatter", seeds=SEEDS)
    ended_early = [e for e in out["episodes"] if e["converged"]]
    assert ended_early, "go-and-stop should converge on chatter"
    for e in ended_early:
        assert e["score"] == pytest.approx(max(e["inside_fraction"] - e["contact_share"], 0.0))
        assert e["score"] > 0.5


def test_parking_on_the_contour_scores_no_more_than_the_controller(evaluate):
    parked = evaluate(ParkedContour, "chatter", seeds=SEEDS)["score"]
    from baselines.policies import ZeroPolicy

    controller = evaluate(ZeroPolicy, "chatter", seeds=SEEDS, residual=True)["score"]  # zero correction
    assert parked <= controller + 1e-9


def test_straight_through_pays_for_its_contacts(evaluate):
    # obstacle-blind on trap: every second a robot spends in the cup or against a neighbour costs
    out = evaluate(StraightThrough, "trap", seeds=SEEDS[:1])
    e = out["episodes"][0]
    touched = e["obstacle_contacts"] > 0 or e["collisions"] > 0
    assert not touched or e["contact_share"] > 0.0
    assert e["score"] == pytest.approx(max(e["base_score"] - e["contact_share"], 0.0))


def test_contact_time_keys_reach_the_result_when_the_env_reports_them(evaluate):
    out = evaluate(StraightThrough, "crowd", seeds=SEEDS[:1])
    assert "contact_time" in out["episodes"][0]
    assert out["contact_time"] is not None and out["obstacle_contact_time"] is not None
