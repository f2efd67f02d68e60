"""The swarm-env command line, called the way a user calls it."""

from __future__ import annotations

import imageio.v2 as imageio
import pytest

from agents.cli import main, parse_overrides


def test_parse_overrides_types():
    assert parse_overrides(["radius=50", "k_a=1.5", "shape=star", "residual=true", "x=none"]) == {
        "radius": 50,
        "k_a": 1.5,
        "shape": "star",
        "residual": True,
        "x": None,
    }
    with pytest.raises(SystemExit, match="key=value"):
        parse_overrides(["radius"])


def test_render_writes_an_animation(tmp_path, capsys):
    out = tmp_path / "obstacles.gif"
    assert (
        main(["render", "--scenario", "obstacles", "--max-cycles", "30", "--every", "10", "--out", str(out)])
        == 0
    )
    frames = imageio.mimread(out)
    assert len(frames) == 4  # the first frame and one every 10 of 30 steps
    assert frames[0].shape[-1] in (3, 4) and frames[0].shape[0] > 100
    assert "wrote" in capsys.readouterr().out


def test_unknown_override_is_reported_with_the_valid_names():
    with pytest.raises(ValueError, match="valid"):
        main(["evaluate", "--scenario", "transition", "--seeds", "1", "--set", "radiuss=3", "--no-progress"])


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("demo", "evaluate", "render", "reproduce", "train"):
        assert command in out
