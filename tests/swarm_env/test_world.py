"""The batched world: dynamics and limits (eqs. 1-4, 42-44), target motion (section 3.3),
shape schedules (section 5.2), the deformable contour (eqs. 57-62), contacts and resets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_env import geometry, shapes
from swarm_env.controller import potential_field_force
from swarm_env.scenarios import make_scenario
from swarm_env.world import Channel, ContourController, RobotParams, TargetMotion, World, WorldConfig

SQUARE = shapes.make_shape("square", 30.0)


def config(**overrides) -> WorldConfig:
    base = dict(num_robots=3, shapes=((0.0, SQUARE),), num_contour_points=64)
    base.update(overrides)
    return WorldConfig(**base)


def world(num_worlds=1, positions=None, **overrides) -> World:
    w = World(config(**overrides), num_worlds)
    if positions is None:
        positions = np.zeros((num_worlds, w.num_robots, 2))
    w.reset(positions)
    return w


# ----------------------------------------------------------------------------- dynamics and limits


def test_speed_never_exceeds_v_max_under_huge_random_forces():
    rng = np.random.default_rng(0)
    robot = RobotParams(mass=3.0, friction=5.0, a_max=7.0, v_max=4.0)
    for substeps in (1, 3):
        w = world(3, num_robots=20, robot=robot, substeps=substeps)
        for _ in range(60):
            w.step(rng.normal(0, 1e6, (3, 20, 2)) * rng.random((3, 20, 1)) ** 4)
            assert np.all(np.linalg.norm(w.velocities, axis=-1) <= robot.v_max * (1 + 1e-12))


def test_applied_force_never_exceeds_m_a_max_and_keeps_direction():
    rng = np.random.default_rng(1)
    robot = RobotParams(mass=3.0, friction=5.0, a_max=7.0, v_max=1e9)  # speed limit out of the way
    w = world(2, num_robots=10, robot=robot, dt=0.05)
    for _ in range(30):
        u = rng.normal(0, 1e5, (2, 10, 2)) * rng.random((2, 10, 1)) ** 6
        v0 = w.velocities.copy()
        w.step(u)
        applied = robot.mass * (w.velocities - v0) / 0.05 + robot.friction * v0
        norm = np.linalg.norm(applied, axis=-1)
        assert np.all(norm <= robot.max_force * (1 + 1e-9))
        big = np.linalg.norm(u, axis=-1) > robot.max_force
        np.testing.assert_allclose(norm[big], robot.max_force, rtol=1e-9)
        cos = np.sum(applied * u, -1) / (norm * np.linalg.norm(u, axis=-1))
        np.testing.assert_allclose(cos[big], 1.0, rtol=1e-9)
        small = ~big
        np.testing.assert_allclose(applied[small], u[small], rtol=1e-9, atol=1e-9)


def test_free_robot_reaches_terminal_velocity_u_over_b():
    robot = RobotParams(mass=3.0, friction=5.0, a_max=7.0, v_max=4.0)
    w = world(1, num_robots=1, robot=robot, dt=0.05)
    u = np.array([[[6.0, -8.0]]])  # 10 N < m a_max = 21 N; u / b = 2 m/s < v_max
    decay = 1 - 0.05 * robot.friction / robot.mass
    for k in range(1, 401):
        w.step(u)
        if k in (1, 10, 50):  # the discrete response v_k = (u / b) (1 - decay^k), exactly
            np.testing.assert_allclose(w.velocities[0, 0], [1.2, -1.6] * np.array(1 - decay**k), rtol=1e-12)
    np.testing.assert_allclose(w.velocities[0, 0], [1.2, -1.6], rtol=1e-12)


def test_semi_implicit_euler_order():
    robot = RobotParams(mass=2.0, friction=0.5, a_max=100.0, v_max=100.0)
    p0, v0, u = np.array([1.0, -2.0]), np.array([0.3, 0.7]), np.array([4.0, -1.0])
    for substeps in (1, 4):
        w = World(config(num_robots=1, robot=robot, dt=0.1, substeps=substeps))
        w.reset(p0[None, None], v0[None, None])
        w.step(u[None, None])
        p, v, h = p0.copy(), v0.copy(), 0.1 / substeps
        for _ in range(substeps):
            v = v + h * (u - robot.friction * v) / robot.mass  # velocity first ...
            p = p + h * v  # ... then position with the new velocity
        np.testing.assert_allclose(w.velocities[0, 0], v, rtol=1e-14)
        np.testing.assert_allclose(w.positions[0, 0], p, rtol=1e-14)
        explicit = p0 + 0.1 * v0
        if substeps == 1:
            assert not np.allclose(w.positions[0, 0], explicit)


def test_speed_clip_applies_after_the_velocity_update():
    robot = RobotParams(mass=1.0, friction=0.0, a_max=1000.0, v_max=1.0)
    w = World(config(num_robots=1, robot=robot, dt=0.1))
    w.reset(np.zeros((1, 1, 2)), np.array([[[0.5, 0.0]]]))
    w.step(np.array([[[0.0, 100.0]]]))  # v = (0.5, 10) before the clip
    np.testing.assert_allclose(w.velocities[0, 0], np.array([0.5, 10.0]) / math.hypot(0.5, 10.0), rtol=1e-14)
    np.testing.assert_allclose(w.positions[0, 0], 0.1 * w.velocities[0, 0], rtol=1e-14)


# ----------------------------------------------------------------------------- contour controller


def closed_form_x1(t, lam, F_C):
    """Independent solution of x1'' + b_c x1' + lam x1 = F_C from rest: poles (-b_c +- 1) / 2."""
    b = math.sqrt(4 * lam + 1)
    s1, s2 = (-b + 1) / 2, (-b - 1) / 2
    x_inf = F_C / lam
    A = -x_inf * s2 / (s2 - s1)  # x1(0) = 0 and x1'(0) = 0
    B = x_inf * s1 / (s2 - s1)
    return x_inf + A * np.exp(s1 * t) + B * np.exp(s2 * t)


