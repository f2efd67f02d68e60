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
    with pytest.raises(ValueError, match="key=value"):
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


def test_unknown_override_is_reported_with_the_valid_names(capsys):
    assert main(["evaluate", "--scenario", "transition", "--seeds", "1", "--set", "radiuss=3", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'radius'?" in err and "valid:" in err


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("demo", "evaluate", "render", "reproduce", "train"):
        assert command in out


def test_demo_prints_the_metrics_table_and_writes_a_figure(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith(("obstacles", "convergence"))]
    assert len(lines) == 4
    # the paper's contrast: eq. 40 leaves nobody at the triangle, eq. 41 brings robots in
    assert lines[0].split()[2] == "0.00" and float(lines[1].split()[2]) > 0.2
    assert (tmp_path / "demo_obstacles_escape.png").stat().st_size > 10_000
