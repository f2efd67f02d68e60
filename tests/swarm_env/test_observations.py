"""Observations: the named layout, bounds over long random runs, hand-checked entries."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.catalogue import scenario_names
from swarm_env.core import SwarmCore, make_config
from swarm_env.observations import ObservationConfig, ObservationLayout, _nearest_k, squash


def _run_random(env, steps, seed=0):
    """Step with random actions for ``steps`` steps (resetting at episode end); yield obs."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    yield obs
    for _ in range(steps):
        if not env.agents:
            obs, _ = env.reset()
            yield obs
        actions = {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents}
        obs, *_ = env.step(actions)
        yield obs


def _assert_in_space(env, obs_dict):
    space = env.observation_space(env.possible_agents[0])
    for agent, o in obs_dict.items():
        assert space.contains(o), (agent, o.dtype, o.shape, o.min(), o.max())
        assert np.all(np.isfinite(o))


@pytest.mark.parametrize("scenario", scenario_names())
def test_observations_stay_in_space_default_robot_count(scenario):
    # 1,000 robots x 500 steps take 30 s: just above the dense switch (the cell-list path), K = 256
    size = {"num_robots": 270, "num_contour_points": 256} if scenario == "swarm" else {}
    env = formation_v1.parallel_env(scenario, max_cycles=250, **size)  # two episodes in 500 steps
    for obs in _run_random(env, 500):
        _assert_in_space(env, obs)


@pytest.mark.parametrize(
    "overrides",
    [
        {"num_robots": 2},  # fewer neighbours than slots: zero padding
        {"num_robots": 5, "num_neighbours": 0, "num_obstacle_points": 0},
        {"num_robots": 5, "sensing_radius": 1000.0, "distance_scale": 1.0},  # saturating scales
        {"num_robots": 4, "residual": True, "residual_scale": 1.0, "num_neighbours": 10},
    ],
)
@pytest.mark.parametrize("scenario", ["convergence", "obstacles_field", "channel"])
def test_observations_stay_in_space_small_variants(scenario, overrides):
    env = formation_v1.parallel_env(scenario, max_cycles=100, **overrides)
    layout = env.unwrapped.observation_layout
    assert env.observation_space("robot_0").shape == (layout.size,)
    for obs in _run_random(env, 300, seed=1):
        _assert_in_space(env, obs)


def test_layout_slices_are_contiguous_and_named():
    layout = ObservationLayout(6, 4)
    assert layout.size == 12 + 5 * 6 + 3 * 4 == 54
    stops = [0]
    for name, start, stop in layout.table():
        assert start == stops[-1] and stop > start, name
        assert getattr(layout, name) == slice(start, stop)
        stops.append(stop)
    assert stops[-1] == layout.size
    assert layout.neighbours.stop - layout.neighbours.start == 30
    with pytest.raises(AttributeError, match="no observation slice"):
        _ = layout.lidar
    empty = ObservationLayout(0, 0)
    assert empty.size == 12 and empty.neighbours == slice(10, 10)


def test_observation_config_validates():
    with pytest.raises(ValueError, match="num_neighbours"):
        ObservationConfig(num_neighbours=-1)
    with pytest.raises(ValueError, match="sensing_radius"):
        ObservationConfig(sensing_radius=0.0)


def test_squash_keeps_direction_and_bounds():
    v = np.array([[3.0, 4.0], [0.0, 0.0], [-1e9, 0.0], [1e-6, 0.0]])
    s = squash(v, 5.0)
    assert np.allclose(s[0], np.array([0.6, 0.8]) * np.tanh(1.0))
    assert np.array_equal(s[1], [0.0, 0.0])
    assert np.allclose(s[2], [-1.0, 0.0])
    assert np.allclose(s[3], [2e-7, 0.0])
    assert np.all(
        np.linalg.norm(squash(np.random.default_rng(0).normal(0, 100, (50, 2)), 1.0), axis=1) <= 1 + 1e-12
    )


def test_nearest_k_sorted_masked_and_padded():
    d = np.array([[[5.0, 1.0, np.inf, 3.0]]])
    idx, valid = _nearest_k(d, 3, radius=4.0)
    assert idx.tolist() == [[[1, 3, 0]]] and valid.tolist() == [[[True, True, False]]]
    idx, valid = _nearest_k(d, 6, radius=10.0)  # more slots than entries
    assert idx.shape == (1, 1, 6) and valid.tolist() == [[[True, True, True, False, False, False]]]
    # long rows take the partition path; the result is the same as a full sort
    rng = np.random.default_rng(0)
    long = rng.uniform(0, 100, (3, 4, 500))
    idx, valid = _nearest_k(long, 4, radius=50.0)
    assert np.array_equal(idx, np.argsort(long, axis=-1)[..., :4])
    assert np.array_equal(valid, np.sort(long, axis=-1)[..., :4] <= 50.0)


def _core(scenario="convergence", **overrides):
    return SwarmCore(make_config(scenario, **overrides))


