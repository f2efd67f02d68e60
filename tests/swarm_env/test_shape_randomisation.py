"""Per-episode (per-world) target randomisation: the ``shape_choices`` and ``radius_range``
overrides. Worlds of one batch hold different contours; each world's draw comes from its own
reset Generator, so a world of the vector env equals the single env seeded alike."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from swarm_env import formation_v1, geometry
from swarm_env.core import SwarmCore, make_config
from swarm_env.scenarios import Layout
from swarm_env.shapes import circumradius
from swarm_env.vector import SwarmVectorEnv

TRI = [[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]]  # a custom polygon, not centred on the origin
CHOICES = ("triangle", "hexagon", "star", TRI)
RANDOM = {"shape_choices": CHOICES, "radius_range": (15.0, 40.0), "num_robots": 6}


def _draws(venv: SwarmVectorEnv) -> list[tuple[str, float]]:
    return [(t["shape"], t["radius"]) for t in (venv.core.target(e) for e in range(venv.num_worlds))]


def test_draws_are_reproducible_per_seed_and_vary_with_it():
    a = SwarmVectorEnv(8, "convergence", seed=3, **RANDOM)
    b = SwarmVectorEnv(8, "convergence", seed=3, **RANDOM)
    c = SwarmVectorEnv(8, "convergence", seed=4, **RANDOM)
    oa, ob, oc = a.reset(), b.reset(), c.reset()
    assert _draws(a) == _draws(b) and np.array_equal(oa, ob)
    assert np.array_equal(a.world.contour_points, b.world.contour_points)
    # seed 4 gives world i the draw of seed 3's world i + 1 (world seeds are s + i)
    assert _draws(c)[:-1] == _draws(a)[1:]
    assert np.array_equal(oc[:-1], oa[1:])
    assert len({s for s, _ in _draws(a)}) >= 2  # 8 worlds, 4 choices: several shapes
    radii = np.array([r for _, r in _draws(a)])
    assert np.all((radii >= 15.0 - 1e-9) & (radii <= 40.0 + 1e-9)) and np.ptp(radii) > 1.0


def test_worlds_of_one_batch_hold_their_own_contours():
    venv = SwarmVectorEnv(6, "convergence", seed=0, **RANDOM)
    venv.reset()
    w = venv.world
    E, K = 6, w.config.num_contour_points
    assert w.contour_points.shape == (E, K, 2) and w.contour_weights.shape == (E, K)
    assert w.contour_vertices.shape[0] == E and w.contour_vertices.shape[2] == 2
    for e in range(E):
        shape, radius = venv.core.target(e)["shape"], venv.core.target(e)["radius"]
        verts = w.target_vertices(e)  # world frame; the static target's frame is the world's
        # the world's own polygon: the drawn shape, scaled to the drawn circumradius (the largest
        # vertex distance from the target frame's origin, as for shape= vertices)
        assert circumradius(verts) == pytest.approx(radius, rel=1e-12)
        assert len(verts) == {"triangle": 3, "hexagon": 6, "star": 10, "custom_3": 3}[shape]
        if shape == "custom_3":  # the vertex array scaled about the target frame's origin
            assert np.allclose(verts, np.array(TRI) * (radius / 4.0))
        # samples lie on that polygon and the weights sum to its perimeter (eq. 33)
        _, dist = geometry.nearest_on_contour(w.contour_points[e][None], verts[None])
        assert dist.max() < 1e-9
        assert w.contour_weights[e].sum() == pytest.approx(float(geometry.perimeter(verts)), rel=1e-12)
        # inside flags and signed distances follow the world's own polygon
        pos = w.positions[e][None]
        assert np.array_equal(w.inside[e], geometry.points_in_polygon(pos, verts[None])[0])
        assert np.allclose(venv.core.signed_distance[e], geometry.signed_distance(pos, verts[None])[0])
    assert venv.core.shape_names == [venv.core.target(e)["shape"] for e in range(E)]
    assert np.allclose(w.radius, [venv.core.target(e)["radius"] for e in range(E)])


def test_the_start_layout_is_below_each_worlds_own_shape():
    layout = Layout("below", size=10.0, gap=20.0)
    venv = SwarmVectorEnv(6, "convergence", seed=5, layout=layout, **RANDOM)
    venv.reset()
    for e in range(6):
        verts = venv.world.target_vertices(e)
        centre = np.array([verts[:, 0].mean(), verts[:, 1].min() - 20.0])
        assert np.all(np.abs(venv.world.positions[e] - centre) <= 5.0)


@pytest.mark.parametrize("overrides", [RANDOM, {"radius_range": (20.0, 30.0), "num_robots": 4}])
def test_a_world_of_the_vector_env_equals_the_single_env_across_auto_resets(overrides):
    E, seed, max_cycles = 3, 21, 5
    venv = SwarmVectorEnv(E, "convergence", seed=seed, max_cycles=max_cycles, **overrides)
    envs = [formation_v1.parallel_env("convergence", max_cycles=max_cycles, **overrides) for _ in range(E)]
    obs = venv.reset()
    agents = envs[0].possible_agents
    for i, env in enumerate(envs):
        o, _ = env.reset(seed=seed + i)
        assert env.unwrapped.target() == venv.core.target(i)
        assert np.array_equal(obs[i], np.stack([o[a] for a in agents]))
    rng = np.random.default_rng(1)
    targets_seen = set()
    for _ in range(3 * max_cycles):  # two auto-resets: the targets are drawn again
        actions = rng.uniform(-1, 1, (E, len(agents), 2)).astype(np.float32)
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        for i, env in enumerate(envs):
            o, r, te, tr, inf = env.step({a: actions[i, j] for j, a in enumerate(agents)})
            assert np.array_equal(np.array([r[a] for a in agents]), rewards[i])
            if infos["done"][i]:
                assert infos["final_target"][i] == inf[agents[0]]["target"]
                assert infos["final_metrics"][i] == inf[agents[0]]["metrics"]
                o, _ = env.reset()  # the Generator continues: the next draw
            assert env.unwrapped.target() == venv.core.target(i)
            targets_seen.add(venv.core.target(i)["radius"])
            assert np.array_equal(obs[i], np.stack([o[a] for a in agents]))
            assert np.array_equal(venv.state()[i], env.state())
            assert np.array_equal(venv.world.contour_points[i], env.unwrapped.target_contour())
    assert len(targets_seen) > E  # new draws at the auto-resets


def test_the_controller_drives_each_world_into_its_own_shape():
    """The paper's controller (eq. 45 + 9 + 10) on per-world targets: most robots of every
    world end inside their own world's shape, and the shapes differ across worlds."""
    venv = SwarmVectorEnv(
        4,
        "convergence",
        seed=0,
        shape_choices=("triangle", "square", "hexagon"),
        radius_range=(60.0, 90.0),
        num_robots=8,
        layout=Layout("below", size=20.0, gap=20.0),
        max_cycles=800,
    )
    venv.reset()
    draws = _draws(venv)
    assert len({s for s, _ in draws}) >= 2 and np.ptp([r for _, r in draws]) > 2.0
    assert not venv.world.inside.any()  # everyone starts outside (below) its own shape
    for _ in range(600):  # 30 s
        venv.step(venv.controller_actions())
        assert _draws(venv) == draws  # no episode ended: the targets hold
    for e in range(4):
        own = geometry.points_in_polygon(venv.world.positions[e][None], venv.world.target_vertices(e)[None])[
            0
        ]
        assert own.mean() >= 0.75, (e, draws[e], own.mean())
        assert np.array_equal(own, venv.world.inside[e])
        assert venv.metrics(e)["inside_fraction"] == own.mean()  # metrics follow it too


