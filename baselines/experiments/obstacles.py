"""Obstacles (Figs. 3, 8): a line of robots behind a wall, or a field of blocks, with eq. 40 or 41.

The paper: with the basic obstacle force (eq. 40) robots stall at a large obstacle, where F_a
and F_o cancel (a local minimum, Fig. 3); with the escape force (eq. 41) all pass and form
the triangle (the paper: within 30 s). The start is a fixed line, so one world per run: more
seeds would repeat it exactly.

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # obstacles_{wall,field}_{eq40,eq41}_{trajectories,forces}.png
    notes(result)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments.common import (
    Run,
    Settings,
    find,
    first_true,
    row,
    save,
    simulate,
    subsampled,
    trajectory_figure,
)
from swarm_env import geometry
from swarm_env.scenarios import make_scenario

CASE = "obstacles"
LAYOUTS = {"wall": "obstacles", "field": "obstacles_field"}  # layout -> scenario
VARIANTS = {"eq40": "basic", "eq41": "escape"}  # label -> obstacle variant
REACH_MARGIN = 5.0  # m: a robot "reached the triangle" once within this distance of it (or inside)
PAPER_FORMED_S = 30.0  # the paper: with eq. 41 the swarm forms the triangle within 30 s
STILL_WINDOW_S = 30.0  # a stalled robot's motion is measured over the last 30 s
# The contrast reproduces when on the wall eq. 40 strands at least this share of the robots and
# eq. 41 brings every robot to the triangle.
STALL_SHARE = 0.9


def run(settings: Settings) -> dict:
    """Both layouts with both obstacle forces: rows, paths and the middle robot's forces."""
    rows, paths = [], {}
    for layout, scenario in LAYOUTS.items():
        mid = make_scenario(scenario).num_robots // 2
        for label, variant in VARIANTS.items():
            r = simulate(
                scenario,
                1,
                probe=(0, mid),
                obstacle=variant,
                horizon=settings.obstacles_horizon,
                contour_forces=settings.contour_forces,
            )
            extra = obstacle_numbers(r)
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
            rows.append(row(f"{CASE} {layout}", f"{label} ({variant})", r, extra, note))
            paths[(layout, label)] = {
                "traj": subsampled(r.positions[:, 0]),
                "contour": r.contours[-1, 0],
                "inside": r.inside[-1, 0],
                "obstacles": r.obstacles,
                "times": r.times,
                "probe": r.probe,
                "robot": mid,
                "dt": r.scenario.dt,
                "max_force": r.scenario.robot.max_force,
            }
    return {"case": CASE, "settings": settings, "rows": rows, "paths": paths}


