"""contour_forces="grid": the tabulated F_a / F_r against the exact K-point sums (eqs. 8, 9, 45)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_env import contour_field, forces, formation_v1, geometry
from swarm_env.controller import Variants, potential_field_components, potential_field_force
from swarm_env.forces import limit_norm
from swarm_env.scenarios import make_scenario
from swarm_env.shapes import SHAPES
from swarm_env.vector import SwarmVectorEnv
from swarm_env.world import TargetMotion, World

RESOLUTION = 128  # coarser than the default, to keep the tests fast; the bound must still hold
VARIANT_PAIRS = list(itertools.product(forces.ATTRACTION_VARIANTS, forces.REPULSION_VARIANTS))


def within_bound(approx: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """The documented bound: FORCE_RTOL relative, forces below FORCE_FLOOR in absolute terms."""
    err = np.linalg.norm(approx - exact, axis=-1)
    scale = np.maximum(np.linalg.norm(exact, axis=-1), contour_field.FORCE_FLOOR)
    return err <= contour_field.FORCE_RTOL * scale


def probe_points(vertices: np.ndarray, radius: float, rng: np.random.Generator) -> np.ndarray:
    """Far, near and on-the-contour points, and points round every vertex (corners)."""
    far = rng.uniform(-4 * radius, 4 * radius, size=(1500, 2))
    near = rng.uniform(-1.3 * radius, 1.3 * radius, size=(3000, 2))
    edges = rng.integers(len(vertices), size=1500)
    t = rng.uniform(size=(1500, 1))
    on = vertices[edges] + t * (np.roll(vertices, -1, axis=0)[edges] - vertices[edges])
    on = on + rng.normal(scale=6.0, size=on.shape)  # both sides of the contour, within a few bands
    corners = vertices[rng.integers(len(vertices), size=1000)] + rng.normal(scale=8.0, size=(1000, 2))
    return np.concatenate([far, near, on, corners])


def combined(q, points, weights, vertices, params, attraction, repulsion, resolution=RESOLUTION):
    """What the grid mode gives at contour-frame points q: the table, else the exact sum."""
    inside = geometry.points_in_polygon(q[None], vertices)[0]
    exact = forces.shape_attraction(q[None], points, weights, inside[None], params, attraction)[0]
    exact += forces.shape_repulsion(q[None], points, weights, inside[None], params, repulsion)[0]
    ta = contour_field.tabulated(points, weights, vertices, params, "attraction", attraction, resolution)
    tr = contour_field.tabulated(points, weights, vertices, params, "repulsion", repulsion, resolution)
    f, ok = contour_field.ContourTables.of(ta, tr).lookup(q, inside)
    approx = np.where(ok[:, None], f, exact)
    return approx, exact, ok


@pytest.mark.parametrize("attraction, repulsion", VARIANT_PAIRS)
@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_tabulated_forces_meet_the_error_bound_everywhere(shape, attraction, repulsion):
    sc = make_scenario("convergence", shape=shape, radius=30.0)
    w = World(sc.world_config())
    m = int(w.shape_vertex_counts[0])
    points, weights, vertices = w.shape_points[0], w.shape_weights[0], w.shape_vertices[0, :m]
    q = probe_points(vertices, 30.0, np.random.default_rng(0))
    approx, exact, ok = combined(q, points, weights, vertices, sc.params, attraction, repulsion)
    bad = ~within_bound(approx, exact)
    assert not bad.any(), (
        f"{bad.sum()} of {len(q)} points miss the bound, worst at {q[bad][:3].tolist()}: "
        f"{approx[bad][:3].tolist()} vs exact {exact[bad][:3].tolist()}"
    )
    assert ok.mean() > 0.6, f"the tables serve only {ok.mean():.0%} of the points"  # not all exact
    # and the tables really are interpolations, not the exact sums by another name
    assert np.any(approx[ok] != exact[ok])


def test_a_point_in_the_band_or_beyond_the_grids_gets_the_exact_sum():
    sc = make_scenario("convergence", shape="square", radius=30.0)
    w = World(sc.world_config())
    points, weights, vertices = w.shape_points[0], w.shape_weights[0], w.shape_vertices[0, :4]
    ta, tr = (
        contour_field.tabulated(points, weights, vertices, sc.params, kind, variant, RESOLUTION)
        for kind, variant in (("attraction", "modified"), ("repulsion", "paper"))
    )
    on_edge = 0.5 * (vertices[0] + vertices[1])
    outward = on_edge / np.linalg.norm(on_edge)
    q = np.stack([on_edge + 0.5 * ta.band * outward, on_edge + 1e4 * outward, on_edge + 40 * outward])
    _, ok = contour_field.ContourTables.of(ta, tr).lookup(q, np.zeros(3, dtype=bool))
    assert ok.tolist() == [False, False, True]


def started_world(name: str, num_worlds: int = 3, **overrides) -> tuple:
    sc = make_scenario(name, **overrides)
    w = World(sc.world_config(), num_worlds)
    rng = np.random.default_rng(4)
    radius = float(w.radius[0])
    w.reset(w.origin[:, None, :] + rng.uniform(-1.6 * radius, 1.6 * radius, (num_worlds, sc.num_robots, 2)))
    return sc, w


def grid_variants(sc, resolution: int = RESOLUTION) -> Variants:
    v = sc.variants
    return Variants(v.attraction, v.repulsion, v.obstacle, contour_forces="grid", grid_resolution=resolution)


def test_a_moving_rotated_target_is_tabulated_in_its_own_frame():
    sc, w = started_world("moving", num_robots=40, radius=30.0, motion=TargetMotion(speed=0.5, turn_rate=0.3))
    for _ in range(40):  # the frame has moved and turned
        w.step(np.zeros_like(w.positions))
    assert np.all(np.abs(w.theta) > 0.5)
    exact = potential_field_components(w, sc.params, sc.variants)
    grid = potential_field_components(w, sc.params, grid_variants(sc))
    for name in ("attraction", "repulsion"):
        assert within_bound(grid[name], exact[name]).all(), name
    served = ~np.all(
        grid["attraction"] + grid["repulsion"] == exact["attraction"] + exact["repulsion"], axis=-1
    )
    assert served.mean() > 0.5  # most robots read the tables
    # the controller's force after the actuator limit (eq. 43): within 1e-3 m a_max
    f_max = sc.robot.max_force
    u_exact = limit_norm(potential_field_force(w, sc.params, sc.variants), f_max)
    u_grid = limit_norm(potential_field_force(w, sc.params, grid_variants(sc)), f_max)
    assert np.max(np.linalg.norm(u_grid - u_exact, axis=-1)) <= 1e-3 * f_max


def test_deformed_and_rescaled_contours_fall_back_to_the_exact_sum_bit_for_bit():
    sc, w = started_world("channel", num_robots=12)
    w.deformation[:] = [0.2, 0.0]  # compressed by the contour controller (eq. 62): a = 0.8
    w._update_target(np.arange(w.num_worlds))
    exact = potential_field_components(w, sc.params, sc.variants)
    grid = potential_field_components(w, sc.params, grid_variants(sc))
    for name in exact:
        np.testing.assert_array_equal(grid[name], exact[name])
    sc, w = started_world("convergence", num_robots=12, radius_range=(20.0, 40.0))
    w.reset(w.positions, scales=np.array([21.0, 33.0, 38.0]))
    exact = potential_field_components(w, sc.params, sc.variants)
    grid = potential_field_components(w, sc.params, grid_variants(sc))
    np.testing.assert_array_equal(grid["attraction"], exact["attraction"])
    np.testing.assert_array_equal(grid["repulsion"], exact["repulsion"])


def test_each_contour_is_tabulated_once_and_shared():
    contour_field.clear_cache()
    sc, w = started_world("transition", num_robots=10, radius=30.0)
    variants = grid_variants(sc)
    potential_field_force(w, sc.params, variants)
    first = dict(contour_field._CACHE)
    assert 1 <= len(first) <= 2  # this shape's tables (one per side the robots are on)
    sc2, w2 = started_world(
        "transition", num_worlds=5, num_robots=10, radius=30.0
    )  # another world, same shape
    potential_field_force(w2, sc2.params, variants)
    assert all(contour_field._CACHE[k] is v for k, v in first.items())
    w.time[:] = 21.0  # past the first switch of the schedule: a new shape
    w._update_target(np.arange(w.num_worlds))
    potential_field_force(w, sc.params, variants)
    assert len(contour_field._CACHE) > len(first)


def test_the_option_takes_effect_on_every_front_end():
    options = {"scenario": "convergence", "num_robots": 12, "radius": 40.0}
    exact = formation_v1.parallel_env(**options)
    grid = formation_v1.parallel_env(**options, contour_forces="grid", grid_resolution=96)
    assert grid.unwrapped.core.variants.contour_forces == "grid"
    assert grid.unwrapped.core.variants.grid_resolution == 96
    obs_e, _ = exact.reset(seed=3)
    obs_g, _ = grid.reset(seed=3)
    a = np.stack([obs_e[k] for k in exact.agents])
    b = np.stack([obs_g[k] for k in grid.agents])
    assert not np.array_equal(a, b)  # the controller's force slice is the tabulated one
    np.testing.assert_allclose(a, b, atol=2e-3)
    venv = SwarmVectorEnv(2, **options, contour_forces="grid", grid_resolution=96)
    assert venv.core.variants.contour_forces == "grid"


@pytest.mark.parametrize(
    "overrides, error, message",
    [
        ({"contour_forces": "tabulated"}, ValueError, "'tabulated'"),
        ({"contour_forces": "grid", "grid_resolution": 8}, ValueError, "grid_resolution"),
        ({"contour_forces": "grid", "grid_resolution": 10**5}, ValueError, "grid_resolution"),
        ({"contour_forces": "grid", "grid_resolution": "fine"}, TypeError, "grid_resolution"),
    ],
)
def test_bad_options_raise_naming_the_value(overrides, error, message):
    with pytest.raises(error, match=message):
        formation_v1.parallel_env(scenario="convergence", **overrides)


def test_grid_episodes_are_deterministic():
    def episode():
        venv = SwarmVectorEnv(
            3, "convergence", seed=11, num_robots=10, radius=40.0, contour_forces="grid", grid_resolution=96
        )
        obs = [venv.reset()]
        for _ in range(30):
            obs.append(venv.step(venv.core.controller_actions())[0])
        return np.stack(obs)

    np.testing.assert_array_equal(episode(), episode())
