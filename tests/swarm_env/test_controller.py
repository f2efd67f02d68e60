"""The potential-field controller u = F_a + F_r + F_m + F_o against the public force functions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_env import forces, geometry
from swarm_env.controller import Variants, potential_field_components, potential_field_force
from swarm_env.scenarios import make_scenario
from swarm_env.world import World

ALL_VARIANTS = list(
    itertools.product(forces.ATTRACTION_VARIANTS, forces.REPULSION_VARIANTS, forces.OBSTACLE_VARIANTS)
)


def started(name, num_worlds=2, steps=0, **overrides):
    sc = make_scenario(name, **overrides)
    w = World(sc.world_config(), num_worlds)
    verts = geometry.pose_to_world(sc.shape_vertices()[0][1], w.origin, w.theta)
    rng = np.random.default_rng(0)
    w.reset(np.stack([sc.initial_positions(rng, verts[e]) for e in range(num_worlds)]))
    for _ in range(steps):
        w.step(potential_field_force(w, sc.params, sc.variants))
    return sc, w


@pytest.mark.parametrize("name", ["convergence", "obstacles", "channel"])
@pytest.mark.parametrize("attraction, repulsion, obstacle", ALL_VARIANTS)
def test_controller_is_the_sum_of_the_four_public_forces(name, attraction, repulsion, obstacle):
    sc, w = started(name, steps=3, num_robots=8, num_contour_points=128)
    rng = np.random.default_rng(1)
    if name == "convergence":  # robots both inside and outside the shape
        w.reset(rng.uniform(-150, 150, (2, 8, 2)))
        assert w.inside.any() and (~w.inside).any()
    else:  # robots within sensing range of the obstacles or walls
        near = w.obstacle_points[rng.integers(len(w.obstacle_points), size=(2, 8))]
        w.reset(near + rng.normal(0, 4.0, (2, 8, 2)))
    v = Variants(attraction, repulsion, obstacle)
    p = sc.params
    pos = w.positions
    F_a = forces.shape_attraction(pos, w.contour_points, w.contour_weights, w.inside, p, attraction)
    F_r = forces.shape_repulsion(pos, w.contour_points, w.contour_weights, w.inside, p, repulsion)
    F_m = forces.member_repulsion(pos, p, diameter=w.config.robot.diameter)
    if len(w.obstacle_weights):
        F_o = forces.obstacle_repulsion(pos, w.obstacle_points, w.obstacle_weights, p, obstacle)
    else:
        F_o = np.zeros_like(pos)
    u = potential_field_force(w, p, v)
    scale = np.abs(F_a).max() + np.abs(F_r).max() + np.abs(F_m).max() + np.abs(F_o).max()
    np.testing.assert_allclose(u, F_a + F_r + F_m + F_o, rtol=1e-12, atol=1e-12 * scale)
    parts = potential_field_components(w, p, v)
    assert set(parts) == {"attraction", "repulsion", "member", "obstacle"}
    for got, want in zip(
        (parts["attraction"], parts["repulsion"], parts["member"], parts["obstacle"]),
        (F_a, F_r, F_m, F_o),
        strict=True,
    ):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)
    if name != "convergence":
        assert np.mean(np.linalg.norm(F_o, axis=-1) > 0) > 0.8


def test_controller_uses_the_operational_diameter_of_eq38():
    sc, w = started("transition", num_worlds=1, diameter=3.0)
    p = sc.params
    F_m = forces.member_repulsion(w.positions, p, diameter=3.0)
    parts = potential_field_components(w, p, sc.variants)
    np.testing.assert_allclose(parts["member"], F_m, rtol=1e-12)
    assert not np.allclose(F_m, forces.member_repulsion(w.positions, p))


def test_variants_validate_names():
    assert Variants() == Variants("modified", "paper", "escape")
    for kwargs, match in (
        (dict(attraction="strong"), "attraction"),
        (dict(repulsion="basic"), "repulsion"),
        (dict(obstacle="slide"), "obstacle"),
    ):
        with pytest.raises(ValueError, match=match) as info:
            Variants(**kwargs)
        assert "choose one of" in str(info.value)