def obstacle_numbers(run: Run) -> dict[str, Any]:
    """Who reached the triangle and when; for those that did not, where they stalled and why
    (the angle between F_a and the direction to the nearest obstacle, the net force, how far
    they moved over the last STILL_WINDOW_S)."""
    pos = run.positions[:, 0]  # (T + 1, N, 2)
    tri = geometry.unique_vertices(run.contours[-1, 0])
    first = first_true(geometry.signed_distance(pos, tri) <= REACH_MARGIN, run.times)  # (N,)
    reached = np.isfinite(first)
    out: dict[str, Any] = {
        "robots": len(first),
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
        to_obstacle = nearest - end
        f = run.final_forces
        fa = f["attraction"][0][~reached]
        cos = np.sum(fa * to_obstacle, -1) / (
            np.linalg.norm(fa, axis=-1) * np.linalg.norm(to_obstacle, axis=-1)
        )
        total = sum(f[name][0][~reached] for name in f)
        back = np.searchsorted(run.times, run.times[-1] - STILL_WINDOW_S)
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


def figures(result: dict, out: Path) -> list[str]:
    """Paths (Fig. 8) and the forces along the middle robot's path (Figs. 3b, 3d, 8b)."""
    settings: Settings = result["settings"]
    names = []
    for r in result["rows"]:
        layout, label = r["case"].split()[1], r["variant"].split()[0]
        variant = VARIANTS[label]
        p, e = result["paths"][(layout, label)], r["extra"]
        eqn = label.replace("eq", "eq. ")
        names.append(
            trajectory_figure(
                p["traj"],
                [p["contour"]],
                ["target"],
                p["obstacles"],
                p["inside"],
                f'Fig. 8 -- obstacles "{layout}", {eqn} ({variant}): {e["reached"]}/{e["robots"]} reached',
                out,
                f"obstacles_{layout}_{label}_trajectories.png",
                settings.dpi,
            )
        )
        names.append(
            _probe_figure(
                p, f'obstacles "{layout}", {eqn}', out, f"obstacles_{layout}_{label}_forces.png", settings.dpi
            )
        )
    return names


def _probe_figure(p: dict, what: str, out: Path, name: str, dpi: float) -> str:
    """|F_a|, |F_o|, |F_m| and |total| along one robot's path: 1 s running means over the raw
    per-step values (faint; they chatter where a force switches on and off, at the contour and
    at the obstacle's sensing radius R_s)."""
    from swarm_env.plots import plot_force_along_path

    times, probe = p["times"], p["probe"]
    raw = {
        "|F_a| attraction": probe["attraction"],
        "|F_o| obstacle": probe["obstacle"],
        "|F_m| members": probe["member"],
        "|total| (before the actuator limit)": probe["total"],
    }
    window = max(1, int(round(1.0 / p["dt"])))
    kernel = np.ones(window) / window
    norm = np.convolve(np.ones_like(times), kernel, mode="same")  # fewer samples at the ends
    smooth = {f"{k}, 1 s mean": np.convolve(v, kernel, mode="same") / norm for k, v in raw.items()}
    fig = plot_force_along_path(
        times,
        smooth,
        f"Figs. 3, 8b -- forces on robot {p['robot']} (middle of the line), {what}",
        figsize=(6.0, 4.0),
        dpi=dpi,
    )
    ax = fig.axes[0]
    for line, values in zip(list(ax.lines), raw.values(), strict=True):
        ax.plot(times, values, color=line.get_color(), lw=0.4, alpha=0.25, zorder=1)
    limit = p["max_force"]
    ax.axhline(limit, color="k", lw=0.7, ls=":", label=f"m a_max = {limit:.0f} N")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(0, None)
    ax.legend(fontsize="x-small", loc="lower right")
    ax.title.set_fontsize("small")
    return save(fig, out, name)


def notes(result: dict) -> list[str]:
    """The eq. 40 / eq. 41 contrast on the wall, the arrival time against the paper's, and the
    local minimum eq. 41 itself has in the field of blocks."""
    rows = result["rows"]
    if not rows:
        return []
    params = make_scenario(LAYOUTS["wall"]).params
    parts = []
    for r in rows:
        e = r["extra"]
        part = f"{r['case'].split()[1]} {r['variant'].split()[0]}: {e['reached']}/{e['robots']} reached"
        if e["last_arrival_s"] is not None:
            part += f" (the last at {e['last_arrival_s']:.0f} s)"
        if e["stalled"]:
            part += f", {e['stalled']} stalled {e['stalled_gap_m']:.1f} m from an obstacle"
        parts.append(part + f", {r['stats']['obstacle_contacts']['mean']:.0f} obstacle contacts")
    wall40, wall41 = find(rows, "obstacles wall", "eq40"), find(rows, "obstacles wall", "eq41")
    contrast = bool(wall40 and wall41) and (
        wall40[0]["extra"]["stalled"] >= STALL_SHARE * wall40[0]["extra"]["robots"]
        and wall41[0]["extra"]["reached"] == wall41[0]["extra"]["robots"]
    )
    verdict = "reproduces" if contrast else "does not reproduce"
    text = (
        f"**Obstacles (Figs. 3, 8): the paper's contrast {verdict} on the wall** (eq. 40 strands at least "
        f"{STALL_SHARE:.0%} of the robots, eq. 41 brings all to the triangle). " + "; ".join(parts) + "."
    )
    if wall40 and wall40[0]["extra"]["stalled"]:
        gap = wall40[0]["extra"]["stalled_gap_m"]
        text += (
            f" With eq. 40 the robots stop {gap:.1f} m from the wall; the sensing radius is R_s = {params.R_s:g} m, "
            "where eq. 40's force switches on (it jumps from 0 to its full value within centimetres, so they "
            "jitter there; see the force plots)."
        )
    if wall41 and wall41[0]["extra"]["last_arrival_s"] is not None:
        t = wall41[0]["extra"]["last_arrival_s"]
        text += (
            f" The paper says the escape swarm forms the triangle within {PAPER_FORMED_S:.0f} s; here the last "
            f"robot arrives at {t:.0f} s"
            + (
                ": eq. 41 slides every robot the same way (to its left, facing the obstacle), so the whole "
                "line files round the wall's left end."
                if t > PAPER_FORMED_S
                else "."
            )
        )
    field41 = find(rows, "obstacles field", "eq41")
    field40 = find(rows, "obstacles field", "eq40")
    if field41 and field41[0]["extra"]["stalled"]:
        e = field41[0]["extra"]
        angles = ", ".join(f"{a:.1f}" for a in e["stalled_angle_Fa_to_obstacle_deg"])
        n40 = field40[0]["extra"]["stalled"] if field40 else 0
        text += (
            f' **In the "field" layout eq. 41 strands {e["stalled"]} robots** (eq. 40: {n40}). This is eq. 41\'s own '
            "local minimum, not a bug: (I + S/2) adds a tangential push of half the normal one, always to "
            "the same side; where the target lies on the other side at an angle theta from the "
            "obstacle's normal with tan(theta) = 1/2, F_a's tangential part cancels it. The stranded "
            f"robots' F_a makes {angles} degrees with the direction to the nearest block "
            f"(atan(1/2) = {math.degrees(math.atan(0.5)):.1f}); they moved "
            f"{max(e['stalled_moved_last_30s_m']):.1f} m or less over the last {STILL_WINDOW_S:.0f} s."
        )
    reached_inside = [
        f"{r['extra']['inside_end']}/{r['extra']['robots']}" for r in rows if r["extra"]["reached"]
    ]
    if reached_inside:
        radius = make_scenario(LAYOUTS["wall"]).radius
        text += (
            f" Of those that reach the small triangle (R = {radius:g} m) only some end inside "
            f"({', '.join(reached_inside)}): the others chatter on its contour, as in Fig. 6."
        )
    return [text]
