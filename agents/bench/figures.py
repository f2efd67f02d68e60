"""FormationBench's figures: learning curves per task, the aggregate curve, the performance profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.bench.aggregate import performance_profile
from agents.bench.arms import get_arm
from swarm_env.plots import finish_figure, new_figure

__all__ = ["write_figures", "ARM_COLOURS"]

ARM_COLOURS = {"ppo": "tab:blue", "residual": "tab:red", "controller": "black"}
_OTHER = ("tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:olive", "tab:cyan")


def _colour(arm: str, i: int) -> str:
    return ARM_COLOURS.get(arm, _OTHER[i % len(_OTHER)])


def _save(fig, path: Path) -> Path:
    finish_figure(fig, path)
    return path


def write_figures(data, analysis, tasks, arms, budgets, out: Path) -> list[Path]:
    learners = [a for a in arms if get_arm(a).learns]
    paths = [_save(_learning_curves(data, analysis, tasks, learners), out / "learning_curves.png")]
    if any(analysis["aggregate"].get(a) for a in learners):
        paths.append(_save(_aggregate_curve(analysis, learners, budgets), out / "aggregate.png"))
        final = str(budgets[-1])
        if any(final in analysis["aggregate"].get(a, {}) for a in learners):
            paths.append(_save(_profile(analysis, learners, final), out / "performance_profile.png"))
    return paths


def _learning_curves(data, analysis, tasks, learners):
    fig = new_figure((3.2 * len(tasks), 5.6), 110)
    axes = fig.subplots(2, len(tasks), squeeze=False, sharex=True)
    for j, t in enumerate(tasks):
        ax, axc = axes[0, j], axes[1, j]
        c = analysis["tasks"][t]["controller"]
        if c is not None:
            ax.axhline(c["score"], color="black", lw=1.2, label="controller")
            ax.axhspan(c["low"], c["high"], color="black", alpha=0.1)
            axc.axhline(c["collisions"], color="black", lw=1.2)
        for i, a in enumerate(learners):
            cells = analysis["tasks"][t]["arms"].get(a, {})
            if not cells:
                continue
            bs = sorted(cells, key=int)
            x = [cells[b]["timesteps"] for b in bs]
            col = _colour(a, i)
            ax.plot(x, [cells[b]["iqm"] for b in bs], "o-", color=col, ms=3, label=a)
            ax.fill_between(x, [cells[b]["low"] for b in bs], [cells[b]["high"] for b in bs], color=col, alpha=0.15)
            for runs in data[t].get(a, {}).values():  # each training seed, thin
                rb = sorted(runs)
                ax.plot([runs[b]["timesteps"] for b in rb], [runs[b]["score"] for b in rb], color=col, lw=0.5, alpha=0.4)
            axc.plot(x, [cells[b]["collisions"] for b in bs], "o-", color=col, ms=3)
        ax.set_title(t)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xscale("log")
        axc.set_xscale("log")
        axc.set_xlabel("timesteps (robot-steps)")
        if j == 0:
            ax.set_ylabel("score (IQM over seeds, 95% CI)")
            axc.set_ylabel("collision onsets / episode")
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
        ax.plot(bs, [agg[str(b)]["iqm"] for b in bs], "o-", color=col, label=a)
        ax.fill_between(bs, [agg[str(b)]["low"] for b in bs], [agg[str(b)]["high"] for b in bs], color=col, alpha=0.2)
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
        _, prof, (lo, hi) = performance_profile(np.array(agg["normalised"]), taus)
        col = _colour(a, i)
        ax.plot(taus, prof, color=col, label=a)
        ax.fill_between(taus, lo, hi, color=col, alpha=0.2)
    ax.axvline(0.0, color="black", lw=1.0, ls="--", label="controller")
    ax.set_xlabel("normalised score tau")
    ax.set_ylabel("fraction of runs x tasks > tau")
    ax.set_title(f"performance profile at {int(final):,} timesteps", fontsize=9)
    ax.legend(fontsize=8)
    return fig
