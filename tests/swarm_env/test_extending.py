"""The extension points, as docs/extending.md shows them: the example runs, and the terms act."""

from __future__ import annotations

import dataclasses
import runpy
from pathlib import Path

import numpy as np
import pytest

from swarm_env import formation_v1, terms
from swarm_env.scenarios import SCENARIOS
from swarm_env.vector import SwarmVectorEnv

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "extending_example.py"


def test_the_documented_example_runs_and_shows_each_extension(capsys):
    result = runpy.run_path(str(EXAMPLE))["main"]()
    assert "pentagon_small" in SCENARIOS and "ring_start" in SCENARIOS
    assert result["observation_size"] == result["base_observation_size"] + 1
    assert result["same_paths"] is True  # the controller ignores rewards and the extra feature
    assert result["crowding_total"] < 0 and result["reward_minus_weighted_term_max_error"] < 1e-12
    assert result["clock_at_end"] == pytest.approx(1.0)
    assert "observation_size: " in capsys.readouterr().out


def test_terms_are_opt_in_and_checked():
    terms.register_observation_term(
        "test_half", 2, lambda view: np.full((view.num_worlds, view.num_robots, 2), 0.5), replace=True
    )
    terms.register_reward_term(
        "test_one", lambda view: np.ones((view.num_worlds, view.num_robots)), replace=True
    )
    plain = SwarmVectorEnv(2, "transition", seed=0, max_cycles=5)
    extra = SwarmVectorEnv(
        2,
        "transition",
        seed=0,
        max_cycles=5,
        extra_observations=["test_half"],
        extra_rewards={"test_one": 3.0},
    )
    o1, o2 = plain.reset(), extra.reset()
    assert o2.shape[-1] == o1.shape[-1] + 2 and np.array_equal(o2[..., : o1.shape[-1]], o1)
    assert np.all(o2[..., -2:] == 0.5)
    _, r1, *_ = plain.step(plain.controller_actions())
    _, r2, *_, infos = extra.step(extra.controller_actions())
    np.testing.assert_allclose(r2 - r1, 3.0, rtol=0, atol=1e-12)
    assert np.all(infos["reward_terms"]["test_one"] == 3.0)
    with pytest.raises(ValueError, match="unknown observation term 'nope'"):
        formation_v1.parallel_env("transition", extra_observations=["nope"])
    with pytest.raises(ValueError, match="unknown reward term"):
        formation_v1.parallel_env("transition", extra_rewards={"nope": 1.0})
    with pytest.raises(ValueError, match="already registered"):
        terms.register_reward_term("test_one", lambda view: None)
    with pytest.raises(ValueError, match="built-in"):
        terms.register_reward_term("collision", lambda view: None)
    terms.register_observation_term(
        "test_big", 1, lambda view: np.full((view.num_worlds, view.num_robots, 1), 7.0), replace=True
    )
    with pytest.raises(ValueError, match=r"test_big.*outside \[-1, 1\]"):
        SwarmVectorEnv(1, "transition", seed=0, extra_observations=["test_big"]).reset()
    terms.register_reward_term("test_shape", lambda view: np.ones(3), replace=True)
    env = SwarmVectorEnv(1, "transition", seed=0, extra_rewards={"test_shape": 1.0})
    env.reset()
    with pytest.raises(ValueError, match="test_shape.*shape"):
        env.step(env.controller_actions())


def test_terms_get_a_typed_read_only_step_view():
    from swarm_env.step import StepView

    seen = {}

    def spy(view):
        seen["view"] = view
        return np.zeros((view.num_worlds, view.num_robots))

    terms.register_reward_term("test_spy", spy, replace=True)
    env = SwarmVectorEnv(2, "transition", seed=0, max_cycles=5, extra_rewards={"test_spy": 1.0})
    env.reset()
    env.step(env.controller_actions())
    view = seen["view"]
    assert isinstance(view, StepView) and view is env.core.view
    np.testing.assert_array_equal(view.positions, env.core.world.positions)
    with pytest.raises(ValueError, match="read-only"):
        view.positions[0, 0, 0] = 1.0  # the world's state cannot be changed through a term
    with pytest.raises(AttributeError):
        view.world  # noqa: B018  (no undeclared attributes: the core is not reachable)
    with pytest.raises(dataclasses.FrozenInstanceError):
        view.time = np.zeros(2)  # type: ignore[misc]
    assert "__getattr__" not in vars(type(env.core))  # no dynamic attributes on SwarmCore
