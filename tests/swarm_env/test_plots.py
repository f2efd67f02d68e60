"""The paper-style figures: PNG files written, of the expected size."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from swarm_env import plots  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    width = int.from_bytes(data[16:20], "big")
    height = int.from_bytes(data[20:24], "big")
    return width, height


def test_plot_trajectories_writes_png(tmp_path):
    rng = np.random.default_rng(0)
    traj = np.cumsum(rng.normal(size=(50, 5, 2)), axis=0)
    tri = np.array([[0, 0], [10, 0], [5, 8], [5, 8]], dtype=float)  # padded
    other = np.array([[-5, -5], [5, -5], [5, 5], [-5, 5]], dtype=float)
    wall = np.array([[-3, 2], [3, 2], [3, 3], [-3, 3]], dtype=float)
    path = tmp_path / "sub" / "traj.png"
    fig = plots.plot_trajectories(
        traj, [tri, other], [wall], "test", path, contour_labels=["final", "initial"], inside=np.ones(5, bool)
    )
    assert fig is not None and path.stat().st_size > 1000
    assert _png_size(path) == (600, 600)
    # a single contour works too
    plots.plot_trajectories(traj, tri, (), "single", tmp_path / "one.png")
    with pytest.raises(ValueError, match="trajectories"):
        plots.plot_trajectories(traj[0], tri)


def test_draw_trajectories_fills_a_panel_of_a_grid():
    """The axes-level drawer: one path per robot in PATH_COLOURS, red crosses for robots
    ending outside, on axes the caller owns."""
    traj = np.cumsum(np.random.default_rng(1).normal(size=(20, 3, 2)), axis=0)
    tri = np.array([[0, 0], [10, 0], [5, 8]], dtype=float)
    fig = plots.new_figure((4.0, 2.0), 50)
    left, right = fig.subplots(1, 2)
    inside = np.array([True, False, True])
    assert plots.draw_trajectories(right, traj, tri, inside=inside, title="panel", compact=True) is right
    assert not left.lines and right.get_title() == "panel"
    colours = [line.get_color() for line in right.lines[1:]]
    assert colours == list(plots.PATH_COLOURS[:3])
    ends = right.collections[-1].get_facecolors()
    assert ends[1][0] > 0.8 and ends[0][2] > ends[0][0]  # red for the one outside, blue otherwise
    with pytest.raises(ValueError, match="inside"):
        plots.draw_trajectories(left, traj, tri, inside=np.ones(2, bool))


def test_line_plots_write_png(tmp_path):
    t = np.linspace(0, 10, 101)
    plots.plot_force_along_path(t, {"attraction": np.exp(-t), "obstacle": t / 10}, "F", tmp_path / "f.png")
    d = np.linspace(-5, 5, 51)
    plots.plot_force_profile(d, {"basic": np.tanh(d), "modified": np.tanh(d) + 1}, "P", tmp_path / "p.png")
    a = 1 - 0.5 * (1 - np.exp(-t))
    plots.plot_compression(t, a, 1 / a, tmp_path / "c.png")
    for name in ("f", "p", "c"):
        path = tmp_path / f"{name}.png"
        assert path.stat().st_size > 1000
        assert _png_size(path) == (600, 450)
    with pytest.raises(ValueError, match="a must have shape"):
        plots.plot_compression(t, a[:5], 1 / a)


def test_no_path_returns_figure_without_writing(tmp_path):
    fig = plots.plot_force_along_path(np.arange(3.0), {"x": np.ones(3)})
    assert hasattr(fig, "savefig")
    assert list(tmp_path.iterdir()) == []
