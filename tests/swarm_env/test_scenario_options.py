"""Scenario options that must take effect or raise: custom polygons, origin, episode length."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.scenarios import make_scenario
from swarm_env.shapes import circumradius

TRIANGLE = [[0.0, 0.0], [20.0, 0.0], [10.0, 20.0]]


def test_custom_vertices_are_metres_in_the_target_frame_placed_by_origin():
    env = formation_v1.parallel_env(
        "convergence", shape=TRIANGLE, origin=(5.0, 50.0), num_robots=3, max_cycles=2
    )
    env.reset(seed=0)
    contour = env.unwrapped.target_vertices()
    assert np.allclose(np.sort(contour, axis=0), np.sort(np.array(TRIANGLE) + [5.0, 50.0], axis=0))
    # the scenario's radius (the observation's distance scale) is the polygon's, not convergence's 100 m
    assert env.unwrapped.scenario.radius == pytest.approx(circumradius(np.array(TRIANGLE)))


def test_radius_with_custom_vertices_raises():
    with pytest.raises(ValueError, match="radius=3 does not apply to shape= vertices"):
        make_scenario("convergence", shape=TRIANGLE, radius=3)
    assert make_scenario("convergence", shape="triangle", radius=3).radius == 3  # named shapes scale


def test_origin_must_be_a_point():
    with pytest.raises(ValueError, match="origin must be a finite"):
        make_scenario("convergence", origin=(1.0,))
    with pytest.raises(ValueError, match="origin must be a finite"):
        make_scenario("convergence", origin=(np.nan, 0.0))


def test_horizon_and_max_cycles_together_raise():
    with pytest.raises(ValueError, match="horizon.*or max_cycles.*not both"):
        make_scenario("convergence", horizon=10, max_cycles=5)
    assert make_scenario("convergence", horizon=10).max_cycles == 200
    assert make_scenario("convergence", max_cycles=5).horizon == pytest.approx(0.25)


def test_reward_weights_given_as_text_say_what_is_expected():
    with pytest.raises(TypeError, match=r"reward_weights must be a dict of weights.*got 'collision'"):
        formation_v1.parallel_env("transition", reward_weights="collision")