def rk4_x1(t_end, lam, F_C, h=1e-3):
    b = math.sqrt(4 * lam + 1)

    def f(x):
        return np.array([x[1], -lam * x[0] - b * x[1] + F_C])

    x = np.zeros(2)
    for _ in range(int(round(t_end / h))):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[0]


def settling_time(t, x, x_inf, band=0.02):
    outside = np.nonzero(np.abs(x - x_inf) > band * abs(x_inf))[0]
    return t[outside[-1] + 1]


def test_contour_controller_poles_settling_time_and_no_overshoot():
    ctl = ContourController(lambda_c=15.0)
    assert ctl.b_c == pytest.approx(7.8102, abs=1e-4)
    p1, p2 = ctl.poles
    assert p1 == pytest.approx(-3.405, abs=1e-3) and p2 == pytest.approx(-4.405, abs=1e-3)
    zeta = ctl.b_c / (2 * math.sqrt(15.0))
    assert zeta == pytest.approx(1.0083, abs=1e-4)  # over-damped
    t = np.linspace(0.0, 6.0, 600_001)
    F_C = 15.0 * (60.0 - 30.0) / 60.0
    x = ctl.step_response(t, F_C)
    x_inf = F_C / 15.0
    assert np.all(np.diff(x) >= -1e-15) and x.max() <= x_inf  # monotone: no overshoot
    ts = settling_time(t, x, x_inf)
    assert ts == pytest.approx(1.53, abs=0.01)
    # the paper's t_s = 8 / b_c is only an approximation: the response is not yet within 2% there
    assert 8 / ctl.b_c == pytest.approx(1.0243, abs=1e-4)
    assert abs(ctl.step_response(8 / ctl.b_c, F_C) - x_inf) > 0.05 * x_inf


