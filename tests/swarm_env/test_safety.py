"""The safety filter (swarm_env.safety): cases with known answers, through the public API."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.core import SwarmCore, make_config
from swarm_env.forces import limit_norm
from swarm_env.metrics import FILTER_METRICS, METRIC_NAMES
from swarm_env.safety import DEFAULT_MARGIN, SafetyFilter
from swarm_env.safety_wrapper import SafetyFilterWrapper
from swarm_env.vector import SwarmVectorEnv


def _core(scenario: str, num_worlds: int = 1, **options) -> SwarmCore:
    core = SwarmCore(make_config(scenario, **options), num_worlds)
    core.reset(seeds=list(range(num_worlds)))
    return core


def _gap(core: SwarmCore) -> float:
    """The smallest body-to-body gap of world 0 (centre distance - collision distance)."""
    p = core.world.positions[0]
    d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.diag(np.full(len(p), np.inf))
    return float(d.min() - core.collision_distance)


@pytest.mark.parametrize("margin", [DEFAULT_MARGIN, 1.0])
def test_head_on_pair_at_full_thrust_keeps_the_margin(margin):
    # point masses (contacts "none"): without the filter they pass through each other
    core = _core("convergence", num_robots=2, safety_filter=True, safety_margin=margin)
    core.set_state(np.array([[[-4.9, 50.0], [4.9, 50.0]]]), np.array([[[4.0, 0.0], [-4.0, 0.0]]]))
    push = np.array([[[1.0, 0.0], [-1.0, 0.0]]])
    gaps = []
    for _ in range(120):
        core.step(push)
        gaps.append(_gap(core))
    assert min(gaps) >= margin
    assert gaps[-1] <= margin + 0.1  # it stops at the margin, not before it
    m = core.metrics.summary(0)
    assert m["collisions"] == 0 and m["contact_time"] == 0.0
    assert 0.5 < m["filter_intervention_rate"] <= 1.0 and m["filter_mean_correction"] > 0.5


def test_head_on_pair_without_the_filter_collides():
    core = _core("convergence", num_robots=2)
    core.set_state(np.array([[[-4.9, 50.0], [4.9, 50.0]]]), np.array([[[4.0, 0.0], [-4.0, 0.0]]]))
    for _ in range(30):
        core.step(np.array([[[1.0, 0.0], [-1.0, 0.0]]]))
    assert core.metrics.summary(0)["collisions"] >= 1


@pytest.mark.parametrize("margin", [0.0, DEFAULT_MARGIN, 1.0])
def test_robot_driven_into_a_wall_stops_at_the_margin(margin):
    # the "obstacles" wall [-45, 45] x [30, 40]; three robots at full speed into it, one at its end
    core = _core("obstacles", num_robots=3, safety_filter=True, safety_margin=margin)
    core.set_state(np.array([[[-10.0, 20.0], [0.0, 22.0], [44.8, 25.0]]]), np.array([[[0, 4.0]] * 3]))
    r = core.scenario.robot.body_radius
    gaps = []
    for _ in range(150):
        core.step(np.array([[[0.0, 1.0], [0.3, 1.0], [-0.5, 1.0]]]))
        gaps.append((30.0 - core.world.positions[0, :, 1]).min() - r)
    assert min(gaps) >= margin
    assert gaps[-1] <= margin + 0.05
    assert core.metrics.summary(0)["obstacle_contacts"] == 0


def _sparse_formation(**options) -> SwarmCore:
    """16 robots 12 m apart inside the convergence square, sensed by each other (R_obs = 20 m)."""
    core = _core("convergence", num_robots=16, shape="square", residual=True, sensing_radius=20.0, **options)
    grid = np.array(list(itertools.product(range(4), range(4))), dtype=float) * 12.0 - 18.0
    core.set_state(grid[None])
    return core


def test_a_safe_action_is_unchanged_bit_for_bit():
    filtered, plain = _sparse_formation(safety_filter=True), _sparse_formation()
    zero = np.zeros((1, 16, 2))
    for _ in range(200):  # the controller (zero correction) spreading the formation
        _, _, _, _, info_f = filtered.step(zero)
        _, _, _, _, info_p = plain.step(zero)
        np.testing.assert_array_equal(info_f["applied_force"], info_p["applied_force"])
    np.testing.assert_array_equal(filtered.world.positions, plain.world.positions)
    m = filtered.metrics.summary(0)
    assert m["filter_intervention_rate"] == 0.0 and m["filter_mean_correction"] == 0.0
    assert m["filter_infeasible_rate"] == 0.0
    assert not set(FILTER_METRICS) & set(plain.metrics.summary(0))  # off: no filter metrics


@pytest.mark.parametrize("scenario", ["bench_crowd", "obstacles"])
def test_option_off_is_a_no_op(scenario):
    rng = np.random.default_rng(3)
    default, off = _core(scenario, 2), _core(scenario, 2, safety_filter=False)
    assert off.safety_filter is None and off.config == default.config
    for _ in range(15):
        a = rng.uniform(-1, 1, (2, default.num_robots, 2))
        out_d, out_o = default.step(a), off.step(a)
        for x, y in zip(out_d[:4], out_o[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    u = rng.normal(size=(2, default.num_robots, 2))
    assert off.filter_force(u) is u
    assert set(off.metrics.summary(0)) == set(METRIC_NAMES)


def test_infeasible_pair_inside_the_margin_gets_the_least_violating_force():
    # closing at 8 m/s with 0.3 m between the bodies: no force within m a_max can keep the margin
    f = SafetyFilter(mass=3.0, friction=5.0, a_max=7.0, collision_distance=1.0, body_radius=0.5,
                     obstacles=[], sensing_radius=10.0, margin=0.25)  # fmt: skip
    pos = np.array([[[0.0, 0.0], [1.3, 0.0]]])
    vel = np.array([[[4.0, 0.0], [-4.0, 0.0]]])
    force = np.array([[[21.0, 0.0], [-21.0, 0.0]]])
    out, stats = f.filter(pos, vel, force)
    assert stats.infeasible.all() and stats.changed.all()
    np.testing.assert_allclose(out[0], [[-21.0, 0.0], [21.0, 0.0]], atol=1e-6)  # full brake, apart
    np.testing.assert_allclose(stats.correction, 2.0, atol=1e-6)


def test_the_closed_form_is_the_nearest_feasible_force():
    # a robot with neighbours on three sides: compare with a fine search over the actuator disc
    f = SafetyFilter(mass=3.0, friction=5.0, a_max=7.0, collision_distance=1.0, body_radius=0.5,
                     obstacles=[], sensing_radius=10.0, margin=0.25)  # fmt: skip
    rng = np.random.default_rng(0)
    xs = np.linspace(-21.0, 21.0, 421)  # 0.1 N apart
    grid = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    grid = grid[(grid * grid).sum(-1) <= 21.0**2]
    checked = 0
    for _ in range(20):
        angle, dist = rng.uniform(0, 2 * np.pi, 3), rng.uniform(1.6, 3.0, 3)
        around = np.stack([np.cos(angle), np.sin(angle)], -1) * dist[:, None]
        pos = np.concatenate([[[0.0, 0.0]], around])[None]
        vel = np.concatenate([rng.uniform(-3, 3, (1, 2)), -around * rng.uniform(0, 1, (3, 1))])[None]
        force = limit_norm(rng.uniform(-21, 21, (1, 4, 2)), 21.0)  # within the actuator limit
        out, stats = f.filter(pos, vel, force)
        robot, g, c = f.constraints(pos, vel)
        mine = robot == 0
        ok = ((grid @ g[mine].T) >= c[mine]).all(-1)
        if stats.infeasible[0, 0] or not ok.any():
            continue
        best = np.min(np.linalg.norm(grid[ok] - force[0, 0], axis=-1))
        mine_dist = np.linalg.norm(out[0, 0] - force[0, 0])
        assert mine_dist <= best + 1e-9 and (out[0, 0] @ g[mine].T >= c[mine] - 1e-6).all()
        assert mine_dist >= best - 0.25  # a few grid spacings (a corner of the feasible set)
        checked += mine_dist > 0
    assert checked >= 5  # the cases did constrain the robot


@pytest.mark.parametrize(
    ("options", "error"),
    [
        ({"safety_filter": "yes"}, TypeError),
        ({"safety_filter": True, "safety_margin": -0.1}, ValueError),
        ({"safety_filter": True, "safety_margin": float("nan")}, ValueError),
        ({"safety_filter": True, "safety_gain": 0.0}, ValueError),
        ({"safety_filter": True, "safety_gain": "2"}, TypeError),
        ({"safety_margin": 0.5}, ValueError),  # would do nothing
        ({"safety_filter": False, "safety_gain": 1.0}, ValueError),
        ({"safety_filter": True, "safety_gain": 100.0}, ValueError),  # gain * dt = 5
        ({"safety_filter": True, "safety_margin": 20.0}, ValueError),  # beyond the sensing radius
        ({"safety_fliter": True}, ValueError),
    ],
)
def test_bad_options_raise_naming_the_value(options, error):
    with pytest.raises(error, match="safety_"):
        formation_v1.parallel_env("convergence", num_robots=2, **options)


def test_every_front_end_filters():
    venv = SwarmVectorEnv(num_worlds=2, scenario="convergence", seed=0, num_robots=2, safety_filter=True)
    venv.reset()
    venv.core.set_state(np.tile([[[-4.9, 50.0], [4.9, 50.0]]], (2, 1, 1)))
    for _ in range(60):
        venv.step(np.tile([[[1.0, 0.0], [-1.0, 0.0]]], (2, 1, 1)))
    assert set(FILTER_METRICS) <= set(venv.metrics(1))
    assert venv.metrics(1)["filter_intervention_rate"] > 0 and venv.metrics(1)["collisions"] == 0
    env = formation_v1.parallel_env("convergence", num_robots=2, safety_filter=True, max_cycles=3)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert set(FILTER_METRICS) <= set(infos["robot_0"]["metrics"])


def test_the_wrapper_filters_like_the_option():
    start = {"positions": np.array([[-4.9, 50.0], [4.9, 50.0], [0.0, 58.0]])}
    wrapped = SafetyFilterWrapper(formation_v1.parallel_env("convergence", num_robots=3))
    inside = formation_v1.parallel_env("convergence", num_robots=3, safety_filter=True)
    wrapped.reset(seed=0, options=start)
    inside.reset(seed=0, options=start)
    push = {
        "robot_0": np.array([1.0, 0.0]),
        "robot_1": np.array([-1.0, 0.0]),
        "robot_2": np.array([0.0, -1.0]),
    }
    for _ in range(80):
        wrapped.step(push)
        inside.step(push)
    np.testing.assert_allclose(wrapped.unwrapped.positions, inside.unwrapped.positions, atol=1e-9)
    ours = inside.unwrapped.metrics()
    for k, v in wrapped.filter_metrics().items():
        assert v == pytest.approx(ours[k], abs=1e-9)
    with pytest.raises(ValueError, match="residual"):
        SafetyFilterWrapper(formation_v1.parallel_env("convergence", num_robots=2, residual=True))
    with pytest.raises(ValueError, match="already"):
        SafetyFilterWrapper(inside)


def test_dense_and_cell_list_pairs_give_the_same_constraints():
    from swarm_env.neighbours import PairView

    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 60, (1, 300, 2))
    vel = rng.uniform(-4, 4, (1, 300, 2))
    f = SafetyFilter(mass=3.0, friction=5.0, a_max=7.0, collision_distance=1.0, body_radius=0.5,
                     obstacles=[np.array([[20.0, 20.0], [30.0, 20.0], [30.0, 30.0], [20.0, 30.0]])],
                     sensing_radius=5.0)  # fmt: skip
    out = [f.constraints(pos, vel, PairView(pos, 1.0, 5.0, 0, method=m)) for m in ("dense", "cells")]
    for x, y in zip(*out, strict=True):
        np.testing.assert_array_equal(x, y)
    assert len(out[0][0]) > 0
