"""Contacts v2 (issue 32): the swept disc against edges and corners, continuous robot-robot
collision, the normal at the time of impact, velocities consistent with the positions.

Every case here failed on the contacts of issue 17 (checked against that code)."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env.world import RobotParams, World, WorldConfig

SQUARE = ((0.0, ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))),)  # a tiny target far away
R = 0.5  # the default body radius


def _world(n, **kw) -> World:
    return World(WorldConfig(num_robots=n, shapes=SQUARE, **kw), 1)


def _plate(p, q, t=0.01):
    """A plate t thick from p to q (counter-clockwise)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]]) * t
    return tuple(map(tuple, [p, q, q + n, p + n]))


def _thrust(world: World, direction) -> np.ndarray:
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    return np.broadcast_to(d * world.config.robot.max_force * 10, world.positions.shape).copy()


@pytest.mark.parametrize("angle", [15.0, 30.0])
def test_a_robot_thrust_into_a_v_of_thin_plates_never_leaves_it(angle):
    s = np.tan(np.radians(angle))
    w = _world(1, obstacles=(_plate((0, 0), (-4 * s, 4)), _plate((4 * s, 4), (0, 0))), dt=0.5)
    w.reset(np.array([[[0.0, 2.0]]]))
    for _ in range(20):
        w.step(_thrust(w, [0.0, -1.0]))
        x, y = w.positions[0, 0]
        assert y * s >= abs(x) - 1e-9  # inside the V
        assert w.obstacle_penetration[0] <= 0.01 * R


def test_a_disc_grazing_the_end_of_a_thin_wall_is_deflected_by_its_corner():
    # the centre passes 0.25 m above the wall's end: the disc (r = 0.5) meets the corner
    wall = ((0.0, -10.0), (0.01, -10.0), (0.01, 0.0), (0.0, 0.0))
    w = _world(1, obstacles=(wall,), dt=0.5, robot=RobotParams(friction=0.0))
    w.reset(np.array([[[-3.0, 0.25]]]), velocities=np.array([[[4.0, 0.0]]]))
    for _ in range(4):
        w.step(np.zeros((1, 1, 2)))
        assert w.obstacle_penetration[0] <= 0.01 * R
    # plastic impact on the corner, normal (-sqrt(3)/2, 1/2) at the time of impact
    n = np.array([-np.sqrt(3.0) / 2.0, 0.5])
    v = np.array([4.0, 0.0])
    np.testing.assert_allclose(w.velocities[0, 0], v - (v @ n) * n, rtol=1e-6)


def test_a_robot_thrust_into_a_narrow_notch_reaches_the_block_and_rests():
    half = np.tan(np.radians(5.0)) * 5.0  # a 10 degree notch 5 m deep, narrower than the body
    block = ((-5.0, -6.0), (5.0, -6.0), (5.0, 0.0), (half, 0.0), (0.0, -5.0), (-half, 0.0), (-5.0, 0.0))
    w = _world(1, obstacles=(block,), dt=0.5)
    w.reset(np.array([[[0.0, 3.0]]]))
    for _ in range(30):
        w.step(_thrust(w, [0.0, -1.0]))
        assert w.obstacle_penetration[0] <= 0.01 * R
    assert w.obstacle_depth[0, 0] > -0.01 * R  # touching the block, not frozen in free space
    assert np.linalg.norm(w.velocities[0, 0]) < 1e-9  # wedged: at rest


@pytest.mark.parametrize("dt, offset", [(0.25, 0.3), (0.5, 0.3), (0.6, 0.0)])
def test_a_fast_pair_never_passes_through_each_other(dt, offset):
    w = _world(2, contacts="solid", dt=dt, robot=RobotParams(friction=0.0))
    w.reset(np.array([[[-0.7, 0.0], [0.7, offset]]]), velocities=np.array([[[4.0, 0.0], [-4.0, 0.0]]]))
    for _ in range(5):
        w.step(np.zeros((1, 2, 2)))
        a, b = w.positions[0]
        assert a[0] < b[0] or abs(a[1] - b[1]) >= 2 * R * 0.98  # never swapped through
        assert w.robot_penetration[0] <= 0.02 * 2 * R


def test_a_robot_pushed_into_an_unlisted_neighbour_leaves_no_overlap():
    # the third robot is beyond the pairs' margin at the start of the step
    w = _world(3, contacts="solid", dt=0.1)
    w.reset(
        np.array([[[0.0, 0.0], [1.0, 0.0], [2.1, 0.0]]]), velocities=np.array([[[4.0, 0.0], [0, 0], [0, 0]]])
    )
    u = np.zeros((1, 3, 2))
    u[0, 0, 0] = w.config.robot.max_force
    for _ in range(3):
        w.step(u)
        assert w.robot_penetration[0] <= 0.02 * 2 * R