@pytest.mark.parametrize("lam", [0.5, 15.0, 80.0])
def test_step_response_matches_independent_closed_form_and_rk4(lam):
    ctl = ContourController(lambda_c=lam)
    t = np.linspace(0, 4, 41)
    np.testing.assert_allclose(ctl.step_response(t, 3.0), closed_form_x1(t, lam, 3.0), rtol=1e-12, atol=1e-14)
    for t_end in (0.3, 1.0, 2.5):
        assert ctl.step_response(t_end, 3.0) == pytest.approx(rk4_x1(t_end, lam, 3.0), rel=1e-8)
    assert ctl.pressure(60.0, 30.0) == pytest.approx(lam * 0.5)  # eq. 58
    assert ctl.pressure(60.0, 70.0) == 0.0  # a channel wider than d exerts nothing


def test_discretized_controller_is_exact_at_the_samples():
    ctl = ContourController(15.0)
    Phi, Gamma = ctl.discretize(0.05)
    x = np.zeros(2)
    for k in range(1, 100):
        x = Phi @ x + Gamma * 7.5
        assert x[0] == pytest.approx(closed_form_x1(0.05 * k, 15.0, 7.5), rel=1e-12, abs=1e-15)


def channel_world(speed=0.0, **overrides):
    """A square R = 30 (d = 60) sitting in (or driving through) a 30 m channel from t = 0."""
    ch = Channel(center=(0.0, 0.0), width=30.0, length=40.0, trigger_margin=10.0)
    motion = TargetMotion(speed=speed)
    return world(1, num_robots=1, channel=ch, motion=motion, num_contour_points=128, **overrides)


def test_world_compression_follows_eq60_settles_at_wc_over_d_and_preserves_area():
    w = channel_world()
    assert 2 * w.radius[0] == pytest.approx(60.0)  # d = 2R
    area0 = geometry.polygon_area(SQUARE)
    ctl = w.config.contour
    for k in range(1, 301):
        w.step(np.zeros((1, 1, 2)))
        a = w.compression[0]
        assert a == pytest.approx(1.0 - ctl.step_response(0.05 * k, 7.5), rel=1e-12)
        verts = w.contour_vertices[0]
        assert geometry.polygon_area(verts) == pytest.approx(area0, rel=1e-12)
        assert w.contour_weights[0].sum() == pytest.approx(geometry.perimeter(verts), rel=1e-12)
    assert w.pressure[0] == pytest.approx(7.5)
    assert w.compression[0] == pytest.approx(30.0 / 60.0, rel=1e-9)  # a = w_c / d
    width = np.ptp(w.contour_vertices[0, :, 0])  # x' is across the channel (theta = 0)
    assert width == pytest.approx(np.ptp(SQUARE[:, 0]) * 0.5, rel=1e-9)
    assert np.ptp(w.contour_vertices[0, :, 1]) == pytest.approx(np.ptp(SQUARE[:, 1]) * 2.0, rel=1e-9)


def test_contour_relaxes_back_to_a_equals_one_after_the_channel():
    w = channel_world(speed=10.0)  # F_C acts while |along| <= 20 + 30 + 10, i.e. until t = 6 s
    lowest, area0 = 1.0, geometry.polygon_area(SQUARE)
    for _ in range(int(16 / 0.05)):
        w.step(np.zeros((1, 1, 2)))
        lowest = min(lowest, w.compression[0])
        # Theorem 6: a b = 1 keeps the area, to rounding, at every step
        assert geometry.polygon_area(w.contour_vertices[0]) == pytest.approx(area0, rel=1e-12)
    assert lowest < 0.55
    assert w.pressure[0] == 0.0
    assert w.compression[0] == pytest.approx(1.0, abs=1e-4)


def test_disabled_controller_keeps_the_contour_rigid():
    w = channel_world(contour=ContourController(15.0, enabled=False))
    for _ in range(50):
        w.step(np.zeros((1, 1, 2)))
    assert w.compression[0] == 1.0 and w.pressure[0] == 0.0


