"""RL figures: learning curves written at the expected size, bad shapes named."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from agents.plots import plot_learning_curves  # noqa: E402


def test_learning_curves_write_png_and_check_shapes(tmp_path):
    steps = np.arange(20) * 1000
    path = tmp_path / "l.png"
    fig = plot_learning_curves(
        {"ppo": (steps, np.random.default_rng(0).random((3, 20))), "baseline": (steps, np.ones(20))},
        "return",
        path,
    )
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert (int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")) == (600, 450)
    ax = fig.axes[0]
    np.testing.assert_allclose(ax.lines[1].get_ydata(), 1.0)  # one seed: the line itself
    assert len(ax.collections) == 1  # the min-max band of the three seeds only
    with pytest.raises(ValueError, match="ppo values"):
        plot_learning_curves({"ppo": (steps, np.ones((2, 5)))}, "return")
    with pytest.raises(ValueError, match="nothing to plot"):
        plot_learning_curves({}, "return")
