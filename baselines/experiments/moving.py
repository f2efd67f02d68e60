"""Moving target (Fig. 9a): a square moving and turning, tracked from inside and from outside.

The paper (Qin et al. 2013, section 5, Fig. 9a): the swarm tracks the moving shape. An independent
implementation of the same specification (docs/model.md section 8): about 88 % inside over the
second half, the swarm's centre about 18 m behind the shape's. Run from the
scenario's start (a box at the square's centre) and, as a check of what the start does, from
a box below the square (the robots must first cross the contour, as in Fig. 6).

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # moving_trajectories.png, moving_outside_trajectories.png, moving_inside_lag.png
    notes(result)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from baselines.experiments.common import (
    FIRST_SEED,
    Run,
    Settings,
    figure,
    mean_std,
    row,
    save,
    simulate,
    subsampled,
    trajectory_figure,
)
from baselines.experiments.force_profile import edge_normal_components
from swarm_env import geometry
from swarm_env.scenarios import Layout, make_scenario

CASE = "moving"
STARTS = {
    "start inside": None,  # the scenario's own layout: a box at the square's centre
    "start outside": Layout("below", size=60.0, gap=60.0),  # ours: a 60 m box 60 m below it
}
REFERENCE_INSIDE = 0.88  # the independent run of docs/model.md section 8: inside over the second half
REFERENCE_LAG_M = 18.0  # ... and the swarm centre's distance behind the shape's
TRACKS = 0.85  # the swarm "tracks" when at least this fraction is inside over the second half
DEPTHS_M = (5.0, 12.0)  # where eq. 9's push inside the square is quoted
MATCH = 0.02  # a start "reproduces" REFERENCE_INSIDE when within this of it


def _lag(r: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per step and world: the swarm centre (T + 1, E, 2), its distance behind the shape's
    centre along the target's heading (> 0: behind) and its distance from it (T + 1, E)."""
    centre = r.positions.mean(axis=2)
    rel = r.origin - centre  # shape centre (the shape frame's origin) minus the swarm's
    speed = np.linalg.norm(r.velocity, axis=-1, keepdims=True)
    heading = r.velocity / np.where(speed > 0, speed, 1.0)
    return centre, np.sum(rel * heading, axis=-1), np.linalg.norm(rel, axis=-1)


def _deepest_contour_gap(r: Run, mask: np.ndarray) -> np.ndarray:
    """Per world, the largest signed distance to the contour of any robot over the masked steps
    (< 0: every robot stayed that far inside), sampled every 10 steps. (E,)"""
    idx = np.flatnonzero(mask)[::10]
    E = r.positions.shape[1]
    out = np.full(E, -np.inf)
    for k in idx:
        for e in range(E):
            sd = geometry.signed_distance(
                r.positions[k, e][None], geometry.unique_vertices(r.contours[k, e])
            )[0]
            out[e] = max(out[e], float(sd.max()))
    return out


def run(settings: Settings) -> dict:
    """Both starts: rows, world 0's paths with the shape's and the swarm's centre, curves."""
    rows, paths, curves = [], {}, {}
    for label, layout in STARTS.items():
        overrides = {} if layout is None else {"layout": layout}
        r = simulate(
            CASE,
            settings.seeds,
            horizon=settings.moving_horizon,
            contour_forces=settings.contour_forces,
            **overrides,
        )
        half = r.times >= r.times[-1] / 2
        centre, lag, dist = _lag(r)
        frac = r.inside.mean(axis=-1)
        extra = {
            "robots": int(r.positions.shape[2]),
            "inside_second_half": mean_std(list(frac[half].mean(axis=0))),
            "lag_second_half_m": mean_std(list(lag[half].mean(axis=0))),
            "centre_distance_second_half_m": mean_std(list(dist[half].mean(axis=0))),
            "closest_to_contour_second_half_m": mean_std(list(_deepest_contour_gap(r, half))),
        }
        gap = extra["closest_to_contour_second_half_m"]["mean"]
        where = (
            f"no robot comes closer than {-gap:.1f} m to the contour"
            if gap < 0
            else "robots cross the contour"
        )
        lag_stat = extra["lag_second_half_m"]
        spread = "" if lag_stat["std"] is None else f" ± {lag_stat['std']:.1f}"
        note = (
            f"inside over the second half {extra['inside_second_half']['mean']:.3f}; swarm centre "
            f"{lag_stat['mean']:.1f}{spread} m behind the shape's; {where}"
        )
        rows.append(row(CASE, label, r, extra, note))
        k_mid = len(r.times) // 2
        paths[label] = {
            "traj": subsampled(r.positions[:, 0]),
            "contours": [r.contours[-1, 0], r.contours[0, 0], r.contours[k_mid, 0]],
            "labels": [f"t = {r.times[-1]:.0f} s", "t = 0", f"t = {r.times[k_mid]:.0f} s"],
            "inside": r.inside[-1, 0],
            "origin": r.origin[:, 0],
            "centre": centre[:, 0],
        }
        curves[label] = (r.times, frac, lag)
    return {"case": CASE, "settings": settings, "rows": rows, "paths": paths, "curves": curves}