def test_channel_scenario_compresses_the_contour_under_the_controller():
    sc = make_scenario("channel")
    w = World(sc.world_config(), 1)
    rng = np.random.default_rng(0)
    w.reset(sc.initial_positions(rng, w.contour_vertices[0])[None])
    assert w.inside.all()
    a_hist, area0 = [], geometry.polygon_area(w.contour_vertices[0])
    for _ in range(720):  # 36 s: the enclosing circle reaches the trigger zone at about 30 s
        w.step(potential_field_force(w, sc.params, sc.variants))
        a = w.compression[0]
        assert geometry.polygon_area(w.contour_vertices[0]) == pytest.approx(area0, rel=1e-12)  # a b = 1
        a_hist.append(a)
        assert np.all(np.isfinite(w.positions))
    a_hist = np.array(a_hist)
    assert np.all(a_hist[:500] == 1.0)  # F_C = 0 before the channel
    assert a_hist[-1] < 0.8
    assert np.all(np.diff(a_hist) <= 1e-15)  # monotone compression, no overshoot


# ----------------------------------------------------------------------------- target motion


def run_pose(motion, steps, dt=0.05):
    w = world(1, num_robots=1, motion=motion, dt=dt)
    for _ in range(steps):
        w.step(np.zeros((1, 1, 2)))
    return w


def test_static_target_never_moves():
    w0 = world(1, num_robots=1, motion=TargetMotion(origin=(5.0, -3.0), heading=0.4))
    pts0 = w0.contour_points.copy()
    w = run_pose(TargetMotion(origin=(5.0, -3.0), heading=0.4), 40)
    np.testing.assert_array_equal(w.contour_points, pts0)
    np.testing.assert_array_equal(w.origin[0], [5.0, -3.0])
    assert w.theta[0] == 0.4 and np.all(w.target_velocity == 0)
    assert TargetMotion().is_static and not TargetMotion(speed=1.0).is_static


def test_constant_velocity_target_heads_along_its_velocity():
    v = np.array([3.0, -4.0])
    motion = TargetMotion.constant_velocity((1.0, 2.0), v)
    w = run_pose(motion, 40)
    t = w.time[0]
    assert t == pytest.approx(2.0)
    np.testing.assert_allclose(w.origin[0], np.array([1.0, 2.0]) + v * t, rtol=1e-12)
    np.testing.assert_allclose(w.target_velocity[0], v, rtol=1e-12)
    R = geometry.rotation_matrix(w.theta[0])
    np.testing.assert_allclose(R @ [0.0, 1.0], v / 5.0, atol=1e-12)  # y' along the velocity
    # the contour moved rigidly with the frame
    z0, _ = geometry.sample_contour(SQUARE, 64)
    np.testing.assert_allclose(w.contour_points[0], z0 @ R.T + w.origin[0], atol=1e-10)


def test_turning_target_follows_the_unicycle():
    motion = TargetMotion(origin=(2.0, 1.0), speed=1.5, heading=0.3, turn_rate=0.2)
    # independent check: integrate x' = -v sin(theta), y' = v cos(theta), theta = theta0 + w t
    h, T = 1e-4, 7.0
    t = np.arange(0.0, T, h) + h / 2  # midpoint rule
    th = 0.3 + 0.2 * t
    numeric = np.array([2.0, 1.0]) + h * 1.5 * np.array([-np.sin(th).sum(), np.cos(th).sum()])
    origin, theta, vel = motion.pose(np.array([T]))
    np.testing.assert_allclose(origin[0], numeric, atol=1e-6)
    assert theta[0] == pytest.approx(0.3 + 0.2 * T)
    np.testing.assert_allclose(vel[0], 1.5 * np.array([-math.sin(0.3 + 1.4), math.cos(0.3 + 1.4)]))
    # a full circle of radius v / w returns to the start
    back, _, _ = motion.pose(np.array([2 * math.pi / 0.2]))
    np.testing.assert_allclose(back[0], [2.0, 1.0], atol=1e-9)
    w = run_pose(motion, 140)  # through the world: the same pose at t = 7
    np.testing.assert_allclose(w.origin[0], origin[0], rtol=1e-9)


