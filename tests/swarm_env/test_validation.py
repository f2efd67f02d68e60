"""The shared argument check: type, finiteness and range, each naming the value."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env.validation import check_number
from swarm_env.world import RobotParams


@pytest.mark.parametrize("value", [0, 0.0, 2, 3.5, np.float32(1.0), np.int64(4)])
def test_numbers_at_or_above_zero_pass(value):
    check_number("x", value)


@pytest.mark.parametrize(
    ("value", "positive", "error", "words"),
    [
        (True, False, TypeError, "x must be a number"),
        ("3", False, TypeError, "x must be a number"),
        (None, False, TypeError, "x must be a number"),
        (float("nan"), False, ValueError, "x must be finite"),
        (float("inf"), False, ValueError, "x must be finite"),
        (-1.0, False, ValueError, "x must be >= 0, got -1.0"),
        (0.0, True, ValueError, "x must be > 0, got 0.0"),
    ],
)
def test_bad_values_raise_naming_the_value(value, positive, error, words):
    with pytest.raises(error, match=words):
        check_number("x", value, positive=positive)


def test_world_configs_use_it():
    with pytest.raises(TypeError, match="mass must be a number"):
        RobotParams(mass="heavy")
    with pytest.raises(ValueError, match="friction must be >= 0"):
        RobotParams(friction=-1.0)
