"""Robots that fail or join, and worlds of several swarm sizes (issue 34, ``swarm_env.membership``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from swarm_env import formation_v1
from swarm_env.core import SwarmCore, make_config
from swarm_env.vector import SwarmVectorEnv

SMALL = {"scenario": "convergence", "num_robots": 6, "max_cycles": 40}


@pytest.mark.parametrize("mode", ["stop", "remove"])
def test_pettingzoo_api_with_agents_failing_and_joining(mode):
    env = formation_v1.parallel_env(**SMALL, failure_times=(0.5, 1.0), join_times=(0.75,), failure_mode=mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker only warns about dead agents given data
        parallel_api_test(env, num_cycles=40)


def test_aec_api_with_agents_failing_and_joining():
    from pettingzoo.test import api_test

    api_test(formation_v1.env(**SMALL, failure_times=(0.5, 1.0), join_times=(0.75,)), num_cycles=40)


def test_pettingzoo_removes_failed_agents_and_adds_joiners():
    env = formation_v1.parallel_env(**SMALL, failure_times=(0.5,), join_times=(0.75,))
    env.reset(seed=3)
    assert env.agents == [f"robot_{i}" for i in range(5)]  # robot_5 joins later
    seen_fail = seen_join = False
    for _ in range(40):
        before = list(env.agents)
        obs, rew, term, trunc, _ = env.step({a: np.zeros(2) for a in env.agents})
        failed = [a for a in before if term[a]]
        if failed and env.agents:
            seen_fail = True
            (a,) = failed
            assert a not in env.agents and not obs[a].any()  # a dead robot observes nothing
        if "robot_5" in obs and "robot_5" not in before:
            seen_join = True
            assert "robot_5" in env.agents and obs["robot_5"].any() and rew["robot_5"] == 0.0
    assert seen_fail and seen_join


def _core(n=3, mode="stop", **kw):
    core = SwarmCore(make_config("convergence", num_robots=n, failure_times=(10.0,), failure_mode=mode, **kw))
    core.reset(seeds=[0])
    return core


def _fail_now(core, robot):
    """Make ``robot`` fail at the next step (the drawn order would pick another)."""
    core.fail_at[:] = np.inf
    core.fail_at[0, robot] = core.world.time[0] + core.scenario.dt


def test_stopped_robot_is_a_static_body_others_cannot_push():
    core = _core(mode="stop", contacts="solid")
    r = core.scenario.robot.body_radius
    core.set_state(np.array([[[0.0, 0.0], [3.0, 0.0], [300.0, 300.0]]]))
    _fail_now(core, 1)
    push = np.zeros((1, 3, 2))
    push[0, 0] = (1.0, 0.0)  # robot 0 drives into the stopped robot 1 at full force
    core.step(push)
    assert not core.alive[0, 1] and core.present[0, 1]
    parked = core.world.positions[0, 1].copy()
    for _ in range(60):
        obs, rewards, *_ = core.step(push)
        assert np.array_equal(core.world.positions[0, 1], parked)
        assert not core.world.velocities[0, 1].any()
        assert not obs[0, 1].any() and rewards[0, 1] == 0.0
        gap = np.linalg.norm(core.world.positions[0, 0] - parked)
        assert gap >= 2 * r * (1 - 0.02)  # a solid body, not passed through
    assert core.world.positions[0, 0, 0] < parked[0]  # still on its side


@pytest.mark.parametrize("mode", ["stop", "remove"])
def test_failed_robot_repels_others_only_when_stopped(mode):
    pos = np.array([[[0.0, -250.0], [8.0, -250.0], [-30.0, -260.0]]])
    core = _core(mode=mode)
    core.set_state(pos)
    _fail_now(core, 1)
    core.step(np.zeros((1, 3, 2)))
    pair = SwarmCore(make_config("convergence", num_robots=2))
    pair.set_state(core.world.positions[:, [0, 2]], core.world.velocities[:, [0, 2]])
    alone = pair.controller_force[0]
    force = core.controller_force[0, [0, 2]]
    assert not core.controller_force[0, 1].any()
    if mode == "remove":  # gone: the others' forces are those of a world without it
        np.testing.assert_allclose(force, alone, rtol=1e-12, atol=1e-12)
        assert not core.present[0, 1]
    else:  # a body: its member repulsion (eq. 10) still pushes robot 0 away (-x)
        assert force[0, 0] < alone[0, 0] - 1.0


def test_vector_env_masks_dead_slots_and_counts_only_alive_robots():
    venv = SwarmVectorEnv(
        num_worlds=2, seed=0, **SMALL, failure_times=(0.2, 0.4, 0.6), failure_mode="remove", contacts="solid"
    )
    venv.reset()
    for _ in range(15):
        acted = venv.alive  # a robot failing in a step is rewarded for that step, then never again
        obs, rewards, terminated, truncated, infos = venv.step(venv.controller_actions())
        alive = infos["alive"]
        assert np.array_equal(infos["robot_done"], ~alive | infos["done"][:, None])
        assert not obs[~alive].any() and not rewards[~acted].any()
        assert np.isfinite(obs).all() and np.isfinite(rewards).all() and np.isfinite(venv.state()).all()
    assert (alive.sum(axis=1) == 3).all()
    m = venv.metrics(0)
    inside = venv.core.view.inside[0]
    assert m["inside_fraction"] == pytest.approx(inside.sum() / 3)  # of the 3 alive, not of 6
    assert 0.0 <= m["control_effort"] <= 1.0 and 0.0 <= m["collided_fraction"] <= 1.0
    assert 0.0 <= m["coverage"] <= 1.0 and np.isfinite(m["shape_error"])  # of the alive robots


def test_world_whose_robots_all_fail_terminates_without_nan():
    venv = SwarmVectorEnv(num_worlds=1, seed=0, scenario="convergence", num_robots=2, failure_rate=50.0)
    venv.reset()
    for _ in range(10):
        obs, rewards, terminated, truncated, infos = venv.step(np.zeros((1, 2, 2)))
        if infos["done"][0]:
            break
    assert terminated[0]
    m = infos["final_metrics"][0]
    assert m["inside_fraction"] == 0.0 and m["all_inside_time"] is None
    assert all(v is None or np.isfinite(v) for v in m.values() if not isinstance(v, bool))


def test_schedule_is_deterministic_from_the_seed_and_vector_matches_single():
    kw = dict(**SMALL, failure_rate=0.5, join_times=(0.3,), failure_mode="stop")
    venv = SwarmVectorEnv(num_worlds=2, seed=7, **kw)
    obs_v = venv.reset()
    envs = [formation_v1.parallel_env(**kw) for _ in range(2)]
    for i, env in enumerate(envs):
        env.reset(seed=7 + i)
        np.testing.assert_array_equal(env.unwrapped.core.fail_at[0], venv.core.fail_at[i])
    assert not np.array_equal(venv.core.fail_at[0], venv.core.fail_at[1])  # per world
    for _ in range(20):
        actions = venv.controller_actions()
        obs_v, rew_v, *_ = venv.step(actions)
        for i, env in enumerate(envs):
            if not env.agents:
                continue
            obs, rew, *_ = env.step({a: actions[i, env.unwrapped._index[a]] for a in env.agents})
            for a, o in obs.items():
                np.testing.assert_array_equal(o, obs_v[i, env.unwrapped._index[a]])


def test_default_scenario_draws_what_it_drew_before():
    plain = SwarmVectorEnv(num_worlds=2, seed=0, **SMALL)
    assert not plain.core.membership.active
    assert plain.reset().shape == (2, 6, plain.observation_size) and plain.alive.all()


def test_mixed_sizes_pad_to_the_maximum_and_mask():
    venv = SwarmVectorEnv(num_worlds=6, seed=0, scenario="convergence", num_robots_choices=(4, 6, 8))
    assert venv.num_robots == 8  # the slots: the largest size
    obs = venv.reset()
    sizes = venv.alive.sum(axis=1)
    assert set(sizes.tolist()) <= {4, 6, 8} and len(set(sizes.tolist())) > 1
    for e, n in enumerate(sizes):
        assert venv.alive[e, :n].all() and not venv.alive[e, n:].any()  # padding after the robots
        assert not obs[e, n:].any() and obs[e, :n].any()
        state = venv.state()[e]
        assert not state[2 * n : 16].any()  # the padding's positions in state() are zero
    obs, rewards, *_ = venv.step(venv.controller_actions())
    assert not rewards[~venv.alive].any()
    # the padding never acts nor counts: a world of 4 in a batch of 8 slots has 4 in its metrics
    e = int(np.argmin(sizes))
    assert venv.metrics(e)["inside_fraction"] * sizes[e] == pytest.approx(venv.core.view.inside[e].sum())


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"failure_mode": "explode"}, "failure_mode"),
        ({"failure_times": (-1.0,)}, "failure_times"),
        ({"failure_times": "soon"}, "failure_times"),
        ({"join_times": (1.0,) * 6}, "join_times"),
        ({"failure_rate": -0.1}, "failure_rate"),
        ({"num_robots_choices": (4, 0)}, "num_robots_choices"),
        ({"num_robots_choices": ()}, "num_robots_choices"),
    ],
)
def test_bad_membership_options_raise_naming_them(options, match):
    with pytest.raises((ValueError, TypeError), match=match):
        formation_v1.parallel_env(**SMALL, **options)


def test_render_draws_a_stopped_robot_grey():
    pytest.importorskip("pygame")
    from swarm_env.render import ROBOT_STOPPED

    env = formation_v1.parallel_env(**SMALL, failure_times=(0.05,), render_mode="rgb_array")
    env.reset(seed=0)
    grey = lambda f: int(np.all(f == np.array(ROBOT_STOPPED, dtype=np.uint8), axis=-1).sum())  # noqa: E731
    before = grey(env.render())
    env.step({a: np.zeros(2) for a in env.agents})
    assert len(env.agents) == 5 and grey(env.render()) > before
