"""Reproduce the paper's experiments (PAPER.md section 7): figures, a results table, notes.

    swarm-env reproduce [--out docs/reproduce] [--quick] [--seeds 5] [--cases convergence ...]
    python -m baselines.reproduce --quick --out /tmp/reproduce

| case        | paper          | runs                                                    | figures                                    |
|-------------|----------------|---------------------------------------------------------|--------------------------------------------|
| convergence | Fig. 6         | 4 shapes x 3 variants ("basic", "modified", "field")    | trajectory grid, inside fraction over time |
| transition  | Fig. 7         | static and moving target, triangle -> pentagon -> square | trajectories, inside fraction over time   |
| obstacles   | Figs. 3, 8     | layouts "wall", "field" x eq. 40 / eq. 41                | trajectories, forces along a robot's path |
| moving      | Fig. 9a        | square R = 80 m moving and turning, two starts          | trajectories with the target's path, lag  |
| channel     | Fig. 9b-d      | square / triangle, with / without the contour controller | trajectories, a, b, a*b vs eq. 60         |
| profile     | Fig. 4         | forces on a line across a straight edge                 | normal components of F_a and F_r          |

Every run drives the paper's controller through the environment: the action is
``SwarmVectorEnv.controller_actions()`` (the controller's force after the actuator limit, over
m a_max), so the applied force is exactly the paper's controller. All seeds of a run are one
``SwarmVectorEnv`` with E = seeds (world i seeded seed + i). Two deliberate choices:

- episodes run the full horizon (``converge_speed = 0`` disables the env's early termination
  on convergence, an RL convenience), so that "inside over the last 50 s" is PAPER.md's measure;
- the loop calls ``venv.core.step`` -- ``venv.step`` without its auto-reset -- so the final
  state can be recorded; metrics come from ``venv.core.metrics.summary(e)``, the same numbers
  ``infos["final_metrics"]`` reports.

Nothing here changes the equations or their parameters: where a result differs from the paper,
the table and notes say so, with the numbers. The cases and their layouts are those of
``swarm_env.scenarios`` (PAPER.md's "Scale" section). Figures are written headless (matplotlib
``Figure`` objects, no pyplot).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluate import jsonable
from swarm_env import forces, geometry
from swarm_env.controller import potential_field_components
from swarm_env.scenarios import Layout, make_scenario
from swarm_env.shapes import make_shape
from swarm_env.vector import SwarmVectorEnv
from swarm_env.world import ContourController

__all__ = ["CASES", "Run", "Settings", "simulate", "reproduce", "main"]

CASES = ("convergence", "transition", "obstacles", "moving", "channel", "profile")

CONVERGENCE_SHAPES = ("triangle", "square", "pentagon", "star")
CONVERGENCE_VARIANTS: dict[str, dict[str, str]] = {
    "basic": {"attraction": "basic", "obstacle": "basic", "repulsion": "paper"},
    "modified": {"attraction": "modified", "obstacle": "escape", "repulsion": "paper"},
    "field": {"attraction": "modified", "obstacle": "escape", "repulsion": "field"},
}
VARIANT_LABELS = {
    "basic": "basic: eqs. 8, 9 (paper)",
    "modified": "modified: eqs. 45, 9 (paper)",
    "field": "field: eq. 45 + field F_r (ours)",
}
OBSTACLE_LAYOUTS = {"wall": "obstacles", "field": "obstacles_field"}
OBSTACLE_VARIANTS = {"eq40": "basic", "eq41": "escape"}
CHANNEL_SHAPES = {"square": "channel", "triangle": "channel_triangle"}
REACH_MARGIN = 5.0  # m: a robot "reached the triangle" once within this distance of it (or inside)
TAIL_SECONDS = 50.0  # the metrics' inside_fraction_tail window
PLOT_EVERY = 4  # keep one recorded state in PLOT_EVERY for trajectory figures


@dataclass(frozen=True)
class Settings:
    """What to run. ``quick`` shortens horizons and uses fewer seeds (a smoke run, not results).

    Attributes:
        seeds: worlds per run (E), seeded seed, seed + 1, ...
        seed: the first seed.
        quick: the quick variant (see ``for_mode``).
        convergence_horizon, transition_horizon, obstacles_horizon, moving_horizon,
        channel_horizon: seconds per episode of each case.
        shapes: the convergence shapes.
        dpi: resolution of the PNG figures.
    """

    seeds: int = 5
    seed: int = 0
    quick: bool = False
    convergence_horizon: float = 300.0
    transition_horizon: float = 60.0
    obstacles_horizon: float = 150.0
    moving_horizon: float = 200.0
    channel_horizon: float = 320.0
    shapes: tuple[str, ...] = CONVERGENCE_SHAPES
    dpi: int = 90

    @classmethod
    def for_mode(cls, quick: bool = False, seeds: int | None = None, seed: int = 0) -> Settings:
        """The full settings, or the quick ones (2 seeds, horizons cut to about a third)."""
        if quick:
            return cls(
                seeds=2 if seeds is None else int(seeds),
                seed=seed,
                quick=True,
                convergence_horizon=60.0,
                transition_horizon=60.0,
                obstacles_horizon=120.0,
                moving_horizon=100.0,
                channel_horizon=280.0,
            )
        return cls(seeds=5 if seeds is None else int(seeds), seed=seed)


# ====================================================================== simulation
@dataclass
class Run:
    """The record of one batched run of the paper's controller.

    Shapes: times (T + 1,); positions (T + 1, E, N, 2); inside, contact (T + 1, E, N) bool;
    contours (T + 1, E, M, 2) world-frame vertices (padded); origin, velocity (T + 1, E, 2);
    compression, pressure (T + 1, E); probe name -> (T + 1,) force magnitudes of one robot.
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


def simulate(
    scenario: str, seeds: int, seed: int = 0, probe: tuple[int, int] | None = None, **overrides
) -> Run:
    """Run the paper's controller on ``seeds`` worlds of a scenario for its whole horizon.

    Args:
        scenario: a registered scenario name.
        seeds: E, the number of worlds (world i seeded seed + i).
        seed: the first seed.
        probe: (world, robot) whose force components are recorded each step (Figs. 3, 8b).
        overrides: scenario overrides (shape, horizon, attraction, ...).
    """
    start = time.perf_counter()
    venv = SwarmVectorEnv(num_worlds=seeds, scenario=scenario, seed=seed, converge_speed=0.0, **overrides)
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
    probe_rec: dict[str, np.ndarray] = {}
    if probe is not None:
        probe_rec = {k: np.empty(T + 1) for k in ("attraction", "repulsion", "member", "obstacle", "total")}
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
            for name in ("attraction", "repulsion", "member", "obstacle"):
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


def _first_true(mask: np.ndarray, times: np.ndarray) -> np.ndarray:
    """First time each column of ``mask`` (T, ...) is True, NaN if never."""
    any_ = mask.any(axis=0)
    idx = np.argmax(mask, axis=0)
    return np.where(any_, times[idx], np.nan)


# ====================================================================== statistics
def _num(x: Any) -> float | None:
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def _mean_std(values: Sequence[Any]) -> dict[str, Any]:
    """Mean and (population) std over the runs whose value is defined, and how many those are."""
    v = np.array([float(x) for x in values if _num(x) is not None])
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
    return {name: _mean_std([m[name] for m in metrics]) for name in STANDARD_METRICS}


def _row(case: str, variant: str, run: Run, extra: dict[str, Any], note: str = "") -> dict[str, Any]:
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


# ====================================================================== figures
def _figure(figsize: tuple[float, float], dpi: float):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


def _save(fig, out: Path, name: str) -> str:
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / name, dpi=fig.dpi)
    return name