def figures(result: dict, out: Path) -> list[str]:
    """Each start's paths with the shape's and the swarm's centre; inside fraction and lag."""
    settings: Settings = result["settings"]
    motion = make_scenario(CASE).motion
    names = []
    for label, layout in STARTS.items():
        p = result["paths"][label]

        def centre_path(ax, p=p):
            ax.plot(p["origin"][:, 0], p["origin"][:, 1], color="0.3", lw=1.0, ls=":", label="shape centre")
            ax.plot(p["centre"][:, 0], p["centre"][:, 1], color="k", lw=1.2, ls="-.", label="swarm centre")

        slug = "" if layout is None else "_outside"
        names.append(
            trajectory_figure(
                p["traj"],
                p["contours"],
                p["labels"],
                [],
                p["inside"],
                f"Fig. 9a -- moving square, {motion.speed:g} m/s, {motion.turn_rate:g} rad/s, {label}, "
                f"seed {FIRST_SEED}",
                out,
                f"moving{slug}_trajectories.png",
                settings.dpi,
                extra=centre_path,
            )
        )
    fig = figure((6.5, 5.0), settings.dpi)
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    for label, (times, frac, lag) in result["curves"].items():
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
    names.append(save(fig, out, "moving_inside_lag.png"))
    return names


def notes(result: dict) -> list[str]:
    """Tracking against the independent run's numbers (docs/model.md section 8), and why the lag is small from an inside start."""
    rows = result["rows"]
    if not rows:
        return []
    sc = make_scenario(CASE)
    inside = {r["variant"]: r["extra"]["inside_second_half"]["mean"] for r in rows}
    lags = {r["variant"]: r["extra"]["lag_second_half_m"]["mean"] for r in rows}
    tracks = all(v >= TRACKS for v in inside.values())
    parts = [
        f"{v}: {inside[v]:.3f} inside over the second half, centre {lags[v]:.1f} m behind the shape's"
        for v in inside
    ]
    smaller = all(lag < REFERENCE_LAG_M for lag in lags.values())
    text = (
        f"**Moving target (Fig. 9a) {'tracks' if tracks else 'does not track'}** (at least {TRACKS:.0%} inside "
        f"over the second half from every start), with a {'smaller' if smaller else 'different'} lag than "
        f"the independent run of docs/model.md section 8 ({REFERENCE_INSIDE:.0%} inside, {REFERENCE_LAG_M:.0f} m behind, riding the rear "
        "edge). " + "; ".join(parts) + "."
    )
    first = next(iter(STARTS))
    if first in rows[0]["variant"] and rows[0]["extra"]["closest_to_contour_second_half_m"]["mean"] < 0:
        push = edge_normal_components(sc.params, sc.radius, -np.asarray(DEPTHS_M))["F_r, eq. 9 (paper)"]
        drag = sc.robot.friction * sc.motion.speed
        text += (
            f" Starting inside, no robot has to cross the contour, so none chatters; deep inside eq. 9 is not "
            f"weak ({push[0]:.1f} and {push[1]:.1f} N at {DEPTHS_M[0]:g} and {DEPTHS_M[1]:g} m from an edge), "
            f"and keeping up at {sc.motion.speed:g} m/s takes only b v = {drag:g} N per robot, so a few metres "
            "of offset towards the rear edge suffice."
        )
    close = [v for v in inside if abs(inside[v] - REFERENCE_INSIDE) <= MATCH]
    text += (
        f" {'None' if not close else ', '.join(close)} of the starts reproduce{'s' if len(close) == 1 else ''} the "
        f"{REFERENCE_INSIDE:.0%} (within {MATCH:g}); docs/model.md does not say where that run started."
    )
    return [text]
