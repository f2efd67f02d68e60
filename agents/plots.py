"""Figures of RL training (matplotlib, headless), built on ``swarm_env.plots``' helpers.

| function                 | what it shows                                          |
|--------------------------|--------------------------------------------------------|
| ``plot_learning_curves`` | training curves: mean and min-max band over seeds      |
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from swarm_env.plots import as_series, finish_figure, label_axes, new_figure

__all__ = ["plot_learning_curves"]


def plot_learning_curves(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    ylabel: str,
    path: str | Path | None = None,
    *,
    xlabel: str = "environment steps",
    title: str = "",
    figsize: tuple[float, float] = (6.0, 4.5),
    dpi: float = 100,
) -> Any:
    """Training curves: name -> (steps (T,), values (T,) or (seeds, T)).

    With several seeds the line is the mean and the band spans the min to max over seeds.

    Args:
        curves: name -> (steps, values).
        ylabel: what the values are (e.g. "fraction inside").
        path, xlabel, title, figsize, dpi: as in ``swarm_env.plots.plot_trajectories``.
    """
    if not curves:
        raise ValueError("nothing to plot: pass at least one named curve")
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    for name, (steps, values) in curves.items():
        x = as_series(f"{name} steps", steps)
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1:
            v = v[None]
        if v.ndim != 2 or v.shape[1] != len(x):
            raise ValueError(f"{name} values must have shape ({len(x)},) or (seeds, {len(x)}), got {v.shape}")
        (line,) = ax.plot(x, v.mean(axis=0), lw=1.4, label=str(name))
        if len(v) > 1:
            ax.fill_between(x, v.min(axis=0), v.max(axis=0), color=line.get_color(), alpha=0.2, lw=0)
    label_axes(ax, xlabel, ylabel, title)
    return finish_figure(fig, path)
