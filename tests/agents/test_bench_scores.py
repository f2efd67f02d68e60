"""FormationBench scores on hand-built states: a robot known inside / through scores as expected."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from agents.bench.scores import PhaseEndsInside, ReachAndStay, ThroughClean, WindowInside
from baselines.rollout import make_core, rollout


class FakeCore:
    """The arrays a score reads, set by hand step by step (E worlds, N robots)."""

    def __init__(self, E: int, N: int) -> None:
        self.num_worlds, self.num_robots = E, N
        self.world = SimpleNamespace(
            time=np.zeros(E), inside=np.zeros((E, N), bool), positions=np.zeros((E, N, 2))
        )
        self.collision_counts = np.zeros((E, N), np.int64)
        self.obstacle_contact = np.zeros((E, N), bool)

    def advance(self, rec, dt: float, active=None, **arrays) -> None:
        self.world.time = self.world.time + dt
        for k, v in arrays.items():
            target = self.world if hasattr(self.world, k) else self
            setattr(target, k, np.asarray(v))
        rec.step(self, np.ones(self.num_worlds, bool) if active is None else np.asarray(active))


def test_window_inside_counts_only_the_window():
    core, rec = FakeCore(1, 4), WindowInside(1.0, 2.0)
    rec.start(core)
    core.advance(rec, 1.0, inside=[[True, True, True, True]])  # t = 1: outside the window
    core.advance(rec, 0.5, inside=[[True, False, False, False]])  # t = 1.5
    core.advance(rec, 0.5, inside=[[True, True, False, False]])  # t = 2.0
    core.advance(rec, 0.5, inside=[[True, True, True, True]])  # t = 2.5: after it
    assert rec.finish(core, 0)["score"] == pytest.approx((0.25 + 0.5) / 2)


def test_window_inside_ignores_steps_after_the_episode_end():
    core, rec = FakeCore(2, 2), WindowInside(0.0, 10.0)
    rec.start(core)
    core.advance(rec, 1.0, inside=[[True, True], [False, False]])
    core.advance(rec, 1.0, active=[True, False], inside=[[True, True], [True, True]])
    assert rec.finish(core, 0)["score"] == 1.0 and rec.finish(core, 1)["score"] == 0.0


def test_reach_and_stay_needs_every_step_of_the_hold():
    core, rec = FakeCore(1, 3), ReachAndStay(hold=2.0, end=4.0)
    rec.start(core)
    core.advance(rec, 1.0, inside=[[False, False, False]])  # t = 1: before the hold
    core.advance(rec, 2.0, inside=[[True, True, False]])  # t = 3
    core.advance(rec, 1.0, inside=[[True, False, True]])  # t = 4: robot 1 left, robot 2 came late
    assert rec.finish(core, 0)["score"] == pytest.approx(1 / 3)


def test_through_clean_needs_both_passing_and_no_collision():
    core, rec = FakeCore(1, 3), ThroughClean(y_exit=10.0)
    rec.start(core)
    pos = np.array([[[0.0, 11.0], [0.0, 12.0], [0.0, 5.0]]])
    counts = np.array([[0, 1, 1]])  # robot 1 touches robot 2 once
    core.advance(rec, 1.0, positions=pos, collision_counts=counts)
    core.advance(rec, 1.0, collision_counts=np.zeros((1, 3), np.int64))
    out = rec.finish(core, 0)
    assert out["score"] == pytest.approx(1 / 3)  # only robot 0 is through and clean
    assert out["through_fraction"] == pytest.approx(2 / 3) and out["touched_fraction"] == pytest.approx(2 / 3)


def test_phase_ends_takes_the_last_step_before_each_switch():
    core, rec = FakeCore(1, 2), PhaseEndsInside((1.0, 2.0))
    rec.start(core)
    core.advance(rec, 0.5, inside=[[True, False]])  # t = 0.5
    core.advance(rec, 0.5, inside=[[False, False]])  # t = 1.0: the next shape is in force
    core.advance(rec, 0.5, inside=[[True, True]])  # t = 1.5
    core.advance(rec, 0.5, inside=[[True, False]])  # t = 2.0: the horizon, last step counts
    out = rec.finish(core, 0)
    assert out["phase_0_inside"] == 0.5 and out["phase_1_inside"] == 0.5 and out["score"] == 0.5


def test_bad_score_parameters_raise():
    with pytest.raises(ValueError, match="start < end"):
        WindowInside(5.0, 5.0)
    with pytest.raises(ValueError, match="hold"):
        ReachAndStay(0.0, 10.0)
    with pytest.raises(ValueError, match="increasing"):
        PhaseEndsInside((2.0, 1.0))


def test_window_inside_on_a_real_core_with_robots_held_still():
    """Three of four robots placed inside a static square, no force: the score is 3/4."""
    core = make_core("convergence", num_worlds=1, num_robots=4, radius=20.0, max_cycles=40)
    rec = WindowInside(1.0, 2.0)
    start = np.array([[[0.0, 0.0], [5.0, 5.0], [-5.0, 3.0], [0.0, 60.0]]])

    class Still:  # zero action from the placed start (rollout's own reset is replaced)
        def predict(self, obs, state, episode_start, deterministic):
            return np.zeros((len(obs), 2)), state

    core.reset = lambda seeds=None, worlds=None: core.set_state(start)  # hand-built start
    rows = rollout(core, Still(), seeds=[0], recorders=[rec])
    assert rows[0]["score"] == pytest.approx(0.75)


def test_window_inside_holds_a_converged_episode_to_the_horizon():
    # go-and-stop: every robot inside at t = 2 and the episode ends (converged) before the window
    core, rec = FakeCore(1, 2), WindowInside(5.0, 10.0)
    rec.start(core)
    core.advance(rec, 1.0, inside=[[False, True]])
    core.advance(rec, 1.0, inside=[[True, True]])
    core.advance(rec, 1.0, active=[False], inside=[[False, False]])  # after its end: ignored
    out = rec.finish(core, 0)
    assert out["score"] == 1.0 and out["contact_share"] == 0.0


def test_window_inside_pays_for_contact_time_not_onsets():
    # one robot of two touches a neighbour for 5 s of a 10 s episode: share 0.25
    core, rec = FakeCore(1, 2), WindowInside(0.0, 10.0)
    rec.start(core)
    for k in range(10):
        core.advance(rec, 1.0, inside=[[True, True]], collision_counts=[[int(k < 5), 0]])
    out = rec.finish(core, 0)
    assert out["base_score"] == 1.0 and out["contact_share"] == pytest.approx(0.25)
    assert out["score"] == pytest.approx(0.75)


def test_reach_and_stay_pays_for_obstacle_contact_before_the_window():
    # driving through an obstacle early, then holding the shape: the seconds inside it cost
    core, rec = FakeCore(1, 1), ReachAndStay(hold=2.0, end=10.0)
    rec.start(core)
    for k in range(10):
        core.advance(rec, 1.0, inside=[[k >= 5]], obstacle_contact=[[k < 4]])
    out = rec.finish(core, 0)
    assert out["base_score"] == 1.0 and out["score"] == pytest.approx(1.0 - 4 / 10)


def test_contact_share_never_drives_a_score_below_zero():
    core, rec = FakeCore(1, 1), WindowInside(0.0, 2.0)
    rec.start(core)
    core.advance(rec, 1.0, inside=[[False]], obstacle_contact=[[True]])
    core.advance(rec, 1.0, inside=[[False]], obstacle_contact=[[True]])
    assert rec.finish(core, 0)["score"] == 0.0