def test_observations_are_scale_free_with_the_worlds_own_radius():
    """D = the world's own circumradius: a world twice as large with the robots at twice the
    positions observes the same relation to its target."""
    cores = [
        SwarmCore(make_config("convergence", num_robots=5, radius_range=(r, r), num_neighbours=0), 1)
        for r in (10.0, 20.0)
    ]
    for c in cores:
        c.reset(seeds=[0])
    pos = np.random.default_rng(0).uniform(-15, 15, (1, 5, 2))
    small, large = cores[0].set_state(pos), cores[1].set_state(2 * pos)
    L = cores[0].layout
    for name in ("to_contour", "signed_distance", "inside", "to_centre"):
        assert np.allclose(small[..., getattr(L, name)], large[..., getattr(L, name)], atol=1e-6), name
    assert np.allclose(cores[0].distance_scale, [10.0]) and np.allclose(cores[1].distance_scale, [20.0])
    # an explicit distance_scale is used as given
    fixed = SwarmCore(
        make_config("convergence", num_robots=5, radius_range=(10.0, 20.0), distance_scale=50.0), 2
    )
    assert np.array_equal(fixed.distance_scale, [50.0, 50.0])


def test_without_the_overrides_the_target_is_the_fixed_one_bit_for_bit():
    plain = SwarmVectorEnv(2, "transition", seed=7, max_cycles=30)
    none = SwarmVectorEnv(2, "transition", seed=7, max_cycles=30, shape_choices=None, radius_range=None)
    assert plain.config == none.config
    oa, ob = plain.reset(), none.reset()
    assert np.array_equal(oa, ob)
    for _ in range(30):
        oa, ra, *_ = plain.step(plain.controller_actions())
        ob, rb, *_ = none.step(none.controller_actions())
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
    assert np.array_equal(plain.world.shape_scale, [1.0, 1.0])
    assert plain.core.target(0)["shape"] == "triangle"  # t = 1.5 s: the schedule's first shape
    assert plain.core.shape_labels == ["triangle", "pentagon", "square"]


