"""Convergence (Fig. 6): 30 robots from a box below a static shape, three variants per shape.

The paper: basic F_a (eq. 8) leaves robots chattering outside the contour; modified F_a
(eq. 45) brings all of them inside. Variants "basic" and "modified" are the paper's; "field"
(eq. 45 with the field repulsion, ``swarm_env.forces``) is ours.

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # convergence_trajectories.png, convergence_inside.png
    notes(result)                 # the verdicts, computed from the numbers
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from baselines.experiments.common import (
    FIRST_SEED,
    TAIL_SECONDS,
    Settings,
    figure,
    mean_std,
    row,
    save,
    simulate,
    subsampled,
)
from baselines.policies import VARIANTS
from swarm_env import geometry
from swarm_env.scenarios import make_scenario
from swarm_env.shapes import make_shape

CASE = "convergence"
VARIANT_LABELS = {
    "basic": "basic: eqs. 8, 9 (paper)",
    "modified": "modified: eqs. 45, 9 (paper)",
    "field": "field: eq. 45 + field F_r (ours)",
}
# The paper's claim holds when all robots stay inside for the whole tail in at least this
# share of the "modified" runs; basic and modified "differ" when their tail fractions differ
# by more than DIFFERENCE on some shape.
CLAIM_SHARE = 0.8
DIFFERENCE = 0.05


def split(settings: Settings) -> list[Settings]:
    """One piece per shape (the pieces run in parallel; ``merge`` joins them)."""
    return [dataclasses.replace(settings, shapes=(s,)) for s in settings.shapes]


def merge(results: list[dict]) -> dict:
    """The pieces of ``split`` as one result."""
    out = {"case": CASE, "settings": results[0]["settings"], "rows": [], "shapes": []}
    for key in ("paths", "curves"):
        out[key] = {}
    for r in results:
        out["rows"] += r["rows"]
        out["shapes"] += r["shapes"]
        out["paths"].update(r["paths"])
        out["curves"].update(r["curves"])
    out["settings"] = dataclasses.replace(out["settings"], shapes=tuple(out["shapes"]))
    return out


def _held_from(count: np.ndarray, times: np.ndarray, n: int) -> np.ndarray:
    """Per world, the last time a robot was outside (NaN if one still is at the end): a run
    complete from then on converged for good. count (T + 1, E) robots inside."""
    outside_any = count < n
    last_out = np.array(
        [
            times[np.flatnonzero(outside_any[:, e])[-1]] if outside_any[:, e].any() else 0.0
            for e in range(count.shape[1])
        ]
    )
    return np.where(outside_any[-1], np.nan, last_out)


def run(settings: Settings) -> dict:
    """The three variants on every shape of ``settings.shapes``: rows, and world 0's paths and
    the inside fraction over time for the figures."""
    rows, paths, curves = [], {}, {}
    for shape in settings.shapes:
        for variant, overrides in VARIANTS.items():
            r = simulate(
                CASE,
                settings.seeds,
                shape=shape,
                horizon=settings.convergence_horizon,
                contour_forces=settings.contour_forces,
                **overrides,
            )
            n = r.positions.shape[2]
            count = r.inside.sum(axis=-1)  # (T + 1, E)
            tail = r.times > r.times[-1] - TAIL_SECONDS + 1e-9
            all_tail = np.all(count[tail] == n, axis=0)  # (E,)
            extra = {
                "shape": shape,
                "robots": n,
                "all_inside_whole_tail": int(all_tail.sum()),
                "robots_outside_end": mean_std(list(n - count[-1])),
                "complete_for_good_from_s": mean_std(list(_held_from(count, r.times, n))),
            }
            held = extra["complete_for_good_from_s"]
            note = f"all {n} inside for the whole last {TAIL_SECONDS:.0f} s: {int(all_tail.sum())}/{len(all_tail)}"
            if held["n"]:
                note += f"; complete from {held['mean']:.0f} s on"
            rows.append(row(f"{CASE} {shape}", variant, r, extra, note))
            paths[(shape, variant)] = {
                "traj": subsampled(r.positions[:, 0]),
                "contour": r.contours[-1, 0],
                "inside": r.inside[-1, 0],
            }
            curves[(shape, variant)] = {"times": r.times[::5], "fraction": count[::5].mean(axis=-1) / n}
    return {
        "case": CASE,
        "settings": settings,
        "shapes": list(settings.shapes),
        "rows": rows,
        "paths": paths,
        "curves": curves,
    }


def figures(result: dict, out: Path) -> list[str]:
    """Fig. 6 grid (variants x shapes, world 0) and the inside fraction over time."""
    settings: Settings = result["settings"]
    shapes, variants = result["shapes"], list(VARIANTS)
    sc = make_scenario(CASE)
    fig = figure((2.6 * len(shapes), 2.7 * len(variants)), settings.dpi * 0.8)
    axes = fig.subplots(len(variants), len(shapes), squeeze=False)
    from swarm_env.plots import draw_trajectories

    for j, shape in enumerate(shapes):
        for i, variant in enumerate(variants):
            p = result["paths"][(shape, variant)]
            n_in, n = int(p["inside"].sum()), len(p["inside"])
            draw_trajectories(
                axes[i, j],
                p["traj"],
                [geometry.unique_vertices(p["contour"])],
                inside=p["inside"],
                title=f"{shape}, {variant}: {n_in}/{n} inside at end",
                compact=True,
            )
    fig.suptitle(
        f"Fig. 6 -- convergence, R = {sc.radius:.0f} m, {sc.num_robots} robots, seed {FIRST_SEED}, "
        f"t = {settings.convergence_horizon:.0f} s (dots: start, crosses: end, red: outside)",
        fontsize="small",
    )
    names = [save(fig, out, "convergence_trajectories.png")]

    fig = figure((9.0, 5.5), settings.dpi)
    axes = fig.subplots(2, (len(shapes) + 1) // 2, squeeze=False, sharey=True).ravel()
    for ax, shape in zip(axes, shapes, strict=False):
        for variant in variants:
            c = result["curves"][(shape, variant)]
            ax.plot(c["times"], c["fraction"], lw=1.1, label=VARIANT_LABELS[variant])
        ax.axvspan(
            settings.convergence_horizon - TAIL_SECONDS, settings.convergence_horizon, color="0.9", lw=0
        )
        ax.set_title(shape, fontsize="small")
        ax.set_xlabel("t (s)", fontsize="small")
        ax.set_ylim(0, 1.02)
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in axes[len(shapes) :]:
        ax.set_visible(False)
    axes[0].set_ylabel("fraction inside (mean over seeds)", fontsize="small")
    axes[0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle(
        f"convergence: fraction of the {sc.num_robots} robots inside (grey: the last {TAIL_SECONDS:.0f} s)",
        fontsize="small",
    )
    names.append(save(fig, out, "convergence_inside.png"))
    return names


def notes(result: dict) -> list[str]:
    """The paper's claim against the measured tail fractions, and our field variant."""
    rows = result["rows"]
    if not rows:
        return []
    sc = make_scenario(CASE)
    params, robot, n = sc.params, sc.robot, rows[0]["extra"]["robots"]
    by = {(r["extra"]["shape"], r["variant"]): r for r in rows}
    shapes = result["shapes"]

    def tail(shape: str, variant: str) -> float:
        return by[(shape, variant)]["stats"]["inside_fraction_tail"]["mean"]

    def held(variant: str) -> tuple[int, int]:
        rs = [r for r in rows if r["variant"] == variant]
        return sum(r["extra"]["all_inside_whole_tail"] for r in rs), sum(r["runs"] for r in rs)

    def held_text(variant: str) -> str:
        k, of = held(variant)
        return f"{k}/{of}"

    per_shape = ", ".join(
        f"{sh} {tail(sh, 'basic'):.3f} / {tail(sh, 'modified'):.3f} / {tail(sh, 'field'):.3f}"
        for sh in shapes
    )
    gap = max(abs(tail(sh, "basic") - tail(sh, "modified")) for sh in shapes)
    k, of = held("modified")
    claim = k >= CLAIM_SHARE * of and gap > DIFFERENCE
    verdict = "reproduces" if claim else "does not reproduce"
    areas = ", ".join(
        f"{sh} {float(geometry.polygon_area(make_shape(sh, sc.radius))) / 1e4:.1f}" for sh in shapes
    )
    least = sorted(shapes, key=lambda sh: float(geometry.polygon_area(make_shape(sh, sc.radius))))[:2]
    worst = sorted(shapes, key=lambda sh: tail(sh, "modified"))[:2]
    same_bracket = params.k_a == params.k_ac and params.beta_a == params.beta_ac
    text = (
        f"**Convergence (Fig. 6) {verdict} as the paper claims** (the claim holds if all {n} stay inside "
        f"for the whole last {TAIL_SECONDS:.0f} s in at least {CLAIM_SHARE:.0%} of the modified runs and "
        f"basic and modified differ by more than {DIFFERENCE:.2f}). The paper: basic F_a (eq. 8) leaves "
        f"robots chattering outside the contour, modified F_a (eq. 45) brings all {n} inside. Measured "
        f"fraction inside over the last {TAIL_SECONDS:.0f} s (basic / modified / field): {per_shape}. Basic "
        f"and modified differ by at most {gap:.3f}; all {n} stay inside for the whole last "
        f"{TAIL_SECONDS:.0f} s in {held_text('basic')} basic and {held_text('modified')} modified runs."
    )
    if same_bracket:
        text += (
            f" Why: with k_a = k_ac = {params.k_a:g} and beta_a = beta_ac = {params.beta_a:g}, eq. 45's "
            "bracket k_a (1 - e^(-beta d)) + k_ac e^(-beta d) is exactly k_a, so modified and basic differ "
            "only outside the contour, where both exceed the actuator limit m a_max = "
            f"{robot.max_force:g} N and are clipped to the same force."
        )
    text += (
        " The chatter comes from inside: eq. 9's push away from the contour goes to zero at the contour "
        "(see the force profile), so the repulsion of the robots already inside pushes newcomers back out "
        f"and some ride the contour. The two shapes of least area are {' and '.join(least)} ({areas} "
        f"x 10^4 m^2 at R = {sc.radius:g} m); the two that lose the most are {' and '.join(worst)}."
    )
    k_f, of_f = held("field")
    field_text = (
        '**A boundary force that does not vanish (ours, not the paper\'s).** With the "field" repulsion '
        "(eq. 9's integrand weighted by L / max(d, h): the field of a uniformly charged contour) all "
        f"{n} stay inside for the whole last {TAIL_SECONDS:.0f} s in {k_f}/{of_f} runs "
        f"(against {k}/{of} modified); the table gives when they are complete for good. "
    )
    coll_field = max(by[(sh, "field")]["stats"]["collisions"]["mean"] for sh in shapes)
    coll_mod = max(by[(sh, "modified")]["stats"]["collisions"]["mean"] for sh in shapes)
    field_text += (
        "It adds no collisions."
        if coll_field <= coll_mod
        else f"It adds collisions: up to {coll_field:.1f} per run against {coll_mod:.1f} with modified."
    )
    return [text, field_text]
