"""FormationBench's figures: learning curves per task (against timesteps and against training
wall-clock seconds, one thin line per training seed), the aggregate curve, the performance profile.

Any arm name draws: the known arms have fixed colours (``ARM_COLOURS``), others one picked from
their name (the same in every figure and every report)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.bench.aggregate import performance_profile
from swarm_env.plots import finish_figure, new_figure

__all__ = ["write_figures", "ARM_COLOURS"]

ARM_COLOURS = {
    "controller": "black",
    "go_and_stop": "dimgray",
    "ppo": "tab:blue",
    "ppo_blind": "tab:cyan",
    "residual": "tab:red",
    "residual_explore": "tab:orange",
    "mappo": "tab:green",
    "ippo": "tab:purple",
}
_OTHER = ("tab:brown", "tab:olive", "tab:pink", "tab:gray", "gold", "teal")


def _colour(arm: str, i: int = 0) -> str:
    """The arm's colour: fixed for the known arms, else from its name (not its position)."""
    return ARM_COLOURS.get(arm, _OTHER[sum(map(ord, arm)) % len(_OTHER)])


def _band(ax, x, cells, bs, col) -> None:
    """The 95% band where the cells have one (3 seeds or more)."""
    keep = [i for i, b in enumerate(bs) if cells[b].get("low") is not None]
    if keep:
        ax.fill_between(
            [x[i] for i in keep],
            [cells[bs[i]]["low"] for i in keep],
            [cells[bs[i]]["high"] for i in keep],
            color=col,
            alpha=0.15,
        )


def _safety_value(cell: dict) -> float | None:
    return cell.get("contact_time") if cell.get("contact_time") is not None else cell.get("collisions")


def _save(fig, path: Path) -> Path:
    finish_figure(fig, path)
    return path


def write_figures(data, analysis, tasks, arms, budgets, out: Path) -> list[Path]:
    from agents.bench.arms import learns

    learners = [a for a in arms if learns(a)]
    paths = [_save(_learning_curves(data, analysis, tasks, learners), out / "learning_curves.png")]
    paths.append(
        _save(
            _learning_curves(data, analysis, tasks, learners, wallclock=True),
            out / "learning_curves_wallclock.png",
        )
    )
    if any(analysis["aggregate"].get(a) for a in learners):
        paths.append(_save(_aggregate_curve(analysis, learners, budgets), out / "aggregate.png"))
        final = str(budgets[-1]) if budgets else ""
        if final and any(final in analysis["aggregate"].get(a, {}) for a in learners):
            paths.append(_save(_profile(analysis, learners, final), out / "performance_profile.png"))
    return paths


def _learning_curves(data, analysis, tasks, learners, wallclock: bool = False):
    """Score (top) and contact (bottom) per task; x: timesteps, or training seconds."""
    fig = new_figure((3.2 * max(len(tasks), 1), 5.6), 110)
    axes = fig.subplots(2, max(len(tasks), 1), squeeze=False, sharex=not wallclock)
    xkey = "train_seconds" if wallclock else "timesteps"
    for j, t in enumerate(tasks):
        ax, axc = axes[0, j], axes[1, j]
        c = analysis["tasks"][t]["controller"]
        if c is not None:
            ax.axhline(c["score"], color="black", lw=1.2, label="controller")
            ax.axhspan(c["low"], c["high"], color="black", alpha=0.1)
            if _safety_value(c) is not None:
                axc.axhline(_safety_value(c), color="black", lw=1.2)
        for name, bar in analysis["tasks"][t].get("scripted", {}).items():  # the scripted bars, dashed
            ax.axhline(bar["score"], color=_colour(name), lw=1.2, ls="--", label=name)
            if _safety_value(bar) is not None:
                axc.axhline(_safety_value(bar), color=_colour(name), lw=1.2, ls="--")
        for i, a in enumerate(learners):
            cells = analysis["tasks"][t]["arms"].get(a, {})
            if not cells:
                continue
            col = _colour(a, i)
            bs = sorted(cells, key=int)
            if not wallclock:  # the IQM over seeds at each budget; wall-clock differs per seed
                x = [cells[b]["timesteps"] for b in bs]
                ax.plot(x, [cells[b]["iqm"] for b in bs], "o-", color=col, ms=3, label=a)
                _band(ax, x, cells, bs, col)
                sv = [_safety_value(cells[b]) for b in bs]
                if all(v is not None for v in sv):
                    axc.plot(x, sv, "o-", color=col, ms=3)
            for k, runs in enumerate(data[t].get(a, {}).values()):  # each training seed, thin
                rb = sorted(b for b in runs if b > 0 or not wallclock)
                xs = [max(runs[b][xkey], 1e-3) for b in rb]
                ax.plot(xs, [runs[b]["score"] for b in rb], color=col, lw=0.6 if not wallclock else 1.0,
                        alpha=0.4 if not wallclock else 0.8, label=a if wallclock and k == 0 else None)  # fmt: skip
        ax.set_title(t)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xscale("log")
        axc.set_xscale("log")
        axc.set_xlabel("training wall-clock (s)" if wallclock else "timesteps (robot-steps)")
        if j == 0:
            ax.set_ylabel("score (per seed)" if wallclock else "score (IQM over seeds, 95% CI)")
            axc.set_ylabel("contact s / robot (or onsets)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, loc="lower right")
    return fig


def _aggregate_curve(analysis, learners, budgets):
    fig = new_figure((5.5, 3.8), 110)
    ax = fig.subplots()
    for i, a in enumerate(learners):
        agg = analysis["aggregate"].get(a, {})
        bs = [b for b in budgets if str(b) in agg]
        if not bs:
            continue
        col = _colour(a, i)
        ax.plot(
            bs,
            [agg[str(b)]["iqm"] for b in bs],
            "o-",
            color=col,
            label=f"{a} ({len(agg[str(bs[0])]['tasks'])} tasks)",
        )
        _band(ax, bs, {b: agg[str(b)] for b in bs}, bs, col)
    ax.axhline(0.0, color="black", lw=1.2, label="controller")
    ax.set_xscale("log")
    ax.set_xlabel("timesteps (robot-steps)")
    ax.set_ylabel("IQM of (score - controller) / (1 - controller)")
    ax.set_title("FormationBench, all tasks (stratified bootstrap 95% CI)", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def _profile(analysis, learners, final: str):
    fig = new_figure((5.5, 3.8), 110)
    ax = fig.subplots()
    taus = np.linspace(-1.0, 1.0, 41)
    for i, a in enumerate(learners):
        agg = analysis["aggregate"].get(a, {}).get(final)
        if agg is None:
            continue
        pooled = np.concatenate([np.asarray(v, dtype=np.float64) for v in agg["normalised"].values()])
        _, prof, (lo, hi) = performance_profile(pooled, taus)
        col = _colour(a, i)
        ax.plot(taus, prof, color=col, label=a)
        ax.fill_between(taus, lo, hi, color=col, alpha=0.2)
    ax.axvline(0.0, color="black", lw=1.0, ls="--", label="controller")
    ax.set_xlabel("normalised score tau")
    ax.set_ylabel("fraction of runs x tasks > tau")
    ax.set_title(f"performance profile at {int(final):,} timesteps", fontsize=9)
    ax.legend(fontsize=8)
    return fig
