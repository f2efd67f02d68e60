"""Figures in the style of the paper (Qin et al. 2013), headless, with matplotlib.

| function                 | paper figure        | what it shows                                        |
|--------------------------|---------------------|------------------------------------------------------|
| ``plot_trajectories``    | Figs. 6-9           | robot paths, starts (dots), ends (crosses), contour  |
| ``plot_force_along_path``| Figs. 3b, 3d, 8b    | force magnitudes over time along one robot's path    |
| ``plot_force_profile``   | Fig. 4              | a force component across the contour                 |
| ``plot_compression``     | Fig. 9d             | compression a, stretch b and a * b over time         |
| ``draw_trajectories``    | Figs. 6-9           | the same on an axes of your own (grids of panels)    |

Every function builds a ``matplotlib.figure.Figure`` directly (no pyplot, so no GUI backend
and no global state), returns it, and saves it when ``path`` is given. Saved images are
exactly ``figsize * dpi`` pixels (no tight bounding box), default 6 x 4.5 in at 100 dpi
(6 x 6 for trajectories).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "plot_trajectories",
    "plot_force_along_path",
    "plot_force_profile",
    "plot_compression",
    "draw_trajectories",
    "PATH_COLOURS",
    "new_figure",
    "finish_figure",
    "as_series",
    "label_axes",
]

_VIZ_HINT = "pip install swarm-formation-env[viz]"
PATH_COLOURS: tuple[str, ...] = (  # one colour per robot, cycled (matplotlib's tab10)
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def new_figure(figsize: tuple[float, float], dpi: float) -> Any:
    """An empty headless Figure (constrained layout); ImportError naming the extra without matplotlib."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(f"plots need matplotlib: {_VIZ_HINT}") from exc
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    return fig


def finish_figure(fig: Any, path: str | Path | None) -> Any:
    """Save ``fig`` to ``path`` (parents created) at its own dpi when given; returns ``fig``."""
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=fig.dpi)
    return fig


def _polygon(vertices: Any, name: str) -> np.ndarray:
    """A polygon (M, 2) without padding repeats, closed for plotting (M' + 1, 2)."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 2:
        raise ValueError(f"{name} must be an (M, 2) array of vertices, got shape {v.shape}")
    keep = np.ones(len(v), dtype=bool)
    keep[1:] = np.any(v[1:] != v[:-1], axis=1)
    v = v[keep]
    if not np.all(v[-1] == v[0]):
        v = np.vstack([v, v[:1]])
    return v


def _polygon_list(polygons: Any) -> list[Any]:
    """One polygon (M, 2) or a sequence of them (possibly of different M) -> a list."""
    if isinstance(polygons, np.ndarray):
        return [polygons] if polygons.ndim == 2 else list(polygons)
    items = list(polygons)
    if items and np.ndim(items[0]) == 1:  # a single polygon given as a list of points
        return [np.asarray(items, dtype=np.float64)]
    return items


def as_series(name: str, values: Any, length: int | None = None) -> np.ndarray:
    """``values`` as a 1-D float64 array (of ``length`` when given); ValueError naming ``name``."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 1 or (length is not None and len(a) != length):
        want = f"({length},)" if length is not None else "1-D"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    return a


def _trajectory_inputs(trajectories, contour_vertices, contour_labels, inside):
    """Validated (T, N, 2) paths, closed contours and the end markers' colours (red: outside)."""
    traj = np.asarray(trajectories, dtype=np.float64)
    if traj.ndim != 3 or traj.shape[2] != 2 or len(traj) < 1:
        raise ValueError(f"trajectories must have shape (T, N, 2) with T >= 1, got {traj.shape}")
    contours = [_polygon(c, f"contour_vertices[{k}]") for k, c in enumerate(_polygon_list(contour_vertices))]
    if contour_labels is not None and len(contour_labels) != len(contours):
        raise ValueError(f"contour_labels has {len(contour_labels)} names for {len(contours)} contours")
    N = traj.shape[1]
    end_colour = np.array(["tab:blue"] * N, dtype=object)
    if inside is not None:
        inside = np.asarray(inside, dtype=bool)
        if inside.shape != (N,):
            raise ValueError(f"inside must have shape ({N},), got {inside.shape}")
        end_colour[~inside] = "tab:red"
    return traj, contours, end_colour