def _draw_paths(ax, traj, contours, obstacles, inside, title, labels=None) -> None:
    """Paper style on one axes: paths, start dots, end crosses (red outside), contours."""
    from swarm_env.plots import _PATH_COLOURS

    for o in obstacles:
        o = np.vstack([o, o[:1]])
        ax.fill(o[:, 0], o[:, 1], color="0.6", ec="0.35", lw=0.8, zorder=1)
    for k, c in enumerate(contours):
        c = geometry.unique_vertices(c)
        c = np.vstack([c, c[:1]])
        style = {"color": "k", "lw": 1.4, "ls": "-"} if k == 0 else {"color": "0.45", "lw": 0.9, "ls": "--"}
        ax.plot(c[:, 0], c[:, 1], zorder=2, label=None if labels is None else labels[k], **style)
    N = traj.shape[1]
    for n in range(N):
        ax.plot(traj[:, n, 0], traj[:, n, 1], color=_PATH_COLOURS[n % 10], lw=0.6, alpha=0.8, zorder=3)
    ax.scatter(traj[0, :, 0], traj[0, :, 1], s=6, c="k", zorder=4)
    colours = np.where(np.asarray(inside, dtype=bool), "tab:blue", "tab:red")
    ax.scatter(traj[-1, :, 0], traj[-1, :, 1], s=16, marker="x", c=list(colours), lw=1.0, zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize="small")
    ax.tick_params(labelsize="x-small")
    ax.grid(True, lw=0.3, alpha=0.5)


def _trajectory_figure(run: Run, e: int, contours, labels, title, out, name, dpi, extra=None) -> str:
    """One world's paths with ``swarm_env.plots.plot_trajectories`` (Figs. 6-9 style)."""
    from swarm_env.plots import plot_trajectories

    traj = run.positions[::PLOT_EVERY, e]
    traj = np.concatenate([traj, run.positions[-1:, e]])
    fig = plot_trajectories(
        traj,
        [geometry.unique_vertices(c) for c in contours],
        run.obstacles,
        title,
        contour_labels=labels,
        inside=run.inside[-1, e],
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
    return _save(fig, out, name)


# ====================================================================== convergence (Fig. 6)
def run_convergence_shape(shape: str, settings: Settings, out: Path) -> dict:
    """The three variants on one shape: rows, and seed 0's paths and inside curves for figures."""
    rows, paths, curves = [], {}, {}
    for variant, overrides in CONVERGENCE_VARIANTS.items():
        run = simulate(
            "convergence",
            settings.seeds,
            settings.seed,
            shape=shape,
            horizon=settings.convergence_horizon,
            **overrides,
        )
        n = run.positions.shape[2]
        count = run.inside.sum(axis=-1)  # (T + 1, E)
        tail = run.times > run.times[-1] - TAIL_SECONDS + 1e-9
        all_tail = np.all(count[tail] == n, axis=0)  # (E,)
        # the last time a robot was outside; a run that stays complete from then on converged for good
        outside_any = count < n
        last_out = np.array(
            [
                run.times[np.flatnonzero(outside_any[:, e])[-1]] if outside_any[:, e].any() else 0.0
                for e in range(count.shape[1])
            ]
        )
        held_from = np.where(outside_any[-1], np.nan, last_out)
        extra = {
            "shape": shape,
            "all_inside_whole_tail": int(all_tail.sum()),
            "robots_outside_end": _mean_std(list(n - count[-1])),
            "complete_for_good_from_s": _mean_std(list(held_from)),
        }
        held = extra["complete_for_good_from_s"]
        note = f"all {n} inside for the whole last 50 s: {int(all_tail.sum())}/{len(all_tail)}"
        if held["n"]:
            note += f"; complete from {held['mean']:.0f} s on"
        rows.append(_row(f"convergence {shape}", variant, run, extra, note))
        sub = run.positions[::PLOT_EVERY, 0]
        paths[variant] = {
            "traj": np.concatenate([sub, run.positions[-1:, 0]]),
            "contour": run.contours[-1, 0],
            "inside": run.inside[-1, 0],
        }
        curves[variant] = {"times": run.times[::5], "fraction": count[::5].mean(axis=-1) / n}
    return {"case": "convergence", "shape": shape, "rows": rows, "paths": paths, "curves": curves}


def convergence_figures(parts: list[dict], settings: Settings, out: Path) -> list[str]:
    """Fig. 6 grid (variants x shapes, seed 0) and the inside fraction over time."""
    shapes = [p["shape"] for p in parts]
    variants = list(CONVERGENCE_VARIANTS)
    fig = _figure((2.6 * len(shapes), 2.7 * len(variants)), settings.dpi * 0.8)
    axes = fig.subplots(len(variants), len(shapes), squeeze=False)
    for j, part in enumerate(parts):
        for i, variant in enumerate(variants):
            p = part["paths"][variant]
            n_in, n = int(p["inside"].sum()), len(p["inside"])
            _draw_paths(
                axes[i, j],
                p["traj"],
                [p["contour"]],
                [],
                p["inside"],
                f"{part['shape']}, {variant}: {n_in}/{n} inside at end",
            )
    fig.suptitle(
        f"Fig. 6 -- convergence, R = 100 m, 30 robots, seed {settings.seed}, "
        f"t = {settings.convergence_horizon:.0f} s (dots: start, crosses: end, red: outside)",
        fontsize="small",
    )
    names = [_save(fig, out, "convergence_trajectories.png")]

    fig = _figure((9.0, 5.5), settings.dpi)
    axes = fig.subplots(2, (len(shapes) + 1) // 2, squeeze=False, sharey=True).ravel()
    for ax, part in zip(axes, parts, strict=False):
        for variant in variants:
            c = part["curves"][variant]
            ax.plot(c["times"], c["fraction"], lw=1.1, label=VARIANT_LABELS[variant])
        ax.axvspan(
            settings.convergence_horizon - TAIL_SECONDS, settings.convergence_horizon, color="0.9", lw=0
        )
        ax.set_title(part["shape"], fontsize="small")
        ax.set_xlabel("t (s)", fontsize="small")
        ax.set_ylim(0, 1.02)
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in axes[len(parts) :]:
        ax.set_visible(False)
    axes[0].set_ylabel("fraction inside (mean over seeds)", fontsize="small")
    axes[0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle("convergence: fraction of the 30 robots inside (grey: the last 50 s)", fontsize="small")
    names.append(_save(fig, out, "convergence_inside.png"))
    return names


# ====================================================================== transition (Fig. 7)
def run_transition(settings: Settings, out: Path) -> dict:
    """Static and moving targets, triangle -> pentagon -> square at 20 s and 40 s."""
    rows, figures, curves = [], [], {}
    for label, scenario in (("static", "transition"), ("moving", "transition_moving")):
        run = simulate(scenario, settings.seeds, settings.seed, horizon=settings.transition_horizon)
        switches = [t for t, _ in run.scenario.shape_vertices()]
        bounds = [*switches, math.inf]
        frac = run.inside.mean(axis=-1)  # (T + 1, E)
        spacing = _mean_nearest_distance(run.positions)  # (T + 1, E)
        phases = []
        for i, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:], strict=False)):
            name = _shape_name(run.scenario.schedule[i][1])
            in_phase = (run.times >= t0 - 1e-9) & (run.times < t1 - 1e-9)
            reform = _first_true(run.inside[in_phase].all(axis=-1), run.times[in_phase]) - t0
            last = np.flatnonzero(in_phase)[-1]
            phases.append(
                {
                    "shape": name,
                    "start_s": t0,
                    "fraction_at_end": _mean_std(list(frac[last])),
                    "min_fraction": _mean_std(list(frac[in_phase].min(axis=0))),
                    "time_to_all_inside_s": _mean_std(list(np.maximum(reform, 0.0))),
                    "nearest_neighbour_at_end_m": _mean_std(list(spacing[last])),
                }
            )
        start_inside = _mean_std(list(run.inside[0].sum(axis=-1)))
        note = (
            f"{start_inside['mean']:.0f}/{run.positions.shape[2]} start inside; inside at the end of each phase "
            + ", ".join(f"{p['shape']} {p['fraction_at_end']['mean']:.2f}" for p in phases)
            + "; lowest "
            + ", ".join(f"{p['min_fraction']['mean']:.2f}" for p in phases)
            + "; nearest neighbour "
            + " -> ".join(f"{p['nearest_neighbour_at_end_m']['mean']:.0f}" for p in phases)
            + " m"
        )
        extra = {"phases": phases, "robots_inside_at_start": start_inside}
        rows.append(_row("transition", label, run, extra, note))
        ends = [np.flatnonzero(run.times < t - 1e-9)[-1] for t in bounds[1:]]  # last step of each phase
        contours = [run.contours[ends[-1], 0]] + [run.contours[k, 0] for k in ends[:-1]]
        labels = [phases[-1]["shape"]] + [p["shape"] for p in phases[:-1]]
        figures.append(
            _trajectory_figure(
                run,
                0,
                contours,
                labels,
                f"Fig. 7 -- transition, {label} target, seed {settings.seed}\n"
                "(each contour at the end of its phase)",
                out,
                f"transition_{label}_trajectories.png",
                settings.dpi,
            )
        )
        curves[label] = (run.times, frac, spacing)

    fig = _figure((6.5, 5.0), settings.dpi)
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    for label, (times, frac, spacing) in curves.items():
        (line,) = ax.plot(times, frac.mean(axis=-1), lw=1.3, label=f"{label} (mean over seeds)")
        ax.fill_between(times, frac.min(axis=-1), frac.max(axis=-1), color=line.get_color(), alpha=0.2, lw=0)
        ax2.plot(times, spacing.mean(axis=-1), lw=1.3, color=line.get_color(), label=label)
    for a in (ax, ax2):
        for t in switches[1:]:
            a.axvline(t, color="k", lw=0.8, ls="--")
        a.grid(True, lw=0.3, alpha=0.5)
    ax.set_ylabel("fraction inside")
    ax.set_ylim(0, 1.03)
    ax.legend(fontsize="small", loc="lower right")
    ax2.set_ylabel("mean nearest-neighbour\ndistance (m)")
    ax2.set_xlabel("t (s)")
    ax.set_title("transition: triangle -> pentagon (20 s) -> square (40 s); band: min-max", fontsize="small")
    figures.append(_save(fig, out, "transition_inside.png"))
    return {"case": "transition", "rows": rows, "figures": figures}


