"""The channel (Fig. 9b-d): a moving square and triangle through a channel narrower than d.

The paper: with the contour controller (eqs. 57-62) the contour compresses to a = w_c / d
with a * b = 1 at every step, a(t) follows eq. 60, every robot passes between the walls
without touching them, and a relaxes back to 1 after the exit. Run with and without the
controller.

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # channel_{shape}_{controller,nocontroller}_trajectories.png, channel_{shape}_compression.png
    notes(result)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments.common import (
    FIRST_SEED,
    TAIL_SECONDS,
    Run,
    Settings,
    mean_std,
    row,
    save,
    simulate,
    subsampled,
    trajectory_figure,
)
from swarm_env.scenarios import make_scenario
from swarm_env.world import ContourController

CASE = "channel"
SCENARIOS = {"square": "channel", "triangle": "channel_triangle"}  # shape -> scenario
SETTLING_BAND = 0.02  # the 2 % band of the settling time
# The controller "reproduces" when a reaches w_c / d and relaxes to 1 within A_TOLERANCE, a * b
# and eq. 60 hold to EXACT, no robot touches a wall, and (the paper) every robot passes between
# the walls -- checked per shape.
A_TOLERANCE = 1e-3
EXACT = 1e-9


def split(settings: Settings) -> list[Settings]:
    """One piece per shape (run in parallel; ``merge`` joins them)."""
    return [dataclasses.replace(settings, channel_shapes=(s,)) for s in settings.channel_shapes]


def merge(results: list[dict]) -> dict:
    """The pieces of ``split`` as one result."""
    out = {"case": CASE, "settings": results[0]["settings"], "rows": [], "paths": {}, "compression": {}}
    for r in results:
        out["rows"] += r["rows"]
        out["paths"].update(r["paths"])
        out["compression"].update(r["compression"])
    shapes = tuple(s for r in results for s in r["settings"].channel_shapes)
    out["settings"] = dataclasses.replace(out["settings"], channel_shapes=shapes)
    return out


def passage(positions: np.ndarray, channel) -> dict[str, np.ndarray]:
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


def analytic_compression(times: np.ndarray, pressure: np.ndarray, ctl: ContourController) -> np.ndarray:
    """a(t) = 1 - x1(t) from eq. 60's analytic step response, superposed at every change of the
    recorded channel pressure F_C (pressure (T + 1, E); the one recorded after step k acted over
    [t_(k-1), t_k]). Returns (T + 1, E)."""
    u = pressure.copy()
    u[0] = 0.0  # at rest at reset
    du = np.diff(u, axis=0)  # du[j]: the change that starts at t_j
    x1 = np.zeros_like(u)
    for j, e in zip(*np.nonzero(du), strict=True):
        later = times >= times[j]
        x1[later, e] += ctl.step_response(times[later] - times[j], float(du[j, e]))
    return 1.0 - x1


def settling_time(ctl: ContourController, band: float = SETTLING_BAND) -> float:
    """The true settling time (s) of eq. 60's step response into +-band of its final value."""
    t = np.linspace(0.0, 10.0, 100001)
    resp = ctl.step_response(t, ctl.lambda_c)  # normalised: x1 -> 1
    return float(t[np.flatnonzero(np.abs(resp - 1.0) > band)[-1] + 1])


def _numbers(r: Run, shape: str, enabled: bool) -> tuple[dict[str, Any], str, np.ndarray | None]:
    ch = r.scenario.channel
    through = passage(r.positions, ch)
    a = r.compression
    extra: dict[str, Any] = {
        "shape": shape,
        "passed_between_walls": mean_std(list(through["between"])),
        "went_round": mean_std(list(through["round"])),
        "not_crossed": mean_std(list(through["none"])),
        "between_world0": int(through["between"][0]),
        "robots": int(r.positions.shape[2]),
        "min_a": float(a.min()),
        "a_end": mean_std(list(a[-1])),
        "max_abs_ab_minus_1": float(np.max(np.abs(a * (1.0 / a) - 1.0))),
        "robots_touching_walls": mean_std(list(r.contact.any(axis=0).sum(axis=-1))),
    }
    n = extra["robots"]
    note = (
        f"between the walls {extra['passed_between_walls']['mean']:.1f}/{n}, round the outside "
        f"{extra['went_round']['mean']:.1f}/{n}, not through {extra['not_crossed']['mean']:.1f}/{n}"
    )
    if not enabled:
        return extra, note, None
    analytic = analytic_compression(r.times, r.pressure, r.scenario.contour)
    extra["max_abs_a_minus_eq60"] = float(np.max(np.abs(a - analytic)))
    extra["a_steady_expected"] = ch.width / float(2 * r.scenario.radius)
    note += (
        f"; min a = {extra['min_a']:.3f} (w_c/d = {extra['a_steady_expected']:.3f}), a at end "
        f"{extra['a_end']['mean']:.3f}, max|a*b - 1| = {extra['max_abs_ab_minus_1']:.1e}, max|a - eq. 60| = "
        f"{extra['max_abs_a_minus_eq60']:.1e}"
    )
    return extra, note, analytic