def test_waypoint_target():
    motion = TargetMotion(origin=(0.0, 0.0), speed=2.0, waypoints=((10.0, 0.0), (10.0, 10.0)))
    o, th, v = motion.pose(np.array([2.5, 7.5, 100.0]))
    np.testing.assert_allclose(o, [[5.0, 0.0], [10.0, 5.0], [10.0, 10.0]], atol=1e-12)
    y_axis = np.stack([-np.sin(th), np.cos(th)], -1)
    np.testing.assert_allclose(y_axis[:2], [[1.0, 0.0], [0.0, 1.0]], atol=1e-12)  # along each segment
    np.testing.assert_allclose(v, [[2.0, 0.0], [0.0, 2.0], [0.0, 0.0]], atol=1e-12)  # stops at the end
    w = run_pose(motion, 50)
    np.testing.assert_allclose(w.origin[0], [5.0, 0.0], atol=1e-9)


def test_shape_schedule_switches_at_the_given_times():
    tri, pent, sq = (shapes.make_shape(name, 20.0) for name in ("triangle", "pentagon", "square"))
    cfg = config(num_robots=1, shapes=((0.0, tri), (1.0, pent), (2.0, sq)), dt=0.1, num_contour_points=50)
    w = World(cfg)
    w.reset(np.zeros((1, 1, 2)))
    samples = [geometry.sample_contour(v, 50)[0] for v in (tri, pent, sq)]
    seen = []
    for _ in range(25):
        seen.append((round(w.time[0], 6), int(w.shape_index[0])))
        s = int(w.shape_index[0])
        np.testing.assert_allclose(w.contour_points[0], samples[s], atol=1e-12)
        assert 2 * w.radius[0] == pytest.approx(40.0)
        w.step(np.zeros((1, 1, 2)))
    index_at = dict(seen)
    assert index_at[0.9] == 0 and index_at[1.0] == 1  # ten steps of 0.1 s are 1.0 s
    assert index_at[1.9] == 1 and index_at[2.0] == 2
    assert index_at[2.4] == 2


def test_obstacle_contact_detects_inside_and_near():
    rect = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    pos = np.array([[[5.0, 5.0], [10.3, 5.0], [12.0, 5.0], [-0.4, -0.4], [5.0, -0.49]]])
    w = world(1, positions=pos, num_robots=5, obstacles=(rect,), robot=RobotParams(body_radius=0.5))
    np.testing.assert_array_equal(w.obstacle_contact()[0], [True, True, False, False, True])
    assert not world(1, num_robots=5, positions=pos).obstacle_contact().any()  # no obstacles
    # channel walls are obstacles too
    ch = Channel(center=(0.0, 0.0), width=30.0, length=40.0, wall_thickness=5.0)
    wc = world(1, positions=np.array([[[17.0, 0.0], [0.0, 0.0]]]), num_robots=2, channel=ch)
    np.testing.assert_array_equal(wc.obstacle_contact()[0], [True, False])
    assert len(wc.obstacle_polygons) == 2 and wc.obstacle_weights.sum() == pytest.approx(2 * 2 * (40 + 5))