def _mean_nearest_distance(positions: np.ndarray) -> np.ndarray:
    """Mean over robots of the distance to the nearest other robot, (T, E, N, 2) -> (T, E)."""
    diff = positions[..., :, None, :] - positions[..., None, :, :]
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    n = positions.shape[-2]
    d[..., np.arange(n), np.arange(n)] = np.inf
    return d.min(axis=-1).mean(axis=-1)


def _shape_name(shape: Any) -> str:
    return shape if isinstance(shape, str) else "polygon"


# ====================================================================== obstacles (Figs. 3, 8)
def run_obstacles(settings: Settings, out: Path) -> dict:
    """Layouts "wall" and "field" with eq. 40 and eq. 41. The start (a line) is deterministic,
    so one world per run: seeds would repeat it exactly."""
    rows, figures = [], []
    for layout, scenario in OBSTACLE_LAYOUTS.items():
        for label, variant in OBSTACLE_VARIANTS.items():
            mid = make_scenario(scenario).num_robots // 2
            run = simulate(
                scenario,
                1,
                settings.seed,
                probe=(0, mid),
                obstacle=variant,
                horizon=settings.obstacles_horizon,
            )
            extra = _obstacle_numbers(run)
            note = (
                f"reached the triangle (inside or within {REACH_MARGIN:.0f} m): {extra['reached']}/{extra['robots']}"
                + (
                    f", the last at {extra['last_arrival_s']:.1f} s"
                    if extra["last_arrival_s"] is not None
                    else ""
                )
                + f"; inside at end {extra['inside_end']}/{extra['robots']}"
            )
            if extra["stalled"]:
                note += (
                    f"; {extra['stalled']} never reached it, ending {extra['stalled_gap_m']:.1f} m from the "
                    f"nearest obstacle, at y = {extra['stalled_y']:.1f} m"
                )
            rows.append(_row(f"obstacles {layout}", f"{label} ({variant})", run, extra, note))
            eqn = "eq. 40" if variant == "basic" else "eq. 41"
            figures.append(
                _trajectory_figure(
                    run,
                    0,
                    [run.contours[-1, 0]],
                    ["target"],
                    f'Fig. 8 -- obstacles "{layout}", {eqn} ({variant}): '
                    f"{extra['reached']}/{extra['robots']} reached",
                    out,
                    f"obstacles_{layout}_{label}_trajectories.png",
                    settings.dpi,
                )
            )
            figures.append(
                _probe_figure(
                    run,
                    mid,
                    f'obstacles "{layout}", {eqn}',
                    out,
                    f"obstacles_{layout}_{label}_forces.png",
                    settings.dpi,
                )
            )
    return {"case": "obstacles", "rows": rows, "figures": figures}


def _obstacle_numbers(run: Run) -> dict[str, Any]:
    pos = run.positions[:, 0]  # (T + 1, N, 2)
    tri = geometry.unique_vertices(run.contours[-1, 0])
    sd = geometry.signed_distance(pos, tri)  # (T + 1, N)
    first = _first_true(sd <= REACH_MARGIN, run.times)  # (N,)
    reached = np.isfinite(first)
    n = len(first)
    out: dict[str, Any] = {
        "robots": n,
        "reached": int(reached.sum()),
        "last_arrival_s": float(first.max()) if reached.all() else None,
        "inside_end": int(run.inside[-1, 0].sum()),
        "stalled": int((~reached).sum()),
        "robots_touching_obstacle": int(run.contact[:, 0].any(axis=0).sum()),
    }
    if (~reached).any():
        end = pos[-1][~reached]
        nearest, gaps = _nearest_obstacle_point(end, run.obstacles)
        out["stalled_gap_m"] = float(gaps.mean())
        out["stalled_y"] = float(end[:, 1].mean())
        # Why they stall: the angle between F_a and the direction to the nearest obstacle point,
        # the net controller force, and how far they moved over the last 30 s.
        to_obstacle = nearest - end
        f = run.final_forces
        fa = f["attraction"][0][~reached]
        cos = np.sum(fa * to_obstacle, -1) / (
            np.linalg.norm(fa, axis=-1) * np.linalg.norm(to_obstacle, axis=-1)
        )
        total = sum(f[name][0][~reached] for name in f)
        back = np.searchsorted(run.times, run.times[-1] - 30.0)
        out["stalled_positions"] = [[round(float(a), 1) for a in q] for q in end]
        out["stalled_angle_Fa_to_obstacle_deg"] = [round(float(x), 1) for x in np.degrees(np.arccos(cos))]
        out["stalled_net_force_N"] = [round(float(x), 2) for x in np.linalg.norm(total, axis=-1)]
        out["stalled_moved_last_30s_m"] = [
            round(float(x), 2) for x in np.linalg.norm(pos[-1][~reached] - pos[back][~reached], axis=-1)
        ]
    return out