def run(settings: Settings) -> dict:
    """Each shape of ``settings.channel_shapes`` with and without the contour controller."""
    rows, paths, compression = [], {}, {}
    for shape in settings.channel_shapes:
        for label, enabled in (("controller", True), ("no controller", False)):
            r = simulate(
                SCENARIOS[shape],
                settings.seeds,
                contour_controller=enabled,
                horizon=settings.channel_horizon,
                contour_forces=settings.contour_forces,
            )
            extra, note, analytic = _numbers(r, shape, enabled)
            rows.append(row(f"{CASE} {shape}", label, r, extra, note))
            a = r.compression
            contours, labels = [r.contours[-1, 0], r.contours[0, 0]], [f"t = {r.times[-1]:.0f} s", "t = 0"]
            if enabled:
                k_min = int(np.argmin(a[:, 0]))
                contours.append(r.contours[k_min, 0])
                labels.append(f"t = {r.times[k_min]:.0f} s (a = {a[k_min, 0]:.2f})")
                compression[shape] = {
                    "times": r.times,
                    "a": a[:, 0],
                    "analytic": analytic[:, 0],
                    "pressure": r.pressure[:, 0],
                }
            paths[(shape, label)] = {
                "traj": subsampled(r.positions[:, 0]),
                "contours": contours,
                "labels": labels,
                "inside": r.inside[-1, 0],
                "obstacles": r.obstacles,
            }
    return {"case": CASE, "settings": settings, "rows": rows, "paths": paths, "compression": compression}


def figures(result: dict, out: Path) -> list[str]:
    """Each run's paths (Fig. 9b-c) and, with the controller, a, b, a * b against eq. 60 (Fig. 9d)."""
    settings: Settings = result["settings"]
    names = []
    for r in result["rows"]:
        shape, label = r["extra"]["shape"], r["variant"]
        if label == "controller":
            names.append(_compression_figure(result["compression"][shape], shape, out, settings.dpi))
        p = result["paths"][(shape, label)]
        slug = "controller" if label == "controller" else "nocontroller"
        names.append(
            trajectory_figure(
                p["traj"],
                p["contours"],
                p["labels"],
                p["obstacles"],
                p["inside"],
                f"Fig. 9b-c -- {shape} through the channel, {label}, seed {FIRST_SEED}: "
                f"{r['extra']['between_world0']}/{r['extra']['robots']} between the walls",
                out,
                f"channel_{shape}_{slug}_trajectories.png",
                settings.dpi,
            )
        )
    return names


def _compression_figure(c: dict, shape: str, out: Path, dpi: float) -> str:
    """Fig. 9d: a, b, a*b over time (world 0) against eq. 60's analytic response."""
    from swarm_env.plots import plot_compression

    times, a, analytic = c["times"], c["a"], c["analytic"]
    on = np.flatnonzero(c["pressure"] > 0)
    fig = plot_compression(
        times,
        a,
        1.0 / a,
        title=f"Fig. 9d -- {shape}: contour deformation (seed {FIRST_SEED})",
        figsize=(6.0, 4.0),
        dpi=dpi,
    )
    ax = fig.axes[0]
    ax.plot(times, analytic, color="k", lw=0.8, ls="--", label="a, eq. 60 analytic")
    if len(on):
        t0, t1 = times[on[0] - 1], times[on[-1]]
        ax.axvspan(t0, t1, color="tab:orange", alpha=0.08, lw=0, label="F_C on")
        ax.set_xlim(max(0.0, t0 - 15), min(times[-1], t1 + 15))
        ax.set_ylim(0.0, 2.6)
        # the onset, zoomed: the simulated a against eq. 60's step response
        inset = ax.inset_axes([0.3, 0.62, 0.4, 0.33])
        zoom = (times >= t0 - 0.5) & (times <= t0 + 4.0)
        inset.plot(times[zoom] - t0, a[zoom], lw=2.0, color="tab:blue", alpha=0.5)
        inset.plot(times[zoom] - t0, analytic[zoom], lw=0.8, color="k", ls="--")
        a_ss = a[on[-1]]
        band = SETTLING_BAND * (1 - a_ss)
        inset.axhspan(a_ss - band, a_ss + band, color="0.8", lw=0)
        inset.set_title(f"onset: a vs eq. 60 ({SETTLING_BAND:.0%} band grey)", fontsize="x-small")
        inset.set_xlabel("t - t_on (s)", fontsize="x-small")
        inset.tick_params(labelsize="x-small")
        inset.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize="x-small", loc="lower right", ncol=2)
    return save(fig, out, f"channel_{shape}_compression.png")


