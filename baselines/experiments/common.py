"""What every experiment shares: the settings, one batched run of the paper's controller, the
standard metrics over seeds, and the figure helpers.

Every run drives the paper's controller through the environment: the action is
``SwarmCore.controller_actions()`` (the controller's force after the actuator limit, over
m a_max, in float64), so the applied force is exactly the paper's controller. All seeds of a
run are one batched ``SwarmCore`` with E = seeds (world i seeded ``FIRST_SEED + i``).
Episodes run the full horizon (``converge_speed = 0`` disables the env's early termination on
convergence, an RL convenience), so that "inside over the last 50 s" is PAPER.md's measure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm_env import geometry
from swarm_env.controller import potential_field_components
from swarm_env.vector import SwarmVectorEnv

__all__ = [
    "FIRST_SEED",
    "TAIL_SECONDS",
    "PLOT_EVERY",
    "STANDARD_METRICS",
    "Settings",
    "Run",
    "simulate",
    "first_true",
    "mean_std",
    "summarise",
    "row",
    "find",
    "figure",
    "save",
    "trajectory_figure",
    "subsampled",
]

FIRST_SEED = 0  # world i of every run is seeded FIRST_SEED + i
TAIL_SECONDS = 50.0  # the metrics' inside_fraction_tail window
PLOT_EVERY = 4  # keep one recorded state in PLOT_EVERY for trajectory figures


@dataclass(frozen=True)
class Settings:
    """What to run. ``quick`` shortens horizons and uses fewer seeds (a smoke run, not results).

    Attributes:
        seeds: worlds per run (E), seeded FIRST_SEED, FIRST_SEED + 1, ...
        quick: the quick variant (see ``for_mode``).
        convergence_horizon, transition_horizon, obstacles_horizon, moving_horizon,
        channel_horizon: seconds per episode of each case.
        shapes: the convergence shapes.
        channel_shapes: the shapes sent through the channel.
        dpi: resolution of the PNG figures.
    """

    seeds: int = 5
    quick: bool = False
    convergence_horizon: float = 300.0
    transition_horizon: float = 60.0
    obstacles_horizon: float = 150.0
    moving_horizon: float = 200.0
    channel_horizon: float = 320.0
    shapes: tuple[str, ...] = ("triangle", "square", "pentagon", "star")
    channel_shapes: tuple[str, ...] = ("square", "triangle")
    dpi: int = 90

    @classmethod
    def for_mode(cls, quick: bool = False, seeds: int | None = None) -> Settings:
        """The full settings, or the quick ones (2 seeds, horizons cut to about a third)."""
        if quick:
            return cls(
                seeds=2 if seeds is None else int(seeds),
                quick=True,
                convergence_horizon=60.0,
                transition_horizon=60.0,
                obstacles_horizon=120.0,
                moving_horizon=100.0,
                channel_horizon=280.0,
            )
        return cls(seeds=5 if seeds is None else int(seeds))


@dataclass
class Run:
    """The record of one batched run of the paper's controller.

    Shapes: times (T + 1,); positions (T + 1, E, N, 2); inside, contact (T + 1, E, N) bool;
    contours (T + 1, E, M, 2) world-frame vertices (padded); origin, velocity (T + 1, E, 2);
    compression, pressure (T + 1, E); probe name -> (T + 1,) force magnitudes of one robot;
    final_forces name -> (E, N, 2) the controller's components at the end.
    """

    scenario: Any
    times: np.ndarray
    positions: np.ndarray
    inside: np.ndarray
    contact: np.ndarray
    contours: np.ndarray
    origin: np.ndarray
    velocity: np.ndarray
    compression: np.ndarray
    pressure: np.ndarray
    metrics: list[dict]
    obstacles: list[np.ndarray]
    probe: dict[str, np.ndarray] = field(default_factory=dict)
    final_forces: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0


PROBE_FORCES = ("attraction", "repulsion", "member", "obstacle", "total")


def simulate(scenario: str, seeds: int, probe: tuple[int, int] | None = None, **overrides) -> Run:
    """Run the paper's controller on ``seeds`` worlds of a scenario for its whole horizon.

    Args:
        scenario: a registered scenario name.
        seeds: E, the number of worlds (world i seeded FIRST_SEED + i).
        probe: (world, robot) whose force components are recorded each step (Figs. 3, 8b).
        overrides: scenario overrides (shape, horizon, attraction, ...).
    """
    start = time.perf_counter()
    venv = SwarmVectorEnv(
        num_worlds=seeds, scenario=scenario, seed=FIRST_SEED, converge_speed=0.0, **overrides
    )
    venv.reset()
    core, world = venv.core, venv.world
    sc = core.scenario
    T, E, N = core.max_cycles, world.num_worlds, world.num_robots
    M = world.contour_vertices.shape[1]
    rec = {
        "positions": np.empty((T + 1, E, N, 2)),
        "inside": np.empty((T + 1, E, N), dtype=bool),
        "contact": np.empty((T + 1, E, N), dtype=bool),
        "contours": np.empty((T + 1, E, M, 2)),
        "origin": np.empty((T + 1, E, 2)),
        "velocity": np.empty((T + 1, E, 2)),
        "compression": np.empty((T + 1, E)),
        "pressure": np.empty((T + 1, E)),
    }
    probe_rec = {k: np.empty(T + 1) for k in PROBE_FORCES} if probe is not None else {}
    times = np.empty(T + 1)

    def record(k: int) -> None:
        times[k] = world.time[0]
        rec["positions"][k] = world.positions
        rec["inside"][k] = world.inside
        rec["contact"][k] = core.obstacle_contact
        rec["contours"][k] = world.contour_vertices
        rec["origin"][k] = world.origin
        rec["velocity"][k] = world.target_velocity
        rec["compression"][k] = world.compression
        rec["pressure"][k] = world.pressure
        if probe is not None:
            e, r = probe
            comps = potential_field_components(world, sc.params, sc.variants)
            for name in PROBE_FORCES[:-1]:
                probe_rec[name][k] = np.linalg.norm(comps[name][e, r])
            probe_rec["total"][k] = np.linalg.norm(sum(comps[n][e, r] for n in comps))

    record(0)
    for k in range(1, T + 1):
        core.step(venv.controller_actions())
        record(k)
    metrics = [core.metrics.summary(e) for e in range(E)]
    final_forces = potential_field_components(world, sc.params, sc.variants)  # (E, N, 2) each
    return Run(
        scenario=sc,
        times=times,
        metrics=metrics,
        obstacles=[np.array(o) for o in world.obstacle_polygons],
        probe=probe_rec,
        final_forces=final_forces,
        seconds=time.perf_counter() - start,
        **rec,
    )


def first_true(mask: np.ndarray, times: np.ndarray) -> np.ndarray:
    """First time each column of ``mask`` (T, ...) is True, NaN if never."""
    any_ = mask.any(axis=0)
    idx = np.argmax(mask, axis=0)
    return np.where(any_, times[idx], np.nan)


def subsampled(positions: np.ndarray) -> np.ndarray:
    """Every PLOT_EVERY-th recorded state of one world's paths (T + 1, N, 2), and the last."""
    return np.concatenate([positions[::PLOT_EVERY], positions[-1:]])