def test_radius_range_alone_keeps_the_scenarios_shape():
    venv = SwarmVectorEnv(4, "convergence", seed=0, num_robots=4, radius_range=(30.0, 50.0))
    venv.reset()
    assert venv.core.shape_names == ["square"] * 4
    assert np.all((venv.world.radius > 30.0 - 1e-9) & (venv.world.radius < 50.0 + 1e-9))
    assert len(set(venv.world.radius.tolist())) == 4


def test_the_parallel_env_passes_pettingzoos_api_and_seed_tests_with_random_targets():
    parallel_api_test(formation_v1.parallel_env("convergence", max_cycles=30, **RANDOM), num_cycles=40)
    parallel_seed_test(lambda: formation_v1.parallel_env("convergence", max_cycles=30, **RANDOM))


def test_a_scenario_built_directly_normalises_the_choices():
    from swarm_env.scenarios import make_scenario

    a = make_scenario("convergence", shape_choices=["star", np.array(TRI)], radius_range=[10, 20])
    b = make_scenario("convergence", shape_choices=("star", TRI), radius_range=(10.0, 20.0))
    assert a == b and hash(a) == hash(b)
    assert a.shape_choices == ("star", tuple(map(tuple, TRI))) and a.radius_range == (10.0, 20.0)
    assert a.shape_labels() == ["star", "custom_1"]


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"shape_choices": ()}, "at least one shape"),
        ({"shape_choices": []}, "at least one shape"),
        ({"shape_choices": "square"}, "tuple or list of shapes.*'square'"),
        ({"shape_choices": ("square", "hexagn")}, r"shape_choices\[1\].*'hexagn'"),
        ({"shape_choices": ("square", [[0, 0], [1, 1], [1, 0], [0, 1]])}, r"shape_choices\[1\].*not simple"),
        ({"shape_choices": ("square", 3.0)}, r"shape_choices\[1\].*3\.0"),
        ({"shape_choices": np.array(TRI)}, "one \\(M, 2\\) array"),
        ({"radius_range": (40.0, 20.0)}, r"lo <= hi.*\(40\.0, 20\.0\)"),
        ({"radius_range": (0.0, 20.0)}, r"> 0.*\(0\.0, 20\.0\)"),
        ({"radius_range": (-5.0, 20.0)}, r"> 0.*\(-5\.0, 20\.0\)"),
        ({"radius_range": (1.0, float("inf"))}, "finite"),
        ({"radius_range": 20.0}, "pair.*20.0"),
        ({"radius_range": (1.0, 2.0, 3.0)}, "pair"),
        ({"radius_range": ("1", "2")}, "numbers"),
        ({"shape": "square", "shape_choices": ("triangle",)}, "shape='square' and shape_choices"),
        ({"radius": 30.0, "radius_range": (10.0, 20.0)}, "radius=30.0 and radius_range"),
    ],
)
def test_bad_inputs_raise_naming_the_value(overrides, match):
    with pytest.raises(ValueError, match=match):
        formation_v1.parallel_env("convergence", **overrides)
    with pytest.raises(ValueError, match=match):
        SwarmVectorEnv(2, "convergence", **overrides)


@pytest.mark.parametrize("override", [{"shape_choices": ("square",)}, {"radius_range": (10.0, 20.0)}])
def test_a_shape_schedule_and_a_drawn_target_do_not_combine(override):
    with pytest.raises(ValueError, match=f"{next(iter(override))} cannot be combined with a shape schedule"):
        make_config("transition", **override)
    make_config("transition", schedule=(), **override)  # replacing the schedule is fine
