"""The large-N ``swarm`` scenario: its size follows N, it converges at small N, the PettingZoo API
holds on the cell-list path, and 10,000 robots step without an (N, N) array."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from swarm_env import formation_v1, geometry, neighbours
from swarm_env.core import SwarmCore, make_config
from swarm_env.scenarios import Layout, make_scenario
from swarm_env.swarm_scenario import SWARM_SPACING, swarm_radius


def test_the_target_and_the_start_box_grow_with_sqrt_n():
    s = SWARM_SPACING
    for n in (10, 1000, 10_000):
        sc = make_scenario("swarm", num_robots=n)
        area = float(geometry.polygon_area(sc.shape_vertices()[0][1]))
        assert area == pytest.approx(n * s * s)  # N s^2: the formation fits at spacing s
        assert sc.layout.size == pytest.approx(s * math.sqrt(n))
        assert sc.layout.gap == pytest.approx(0.5 * sc.radius + 0.5 * sc.layout.size)
    assert make_scenario("swarm").num_robots == 1000
    assert make_scenario("swarm", num_robots=4000).radius == pytest.approx(2 * make_scenario("swarm").radius)
    assert swarm_radius(1000, shape="pentagon") == pytest.approx(
        make_scenario("swarm", shape="pentagon").radius
    )


def test_overridden_radius_and_layout_are_kept_as_given():
    sc = make_scenario("swarm", radius=50.0, num_robots=100)
    assert sc.radius == 50.0 and sc.layout.size == pytest.approx(60.0)  # the box still follows N
    assert make_scenario(sc, num_robots=400).radius == 50.0  # a given radius stays given
    box = Layout("box", size=30.0)
    sc = make_scenario("swarm", layout=box, num_robots=2000)
    assert sc.layout == box and sc.radius == pytest.approx(swarm_radius(2000))
    with pytest.raises(ValueError, match="unknown override"):
        make_scenario("swarm", spacing=3.0)


def test_the_controller_brings_a_small_swarm_inside_without_collisions():
    env = formation_v1.parallel_env("swarm", num_robots=40, max_cycles=1200, residual=True)
    env.reset(seed=0)
    zero = {a: np.zeros(2, np.float32) for a in env.agents}
    for _ in range(1200):  # 60 s
        _, _, term, trunc, infos = env.step(zero)
        if any(term.values()) or any(trunc.values()):
            break
    m = env.unwrapped.metrics()
    assert m["inside_fraction"] == 1.0 and m["collisions"] == 0, m
    assert m["uniformity"] < 0.3, m


def test_parallel_api_on_the_cell_list_path():
    env = formation_v1.parallel_env("swarm", num_robots=neighbours.DENSE_MAX_ROBOTS + 20, max_cycles=10)
    assert not env.unwrapped.core.dense_pairs
    parallel_api_test(env, num_cycles=12)


def test_ten_thousand_robots_step_without_an_n_by_n_array():
    n = 10_000
    tracemalloc.start()
    try:
        core = SwarmCore(make_config("swarm", num_robots=n, residual=True))
        core.reset(seeds=[0])
        before = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        obs, rewards, *_ = core.step(np.zeros((1, n, 2)))
        peak = tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()
    dense = n * n * 8  # one (N, N) float64 array: 800 MB
    assert peak < dense / 8, f"a step allocated {peak / 2**20:.0f} MiB"
    assert obs.shape == (1, n, core.observation_size) and np.isfinite(rewards).all()
    assert np.isfinite(core.controller_force).all()
    assert core.metrics.summary(0)["min_separation"] > 0