@pytest.mark.parametrize("restitution", [0.0, 1.0])
def test_an_oblique_hit_takes_the_normal_at_the_time_of_impact(restitution):
    w = _world(2, contacts="solid", restitution=restitution, robot=RobotParams(friction=0.0))
    w.reset(np.array([[[-3.0, R], [0.0, 0.0]]]), velocities=np.array([[[4.0, 0.0], [0.0, 0.0]]]))
    for _ in range(40):
        w.step(np.zeros((1, 2, 2)))
    n = np.array([np.sqrt(3.0) / 2.0, -0.5])  # centre line when they touch (offset r)
    v = np.array([4.0, 0.0])
    j = 0.5 * (1.0 + restitution) * (v @ n)
    np.testing.assert_allclose(w.velocities[0, 0], v - j * n, rtol=0.01, atol=0.01 * 4.0)
    np.testing.assert_allclose(w.velocities[0, 1], j * n, rtol=0.01, atol=0.01 * 4.0)


def test_a_loaded_pile_at_rest_reports_no_phantom_velocity():
    floor = ((-3.0, -1.0), (3.0, -1.0), (3.0, 0.0), (-3.0, 0.0))
    left = ((-4.0, -1.0), (-3.0, -1.0), (-3.0, 20.0), (-4.0, 20.0))
    right = ((3.0, -1.0), (4.0, -1.0), (4.0, 20.0), (3.0, 20.0))
    w = _world(9, contacts="solid", obstacles=(floor, left, right))
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(3) * 1.6 - 1.6, np.arange(3) * 1.6 + 1.0), -1).reshape(1, 9, 2)
    w.reset(grid + rng.uniform(-0.2, 0.2, (1, 9, 2)))
    u = np.zeros((1, 9, 2))
    u[..., 1] = -w.config.robot.max_force  # full thrust down: a loaded pile
    for _ in range(120):
        w.step(u)
    before = w.positions.copy()
    w.step(u)
    moved = np.linalg.norm(w.positions - before, axis=-1)[0]
    speed = np.linalg.norm(w.velocities, axis=-1)[0]
    rest = moved < 1e-3
    assert rest.sum() >= 6  # the pile has settled
    assert speed[rest].max() < 0.05 * w.config.robot.v_max  # and says so (issue 17: up to v_max)
    assert w.robot_penetration[0] <= 0.02 * 2 * R and w.obstacle_penetration[0] <= 0.01 * R


def test_contact_onsets_have_hysteresis_and_resting_contact_counts():
    from swarm_env.contacts import CONTACT_TOLERANCE, TOUCH_SLOP
    from swarm_env.metrics import MetricsTracker

    tracker = MetricsTracker(1, 2, horizon=10.0)
    band = 2 * R * (1 + CONTACT_TOLERANCE)
    key = np.array([1], dtype=np.int64)  # the pair (0, 1) of world 0
    none = np.zeros((1, 2), dtype=bool)
    # in, resting a hair apart (a flicker), in, out beyond the band, in: two contacts
    for d in (2 * R * 0.999, 2 * R * (1 + 10 * TOUCH_SLOP), 2 * R * 0.999, band * 1.01, 2 * R * 0.999):
        keys = key if d <= band else key[:0]
        tracker.observe_contacts(
            touching=np.full((1, 2), d <= band),
            obstacle_touching=none,
            robot_penetration=np.array([max(2 * R - d, 0.0)]),
            obstacle_penetration=np.zeros(1),
            dt=0.05,
            contact_keys=keys,
            contact_begins=np.array([d < 2 * R] * len(keys), dtype=bool),
            obstacle_band=none,
        )
    m = tracker.summary(0)
    assert m["contact_onsets"] == 2
    assert m["contact_time"] == pytest.approx(4 * 0.05)  # the step beyond the band is not contact


def test_resting_contact_within_the_band_counts_as_contact_time():
    from swarm_env import formation_v1

    env = formation_v1.parallel_env("convergence", num_robots=2, max_cycles=20, contacts="none")
    env.reset(seed=0, options={"positions": [[0.0, 0.0], [2 * R * (1 + 5e-4), 0.0]]})
    for _ in range(20):
        *_, infos = env.step({a: np.zeros(2) for a in env.agents})
    m = infos["robot_0"]["metrics"]
    assert m["contact_time"] == pytest.approx(20 * 0.05)
    assert m["contact_onsets"] == 0 and m["max_robot_penetration"] == 0.0  # resting from the start
