"""Physical contacts (issue 17): solid obstacles and walls, solid robot bodies, harm metrics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_env import contacts, formation_v1, neighbours
from swarm_env.core import SwarmCore, make_config
from swarm_env.scenarios import make_scenario
from swarm_env.vector import SwarmVectorEnv
from swarm_env.world import RobotParams, World, WorldConfig

SQUARE = ((0.0, ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))),)  # a tiny target far away
R = 0.5  # the default body radius


def _world(n, obstacles=(), num_worlds=1, **kw) -> World:
    return World(WorldConfig(num_robots=n, shapes=SQUARE, obstacles=obstacles, **kw), num_worlds)


def _rect(x0, x1, y0, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _thrust(world: World, direction) -> np.ndarray:
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return np.broadcast_to(d * world.config.robot.max_force * 10, world.positions.shape).copy()


def test_full_thrust_into_a_wall_never_penetrates_and_stops_the_normal_speed():
    w = _world(1, obstacles=(_rect(-20, 20, 10, 12),))
    w.reset(np.array([[[0.0, 0.0]]]))
    deepest = 0.0
    for _ in range(200):
        w.step(_thrust(w, [0.3, 1.0]))
        deepest = max(deepest, float(w.obstacle_penetration[0]))
        assert w.positions[0, 0, 1] < 10.0  # never on the wall's far side, never inside
    assert deepest <= 0.01 * R
    assert w.positions[0, 0, 1] == pytest.approx(10.0 - R, abs=0.01 * R)  # resting against it
    assert abs(w.velocities[0, 0, 1]) < 1e-9 and w.velocities[0, 0, 0] > 0  # slides along it
    assert w.obstacle_contact()[0, 0]


def test_a_concave_corner_holds_the_robot_in_both_directions():
    # the inside of a cup (its back wall at y = 61, side wall at x = -21)
    from swarm_env.bench_scenarios import cup

    w = _world(1, obstacles=(cup(-25.0, 25.0, 30.0, 65.0, 4.0),))
    w.reset(np.array([[[0.0, 40.0]]]))
    for _ in range(300):
        w.step(_thrust(w, [-1.0, 1.0]))
        assert w.obstacle_penetration[0] <= 0.01 * R
    x, y = w.positions[0, 0]
    assert x == pytest.approx(-21.0 + R, abs=0.01 * R) and y == pytest.approx(61.0 - R, abs=0.01 * R)


@settings(max_examples=25, deadline=None)
@given(
    thickness=st.floats(0.01, 0.5),
    angle=st.floats(-1.2, 1.2),
    dt=st.sampled_from([0.05, 0.6]),
    substeps=st.sampled_from([1, 3]),
    x0=st.floats(-3.0, 3.0),
)
def test_no_tunnelling_through_a_wall_thinner_than_one_step(thickness, angle, dt, substeps, x0):
    # the largest dt the integrator accepts with b = 5, m = 3 is 0.6 s per sub-step: 2.4 m per
    # step at v_max, far more than the wall is thick
    # the wall is too long to go round in the run: the robot can only slide along it
    w = _world(1, obstacles=(_rect(-1e4, 1e4, 5.0, 5.0 + thickness),), dt=dt * substeps, substeps=substeps)
    d = np.array([np.sin(angle), np.cos(angle)])
    w.reset(np.array([[[x0, 0.0]]]), velocities=np.array([[4.0 * d]]))
    for _ in range(40):
        w.step(_thrust(w, d))
        assert w.positions[0, 0, 1] < 5.0  # never across
        assert w.obstacle_penetration[0] <= 0.01 * R


def test_no_tunnelling_at_an_extreme_speed_and_step():
    # no friction: dt up to 60 s is accepted; v_max 1e6 m/s crosses 6e7 m per step
    w = _world(
        1, obstacles=(_rect(-1e9, 1e9, 5.0, 5.01),), robot=RobotParams(friction=0.0, v_max=1e6), dt=60.0
    )
    w.reset(np.array([[[0.0, 0.0]]]), velocities=np.array([[[1.0, 1e6]]]))
    for _ in range(5):
        w.step(_thrust(w, [0.0, 1.0]))
        assert w.positions[0, 0, 1] < 5.0 and w.obstacle_penetration[0] <= 0.01 * R


def _head_on(restitution=0.0, friction=0.0, robot=None):
    w = _world(
        2, contacts="solid", restitution=restitution, contact_friction=friction, robot=robot or RobotParams()
    )
    w.reset(np.array([[[-3.0, 0.0], [3.0, 0.1]]]), velocities=np.array([[[4.0, 0.0], [-4.0, 0.0]]]))
    return w


def test_head_on_pair_conserves_momentum_and_gains_no_speed():
    w = _head_on(robot=RobotParams(friction=0.0))  # no drag: momentum is the contacts' alone
    p0 = w.velocities.sum(axis=1)
    speeds = []
    for _ in range(60):
        w.step(np.zeros((1, 2, 2)))
        assert w.robot_penetration[0] <= 0.05 * 2 * R
        np.testing.assert_allclose(w.velocities.sum(axis=1), p0, atol=1e-12)
        speeds.append(np.linalg.norm(w.velocities[0], axis=-1).max())
    assert max(speeds) <= 4.0 + 1e-12
    assert np.linalg.norm(w.positions[0, 0] - w.positions[0, 1]) >= 2 * R * 0.95


def test_restitution_one_bounces_back_with_the_same_speed():
    w = _head_on(restitution=1.0, robot=RobotParams(friction=0.0))
    for _ in range(60):
        w.step(np.zeros((1, 2, 2)))
    assert w.velocities[0, 0, 0] < 0 < w.velocities[0, 1, 0]  # separated, moving apart
    assert np.linalg.norm(w.velocities[0], axis=-1).max() <= 4.0 + 1e-9


def test_contacts_none_keeps_the_paper_point_masses():
    w = _world(2)
    w.reset(np.array([[[-1.0, 0.0], [1.0, 0.0]]]), velocities=np.array([[[4.0, 0.0], [-4.0, 0.0]]]))
    for _ in range(15):
        w.step(np.zeros((1, 2, 2)))
    assert w.positions[0, 0, 0] > w.positions[0, 1, 0]  # passed through each other


def _corner_crowd():
    walls = (_rect(-30, 30, 20, 24), _rect(20, 24, -30, 24))  # an L: the corner at (20, 20)
    w = _world(60, obstacles=walls, contacts="solid")
    grid = np.stack(np.meshgrid(np.arange(10) * 2.0 - 15, np.arange(6) * 2.0 - 10), -1).reshape(1, 60, 2)
    w.reset(grid)
    return w


def test_a_crowd_of_60_pushed_into_a_corner_stays_out_of_the_walls_and_overlaps_within_5_percent():
    """One 400-step episode (the dense jam is the solver's costliest case) checks both bounds:
    no body more than 1% of body_radius into a wall, no robot past it, robot overlaps within 5%
    of the diameter."""
    w = _corner_crowd()
    worst_wall = worst_robot = 0.0
    for _ in range(400):
        w.step(_thrust(w, [1.0, 1.0]))
        worst_wall = max(worst_wall, float(w.obstacle_penetration[0]))
        worst_robot = max(worst_robot, float(w.robot_penetration[0]))
        assert np.all(w.positions[0, :, 0] < 20.0) and np.all(w.positions[0, :, 1] < 20.0)
    assert worst_wall <= 0.01 * R
    assert worst_robot <= 0.05 * 2 * R
    assert np.linalg.norm(w.positions[0] - [20.0, 20.0], axis=-1).min() < 2.0  # they reached it


def test_cell_list_pairs_are_the_dense_pairs(monkeypatch):
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 20, size=(3, 300, 2))
    dense = contacts.find_pairs(p, 1.0)
    monkeypatch.setattr(neighbours, "DENSE_MAX_ROBOTS", 10)
    cells = contacts.find_pairs(p, 1.0)
    assert len(dense[0]) > 0
    np.testing.assert_array_equal(dense[0], cells[0])
    np.testing.assert_array_equal(dense[1], cells[1])


def test_large_swarm_resolves_contacts_through_the_cell_list():
    assert neighbours.uses_cells(400)
    w = _world(400, contacts="solid")
    rng = np.random.default_rng(1)
    w.reset(rng.uniform(-15, 15, size=(1, 400, 2)))  # many overlaps at the start
    for _ in range(30):
        w.step(np.zeros((1, 400, 2)))
    assert w.robot_penetration[0] <= 0.05 * 2 * R


def _run(venv_or_world, steps, n):
    out = []
    for _ in range(steps):
        venv_or_world.step(_thrust(venv_or_world, [0.0, 1.0]))
        out.append(venv_or_world.positions.copy())
    return np.stack(out)


def test_determinism_and_batch_parity_with_contacts_on():
    from swarm_env.bench_scenarios import cup

    starts = np.random.default_rng(5).uniform(-10, 10, size=(3, 20, 2)) + [0.0, 25.0]
    runs = []
    for e in (3, 3, 1):
        w = _world(20, obstacles=(cup(-25.0, 25.0, 30.0, 65.0, 4.0),), num_worlds=e, contacts="solid")
        w.reset(starts[:e])
        runs.append(_run(w, 80, 20))
    np.testing.assert_array_equal(runs[0], runs[1])  # same inputs, same run, bit for bit
    np.testing.assert_array_equal(runs[0][:, :1], runs[2])  # world 0 alone == world 0 of three


def test_single_and_vector_env_agree_with_contacts_on():
    kw = dict(num_robots=8, max_cycles=100)
    env = formation_v1.parallel_env("bench_trap", **kw)
    env.reset(seed=3)
    venv = SwarmVectorEnv(1, "bench_trap", seed=3, **kw)
    venv.reset()
    np.testing.assert_array_equal(env.unwrapped.core.world.positions, venv.core.world.positions)
    for _ in range(40):
        env.step({a: np.array([0.0, 1.0], np.float32) for a in env.agents})
        venv.step(np.tile(np.array([0.0, 1.0], np.float32), (1, 8, 1)))
    np.testing.assert_array_equal(env.unwrapped.core.world.positions, venv.core.world.positions)


def test_scenario_defaults():
    assert make_scenario("bench_trap").contacts == "solid"
    assert make_scenario("swarm").contacts == "solid"
    for name in ("convergence", "obstacles", "channel", "moving", "transition"):
        assert make_scenario(name).contacts == "none"


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"contacts": "soft"}, "'soft'"),
        ({"contacts": True}, "True"),
        ({"restitution": -0.1}, "-0.1"),
        ({"restitution": 1.5}, "1.5"),
        ({"contact_friction": -1.0}, "-1.0"),
        ({"restitution": "high"}, "'high'"),
    ],
)
def test_bad_contact_options_raise_naming_the_value(kw, word):
    name = next(iter(kw))
    for build in (
        lambda: make_config("convergence", **kw),
        lambda: formation_v1.parallel_env("bench_trap", **kw),
        lambda: SwarmVectorEnv(2, "convergence", **kw),
    ):
        with pytest.raises((ValueError, TypeError)) as err:
            build()
        assert word in str(err.value) and name in str(err.value) and "\n" not in str(err.value)


def test_options_reach_the_world_from_every_front_end():
    kw = dict(contacts="solid", restitution=0.3, contact_friction=0.4)
    worlds = [
        formation_v1.parallel_env("obstacles", **kw).unwrapped.core.world,
        SwarmVectorEnv(2, "obstacles", **kw).core.world,
        SwarmCore(make_config("obstacles", **kw)).world,
    ]
    pytest.importorskip("stable_baselines3")
    from agents.sb3 import SwarmVecEnv

    worlds.append(SwarmVecEnv(2, "obstacles", **kw).venv.core.world)
    for w in worlds:
        assert (w.config.contacts, w.config.restitution, w.config.contact_friction) == ("solid", 0.3, 0.4)
    with pytest.raises(ValueError, match="'soft'"):
        SwarmVecEnv(2, "obstacles", contacts="soft")


def test_harm_metrics_of_a_resting_overlap_and_a_wall_contact():
    # two robots overlapping by 0.4 m with contacts "none": in contact the whole episode
    env = formation_v1.parallel_env("convergence", num_robots=2, max_cycles=20, contacts="none")
    env.reset(seed=0, options={"positions": [[0.0, 0.0], [0.6, 0.0]]})
    for _ in range(20):
        *_, infos = env.step({a: np.zeros(2) for a in env.agents})
    m = infos["robot_0"]["metrics"]
    assert m["contact_time"] == pytest.approx(20 * 0.05)
    assert m["collided_fraction"] == 1.0 and m["collisions"] == 0  # touching from the start: no onset
    assert m["max_robot_penetration"] > 0.3
    assert m["obstacle_contact_time"] == 0.0 and m["max_obstacle_penetration"] == 0.0
    # a robot driven into the trap's cup: obstacle contact time, but within the bound
    venv = SwarmVectorEnv(1, "bench_trap", seed=0, num_robots=3, max_cycles=400)
    venv.reset()
    for _ in range(300):
        venv.step(np.tile(np.array([0.0, 1.0], np.float32), (1, 3, 1)))
    m = venv.core.metrics.summary(0)
    assert m["obstacle_contact_time"] > 1.0 and m["max_obstacle_penetration"] <= 0.01 * R


def test_reproduce_set_refuses_a_bad_contact_mode_before_running(tmp_path):
    from baselines.reproduce import reproduce

    with pytest.raises(ValueError, match="'soft'"):
        reproduce(tmp_path, quick=True, cases=["profile"], overrides={"contacts": "soft"}, verbose=False)
    assert not (tmp_path / "results.json").exists()
