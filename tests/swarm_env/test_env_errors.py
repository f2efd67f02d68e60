"""The env says what is wrong instead of returning silently wrong values."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.error import ResetNeeded

from swarm_env import formation_v1


@pytest.mark.parametrize("seed", ["abc", 1.5, True, [1]])
def test_reset_with_a_non_integer_seed_raises_our_error(seed):
    env = formation_v1.parallel_env("transition", max_cycles=3)
    with pytest.raises(TypeError, match=r"seed must be an integer or None, got"):
        env.reset(seed=seed)


def test_reset_with_a_negative_seed_raises():
    env = formation_v1.parallel_env("transition", max_cycles=3)
    with pytest.raises(ValueError, match="seed must be >= 0, got -1"):
        env.reset(seed=-1)
    env.reset(seed=np.int64(3))  # numpy integers are seeds too


def test_state_and_render_before_reset_raise():
    env = formation_v1.parallel_env("transition", render_mode="rgb_array", max_cycles=3)
    with pytest.raises(ResetNeeded, match=r"reset\(\) before state\(\)"):
        env.state()
    with pytest.raises(ResetNeeded, match=r"reset\(\) before render\(\)"):
        env.render()
    env.reset(seed=0)
    assert env.state().shape == env.state_space.shape
    assert env.render().shape[-1] == 3
