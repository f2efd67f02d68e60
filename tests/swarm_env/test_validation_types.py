"""Issue 37, item 2: validation accepts int and float (Python's and numpy's), not any
``numbers.Real``, and checks every value before anything is derived from it.

On main a ``fractions.Fraction`` for dt, k_a or lambda_c passed validation and failed later
inside numpy, and the ``swarm`` scenario called ``int(num_robots)`` before validating it (a
400-digit integer raised OverflowError).
"""

from __future__ import annotations

import dataclasses
import traceback
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

from swarm_env import formation_v1
from swarm_env.scenarios import make_scenario
from swarm_env.swarm_scenario import SWARM
from swarm_env.validation import check_int, check_number, check_seed
from swarm_env.vector import SwarmVectorEnv

SMALL = {"num_robots": 4, "max_cycles": 3}


def _ours_one_line(err: BaseException, *words: str) -> None:
    frames = traceback.extract_tb(err.__traceback__)
    assert frames and "/swarm_env/" in frames[-1].filename, traceback.format_exception(err)
    text = str(err)
    assert "\n" not in text and len(text) < 300, text
    for w in words:
        assert w in text, f"{w!r} not in {text!r}"


@pytest.mark.parametrize("value", [2, 2.5, np.float32(2.5), np.float64(2.5), np.int64(2), np.int8(2)])
def test_ints_and_floats_of_python_and_numpy_pass(value):
    assert check_number("x", value) == float(value)


@pytest.mark.parametrize("value", [3, 3.0, np.int32(3), np.uint16(3), np.float64(3.0)])
def test_integers_and_integral_floats_pass_check_int(value):
    assert check_int("x", value) == 3


@pytest.mark.parametrize("value", [Fraction(1, 10), Decimal("0.1")])
def test_other_number_types_are_refused_naming_the_value(value):
    with pytest.raises(TypeError) as err:
        check_number("dt", value)
    _ours_one_line(err.value, "dt", repr(value), type(value).__name__, "int or a float")
    with pytest.raises(TypeError, match="num_robots must be an integer"):
        check_int("num_robots", Fraction(4, 1))
    with pytest.raises(TypeError, match="seed must be an integer"):
        check_seed(Fraction(4, 1))


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("dt", Fraction(1, 20)),
        ("k_a", Fraction(1, 3)),
        ("lambda_c", Fraction(1, 2)),
        ("k_a", Decimal("1.5")),
        ("radius", Fraction(50)),
        ("num_robots", Fraction(4)),
        ("substeps", Decimal(2)),
        ("residual_scale", Fraction(1, 4)),
        ("sensing_radius", Decimal("20")),
    ],
)
def test_fractions_and_decimals_are_refused_by_the_env_naming_the_option(name, value):
    kw = {**SMALL, name: value}
    with pytest.raises(TypeError) as err:
        formation_v1.parallel_env("convergence", **kw)
    _ours_one_line(err.value, name, repr(value))


def test_a_400_digit_num_robots_for_swarm_is_out_of_range_not_an_overflow():
    for value in (10**400, -(10**400)):
        with pytest.raises(ValueError) as err:
            formation_v1.parallel_env("swarm", num_robots=value)
        _ours_one_line(err.value, "num_robots", "out of range")
    with pytest.raises(ValueError) as err:
        SwarmVectorEnv(2, "swarm", num_robots=10**400)
    _ours_one_line(err.value, "num_robots")


@pytest.mark.parametrize(
    ("overrides", "error", "words"),
    [
        ({"num_robots": Fraction(100)}, TypeError, ["num_robots", "Fraction"]),
        ({"num_robots": "100"}, TypeError, ["num_robots"]),
        ({"num_robots": 1.5}, ValueError, ["num_robots"]),
        ({"num_robots": 100, "radius": 10**400}, ValueError, ["radius", "out of range"]),
    ],
)
def test_the_swarm_scenario_validates_what_its_radius_and_layout_derive_from(overrides, error, words):
    with pytest.raises(error) as err:
        make_scenario("swarm", **overrides)
    _ours_one_line(err.value, *words)


@pytest.mark.parametrize(
    ("spacing", "error"), [(Fraction(6), TypeError), (-6.0, ValueError), (10**400, ValueError)]
)
def test_the_swarm_spacing_is_validated_before_the_radius_derives_from_it(spacing, error):
    with pytest.raises(error) as err:
        dataclasses.replace(SWARM, spacing=spacing, derived=())
    _ours_one_line(err.value, "spacing")


def test_the_swarm_scenario_still_derives_from_a_numpy_integer():
    a = make_scenario("swarm", num_robots=np.int64(400))
    b = make_scenario("swarm", num_robots=400)
    assert a.num_robots == 400 and type(a.num_robots) is int
    assert a.radius == b.radius and a.layout == b.layout
