"""Reward terms on hand-built states, weight overrides, and the residual's zero-action parity
with the paper's controller."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import contacts, formation_v1
from swarm_env.controller import potential_field_force
from swarm_env.core import SwarmCore, make_config
from swarm_env.rewards import RewardWeights, reward_terms, total_reward
from swarm_env.world import World

HALF = 100.0 / np.sqrt(2.0)  # half-width of the convergence square (circumradius 100 m, axis-aligned)


def _step_from(positions, velocities=None, actions=None, scenario="convergence", **overrides):
    """One step of a fresh core from a chosen state; returns (core, rewards, terms, info)."""
    pos = np.asarray(positions, dtype=np.float64)[None]
    core = SwarmCore(make_config(scenario, num_robots=pos.shape[1], **overrides))
    vel = None if velocities is None else np.asarray(velocities, dtype=np.float64)[None]
    core.set_state(pos, vel)
    a = np.zeros_like(pos) if actions is None else np.asarray(actions, dtype=np.float64)[None]
    _, rewards, _, _, info = core.step(a)
    return core, rewards[0], {k: v[0] for k, v in info["reward_terms"].items()}, info


def test_collision_costs_one_per_colliding_neighbour():
    # robots 0, 1, 2 within the 1 m collision distance of each other (2 body radii), robot 3 alone;
    # zero velocity and zero force: nobody moves during the step
    pos = [[0.0, 0.0], [0.6, 0.0], [0.0, 0.7], [30.0, 30.0]]
    core, rewards, terms, _ = _step_from(pos)
    assert np.array_equal(core.world.positions[0], np.asarray(pos))
    # pairs (0,1) 0.6 m, (0,2) 0.7 m, (1,2) 0.92 m: all collide
    assert terms["collision"].tolist() == [-2.0, -2.0, -2.0, 0.0]
    assert terms["inside"].tolist() == [0.1] * 4
    assert terms["team"].tolist() == [0.1] * 4
    assert terms["progress"].tolist() == [0.0] * 4
    assert terms["effort"].tolist() == [0.0] * 4
    assert terms["obstacle"].tolist() == [0.0] * 4
    assert rewards.tolist() == pytest.approx([-2.0 + 0.2] * 3 + [0.2], abs=1e-15)


def test_collision_distance_boundary_and_operational_diameter():
    _, _, terms, _ = _step_from([[0.0, 0.0], [1.0, 0.0]])  # exactly d = 1 m: not closer than it
    assert terms["collision"].tolist() == [0.0, 0.0]
    _, _, terms, _ = _step_from([[0.0, 0.0], [1.5, 0.0]], diameter=2.0)  # d_t = 2 m
    assert terms["collision"].tolist() == [-1.0, -1.0]


def test_obstacle_contact_costs_one_per_step():
    # the wall is [-45, 45] x [30, 40]; body radius 0.5 m
    pos = [[0.0, 29.7], [0.0, 35.0], [0.0, 20.0], [46.0, 35.0], [200.0, 0.0]]
    _, _, terms, _ = _step_from(pos, scenario="obstacles")
    assert terms["obstacle"].tolist() == [-1.0, -1.0, 0.0, 0.0, 0.0]
    _, _, terms, _ = _step_from(pos, scenario="obstacles", reward_weights={"obstacle": 2.5})
    assert terms["obstacle"].tolist() == [-2.5, -2.5, 0.0, 0.0, 0.0]


def test_inside_and_team_terms():
    pos = [[0.0, 0.0], [50.0, 50.0], [0.0, -200.0], [300.0, 0.0]]
    _, _, terms, _ = _step_from(pos)
    assert terms["inside"].tolist() == [0.1, 0.1, 0.0, 0.0]
    assert terms["team"].tolist() == [0.05] * 4


def test_progress_is_metres_gained_towards_the_shape():
    # robots below the lower edge y = -HALF, moving straight up (towards) or down (away) at 4 m/s
    pos = [[0.0, -200.0], [10.0, -150.0], [0.0, 0.0]]
    vel = [[0.0, 4.0], [0.0, -4.0], [0.0, 4.0]]
    core, _, terms, _ = _step_from(pos, vel)
    rp, dt = core.scenario.robot, core.scenario.dt
    v_after = 4.0 + dt * (0.0 - rp.friction * 4.0) / rp.mass  # semi-implicit Euler, zero force
    gained = dt * v_after
    assert terms["progress"][0] == pytest.approx(gained, rel=1e-9) and terms["progress"][0] > 0
    assert terms["progress"][1] == pytest.approx(-gained, rel=1e-9)
    assert terms["progress"][2] == 0.0  # inside: the potential is zero
    # potential-based: the sum of the progress terms over steps telescopes to d(0) - d(T)
    core = SwarmCore(make_config("convergence", num_robots=1))
    core.set_state(np.array([[[0.0, -200.0]]]))
    d0 = 200.0 - HALF
    total = 0.0
    for _ in range(40):
        _, _, _, _, info = core.step(np.array([[[0.0, 1.0]]]))
        total += info["reward_terms"]["progress"][0, 0]
    d_end = -core.signed_distance[0, 0]
    assert total == pytest.approx(d0 + d_end, rel=1e-9)  # signed distance is positive outside


def test_effort_is_weight_times_squared_applied_action():
    acts = [[0.6, 0.8], [1.0, 1.0], [0.3, 0.0], [0.0, 0.0]]  # (1, 1) is limited to norm 1
    _, _, terms, info = _step_from([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0], [20.0, 20.0]], actions=acts)
    assert terms["effort"] == pytest.approx([-0.01, -0.01, -0.01 * 0.09, 0.0], rel=1e-12)
    u = info["applied_force"][0]
    assert np.linalg.norm(u[1]) == pytest.approx(3.0 * 7.0)  # m a_max
    _, _, terms, _ = _step_from([[0.0, 0.0]], actions=[[0.6, 0.8]], reward_weights={"effort": 0.5})
    assert terms["effort"][0] == pytest.approx(-0.5)


def test_reward_weights_override_every_term():
    pos = [[0.0, 0.0], [0.5, 0.0], [0.0, -200.0]]
    vel = [[0.0, 0.0], [0.0, 0.0], [0.0, 4.0]]
    acts = [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    _, _, base, _ = _step_from(pos, vel, acts)
    w = {"progress": 2.0, "inside": 0.0, "collision": 3.0, "effort": 0.1, "team": 1.0}
    _, rewards, terms, _ = _step_from(pos, vel, acts, reward_weights=w)
    defaults = RewardWeights()
    for name, value in w.items():
        assert terms[name] == pytest.approx(base[name] * value / getattr(defaults, name)), name
    assert rewards == pytest.approx(sum(terms.values()))


def test_env_rewards_are_the_core_total():
    env = formation_v1.parallel_env("obstacles", num_robots=3, max_cycles=5)
    env.reset(seed=0, options={"positions": [[0.0, 29.7], [0.3, 29.7], [0.0, 130.0]]})
    _, rewards, *_ = env.step({a: np.zeros(2) for a in env.agents})
    # contact, collision, team, and progress -0.2: the solid wall (swarm_env.contacts) pushes the
    # body that starts 0.2 m into it back out to y = 29.5 (less the solver's skin of SKIN r, which
    # leaves it just clear of the wall), 0.2 m further from the target
    skin = contacts.SKIN * 0.5  # body radius 0.5 m
    assert rewards["robot_0"] == pytest.approx(-1.0 - 1.0 - 0.2 - skin + 0.1 / 3, abs=1e-12)
    assert rewards["robot_2"] == pytest.approx(0.1 + 0.1 / 3, abs=1e-12)


def test_reward_weights_validation():
    with pytest.raises(ValueError, match="speed"):
        RewardWeights.from_dict({"speed": 1.0})
    with pytest.raises(ValueError, match="collision"):
        RewardWeights(collision=-1.0)
    with pytest.raises(TypeError, match="inside"):
        RewardWeights(inside="a lot")


def test_reward_terms_function_shapes():
    E, N = 2, 3
    terms = reward_terms(
        outside_distance_before=np.ones((E, N)),
        outside_distance_after=np.zeros((E, N)),
        inside=np.array([[True, False, False], [True, True, True]]),
        collisions_per_robot=np.zeros((E, N), dtype=int),
        obstacle_contact=np.zeros((E, N), dtype=bool),
        applied_force=np.zeros((E, N, 2)),
        max_force=1.0,
        weights=RewardWeights(),
    )
    assert all(t.shape == (E, N) for t in terms.values())
    assert (
        terms["team"][0].tolist() == pytest.approx([0.1 / 3] * 3) and terms["team"][1].tolist() == [0.1] * 3
    )
    assert total_reward(terms).shape == (E, N)


# ------------------------------------------------------------------ residual parity
@pytest.mark.parametrize("scenario", ["obstacles", "channel", "transition"])
def test_residual_zero_action_is_exactly_the_papers_controller(scenario):
    env = formation_v1.parallel_env(scenario, residual=True, residual_scale=0.3)
    env.reset(seed=4)
    sc = env.unwrapped.scenario
    world = World(sc.world_config(), 1)
    world.reset(env.unwrapped.positions[None])
    zero = {a: np.zeros(2, dtype=np.float32) for a in env.agents}
    for _ in range(150):
        world.step(potential_field_force(world, sc.params, sc.variants))
        env.step(zero)
        assert np.array_equal(env.unwrapped.positions, world.positions[0])
        assert np.array_equal(env.unwrapped.velocities, world.velocities[0])
    assert np.array_equal(env.unwrapped.target_contour(), world.contour_points[0])


def test_residual_action_adds_scaled_correction():
    """u = u_ctrl + s a m a_max, then bounded to m a_max (eq. 17's limit on the sum): robot 0's
    correction along its controller force exceeds the limit (the bound binds), robot 1's
    small sideways one does not."""
    core = SwarmCore(make_config("transition", num_robots=2, residual=True, residual_scale=1.0))
    core.set_state(np.array([[[0.0, 0.0], [40.0, 0.0]]]))
    u_ctrl = core.controller_force.copy()
    along = u_ctrl[0, 0] / np.linalg.norm(u_ctrl[0, 0])
    a = np.array([[along, [0.0, 0.05]]])
    _, _, _, _, info = core.step(a)
    raw = u_ctrl + 1.0 * a * core.max_force
    norms = np.linalg.norm(raw, axis=-1)
    assert norms[0, 0] > core.max_force * 1.01 and norms[0, 1] < core.max_force  # binds for robot 0 only
    applied = info["applied_force"]
    assert np.linalg.norm(applied[0, 0]) == pytest.approx(core.max_force, rel=1e-12)
    assert np.allclose(applied[0, 0], raw[0, 0] * core.max_force / norms[0, 0], rtol=1e-12, atol=1e-12)
    assert np.allclose(applied[0, 1], raw[0, 1], rtol=1e-12, atol=1e-12)


def test_residual_effort_is_on_the_correction_not_the_applied_force():
    """residual_effort = -w ||c||^2 of the agent's own action; a zero correction costs nothing
    although the controller's applied force is large, and the default weight 0 adds nothing."""
    from swarm_env.core import SwarmCore, make_config

    kw = {"num_robots": 3, "radius": 20.0, "max_cycles": 5, "residual": True}
    core = SwarmCore(make_config("convergence", reward_weights={"residual_effort": 0.5}, **kw), 1)
    core.reset(seeds=[0])
    actions = np.array([[[0.0, 0.0], [0.6, 0.8], [-1.0, 0.0]]])
    _, _, _, _, info = core.step(actions)
    assert info["reward_terms"]["residual_effort"][0].tolist() == pytest.approx([0.0, -0.5, -0.5])
    assert np.abs(info["applied_force"][0, 0]).max() > 0  # the controller still pushes robot 0
    plain = SwarmCore(make_config("convergence", **kw), 1)
    plain.reset(seeds=[0])
    _, _, _, _, info0 = plain.step(actions)
    assert not info0["reward_terms"]["residual_effort"].any()