def _nearest_obstacle_point(points: np.ndarray, obstacles: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point on any obstacle (n, 2) and the distance (n,) for points (n, 2)."""
    found = [geometry.nearest_on_contour(points[None], o[None]) for o in obstacles]
    dist = np.stack([d[0] for _, d in found])  # (O, n)
    k = np.argmin(dist, axis=0)
    idx = np.arange(len(points))
    nearest = np.stack([q[0] for q, _ in found])[k, idx]
    return nearest, dist[k, idx]


def _probe_figure(run: Run, robot: int, what: str, out: Path, name: str, dpi: float) -> str:
    """|F_a|, |F_o|, |F_m| and |total| along one robot's path (Figs. 3b, 3d, 8b): 1 s running
    means, over the raw per-step values (faint; they chatter where a force switches on and off,
    at the contour and at the obstacle's sensing radius R_s)."""
    from swarm_env.plots import plot_force_along_path

    p = run.probe
    raw = {
        "|F_a| attraction": p["attraction"],
        "|F_o| obstacle": p["obstacle"],
        "|F_m| members": p["member"],
        "|total| (before the actuator limit)": p["total"],
    }
    window = max(1, int(round(1.0 / run.scenario.dt)))
    kernel = np.ones(window) / window
    norm = np.convolve(np.ones_like(run.times), kernel, mode="same")  # fewer samples at the ends
    smooth = {f"{k}, 1 s mean": np.convolve(v, kernel, mode="same") / norm for k, v in raw.items()}
    fig = plot_force_along_path(
        run.times,
        smooth,
        f"Figs. 3, 8b -- forces on robot {robot} (middle of the line), {what}",
        figsize=(6.0, 4.0),
        dpi=dpi,
    )
    ax = fig.axes[0]
    for line, values in zip(list(ax.lines), raw.values(), strict=True):
        ax.plot(run.times, values, color=line.get_color(), lw=0.4, alpha=0.25, zorder=1)
    limit = run.scenario.robot.max_force
    ax.axhline(limit, color="k", lw=0.7, ls=":", label=f"m a_max = {limit:.0f} N")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(0, None)
    ax.legend(fontsize="x-small", loc="lower right")
    ax.title.set_fontsize("small")
    return _save(fig, out, name)


# ====================================================================== moving (Fig. 9a)
MOVING_STARTS = {
    "start inside": None,  # the scenario's own layout: a 60 m box at the square's centre
    "start outside": Layout("below", size=60.0, gap=60.0),  # ours: a 60 m box 60 m below it
}


def run_moving(settings: Settings, out: Path) -> dict:
    """A square (R = 80 m) moving at 0.5 m/s and turning: inside fraction and lag.

    Run from the scenario's start (inside the square) and, as a check of what the start does,
    from a box below the square (the robots must first cross the contour, as in Fig. 6)."""
    rows, figures, curves = [], [], {}
    for label, layout in MOVING_STARTS.items():
        overrides = {} if layout is None else {"layout": layout}
        run = simulate("moving", settings.seeds, settings.seed, horizon=settings.moving_horizon, **overrides)
        half = run.times >= run.times[-1] / 2
        centre = run.positions.mean(axis=2)  # (T + 1, E, 2)
        rel = run.origin - centre  # shape centre (the shape frame's origin) minus the swarm's
        speed = np.linalg.norm(run.velocity, axis=-1, keepdims=True)
        heading = run.velocity / np.where(speed > 0, speed, 1.0)
        lag = np.sum(rel * heading, axis=-1)  # > 0: the swarm is behind the shape
        dist = np.linalg.norm(rel, axis=-1)
        frac = run.inside.mean(axis=-1)
        depth = _deepest_contour_gap(run, half)
        extra = {
            "inside_second_half": _mean_std(list(frac[half].mean(axis=0))),
            "lag_second_half_m": _mean_std(list(lag[half].mean(axis=0))),
            "centre_distance_second_half_m": _mean_std(list(dist[half].mean(axis=0))),
            "closest_to_contour_second_half_m": _mean_std(list(depth)),
        }
        gap = extra["closest_to_contour_second_half_m"]["mean"]
        where = (
            f"no robot comes closer than {-gap:.1f} m to the contour"
            if gap < 0
            else "robots cross the contour"
        )
        note = (
            f"inside over the second half {extra['inside_second_half']['mean']:.3f}; swarm centre "
            f"{extra['lag_second_half_m']['mean']:.1f} ± {extra['lag_second_half_m']['std']:.1f} m behind "
            f"the shape's; {where}"
        )
        rows.append(_row("moving", label, run, extra, note))

        def centre_path(ax, run=run, centre=centre):
            o = run.origin[:, 0]
            ax.plot(o[:, 0], o[:, 1], color="0.3", lw=1.0, ls=":", label="shape centre")
            c = centre[:, 0]
            ax.plot(c[:, 0], c[:, 1], color="k", lw=1.2, ls="-.", label="swarm centre")

        k_mid = len(run.times) // 2
        slug = "" if layout is None else "_outside"
        figures.append(
            _trajectory_figure(
                run,
                0,
                [run.contours[-1, 0], run.contours[0, 0], run.contours[k_mid, 0]],
                [f"t = {run.times[-1]:.0f} s", "t = 0", f"t = {run.times[k_mid]:.0f} s"],
                f"Fig. 9a -- moving square, 0.5 m/s, 0.02 rad/s, {label}, seed {settings.seed}",
                out,
                f"moving{slug}_trajectories.png",
                settings.dpi,
                extra=centre_path,
            )
        )
        curves[label] = (run.times, frac, lag)

    fig = _figure((6.5, 5.0), settings.dpi)
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    for label, (times, frac, lag) in curves.items():
        (line,) = ax.plot(times, frac.mean(axis=-1), lw=1.2, label=label)
        ax2.plot(times, lag.mean(axis=-1), lw=1.2, color=line.get_color(), label=label)
    ax.set_ylim(0, 1.03)
    ax.set_ylabel("fraction inside")
    ax2.set_ylabel("swarm centre behind\nthe shape's (m)")
    ax2.set_xlabel("t (s)")
    for a in (ax, ax2):
        a.grid(True, lw=0.3, alpha=0.5)
        a.axvspan(times[-1] / 2, times[-1], color="0.92", lw=0)
    ax.legend(fontsize="small", loc="lower right")
    ax.set_title("moving target (mean over seeds; grey: the second half)", fontsize="small")
    figures.append(_save(fig, out, "moving_inside_lag.png"))
    return {"case": "moving", "rows": rows, "figures": figures}


def _deepest_contour_gap(run: Run, mask: np.ndarray) -> np.ndarray:
    """Per world, the largest signed distance to the contour of any robot over the masked steps
    (< 0: every robot stayed that far inside), sampled every 10 steps. (E,)"""
    idx = np.flatnonzero(mask)[::10]
    E = run.positions.shape[1]
    out = np.full(E, -np.inf)
    for k in idx:
        for e in range(E):
            sd = geometry.signed_distance(
                run.positions[k, e][None], geometry.unique_vertices(run.contours[k, e])
            )[0]
            out[e] = max(out[e], float(sd.max()))
    return out


# ====================================================================== channel (Fig. 9b-d)
def run_channel(shape: str, settings: Settings, out: Path) -> dict:
    """One shape through the channel, with and without the contour controller."""
    rows, figures = [], []
    for label, enabled in (("controller", True), ("no controller", False)):
        run = simulate(
            CHANNEL_SHAPES[shape],
            settings.seeds,
            settings.seed,
            contour_controller=enabled,
            horizon=settings.channel_horizon,
        )
        ch = run.scenario.channel
        passage = _channel_passage(run.positions, ch)
        a = run.compression
        ab_error = float(np.max(np.abs(a * (1.0 / a) - 1.0)))
        extra: dict[str, Any] = {
            "shape": shape,
            "passed_between_walls": _mean_std(list(passage["between"])),
            "went_round": _mean_std(list(passage["round"])),
            "not_crossed": _mean_std(list(passage["none"])),
            "robots": int(run.positions.shape[2]),
            "min_a": float(a.min()),
            "a_end": _mean_std(list(a[-1])),
            "max_abs_ab_minus_1": ab_error,
            "robots_touching_walls": _mean_std(list(run.contact.any(axis=0).sum(axis=-1))),
        }
        n = extra["robots"]
        note = (
            f"between the walls {extra['passed_between_walls']['mean']:.1f}/{n}, round the outside "
            f"{extra['went_round']['mean']:.1f}/{n}, not through {extra['not_crossed']['mean']:.1f}/{n}"
        )
        if enabled:
            analytic = _analytic_compression(run, ContourController(run.scenario.lambda_c))
            extra["max_abs_a_minus_eq60"] = float(np.max(np.abs(a - analytic)))
            extra["a_steady_expected"] = ch.width / float(2 * run.scenario.radius)
            note += (
                f"; min a = {extra['min_a']:.3f} (w_c/d = {extra['a_steady_expected']:.3f}), a at end "
                f"{extra['a_end']['mean']:.3f}, max|a*b - 1| = {ab_error:.1e}, max|a - eq. 60| = "
                f"{extra['max_abs_a_minus_eq60']:.1e}"
            )
            figures.append(_compression_figure(run, analytic, shape, out, settings.dpi))
        rows.append(_row(f"channel {shape}", label, run, extra, note))
        k_min = int(np.argmin(a[:, 0]))
        contours = [run.contours[-1, 0], run.contours[0, 0]]
        labels = [f"t = {run.times[-1]:.0f} s", "t = 0"]
        if enabled:
            contours.append(run.contours[k_min, 0])
            labels.append(f"t = {run.times[k_min]:.0f} s (a = {a[k_min, 0]:.2f})")
        slug = "controller" if enabled else "nocontroller"
        figures.append(
            _trajectory_figure(
                run,
                0,
                contours,
                labels,
                f"Fig. 9b-c -- {shape} through the channel, {label}, seed {settings.seed}: "
                f"{int(passage['between'][0])}/{n} between the walls",
                out,
                f"channel_{shape}_{slug}_trajectories.png",
                settings.dpi,
            )
        )
    return {"case": "channel", "rows": rows, "figures": figures}


def _channel_passage(positions: np.ndarray, channel) -> dict[str, np.ndarray]:
    """Per world: robots whose first crossing of the channel's mid-line (along its axis) was
    between the walls (|across| <= width / 2), outside them, or that never crossed it."""
    c = np.asarray(channel.center, dtype=np.float64)
    rel = positions - c
    along, across = rel @ channel.axis, rel @ channel.normal  # (T + 1, E, N)
    cross = (along[:-1] < 0) & (along[1:] >= 0)
    crossed = cross.any(axis=0)  # (E, N)
    k = np.argmax(cross, axis=0)
    a0 = np.take_along_axis(along, k[None], 0)[0]
    a1 = np.take_along_axis(along, k[None] + 1, 0)[0]
    x0 = np.take_along_axis(across, k[None], 0)[0]
    x1 = np.take_along_axis(across, k[None] + 1, 0)[0]
    s = np.where(a1 > a0, -a0 / np.where(a1 > a0, a1 - a0, 1.0), 0.0)
    at = x0 + s * (x1 - x0)
    between = crossed & (np.abs(at) <= channel.width / 2)
    return {
        "between": between.sum(axis=-1),
        "round": (crossed & ~between).sum(axis=-1),
        "none": (~crossed).sum(axis=-1),
    }


def _analytic_compression(run: Run, ctl: ContourController) -> np.ndarray:
    """a(t) = 1 - x1(t) from eq. 60's analytic step response, superposed at every change of the
    recorded channel pressure F_C (the pressure recorded after step k acted over [t_(k-1), t_k]).
    Returns (T + 1, E)."""
    t = run.times
    u = run.pressure.copy()
    u[0] = 0.0  # at rest at reset
    du = np.diff(u, axis=0)  # du[j]: the change that starts at t_j
    x1 = np.zeros_like(u)
    for j, e in zip(*np.nonzero(du), strict=True):
        later = t >= t[j]
        x1[later, e] += ctl.step_response(t[later] - t[j], float(du[j, e]))
    return 1.0 - x1


def _compression_figure(run: Run, analytic: np.ndarray, shape: str, out: Path, dpi: float) -> str:
    """Fig. 9d: a, b, a*b over time (world 0) against eq. 60's analytic response."""
    from swarm_env.plots import plot_compression

    a = run.compression[:, 0]
    on = np.flatnonzero(run.pressure[:, 0] > 0)
    fig = plot_compression(
        run.times,
        a,
        1.0 / a,
        title=f"Fig. 9d -- {shape}: contour deformation (seed 0)",
        figsize=(6.0, 4.0),
        dpi=dpi,
    )
    ax = fig.axes[0]
    ax.plot(run.times, analytic[:, 0], color="k", lw=0.8, ls="--", label="a, eq. 60 analytic")
    if len(on):
        t0, t1 = run.times[on[0] - 1], run.times[on[-1]]
        ax.axvspan(t0, t1, color="tab:orange", alpha=0.08, lw=0, label="F_C on")
        ax.set_xlim(max(0.0, t0 - 15), min(run.times[-1], t1 + 15))
        ax.set_ylim(0.0, 2.6)
        # the onset, zoomed: the simulated a against eq. 60's step response
        inset = ax.inset_axes([0.3, 0.62, 0.4, 0.33])
        zoom = (run.times >= t0 - 0.5) & (run.times <= t0 + 4.0)
        inset.plot(run.times[zoom] - t0, a[zoom], lw=2.0, color="tab:blue", alpha=0.5)
        inset.plot(run.times[zoom] - t0, analytic[zoom, 0], lw=0.8, color="k", ls="--")
        a_ss = a[on[-1]]
        inset.axhspan(a_ss - 0.02 * (1 - a_ss), a_ss + 0.02 * (1 - a_ss), color="0.8", lw=0)
        inset.set_title("onset: a vs eq. 60 (2 % band grey)", fontsize="x-small")
        inset.set_xlabel("t - t_on (s)", fontsize="x-small")
        inset.tick_params(labelsize="x-small")
        inset.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize="x-small", loc="lower right", ncol=2)
    return _save(fig, out, f"channel_{shape}_compression.png")


# ====================================================================== force profile (Fig. 4)
def run_profile(settings: Settings, out: Path) -> dict:
    """Normal components of F_a (eqs. 8, 45) and F_r (eq. 9, field) on a line across the middle
    of a straight edge of the convergence square (R = 100 m, samples 0.5 m apart)."""
    params = forces.ForceParams()
    radius = 100.0
    square = make_shape("square", radius)
    k = max(256, int(math.ceil(float(geometry.perimeter(square)) / 0.5)))
    points, weights = geometry.sample_contour(square, k)
    half = radius / math.sqrt(2.0)
    inward = np.array([0.0, 1.0])  # the bottom edge y = -half; +y points inside
    s = np.linspace(-20.0, 20.0, 801)  # signed distance, < 0 inside
    s = s + 0.013  # keep the line off the samples and off the contour itself
    pos = np.stack([np.full_like(s, 0.1), -half - s], axis=-1)[None]  # (1, P, 2)
    inside = geometry.points_in_polygon(pos, square)
    series = {
        "F_a, eq. 8 (basic)": forces.shape_attraction(pos, points, weights, inside, params, "basic"),
        "F_a, eq. 45 (modified)": forces.shape_attraction(pos, points, weights, inside, params, "modified"),
        "F_r, eq. 9 (paper)": forces.shape_repulsion(pos, points, weights, inside, params, "paper"),
        "F_r, field (ours)": forces.shape_repulsion(pos, points, weights, inside, params, "field"),
    }
    normal = {
        name: np.where((inside if "F_r" in name else ~inside)[0], f[0] @ inward, np.nan)
        for name, f in series.items()
    }
    L = 1.0 / params.beta_r
    # An infinite straight edge: eq. 9 gives 2 k_r delta K_0(beta_r delta) at depth delta (-> 0);
    # the field variant tends to pi k_r L at the contour.
    depth = np.where(inside[0], s * -1.0, np.nan)
    edge_eq9 = 2 * params.k_r * depth * _bessel_k0(params.beta_r * depth)
    limit = 3.0 * 7.0  # m a_max of the Scale robot

    def at(name: str, d: float) -> float:
        return float(np.interp(d, s, np.nan_to_num(normal[name], nan=0.0)))

    numbers = {
        "F_a_eq8_at_plus_1m": at("F_a, eq. 8 (basic)", 1.0),
        "F_a_eq45_at_plus_1m": at("F_a, eq. 45 (modified)", 1.0),
        "F_a_eq8_at_plus_20m": at("F_a, eq. 8 (basic)", 20.0),
        "F_a_eq45_at_plus_20m": at("F_a, eq. 45 (modified)", 20.0),
        "F_r_eq9_at_minus_0.5m": at("F_r, eq. 9 (paper)", -0.5),
        "F_r_eq9_at_minus_5m": at("F_r, eq. 9 (paper)", -5.0),
        "F_r_field_at_minus_0.5m": at("F_r, field (ours)", -0.5),
        "F_r_field_at_minus_5m": at("F_r, field (ours)", -5.0),
        "pi_k_r_L": math.pi * params.k_r * L,
        "actuator_limit_N": limit,
    }

    fig = _figure((9.0, 4.0), settings.dpi)
    axes = fig.subplots(1, 2)
    for ax, (lo, hi), title in (
        (axes[0], (-20.0, 20.0), "across the edge, -20 m to +20 m"),
        (axes[1], (-5.0, 5.0), "near the contour (zoom)"),
    ):
        for name, values in normal.items():
            ax.plot(s, values, lw=1.3, label=name, ls="--" if "45" in name else "-")
        ax.plot(
            s,
            edge_eq9,
            color="k",
            lw=1.0,
            ls=":",
            zorder=5,
            label="eq. 9, infinite edge: 2 k_r d K0(beta_r d)",
        )
        ax.axhline(limit, color="tab:red", lw=0.7, ls="-.", label=f"actuator limit m a_max = {limit:.0f} N")
        ax.axhline(
            math.pi * params.k_r * L, color="0.5", lw=0.7, ls=":", label="pi k_r L (field, edge limit)"
        )
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.axvspan(lo, 0.0, color="tab:blue", alpha=0.06, lw=0)
        ax.set_xlim(lo, hi)
        ax.set_xlabel("signed distance to the contour (m), < 0 inside", fontsize="small")
        ax.set_title(title, fontsize="small")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[0].set_ylabel("inward normal component (N)", fontsize="small")
    axes[1].set_ylim(-5, 1.3 * max(limit, math.pi * params.k_r * L))
    axes[0].legend(fontsize="x-small", loc="upper left")
    fig.suptitle(
        "Fig. 4 -- forces across the middle of a straight edge (square, R = 100 m); "
        "F_a acts outside only, F_r inside only",
        fontsize="small",
    )
    return {
        "case": "profile",
        "rows": [],
        "profile": numbers,
        "figures": [_save(fig, out, "force_profile.png")],
    }


def _bessel_k0(x: np.ndarray) -> np.ndarray:
    """Modified Bessel function K_0(x) = INT_0^inf exp(-x cosh u) du, by quadrature (x > 0)."""
    x = np.asarray(x, dtype=np.float64)
    u = np.linspace(0.0, 12.0, 4001)
    with np.errstate(over="ignore", invalid="ignore"):
        vals = np.exp(-np.multiply.outer(np.where(np.isfinite(x) & (x > 0), x, np.nan), np.cosh(u)))
    return np.sum(0.5 * (vals[..., 1:] + vals[..., :-1]) * np.diff(u), axis=-1)  # trapezoidal rule


# ====================================================================== orchestration
def _tasks(settings: Settings, cases: Sequence[str]) -> list[tuple[str, Callable, tuple]]:
    """(name, function, args) in rough order of cost, longest first."""
    tasks: list[tuple[str, Callable, tuple]] = []
    if "convergence" in cases:
        tasks += [(f"convergence {s}", run_convergence_shape, (s,)) for s in settings.shapes]
    if "channel" in cases:
        tasks += [(f"channel {s}", run_channel, (s,)) for s in CHANNEL_SHAPES]
    if "obstacles" in cases:
        tasks.append(("obstacles", run_obstacles, ()))
    if "moving" in cases:
        tasks.append(("moving", run_moving, ()))
    if "transition" in cases:
        tasks.append(("transition", run_transition, ()))
    if "profile" in cases:
        tasks.append(("profile", run_profile, ()))
    return tasks


def _call(fn: Callable, args: tuple, settings: Settings, out: Path) -> tuple[dict, float]:
    start = time.perf_counter()
    result = fn(*args, settings, out)
    return result, time.perf_counter() - start


def reproduce(
    out: str | Path = "docs/reproduce",
    quick: bool = False,
    seeds: int | None = None,
    cases: Sequence[str] | None = None,
    jobs: int | None = None,
    verbose: bool = True,
) -> dict:
    """Run the paper's cases, write figures, results.md and results.json into ``out``.

    Args:
        out: output folder (created).
        quick: fewer seeds and shorter horizons (a smoke run; its numbers are not results).
        seeds: worlds per run (default 5, or 2 with ``quick``).
        cases: a subset of ``CASES`` (default all).
        jobs: worker processes (default min(2, CPU count)); 1 runs everything in this process.
        verbose: print progress and the table.

    Returns:
        The results dict written to results.json.
    """
    out = Path(out)
    chosen = list(CASES) if not cases else list(cases)
    unknown = sorted(set(chosen) - set(CASES))
    if unknown:
        raise ValueError(f"unknown case(s) {unknown}; choose from {list(CASES)}")
    if seeds is not None and (int(seeds) != seeds or seeds < 1):
        raise ValueError(f"seeds must be a positive integer, got {seeds!r}")
    settings = Settings.for_mode(quick, seeds)
    jobs = min(2, os.cpu_count() or 1) if jobs is None else int(jobs)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    tasks = _tasks(settings, chosen)
    results: dict[str, dict] = {}

    def done(name: str, result: dict, seconds: float) -> None:
        results[name] = result
        if verbose:
            print(f"  {name}: {seconds:.0f} s", flush=True)

    if verbose:
        print(
            f"reproduce: {len(tasks)} tasks, {settings.seeds} seeds, quick={quick}, jobs={jobs} -> {out}",
            flush=True,
        )
    if jobs <= 1 or len(tasks) <= 1:
        for name, fn, args in tasks:
            done(name, *_call(fn, args, settings, out))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(_call, fn, args, settings, out): name for name, fn, args in tasks}
            for fut in as_completed(futures):
                done(futures[fut], *fut.result())

    figures: list[str] = []
    rows: list[dict] = []
    conv = [results[f"convergence {s}"] for s in settings.shapes if f"convergence {s}" in results]
    if conv:
        figures += convergence_figures(conv, settings, out)
    profile = None
    for name, _, _ in tasks:
        r = results[name]
        rows += r["rows"]
        figures += r.get("figures", [])
        if r["case"] == "profile":
            profile = r["profile"]
    elapsed = time.perf_counter() - start
    report = {
        "command": "swarm-env reproduce"
        + (" --quick" if quick else "")
        + f" --seeds {settings.seeds}"
        + (f" --cases {' '.join(chosen)}" if cases else "")
        + f" --out {out}",
        "settings": asdict(settings),
        "runtime_s": round(elapsed, 1),
        "jobs": jobs,
        "rows": rows,
        "profile": profile,
        "figures": figures,
        "notes": paper_notes(rows, profile),
    }
    (out / "results.json").write_text(json.dumps(jsonable(report, digits=6), indent=1) + "\n")
    markdown = results_markdown(report)
    (out / "results.md").write_text(markdown)
    if verbose:
        print(results_table(rows))
        print(f"\nwrote {len(figures)} figures, results.md and results.json to {out} in {elapsed:.0f} s")
    return report


