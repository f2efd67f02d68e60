"""Transition (Fig. 7): triangle -> pentagon -> square on a static and on a moving target.

The paper: after each switch the swarm re-forms inside the new shape. Measured per phase: the
fraction inside at its end, the lowest fraction during it, the time until all are inside and
the mean nearest-neighbour distance.

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # transition_{static,moving}_trajectories.png, transition_inside.png
    notes(result)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from baselines.experiments.common import (
    FIRST_SEED,
    Settings,
    figure,
    first_true,
    mean_std,
    row,
    save,
    simulate,
    subsampled,
    trajectory_figure,
)
from swarm_env.geometry import pairwise_distances
from swarm_env.scenarios import make_scenario

CASE = "transition"
TARGETS = {"static": "transition", "moving": "transition_moving"}  # label -> scenario
# The swarm "re-forms" when at least this fraction is inside at the end of every phase after
# the first (the first starts from the layout, partly outside).
REFORMED = 0.95


def mean_nearest_distance(positions: np.ndarray) -> np.ndarray:
    """Mean over robots of the distance to the nearest other robot, (..., N, 2) -> (...)."""
    return pairwise_distances(positions).min(axis=-1).mean(axis=-1)


def _shape_name(shape) -> str:
    return shape if isinstance(shape, str) else "polygon"


def _phases(r, frac: np.ndarray, spacing: np.ndarray) -> list[dict]:
    bounds = [*(t for t, _ in r.scenario.shape_vertices()), math.inf]
    phases = []
    for i, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:], strict=False)):
        in_phase = (r.times >= t0 - 1e-9) & (r.times < t1 - 1e-9)
        reform = first_true(r.inside[in_phase].all(axis=-1), r.times[in_phase]) - t0
        last = np.flatnonzero(in_phase)[-1]
        phases.append(
            {
                "shape": _shape_name(r.scenario.schedule[i][1]),
                "start_s": t0,
                "fraction_at_end": mean_std(list(frac[last])),
                "min_fraction": mean_std(list(frac[in_phase].min(axis=0))),
                "time_to_all_inside_s": mean_std(list(np.maximum(reform, 0.0))),
                "nearest_neighbour_at_end_m": mean_std(list(spacing[last])),
                "end_index": int(last),
            }
        )
    return phases


def run(settings: Settings) -> dict:
    """Both targets: rows, world 0's paths and each phase's last contour, curves over time."""
    rows, paths, curves = [], {}, {}
    for label, scenario in TARGETS.items():
        r = simulate(
            scenario,
            settings.seeds,
            horizon=settings.transition_horizon,
            contour_forces=settings.contour_forces,
        )
        frac = r.inside.mean(axis=-1)  # (T + 1, E)
        spacing = mean_nearest_distance(r.positions)  # (T + 1, E)
        phases = _phases(r, frac, spacing)
        start_inside = mean_std(list(r.inside[0].sum(axis=-1)))
        n = r.positions.shape[2]
        note = (
            f"{start_inside['mean']:.0f}/{n} start inside; inside at the end of each phase "
            + ", ".join(f"{p['shape']} {p['fraction_at_end']['mean']:.2f}" for p in phases)
            + "; lowest "
            + ", ".join(f"{p['min_fraction']['mean']:.2f}" for p in phases)
            + "; nearest neighbour "
            + " -> ".join(f"{p['nearest_neighbour_at_end_m']['mean']:.0f}" for p in phases)
            + " m"
        )
        extra = {"phases": phases, "robots": n, "robots_inside_at_start": start_inside}
        rows.append(row(CASE, label, r, extra, note))
        paths[label] = {
            "traj": subsampled(r.positions[:, 0]),
            "contours": [r.contours[p["end_index"], 0] for p in phases],
            "inside": r.inside[-1, 0],
        }
        curves[label] = (r.times, frac, spacing)
    return {"case": CASE, "settings": settings, "rows": rows, "paths": paths, "curves": curves}


def figures(result: dict, out: Path) -> list[str]:
    """Each target's paths with every phase's contour; fraction inside and spacing over time."""
    settings: Settings = result["settings"]
    names = []
    switches = [t for t, _ in make_scenario(TARGETS["static"]).shape_vertices()]
    for r in result["rows"]:
        label, phases = r["variant"], r["extra"]["phases"]
        p = result["paths"][label]
        names.append(
            trajectory_figure(
                p["traj"],
                [p["contours"][-1], *p["contours"][:-1]],
                [phases[-1]["shape"]] + [ph["shape"] for ph in phases[:-1]],
                [],
                p["inside"],
                f"Fig. 7 -- transition, {label} target, seed {FIRST_SEED}\n(each contour at the end of its phase)",
                out,
                f"transition_{label}_trajectories.png",
                settings.dpi,
            )
        )
    fig = figure((6.5, 5.0), settings.dpi)
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    for label, (times, frac, spacing) in result["curves"].items():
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
    phases = result["rows"][0]["extra"]["phases"]
    schedule = " -> ".join(
        ph["shape"] + ("" if k == 0 else f" ({ph['start_s']:.0f} s)") for k, ph in enumerate(phases)
    )
    ax.set_title(f"transition: {schedule}; band: min-max", fontsize="small")
    names.append(save(fig, out, "transition_inside.png"))
    return names


def notes(result: dict) -> list[str]:
    """Whether the swarm re-forms after each switch, from the fractions at the phase ends."""
    rows = result["rows"]
    if not rows:
        return []
    sc = make_scenario(TARGETS["static"])
    parts, reformed = [], True
    for r in rows:
        ph = r["extra"]["phases"]
        reformed &= all(p["fraction_at_end"]["mean"] >= REFORMED for p in ph[1:])
        parts.append(
            f"{r['variant']}: fraction inside at the end of each phase "
            + ", ".join(f"{p['shape']} {p['fraction_at_end']['mean']:.2f}" for p in ph)
            + "; mean nearest-neighbour distance "
            + " -> ".join(f"{p['nearest_neighbour_at_end_m']['mean']:.0f} m" for p in ph)
        )
    n = rows[0]["extra"]["robots"]
    start = ", ".join(f"{r['variant']} {r['extra']['robots_inside_at_start']['mean']:.1f}/{n}" for r in rows)
    lowest = min(p["min_fraction"]["mean"] for r in rows for p in r["extra"]["phases"][1:])
    verdict = "reproduces" if reformed else "does not reproduce"
    text = (
        f"**Transition (Fig. 7) {verdict}** (at least {REFORMED:.0%} inside at the end of every phase after "
        f"the first, on both targets). The robots start uniform in a {sc.layout.size:.0f} m box round the "
        f"centre (inside the first shape at t = 0: {start}). "
    )
    if lowest >= REFORMED:
        text += (
            f"After each switch the fraction inside never falls below {lowest:.2f} (mean over seeds): the swarm "
            f"gathers in the middle, in the region the shapes (R = {sc.radius:.0f} m) share, and only spreads "
            "out to the new shape. "
        )
    else:
        text += (
            f"After a switch the fraction inside falls to {lowest:.2f} (mean over seeds) before it recovers. "
        )
    return [text + "; ".join(parts) + "."]
