"""Episode metrics: hand-checked onsets, separations, times and uniformity."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.core import SwarmCore, make_config
from swarm_env.metrics import METRIC_NAMES, MetricsTracker
from swarm_env.neighbours import PairView
from swarm_env.scenarios import SCENARIOS
from swarm_env.step import StepView


def _pairs(*distances):
    """(1, 2, 2) positions of two robots ``d`` apart on the x axis, one per distance."""
    return [np.array([[[0.0, 0.0], [d, 0.0]]]) for d in distances]


def _view(positions, inside, contact=None, t=0.0) -> StepView:
    """A step view of one world with the given positions, inside and contact flags (the
    fields the metrics read; the others zero); collision distance 1 m."""
    p = np.asarray(positions, dtype=np.float64)
    E, N, _ = p.shape
    zeros = np.zeros((E, N, 2))
    return StepView(
        positions=p,
        velocities=zeros,
        inside=np.asarray(inside, dtype=bool).reshape(E, N),
        nearest_contour=zeros,
        signed_distance=np.zeros((E, N)),
        obstacle_contact=np.zeros((E, N), bool)
        if contact is None
        else np.asarray(contact, bool).reshape(E, N),
        controller_force=zeros,
        controller_action=zeros,
        pairs=PairView(p, collision_distance=1.0, sensing_radius=10.0, num_neighbours=0),
        time=np.full(E, t),
        steps=np.zeros(E, np.int64),
        origin=np.zeros((E, 2)),
        target_velocity=np.zeros((E, 2)),
        theta=np.zeros(E),
        contour_vertices=np.zeros((E, 3, 2)),
        obstacle_points=np.zeros((0, 2)),
        distance_scale=np.ones(E),
        scenario=SCENARIOS["convergence"],
    )


def _start(tracker, positions, inside, contact=None):
    tracker.observe_start(np.array([0]), _view(positions, inside, contact))


def _update(tracker, t, pairs, inside=(True, True), contact=(False, False), disp=0.0, force=0.0):
    view = _view(pairs, [inside], [contact], t)
    tracker.update(view, np.full((1, 2, 2), disp), np.full((1, 2, 2), force), 2.0, np.array([False]))


def test_collision_onsets_are_counted_once_per_contact():
    tr = MetricsTracker(1, 2, horizon=10.0)
    start = _pairs(0.5)[0]  # already in contact at t = 0: not an onset
    _start(tr, start, [[True, True]])
    distances = [0.5, 0.8, 2.0, 0.9, 0.7, 3.0, 0.2]  # onsets at steps 4 and 7
    for i, p in enumerate(_pairs(*distances)):
        _update(tr, 0.1 * (i + 1), p)
    m = tr.summary(0)
    assert m["collisions"] == 2
    assert m["min_separation"] == 0.2


def test_min_separation_includes_the_start_and_three_robots():
    tr = MetricsTracker(1, 3, horizon=10.0)
    pos = np.array([[[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]]])
    _start(tr, pos, np.ones((1, 3), bool))
    assert tr.summary(0)["min_separation"] == 5.0


def test_obstacle_contact_onsets():
    tr = MetricsTracker(1, 2, horizon=10.0)
    _start(tr, _pairs(5.0)[0], np.ones((1, 2), bool), [[True, False]])
    contacts = [(True, False), (False, True), (False, True), (True, True), (False, False), (True, False)]
    for i, c in enumerate(contacts):
        _update(tr, 0.1 * (i + 1), _pairs(5.0)[0], contact=c)
    # onsets: robot 1 at step 2, robot 0 at step 4, robot 0 at step 6
    assert tr.summary(0)["obstacle_contacts"] == 3


def test_all_inside_time_inside_fraction_path_and_effort():
    tr = MetricsTracker(1, 2, horizon=0.4, tail_seconds=0.2)
    _start(tr, _pairs(5.0)[0], [[False, False]])
    inside = [(False, True), (True, True), (True, False), (True, True)]
    for i, ins in enumerate(inside):
        _update(tr, 0.1 * (i + 1), _pairs(5.0)[0], inside=ins, disp=3.0, force=1.0)
    m = tr.summary(0)
    assert m["all_inside_time"] == pytest.approx(0.2)
    assert m["inside_fraction"] == 1.0
    # the tail is t > 0.4 - 0.2: steps at t = 0.3 and 0.4, inside fractions 0.5 and 1
    assert m["inside_fraction_tail"] == pytest.approx(0.75)
    # each step moves each robot by (3, 3): 3 sqrt(2) m; force (1, 1) of norm sqrt 2 over max 2
    assert m["mean_path_length"] == pytest.approx(4 * 3 * np.sqrt(2))
    assert m["control_effort"] == pytest.approx(np.sqrt(2) / 2)
    assert m["time"] == pytest.approx(0.4)
    assert m["converged"] is False and set(m) == set(METRIC_NAMES)


def test_never_all_inside_gives_none():
    tr = MetricsTracker(1, 2, horizon=1.0)
    _start(tr, _pairs(5.0)[0], [[False, False]])
    _update(tr, 0.1, _pairs(5.0)[0], inside=(True, False))
    m = tr.summary(0)
    assert m["all_inside_time"] is None and m["uniformity"] is None


def _uniformity_of(positions):
    core = SwarmCore(make_config("convergence", num_robots=len(positions)))
    core.set_state(np.asarray(positions, dtype=np.float64)[None])
    return core.metrics.summary(0)["uniformity"]


def test_uniformity_on_known_layouts():
    # a 3 x 3 grid of spacing 10 m inside the square: every nearest neighbour at 10 m
    grid = [[10.0 * i, 10.0 * j] for i in range(3) for j in range(3)]
    assert _uniformity_of(grid) == pytest.approx(0.0, abs=1e-15)
    # a line at x = 0, 10, 30: nearest distances 10, 10, 20 -> std / mean = (10 sqrt 2 / 3) / (40 / 3)
    line = [[0.0, 0.0], [10.0, 0.0], [30.0, 0.0]]
    assert _uniformity_of(line) == pytest.approx(np.sqrt(2) / 4)
    # a robot outside the shape does not count, not even as somebody's neighbour
    assert _uniformity_of(line + [[0.0, -300.0]]) == pytest.approx(np.sqrt(2) / 4)
    edge = [[50.0, 0.0], [60.0, 0.0], [70.0, 0.0]]  # the square's right edge is x = 70.71
    assert _uniformity_of(edge + [[72.0, 0.0]]) == pytest.approx(0.0, abs=1e-15)
    # fewer than two inside: undefined
    assert _uniformity_of([[0.0, 0.0], [0.0, -300.0]]) is None


def test_metrics_through_the_env_and_reset():
    env = formation_v1.parallel_env("convergence", num_robots=2, max_cycles=10)
    # two robots approach head-on at 4 m/s from 3 m apart: they pass through 1 m once
    env.reset(
        seed=0, options={"positions": [[-1.5, 0.0], [1.5, 0.0]], "velocities": [[4.0, 0.0], [-4.0, 0.0]]}
    )
    for _ in range(10):
        *_, infos = env.step({a: np.zeros(2) for a in env.agents})
    m = infos["robot_0"]["metrics"]
    assert m["collisions"] == 1
    assert m["min_separation"] < 1.0
    assert m["all_inside_time"] == pytest.approx(0.05)
    assert m["obstacle_contacts"] == 0 and m["control_effort"] == 0.0
    env.reset(seed=0)
    fresh = env.unwrapped.metrics()
    assert fresh["collisions"] == 0 and fresh["time"] == 0.0 and fresh["mean_path_length"] == 0.0


def test_vector_worlds_keep_separate_metrics():
    core = SwarmCore(make_config("convergence", num_robots=2), num_worlds=2)
    core.set_state(np.array([[[0.0, 0.0], [0.5, 0.0]], [[0.0, 0.0], [20.0, 0.0]]]))
    core.step(np.zeros((2, 2, 2)))
    a, b = core.metrics.summary(0), core.metrics.summary(1)
    assert a["min_separation"] == 0.5 and b["min_separation"] == 20.0
    # reset one world only
    core.set_state(np.array([[[0.0, 0.0], [7.0, 0.0]]]), worlds=np.array([0]))
    assert core.metrics.summary(0)["min_separation"] == 7.0
    assert core.metrics.summary(1)["time"] == pytest.approx(0.05)


def test_tail_is_the_last_seconds_of_an_episode_that_ends_early():
    # the horizon is far away (as when convergence terminates the episode): the tail must still
    # be the episode's own last 0.2 s, not the whole episode
    tr = MetricsTracker(1, 2, horizon=100.0, tail_seconds=0.2, dt=0.1)
    _start(tr, _pairs(5.0)[0], [[False, False]])
    for i, ins in enumerate([(False, False)] * 6 + [(True, False), (True, True)]):
        _update(tr, 0.1 * (i + 1), _pairs(5.0)[0], inside=ins)
    assert tr.summary(0)["inside_fraction_tail"] == pytest.approx(0.75)