# ====================================================================== statistics
def mean_std(values) -> dict[str, Any]:
    """Mean and (population) std over the runs whose value is defined, and how many those are."""
    v = np.array([float(x) for x in values if x is not None and np.isfinite(float(x))])
    if len(v) == 0:
        return {"mean": None, "std": None, "n": 0, "of": len(values)}
    return {"mean": float(v.mean()), "std": float(v.std()), "n": int(len(v)), "of": len(values)}


STANDARD_METRICS = (
    "inside_fraction_tail",
    "inside_fraction",
    "all_inside_time",
    "collisions",
    "min_separation",
    "obstacle_contacts",
    "uniformity",
)


def summarise(metrics: list[dict]) -> dict[str, dict]:
    """The standard metrics over seeds: name -> {"mean", "std", "n", "of"}."""
    return {name: mean_std([m[name] for m in metrics]) for name in STANDARD_METRICS}


def row(case: str, variant: str, run: Run, extra: dict[str, Any], note: str = "") -> dict[str, Any]:
    """One row of the results table: the standard metrics over seeds and the case's numbers."""
    return {
        "case": case,
        "variant": variant,
        "runs": len(run.metrics),
        "horizon_s": float(run.scenario.horizon),
        "stats": summarise(run.metrics),
        "per_seed": run.metrics,
        "extra": extra,
        "extra_text": note,
        "seconds": round(run.seconds, 1),
    }


def find(rows: list[dict], case: str, variant: str | None = None) -> list[dict]:
    """The rows of a case (and of a variant, by prefix)."""
    return [r for r in rows if r["case"] == case and (variant is None or r["variant"].startswith(variant))]


# ====================================================================== figures
def figure(figsize: tuple[float, float], dpi: float):
    """A headless matplotlib Figure (no pyplot)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


def save(fig, out: Path, name: str) -> str:
    """Write ``fig`` to out/name at its own dpi; returns ``name``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / name, dpi=fig.dpi)
    return name


def trajectory_figure(
    traj: np.ndarray,
    contours: list[np.ndarray],
    labels: list[str],
    obstacles: list[np.ndarray],
    inside: np.ndarray,
    title: str,
    out: Path,
    name: str,
    dpi: float,
    extra=None,
) -> str:
    """One world's paths with ``swarm_env.plots.plot_trajectories`` (Figs. 6-9 style); the
    contours after the first in distinct colours; ``extra(ax)`` draws more."""
    from swarm_env.plots import plot_trajectories

    fig = plot_trajectories(
        traj,
        [geometry.unique_vertices(c) for c in contours],
        obstacles,
        title,
        contour_labels=labels,
        inside=inside,
        figsize=(5.5, 5.5),
        dpi=dpi,
    )
    ax = fig.axes[0]
    ax.title.set_fontsize("small")
    styles = (("tab:green", "--"), ("tab:purple", "-."), ("tab:brown", ":"), ("0.45", "--"))
    for line, (colour, ls) in zip(ax.lines[1 : len(contours)], styles, strict=False):
        line.set_color(colour)  # tell the earlier contours apart
        line.set_linestyle(ls)
    if extra is not None:
        extra(ax)
    ax.legend(loc="best", fontsize="x-small", framealpha=0.8)
    return save(fig, out, name)
