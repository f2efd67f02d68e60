"""Formation quality (issue 34): coverage, shape_error, uniformity, connectivity and
convergence_time on layouts whose values are known by hand."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.core import SwarmCore, make_config
from swarm_env.formation_quality import algebraic_connectivity
from swarm_env.metrics import CONVERGENCE_THRESHOLD, METRIC_NAMES, QUALITY_METRICS, formation_quality

L = 10.0
SQUARE = np.array([[0.0, 0.0], [L, 0.0], [L, L], [0.0, L]])
#: mean distance from the centre of the unit square to its points: (sqrt 2 + ln(1 + sqrt 2)) / 6
MEAN_DISTANCE_TO_CENTRE = (np.sqrt(2.0) + np.log(1.0 + np.sqrt(2.0))) / 6.0


def _hexagonal(spacing: float) -> np.ndarray:
    """A hexagonal packing of the square, rows ``spacing * sqrt(3) / 2`` apart, every robot's
    nearest neighbours exactly ``spacing`` away."""
    rows = []
    for j, y in enumerate(np.arange(0.25, L, spacing * np.sqrt(3) / 2)):
        xs = np.arange(0.25 + (spacing / 2) * (j % 2), L, spacing)
        rows += [[x, y] for x in xs]
    return np.array(rows)


def test_a_hexagonal_packing_fills_the_shape_evenly_and_connected():
    p = _hexagonal(1.0)
    q = formation_quality(p, SQUARE, sensing_radius=1.5)
    assert q["coverage"][0] == 1.0  # every point is within 1/sqrt(3) of a lattice site (< 1.5)
    assert q["uniformity"][0] == pytest.approx(0.0, abs=1e-12)
    assert q["connectivity"][0] > 0.1
    # dense robots everywhere: the filled shape and the robots are close (well under a spacing)
    assert q["shape_error"][0] < 0.3


def test_all_robots_at_one_point():
    p = np.full((6, 2), L / 2)
    R = 2.0
    q = formation_quality(p, SQUARE, sensing_radius=R, grid=256)
    assert q["coverage"][0] == pytest.approx(np.pi * R**2 / L**2, rel=0.02)
    # robots -> shape is 0 up to the lattice (<= h / sqrt 2); shape -> robots is the mean
    # distance to the centre
    assert q["shape_error"][0] == pytest.approx(0.5 * MEAN_DISTANCE_TO_CENTRE * L, abs=0.02)
    assert np.isnan(q["uniformity"][0])  # every nearest neighbour at distance 0: undefined
    assert q["connectivity"][0] == pytest.approx(6.0)  # the complete graph K_N: lambda_2 = N


def test_robots_on_the_contour_only_cover_a_band():
    t = np.linspace(0.0, 4.0, 400, endpoint=False)
    side, u = np.floor(t).astype(int), (t % 1.0) * L
    p = np.select(
        [side[:, None] == k for k in range(4)],
        [np.c_[u, 0 * u], np.c_[L + 0 * u, u], np.c_[L - u, L + 0 * u], np.c_[0 * u, L - u]],
    )
    R = 2.0
    q = formation_quality(p, SQUARE, sensing_radius=R, grid=200)
    assert q["coverage"][0] == pytest.approx(1.0 - (L - 2 * R) ** 2 / L**2, abs=0.01)
    full = formation_quality(_hexagonal(1.0), SQUARE, sensing_radius=R, grid=200)
    # the ring misses the middle: its shape error is larger than the filled packing's
    assert q["shape_error"][0] > 3 * full["shape_error"][0]


def test_connectivity_of_a_path_and_of_two_clusters():
    n = 7
    line = np.c_[np.arange(n, dtype=float), np.zeros(n)]
    assert algebraic_connectivity(line[None], 1.5)[0] == pytest.approx(2 * (1 - np.cos(np.pi / n)))
    apart = np.r_[line[:3], line[:3] + [100.0, 0.0]]
    assert algebraic_connectivity(apart[None], 1.5)[0] == pytest.approx(0.0, abs=1e-12)
    # the mask leaves robots out: the first three alone are a path of 3
    mask = np.array([[True] * 3 + [False] * 3])
    assert algebraic_connectivity(apart[None], 1.5, mask)[0] == pytest.approx(1.0)


def test_batched_worlds_are_independent():
    worlds = np.stack([_hexagonal(1.0)[:30], np.full((30, 2), 5.0)])
    q = formation_quality(worlds, SQUARE, sensing_radius=1.5)
    for e in range(2):
        one = formation_quality(worlds[e], SQUARE, sensing_radius=1.5)
        for name, value in q.items():
            np.testing.assert_allclose(value[e], one[name][0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"positions": np.zeros((3, 3))}, "positions must be"),
        ({"positions": np.full((2, 2), np.nan)}, "finite"),
        ({"shape_vertices": [[0, 0], [1, 1]]}, "shape_vertices must be"),
        ({"shape_vertices": [[0, 0], [1, 1], [2, 2]]}, "positive area"),
        ({"sensing_radius": 0.0}, "sensing_radius must be finite and > 0"),
        ({"sensing_radius": "5"}, "sensing_radius must be a number"),
        ({"coverage_radius": -1.0}, "coverage_radius"),
        ({"grid": 1}, "grid must be"),
    ],
)
def test_bad_input_is_refused_naming_it(kwargs, match):
    args = {"positions": np.ones((2, 2)), "shape_vertices": SQUARE, "sensing_radius": 1.0} | kwargs
    with pytest.raises((ValueError, TypeError), match=match):
        formation_quality(**args)


def test_the_episode_metrics_carry_the_quality_metrics():
    env = formation_v1.parallel_env(scenario="convergence", num_robots=6, max_cycles=30)
    env.reset(seed=0)
    for _ in range(30):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    m = env.unwrapped.metrics()
    assert set(QUALITY_METRICS) <= set(m) and set(m) == set(METRIC_NAMES)
    assert 0.0 <= m["coverage"] <= 1.0 and m["shape_error"] > 0.0
    # sampled at t = 0 and once a simulated second: 30 steps of 0.05 s are 1.5 s, 2 samples
    assert m["connectivity"] in (0.0, 0.5, 1.0) and m["min_lambda2"] >= 0.0
    assert m["convergence_time"] is None  # robots that do not move never get in
    core = env.unwrapped.core
    q = formation_quality(core.world.positions, core.view.contour_vertices, core.config.sensing_radius)
    assert m["coverage"] == pytest.approx(q["coverage"][0])
    assert m["shape_error"] == pytest.approx(q["shape_error"][0])


def test_convergence_time_is_the_start_of_the_last_stay_inside():
    core = SwarmCore(make_config("convergence", num_robots=4))
    inside = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])  # in the 50 m square
    core.set_state(inside[None])
    m = core.metrics.summary(0)
    assert m["convergence_time"] == 0.0  # inside from the start
    core.set_state((inside + [[1000.0, 0.0]])[None])
    assert core.metrics.summary(0)["convergence_time"] is None
    assert CONVERGENCE_THRESHOLD == 0.95