def draw_trajectories(
    ax: Any,
    trajectories: np.ndarray,
    contour_vertices: np.ndarray | Sequence[np.ndarray],
    obstacles: Sequence[np.ndarray] = (),
    *,
    title: str = "",
    contour_labels: Sequence[str] | None = None,
    inside: np.ndarray | None = None,
    compact: bool = False,
) -> Any:
    """Draw robot paths on one matplotlib axes, in the style of the paper's Figs. 6-9.

    The building block of :func:`plot_trajectories`, for grids of panels (``swarm-env
    reproduce``'s Fig. 6) and for the CLI's demo. Paths are coloured by robot with
    ``PATH_COLOURS``; starts are black dots, ends crosses (red for robots ending outside).

    Args:
        ax: a matplotlib Axes.
        trajectories: (T, N, 2) world-frame positions over time.
        contour_vertices: the target contour (M, 2), or a list of them; the first solid (the
            final target), any others dashed. Padding repeats are dropped.
        obstacles: polygons (M, 2) drawn filled gray (channel walls included).
        title: axes title.
        contour_labels: legend names for the contours, same length as the list.
        inside: optional (N,) bool, final inside flags.
        compact: thinner lines, smaller markers, no axis labels and no legend (small panels).

    Returns:
        ``ax``.
    """
    traj, contours, end_colour = _trajectory_inputs(trajectories, contour_vertices, contour_labels, inside)
    N = traj.shape[1]
    scale = 0.85 if compact else 1.0
    for k, obs in enumerate(obstacles):
        o = _polygon(obs, f"obstacles[{k}]")
        ax.fill(o[:, 0], o[:, 1], color="0.6", ec="0.35", lw=0.8, zorder=1)
    for k, c in enumerate(contours):
        label = contour_labels[k] if contour_labels is not None else None
        style = (
            {"color": "k", "lw": 1.6 * scale, "ls": "-"}
            if k == 0
            else {"color": "0.45", "lw": scale, "ls": "--"}
        )
        ax.plot(c[:, 0], c[:, 1], zorder=2, label=label, **style)
    for n in range(N):
        colour = PATH_COLOURS[n % len(PATH_COLOURS)]
        ax.plot(
            traj[:, n, 0],
            traj[:, n, 1],
            color=colour,
            lw=0.8 * (0.75 if compact else 1.0),
            alpha=0.85,
            zorder=3,
        )
    ax.scatter(traj[0, :, 0], traj[0, :, 1], s=6 if compact else 14, c="k", zorder=4, label="start")
    ax.scatter(
        traj[-1, :, 0],
        traj[-1, :, 1],
        s=16 if compact else 30,
        marker="x",
        c=list(end_colour),
        zorder=5,
        label="end",
    )
    ax.set_aspect("equal", adjustable="datalim")
    if title:
        ax.set_title(title, fontsize="small" if compact else None)
    if compact:
        ax.tick_params(labelsize="x-small")
    else:
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="best", fontsize="small", framealpha=0.8)
    ax.grid(True, lw=0.3, alpha=0.5)
    return ax


def plot_trajectories(
    trajectories: np.ndarray,
    contour_vertices: np.ndarray | Sequence[np.ndarray],
    obstacles: Sequence[np.ndarray] = (),
    title: str = "",
    path: str | Path | None = None,
    *,
    contour_labels: Sequence[str] | None = None,
    inside: np.ndarray | None = None,
    figsize: tuple[float, float] = (6.0, 6.0),
    dpi: float = 100,
) -> Any:
    """Robot paths as in the paper's Figs. 6-9, as a figure of one axes (see
    :func:`draw_trajectories` for the arguments and for drawing on your own axes).

    Args:
        trajectories, contour_vertices, obstacles, title, contour_labels, inside: as in
            :func:`draw_trajectories`.
        path: save the figure here (PNG, PDF, ... by extension) when given.
        figsize, dpi: figure size in inches and resolution.

    Returns:
        The matplotlib Figure.
    """
    _trajectory_inputs(trajectories, contour_vertices, contour_labels, inside)  # before any figure
    fig = new_figure(figsize, dpi)
    draw_trajectories(
        fig.add_subplot(),
        trajectories,
        contour_vertices,
        obstacles,
        title=title,
        contour_labels=contour_labels,
        inside=inside,
    )
    return finish_figure(fig, path)


