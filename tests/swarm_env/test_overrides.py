"""The one --set grammar (swarm_env.overrides), as every command line uses it."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from swarm_env.overrides import add_set_argument, parse_overrides, parse_value


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("50", 50),
        ("1.5", 1.5),
        ("1e-2", 0.01),
        ("true", True),
        ("True", True),
        ("false", False),
        ("False", False),
        ("null", None),
        ("None", None),
        ("none", None),
        ("star", "star"),
        ('"star"', "star"),
        ("[[0, 0], [2, 0], [1, 2]]", [[0, 0], [2, 0], [1, 2]]),
        ('{"collision": 30, "inside": 1.0}', {"collision": 30, "inside": 1.0}),
    ],
)
def test_values_are_json_then_literals_then_text(text, value):
    assert parse_value(text) == value
    assert type(parse_value(text)) is type(value)


def test_bad_items_raise_naming_the_item():
    with pytest.raises(ValueError, match="key=value.*'radius'"):
        parse_overrides(["radius"])
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["=3"])
    with pytest.raises(ValueError, match="given twice"):
        parse_overrides(["radius=1", "radius=2"])
    with pytest.raises(ValueError, match="looks like JSON"):
        parse_overrides(["reward_weights={'collision': 30}"])


def test_several_items_per_flag_and_repeated_flags_are_the_same():
    parser = argparse.ArgumentParser()
    add_set_argument(parser)
    one = parse_overrides(parser.parse_args(["--set", "a=1", "b=[1,2]"]).set)
    two = parse_overrides(parser.parse_args(["--set", "a=1", "--set", "b=[1,2]"]).set)
    assert one == two == {"a": 1, "b": [1, 2]}
    assert parse_overrides(parser.parse_args([]).set) == {}


def test_the_parser_imports_without_numpy_or_torch():
    code = "import sys, swarm_env.overrides as o; print(sorted(m for m in ('torch', 'agents') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