def test_hand_built_observation_entries():
    core = _core("convergence", num_robots=4, num_neighbours=2)
    L, R, v_max, D = core.layout, core.config.sensing_radius, core.scenario.robot.v_max, core.scenario.radius
    # the square of circumradius 100 centred at 0: robot 0 at the centre, 1 and 2 near it, 3 far out
    pos = np.array([[[0.0, 0.0], [3.0, 4.0], [-6.0, 0.0], [0.0, -300.0]]])
    vel = np.array([[[1.0, 2.0], [0.0, 0.0], [2.0, 2.0], [0.0, 4.0]]])
    obs = core.set_state(pos, vel)[0].astype(np.float64)
    f32 = lambda x: np.float32(x)  # noqa: E731 - observations are float32
    assert np.array_equal(obs[0, L.velocity], [f32(1 / v_max), f32(2 / v_max)])
    assert obs[0, L.inside][0] == 1.0 and obs[3, L.inside][0] == 0.0
    assert obs[0, L.signed_distance][0] < 0 < obs[3, L.signed_distance][0]
    # the square's half-width is 100 / sqrt(2); robot 3 is 300 - 70.7 m below its lower edge
    half = 100.0 / np.sqrt(2.0)
    assert obs[3, L.signed_distance][0] == pytest.approx(np.tanh((300.0 - half) / D), rel=1e-6)
    assert np.allclose(obs[3, L.to_contour], [0.0, np.tanh((300 - half) / D)], atol=1e-6)
    assert np.allclose(obs[3, L.to_centre], [0.0, np.tanh(300.0 / D)], atol=1e-6)
    assert np.array_equal(obs[0, L.target_velocity], [0.0, 0.0])  # static target
    # neighbours of robot 0: robot 1 (5 m) then robot 2 (6 m), both within R_s = 10 m
    nb = obs[0, L.neighbours].reshape(2, 5)
    assert np.allclose(nb[0], [3 / R, 4 / R, -1 / (2 * v_max), -2 / (2 * v_max), 1.0], atol=1e-7)
    assert np.allclose(nb[1], [-6 / R, 0.0, 1 / (2 * v_max), 0.0, 1.0], atol=1e-7)
    # robot 3 has nobody within R_s: zero-padded, mask 0
    assert np.array_equal(obs[3, L.neighbours], np.zeros(10))
    # no obstacles in this scenario
    assert np.array_equal(obs[:, L.obstacles], np.zeros((4, 12)))
    # the controller slice is the controller's action, rounded to float32
    assert np.array_equal(obs[:, L.controller], core.controller_actions()[0].astype(np.float32))
    assert np.all(np.abs(obs) <= 1.0)


def test_hand_built_obstacle_points():
    core = _core("obstacles", num_robots=2, num_obstacle_points=3)
    L, R = core.layout, core.config.sensing_radius
    # the wall spans y in [30, 40]; robot 0 stands 2 m below its bottom edge, robot 1 far away
    pos = np.array([[[0.0, 28.0], [0.0, -50.0]]])
    obs = core.set_state(pos)[0]
    block = obs[0, L.obstacles].reshape(3, 3)
    assert np.all(block[:, 2] == 1.0)
    d = np.linalg.norm(block[:, :2] * R, axis=1)
    assert np.all(np.diff(d) >= 0) and d[0] == pytest.approx(2.0, abs=0.3)
    assert np.all(block[:, 1] > 0)  # the wall is above
    assert np.array_equal(obs[1, L.obstacles], np.zeros(9))


def test_observation_is_fresh_array_each_step():
    env = formation_v1.parallel_env("transition", num_robots=3, max_cycles=5)
    obs0, _ = env.reset(seed=0)
    keep = {a: o.copy() for a, o in obs0.items()}
    env.step({a: np.ones(2, dtype=np.float32) for a in env.agents})
    for a in keep:
        assert np.array_equal(obs0[a], keep[a])


def test_observe_reads_one_step_view_and_checks_its_pairs():
    from swarm_env.observations import observe

    core = SwarmCore(make_config("convergence", num_robots=5, num_neighbours=3))
    core.reset(seeds=[0])
    core.step(np.full((1, 5, 2), 0.5))  # moving robots: every slice is non-trivial
    obs = core.observations()
    again = observe(core.view, core.layout, core.config.sensing_radius, core.scenario.robot.v_max)
    np.testing.assert_array_equal(again, obs)  # the built-in layout, from the view alone
    with pytest.raises(ValueError, match="the pairs hold 3 neighbours, the layout 4"):
        observe(core.view, ObservationLayout(4, 4), core.config.sensing_radius, core.scenario.robot.v_max)


def test_observe_controller_false_zeroes_only_the_controller_slice():
    """ppo_blind's option: the controller's force is gone from the observation, nothing else is."""
    from swarm_env.vector import SwarmVectorEnv

    seen = SwarmVectorEnv(2, "convergence", seed=3, num_robots=5)
    blind = SwarmVectorEnv(2, "convergence", seed=3, num_robots=5, observe_controller=False)
    a, b = seen.reset(), blind.reset()
    c = seen.core.layout.controller
    assert np.abs(a[..., c]).max() > 0.1  # the robots start far outside: the controller pushes
    assert np.all(b[..., c] == 0.0)
    rest = np.ones(a.shape[-1], dtype=bool)
    rest[c] = False
    assert np.array_equal(a[..., rest], b[..., rest])
    with pytest.raises(TypeError, match="observe_controller"):
        SwarmVectorEnv(1, "convergence", observe_controller="no")