def _line_plot(
    x: np.ndarray,
    series: Mapping[str, Any],
    xlabel: str,
    ylabel: str,
    title: str,
    figsize: tuple[float, float],
    dpi: float,
) -> tuple[Any, Any]:
    if not series:
        raise ValueError("nothing to plot: pass at least one named series")
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    for name, values in series.items():
        ax.plot(x, as_series(str(name), values, len(x)), lw=1.3, label=str(name))
    return fig, label_axes(ax, xlabel, ylabel, title)


def label_axes(ax: Any, xlabel: str, ylabel: str, title: str = "") -> Any:
    """The house style of a line plot's axes: labels, optional title, a light grid, a legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_force_along_path(
    times: np.ndarray,
    force_magnitudes: Mapping[str, np.ndarray],
    title: str = "",
    path: str | Path | None = None,
    *,
    ylabel: str = "force magnitude (N)",
    figsize: tuple[float, float] = (6.0, 4.5),
    dpi: float = 100,
) -> Any:
    """Force magnitudes along one robot's path over time (Figs. 3b, 3d, 8b).

    Args:
        times: (T,) seconds.
        force_magnitudes: name -> (T,) magnitudes, e.g. {"attraction": ..., "obstacle": ...,
            "total": ...}.
        title, path, ylabel, figsize, dpi: as in :func:`plot_trajectories`.
    """
    t = as_series("times", times)
    fig, _ = _line_plot(t, force_magnitudes, "t (s)", ylabel, title, figsize, dpi)
    return finish_figure(fig, path)


def plot_force_profile(
    distances: np.ndarray,
    profiles: Mapping[str, np.ndarray],
    title: str = "",
    path: str | Path | None = None,
    *,
    ylabel: str = "force component (N)",
    figsize: tuple[float, float] = (6.0, 4.5),
    dpi: float = 100,
) -> Any:
    """A force component across the contour (Fig. 4): signed distance on the x-axis.

    Args:
        distances: (P,) signed distance to the contour (m): 0 on the contour, negative inside.
        profiles: name -> (P,) the component (e.g. along the outward normal) at each distance.
        title, path, ylabel, figsize, dpi: as in :func:`plot_trajectories`.
    """
    d = as_series("distances", distances)
    fig, ax = _line_plot(
        d, profiles, "signed distance to the contour (m), < 0 inside", ylabel, title, figsize, dpi
    )
    if len(d) and d.min() < 0:
        ax.axvspan(d.min(), min(0.0, d.max()), color="tab:blue", alpha=0.07, lw=0, label="_inside")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axhline(0.0, color="0.5", lw=0.6)
    return finish_figure(fig, path)


def plot_compression(
    times: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    path: str | Path | None = None,
    *,
    title: str = "contour deformation",
    figsize: tuple[float, float] = (6.0, 4.5),
    dpi: float = 100,
) -> Any:
    """Compression a, stretch b and their product a * b over time (Fig. 9d; eq. 62, Theorem 6).

    Args:
        times: (T,) seconds; a, b: (T,) compression across and stretch along the channel.
        path, title, figsize, dpi: as in :func:`plot_trajectories`.
    """
    t = as_series("times", times)
    a = as_series("a", a, len(t))
    b = as_series("b", b, len(t))
    fig, ax = _line_plot(t, {"a": a, "b": b, "a * b": a * b}, "t (s)", "factor", title, figsize, dpi)
    ax.axhline(1.0, color="0.5", lw=0.6, ls=":")
    return finish_figure(fig, path)
