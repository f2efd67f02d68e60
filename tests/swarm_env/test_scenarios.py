"""The paper's experiments as data: registry, overrides, layouts, and a short run of each."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_env import geometry, shapes
from swarm_env.controller import potential_field_force
from swarm_env.forces import ForceParams
from swarm_env.scenarios import SCENARIOS, Layout, Scenario, make_scenario, register, scenario_names
from swarm_env.world import World

PAPER_CASES = ("convergence", "transition", "obstacles", "moving", "channel")


def start_world(sc: Scenario, num_worlds: int = 1, seed: int = 0) -> World:
    w = World(sc.world_config(), num_worlds)
    vertices = sc.shape_vertices()[0][1]
    verts0 = geometry.pose_to_world(vertices, w.origin, w.theta)  # the unpadded t = 0 contour
    rng = np.random.default_rng(seed)
    w.reset(np.stack([sc.initial_positions(rng, verts0[e]) for e in range(num_worlds)]))
    return w


def test_the_paper_cases_are_registered():
    assert set(PAPER_CASES) <= set(scenario_names())
    assert scenario_names() == sorted(SCENARIOS)


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_builds_a_world_and_runs_20_controller_steps(name):
    sc = make_scenario(name)
    assert sc.name == name and sc.max_cycles == math.ceil(sc.horizon / sc.dt - 1e-9)
    w = start_world(sc, num_worlds=2)
    assert w.positions.shape == (2, sc.num_robots, 2)
    for _ in range(20):
        u = potential_field_force(w, sc.params, sc.variants)
        assert np.all(np.isfinite(u))
        w.step(u)
    for arr in (w.positions, w.velocities, w.contour_points, w.contour_weights):
        assert np.all(np.isfinite(arr))
    assert np.any(w.velocities != 0)
    assert not w.obstacle_contact().any()


def test_paper_scale_values():
    conv = make_scenario("convergence")
    assert (conv.num_robots, conv.radius, conv.horizon) == (30, 100.0, 300.0)
    assert conv.params == ForceParams()  # section 5.1
    assert (conv.robot.mass, conv.robot.friction, conv.robot.a_max, conv.robot.v_max) == (3.0, 5.0, 7.0, 4.0)
    assert conv.dt == 0.05
    k = conv.world_config().num_contour_points
    assert k == max(256, math.ceil(geometry.perimeter(shapes.make_shape("square", 100.0)) / 0.5))
    tr = make_scenario("transition")
    assert [t for t, _ in tr.shape_vertices()] == [0.0, 20.0, 40.0] and tr.num_robots == 10
    obs = make_scenario("obstacles")
    assert (obs.params.k_o, obs.params.beta_o, obs.params.R_s) == (100.0, 0.01, 10.0)
    assert obs.num_robots == 15
    ch = make_scenario("channel")
    w = World(ch.world_config())
    assert 2 * w.radius[0] == pytest.approx(60.0) and ch.channel.width == 30.0
    mv = make_scenario("moving")
    assert (mv.motion.speed, mv.motion.turn_rate, mv.radius) == (0.5, 0.02, 80.0)


def test_unknown_scenario_and_override_raise_listing_valid_names():
    with pytest.raises(ValueError, match="nowhere") as info:
        make_scenario("nowhere")
    for name in PAPER_CASES:
        assert name in str(info.value)
    with pytest.raises(ValueError, match="num_robot") as info:
        make_scenario("convergence", num_robot=3)
    for valid in ("num_robots", "shape", "radius", "obstacles", "horizon", "max_cycles", "dt", "k_a", "mass"):
        assert valid in str(info.value)
    with pytest.raises(TypeError, match="scenario"):
        make_scenario(42)


def test_overrides_take_effect():
    sc = make_scenario(
        "convergence",
        num_robots=7,
        shape="triangle",
        radius=40.0,
        dt=0.1,
        k_a=2.5,
        beta_r=0.2,
        mass=1.5,
        v_max=3.0,
    )
    cfg = sc.world_config()
    assert cfg.num_robots == 7 and cfg.dt == 0.1
    np.testing.assert_allclose(cfg.shapes[0][1], shapes.make_shape("triangle", 40.0))
    assert sc.params.k_a == 2.5 and sc.params.beta_r == 0.2 and sc.params.k_r == 2.0
    assert cfg.robot.mass == 1.5 and cfg.robot.v_max == 3.0 and cfg.robot.friction == 5.0
    w = start_world(sc)
    assert w.positions.shape == (1, 7, 2)
    assert np.linalg.norm(w.contour_vertices[0], axis=1).max() == pytest.approx(40.0)
    assert make_scenario("convergence") == SCENARIOS["convergence"]  # the registry is untouched


def test_shape_override_replaces_a_schedule_and_accepts_vertices():
    tr = make_scenario("transition", shape="pentagon")
    assert len(tr.shape_vertices()) == 1
    verts = [[0.0, 0.0], [0.0, 20.0], [30.0, 0.0]]  # clockwise: reoriented
    sc = make_scenario("transition", shape=verts)
    (t0, v), *rest = sc.shape_vertices()
    assert t0 == 0.0 and not rest
    assert geometry.signed_area(v) > 0
    assert sorted(map(tuple, v)) == sorted(map(tuple, verts))  # used as given, not scaled
    assert sc.radius == pytest.approx(30.0)  # their circumradius about the frame origin
    with pytest.raises(ValueError, match="radius=999.0 does not apply to shape= vertices"):
        make_scenario("transition", shape=verts, radius=999.0)
    with pytest.raises(ValueError, match="not simple"):
        make_scenario("convergence", shape=[[0, 0], [1, 1], [1, 0], [0, 1]])
    with pytest.raises(ValueError, match="unknown shape"):
        make_scenario("convergence", shape="nonagon")


def test_obstacles_override():
    block = [[-5.0, 40.0], [5.0, 40.0], [5.0, 50.0], [-5.0, 50.0]]
    sc = make_scenario("convergence", obstacles=[block])
    w = World(sc.world_config())
    assert len(w.obstacle_polygons) == 1
    np.testing.assert_allclose(w.obstacle_polygons[0], block)
    assert w.obstacle_weights.sum() == pytest.approx(40.0)
    none = World(make_scenario("obstacles", obstacles=[]).world_config())
    assert len(none.obstacle_polygons) == 0 and none.obstacle_points.shape == (0, 2)


def test_horizon_max_cycles_and_dt_overrides():
    assert make_scenario("convergence", horizon=10.0).max_cycles == 200
    sc = make_scenario("convergence", max_cycles=7)
    assert sc.max_cycles == 7 and sc.horizon == pytest.approx(0.35)
    sc = make_scenario("convergence", dt=0.1, max_cycles=7)
    assert sc.max_cycles == 7 and sc.horizon == pytest.approx(0.7) and sc.world_config().dt == 0.1
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="max_cycles"):
            make_scenario("convergence", max_cycles=bad)
    with pytest.raises(ValueError, match="horizon"):
        make_scenario("convergence", horizon=0.0)
    with pytest.raises(ValueError, match="dt"):
        make_scenario("convergence", dt=-0.1)
    with pytest.raises(ValueError, match="num_robots"):
        make_scenario("convergence", num_robots=0)
    with pytest.raises(ValueError, match="attraction variant"):
        make_scenario("convergence", attraction="strong")
    with pytest.raises(ValueError, match="k_a"):
        make_scenario("convergence", k_a=-1.0)
    with pytest.raises(ValueError, match="mass"):
        make_scenario("convergence", mass=0.0)


def test_variant_overrides():
    sc = make_scenario("obstacles", attraction="basic", repulsion="field", obstacle="basic")
    assert (sc.variants.attraction, sc.variants.repulsion, sc.variants.obstacle) == (
        "basic",
        "field",
        "basic",
    )


def test_layouts():
    rng = np.random.default_rng(0)
    tri = shapes.make_shape("triangle", 25.0) + [0.0, 130.0]
    line = Layout("line", center=(0.0, 0.0), x_range=(-28.0, 28.0)).sample(rng, 15, tri)
    np.testing.assert_allclose(line[:, 0], np.linspace(-28, 28, 15))
    assert np.all(line[:, 1] == 0.0)
    inside = Layout("shape").sample(rng, 50, tri)
    assert geometry.points_in_polygon(inside[None], tri).all()
    below = Layout("below", size=100.0, gap=100.0).sample(rng, 200, tri)
    lowest = tri[:, 1].min()
    assert np.all(np.abs(below[:, 0]) <= 50.0)
    assert np.all(np.abs(below[:, 1] - (lowest - 100.0)) <= 50.0)
    box = Layout("box", size=10.0, center=(3.0, -4.0)).sample(rng, 100, tri)
    assert np.all(np.abs(box - [3.0, -4.0]) <= 5.0)
    with pytest.raises(ValueError, match="layout kind"):
        Layout("ring")
    with pytest.raises(ValueError, match="size"):
        Layout("box", size=0.0)


def test_layouts_are_seeded():
    sc = make_scenario("convergence")
    a = start_world(sc, seed=11).positions
    b = start_world(sc, seed=11).positions
    c = start_world(sc, seed=12).positions
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_register_a_user_scenario():
    sc = Scenario(name="_test_user_case", num_robots=4, shape="hexagon", radius=12.0, layout=Layout("shape"))
    try:
        register(sc)
        assert "_test_user_case" in scenario_names()
        got = make_scenario("_test_user_case", num_robots=5)
        assert got.num_robots == 5 and got.shape == "hexagon"
        assert make_scenario(sc) == sc
    finally:
        SCENARIOS.pop("_test_user_case", None)


def test_flat_overrides_land_in_the_held_configurations():
    """An override walks from parallel_env(**kwargs) through make_config and make_scenario into
    the one configuration object that owns it, and from there into the world."""
    from swarm_env.core import SwarmCore, make_config
    from swarm_env.scenarios import OVERRIDE_ROUTES

    cfg = make_config(
        "channel",
        k_a=2.0,
        mass=4.0,
        attraction="basic",
        lambda_c=9.0,
        contour_controller=False,
        residual=True,
    )
    sc = cfg.scenario
    assert sc.params.k_a == 2.0 and sc.robot.mass == 4.0 and sc.variants.attraction == "basic"
    assert (sc.contour.lambda_c, sc.contour.enabled) == (9.0, False) and cfg.residual is True
    core = SwarmCore(cfg)
    assert core.world.config.contour is sc.contour and core.world.config.robot is sc.robot
    assert core.variants is sc.variants
    assert OVERRIDE_ROUTES["contour_controller"] == ("contour", "enabled")
    # every route names a real field of the configuration it points into
    for holder, attr in OVERRIDE_ROUTES.values():
        assert hasattr(getattr(sc, holder), attr)


def test_unknown_names_raise_typed_errors():
    from swarm_env.core import make_config
    from swarm_env.scenarios import UnknownOverrideError, UnknownScenarioError

    with pytest.raises(UnknownOverrideError) as err:
        make_scenario("convergence", radiuss=5)
    assert err.value.unknown == ["radiuss"] and "radius" in err.value.valid
    with pytest.raises(UnknownOverrideError, match="unknown keyword argument") as err:
        make_config("convergence", radiuss=5)
    assert "residual" in err.value.valid and "radius" in err.value.valid  # env options and overrides
    with pytest.raises(UnknownScenarioError) as err:
        make_scenario("no-such-case")
    assert err.value.name == "no-such-case" and "convergence" in err.value.registered
    assert issubclass(UnknownOverrideError, ValueError) and issubclass(UnknownScenarioError, ValueError)
    with pytest.raises(ValueError, match="sideways"):  # a bad value inside a held configuration
        make_scenario("convergence", attraction="sideways")


def test_one_default_for_num_contour_points():
    from swarm_env.world import WorldConfig, default_num_contour_points

    big = shapes.make_shape("square", 100.0)
    assert WorldConfig(num_robots=1, shapes=((0.0, big),)).num_contour_points == default_num_contour_points(
        [big]
    )
    assert make_scenario("convergence").world_config().num_contour_points == default_num_contour_points([big])
    assert WorldConfig(num_robots=1, shapes=((0.0, big),), num_contour_points=64).num_contour_points == 64


def test_the_world_fields_are_declared_once_and_reach_the_world_from_every_front_end():
    """Scenario inherits world.WorldParams' fields (it does not re-declare them) and passes each
    on to the world unchanged, whichever front end the flat override comes through."""
    from swarm_env import formation_v1
    from swarm_env.vector import SwarmVectorEnv
    from swarm_env.world import ContourController, RobotParams, TargetMotion, WorldParams

    assert issubclass(Scenario, WorldParams)
    own = set(Scenario.__dataclass_fields__) - set(WorldParams.__dataclass_fields__)
    assert own.isdisjoint(WorldParams.field_names())
    wall = [[-20.0, 40.0], [20.0, 40.0], [20.0, 44.0], [-20.0, 44.0]]
    given = dict(
        num_robots=4,
        robot=RobotParams(mass=2.0),
        dt=0.04,
        substeps=2,
        num_contour_points=300,
        motion=TargetMotion(origin=(0.0, 120.0), speed=0.3),
        obstacles=[wall],
        channel=None,
        contour=ContourController(lambda_c=7.0),
        obstacle_spacing=2.0,
        contacts="solid",
        restitution=0.5,
        contact_friction=0.2,
    )
    assert set(given) == set(WorldParams.field_names())  # every world field is tried here
    worlds = {
        "parallel_env": formation_v1.parallel_env("obstacles", **given).unwrapped.core.world,
        "SwarmVectorEnv": SwarmVectorEnv(2, "obstacles", **given).core.world,
    }
    for front, world in worlds.items():
        cfg = world.config
        for name, value in given.items():
            if name == "obstacles":
                assert len(cfg.obstacles) == 1 and np.array_equal(cfg.obstacles[0], wall), front
            else:
                assert getattr(cfg, name) == value, (front, name)
        assert world.num_robots == 4 and world.obstacle_points.shape == (88 // 2, 2), (
            front
        )  # perimeter 88 m, 2 m apart
    # the default spacing (0.5 m) samples the same wall four times as densely
    dense = formation_v1.parallel_env("obstacles", obstacles=[wall]).unwrapped.core.world
    assert dense.obstacle_points.shape == (176, 2)
    with pytest.raises(ValueError, match="obstacle_spacing"):
        formation_v1.parallel_env("obstacles", obstacle_spacing=0.0)
    with pytest.raises(TypeError, match="motion must be a TargetMotion"):
        make_scenario("moving", motion={"speed": 1.0})