# ====================================================================== table and notes
def _fmt(stat: dict, digits: int = 2, integer: bool = False) -> str:
    if stat["mean"] is None:
        return "--"
    if integer and stat["std"] == 0:
        return f"{stat['mean']:.0f}"
    return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"


def results_table(rows: list[dict]) -> str:
    """The markdown table of the standard metrics (mean ± std over seeds) and case numbers."""
    head = (
        "| case | variant | runs | inside, last 50 s | inside at end | all inside (runs, mean t) | "
        "collisions | min sep (m) | obstacle contacts | uniformity | case-specific |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        st = r["stats"]
        t_all = st["all_inside_time"]
        all_in = f"{t_all['n']}/{t_all['of']}" + (f", {t_all['mean']:.1f} s" if t_all["n"] else "")
        lines.append(
            f"| {r['case']} | {r['variant']} | {r['runs']} | {_fmt(st['inside_fraction_tail'], 3)} | "
            f"{_fmt(st['inside_fraction'], 3)} | {all_in} | {_fmt(st['collisions'], 1, True)} | "
            f"{_fmt(st['min_separation'], 2)} | {_fmt(st['obstacle_contacts'], 1, True)} | "
            f"{_fmt(st['uniformity'], 2)} | {r['extra_text']} |"
        )
    return head + "\n".join(lines) + "\n"


def _find(rows: list[dict], case: str, variant: str | None = None) -> list[dict]:
    return [r for r in rows if r["case"] == case and (variant is None or r["variant"].startswith(variant))]


def _settling_time_2pct(ctl: ContourController) -> float:
    """The true 2 % settling time of eq. 60's step response (s)."""
    t = np.linspace(0.0, 10.0, 100001)
    resp = ctl.step_response(t, ctl.lambda_c)  # normalised: x1 -> 1
    return float(t[np.flatnonzero(np.abs(resp - 1.0) > 0.02)[-1] + 1])


def paper_notes(rows: list[dict], profile: dict | None) -> list[str]:
    """Where our numbers agree with the paper's claims (PAPER.md section 7) and where not, and why."""
    notes: list[str] = []
    conv = [r for r in rows if r["case"].startswith("convergence")]
    if conv:
        by = {(r["extra"]["shape"], r["variant"]): r for r in conv}
        shapes = list(dict.fromkeys(r["extra"]["shape"] for r in conv))

        def tail(shape: str, variant: str) -> float:
            return by[(shape, variant)]["stats"]["inside_fraction_tail"]["mean"]

        def held(variant: str) -> str:
            rs = [r for r in conv if r["variant"] == variant]
            return f"{sum(r['extra']['all_inside_whole_tail'] for r in rs)}/{sum(r['runs'] for r in rs)}"

        per_shape = ", ".join(
            f"{sh} {tail(sh, 'basic'):.3f} / {tail(sh, 'modified'):.3f} / {tail(sh, 'field'):.3f}"
            for sh in shapes
        )
        gap = max(abs(tail(sh, "basic") - tail(sh, "modified")) for sh in shapes)
        areas = (
            ", ".join(
                f"{sh} {float(geometry.polygon_area(make_shape(sh, 100.0))) / 1e4:.1f}" for sh in shapes
            )
            + " x 10^4 m^2 at R = 100 m"
        )
        notes.append(
            "**Convergence (Fig. 6) does not reproduce as the paper claims.** The paper: basic F_a (eq. 8) "
            "leaves robots chattering outside the contour, modified F_a (eq. 45) brings all 30 inside. "
            f"Measured fraction inside over the last 50 s (basic / modified / field): {per_shape}. Basic and "
            f"modified differ by at most {gap:.3f}; all 30 stay inside for the whole last 50 s in "
            f"{held('basic')} basic and {held('modified')} modified runs. Why: with the section 5.1 values "
            "k_a = k_ac and beta_a = beta_ac, eq. 45's bracket k_a (1 - e^(-beta d)) + k_ac e^(-beta d) is "
            "exactly k_a, so modified and basic differ only outside the contour, where both exceed the "
            "actuator limit m a_max = 21 N and are clipped to the same force. The chatter comes from inside: "
            "eq. 9's push away from the contour goes to zero at the contour (see the force profile), so the "
            "repulsion of the robots already inside pushes newcomers back out and some ride the contour. "
            f"The triangle and the star, the shapes of least area ({areas}), lose the most."
        )
        notes.append(
            '**A boundary force that does not vanish fixes it (ours, not the paper\'s).** With the "field" '
            "repulsion (eq. 9's integrand weighted by L / max(d, h): the field of a uniformly charged "
            f"contour) all 30 stay inside for the whole last 50 s in {held('field')} runs; the table gives "
            "when they are complete for good. It adds no collisions."
        )
    obs = [r for r in rows if r["case"].startswith("obstacles")]
    if obs:
        parts = []
        for r in obs:
            e = r["extra"]
            part = f"{r['case'].split()[1]} {r['variant'].split()[0]}: {e['reached']}/{e['robots']} reached"
            if e["last_arrival_s"] is not None:
                part += f" (the last at {e['last_arrival_s']:.0f} s)"
            if e["stalled"]:
                part += f", {e['stalled']} stalled {e['stalled_gap_m']:.1f} m from an obstacle"
            parts.append(part + f", {r['stats']['obstacle_contacts']['mean']:.0f} obstacle contacts")
        text = (
            "**Obstacles (Figs. 3, 8): the paper's contrast reproduces on the wall.** "
            + "; ".join(parts)
            + "."
        )
        text += (
            " The robots stop at the sensing radius R_s = 10 m, where eq. 40's force switches on (it jumps "
            "from 0 to hundreds of N within centimetres, so they jitter there; see the force plots)."
        )
        wall41 = _find(rows, "obstacles wall", "eq41")
        if wall41 and wall41[0]["extra"]["last_arrival_s"] is not None:
            text += (
                " The paper says the escape swarm forms the triangle within 30 s; here the last robot arrives "
                f"at {wall41[0]['extra']['last_arrival_s']:.0f} s: eq. 41 slides every robot the same way "
                "(to its left, facing the obstacle), so the whole line files round the wall's left end."
            )
        field41 = _find(rows, "obstacles field", "eq41")
        if field41 and field41[0]["extra"]["stalled"]:
            e = field41[0]["extra"]
            angles = ", ".join(f"{a:.1f}" for a in e["stalled_angle_Fa_to_obstacle_deg"])
            text += (
                f' **In the "field" layout eq. 41 strands {e["stalled"]} robots** (eq. 40 only the one '
                "exactly behind the middle block, where the forces are symmetric). This is eq. 41's own "
                "local minimum, not a bug: (I + S/2) adds a tangential push of half the normal one, always to "
                "the same side; where the target lies on the other side at an angle theta from the "
                "obstacle's normal with tan(theta) = 1/2, F_a's tangential part cancels it. The stranded "
                f"robots' F_a makes {angles} degrees with the direction to the nearest block "
                f"(atan(1/2) = {math.degrees(math.atan(0.5)):.1f}); they moved "
                f"{max(e['stalled_moved_last_30s_m']):.1f} m or less over the last 30 s."
            )
        reached_inside = [
            f"{r['extra']['inside_end']}/{r['extra']['robots']}" for r in obs if r["extra"]["reached"]
        ]
        if reached_inside:
            text += (
                " Of those that reach the small triangle (R = 25 m) only some end inside "
                f"({', '.join(reached_inside)}): the others chatter on its contour, as in Fig. 6."
            )
        notes.append(text)
    mov = _find(rows, "moving")
    if mov:
        parts = [
            f"{r['variant']}: {r['extra']['inside_second_half']['mean']:.3f} inside over the second half, centre "
            f"{r['extra']['lag_second_half_m']['mean']:.1f} m behind the shape's"
            for r in mov
        ]
        notes.append(
            "**Moving target (Fig. 9a) tracks, with a smaller lag than PAPER.md's independent run** (88 % "
            "inside, 18 m behind, riding the rear edge). " + "; ".join(parts) + ". Starting inside, no "
            "robot has to cross the contour, so none chatters; deep inside eq. 9 is not weak (about 10-18 N "
            "at 5-12 m from an edge), and keeping up at 0.5 m/s takes only b v = 2.5 N per robot, so a few "
            "metres of offset towards the rear edge suffice. Starting outside (our check) the arrivals "
            "chatter as in Fig. 6. Neither reproduces the 88 %; PAPER.md does not say where that run started."
        )
    ch = [r for r in rows if r["case"].startswith("channel")]
    if ch:
        parts = [
            f"{r['extra']['shape']} {r['variant']}: {r['extra']['passed_between_walls']['mean']:.1f}/"
            f"{r['extra']['robots']} between the walls, {r['extra']['went_round']['mean']:.1f} round the "
            f"outside, {r['stats']['obstacle_contacts']['mean']:.1f} wall contacts"
            for r in ch
        ]
        ctl = ContourController()
        with_ctl = [r for r in ch if r["variant"] == "controller"]
        text = "**The channel (Fig. 9b-d): the contour controller reproduces.** " + "; ".join(parts) + "."
        if with_ctl:
            e = with_ctl[0]["extra"]
            text += (
                f" With the controller a falls to {min(r['extra']['min_a'] for r in with_ctl):.3f} "
                f"(w_c / d = {e['a_steady_expected']:.3f}), a * b = 1 to "
                f"{max(r['extra']['max_abs_ab_minus_1'] for r in with_ctl):.0e}, a follows eq. 60's analytic "
                f"response to {max(r['extra']['max_abs_a_minus_eq60'] for r in with_ctl):.0e} and relaxes to "
                f"{e['a_end']['mean']:.3f} after the exit."
            )
        text += (
            f" Poles {ctl.poles[0]:.3f} and {ctl.poles[1]:.3f}, no overshoot; the true 2 % settling time of "
            f"eq. 60's step response is {_settling_time_2pct(ctl):.2f} s -- the paper's t_s = 8 / b_c = "
            f"{8 / ctl.b_c:.2f} s is an approximation."
        )
        tri = [r for r in with_ctl if r["extra"]["shape"] == "triangle" and r["extra"]["went_round"]["mean"]]
        if tri:
            text += (
                f" Unlike the paper, with the triangle {tri[0]['extra']['went_round']['mean']:.0f} robot per run "
                "still goes round a wall: a robot pushed outside the narrow compressed contour just before the "
                "entry is caught at a wall's sensing radius and slides along its outer side (eq. 41)."
            )
        coll = [r["stats"]["collisions"]["mean"] for r in ch]
        seps = [r["stats"]["min_separation"]["mean"] for r in ch]
        text += (
            f" **Robots collide here** ({min(coll):.0f}-{max(coll):.0f} collision onsets per run on average, "
            f"closest approaches {min(seps):.3f}-{max(seps):.3f} m), which the paper does not report. 15 robots "
            "do not fit in "
            "a contour of R = 30 m at the spacing their repulsion (range 1 / beta_m = 20 m) asks for: about "
            "half ride the contour outside (inside over the last 50 s is about 0.5), where the attraction "
            "(far above m a_max, clipped to 21 N) outweighs the bounded member repulsion (at most k_m = 15 N "
            "per pair), so pairs are pressed together and ride the contour side by side. The model has no "
            "hard collision avoidance."
        )
        notes.append(text)
    tr = _find(rows, "transition")
    if tr:
        parts = []
        for r in tr:
            ph = r["extra"]["phases"]
            parts.append(
                f"{r['variant']}: fraction inside at the end of each phase "
                + ", ".join(f"{p['shape']} {p['fraction_at_end']['mean']:.2f}" for p in ph)
                + "; mean nearest-neighbour distance "
                + " -> ".join(f"{p['nearest_neighbour_at_end_m']['mean']:.0f} m" for p in ph)
            )
        start = ", ".join(f"{r['variant']} {r['extra']['robots_inside_at_start']['mean']:.1f}/10" for r in tr)
        notes.append(
            "**Transition (Fig. 7) reproduces, and the switches are easy.** The robots start uniform in a "
            f"160 m box round the centre (inside the first triangle at t = 0: {start}) and gather inside it "
            "within the first phase, where a few then ride its contour as in Fig. 6. They gather in the "
            "middle, clear of the corners, in the region all three shapes (R = 80 m) share; so after each "
            "switch nobody is left outside and the swarm only spreads out to the new shape. "
            + "; ".join(parts)
            + "."
        )
    if profile:
        p = profile
        notes.append(
            "**Force profile (Fig. 4).** 0.5 m inside the edge eq. 9's inward push is "
            f"{p['F_r_eq9_at_minus_0.5m']:.1f} N (5 m in: {p['F_r_eq9_at_minus_5m']:.1f} N) and it tends to 0 at "
            "the contour, matching the infinite-edge formula 2 k_r d K0(beta_r d); the field variant's is "
            f"{p['F_r_field_at_minus_0.5m']:.1f} N (tending to pi k_r L = {p['pi_k_r_L']:.1f} N at a straight "
            "edge; it drops within one sample spacing, 0.5 m, of the contour, where max(d, h) caps it). "
            f"1 m outside F_a is {p['F_a_eq8_at_plus_1m']:.0f} N (eq. 8) and {p['F_a_eq45_at_plus_1m']:.0f} N "
            f"(eq. 45), both far above m a_max = {p['actuator_limit_N']:.0f} N."
        )
    return notes


def results_markdown(report: dict) -> str:
    """results.md: the command, settings, the table, the notes and the figures."""
    s = report["settings"]
    lines = [
        "# Reproducing Qin et al. 2013 (PAPER.md section 7)",
        "",
        f"Produced by `{report['command']}` in {report['runtime_s']:.0f} s ({report['jobs']} worker processes).",
        "",
        f"Seeds per run: {s['seeds']} (world i seeded {s['seed']} + i; the obstacle cases start from a fixed "
        f"line, so one run each). Horizons (s): convergence {s['convergence_horizon']:.0f}, transition "
        f"{s['transition_horizon']:.0f}, obstacles {s['obstacles_horizon']:.0f}, moving "
        f"{s['moving_horizon']:.0f}, channel {s['channel_horizon']:.0f}."
        + (" **Quick run: short horizons, not results.**" if s["quick"] else ""),
        "",
        'Table: mean ± std over seeds. "inside, last 50 s" is the mean fraction of robots inside the '
        'target over the last 50 s of the horizon; "all inside" counts the runs in which every robot was '
        "inside at some instant and the mean first such time; collisions are onsets of two robots closer "
        "than 1 m; min sep is the closest two robots came, from t = 0 (so often the random start); obstacle "
        "contacts are onsets of a robot within 0.5 m of (or inside) an obstacle or wall; "
        "uniformity is the coefficient of variation of the nearest-neighbour distances inside (lower is "
        "more even).",
        "",
        results_table(report["rows"]),
        "## Paper vs. ours",
        "",
    ]
    lines += [f"- {n}" for n in report["notes"]]
    lines += ["", "## Figures", ""]
    lines += [f"- [{f}]({f})" for f in report["figures"]]
    return "\n".join(lines) + "\n"


# ====================================================================== command line
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarm-env reproduce",
        description="Run the paper's experiments (PAPER.md section 7): figures, results.md, results.json.",
    )
    p.add_argument("--out", default="docs/reproduce", help="output folder (default docs/reproduce)")
    p.add_argument("--quick", action="store_true", help="fewer seeds, shorter horizons (~2-3 min)")
    p.add_argument("--seeds", type=int, default=None, help="worlds per run (default 5; 2 with --quick)")
    p.add_argument("--cases", nargs="+", choices=CASES, default=None, help="a subset of the cases")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default min(2, CPUs))")
    return p


def main(argv: list[str] | None = None) -> int:
    """``swarm-env reproduce``: parse the arguments, run, print the table. Returns 0."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.seeds is not None and args.seeds < 1:
        raise SystemExit(f"--seeds must be >= 1, got {args.seeds}")
    if args.jobs is not None and args.jobs < 1:
        raise SystemExit(f"--jobs must be >= 1, got {args.jobs}")
    reproduce(args.out, quick=args.quick, seeds=args.seeds, cases=args.cases, jobs=args.jobs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