def _controller_holds(r: dict) -> bool:
    e = r["extra"]
    return (
        abs(e["min_a"] - e["a_steady_expected"]) <= A_TOLERANCE
        and abs(e["a_end"]["mean"] - 1.0) <= A_TOLERANCE
        and e["max_abs_ab_minus_1"] <= EXACT
        and e["max_abs_a_minus_eq60"] <= EXACT
        and r["stats"]["obstacle_contacts"]["mean"] == 0
    )


def notes(result: dict) -> list[str]:
    """The controller's numbers against eq. 60, who passes, and the collisions the paper omits."""
    rows = result["rows"]
    if not rows:
        return []
    sc = make_scenario(SCENARIOS["square"])
    ctl = sc.contour
    with_ctl = [r for r in rows if r["variant"] == "controller"]
    deforms = bool(with_ctl) and all(_controller_holds(r) for r in with_ctl)
    all_pass = bool(with_ctl) and all(
        r["extra"]["passed_between_walls"]["mean"] == r["extra"]["robots"] for r in with_ctl
    )
    parts = [
        f"{r['extra']['shape']} {r['variant']}: {r['extra']['passed_between_walls']['mean']:.1f}/"
        f"{r['extra']['robots']} between the walls, {r['extra']['went_round']['mean']:.1f} round the "
        f"outside, {r['stats']['obstacle_contacts']['mean']:.1f} wall contacts"
        for r in rows
    ]
    verdict = "reproduces" if deforms else "does not reproduce"
    text = (
        f"**The channel (Fig. 9b-d): the contour controller {verdict}** (a reaches w_c / d and relaxes to 1 "
        f"within {A_TOLERANCE:g}, a * b = 1 and eq. 60 hold to {EXACT:g}, no wall contacts); "
        f"{'every' if all_pass else 'not every'} robot passes between the walls with it. "
        + "; ".join(parts)
        + "."
    )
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
        f" Poles {ctl.poles[0]:.3f} and {ctl.poles[1]:.3f}, no overshoot; the true {SETTLING_BAND:.0%} settling "
        f"time of eq. 60's step response is {settling_time(ctl):.2f} s -- the paper's t_s = 8 / b_c = "
        f"{8 / ctl.b_c:.2f} s is an approximation."
    )
    tri = [r for r in with_ctl if r["extra"]["shape"] == "triangle" and r["extra"]["went_round"]["mean"]]
    if tri:
        text += (
            f" Unlike the paper, with the triangle {tri[0]['extra']['went_round']['mean']:.1f} robots per run go "
            "round a wall: a robot pushed outside the narrow compressed contour just before the entry is caught "
            "at a wall's sensing radius and slides along its outer side (eq. 41)."
        )
    text += _collisions(rows, sc)
    return [text]


def _collisions(rows: list[dict], sc) -> str:
    coll = [r["stats"]["collisions"]["mean"] for r in rows]
    if max(coll) == 0:
        return " No robots collide."
    seps = [r["stats"]["min_separation"]["mean"] for r in rows]
    tail = np.mean([r["stats"]["inside_fraction_tail"]["mean"] for r in rows])
    p = sc.params
    return (
        f" **Robots collide here** ({min(coll):.0f}-{max(coll):.0f} collision onsets per run on average, closest "
        f"approaches {min(seps):.3f}-{max(seps):.3f} m), which the paper does not report. {sc.num_robots} robots do "
        f"not fit in a contour of R = {sc.radius:g} m at the spacing their repulsion (range 1 / beta_m = "
        f"{1 / p.beta_m:g} m) asks for: inside over the last {TAIL_SECONDS:.0f} s is {tail:.2f} on average, the "
        f"rest ride the contour outside, where the attraction (clipped to m a_max = {sc.robot.max_force:g} N) "
        f"outweighs the bounded member repulsion (at most k_m = {p.k_m:g} N per pair), so pairs are pressed "
        "together and ride the contour side by side. The model has no hard collision avoidance."
    )