def test_reset_of_a_subset_leaves_the_other_worlds_untouched():
    rng = np.random.default_rng(3)
    ch = Channel(center=(0.0, 0.0), width=30.0, length=40.0)
    w = World(config(num_robots=4, channel=ch, motion=TargetMotion(speed=1.0)), 4)
    w.reset(rng.normal(0, 5, (4, 4, 2)))
    for _ in range(10):
        w.step(rng.normal(0, 10, (4, 4, 2)))
    names = ("positions", "velocities", "time", "deformation", "origin", "theta", "contour_points", "inside")
    before = {n: getattr(w, n).copy() for n in names}
    new = rng.normal(0, 5, (2, 4, 2))
    w.reset(new, worlds=np.array([1, 3]))
    for n in names:
        np.testing.assert_array_equal(getattr(w, n)[[0, 2]], before[n][[0, 2]], err_msg=n)
    np.testing.assert_array_equal(w.positions[[1, 3]], new)
    assert np.all(w.velocities[[1, 3]] == 0) and np.all(w.time[[1, 3]] == 0)
    assert np.all(w.deformation[[1, 3]] == 0) and np.all(w.pressure[[1, 3]] == 0)
    assert np.all(w.deformation[[0, 2]] != 0)
    fresh = World(w.config, 1)
    fresh.reset(new[:1])
    np.testing.assert_array_equal(w.contour_points[1], fresh.contour_points[0])
    np.testing.assert_array_equal(w.inside[1], fresh.inside[0])


def test_batched_worlds_equal_separate_worlds_bit_for_bit():
    sc = make_scenario("moving", num_robots=6, num_contour_points=96)
    rng = np.random.default_rng(5)
    E = 3
    starts = rng.normal(0, 30, (E, 6, 2))
    batch = World(sc.world_config(), E)
    batch.reset(starts)
    singles = [World(sc.world_config(), 1) for _ in range(E)]
    for e, s in enumerate(singles):
        s.reset(starts[e : e + 1])
    for _ in range(15):
        batch.step(potential_field_force(batch, sc.params, sc.variants))
        for s in singles:
            s.step(potential_field_force(s, sc.params, sc.variants))
    for e, s in enumerate(singles):
        assert np.array_equal(batch.positions[e], s.positions[0])
        assert np.array_equal(batch.velocities[e], s.velocities[0])
        assert np.array_equal(batch.contour_points[e], s.contour_points[0])


# ----------------------------------------------------------------------------- bad input


def test_bad_step_and_reset_inputs_raise():
    w = world(2, num_robots=3)
    with pytest.raises(ValueError, match="shape"):
        w.step(np.zeros((2, 4, 2)))
    with pytest.raises(ValueError, match="shape"):
        w.step(np.zeros((3, 2)))
    u = np.zeros((2, 3, 2))
    u[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        w.step(u)
    u[1, 2, 0] = np.inf
    with pytest.raises(ValueError, match="NaN or infinite"):
        w.step(u)
    with pytest.raises(ValueError, match="reset positions"):
        w.reset(np.zeros((1, 3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        w.reset(np.full((2, 3, 2), np.nan))
    with pytest.raises(ValueError, match="velocities"):
        w.reset(np.zeros((2, 3, 2)), np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="num_worlds"):
        World(config(), 0)


@pytest.mark.parametrize(
    "factory, match",
    [
        (lambda: config(num_robots=0), "num_robots"),
        (lambda: config(dt=0.0), "dt"),
        (lambda: config(substeps=0), "substeps"),
        (lambda: config(num_contour_points=2), "num_contour_points"),
        (lambda: config(shapes=((1.0, SQUARE),)), "starts at 0"),
        (lambda: config(shapes=((0.0, SQUARE), (5.0, SQUARE), (5.0, SQUARE))), "increase"),
        (lambda: RobotParams(mass=0.0), "mass"),
        (lambda: RobotParams(v_max=float("nan")), "v_max"),
        (lambda: RobotParams(friction=-1.0), "friction"),
        (lambda: TargetMotion(speed=-1.0), "speed"),
        (lambda: TargetMotion(heading=float("inf")), "finite"),
        (lambda: Channel(width=0.0), "width"),
        (lambda: ContourController(lambda_c=0.0), "lambda_c"),
        (lambda: World(config(shapes=((0.0, [[0, 0], [1, 1], [1, 0], [0, 1]]),))), "not simple"),
    ],
)
def test_invalid_configuration_raises(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()
