"""Issue 33: the step computes only what is read. The paper's controller force is computed
when the observation, a residual action, a scripted policy or a term reads it (a blind
observation with a plain action never computes it), with the same numbers whenever it is
read; a fixed target is not recomputed; the finite check does not build ``state()``."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import core as core_module
from swarm_env import formation_v1
from swarm_env.controller import potential_field_force
from swarm_env.validation import NonFiniteStateError
from swarm_env.vector import SwarmVectorEnv
from swarm_env.world import World

SMALL = {"num_robots": 5, "max_cycles": 8}


@pytest.fixture
def controller_calls(monkeypatch):
    """The number of times the core computes the paper's controller."""
    calls = [0]
    original = core_module.potential_field_force

    def counting(*args, **kwargs):
        calls[0] += 1
        return original(*args, **kwargs)

    monkeypatch.setattr(core_module, "potential_field_force", counting)
    return calls


def _run(steps: int = 6, **kwargs):
    venv = SwarmVectorEnv(2, "obstacles", seed=3, **SMALL, **kwargs)
    obs = [venv.reset()]
    rng = np.random.default_rng(0)
    rewards = []
    for _ in range(steps):
        o, r, *_ = venv.step(rng.uniform(-1, 1, (2, venv.num_robots, 2)))
        obs.append(o)
        rewards.append(r)
    return venv, np.array(obs), np.array(rewards)


def test_a_blind_observation_with_a_plain_action_never_computes_the_controller(controller_calls):
    venv, blind_obs, blind_rewards = _run(observe_controller=False)
    assert controller_calls[0] == 0
    assert not venv.core.view.controller_computed
    # ... and reading it later (a scripted policy, a term) computes it then
    venv.controller_actions()
    assert controller_calls[0] == 1 and venv.core.view.controller_computed


def test_the_blind_run_is_the_seeing_run_with_the_slice_zeroed_bit_for_bit(controller_calls):
    seeing, obs, rewards = _run()
    assert controller_calls[0] == 7  # reset and every step: the observation reads it
    _, blind_obs, blind_rewards = _run(observe_controller=False)
    assert controller_calls[0] == 7
    ctl = seeing.layout.controller
    assert np.abs(obs[..., ctl]).max() > 0  # the slice is not trivially zero
    obs[..., ctl] = 0.0
    np.testing.assert_array_equal(blind_obs, obs)
    np.testing.assert_array_equal(blind_rewards, rewards)


@pytest.mark.parametrize("observe", [True, False])
def test_a_residual_action_reads_the_controller_every_step(controller_calls, observe):
    venv, _, _ = _run(steps=4, residual=True, observe_controller=observe)
    # each step reads the force of the state before it (reset's, then steps 1-3's); the
    # observation also reads the last state's when it shows the controller
    assert controller_calls[0] == 4 + observe


def test_a_late_read_gives_the_force_of_the_state_the_view_was_built_of():
    venv = SwarmVectorEnv(3, "moving", seed=1, num_robots=6, max_cycles=4, observe_controller=False)
    venv.reset()
    rng = np.random.default_rng(2)
    venv.step(rng.uniform(-1, 1, (3, 6, 2)))
    core, world = venv.core, venv.core.world
    view = core.view
    expected = potential_field_force(world, core.scenario.params, core.variants, view.pairs)
    for _ in range(5):  # the world moves on (the target too) and worlds are reset in place
        venv.step(rng.uniform(-1, 1, (3, 6, 2)))
    np.testing.assert_array_equal(view.controller_force, expected)
    with pytest.raises(ValueError, match="read-only"):
        view.controller_force[0, 0, 0] = 1.0


def test_a_fixed_target_takes_the_short_step_with_the_same_numbers(monkeypatch):
    def trace(scenario: str, full: bool):
        if full:
            monkeypatch.setattr(World, "target_is_fixed", lambda self: False)
        venv = SwarmVectorEnv(2, scenario, seed=4, residual=True, num_robots=6, max_cycles=20)
        venv.reset()
        out = []
        for _ in range(25):  # crosses an auto-reset
            obs, rewards, *_ = venv.step(np.zeros((2, 6, 2)))
            w = venv.world
            out.append((obs, rewards, w.positions.copy(), w.contour_points.copy(), w.origin.copy()))
        monkeypatch.undo()
        return venv, out

    for scenario, fixed in (("convergence", True), ("transition", False), ("moving", False)):
        venv, short = trace(scenario, full=False)
        assert venv.world.target_is_fixed() is fixed
        _, full = trace(scenario, full=True)
        for a, b in zip(short, full, strict=True):
            for x, y in zip(a, b, strict=True):
                np.testing.assert_array_equal(x, y)


def test_a_deformed_target_is_not_fixed():
    venv = SwarmVectorEnv(1, "convergence", seed=0, **SMALL)
    venv.reset()
    assert venv.world.target_is_fixed()
    venv.world.deformation[:] = [0.1, 0.0]
    assert not venv.world.target_is_fixed()


def test_positions_that_overflow_the_float32_state_are_refused_naming_it():
    env = formation_v1.parallel_env("convergence", **SMALL)
    env.reset(seed=0)
    core = env.unwrapped.core
    core.world.positions[:] = 1e300  # finite in float64, inf once state() scales it to float32
    with pytest.raises(NonFiniteStateError, match="positions"):
        core._check_finite()


def test_one_dense_pair_pass_per_step_serves_contacts_pairs_and_member_repulsion(monkeypatch):
    from swarm_env import neighbours

    venv = SwarmVectorEnv(3, "convergence", seed=0, num_robots=7, max_cycles=50)
    venv.reset()
    calls = [0]
    original = neighbours.pairwise_distances

    def counting(p):
        calls[0] += 1
        return original(p)

    monkeypatch.setattr(neighbours, "pairwise_distances", counting)
    rng = np.random.default_rng(0)
    for _ in range(4):  # the world's contact pass, the step's pairs, the controller's F_m
        venv.step(rng.uniform(-1, 1, (3, 7, 2)))
    assert calls[0] == 4
    d = venv.core.pair_distances
    np.testing.assert_array_equal(d, original(venv.world.positions))  # the current positions'
    with pytest.raises(ValueError, match="read-only"):
        venv.core.pairs.distances()[0, 0, 1] = 0.0  # shared: nobody may write it
